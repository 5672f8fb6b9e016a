//! Scene files: a whole scene in TOML.
//!
//! ```toml
//! width = 640              # optional image size
//! height = 480
//! background = [0, 0, 0]   # linear RGB
//! cull = "none"            # or "back"
//!
//! [camera]                 # every key optional (docs/conventions.md defaults)
//! eye = [0, 0, 3]
//! target = [0, 0, 0]
//! up = [0, 1, 0]
//! fov = 45
//! near = 0.1
//! far = 100
//!
//! [[light]]
//! type = "directional"     # direction points toward the light
//! direction = [1, 1, 1]
//! color = [1, 1, 1]
//!
//! [[light]]
//! type = "point"
//! position = [2, 3, 4]
//! color = [0.5, 0.5, 0.5]
//!
//! [[object]]
//! mesh = "sphere:64x32"    # a built-in spec, or an OBJ path relative to this file
//! translate = [0, 0, 0]
//! rotate = [0, 30, 0]      # degrees about x, then y, then z
//! scale = [1, 1, 1]
//! vertex_normals = "exact" # or uniform, area, angle
//! crease = 30              # optional: split estimated normals at edges over 30°
//! tessellate = 2           # optional: Phong tessellation levels, 0 to 6
//! [object.material]
//! albedo = [0.8, 0.2, 0.2]
//! ambient = 0.05
//! kd = 1.0
//! ks = 0.5
//! shininess = 64
//! specular = "phong"       # or blinn
//! mirror = 0               # 0..1: that much of the environment, reflected
//! reflection_fix = "geometric"  # or none (reflections below the triangle go black)
//! ```
//!
//! Unknown keys and bad values are errors naming the key and line. A file
//! without lights gets the default light; without objects, one default
//! sphere. [`SceneFile`] is also the form in which command-line flags
//! override a file: they overwrite its fields before [`SceneFile::build`].
//!
//! Limits, each refused with [`Error::Limit`]: a file of at most
//! [`MAX_SCENE_FILE_BYTES`], at most [`MAX_OBJECTS`] objects and
//! [`MAX_LIGHTS`] lights, and at most [`crate::geometry::MAX_TRIANGLES`]
//! triangles and [`crate::geometry::MAX_VERTICES`] vertices over all
//! objects (an object counts its mesh even when another object shares it).
//! Nesting deeper than the TOML parser's recursion limit (80 levels of
//! arrays, tables or dotted keys in toml 0.9) is a parse error naming the
//! line, never a stack overflow.

use std::collections::HashMap;
use std::io::Read as _;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use glam::{DAffine3, DQuat, DVec3, Vec3};
use serde::{Deserialize, Serialize};

use super::meshes::{MeshCache, MeshKey as CacheKey};
use super::{Camera, Light, Material, Object, ReflectionFix, Scene, SpecularModel};
use crate::error::{clip, Error, Result};
use crate::geometry::{
    check_crease, phong_tessellate, with_crease, Mesh, MeshSpec, VertexNormals, MAX_TESSELLATE,
    MAX_TRIANGLES, MAX_VERTICES,
};

/// A built mesh as scene objects share it: spec, vertex normals, crease
/// angle (bits) and tessellation levels.
type MeshKey = (String, VertexNormals, Option<u64>, u32);

/// `spec` loaded and prepared: its vertex normals (split at `crease`),
/// then `levels` of Phong tessellation; each step from `cache` where it
/// holds it (the untessellated mesh too, which a tessellated build of the
/// same spec starts from).
fn prepare(
    spec: &MeshSpec,
    normals: VertexNormals,
    crease: Option<f64>,
    levels: u32,
    cache: Option<&MeshCache>,
) -> Result<Arc<Mesh>> {
    let key = cache.and_then(|_| CacheKey::new(spec, normals, crease, levels));
    let base_key = key.as_ref().map(CacheKey::untessellated);
    let smooth = || {
        MeshCache::get_or_make(cache, base_key.as_ref(), || {
            let loaded = spec.load()?;
            match crease {
                Some(deg) => with_crease(&loaded, normals, deg),
                None => Ok(loaded.with_vertex_normals(normals)),
            }
        })
    };
    if levels == 0 {
        return smooth();
    }
    MeshCache::get_or_make(cache, key.as_ref(), || {
        phong_tessellate(&*smooth()?, levels)
    })
}

