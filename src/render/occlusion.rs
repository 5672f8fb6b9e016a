//! Whole objects hidden behind the nearest one.
//!
//! The nearest object (by bounding-sphere centre) is set up and its depth
//! rasterized first, then reduced to a coarse bound: per cell of
//! [`CELL`]×[`CELL`] pixels, the farthest depth it left. Another object is then
//! skipped, with no vertex or triangle work at all, when every block its
//! bounding sphere can reach already holds something nearer than the
//! sphere's nearest point. The margins cover the `f32` rounding of the
//! vertex stage, so a skipped object could not have won a single pixel.
//!
//! Inside one mesh, the same for its setup chunks: the box of each chunk's
//! vertices, projected ([`Lens::project_box`]), against the depth of the
//! nearest chunks (a mesh of ten spheres, the farthest first, costs about
//! one sphere).
//!
//! Depths are those of the depth keys ([`DepthKey`]): larger is nearer.

use glam::{DMat4, DVec3};

use super::bands::BAND_ROWS;
use super::frame::depth::DepthKey;
use crate::scene::Camera;

/// Columns per block of the per-band depth bound of the band loop.
pub(crate) const BLOCK: usize = 8;

/// Side of a cell of the object bound, in pixels (a band holds
/// `BAND_ROWS / CELL` rows of cells).
pub(crate) const CELL: usize = 8;
/// Rows of cells per band.
pub(crate) const CELL_ROWS_PER_BAND: usize = BAND_ROWS / CELL;
const _: () = assert!(CELL == BLOCK && BAND_ROWS.is_multiple_of(CELL));

/// The most a triangle's pixel depth can rise above its largest vertex
/// depth by rounding, relative to that depth: triangles whose plane could
/// round by more (steep ones) clamp their pixel depths instead. A
/// triangle's bound is its largest vertex depth raised by twice this (the
/// second for the bound's own rounding).
pub(crate) const Z_SLACK: f32 = 1e-5;

/// Relative error bound of the vertex stage's `f32` clip coordinates,
/// with a factor of two to spare: a few roundings of products and sums of
/// entries of the model-view-projection matrix and a vertex.
const CLIP_EPSILON: f64 = 1e-6;

/// The farthest depth per cell, 0 (the farthest there is) where not
/// drawn: there nothing is hidden.
pub(crate) struct DepthBound {
    /// Cells per row of cells.
    cols: usize,
    far: Vec<f32>,
}

impl DepthBound {
    /// An unbounded grid for a `width`×`height` frame.
    pub fn new(width: usize, height: usize) -> Self {
        let cols = width.div_ceil(CELL);
        let bands = height.div_ceil(BAND_ROWS);
        DepthBound {
            cols,
            far: vec![0.0; cols * CELL_ROWS_PER_BAND * bands],
        }
    }

    /// Cells per row of cells.
    pub fn cols(&self) -> usize {
        self.cols
    }

    /// Every band's rows of cells, row by row, `cols` a row.
    pub fn cells(&self) -> &[f32] {
        &self.far
    }

    /// Each band's rows of cells (row by row), to fill.
    pub fn bands_mut(&mut self) -> std::slice::ChunksMut<'_, f32> {
        self.far.chunks_mut(self.cols * CELL_ROWS_PER_BAND)
    }
}

/// A bounding sphere as the camera sees it.
pub(crate) struct Projected {
    /// Inclusive pixel box `[x0, y0, x1, y1]`, clamped to the viewport;
    /// empty (`x0 > x1` or `y0 > y1`) when off screen.
    pub rect: [i32; 4],
    /// No fragment of the object can be nearer than this depth.
    near: f32,
    /// Unit view-space direction to the centre.
    dir: DVec3,
    /// Half-angle of the cone from the eye that holds every fragment,
    /// margins included, before a block's own size is added.
    angle: f64,
}

/// The camera's view and projection, in `f64`, for bounding spheres.
pub(crate) struct Lens {
    view: DMat4,
    proj: DMat4,
    near: f64,
    width: f64,
    height: f64,
    /// View-plane units (at distance 1) per pixel.
    pixel: f64,
}

