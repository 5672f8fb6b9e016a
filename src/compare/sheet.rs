//! Turning a [`Comparison`] into a [`Sheet`]: labels, figures, the shared
//! error scale and the highlight inset.

use super::{Comparison, ModeResult};
use crate::render::Shading;
use crate::report::grouped;
use crate::report::sheet::{Column, ErrorMap, Inset, Sheet};

/// The heat maps' scale for an error `x` in levels (the sheet passes the
/// largest interior 99th percentile of its modes): rounded up to 1, 2 or 5
/// times a power of ten, at least 5 levels, so the colour bar has readable
/// ticks. The explore page scales its heat maps by the same rule.
pub fn nice_scale(x: f32) -> f32 {
    let x = x.max(4.0);
    let p = 10f32.powf(x.log10().floor());
    [1.0, 2.0, 5.0, 10.0]
        .into_iter()
        .map(|m| m * p)
        .find(|&v| v >= x)
        .unwrap_or(10.0 * p)
}

/// A peak ratio as the sheets show it: two decimals, "gone" at 0.
fn peak_text(p: f64) -> String {
    if p == 0.0 {
        "0 (gone)".into()
    } else {
        format!("{p:.2}")
    }
}

fn figures(r: &ModeResult) -> Vec<(String, String)> {
    let Some(e) = &r.figures else {
        return Vec::new();
    };
    let mut rows = vec![
        ("RMSE".into(), format!("{:.2}", e.rmse)),
        ("interior RMSE".into(), format!("{:.2}", e.interior_rmse)),
        ("max error".into(), format!("{}", e.max_error)),
        (
            "PSNR".into(),
            if e.psnr.is_finite() {
                format!("{:.1} dB", e.psnr)
            } else {
                "∞".into()
            },
        ),
    ];
    // One highlight figure per object: each object's own highlight against
    // its own in the reference.
    let several = e.highlights.len() > 1;
    for (k, h) in e.highlights.iter().enumerate() {
        let suffix = if several {
            format!(" {}", k + 1)
        } else {
            String::new()
        };
        let px = match (h.px, h.peak) {
            (Some(d), _) => format!("{d:.2} px"),
            (None, Some(_)) => "lost".into(),
            (None, None) => "n/a".into(),
        };
        rows.push((format!("highlight{suffix}"), px));
        if let Some(p) = h.peak {
            rows.push((format!("peak{suffix}"), peak_text(p)));
        }
    }
    rows.push(("coverage".into(), format!("{} px", grouped(e.coverage_px))));
    if let Some(b) = &r.below {
        let n = b.iter().filter(|&&x| x).count();
        rows.push(("below surface".into(), format!("{} px", grouped(n))));
    }
    rows
}

/// Magenta: the outline of the pixels whose reflection looks below their
/// triangle.
const BELOW_MARK: [u8; 4] = [255, 0, 255, 255];

/// `image` with the regions of `below` outlined: every pixel next to one
/// of them (4-neighbours) but not in one turns magenta, so the black
/// reflections themselves stay visible inside their outline.
fn outline(image: &crate::image::Image, below: &[bool]) -> crate::image::Image {
    let (w, h) = (image.width() as usize, image.height() as usize);
    let mut out = image.clone();
    if below.len() != w * h {
        return out;
    }
    let rgba = out.as_rgba_mut();
    for y in 0..h {
        for x in 0..w {
            if below[y * w + x] {
                continue;
            }
            let near = (x > 0 && below[y * w + x - 1])
                || (x + 1 < w && below[y * w + x + 1])
                || (y > 0 && below[(y - 1) * w + x])
                || (y + 1 < h && below[(y + 1) * w + x]);
            if near {
                rgba[4 * (y * w + x)..4 * (y * w + x) + 4].copy_from_slice(&BELOW_MARK);
            }
        }
    }
    out
}