/// The message for a crease angle out of range (flags and files).
pub const CREASE_RANGE: &str = "the crease angle must be a number of degrees from 0 to 180";

/// The message for too many tessellation levels (flags and files).
pub const TESSELLATE_RANGE: &str =
    "must be 0 to 6 levels (each level multiplies the triangles by 4)";
const _: () = assert!(MAX_TESSELLATE == 6, "TESSELLATE_RANGE names the limit");
use crate::render::Cull;

/// A parsed scene file (or a scene described by flags). Every field is
/// optional; [`SceneFile::build`] fills in the defaults.
#[derive(Debug, Clone, Default, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct SceneFile {
    /// Image width in pixels (default `512`).
    pub width: Option<u32>,
    /// Image height in pixels (default `512`).
    pub height: Option<u32>,
    /// Linear RGB background (default `0, 0, 0`).
    pub background: Option<[f64; 3]>,
    /// Back-face culling: "none" or "back" (default `"none"`).
    pub cull: Option<String>,
    /// The camera.
    #[serde(default)]
    pub camera: CameraDesc,
    /// Lights (`[[light]]` tables).
    #[serde(default, rename = "light")]
    pub lights: Vec<LightDesc>,
    /// Objects (`[[object]]` tables).
    #[serde(default, rename = "object")]
    pub objects: Vec<ObjectDesc>,
    /// Folder that relative OBJ paths are resolved against (the file's).
    #[serde(skip)]
    pub base_dir: Option<PathBuf>,
}

/// The `[camera]` table.
#[derive(Debug, Clone, Default, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct CameraDesc {
    /// Camera position (default `0, 0, 3`).
    pub eye: Option<[f64; 3]>,
    /// Point looked at (default `0, 0, 0`).
    pub target: Option<[f64; 3]>,
    /// Up direction (default `0, 1, 0`).
    pub up: Option<[f64; 3]>,
    /// Vertical field of view in degrees (default `45`).
    pub fov: Option<f64>,
    /// Near clip distance (default `0.1`).
    pub near: Option<f64>,
    /// Far clip distance (default `100`).
    pub far: Option<f64>,
}

/// A `[[light]]` table.
#[derive(Debug, Clone, Deserialize, Serialize, PartialEq)]
#[serde(tag = "type", rename_all = "lowercase", deny_unknown_fields)]
pub enum LightDesc {
    /// `type = "directional"`.
    Directional {
        /// Direction toward the light.
        direction: [f64; 3],
        /// Linear RGB colour (default `1, 1, 1`).
        color: Option<[f64; 3]>,
    },
    /// `type = "point"`.
    Point {
        /// World position.
        position: [f64; 3],
        /// Linear RGB colour (default `1, 1, 1`).
        color: Option<[f64; 3]>,
    },
}

/// An `[[object]]` table.
#[derive(Debug, Clone, Default, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ObjectDesc {
    /// Mesh spec or OBJ path (default `"sphere:16x8"`).
    pub mesh: Option<String>,
    /// Translation (default `0, 0, 0`).
    pub translate: Option<[f64; 3]>,
    /// Rotation in degrees about x, then y, then z (default `0, 0, 0`).
    pub rotate: Option<[f64; 3]>,
    /// Scale [1, 1, 1]; no component may be 0.
    pub scale: Option<[f64; 3]>,
    /// "exact", "uniform", "area" or "angle" (default `"exact"`).
    pub vertex_normals: Option<String>,
    /// Crease angle in degrees, 0 to 180 (default: none): vertex normals
    /// are estimated from the faces (with the `vertex_normals` weighting;
    /// `exact` counts as uniform) and split along edges sharper than this
    /// (see [`crate::geometry::with_crease`]).
    pub crease: Option<f64>,
    /// Phong tessellation levels, 0 to [`crate::geometry::MAX_TESSELLATE`]
    /// (default 0): every triangle becomes `4^levels` on its curved patch
    /// (see [`crate::geometry::phong_tessellate`]), after the normals.
    pub tessellate: Option<u32>,
    /// The material.
    #[serde(default)]
    pub material: MaterialDesc,
}

