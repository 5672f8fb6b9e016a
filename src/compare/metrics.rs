//! Error figures against the reference (CONVENTIONS.md names): `rmse`,
//! `max_error`, `psnr`, `interior_rmse` in 8-bit sRGB levels, and
//! `coverage_px`, `highlight_px` in pixels.

use crate::image::Image;
use crate::shade::decode_srgb8;

/// The error figures of one image against a reference image.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Errors {
    /// Root-mean-square difference over all pixels and RGB channels, in levels.
    pub rmse: f64,
    /// Largest difference of any channel, in levels.
    pub max_error: u8,
    /// Peak signal-to-noise ratio `20·log10(255 / rmse)` in dB (infinite when equal).
    pub psnr: f64,
    /// RMSE over pixels at least [`INTERIOR_MARGIN`] pixels inside both
    /// silhouettes (the mode's and the reference's): shading error without
    /// silhouette error.
    pub interior_rmse: f64,
    /// The 99th percentile of the per-pixel error over the same interior
    /// pixels, in levels (sets a heat map scale that silhouettes don't swamp).
    pub interior_p99: f32,
    /// Pixels whose coverage (drawn or background) differs from the reference's.
    pub coverage_px: usize,
    /// Distance between the highlight centroids, in pixels; `None` when
    /// either image has no highlight (see [`highlight_centroid`]).
    pub highlight_px: Option<f64>,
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

/// The intensity-weighted centroid (window coordinates, pixel centres at
/// `+0.5`) of the pixels at or above 3/4 of the brightest, in a
/// specular-only image (black material, white lobe); `None` if it is black.
/// A tight threshold keeps the centroid near the peak: foreshortening makes
/// the lobe's tails lopsided on screen.
pub fn highlight_centroid(specular: &Image) -> Option<(f64, f64)> {
    let w = specular.width() as usize;
    let lin: Vec<f64> = specular
        .as_rgba()
        .chunks_exact(4)
        .map(|p| decode_srgb8(p[0].max(p[1]).max(p[2])))
        .collect();
    let peak = lin.iter().cloned().fold(0.0, f64::max);
    if peak <= 0.0 {
        return None;
    }
    let (mut sx, mut sy, mut sw) = (0.0, 0.0, 0.0);
    for (i, &v) in lin.iter().enumerate() {
        if v >= 0.75 * peak {
            sx += v * ((i % w) as f64 + 0.5);
            sy += v * ((i / w) as f64 + 0.5);
            sw += v;
        }
    }
    Some((sx / sw, sy / sw))
}

/// Everything needed to compare one mode with the reference.
pub struct Inputs<'a> {
    /// The mode's render.
    pub image: &'a Image,
    /// Its coverage mask (pixel centre covered).
    pub coverage: &'a [bool],
    /// Its specular-only render, if the material has a specular term.
    pub specular: Option<&'a Image>,
}

/// Computes every figure of `mode` against `reference`.
pub fn errors(mode: &Inputs, reference: &Inputs) -> Errors {
    let (w, h) = (reference.image.width(), reference.image.height());
    let rmse = rmse_where(mode.image, reference.image, |_| true);
    let max_error = error_levels(mode.image, reference.image)
        .into_iter()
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
    let highlight_px = match (mode.specular, reference.specular) {
        (Some(a), Some(b)) => match (highlight_centroid(a), highlight_centroid(b)) {
            (Some(p), Some(q)) => Some(((p.0 - q.0).powi(2) + (p.1 - q.1).powi(2)).sqrt()),
            _ => None,
        },
        _ => None,
    };
    let mut inner_levels: Vec<f32> = error_levels(mode.image, reference.image)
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
    Errors {
        interior_p99,
        rmse,
        max_error,
        psnr: if rmse == 0.0 {
            f64::INFINITY
        } else {
            20.0 * (255.0 / rmse).log10()
        },
        interior_rmse,
        coverage_px,
        highlight_px,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn figures_of_known_differences() {
        let a = Image::from_rgba(2, 1, vec![10, 10, 10, 255, 0, 0, 0, 255]).unwrap();
        let b = Image::from_rgba(2, 1, vec![13, 10, 10, 255, 0, 0, 0, 255]).unwrap();
        let cov = [true, false];
        let e = errors(
            &Inputs {
                image: &a,
                coverage: &cov,
                specular: None,
            },
            &Inputs {
                image: &b,
                coverage: &[true, true],
                specular: None,
            },
        );
        // One channel of six differs by 3: rmse = sqrt(9 / 6).
        assert!((e.rmse - 1.5f64.sqrt()).abs() < 1e-12);
        assert_eq!(e.max_error, 3);
        assert_eq!(e.coverage_px, 1);
        assert!((e.psnr - 20.0 * (255.0 / 1.5f64.sqrt()).log10()).abs() < 1e-9);
        assert_eq!(e.highlight_px, None);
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
        let (x, y) = highlight_centroid(&img).unwrap();
        assert!((x - 3.5).abs() < 1e-12 && (y - 4.5).abs() < 1e-12);
        assert_eq!(highlight_centroid(&Image::new(4, 4)), None);
    }
}