/// Builds the sheet for a comparison. `title` heads it; `scene_notes`
/// describe the scene and go into the footer after the reading guide.
pub fn sheet(c: &Comparison, title: String, scene_notes: Vec<String>) -> Sheet {
    // The scale follows the interior (shading) errors: silhouette pixels are
    // off by the full range and would wash every map out; they saturate.
    let scale = nice_scale(
        c.results
            .iter()
            .filter_map(|r| r.figures.as_ref().map(|e| e.interior_p99))
            .fold(0.0, f32::max),
    );
    let (w, h) = c
        .results
        .first()
        .map(|r| (r.image.width(), r.image.height()))
        .unwrap_or((1, 1));
    let first = c.highlights.iter().flatten().next();
    let inset = first.map(|hl| {
        let (x, y) = hl.centroid;
        let size = (w.min(h) / 8).clamp(8, 96).min(w.min(h));
        let clamp = |v: f64, extent: u32| {
            (v - size as f64 / 2.0)
                .round()
                .clamp(0.0, (extent - size) as f64) as u32
        };
        Inset {
            x: clamp(x, w),
            y: clamp(y, h),
            size,
        }
    });
    let columns = c
        .results
        .iter()
        .map(|r| {
            let is_ref = r.figures.is_none();
            let note = if is_ref {
                Some(if r.shading == Shading::Reference {
                    "ground truth: the analytic surface, ray-cast, 4x4 samples".to_string()
                } else {
                    "reference = phong: the mesh has no analytic surface".to_string()
                })
            } else {
                None
            };
            Column {
                title: if is_ref && r.shading != Shading::Reference {
                    format!("{} (reference)", r.shading)
                } else {
                    r.shading.to_string()
                },
                subtitle: vec![
                    if r.shading == Shading::Reference {
                        "analytic surface".into()
                    } else {
                        format!("{} triangles", grouped(c.triangles))
                    },
                    format!("{:.2} ms / frame", r.frame_ms),
                ],
                image: match &r.below {
                    Some(b) if c.mark_below => outline(&r.image, b),
                    _ => r.image.clone(),
                },
                error: r.error_map.as_ref().map(|levels| ErrorMap {
                    width: w,
                    height: h,
                    levels: levels.clone(),
                }),
                figures: figures(r),
                note,
            }
        })
        .collect();
    let mut notes = vec![
        "How to read it: one column per shading mode. Top: the render. Middle: the highlight region, magnified. Bottom: \
         per-pixel error against the reference (largest RGB difference in 8-bit sRGB levels; colour bar at the right)."
            .to_string(),
        "RMSE, max error and PSNR cover the pixels that either image covers (the reference covers a pixel if any of its \
         samples hits); interior RMSE only pixels covered in both and at least 2 px inside either silhouette (shading \
         error without silhouette error); highlight: distance between the highlight centroids of the mode and the \
         reference (intensity-weighted, pixels within 3/4 of the peak of a specular-only render); peak: the mode's \
         specular peak over the reference's (1 = all there, 0 = gone); coverage: pixels covered by exactly one of the two."
            .to_string(),
    ];
    if c.results.iter().any(|r| r.below.is_some()) {
        notes.push(
            "Mirror: below surface counts the pixels whose reflected view direction (about the mode's shading normal) \
             points below the triangle they show, from the geometry; with --reflection-fix none their mirror term is \
             black and they are outlined in magenta, with geometric the direction is bent onto the triangle and none \
             are left. Gouraud reflects at the vertices only (0 by construction)."
                .to_string(),
        );
    }
    notes.extend(scene_notes);
    Sheet {
        title,
        notes,
        columns,
        error_scale: scale,
        inset,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scales() {
        assert_eq!(nice_scale(0.0), 5.0);
        assert_eq!(nice_scale(7.0), 10.0);
        assert_eq!(nice_scale(23.0), 50.0);
        assert_eq!(nice_scale(100.0), 100.0);
    }
}
