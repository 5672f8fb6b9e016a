//! Which objects a tile of the image can see: most of a frame is
//! background, and a tile whose rays provably miss an object's bounds
//! casts no ray at it.
//!
//! Two tests, both conservative (they may keep an object that the tile
//! misses, never drop one it hits):
//! - a window rectangle: the projection of the object's bounding box,
//!   when the box lies wholly in front of the eye (a box is the convex
//!   hull of its corners, and so is its central projection);
//! - a cone: in object space, the tile's rays lie in a cone about their
//!   mean direction that holds its four corner rays (every ray of the
//!   tile is a positive combination of those, and an affine map keeps
//!   that); it misses the bounding sphere when the angle from its axis
//!   to the sphere's centre exceeds its half-angle plus the sphere's
//!   angular radius.
//!
//! Both bound the exact rays through the tile; margins far above the
//! rounding of the computed rays (relative 10⁻⁹, and a pixel) cover the
//! difference.

use glam::{DMat3, DVec3};

use super::RayCaster;

/// Per object of the scene, its bounds as the tiles see them.
pub(super) struct Bounds {
    objects: Vec<ObjectBounds>,
}

struct ObjectBounds {
    /// Window rectangle `[x0, x1] × [y0, y1]` (pixels) that every ray
    /// meeting the object passes through; infinite when unknown.
    rect: [f64; 4],
    /// The bounding sphere as seen from the eye, unless the eye is in it.
    cone: Option<Cone>,
}

/// What the cone test needs of an object.
struct Cone {
    /// World to object directions.
    matrix: DMat3,
    /// Unit direction from the eye to the centre, in object space.
    centre: DVec3,
    /// Cosine and sine of the sphere's angular radius.
    cos: f64,
    sin: f64,
}

impl Bounds {
    pub(super) fn new(caster: &RayCaster) -> Self {
        let objects = caster
            .targets
            .iter()
            .map(|t| {
                let (half, radius) = t.surface.bounds();
                // Rounding of the computed rays, relative to the distances
                // they cover (10⁷ times the rounding of f64).
                let slack = 1e-9 * (t.eye.length() + radius);
                ObjectBounds {
                    rect: window_rect(caster, t, half + DVec3::splat(slack)),
                    cone: cone(t.eye, radius + slack, t.world_to_object.matrix3),
                }
            })
            .collect();
        Bounds { objects }
    }

    /// The objects that the rays through the window rectangle
    /// `[x0, x1] × [y0, y1]` may hit, in scene order, into `out`.
    pub(super) fn candidates(
        &self,
        caster: &RayCaster,
        [x0, y0, x1, y1]: [f64; 4],
        out: &mut Vec<usize>,
    ) {
        out.clear();
        let corners = [(x0, y0), (x1, y0), (x0, y1), (x1, y1)].map(|(x, y)| caster.direction(x, y));
        for (k, b) in self.objects.iter().enumerate() {
            let [rx0, ry0, rx1, ry1] = b.rect;
            if x1 < rx0 || x0 > rx1 || y1 < ry0 || y0 > ry1 {
                continue;
            }
            if b.cone.as_ref().is_some_and(|c| c.misses(&corners)) {
                continue;
            }
            out.push(k);
        }
    }
}

/// The window rectangle of the object's box `|p| ≤ half` (object space),
/// a pixel wider on every side; the whole plane when a corner is not in
/// front of the eye.
fn window_rect(caster: &RayCaster, t: &super::Target, half: DVec3) -> [f64; 4] {
    let all = [
        f64::NEG_INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::INFINITY,
    ];
    let (right, up, fwd) = caster.basis;
    let (w, h) = caster.size;
    let mut r = [
        f64::INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::NEG_INFINITY,
    ];
    for i in 0..8 {
        let s = |bit: usize| if i & bit == 0 { -1.0 } else { 1.0 };
        let corner = DVec3::new(s(1) * half.x, s(2) * half.y, s(4) * half.z);
        let rel = t.model.transform_point3(corner) - caster.eye;
        let depth = rel.dot(fwd);
        let in_front = depth > 1e-6 * rel.length();
        if !in_front {
            return all;
        }
        let x = (rel.dot(right) / (depth * caster.tan * caster.aspect) + 1.0) * 0.5 * w;
        let y = (1.0 - rel.dot(up) / (depth * caster.tan)) * 0.5 * h;
        if !(x.is_finite() && y.is_finite()) {
            return all;
        }
        r = [r[0].min(x), r[1].min(y), r[2].max(x), r[3].max(y)];
    }
    [r[0] - 1.0, r[1] - 1.0, r[2] + 1.0, r[3] + 1.0]
}

/// The cone test's view of the sphere of `radius` about the object's
/// origin from the object-space eye `o`; `None` when the eye is in it (or
/// the numbers are not usable).
fn cone(o: DVec3, radius: f64, matrix: DMat3) -> Option<Cone> {
    let dist = o.length();
    if !(dist > radius * (1.0 + 1e-6) && radius >= 0.0 && dist.is_finite()) {
        return None;
    }
    let sin = radius / dist;
    Some(Cone {
        matrix,
        centre: -o / dist,
        cos: (1.0 - sin * sin).sqrt(),
        sin,
    })
}

impl Cone {
    /// Whether no ray among the positive combinations of the four world
    /// directions `corners` can meet the sphere.
    fn misses(&self, corners: &[DVec3; 4]) -> bool {
        let units = corners.map(|d| (self.matrix * d).normalize_or_zero());
        let axis = (units[0] + units[1] + units[2] + units[3]).normalize_or_zero();
        // The half-angle α by its cosine and its sine, each on the wide
        // side; the sine from the cross product, which keeps its precision
        // for the tiny angles of a narrow field of view.
        let cos_a = units.iter().map(|u| u.dot(axis)).fold(1.0, f64::min);
        let sin_a = units
            .iter()
            .map(|u| u.cross(axis).length())
            .fold(0.0, f64::max)
            + 1e-15;
        // Wide tiles (never at the sizes drawn) keep their objects.
        if !(cos_a > 0.5 && sin_a < 0.9) {
            return false;
        }
        // cos(α + β): the largest angle from the axis to a ray that meets
        // the sphere is α + β.
        let limit = cos_a * self.cos - sin_a * self.sin;
        axis.dot(self.centre) < limit - 1e-9
    }
}
