//! Geometry: triangle meshes, their analytic surfaces, built-in shapes, OBJ
//! loading, vertex-normal estimation (with crease angles) and Phong
//! tessellation.
//!
//! Everything here lives in object space; the scene places a mesh in the
//! world with a model transform (see [`crate::scene`]).

mod builtin;
mod crease;
mod mesh;
mod normals;
mod obj;
mod spec;
mod surface;
mod tessellate;

pub use builtin::{cube, icosphere, plane, torus, uv_sphere};
pub use crease::{check_crease, with_crease};
pub(crate) use mesh::CLUSTER;
pub use mesh::{Mesh, MAX_TRIANGLES, MAX_VERTICES};
pub use normals::{face_normal, VertexNormals};
pub use obj::{load_obj, parse_obj, MAX_OBJ_BYTES};
pub use spec::{MeshSpec, MAX_BUILTIN_TRIANGLES};
pub use surface::Surface;
pub(crate) use surface::{Vec3Lanes, D8, LANES, M8};
pub use tessellate::{
    phong_tessellate, phong_tessellate_with, MAX_LEVELS as MAX_TESSELLATE, SHAPE_FACTOR,
};
