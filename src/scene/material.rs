//! Materials: the coefficients of the shading equation (see [`crate::shade`]).

use glam::Vec3;

use crate::error::{Error, Result};

/// Which specular lobe the shading equation uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum SpecularModel {
    /// `max(0, r·v)^s` with `r = 2(n·l)n − l`.
    #[default]
    Phong,
    /// `max(0, n·h)^s` with `h = normalize(l + v)`.
    Blinn,
}

impl SpecularModel {
    /// The CLI name.
    pub fn name(self) -> &'static str {
        match self {
            SpecularModel::Phong => "phong",
            SpecularModel::Blinn => "blinn",
        }
    }

    /// Parses `phong` or `blinn`.
    pub fn parse(s: &str) -> Option<Self> {
        match s {
            "phong" => Some(SpecularModel::Phong),
            "blinn" => Some(SpecularModel::Blinn),
            _ => None,
        }
    }
}

/// What the mirror term does where a reflected direction points below the
/// geometric triangle (see [`crate::shade`]'s mirror term).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ReflectionFix {
    /// Nothing: such a reflection sees the inside of the object, and its
    /// mirror contribution is black.
    None,
    /// Bend the reflected direction back onto the triangle's plane (the
    /// default).
    #[default]
    Geometric,
}

impl ReflectionFix {
    /// The CLI name.
    pub fn name(self) -> &'static str {
        match self {
            ReflectionFix::None => "none",
            ReflectionFix::Geometric => "geometric",
        }
    }

    /// Parses `none` or `geometric`.
    pub fn parse(s: &str) -> Option<Self> {
        match s {
            "none" => Some(ReflectionFix::None),
            "geometric" => Some(ReflectionFix::Geometric),
            _ => None,
        }
    }
}

/// Surface appearance: `ambient·albedo + Σ light·(kd·albedo·max(0,n·l) + ks·spec)
/// + mirror·environment(reflected view direction)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Material {
    /// Linear RGB albedo, each component in [0, 1].
    pub albedo: Vec3,
    /// Ambient factor (≥ 0).
    pub ambient: f32,
    /// Diffuse factor (≥ 0).
    pub kd: f32,
    /// Specular factor (≥ 0; 0 turns the specular term off entirely).
    pub ks: f32,
    /// Specular exponent (≥ 0).
    pub shininess: f32,
    /// The specular lobe.
    pub specular: SpecularModel,
    /// Mirror factor in [0, 1]: this times the environment's radiance in
    /// the reflected view direction is added to the colour (0, the
    /// default, turns the term off entirely).
    pub mirror: f32,
    /// Where a reflected direction points below the geometric triangle.
    pub reflection_fix: ReflectionFix,
}

impl Default for Material {
    /// The defaults of `docs/conventions.md`: albedo (0.8, 0.2, 0.2), ambient 0.05,
    /// kd 1, ks 0.5, shininess 64, Phong lobe, no mirror (its fix `geometric`).
    fn default() -> Self {
        Material {
            albedo: Vec3::new(0.8, 0.2, 0.2),
            ambient: 0.05,
            kd: 1.0,
            ks: 0.5,
            shininess: 64.0,
            specular: SpecularModel::Phong,
            mirror: 0.0,
            reflection_fix: ReflectionFix::Geometric,
        }
    }
}

impl Material {
    /// Checks every coefficient is finite and in range.
    pub fn validate(&self) -> Result<()> {
        if !self.albedo.is_finite()
            || self.albedo.min_element() < 0.0
            || self.albedo.max_element() > 1.0
        {
            return Err(Error::value("albedo", "components must be in [0, 1]"));
        }
        for (name, v) in [
            ("ambient", self.ambient),
            ("kd", self.kd),
            ("ks", self.ks),
            ("shininess", self.shininess),
        ] {
            if !v.is_finite() || v < 0.0 {
                return Err(Error::value(name, "must be a finite number ≥ 0"));
            }
        }
        if !(0.0..=1.0).contains(&self.mirror) {
            return Err(Error::value("mirror", "must be a number from 0 to 1"));
        }
        Ok(())
    }
}
