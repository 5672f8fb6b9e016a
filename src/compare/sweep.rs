//! `sweep`: run time against error over a series of meshes and modes.
//!
//! For every mesh × mode: the median frame time measured exactly as
//! `shadelab bench` measures it (same threads, warm-up and frame count)
//! and every figure against the reference. The reference is rendered once
//! per distinct analytic surface, not once per row: the ray-cast image
//! does not depend on the tessellation, and it is by far the slowest
//! image. Meshes without an analytic surface (OBJ files) are measured
//! against `phong` on the finest of them (the most triangles).

use super::measure::{is_analytic, measure, sampling_floor, Reference};
use super::metrics::Figures;
use super::timing::{FrameCount, Timing};
use crate::error::{Error, Result};
use crate::geometry::Surface;
use crate::image::Image;
use crate::render::{RenderOptions, Renderer, Shading};
use crate::report::plot::{
    mode_colour, mode_label_at, short_count, Arrange, Axis, Chart, Plot, Point, Series,
};
use crate::scene::Scene;

/// One mesh of a sweep: the scene with that mesh in every object.
#[derive(Debug, Clone)]
pub struct SweepMesh {
    /// The mesh as the user named it (`sphere:16x8`, `bunny.obj`).
    pub label: String,
    /// The vertex normals: `exact`, `from file`, or an estimate's weighting.
    pub vertex_normals: String,
    /// Phong tessellation levels applied to the mesh (0: none). Rows of
    /// different levels form their own curves on the plot.
    pub tessellate: u32,
    /// The scene.
    pub scene: Scene,
}

impl SweepMesh {
    /// Triangles in the scene.
    pub fn triangles(&self) -> usize {
        self.scene
            .objects
            .iter()
            .map(|o| o.mesh.triangles().len())
            .sum()
    }
}

/// One measured mesh × mode.
#[derive(Debug, Clone)]
pub struct SweepRow {
    /// The mesh's label.
    pub mesh: String,
    /// Its triangle count.
    pub triangles: usize,
    /// The mode.
    pub shading: Shading,
    /// The vertex normals (see [`SweepMesh::vertex_normals`]).
    pub vertex_normals: String,
    /// Phong tessellation levels (see [`SweepMesh::tessellate`]).
    pub tessellate: u32,
    /// Frame times.
    pub timing: Timing,
    /// Figures against the reference.
    pub figures: Figures,
    /// What the reference was (`analytic`, `phong on MESH`).
    pub reference: String,
    /// The mode's image, kept only when asked for (`--save-images`).
    pub image: Option<Image>,
}

impl SweepRow {
    /// The mesh as labels show it: its spec, and its tessellation if any.
    pub fn mesh_label(&self) -> String {
        match self.tessellate {
            0 => self.mesh.clone(),
            l => format!("{} tessellated {l}", self.mesh),
        }
    }
}

/// A finished sweep.
#[derive(Debug, Clone)]
pub struct Sweep {
    /// The rows in mesh order, then mode order.
    pub rows: Vec<SweepRow>,
    /// The references used, with their images and timings.
    pub references: Vec<Reference>,
    /// Per reference, its sampling floor (see [`sampling_floor`]).
    pub floors: Vec<Option<Figures>>,
    /// The size, threads and frame counts every row was measured with.
    pub options: RenderOptions,
    /// Warm-up and timed frames per row.
    pub count: FrameCount,
}

/// What to keep besides the figures.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Keep {
    /// Every row's image (for `--save-images`).
    pub images: bool,
}

/// The modes a sweep measures by default on `scene`: flat, gouraud,
/// phong, and exact where every mesh has an analytic surface.
pub fn default_sweep_modes(meshes: &[SweepMesh]) -> Vec<Shading> {
    let analytic = meshes.iter().all(|m| is_analytic(&m.scene));
    [
        Shading::Flat,
        Shading::Gouraud,
        Shading::Phong,
        Shading::Exact,
    ]
    .into_iter()
    .filter(|m| analytic || !m.needs_surface())
    .collect()
}

