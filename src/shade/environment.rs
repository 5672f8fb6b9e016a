//! The environment that mirror reflections see: a procedural sky and
//! ground with a sun disk, in linear RGB, a function of direction only
//! (infinitely far away). No direction of it is black, so a black mirror
//! contribution always means a reflection the renderer refused.
//!
//! For a unit direction `d = (x, y, z)`:
//!
//! ```text
//! y > 0 (sky):     SKY_HORIZON + (SKY_ZENITH − SKY_HORIZON) · y
//! y ≤ 0 (ground):  GROUND_HORIZON + (GROUND_NADIR − GROUND_HORIZON) · (−y)
//! d·SUN_DIR > SUN_COS (the sun disk, over either): SUN
//! ```

use glam::Vec3;

use super::lanes::{Real, V3};

/// The sky just above the horizon.
pub const SKY_HORIZON: Vec3 = Vec3::new(0.70, 0.80, 0.95);
/// The sky straight up.
pub const SKY_ZENITH: Vec3 = Vec3::new(0.15, 0.35, 0.85);
/// The ground just below the horizon.
pub const GROUND_HORIZON: Vec3 = Vec3::new(0.35, 0.30, 0.25);
/// The ground straight down.
pub const GROUND_NADIR: Vec3 = Vec3::new(0.10, 0.08, 0.06);
/// The sun's radiance (bright: it saturates wherever `mirror ≥ 0.1`).
pub const SUN: Vec3 = Vec3::new(10.0, 9.5, 8.5);
/// Toward the sun: `normalize(1, 1, 1)`, the default light's direction, so
/// that the sun's reflection sits in the default highlight.
pub const SUN_DIR: Vec3 = Vec3::new(0.577_350_26, 0.577_350_26, 0.577_350_26);
/// The cosine of the sun disk's angular radius (5°).
pub const SUN_COS: f32 = 0.996_194_7;

/// The environment's radiance toward unit direction `d` (linear RGB).
pub fn environment(d: Vec3) -> Vec3 {
    environment_lanes::<f32>(V3::from_vec3(d)).vec3()
}

/// [`environment`] on one lane or eight.
#[inline(always)]
pub(crate) fn environment_lanes<R: Real>(d: V3<R>) -> V3<R> {
    let up = d.y;
    let down = R::splat(0.0) - d.y;
    let sky = V3::splat(SKY_HORIZON).add(V3::splat(SKY_ZENITH - SKY_HORIZON).scale(up));
    let ground =
        V3::splat(GROUND_HORIZON).add(V3::splat(GROUND_NADIR - GROUND_HORIZON).scale(down));
    let sun = d.dot(V3::splat(SUN_DIR)) - R::splat(SUN_COS);
    let pick = |s: R, g: R, k: f32| sun.if_positive(R::splat(k), up.if_positive(s, g));
    V3::new(
        pick(sky.x, ground.x, SUN.x),
        pick(sky.y, ground.y, SUN.y),
        pick(sky.z, ground.z, SUN.z),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_environment_is_as_documented_and_never_black() {
        let close = |a: Vec3, b: Vec3| (a - b).abs().max_element() < 1e-6;
        assert!(close(environment(Vec3::Y), SKY_ZENITH));
        assert!(close(environment(Vec3::NEG_Y), GROUND_NADIR));
        assert!(close(environment(Vec3::X), GROUND_HORIZON));
        assert_eq!(environment(SUN_DIR), SUN);
        let tilted = Vec3::new(0.0, 0.5, -0.75f32.sqrt());
        assert!((environment(tilted) - (SKY_HORIZON + SKY_ZENITH) * 0.5).length() < 1e-6);
        assert!((SUN_DIR.length() - 1.0).abs() < 1e-6);
        assert!((SUN_COS - 5f32.to_radians().cos()).abs() < 1e-6);
        let mut rng = crate::test_rng::XorShift::new(7);
        for _ in 0..10_000 {
            let d = Vec3::new(
                rng.unit_f32() - 0.5,
                rng.unit_f32() - 0.5,
                rng.unit_f32() - 0.5,
            )
            .normalize_or(Vec3::X);
            assert!(environment(d).min_element() >= 0.06, "{d}");
        }
    }
}
