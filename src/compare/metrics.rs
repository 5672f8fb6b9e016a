//! Error figures against the reference: `rmse`, `max_error`, `psnr`,
//! `interior_rmse` in 8-bit sRGB levels over covered pixels, `coverage_px`
//! and `highlight_px` in pixels, and `highlight_peak`, a ratio.
//! `docs/conventions.md` defines each; [`figures`] computes them all.

use crate::image::Image;
use crate::shade::decode_srgb8;

/// The error figures of one image against a reference image (the names
/// of `docs/conventions.md`). Colour figures are in 8-bit sRGB levels,
/// per channel, over the pixels that either image covers, so background
/// neither dilutes them nor makes them depend on framing.
#[derive(Debug, Clone, PartialEq)]
pub struct Figures {
    /// Root-mean-square difference over the R, G and B channels of the
    /// pixels that either image covers, in levels.
    pub rmse: f64,
    /// Largest difference of any channel over the same pixels, in levels.
    pub max_error: u8,
    /// Peak signal-to-noise ratio `20·log10(255 / rmse)` in dB (infinite when equal).
    pub psnr: f64,
    /// RMSE over the pixels covered in both images and at least
    /// [`INTERIOR_MARGIN`] pixels inside either silhouette: shading error
    /// without silhouette error.
    pub interior_rmse: f64,
    /// The 99th percentile of the per-pixel error over the same interior
    /// pixels, in levels (sets a heat map scale that silhouettes don't swamp).
    pub interior_p99: f32,
    /// Pixels covered by exactly one of the two images.
    pub coverage_px: usize,
    /// One highlight figure per object of the scene, in scene order.
    pub highlights: Vec<HighlightFigures>,
}

/// How one object's highlight in a mode compares with its highlight in
/// the reference (both found in specular-only renders, see [`Highlight`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HighlightFigures {
    /// Distance between the highlight centroids, in pixels; `None` when
    /// either has no highlight (the mode lost it, or the object has no
    /// specular term).
    pub px: Option<f64>,
    /// The mode's specular peak over the reference's (1 = all there,
    /// 0 = gone); `None` when the reference has no highlight.
    pub peak: Option<f64>,
}

impl Figures {
    /// The worst highlight distance over the objects that have a highlight
    /// in the reference: `None` if any of them lost it in this mode, or if
    /// none has one.
    pub fn highlight_px(&self) -> Option<f64> {
        let with: Vec<&HighlightFigures> = self
            .highlights
            .iter()
            .filter(|h| h.peak.is_some())
            .collect();
        if with.is_empty() {
            return None;
        }
        with.iter()
            .map(|h| h.px)
            .try_fold(0.0f64, |m, d| d.map(|d| m.max(d)))
    }

    /// The smallest specular peak ratio over the objects that have a
    /// highlight in the reference; `None` if none has one.
    pub fn highlight_peak(&self) -> Option<f64> {
        self.highlights
            .iter()
            .filter_map(|h| h.peak)
            .reduce(f64::min)
    }
}

/// A highlight found in a specular-only render (black, non-diffuse
/// material, white lobe): where it is and how bright its peak is.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Highlight {
    /// The intensity-weighted centroid of the pixels at or above 3/4 of
    /// the peak, in window coordinates (pixel centres at `+0.5`).
    pub centroid: (f64, f64),
    /// The brightest pixel's linear value (the largest channel, decoded
    /// from sRGB).
    pub peak: f64,
}

impl Highlight {
    /// The highlight of a specular-only image; `None` if it is black.
    pub fn find(specular: &Image) -> Option<Highlight> {
        let lin = linear_max_channel(specular);
        let peak = lin.iter().cloned().fold(0.0, f64::max);
        if peak <= 0.0 {
            return None;
        }
        Some(Highlight {
            centroid: centroid_above(&lin, specular.width() as usize, 0.75 * peak),
            peak,
        })
    }
}

fn linear_max_channel(img: &Image) -> Vec<f64> {
    img.as_rgba()
        .chunks_exact(4)
        .map(|p| decode_srgb8(p[0].max(p[1]).max(p[2])))
        .collect()
}

fn centroid_above(lin: &[f64], w: usize, threshold: f64) -> (f64, f64) {
    let (mut sx, mut sy, mut sw) = (0.0, 0.0, 0.0);
    for (i, &v) in lin.iter().enumerate() {
        if v >= threshold {
            sx += v * ((i % w) as f64 + 0.5);
            sy += v * ((i / w) as f64 + 0.5);
            sw += v;
        }
    }
    (sx / sw, sy / sw)
}

