//! `orbit`: where the highlight goes when the light moves.
//!
//! The light direction sweeps an arc in the plane spanned by the view
//! direction (from the target toward the eye) and the scene's light: at
//! angle 0 the light shines from the eye, at ±90° it grazes the view.
//! At every step each mode's highlight (per object, found as `compare`
//! finds it, in a specular-only render) is set against the reference's.

use glam::{DVec3, Vec3};

use super::measure::{highlights, is_analytic};
use super::metrics::Highlight;
use crate::error::{Error, Result};
use crate::render::{RenderOptions, Renderer, Shading};
use crate::scene::{Light, Scene};

/// The light's path: `steps` directions evenly from `start_deg` to
/// `end_deg` (both included), angles from the view direction toward the
/// scene's light.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Arc {
    /// First angle, in degrees.
    pub start_deg: f64,
    /// Last angle, in degrees.
    pub end_deg: f64,
    /// Number of light directions, at least 2.
    pub steps: u32,
}

impl Default for Arc {
    /// 90 steps over 180°: from grazing on one side, through the eye, to
    /// grazing on the other.
    fn default() -> Self {
        Arc {
            start_deg: -90.0,
            end_deg: 90.0,
            steps: 90,
        }
    }
}

/// Most steps an orbit may take.
pub const MAX_STEPS: u32 = 3600;

impl Arc {
    /// Checks the step count and that the angles are finite.
    pub fn validate(&self) -> Result<()> {
        if !(2..=MAX_STEPS).contains(&self.steps) {
            return Err(Error::value(
                "steps",
                format!("must be 2 to {MAX_STEPS}, got {}", self.steps),
            ));
        }
        if !self.start_deg.is_finite() || !self.end_deg.is_finite() {
            return Err(Error::value("arc", "angles must be finite"));
        }
        if self.start_deg == self.end_deg {
            return Err(Error::value("arc", "start and end angles must differ"));
        }
        Ok(())
    }

    /// The angle of step `i`, in degrees.
    pub fn angle(&self, i: u32) -> f64 {
        let t = i as f64 / (self.steps - 1) as f64;
        self.start_deg + (self.end_deg - self.start_deg) * t
    }
}

/// The plane of the arc: the unit view direction (target → eye) and the
/// unit direction perpendicular to it toward the scene's first
/// directional light (the camera's up where that light is absent or
/// parallel to the view).
pub fn arc_plane(scene: &Scene) -> Result<(DVec3, DVec3)> {
    let cam = &scene.camera;
    let view = (cam.eye - cam.target)
        .try_normalize()
        .ok_or_else(|| Error::Camera("eye and target coincide".into()))?;
    let light = scene.lights.iter().find_map(|l| match l {
        Light::Directional { direction, .. } => Some(*direction),
        Light::Point { .. } => None,
    });
    let perp = |d: DVec3| (d - d.dot(view) * view).try_normalize();
    let side = light
        .and_then(perp)
        .or_else(|| perp(cam.up))
        .ok_or_else(|| Error::Camera("up is parallel to the view direction".into()))?;
    Ok((view, side))
}

/// The scene lit by one directional light from `direction` (the colour of
/// the scene's first light, white without one): every other light is
/// removed.
pub fn lit(scene: &Scene, direction: DVec3) -> Scene {
    let color = scene.lights.first().map_or(Vec3::ONE, |l| match l {
        Light::Directional { color, .. } | Light::Point { color, .. } => *color,
    });
    let mut s = scene.clone();
    s.lights = vec![Light::Directional { direction, color }];
    s
}

/// One light direction and the highlights under it.
#[derive(Debug, Clone)]
pub struct OrbitStep {
    /// Index along the arc, from 0.
    pub step: u32,
    /// Angle from the view direction, in degrees.
    pub angle_deg: f64,
    /// The unit direction toward the light.
    pub light: DVec3,
    /// Per object, the reference's highlight.
    pub reference: Vec<Option<Highlight>>,
    /// Per mode (in [`Orbit::modes`] order), per object, its highlight.
    pub modes: Vec<Vec<Option<Highlight>>>,
}

/// A finished orbit.
#[derive(Debug, Clone)]
pub struct Orbit {
    /// The modes, in the order asked.
    pub modes: Vec<Shading>,
    /// The reference: `reference`, or `phong` for meshes without an
    /// analytic surface.
    pub reference: Shading,
    /// The arc.
    pub arc: Arc,
    /// Every step, in order.
    pub steps: Vec<OrbitStep>,
}

/// Moves the light along `arc` and finds every mode's highlight and the
/// reference's at each step. `base` gives the size, culling, threads and
/// reference samples. `progress(done, total)` follows the steps.
pub fn orbit(
    scene: &Scene,
    modes: &[Shading],
    base: &RenderOptions,
    arc: Arc,
    mut progress: impl FnMut(usize, usize),
) -> Result<Orbit> {
    arc.validate()?;
    super::check_modes(scene, modes)?;
    let reference = if is_analytic(scene) {
        Shading::Reference
    } else {
        Shading::Phong
    };
    let modes: Vec<Shading> = {
        let mut m: Vec<Shading> = Vec::new();
        for &s in modes.iter().filter(|&&s| s != Shading::Reference) {
            if !m.contains(&s) {
                m.push(s);
            }
        }
        m
    };
    if modes.is_empty() {
        return Err(Error::value("modes", "at least one raster mode is needed"));
    }
    let (view, side) = arc_plane(scene)?;
    let mut renderer = Renderer::new();
    let mut steps = Vec::with_capacity(arc.steps as usize);
    for i in 0..arc.steps {
        let angle_deg = arc.angle(i);
        let a = angle_deg.to_radians();
        let light = view * a.cos() + side * a.sin();
        let s = lit(scene, light);
        let with = |shading| RenderOptions { shading, ..*base };
        let r = highlights(&mut renderer, &s, &with(reference))?;
        let per_mode = modes
            .iter()
            .map(|&m| highlights(&mut renderer, &s, &with(m)))
            .collect::<Result<Vec<_>>>()?;
        steps.push(OrbitStep {
            step: i,
            angle_deg,
            light,
            reference: r,
            modes: per_mode,
        });
        progress(i as usize + 1, arc.steps as usize);
    }
    Ok(Orbit {
        modes,
        reference,
        arc,
        steps,
    })
}