/// The analytic surfaces of a scene's objects, which (with everything
/// else the meshes of a sweep share) determine its ray-cast reference.
fn surfaces(scene: &Scene) -> Option<Vec<Surface>> {
    scene
        .objects
        .iter()
        .map(|o| o.mesh.surface().copied())
        .collect()
}

/// Measures every mesh × mode. `base` gives the size, culling, threads
/// and reference samples; `progress(done, total)` is called after each
/// image (references included).
pub fn sweep(
    meshes: &[SweepMesh],
    modes: &[Shading],
    base: &RenderOptions,
    count: FrameCount,
    keep: Keep,
    mut progress: impl FnMut(usize, usize, &str),
) -> Result<Sweep> {
    if meshes.is_empty() {
        return Err(Error::value("meshes", "at least one mesh is needed"));
    }
    if modes.is_empty() {
        return Err(Error::value("modes", "at least one mode is needed"));
    }
    if let Some(m) = modes.iter().find(|m| **m == Shading::Reference) {
        return Err(Error::value(
            "modes",
            format!("`{m}` is what the rows are measured against, not a row"),
        ));
    }
    for m in meshes {
        super::check_modes(&m.scene, modes)?;
    }
    // Which reference each mesh uses: its analytic surfaces, or the finest
    // mesh of those without.
    let finest = meshes
        .iter()
        .enumerate()
        .filter(|(_, m)| !is_analytic(&m.scene))
        .max_by_key(|(i, m)| (m.triangles(), std::cmp::Reverse(*i)))
        .map(|(i, _)| i);
    let mut keys: Vec<Option<Vec<Surface>>> = Vec::new();
    let mut which = Vec::with_capacity(meshes.len());
    for m in meshes {
        let key = surfaces(&m.scene);
        let at = match keys.iter().position(|k| *k == key) {
            Some(i) => i,
            None => {
                keys.push(key);
                keys.len() - 1
            }
        };
        which.push(at);
    }
    let total = keys.len() + meshes.len() * modes.len();
    let mut done = 0;
    let mut renderer = Renderer::new();
    let mut references = Vec::with_capacity(keys.len());
    let mut floors = Vec::with_capacity(keys.len());
    for key in &keys {
        let r = match key {
            Some(_) => {
                let m = &meshes[which.iter().position(|w| keys[*w] == *key).unwrap_or(0)];
                progress(done, total, "reference (analytic)");
                Reference::render(&mut renderer, &m.scene, base, count)?
            }
            None => {
                let m = &meshes[finest.unwrap_or(0)];
                progress(done, total, &format!("reference (phong on {})", m.label));
                Reference::phong(&mut renderer, &m.scene, base, count)?
            }
        };
        let m = match key {
            Some(_) => &meshes[which.iter().position(|w| keys[*w] == *key).unwrap_or(0)],
            None => &meshes[finest.unwrap_or(0)],
        };
        floors.push(sampling_floor(&mut renderer, &m.scene, base, &r)?);
        references.push(r);
        done += 1;
    }
    let mut rows = Vec::with_capacity(meshes.len() * modes.len());
    for (m, &r) in meshes.iter().zip(&which) {
        let reference = &references[r];
        for &shading in modes {
            progress(done, total, &format!("{} {shading}", m.label));
            let opts = RenderOptions { shading, ..*base };
            let measured = measure(&mut renderer, &m.scene, &opts, reference, count)?;
            rows.push(SweepRow {
                mesh: m.label.clone(),
                triangles: m.triangles(),
                shading,
                vertex_normals: m.vertex_normals.clone(),
                tessellate: m.tessellate,
                timing: measured.timing,
                figures: measured.figures,
                reference: reference.label.clone(),
                image: keep.images.then_some(measured.image),
            });
            done += 1;
        }
    }
    progress(done, total, "done");
    Ok(Sweep {
        rows,
        references,
        floors,
        options: *base,
        count,
    })
}