impl Lens {
    /// The lens of `cam` for a `width`×`height` viewport.
    pub fn new(cam: &Camera, width: u32, height: u32) -> Self {
        let proj = cam.projection(width as f64 / height as f64);
        Lens {
            view: cam.view(),
            proj,
            near: cam.near,
            width: width as f64,
            height: height as f64,
            pixel: 2.0 / (height as f64 * proj.y_axis.y),
        }
    }

    /// Where a world sphere `(centre, radius)` can draw, or `None` if it
    /// reaches the near plane. `mvp_norm` (Frobenius norm of the object's
    /// `f32` model-view-projection) and `extent` (radius about the object
    /// origin holding its vertices) size the rounding margin.
    pub fn project(
        &self,
        (centre, radius): (DVec3, f64),
        mvp_norm: f64,
        extent: f64,
    ) -> Option<Projected> {
        let c = self.view.transform_point3(centre);
        let (near, err) = self.near_bound(-c.z - radius, mvp_norm, extent)?;
        // The box of the projected corners of the sphere's view-aligned
        // cube holds its projection.
        let cube: [DVec3; 8] = std::array::from_fn(|k| {
            let s = |bit: usize| if k & bit == 0 { -radius } else { radius };
            c + DVec3::new(s(1), s(2), s(4))
        });
        let margin = self.margin(err);
        Some(Projected {
            rect: self.rect(&cube, margin),
            near,
            dir: c / c.length(),
            angle: (radius / c.length()).asin() + margin * self.pixel,
        })
    }

    /// Where the world points `corners`, those of a box (under any affine
    /// map) holding every vertex of some triangles, can draw, or `None` if
    /// one is at the near plane or before it. `mvp_norm` and `extent` are
    /// as for [`project`](Self::project). The box's projection lies in the
    /// box of its projected corners (all beyond the near plane, the
    /// projection maps segments to segments): that rectangle, with its
    /// margin, is where it can draw, and no cone limits it.
    pub fn project_box(
        &self,
        corners: &[DVec3; 8],
        mvp_norm: f64,
        extent: f64,
    ) -> Option<Projected> {
        let view = corners.map(|p| self.view.transform_point3(p));
        if !view.iter().all(|c| c.is_finite()) {
            return None;
        }
        let nearest = view.iter().map(|c| -c.z).fold(f64::INFINITY, f64::min);
        let (near, err) = self.near_bound(nearest, mvp_norm, extent)?;
        Some(Projected {
            rect: self.rect(&view, self.margin(err)),
            near,
            dir: DVec3::NEG_Z,
            angle: std::f64::consts::PI,
        })
    }

    /// For view points no nearer than `nearest` along the view axis, of an
    /// object whose `f32` model-view-projection has the Frobenius norm
    /// `mvp_norm` and whose vertices lie within `extent` of its origin: a
    /// depth that none of its fragments can exceed, and the relative error
    /// of its vertices' window coordinates. `None` at or before the near
    /// plane, or where the error is not small.
    fn near_bound(&self, nearest: f64, mvp_norm: f64, extent: f64) -> Option<(f32, f64)> {
        if nearest.is_nan() || nearest <= self.near {
            return None;
        }
        // Relative error of the vertices' window coordinates (x, y, z):
        // clip coordinates err by CLIP_EPSILON·|M|·(|p| + 1), and dividing
        // by w ≥ `nearest` spreads it over the window.
        let err = CLIP_EPSILON * mvp_norm * (extent + 1.0) / nearest;
        if !err.is_finite() || err >= 0.5 {
            return None;
        }
        // The depth of the nearest point, raised by the vertices' error (a
        // vertex's w may be low by `err` of it), the triangles' bounds
        // (`1 + 2·Z_SLACK`), the vertex stage's and this bound's own `f32`
        // roundings (a few parts in 10⁷).
        let d = DepthKey::depth_at(self.near, nearest);
        let near = (d / (1.0 - err) * (1.0 + 3.0 * Z_SLACK as f64 + 1e-6)) as f32;
        Some((near, err))
    }

