//! Geometry: triangle meshes, their analytic surfaces, built-in shapes, OBJ
//! loading and vertex-normal estimation.
//!
//! Everything here lives in object space; the scene places a mesh in the
//! world with a model transform (see [`crate::scene`]).

mod builtin;
mod mesh;
mod normals;
mod obj;
mod spec;
mod surface;

pub use builtin::{cube, icosphere, plane, torus, uv_sphere};
pub use mesh::{Mesh, MAX_TRIANGLES, MAX_VERTICES};
pub use normals::{face_normal, VertexNormals};
pub use obj::{load_obj, parse_obj, MAX_OBJ_BYTES};
pub use spec::{MeshSpec, MAX_BUILTIN_TRIANGLES};
pub use surface::Surface;
pub(crate) use surface::{Vec3Lanes, D8, LANES, M8};
