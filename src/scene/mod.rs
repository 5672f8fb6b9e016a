//! The scene: camera, lights, materials, objects and their transforms.
//!
//! Plain data with public fields, like glam's types; [`Scene::validate`]
//! checks the values a renderer relies on.

mod camera;
pub mod file;
mod light;
mod material;
mod meshes;
mod transform;

use std::sync::Arc;

use glam::{DAffine3, DMat3, Vec3};

pub use camera::{Camera, MAX_COORDINATE, MIN_NEAR};
pub use light::Light;
pub use material::{Material, ReflectionFix, SpecularModel};
pub use meshes::MeshCache;
pub use transform::{normal_matrix, transform_normal, MAX_CONDITION};

use crate::error::{clip, Error, Result};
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
    /// and material values, invertible model matrices, the counts of
    /// [`MAX_OBJECTS`](file::MAX_OBJECTS), [`MAX_LIGHTS`](file::MAX_LIGHTS),
    /// [`MAX_TRIANGLES`](crate::geometry::MAX_TRIANGLES) and
    /// [`MAX_VERTICES`](crate::geometry::MAX_VERTICES) (over all objects,
    /// as [`file::SceneFile::build`] counts them), and the range of
    /// [`MAX_COORDINATE`] for the eye, point lights and every object's
    /// world bounds. Errors about an object or a light name it by its index
    /// (and an object by its mesh).
    pub fn validate(&self) -> Result<()> {
        use crate::geometry::{MAX_TRIANGLES, MAX_VERTICES};
        use file::{MAX_LIGHTS, MAX_OBJECTS};
        if self.objects.len() > MAX_OBJECTS {
            let n = self.objects.len() as u64;
            return Err(Error::limit("scene", "objects", n, MAX_OBJECTS as u64));
        }
        if self.lights.len() > MAX_LIGHTS {
            let n = self.lights.len() as u64;
            return Err(Error::limit("scene", "lights", n, MAX_LIGHTS as u64));
        }
        let (triangles, vertices) = self.objects.iter().fold((0u64, 0u64), |(t, v), o| {
            (
                t.saturating_add(o.mesh.triangles().len() as u64),
                v.saturating_add(o.mesh.positions().len() as u64),
            )
        });
        if triangles > MAX_TRIANGLES {
            let what = "triangles in all objects";
            return Err(Error::limit("scene", what, triangles, MAX_TRIANGLES));
        }
        if vertices > MAX_VERTICES {
            let what = "vertices in all objects";
            return Err(Error::limit("scene", what, vertices, MAX_VERTICES));
        }
        self.camera.validate()?;
        for (i, l) in self.lights.iter().enumerate() {
            let whose = format!("light {i}");
            l.validate().map_err(|e| of(e, &whose))?;
            if let Light::Point { position, .. } = l {
                check_reach(position.abs().max_element(), &whose)?;
            }
        }
        if !self.background.is_finite() {
            return Err(Error::value("background", "must be finite"));
        }
        for (i, o) in self.objects.iter().enumerate() {
            let whose = format!("object {i} (`{}`)", clip(o.mesh.name()));
            o.material.validate().map_err(|e| of(e, &whose))?;
            if !o.model.is_finite() {
                return Err(of(
                    Error::value("model transform", "must be finite"),
                    &whose,
                ));
            }
            o.normal_matrix().map_err(|e| of(e, &whose))?;
            check_reach(o.world_reach(), &whose)?;
        }
        Ok(())
    }
}

impl Object {
    /// The largest coordinate magnitude of the object's world bounding
    /// box: its mesh's bounding sphere through the model transform, whose
    /// extent along world axis `k` is the radius times the length of row
    /// `k` of the linear part (exact for the sphere).
    fn world_reach(&self) -> f64 {
        let (c, r) = self.mesh.bounding_sphere();
        let centre = self.model.transform_point3(c.as_dvec3());
        let a = self.model.matrix3;
        (0..3)
            .map(|k| centre[k].abs() + r as f64 * a.row(k).length())
            .fold(0.0, f64::max)
    }
}

/// Refuses a point or object reaching beyond [`MAX_COORDINATE`].
fn check_reach(reach: f64, whose: &str) -> Result<()> {
    if reach > MAX_COORDINATE {
        return Err(Error::value(
            format!("position of {whose}"),
            format!(
                "it reaches {reach:.3e} from the origin, beyond the limit of {MAX_COORDINATE:e} \
                 (the f32 shading equation squares distances; scale the scene down)"
            ),
        ));
    }
    Ok(())
}

/// A value error about one object or light, naming it.
fn of(e: Error, whose: &str) -> Error {
    match e {
        Error::Value { what, reason } => Error::Value {
            what: format!("{what} of {whose}"),
            reason,
        },
        e => e,
    }
}