/// An `[object.material]` table.
#[derive(Debug, Clone, Default, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct MaterialDesc {
    /// Linear RGB albedo, components in 0..=1 (default `0.8, 0.2, 0.2`).
    pub albedo: Option<[f64; 3]>,
    /// Ambient factor (default `0.05`).
    pub ambient: Option<f64>,
    /// Diffuse factor (default `1`).
    pub kd: Option<f64>,
    /// Specular factor (default `0.5`).
    pub ks: Option<f64>,
    /// Specular exponent (default `64`).
    pub shininess: Option<f64>,
    /// "phong" or "blinn" (default `"phong"`).
    pub specular: Option<String>,
    /// Mirror factor in 0..=1 (default `0`, no mirror term).
    pub mirror: Option<f64>,
    /// "geometric" or "none" (default `"geometric"`).
    pub reflection_fix: Option<String>,
}

/// A scene ready to render, with the image settings that came with it.
#[derive(Debug, Clone)]
pub struct BuiltScene {
    /// The scene.
    pub scene: Scene,
    /// Image width.
    pub width: u32,
    /// Image height.
    pub height: u32,
    /// Culling.
    pub cull: Cull,
}

/// The default mesh spec.
pub const DEFAULT_MESH: &str = "sphere:16x8";

/// The largest scene file [`SceneFile::load`] reads: 1 MiB, ample for
/// [`MAX_OBJECTS`] objects by hand, and a bound on what the TOML parser
/// holds in memory before the other limits can be checked.
pub const MAX_SCENE_FILE_BYTES: u64 = 1 << 20;

/// The most objects a scene may have: 1024. The reference ray caster tests
/// every object for every sample, so the bound keeps a frame's time bounded
/// too.
pub const MAX_OBJECTS: usize = 1024;

/// The most lights a scene may have: 64. Every shaded pixel evaluates every
/// light.
pub const MAX_LIGHTS: usize = 64;

/// The 1-based line of a byte offset (by bytes, so any offset is safe).
fn line_of(text: &str, offset: usize) -> usize {
    let end = offset.min(text.len());
    text.as_bytes()[..end]
        .iter()
        .filter(|&&b| b == b'\n')
        .count()
        + 1
}

/// `msg` with every `` `…` `` quotation in it clipped (the parser quotes
/// keys and values, which can be megabytes long).
fn clip_quotes(msg: &str) -> String {
    msg.split('`')
        .enumerate()
        .map(|(i, part)| if i % 2 == 1 { clip(part) } else { part.into() })
        .collect::<Vec<_>>()
        .join("`")
}

impl SceneFile {
    /// Reads and parses a scene file.
    ///
    /// # Errors
    ///
    /// [`Error::Io`] when it cannot be read or is not UTF-8,
    /// [`Error::SceneFile`] naming the line for bad TOML or an unknown key,
    /// [`Error::Limit`] for a file over [`MAX_SCENE_FILE_BYTES`] or with
    /// more than [`MAX_OBJECTS`] objects or [`MAX_LIGHTS`] lights.
    pub fn load(path: &Path) -> Result<SceneFile> {
        let io = |source| Error::Io {
            path: path.to_path_buf(),
            source,
        };
        let subject = || path.display().to_string();
        let file = std::fs::File::open(path).map_err(io)?;
        // The size first, then a bounded read for files whose size the
        // metadata does not tell (`/dev/zero`, a pipe).
        let len = file.metadata().map_err(io)?.len();
        if len > MAX_SCENE_FILE_BYTES {
            return Err(Error::limit(subject(), "bytes", len, MAX_SCENE_FILE_BYTES));
        }
        let mut text = String::new();
        file.take(MAX_SCENE_FILE_BYTES + 1)
            .read_to_string(&mut text)
            .map_err(io)?;
        if text.len() as u64 > MAX_SCENE_FILE_BYTES {
            let n = text.len() as u64;
            return Err(Error::limit(subject(), "bytes", n, MAX_SCENE_FILE_BYTES));
        }
        let mut file = SceneFile::parse(&text).map_err(|(line, reason)| Error::SceneFile {
            path: path.to_path_buf(),
            line,
            reason,
        })?;
        drop(text);
        file.check_counts(&subject())?;
        file.base_dir = path.parent().map(Path::to_path_buf);
        Ok(file)
    }