/// Distance (pixels) from the silhouette below which a pixel is not interior.
pub const INTERIOR_MARGIN: u32 = 2;

/// Per-pixel error: the largest channel difference, in levels.
pub fn error_levels(image: &Image, reference: &Image) -> Vec<f32> {
    image
        .as_rgba()
        .chunks_exact(4)
        .zip(reference.as_rgba().chunks_exact(4))
        .map(|(a, b)| (0..3).map(|c| a[c].abs_diff(b[c])).max().unwrap_or(0) as f32)
        .collect()
}

/// Pixels at least `margin` pixels (Chebyshev distance) inside a mask: no
/// uncovered pixel within `margin − 1` pixels of them, and not at the border.
pub fn interior(mask: &[bool], width: u32, height: u32, margin: u32) -> Vec<bool> {
    let (w, h, m) = (width as i64, height as i64, margin as i64 - 1);
    (0..h)
        .flat_map(|y| (0..w).map(move |x| (x, y)))
        .map(|(x, y)| {
            (-m..=m).all(|dy| {
                (-m..=m).all(|dx| {
                    let (xx, yy) = (x + dx, y + dy);
                    xx >= 0 && yy >= 0 && xx < w && yy < h && mask[(yy * w + xx) as usize]
                })
            })
        })
        .collect()
}

fn rmse_where(a: &Image, b: &Image, keep: impl Fn(usize) -> bool) -> f64 {
    let (mut sum, mut n) = (0.0f64, 0usize);
    for (i, (p, q)) in a
        .as_rgba()
        .chunks_exact(4)
        .zip(b.as_rgba().chunks_exact(4))
        .enumerate()
    {
        if keep(i) {
            for c in 0..3 {
                let d = p[c] as f64 - q[c] as f64;
                sum += d * d;
            }
            n += 3;
        }
    }
    if n == 0 {
        0.0
    } else {
        (sum / n as f64).sqrt()
    }
}

/// The centroid of [`Highlight::find`]: a tight threshold (3/4 of the
/// peak) keeps it near the peak, since foreshortening makes the lobe's
/// tails lopsided on screen.
pub fn highlight_centroid(specular: &Image) -> Option<(f64, f64)> {
    Highlight::find(specular).map(|h| h.centroid)
}

/// Everything needed to compare one mode with the reference.
pub struct Inputs<'a> {
    /// The render.
    pub image: &'a Image,
    /// Its coverage mask, row-major: for a raster mode, the pixel centre is
    /// covered; for the reference, any of the pixel's samples hits.
    pub coverage: &'a [bool],
    /// Per object of the scene, the highlight of its specular-only render
    /// (`None`: the object has no specular term, or its highlight is gone).
    pub highlights: &'a [Option<Highlight>],
}

/// Computes every figure of `mode` against `reference`.
pub fn figures(mode: &Inputs, reference: &Inputs) -> Figures {
    let (w, h) = (reference.image.width(), reference.image.height());
    let either: Vec<bool> = mode
        .coverage
        .iter()
        .zip(reference.coverage)
        .map(|(a, b)| *a || *b)
        .collect();
    let rmse = rmse_where(mode.image, reference.image, |i| either[i]);
    let levels = error_levels(mode.image, reference.image);
    let max_error = levels
        .iter()
        .zip(&either)
        .filter(|(_, &keep)| keep)
        .map(|(&e, _)| e)
        .fold(0.0f32, f32::max) as u8;
    let both: Vec<bool> = mode
        .coverage
        .iter()
        .zip(reference.coverage)
        .map(|(a, b)| *a && *b)
        .collect();
    let inner = interior(&both, w, h, INTERIOR_MARGIN);
    let interior_rmse = rmse_where(mode.image, reference.image, |i| inner[i]);
    let coverage_px = mode
        .coverage
        .iter()
        .zip(reference.coverage)
        .filter(|(a, b)| a != b)
        .count();
    let highlights = reference
        .highlights
        .iter()
        .enumerate()
        .map(|(k, r)| {
            let m = mode.highlights.get(k).copied().flatten();
            HighlightFigures {
                px: match (m, r) {
                    (Some(a), Some(b)) => Some(
                        ((a.centroid.0 - b.centroid.0).powi(2)
                            + (a.centroid.1 - b.centroid.1).powi(2))
                        .sqrt(),
                    ),
                    _ => None,
                },
                peak: r.map(|r| m.map_or(0.0, |m| m.peak / r.peak)),
            }
        })
        .collect();
    let mut inner_levels: Vec<f32> = levels
        .into_iter()
        .zip(&inner)
        .filter_map(|(e, &keep)| keep.then_some(e))
        .collect();
    let interior_p99 = if inner_levels.is_empty() {
        0.0
    } else {
        let k = (inner_levels.len() - 1) * 99 / 100;
        *inner_levels.select_nth_unstable_by(k, f32::total_cmp).1
    };
    Figures {
        interior_p99,
        rmse,
        max_error,
        psnr: psnr(rmse),
        interior_rmse,
        coverage_px,
        highlights,
    }
}

