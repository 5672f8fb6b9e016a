//! The pinhole camera of `docs/conventions.md` (OpenGL lookAt and perspective).

use glam::{DMat4, DVec3, DVec4};

use crate::error::{Error, Result};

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
    /// Checks the camera can form a view and a projection.
    pub fn validate(&self) -> Result<()> {
        let bad = |m: &str| Err(Error::Camera(m.to_string()));
        if !(self.eye.is_finite() && self.target.is_finite() && self.up.is_finite()) {
            return bad("eye, target and up must be finite");
        }
        let f = self.target - self.eye;
        if f.length() <= 1e-12 * self.eye.length().max(1.0) {
            return bad("eye equals target");
        }
        if f.normalize().cross(self.up.normalize_or_zero()).length() < 1e-9 {
            return bad("up is zero or parallel to the view direction");
        }
        if !(self.fov_y_deg > 0.0 && self.fov_y_deg < 180.0) {
            return bad("fov must be in (0, 180) degrees");
        }
        if !(self.near > 0.0 && self.far > self.near && self.far.is_finite()) {
            return bad("clip planes need 0 < near < far (finite)");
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
