//! The scene: camera, lights, materials, objects and their transforms.
//!
//! Plain data with public fields, like glam's types; [`Scene::validate`]
//! checks the values a renderer relies on.

mod camera;
pub mod file;
mod light;
mod material;
mod transform;

use std::sync::Arc;

use glam::{DAffine3, DMat3, Vec3};

pub use camera::Camera;
pub use light::Light;
pub use material::{Material, ReflectionFix, SpecularModel};
pub use transform::{normal_matrix, transform_normal};

use crate::error::{Error, Result};
use crate::geometry::Mesh;

/// A mesh placed in the world with a material.
#[derive(Debug, Clone)]
pub struct Object {
    /// The mesh, shared so scenes with copies of one mesh stay cheap.
    pub mesh: Arc<Mesh>,
    /// Object → world: `translate · rotate · scale`, or any invertible affine map.
    pub model: DAffine3,
    /// Surface appearance.
    pub material: Material,
}

impl Object {
    /// An object with the identity transform and the default material.
    pub fn new(mesh: impl Into<Arc<Mesh>>) -> Self {
        Object {
            mesh: mesh.into(),
            model: DAffine3::IDENTITY,
            material: Material::default(),
        }
    }

    /// Sets the model transform to `translate · rotate · scale`.
    pub fn with_trs(
        mut self,
        translate: glam::DVec3,
        rotate: glam::DQuat,
        scale: glam::DVec3,
    ) -> Self {
        self.model = DAffine3::from_scale_rotation_translation(scale, rotate, translate);
        self
    }

    /// Sets the model transform.
    pub fn with_model(mut self, model: DAffine3) -> Self {
        self.model = model;
        self
    }

    /// Sets the material.
    pub fn with_material(mut self, material: Material) -> Self {
        self.material = material;
        self
    }

    /// The normal transform of the model matrix (see [`normal_matrix`]).
    pub fn normal_matrix(&self) -> Result<DMat3> {
        normal_matrix(self.model.matrix3)
    }
}

/// Everything a frame needs besides the image size and shading mode.
#[derive(Debug, Clone)]
pub struct Scene {
    /// The camera.
    pub camera: Camera,
    /// Lights; all of them shine on every object (no shadows).
    pub lights: Vec<Light>,
    /// The objects, drawn in order (ties in depth keep the earlier one).
    pub objects: Vec<Object>,
    /// Linear RGB background, black by default.
    pub background: Vec3,
}

impl Default for Scene {
    /// The default camera, one white directional light from `(1, 1, 1)`,
    /// no objects, black background.
    fn default() -> Self {
        Scene {
            camera: Camera::default(),
            lights: vec![Light::default()],
            objects: Vec::new(),
            background: Vec3::ZERO,
        }
    }
}

impl Scene {
    /// A default scene holding one object.
    pub fn with_object(object: Object) -> Self {
        Scene {
            objects: vec![object],
            ..Scene::default()
        }
    }

    /// Checks every value a renderer relies on: the camera, finite light
    /// and material values, invertible model matrices.
    pub fn validate(&self) -> Result<()> {
        self.camera.validate()?;
        for l in &self.lights {
            l.validate()?;
        }
        if !self.background.is_finite() {
            return Err(Error::value("background", "must be finite"));
        }
        for o in &self.objects {
            o.material.validate()?;
            if !o.model.is_finite() {
                return Err(Error::value("model transform", "must be finite"));
            }
            o.normal_matrix()?;
        }
        Ok(())
    }
}