    /// Refuses more than [`MAX_OBJECTS`] objects or [`MAX_LIGHTS`] lights.
    fn check_counts(&self, subject: &str) -> Result<()> {
        if self.objects.len() > MAX_OBJECTS {
            let n = self.objects.len() as u64;
            return Err(Error::limit(subject, "objects", n, MAX_OBJECTS as u64));
        }
        if self.lights.len() > MAX_LIGHTS {
            let n = self.lights.len() as u64;
            return Err(Error::limit(subject, "lights", n, MAX_LIGHTS as u64));
        }
        Ok(())
    }

    /// Parses scene-file text; errors carry the line and a one-line reason.
    pub fn parse(text: &str) -> Result<SceneFile, (Option<usize>, String)> {
        toml::from_str(text).map_err(|e: toml::de::Error| {
            let line = e.span().map(|s| line_of(text, s.start));
            let mut msg = clip_quotes(e.message().replace('\n', " ").trim());
            // Type errors point at the value but do not say whose it is: take
            // the key from the start of that line.
            let key = line
                .and_then(|l| text.lines().nth(l - 1))
                .and_then(|l| l.split_once('='))
                .map(|(k, _)| clip(k.trim()))
                .filter(|k| !k.is_empty() && !msg.contains(&format!("`{k}`")));
            if let Some(k) = key {
                msg = format!("`{k}`: {msg}");
            }
            (line, msg)
        })
    }

    /// Writes the description back as TOML (fields that are not set are
    /// left out, so defaults stay defaults).
    pub fn to_toml(&self) -> Result<String> {
        toml::to_string(self).map_err(|e| Error::value("scene", e.to_string()))
    }

    /// Builds the scene, applying defaults and checking every value. Mesh
    /// specs that repeat are loaded once.
    ///
    /// # Errors
    ///
    /// [`Error::Value`] naming the key of a bad value, the errors of
    /// [`MeshSpec::parse`] and [`MeshSpec::load`], and [`Error::Limit`] for
    /// more than [`MAX_OBJECTS`] objects or [`MAX_LIGHTS`] lights, or more
    /// than [`MAX_TRIANGLES`] triangles or [`MAX_VERTICES`] vertices over
    /// all objects (checked from a built-in spec before it is built).
    pub fn build(&self) -> Result<BuiltScene> {
        self.build_with(None)
    }

    /// [`build`](Self::build), taking prepared meshes from `cache` and
    /// keeping the ones it prepares there (an OBJ changed on disk since is
    /// read again): for programs that build many scenes of the same meshes.
    /// The scene is the same as `build`'s.
    ///
    /// # Errors
    ///
    /// Those of [`build`](Self::build).
    pub fn build_cached(&self, cache: &MeshCache) -> Result<BuiltScene> {
        self.build_with(Some(cache))
    }

