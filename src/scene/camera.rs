//! The pinhole camera of `docs/conventions.md` (OpenGL lookAt and perspective).

use glam::{DMat4, DVec3, DVec4};

use crate::error::{Error, Result};

/// The largest coordinate magnitude of a point the shading equation
/// works with: the eye, point lights, and every object's world bounding
/// box. The equation runs in `f32` and normalizes differences of two such
/// points (the view vector `eye − p`, a point light's `light − p`), which
/// squares their length: two points in the cube `|x|, |y|, |z| ≤ 10¹⁸`
/// are at most `2·√3·10¹⁸` apart, whose square, `1.2·10³⁷`, stays a
/// factor 28 below `f32::MAX` (`3.4·10³⁸`). Beyond about `1.8·10¹⁹` the
/// square overflows and the highlight silently vanishes, so scenes beyond
/// the limit are refused ([`Scene::validate`](super::Scene::validate)).
pub const MAX_COORDINATE: f64 = 1e18;

/// The smallest near-plane distance. Every visible point is at least
/// `near` from the eye, so the squared lengths the equation normalizes are
/// at least `near² = 10⁻³⁶`, above `f32`'s smallest normal number
/// (`1.18·10⁻³⁸`): the view vector keeps its full precision. Below about
/// `10⁻¹⁹` the squares are subnormal (fewer bits) and then zero (no view
/// vector at all). A scene scaled down by 10²⁰ with its camera has a near
/// plane of 10⁻²¹: refused, with this limit in the message.
pub const MIN_NEAR: f64 = 1e-18;

/// An OpenGL-style perspective camera.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Camera {
    /// Camera position.
    pub eye: DVec3,
    /// The point looked at.
    pub target: DVec3,
    /// Up direction (need not be orthogonal to the view direction).
    pub up: DVec3,
    /// Vertical field of view in degrees, in (0, 180).
    pub fov_y_deg: f64,
    /// Near clip distance, > 0.
    pub near: f64,
    /// Far clip distance, > near.
    pub far: f64,
}

impl Default for Camera {
    /// Eye `(0, 0, 3)`, target the origin, up `+y`, 45°, near 0.1, far 100.
    fn default() -> Self {
        Camera {
            eye: DVec3::new(0.0, 0.0, 3.0),
            target: DVec3::ZERO,
            up: DVec3::Y,
            fov_y_deg: 45.0,
            near: 0.1,
            far: 100.0,
        }
    }
}

impl Camera {
    /// Checks the camera can form a view and a projection, within the
    /// range the renderer computes in (see [`MAX_COORDINATE`] and
    /// [`MIN_NEAR`]).
    ///
    /// The tests are scale-free: eye and target must differ by more than
    /// 10⁻¹² of their own magnitude (so a scene scaled by any factor the
    /// range allows keeps its camera), and `up` may have any length.
    pub fn validate(&self) -> Result<()> {
        let bad = |m: String| Err(Error::Camera(m));
        if !(self.eye.is_finite() && self.target.is_finite() && self.up.is_finite()) {
            return bad("eye, target and up must be finite".into());
        }
        let reach = self.eye.abs().max_element();
        if reach > MAX_COORDINATE {
            return bad(format!(
                "the eye is {reach:e} from the origin, beyond the limit of {MAX_COORDINATE:e}"
            ));
        }
        let f = self.target - self.eye;
        // Relative to the larger of the two, whose rounding f inherits.
        let size = reach.max(self.target.abs().max_element());
        if f.abs().max_element() <= 1e-12 * size {
            return bad("eye equals target".into());
        }
        // `basis` normalizes f, then f × up: both must be representable
        // (a target 1e-300 from the eye, or an up of 1e300, are not).
        let up_len = self.up.abs().max_element();
        let Some(f) = f.try_normalize() else {
            return bad("eye and target are too close to form a direction".into());
        };
        if up_len == 0.0 || f.cross((self.up / up_len).normalize()).length() < 1e-9 {
            return bad("up is zero or parallel to the view direction".into());
        }
        if f.cross(self.up).try_normalize().is_none() {
            return bad(format!("up {} is too long or too short", self.up));
        }
        if !(self.fov_y_deg > 0.0 && self.fov_y_deg < 180.0) {
            return bad("fov must be in (0, 180) degrees".into());
        }
        if !(self.near > 0.0 && self.far > self.near && self.far.is_finite()) {
            return bad("clip planes need 0 < near < far (finite)".into());
        }
        if self.near < MIN_NEAR {
            return bad(format!(
                "near {:e} is below the limit of {MIN_NEAR:e}",
                self.near
            ));
        }
        Ok(())
    }

    /// The view matrix, exactly `gluLookAt`: rows `(s, −s·eye)`,
    /// `(u, −u·eye)`, `(−f, f·eye)` for the basis of [`Camera::basis`].
    pub fn view(&self) -> DMat4 {
        let (s, u, f) = self.basis();
        DMat4::from_cols(
            DVec4::new(s.x, u.x, -f.x, 0.0),
            DVec4::new(s.y, u.y, -f.y, 0.0),
            DVec4::new(s.z, u.z, -f.z, 0.0),
            DVec4::new(-s.dot(self.eye), -u.dot(self.eye), f.dot(self.eye), 1.0),
        )
    }

    /// The projection matrix, exactly `gluPerspective` (NDC z in [−1, 1]).
    pub fn projection(&self, aspect: f64) -> DMat4 {
        let t = 1.0 / (self.fov_y_deg.to_radians() * 0.5).tan();
        let (n, f) = (self.near, self.far);
        DMat4::from_cols(
            DVec4::new(t / aspect, 0.0, 0.0, 0.0),
            DVec4::new(0.0, t, 0.0, 0.0),
            DVec4::new(0.0, 0.0, (f + n) / (n - f), -1.0),
            DVec4::new(0.0, 0.0, 2.0 * f * n / (n - f), 0.0),
        )
    }

    /// The orthonormal camera frame `(right, up, forward)`.
    pub fn basis(&self) -> (DVec3, DVec3, DVec3) {
        let f = (self.target - self.eye).normalize();
        let s = f.cross(self.up).normalize();
        (s, s.cross(f), f)
    }
}