/// Which points lie on the Pareto front of (time, error): a point is on
/// it when no other point is at least as fast and at least as accurate
/// and strictly better in one of the two. Equal points are all on it.
/// Points with a NaN coordinate are never on it and beat nothing.
pub fn pareto_front(points: &[(f64, f64)]) -> Vec<bool> {
    // Sort by time, then error; sweep keeping the best error so far. A
    // point is dominated exactly when an earlier point (faster, or as fast
    // with less error) has an error at most its own, with one of the two
    // strictly smaller.
    let mut order: Vec<usize> = (0..points.len())
        .filter(|&i| !points[i].0.is_nan() && !points[i].1.is_nan())
        .collect();
    order.sort_by(|&a, &b| {
        points[a]
            .0
            .total_cmp(&points[b].0)
            .then(points[a].1.total_cmp(&points[b].1))
    });
    let mut on = vec![false; points.len()];
    let mut best: Option<(f64, f64)> = None; // the point with the least error so far
    for i in order {
        let p = points[i];
        let dominated = best.is_some_and(|b| b.1 < p.1 || (b.1 == p.1 && b.0 < p.0));
        if !dominated {
            on[i] = true;
            if best.is_none_or(|b| p.1 < b.1 || (p.1 == b.1 && p.0 < b.0)) {
                best = Some(p);
            }
        }
    }
    on
}

impl Sweep {
    /// The Pareto front over every row's (median frame time, RMSE).
    pub fn front(&self) -> Vec<bool> {
        let pts: Vec<(f64, f64)> = self
            .rows
            .iter()
            .map(|r| (r.timing.median_ms, r.figures.rmse))
            .collect();
        pareto_front(&pts)
    }

    /// The fastest row whose RMSE is at most `target` levels, if any.
    pub fn cheapest(&self, target: f64) -> Option<&SweepRow> {
        self.cheapest_by(target, |f| f.rmse)
    }

    /// The fastest row whose figure `pick` is at most `target`, if any.
    pub fn cheapest_by(&self, target: f64, pick: impl Fn(&Figures) -> f64) -> Option<&SweepRow> {
        self.rows
            .iter()
            .filter(|r| pick(&r.figures) <= target)
            .min_by(|a, b| a.timing.median_ms.total_cmp(&b.timing.median_ms))
    }

    /// The rows as CSV, one per mesh × mode, with a header line. Columns:
    /// `mesh, triangles, shading, vertex_normals, frame_ms, frame_ms_min,
    /// rmse, max_error, psnr, interior_rmse, coverage_px, highlight_px,
    /// highlight_peak, reference, threads, frames, warmup, width, height,
    /// highlight_px_per_object, highlight_peak_per_object, tessellate`. Empty
    /// `highlight_px`: the highlight is lost (or there is none); for
    /// several objects it is the worst object's, and the per-object
    /// columns list each, separated by `;`.
    pub fn to_csv(&self) -> String {
        let mut out = String::from(
            "mesh,triangles,shading,vertex_normals,frame_ms,frame_ms_min,rmse,max_error,psnr,\
             interior_rmse,coverage_px,highlight_px,highlight_peak,reference,threads,frames,warmup,\
             width,height,highlight_px_per_object,highlight_peak_per_object,tessellate\n",
        );
        let o = &self.options;
        for r in &self.rows {
            let f = &r.figures;
            let opt = |v: Option<f64>, digits: usize| {
                v.map_or(String::new(), |v| format!("{v:.digits$}"))
            };
            let per = |get: &dyn Fn(&super::metrics::HighlightFigures) -> Option<f64>| {
                f.highlights
                    .iter()
                    .map(|h| opt(get(h), 4))
                    .collect::<Vec<_>>()
                    .join(";")
            };
            let fields = [
                csv_field(&r.mesh),
                r.triangles.to_string(),
                r.shading.to_string(),
                csv_field(&r.vertex_normals),
                format!("{:.4}", r.timing.median_ms),
                format!("{:.4}", r.timing.min_ms),
                format!("{:.4}", f.rmse),
                f.max_error.to_string(),
                if f.psnr.is_finite() {
                    format!("{:.3}", f.psnr)
                } else {
                    "inf".into()
                },
                format!("{:.4}", f.interior_rmse),
                f.coverage_px.to_string(),
                opt(f.highlight_px(), 4),
                opt(f.highlight_peak(), 4),
                csv_field(&r.reference),
                o.thread_count().to_string(),
                self.count.frames.to_string(),
                self.count.warmup.to_string(),
                o.width.to_string(),
                o.height.to_string(),
                per(&|h| h.px),
                per(&|h| h.peak),
                r.tessellate.to_string(),
            ];
            out.push_str(&fields.join(","));
            out.push('\n');
        }
        out
    }
}