    fn build_with(&self, cache: Option<&MeshCache>) -> Result<BuiltScene> {
        self.check_counts("scene")?;
        let bad = |key: &str, reason: &str| Error::value(key, reason);
        let vec3 = |key: &str, v: Option<[f64; 3]>, default: DVec3| -> Result<DVec3> {
            match v {
                None => Ok(default),
                Some(a) if a.iter().all(|x| x.is_finite()) => Ok(DVec3::from_array(a)),
                Some(_) => Err(bad(key, "components must be finite numbers")),
            }
        };
        let num = |key: &str, v: Option<f64>, default: f64| -> Result<f64> {
            match v {
                None => Ok(default),
                Some(x) if x.is_finite() => Ok(x),
                Some(_) => Err(bad(key, "must be a finite number")),
            }
        };
        let cam = &self.camera;
        let d = Camera::default();
        let camera = Camera {
            eye: vec3("camera.eye", cam.eye, d.eye)?,
            target: vec3("camera.target", cam.target, d.target)?,
            up: vec3("camera.up", cam.up, d.up)?,
            fov_y_deg: num("camera.fov", cam.fov, d.fov_y_deg)?,
            near: num("camera.near", cam.near, d.near)?,
            far: num("camera.far", cam.far, d.far)?,
        };
        let color = |key: &str, c: Option<[f64; 3]>| vec3(key, c, DVec3::ONE).map(|c| c.as_vec3());
        let lights = if self.lights.is_empty() {
            vec![Light::default()]
        } else {
            self.lights
                .iter()
                .map(|l| match l {
                    LightDesc::Directional {
                        direction,
                        color: c,
                    } => Ok(Light::Directional {
                        direction: vec3("light.direction", Some(*direction), DVec3::ONE)?,
                        color: color("light.color", *c)?,
                    }),
                    LightDesc::Point { position, color: c } => Ok(Light::Point {
                        position: vec3("light.position", Some(*position), DVec3::ZERO)?,
                        color: color("light.color", *c)?,
                    }),
                })
                .collect::<Result<Vec<_>>>()?
        };
        let default_object = [ObjectDesc::default()];
        let descs: &[ObjectDesc] = if self.objects.is_empty() {
            &default_object
        } else {
            &self.objects
        };
        let mut meshes: HashMap<MeshKey, Arc<crate::geometry::Mesh>> = HashMap::new();
        let mut objects = Vec::with_capacity(descs.len());
        // Triangles and vertices over all objects so far.
        let mut totals = (0u64, 0u64);
        let add = |totals: &mut (u64, u64), (t, v): (u64, u64)| -> Result<()> {
            let (t, v) = (totals.0.saturating_add(t), totals.1.saturating_add(v));
            if t > MAX_TRIANGLES {
                return Err(Error::limit(
                    "scene",
                    "triangles in all objects",
                    t,
                    MAX_TRIANGLES,
                ));
            }
            if v > MAX_VERTICES {
                return Err(Error::limit(
                    "scene",
                    "vertices in all objects",
                    v,
                    MAX_VERTICES,
                ));
            }
            *totals = (t, v);
            Ok(())
        };
        // A built-in's counts follow from its spec: a scene of built-ins over
        // the limits is refused before anything is built. (Bad specs are
        // reported below, in object order.)
        let mut planned = (0u64, 0u64);
        for o in descs {
            let spec = MeshSpec::parse(o.mesh.as_deref().unwrap_or(DEFAULT_MESH));
            if let Some((t, v)) = spec.ok().and_then(|s| s.counts()) {
                // Tessellation multiplies the triangles by 4 per level; its
                // vertices are checked once it is built.
                let levels = o.tessellate.unwrap_or(0).min(MAX_TESSELLATE);
                add(&mut planned, (t << (2 * levels), v))?;
            }
        }
        for o in descs {
            let spec_text = o.mesh.as_deref().unwrap_or(DEFAULT_MESH);
            let mut spec = MeshSpec::parse(spec_text)?;
            if let (MeshSpec::Obj(p), Some(base)) = (&spec, &self.base_dir) {
                if p.is_relative() {
                    spec = MeshSpec::Obj(base.join(p));
                }
            }
            let normals = match &o.vertex_normals {
                None => VertexNormals::Exact,
                Some(s) => VertexNormals::parse(s).ok_or_else(|| {
                    bad(
                        "object.vertex_normals",
                        "must be exact, uniform, area or angle",
                    )
                })?,
            };
            let crease = o
                .crease
                .map(|d| check_crease(d).map_err(|_| bad("object.crease", CREASE_RANGE)))
                .transpose()?;
            let levels = match o.tessellate {
                Some(l) if l > MAX_TESSELLATE => {
                    return Err(bad("object.tessellate", TESSELLATE_RANGE))
                }
                l => l.unwrap_or(0),
            };
            let key = (spec.to_string(), normals, crease.map(f64::to_bits), levels);
            let mesh = match meshes.get(&key) {
                Some(m) => m.clone(),
                None => {
                    let m = prepare(&spec, normals, crease, levels, cache)?;
                    meshes.insert(key, m.clone());
                    m
                }
            };
            add(
                &mut totals,
                (mesh.triangles().len() as u64, mesh.positions().len() as u64),
            )?;
            let scale = vec3("object.scale", o.scale, DVec3::ONE)?;
            if scale.x * scale.y * scale.z == 0.0 {
                return Err(bad("object.scale", "no component may be 0"));
            }
            let r = vec3("object.rotate", o.rotate, DVec3::ZERO)?;
            let rotation = DQuat::from_euler(
                glam::EulerRot::ZYX,
                r.z.to_radians(),
                r.y.to_radians(),
                r.x.to_radians(),
            );
            let translate = vec3("object.translate", o.translate, DVec3::ZERO)?;
            let material = o.material.build()?;
            objects.push(Object {
                mesh,
                model: DAffine3::from_scale_rotation_translation(scale, rotation, translate),
                material,
            });
        }
        let background = vec3("background", self.background, DVec3::ZERO)?.as_vec3();
        let cull = match self.cull.as_deref() {
            None | Some("none") => Cull::None,
            Some("back") => Cull::Back,
            Some(_) => return Err(bad("cull", "must be none or back")),
        };
        let scene = Scene {
            camera,
            lights,
            objects,
            background,
        };
        scene.validate()?;
        Ok(BuiltScene {
            scene,
            width: self.width.unwrap_or(512),
            height: self.height.unwrap_or(512),
            cull,
        })
    }
}