/// `20·log10(255 / rmse)` in dB; infinite for identical images.
pub fn psnr(rmse: f64) -> f64 {
    if rmse == 0.0 {
        f64::INFINITY
    } else {
        20.0 * (255.0 / rmse).log10()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn figures_of_known_differences() {
        // Three pixels: covered by both, by the reference only, by neither.
        let a = Image::from_rgba(3, 1, vec![10, 10, 10, 255, 0, 0, 0, 255, 7, 7, 7, 255]).unwrap();
        let b = Image::from_rgba(3, 1, vec![13, 10, 10, 255, 0, 0, 0, 255, 0, 0, 0, 255]).unwrap();
        let e = figures(
            &Inputs {
                image: &a,
                coverage: &[true, false, false],
                highlights: &[None],
            },
            &Inputs {
                image: &b,
                coverage: &[true, true, false],
                highlights: &[None],
            },
        );
        // Over the two pixels either covers, one channel of six differs by
        // 3: rmse = sqrt(9 / 6); the uncovered third pixel (off by 7) is
        // not counted.
        assert!((e.rmse - 1.5f64.sqrt()).abs() < 1e-12);
        assert_eq!(e.max_error, 3);
        assert_eq!(e.coverage_px, 1);
        assert!((e.psnr - 20.0 * (255.0 / 1.5f64.sqrt()).log10()).abs() < 1e-9);
        assert_eq!(e.highlight_px(), None);
        assert_eq!(e.highlight_peak(), None);
    }

    #[test]
    fn highlight_figures_per_object() {
        let at = |x: f64, y: f64, peak: f64| {
            Some(Highlight {
                centroid: (x, y),
                peak,
            })
        };
        let img = Image::new(1, 1);
        let reference = [at(10.0, 10.0, 0.8), at(50.0, 20.0, 0.5), None];
        let mode = [at(13.0, 14.0, 0.4), None, at(1.0, 1.0, 0.3)];
        let e = figures(
            &Inputs {
                image: &img,
                coverage: &[false],
                highlights: &mode,
            },
            &Inputs {
                image: &img,
                coverage: &[false],
                highlights: &reference,
            },
        );
        assert_eq!(e.highlights.len(), 3);
        assert_eq!(e.highlights[0].px, Some(5.0));
        assert_eq!(e.highlights[0].peak, Some(0.5));
        // Lost in the mode: no distance, peak ratio 0.
        assert_eq!(
            e.highlights[1],
            HighlightFigures {
                px: None,
                peak: Some(0.0)
            }
        );
        // No highlight in the reference: nothing to compare.
        assert_eq!(
            e.highlights[2],
            HighlightFigures {
                px: None,
                peak: None
            }
        );
        // One object lost its highlight: the scene's worst case is "lost".
        assert_eq!(e.highlight_px(), None);
        assert_eq!(e.highlight_peak(), Some(0.0));
    }

    #[test]
    fn interior_keeps_a_margin() {
        // A 7x7 mask covering everything: with margin 2, the 1-pixel border goes.
        let m = vec![true; 49];
        let i = interior(&m, 7, 7, 2);
        assert_eq!(i.iter().filter(|&&b| b).count(), 25);
        assert!(!i[0] && i[8]);
    }

    #[test]
    fn centroid_of_a_symmetric_spot() {
        let mut img = Image::new(9, 9);
        for y in 3..6 {
            for x in 2..5 {
                let i = (y * 9 + x) * 4;
                img.as_rgba_mut()[i..i + 4].copy_from_slice(&[255, 255, 255, 255]);
            }
        }
        let h = Highlight::find(&img).unwrap();
        let (x, y) = h.centroid;
        assert!((x - 3.5).abs() < 1e-12 && (y - 4.5).abs() < 1e-12);
        assert_eq!(h.peak, 1.0);
        assert_eq!(highlight_centroid(&Image::new(4, 4)), None);
    }
}
