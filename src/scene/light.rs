//! Lights: directional and point, both unattenuated.

use glam::{DVec3, Vec3};

use crate::error::{Error, Result};

/// A light source. The shading equation uses the unit direction toward it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Light {
    /// Light from infinitely far away.
    Directional {
        /// Direction from the surface toward the light (normalized when used).
        direction: DVec3,
        /// Linear RGB colour.
        color: Vec3,
    },
    /// Light from a point, without attenuation.
    Point {
        /// World position.
        position: DVec3,
        /// Linear RGB colour.
        color: Vec3,
    },
}

impl Default for Light {
    /// White directional light toward `(1, 1, 1)`.
    fn default() -> Self {
        Light::Directional {
            direction: DVec3::ONE,
            color: Vec3::ONE,
        }
    }
}

impl Light {
    /// The light's colour.
    pub fn color(&self) -> Vec3 {
        match *self {
            Light::Directional { color, .. } | Light::Point { color, .. } => color,
        }
    }

    /// Checks finiteness, a direction that can be normalized and a
    /// non-negative colour.
    pub fn validate(&self) -> Result<()> {
        let c = self.color();
        if !c.is_finite() || c.min_element() < 0.0 {
            return Err(Error::value(
                "light color",
                "components must be finite and ≥ 0",
            ));
        }
        match *self {
            Light::Directional { direction, .. } => {
                // The equation uses it normalized (in f64): a direction
                // whose length overflows or underflows there would be a
                // light that silently does nothing.
                if direction.try_normalize().is_none() {
                    return Err(Error::value(
                        "light direction",
                        "must be finite and non-zero, of a length between 1e-150 and 1e150",
                    ));
                }
            }
            Light::Point { position, .. } => {
                if !position.is_finite() {
                    return Err(Error::value("light position", "must be finite"));
                }
            }
        }
        Ok(())
    }
}