impl MaterialDesc {
    fn build(&self) -> Result<Material> {
        let d = Material::default();
        let num = |key: &str, v: Option<f64>, default: f32| -> Result<f32> {
            match v {
                None => Ok(default),
                Some(x) if x.is_finite() && x >= 0.0 => Ok(x as f32),
                Some(_) => Err(Error::value(key, "must be a finite number ≥ 0")),
            }
        };
        let albedo = match self.albedo {
            None => d.albedo,
            Some(a) if a.iter().all(|x| x.is_finite() && (0.0..=1.0).contains(x)) => {
                Vec3::new(a[0] as f32, a[1] as f32, a[2] as f32)
            }
            Some(_) => {
                return Err(Error::value(
                    "material.albedo",
                    "components must be in [0, 1]",
                ))
            }
        };
        let specular = match &self.specular {
            None => d.specular,
            Some(s) => SpecularModel::parse(s)
                .ok_or_else(|| Error::value("material.specular", "must be phong or blinn"))?,
        };
        let mirror = match self.mirror {
            None => d.mirror,
            Some(x) if (0.0..=1.0).contains(&x) => x as f32,
            Some(_) => {
                return Err(Error::value(
                    "material.mirror",
                    "must be a number from 0 to 1",
                ))
            }
        };
        let reflection_fix = match &self.reflection_fix {
            None => d.reflection_fix,
            Some(s) => ReflectionFix::parse(s).ok_or_else(|| {
                Error::value("material.reflection_fix", "must be geometric or none")
            })?,
        };
        Ok(Material {
            albedo,
            ambient: num("material.ambient", self.ambient, d.ambient)?,
            kd: num("material.kd", self.kd, d.kd)?,
            ks: num("material.ks", self.ks, d.ks)?,
            shininess: num("material.shininess", self.shininess, d.shininess)?,
            specular,
            mirror,
            reflection_fix,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unknown_keys_name_the_key_and_line() {
        let (line, msg) = SceneFile::parse("width = 10\n[camera]\nfob = 3\n").unwrap_err();
        assert_eq!(line, Some(3));
        assert!(msg.contains("fob"), "{msg}");
        let (line, msg) =
            SceneFile::parse("[[object]]\nmesh = 'cube'\n[object.material]\nks = 'x'\n")
                .unwrap_err();
        assert_eq!(line, Some(4));
        assert!(msg.contains("`ks`"), "{msg}");
        let (_, msg) =
            SceneFile::parse("[[light]]\ntype = 'spot'\ndirection = [1,1,1]\n").unwrap_err();
        assert!(msg.contains("spot"), "{msg}");
    }

    #[test]
    fn bad_values_name_the_key() {
        let f = SceneFile::parse("[camera]\nfov = nan\n").unwrap();
        assert!(f.build().unwrap_err().to_string().contains("camera.fov"));
        let f = SceneFile::parse("[[object]]\nscale = [1, 0, 1]\n").unwrap();
        assert!(f.build().unwrap_err().to_string().contains("object.scale"));
        let f = SceneFile::parse("[[object]]\n[object.material]\nalbedo = [2, 0, 0]\n").unwrap();
        assert!(f.build().unwrap_err().to_string().contains("albedo"));
        let f = SceneFile::parse("[camera]\neye = [0, 0, 0]\n").unwrap();
        assert!(f
            .build()
            .unwrap_err()
            .to_string()
            .contains("eye equals target"));
    }

    #[test]
    fn empty_file_is_the_default_scene() {
        let b = SceneFile::parse("").unwrap().build().unwrap();
        assert_eq!((b.width, b.height), (512, 512));
        assert_eq!(b.scene.objects.len(), 1);
        assert_eq!(b.scene.objects[0].mesh.name(), DEFAULT_MESH);
        assert_eq!(b.scene.lights, vec![Light::default()]);
        assert_eq!(b.scene.camera, Camera::default());
    }

    /// A folder of its own under the system's temporary folder.
    fn scratch(name: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("shadelab-{name}-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        dir
    }

    fn same_mesh(a: &Mesh, b: &Mesh) -> bool {
        a.positions() == b.positions()
            && a.normals() == b.normals()
            && a.triangles() == b.triangles()
    }

    const TRIANGLE: &str = "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n";
    const SQUARE: &str = "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nf 1 2 3\nf 2 4 3\n";

    #[test]
    fn a_cached_build_shares_its_meshes_and_equals_the_plain_build() {
        let dir = scratch("cache-share");
        std::fs::write(dir.join("t.obj"), SQUARE).unwrap();
        let text = "[[object]]\nmesh = 'sphere:12x6'\ncrease = 30\n\
                    [[object]]\nmesh = 't.obj'\nvertex_normals = 'area'\n";
        let mut f = SceneFile::parse(text).unwrap();
        f.base_dir = Some(dir.clone());
        let cache = MeshCache::new(8, u64::MAX);
        let (a, b, plain) = (
            f.build_cached(&cache).unwrap(),
            f.build_cached(&cache).unwrap(),
            f.build().unwrap(),
        );
        assert_eq!(cache.len(), 2);
        for ((a, b), p) in a
            .scene
            .objects
            .iter()
            .zip(&b.scene.objects)
            .zip(&plain.scene.objects)
        {
            assert!(
                Arc::ptr_eq(&a.mesh, &b.mesh),
                "the second build prepared {} again",
                a.mesh.name()
            );
            assert!(same_mesh(&a.mesh, &p.mesh), "{}", a.mesh.name());
            assert!(!Arc::ptr_eq(&a.mesh, &p.mesh));
        }
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn an_obj_changed_on_disk_is_read_again() {
        let dir = scratch("cache-changed");
        let obj = dir.join("t.obj");
        std::fs::write(&obj, TRIANGLE).unwrap();
        let mut f = SceneFile::parse("[[object]]\nmesh = 't.obj'\n").unwrap();
        f.base_dir = Some(dir.clone());
        let cache = MeshCache::new(8, u64::MAX);
        let triangles = |b: &BuiltScene| b.scene.objects[0].mesh.triangles().len();
        assert_eq!(triangles(&f.build_cached(&cache).unwrap()), 1);
        std::fs::write(&obj, SQUARE).unwrap();
        assert_eq!(triangles(&f.build_cached(&cache).unwrap()), 2);
        // Gone: the error of loading it, not the cached mesh.
        std::fs::remove_file(&obj).unwrap();
        assert!(f.build_cached(&cache).is_err());
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_tessellated_build_starts_from_the_cached_mesh() {
        let cache = MeshCache::new(8, u64::MAX);
        let plain = SceneFile::parse("[[object]]\nmesh = 'icosphere:1'\n").unwrap();
        let tess = SceneFile::parse("[[object]]\nmesh = 'icosphere:1'\ntessellate = 2\n").unwrap();
        let base = plain.build_cached(&cache).unwrap();
        let t = tess.build_cached(&cache).unwrap();
        // The untessellated mesh once, and the tessellated one.
        assert_eq!(cache.len(), 2);
        let t0 = &t.scene.objects[0].mesh;
        assert_eq!(
            t0.triangles().len(),
            16 * base.scene.objects[0].mesh.triangles().len()
        );
        assert!(same_mesh(t0, &tess.build().unwrap().scene.objects[0].mesh));
        let again = tess.build_cached(&cache).unwrap();
        assert!(Arc::ptr_eq(t0, &again.scene.objects[0].mesh));
    }
}
