//! The crease sheet: what splitting vertex normals at hard edges changes.
//!
//! Three columns of one mesh: Phong with the normals averaged over every
//! face around a vertex, Phong with them split at the crease angle, and
//! flat. The split render is the reference of the sheet, so the heat maps
//! show exactly what averaging rounds off (under the first column) and
//! what remains of the faceting that the split keeps away from smooth
//! parts (under flat).

use super::measure::{measure, Reference};
use super::run::{Comparison, ModeResult, COMPARE_FRAMES};
use super::sheet::sheet;
use crate::error::Result;
use crate::render::{RenderOptions, Renderer, Shading};
use crate::report::sheet::Sheet;
use crate::scene::Scene;

/// What the crease sheet measured.
#[derive(Debug, Clone)]
pub struct CreaseFigures {
    /// Vertices of the averaged mesh(es) and of the split one(s).
    pub vertices: (usize, usize),
    /// Pixels where averaged Phong and split Phong differ by more than one
    /// level.
    pub changed_px: usize,
    /// RMSE of averaged Phong against split Phong (levels).
    pub rmse: f64,
}

fn vertices(scene: &Scene) -> usize {
    scene.objects.iter().map(|o| o.mesh.positions().len()).sum()
}

/// Renders `smooth` (normals averaged) and `creased` (the same scene with
/// the normals split at `degrees`) and lays them out with flat shading of
/// `creased` as a sheet. `title` heads it, `notes` go into its footer.
pub fn crease_sheet(
    smooth: &Scene,
    creased: &Scene,
    degrees: f64,
    base: &RenderOptions,
    title: String,
    notes: Vec<String>,
) -> Result<(Sheet, CreaseFigures)> {
    let mut renderer = Renderer::new();
    let reference = Reference::phong(&mut renderer, creased, base, COMPARE_FRAMES)?;
    let phong = RenderOptions {
        shading: Shading::Phong,
        ..*base
    };
    let flat = RenderOptions {
        shading: Shading::Flat,
        ..*base
    };
    let averaged = measure(&mut renderer, smooth, &phong, &reference, COMPARE_FRAMES)?;
    let faceted = measure(&mut renderer, creased, &flat, &reference, COMPARE_FRAMES)?;
    let figures = CreaseFigures {
        vertices: (vertices(smooth), vertices(creased)),
        changed_px: averaged.error_map.iter().filter(|&&e| e > 1.0).count(),
        rmse: averaged.figures.rmse,
    };
    let result = |shading, m: super::measure::Measured| ModeResult {
        shading,
        image: m.image,
        frame_ms: m.timing.median_ms,
        figures: Some(m.figures),
        error_map: Some(m.error_map),
        below: None,
    };
    let c = Comparison {
        results: vec![
            result(Shading::Phong, averaged),
            result(Shading::Flat, faceted),
            ModeResult {
                shading: Shading::Phong,
                image: reference.image,
                frame_ms: reference.timing.median_ms,
                figures: None,
                error_map: None,
                below: None,
            },
        ],
        reference: Shading::Phong,
        triangles: creased
            .objects
            .iter()
            .map(|o| o.mesh.triangles().len())
            .sum(),
        highlights: reference.highlights,
        mark_below: false,
    };
    let mut notes = notes;
    notes.insert(
        0,
        format!(
            "The reference of this sheet is phong with vertex normals split at {degrees}°: faces around a vertex whose \
             normals differ by more than the angle across a shared edge get their own copy of it. Left: the same mesh \
             with every normal averaged, which rounds off the hard edges; middle: flat shading."
        ),
    );
    let mut s = sheet(&c, title, notes);
    let (v_smooth, v_split) = figures.vertices;
    let labels = [
        (
            "phong, averaged".to_string(),
            format!("{v_smooth} vertices"),
        ),
        ("flat".to_string(), format!("{v_split} vertices")),
        (
            format!("phong, crease {degrees}°"),
            format!("{v_split} vertices"),
        ),
    ];
    for (col, (title, line)) in s.columns.iter_mut().zip(labels) {
        col.title = title;
        col.subtitle.insert(1, line);
    }
    if let Some(col) = s.columns.first_mut() {
        col.figures.push((
            "changed > 1 level".into(),
            format!("{} px", figures.changed_px),
        ));
    }
    if let Some(col) = s.columns.last_mut() {
        col.note = Some("the split normals: the reference of this sheet".into());
    }
    Ok((s, figures))
}