impl Sweep {
    /// The time-against-error chart: RMSE over median frame time, both
    /// logarithmic, one curve per mode through its meshes, each point
    /// labelled with its triangle count, the Pareto front ringed. Rows
    /// with an RMSE of 0 (the reference itself, for OBJ series) cannot be
    /// drawn on a log axis and are left out, with a note.
    pub fn plot(&self, title: String) -> Plot {
        // One curve per mode and tessellation level.
        let mut curves: Vec<(Shading, u32)> = Vec::new();
        for r in &self.rows {
            if !curves.contains(&(r.shading, r.tessellate)) {
                curves.push((r.shading, r.tessellate));
            }
        }
        let chart =
            |caption: &str, y_label: &str, pick: &dyn Fn(&SweepRow) -> f64, floor: Option<f64>| {
                let series = curves
                    .iter()
                    .map(|&(m, levels)| {
                        let name = m.name();
                        Series {
                            name: curve_name(m, levels),
                            colour: curve_colour(name, levels),
                            points: self
                                .rows
                                .iter()
                                .filter(|r| r.shading == m && r.tessellate == levels)
                                .map(|r| Point {
                                    x: r.timing.median_ms,
                                    y: pick(r),
                                    label: Some(short_count(r.triangles)),
                                })
                                .collect(),
                            line: true,
                            markers: true,
                            label_at: mode_label_at(name),
                        }
                    })
                    .collect();
                let pts: Vec<(f64, f64)> = self
                    .rows
                    .iter()
                    .map(|r| (r.timing.median_ms, pick(r)))
                    .collect();
                let front = pts
                    .iter()
                    .zip(pareto_front(&pts))
                    .filter(|(p, on)| *on && p.1 > 0.0)
                    .map(|(p, _)| *p)
                    .collect();
                Chart {
                    caption: caption.into(),
                    x: Axis {
                        label: "frame time (ms, log scale)".into(),
                        log: true,
                    },
                    y: Axis {
                        label: y_label.into(),
                        log: true,
                    },
                    series,
                    front: Some(("Pareto front".into(), front)),
                    levels: floor
                        .filter(|f| *f > 0.0)
                        .map(|f| ("sampling floor".to_string(), f, [120, 120, 120]))
                        .into_iter()
                        .collect(),
                    legend: true,
                }
            };
        let floor =
            |pick: fn(&Figures) -> f64| self.floors.iter().flatten().map(pick).reduce(f64::max);
        let o = &self.options;
        let refs: Vec<&str> = self.references.iter().map(|r| r.label.as_str()).collect();
        let mut notes = vec![
            "Each point is one mesh in one mode, labelled with its triangle count; ringed points are the Pareto front: \
             no other point is both faster and more accurate. RMSE: per channel, over the pixels either image covers; \
             interior RMSE: over pixels covered in both and 2 px inside both silhouettes (shading error alone)."
                .to_string(),
        ];
        if let Some(f) = floor(|f| f.rmse) {
            notes.push(format!(
                "Sampling floor ({f:.2} levels RMSE): the true surface ray-cast once per pixel centre, as the rasterizer \
                 samples, against the {0}x{0}-sample reference: the error of exact geometry without anti-aliasing, all of it \
                 in the silhouette pixels, which the reference blends with the background. A mesh near it is limited by \
                 aliasing, not shading (one slightly larger than the surface can even score a little lower).",
                o.reference_samples
            ));
        }
        let zero: Vec<String> = self
            .rows
            .iter()
            .filter(|r| r.figures.rmse == 0.0)
            .map(|r| format!("{} {}", r.mesh_label(), r.shading))
            .collect();
        if !zero.is_empty() {
            notes.push(format!(
                "Not drawn (RMSE 0, the reference itself): {}.",
                zero.join(", ")
            ));
        }
        Plot {
            title,
            subtitle: vec![format!(
                "{}x{}, median of {} frames after {} warm-up on {} thread(s), against {}",
                o.width,
                o.height,
                self.count.frames,
                self.count.warmup,
                o.thread_count(),
                if refs == ["analytic"] {
                    format!(
                        "the analytic surface (ray-cast, {0}x{0} samples per pixel)",
                        o.reference_samples
                    )
                } else {
                    refs.join("; ")
                }
            )],
            charts: vec![
                chart(
                    "Error against time",
                    "RMSE (8-bit sRGB levels, log scale)",
                    &|r| r.figures.rmse,
                    floor(|f| f.rmse),
                ),
                chart(
                    "Shading error against time (silhouettes left out)",
                    "interior RMSE (levels, log scale)",
                    &|r| r.figures.interior_rmse,
                    floor(|f| f.interior_rmse),
                ),
            ],
            arrange: Arrange::Row,
            notes,
        }
    }
}