/// The centre of `h`, if any.
fn centre(h: &Option<Highlight>) -> Option<(f64, f64)> {
    h.map(|h| h.centroid)
}

fn dist(a: (f64, f64), b: (f64, f64)) -> f64 {
    ((a.0 - b.0).powi(2) + (a.1 - b.1).powi(2)).sqrt()
}

/// The largest distance between consecutive found points of a track
/// (steps where the highlight is lost are skipped over).
pub fn largest_jump(track: &[Option<(f64, f64)>]) -> f64 {
    let found: Vec<(f64, f64)> = track.iter().flatten().copied().collect();
    found
        .windows(2)
        .map(|w| dist(w[0], w[1]))
        .fold(0.0, f64::max)
}

impl Orbit {
    /// Mode `m`'s highlight centroid of object `k` at every step (`None`
    /// where it is lost).
    pub fn track(&self, m: usize, k: usize) -> Vec<Option<(f64, f64)>> {
        self.steps.iter().map(|s| centre(&s.modes[m][k])).collect()
    }

    /// The reference's highlight centroid of object `k` at every step.
    pub fn reference_track(&self, k: usize) -> Vec<Option<(f64, f64)>> {
        self.steps.iter().map(|s| centre(&s.reference[k])).collect()
    }

    /// Per step, mode `m`'s distance from the reference's highlight of
    /// object `k` (`None` where either has none) and its peak ratio
    /// (`None` where the reference has no highlight; 0 where the mode
    /// lost it).
    pub fn errors(&self, m: usize, k: usize) -> Vec<(Option<f64>, Option<f64>)> {
        self.steps
            .iter()
            .map(|s| {
                let (a, b) = (s.modes[m][k], s.reference[k]);
                let px = match (a, b) {
                    (Some(a), Some(b)) => Some(dist(a.centroid, b.centroid)),
                    _ => None,
                };
                (px, b.map(|b| a.map_or(0.0, |a| a.peak / b.peak)))
            })
            .collect()
    }

    /// Objects in the scene.
    pub fn objects(&self) -> usize {
        self.steps.first().map_or(0, |s| s.reference.len())
    }

    /// The rows as CSV, one per step × mode × object: `step, angle_deg,
    /// mode, object, x, y, reference_x, reference_y, highlight_px,
    /// highlight_peak` (window coordinates in pixels, empty where a
    /// highlight is lost).
    pub fn to_csv(&self) -> String {
        let mut out = String::from(
            "step,angle_deg,mode,object,x,y,reference_x,reference_y,highlight_px,highlight_peak\n",
        );
        let f = |v: Option<f64>| v.map_or(String::new(), |v| format!("{v:.4}"));
        for (mi, m) in self.modes.iter().enumerate() {
            for k in 0..self.objects() {
                let errs = self.errors(mi, k);
                for (s, (px, peak)) in self.steps.iter().zip(errs) {
                    let c = centre(&s.modes[mi][k]);
                    let r = centre(&s.reference[k]);
                    out.push_str(&format!(
                        "{},{:.4},{},{},{},{},{},{},{},{}\n",
                        s.step,
                        s.angle_deg,
                        m,
                        k,
                        f(c.map(|c| c.0)),
                        f(c.map(|c| c.1)),
                        f(r.map(|c| c.0)),
                        f(r.map(|c| c.1)),
                        f(px),
                        f(peak)
                    ));
                }
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_arc_is_90_steps_over_180_degrees() {
        let a = Arc::default();
        assert_eq!(a.angle(0), -90.0);
        assert_eq!(a.angle(89), 90.0);
        assert!(a.validate().is_ok());
        assert!(Arc { steps: 1, ..a }.validate().is_err());
        assert!(Arc {
            end_deg: -90.0,
            ..a
        }
        .validate()
        .is_err());
        assert!(Arc {
            start_deg: f64::NAN,
            ..a
        }
        .validate()
        .is_err());
    }

    #[test]
    fn plane_of_the_default_scene() {
        let s = Scene::default();
        let (v, side) = arc_plane(&s).unwrap();
        assert!((v - DVec3::Z).length() < 1e-12);
        let expect = DVec3::new(1.0, 1.0, 0.0).normalize();
        assert!((side - expect).length() < 1e-12);
        // The default light lies in the plane, at acos(1/√3) from the view.
        let l = DVec3::ONE.normalize();
        let a = l.dot(side).atan2(l.dot(v)).to_degrees();
        assert!((a - (1.0f64 / 3.0f64.sqrt()).acos().to_degrees()).abs() < 1e-9);
    }

    #[test]
    fn jumps_skip_lost_steps() {
        let t = [Some((0.0, 0.0)), None, Some((3.0, 4.0)), Some((3.0, 5.0))];
        assert_eq!(largest_jump(&t), 5.0);
        assert_eq!(largest_jump(&[None, Some((1.0, 1.0))]), 0.0);
    }
}