    /// The rounding margin, in pixels, for a relative error `err`.
    fn margin(&self, err: f64) -> f64 {
        1.0 + err * self.width.max(self.height)
    }

    /// The pixel box of the projections of view points (all beyond the
    /// near plane), widened by `margin` and clamped to the viewport.
    fn rect(&self, points: &[DVec3; 8], margin: f64) -> [i32; 4] {
        let (mut lo, mut hi) = (glam::DVec2::INFINITY, glam::DVec2::NEG_INFINITY);
        for p in points {
            let q = self.proj.project_point3(*p);
            let w = glam::DVec2::new(
                (q.x + 1.0) * 0.5 * self.width,
                (1.0 - q.y) * 0.5 * self.height,
            );
            (lo, hi) = (lo.min(w), hi.max(w));
        }
        let clamp = |v: f64, size: f64| v.clamp(-1.0, size) as i32;
        let rect = [
            clamp((lo.x - margin).floor(), self.width),
            clamp((lo.y - margin).floor(), self.height),
            clamp((hi.x + margin).floor(), self.width - 1.0),
            clamp((hi.y + margin).floor(), self.height - 1.0),
        ];
        [rect[0].max(0), rect[1].max(0), rect[2], rect[3]]
    }

    /// Whether every block that the sphere `p` can reach is already nearer
    /// than it in `bound`.
    pub fn hidden(&self, p: &Projected, bound: &DepthBound) -> bool {
        let [x0, y0, x1, y1] = p.rect;
        if x0 > x1 || y0 > y1 {
            return true;
        }
        // A ray through any pixel of a cell is within this angle of the
        // ray through its centre (angles are at most chords on the view
        // plane at distance 1).
        let half = std::f64::consts::FRAC_1_SQRT_2 * CELL as f64;
        let reach = p.angle + half * self.pixel;
        let cos_reach = if reach >= std::f64::consts::PI {
            -1.0
        } else {
            reach.cos()
        };
        let (w, h) = (self.width, self.height);
        for cy in y0 as usize / CELL..=y1 as usize / CELL {
            let row = &bound.far[cy * bound.cols..(cy + 1) * bound.cols];
            for (cx, &far) in row
                .iter()
                .enumerate()
                .take(x1 as usize / CELL + 1)
                .skip(x0 as usize / CELL)
            {
                if far > p.near {
                    // Nearer than the sphere can be: hidden there.
                    continue;
                }
                let cx = ((cx * CELL) as f64 + 0.5 * CELL as f64).min(w);
                let cy = ((cy * CELL) as f64 + 0.5 * CELL as f64).min(h);
                let ray = DVec3::new(
                    (cx - 0.5 * w) * self.pixel,
                    (0.5 * h - cy) * self.pixel,
                    -1.0,
                );
                if ray.dot(p.dir) >= cos_reach * ray.length() {
                    return false;
                }
            }
        }
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn lens() -> (Lens, Camera) {
        let cam = Camera::default();
        (Lens::new(&cam, 320, 240), cam)
    }

    #[test]
    fn the_box_holds_the_projected_sphere() {
        let (lens, cam) = lens();
        let vp = cam.projection(320.0 / 240.0) * cam.view();
        let (c, r) = (DVec3::new(0.4, -0.3, -1.0), 0.7);
        let p = lens.project((c, r), 1.0, 0.0).unwrap();
        // Points of the sphere land inside the box and inside the cone.
        for i in 0..64 {
            for j in 0..32 {
                let (a, b) = (
                    i as f64 / 64.0 * std::f64::consts::TAU,
                    j as f64 / 31.0 * std::f64::consts::PI,
                );
                let q = c + r * DVec3::new(b.sin() * a.cos(), b.sin() * a.sin(), b.cos());
                let s = vp.project_point3(q);
                let (x, y) = ((s.x + 1.0) * 160.0, (1.0 - s.y) * 120.0);
                assert!(x >= p.rect[0] as f64 && x <= p.rect[2] as f64 + 1.0);
                assert!(y >= p.rect[1] as f64 && y <= p.rect[3] as f64 + 1.0);
                let v = lens.view.transform_point3(q);
                assert!(v.normalize().dot(p.dir) >= p.angle.cos() - 1e-12);
                let d = cam.near / -v.z;
                assert!(d <= p.near as f64, "{d} > {}", p.near);
            }
        }
    }

    /// Points of a turned and sheared box land inside the rectangle of
    /// its corners, no nearer than its bound; a box reaching the near
    /// plane is not projected.
    #[test]
    fn the_rectangle_holds_the_projected_box() {
        let (lens, cam) = lens();
        let vp = cam.projection(320.0 / 240.0) * cam.view();
        let mut rng = crate::test_rng::XorShift::new(0x5851_f42d_4c95_7f2d);
        let mut rnd = move || rng.unit_f64();
        let mut tested = 0;
        for _ in 0..200 {
            let m = glam::DAffine3::from_mat3_translation(
                glam::DMat3::from_cols_array(&std::array::from_fn(|_| rnd() - 0.5)),
                DVec3::new(rnd() - 0.5, rnd() - 0.5, -2.0 * rnd()),
            );
            let lo = DVec3::new(rnd(), rnd(), rnd()) - 0.5;
            let hi = lo + DVec3::new(rnd(), rnd(), rnd());
            let at = |t: DVec3| m.transform_point3(lo + (hi - lo) * t);
            let corners: [DVec3; 8] = std::array::from_fn(|k| {
                let b = |bit: usize| if k & bit == 0 { 0.0 } else { 1.0 };
                at(DVec3::new(b(1), b(2), b(4)))
            });
            let Some(p) = lens.project_box(&corners, 1.0, 0.0) else {
                // Only where some point is at or before the near plane.
                let w = corners.map(|c| -lens.view.transform_point3(c).z);
                assert!(w.iter().any(|&w| w <= cam.near));
                continue;
            };
            tested += 1;
            for _ in 0..64 {
                let q = at(DVec3::new(rnd(), rnd(), rnd()));
                let s = vp.project_point3(q);
                let (x, y) = ((s.x + 1.0) * 160.0, (1.0 - s.y) * 120.0);
                if (0.0..320.0).contains(&x) && (0.0..240.0).contains(&y) {
                    assert!(x >= p.rect[0] as f64 && x <= p.rect[2] as f64 + 1.0);
                    assert!(y >= p.rect[1] as f64 && y <= p.rect[3] as f64 + 1.0);
                }
                let d = cam.near / -lens.view.transform_point3(q).z;
                assert!(d <= p.near as f64, "{d} > {}", p.near);
            }
        }
        assert!(tested > 100, "{tested}");
    }

    #[test]
    fn spheres_at_the_near_plane_are_not_projected() {
        let (lens, _) = lens();
        assert!(lens
            .project((DVec3::new(0.0, 0.0, 2.5), 0.45), 1.0, 0.0)
            .is_none());
        assert!(lens
            .project((DVec3::new(0.0, 0.0, 9.0), 1.0), 1.0, 0.0)
            .is_none());
        assert!(lens.project((DVec3::ZERO, f64::NAN), 1.0, 0.0).is_none());
    }

    #[test]
    fn only_a_nearer_bound_over_the_whole_reach_hides() {
        let (lens, _) = lens();
        let p = lens
            .project((DVec3::new(0.0, 0.0, -2.0), 0.5), 1.0, 0.0)
            .unwrap();
        let mut bound = DepthBound::new(320, 240);
        assert!(!lens.hidden(&p, &bound), "nothing drawn hides nothing");
        for f in &mut bound.far {
            *f = p.near * 1.001;
        }
        assert!(lens.hidden(&p, &bound));
        // One cell near the centre left open is enough to draw in.
        let centre = 120 / CELL * bound.cols + 160 / CELL;
        bound.far[centre] = p.near;
        assert!(!lens.hidden(&p, &bound));
        // A cell far outside the sphere's reach does not matter.
        bound.far[centre] = 1.0;
        bound.far[0] = 0.0;
        assert!(lens.hidden(&p, &bound));
    }
}