/// A curve's legend name: the mode, and its tessellation if any.
fn curve_name(m: Shading, levels: u32) -> String {
    match levels {
        0 => m.name().into(),
        l => format!("{} + tessellate {l}", m.name()),
    }
}

/// A curve's colour: the mode's, darkened for a tessellated series so the
/// two curves of one mode read as a pair.
fn curve_colour(mode: &str, levels: u32) -> [u8; 3] {
    let c = mode_colour(mode);
    if levels == 0 {
        c
    } else {
        c.map(|v| (v as u32 * 11 / 20) as u8)
    }
}

/// A CSV field, quoted when it holds a comma, a quote or a line break.
pub fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// The definition, checked pair by pair.
    fn dominated(points: &[(f64, f64)], i: usize) -> bool {
        let p = points[i];
        points
            .iter()
            .enumerate()
            .any(|(j, q)| j != i && q.0 <= p.0 && q.1 <= p.1 && (q.0 < p.0 || q.1 < p.1))
    }

    #[test]
    fn front_of_a_small_set() {
        let pts = [
            (1.0, 5.0),
            (2.0, 3.0),
            (3.0, 4.0),
            (4.0, 1.0),
            (2.0, 3.0),
            (0.5, 9.0),
        ];
        assert_eq!(
            pareto_front(&pts),
            vec![true, true, false, true, true, true]
        );
        assert!(pareto_front(&[]).is_empty());
        assert_eq!(
            pareto_front(&[(1.0, f64::NAN), (2.0, 2.0)]),
            vec![false, true]
        );
    }

    proptest! {
        #[test]
        fn front_matches_the_definition(
            pts in proptest::collection::vec((0u8..20, 0u8..20), 0..40)
        ) {
            // Small integer grids make ties (equal times, equal errors) common.
            let pts: Vec<(f64, f64)> = pts.into_iter().map(|(a, b)| (a as f64, b as f64)).collect();
            let on = pareto_front(&pts);
            for (i, &o) in on.iter().enumerate() {
                prop_assert_eq!(o, !dominated(&pts, i), "point {} {:?}", i, pts[i]);
            }
        }

        #[test]
        fn front_matches_the_definition_on_reals(
            pts in proptest::collection::vec((1e-3f64..1e3, 1e-2f64..1e2), 1..60)
        ) {
            let on = pareto_front(&pts);
            for (i, &o) in on.iter().enumerate() {
                prop_assert_eq!(o, !dominated(&pts, i));
            }
            // Something is always on the front: the fastest of the most accurate.
            prop_assert!(on.iter().any(|&b| b));
        }
    }

    #[test]
    fn csv_fields_are_quoted_when_needed() {
        assert_eq!(csv_field("sphere:16x8"), "sphere:16x8");
        assert_eq!(csv_field("a,b.obj"), "\"a,b.obj\"");
        assert_eq!(csv_field("say \"hi\""), "\"say \"\"hi\"\"\"");
    }
}
