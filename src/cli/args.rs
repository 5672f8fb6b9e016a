//! Scene options shared by every subcommand (the contract of `docs/conventions.md`).
//!
//! Every scene flag is optional here so that a `--scene` file can supply
//! it; the defaults are applied when the scene is built.

use std::path::PathBuf;

use anyhow::{anyhow, Result};
use clap::Args;
use glam::DVec3;
use shadelab::geometry::VertexNormals;
use shadelab::scene::file::{BuiltScene, LightDesc, ObjectDesc, SceneFile};
use shadelab::{Cull, ReflectionFix, SpecularModel};

/// Parses `x,y,z` into three finite numbers.
pub fn parse_vec3(s: &str) -> Result<DVec3, String> {
    let parts: Vec<&str> = s.split(',').map(str::trim).collect();
    if parts.len() != 3 {
        return Err(format!(
            "expected three comma-separated numbers like 1,0.5,-2, got `{s}`"
        ));
    }
    let mut v = [0.0; 3];
    for (slot, p) in v.iter_mut().zip(&parts) {
        let x: f64 = p.parse().map_err(|_| format!("`{p}` is not a number"))?;
        if !x.is_finite() {
            return Err(format!("`{p}` is not a finite number"));
        }
        *slot = x;
    }
    Ok(DVec3::from_array(v))
}

/// Parses one finite number.
pub fn parse_finite(s: &str) -> Result<f64, String> {
    let x: f64 = s
        .trim()
        .parse()
        .map_err(|_| format!("`{s}` is not a number"))?;
    if x.is_finite() {
        Ok(x)
    } else {
        Err(format!("`{s}` is not a finite number"))
    }
}

fn parse_size(s: &str) -> Result<u32, String> {
    let n: u32 = s
        .trim()
        .parse()
        .map_err(|_| format!("`{s}` is not a whole number of pixels"))?;
    if n == 0 || n > shadelab::render::MAX_DIMENSION {
        return Err(format!(
            "must be 1 to {} pixels",
            shadelab::render::MAX_DIMENSION
        ));
    }
    Ok(n)
}

fn parse_vertex_normals(s: &str) -> Result<VertexNormals, String> {
    VertexNormals::parse(s)
        .ok_or_else(|| format!("`{s}` is not one of exact, uniform, area, angle"))
}

fn parse_crease(s: &str) -> Result<f64, String> {
    let x = parse_finite(s)?;
    shadelab::geometry::check_crease(x)
        .map_err(|_| format!("`{s}`: {}", shadelab::scene::file::CREASE_RANGE))
}

fn parse_tessellate(s: &str) -> Result<u32, String> {
    let bad = || format!("`{s}`: {}", shadelab::scene::file::TESSELLATE_RANGE);
    let n: u32 = s.trim().parse().map_err(|_| bad())?;
    if n > shadelab::geometry::MAX_TESSELLATE {
        return Err(bad());
    }
    Ok(n)
}

fn parse_specular(s: &str) -> Result<SpecularModel, String> {
    SpecularModel::parse(s).ok_or_else(|| format!("`{s}` is not one of phong, blinn"))
}

fn parse_mirror(s: &str) -> Result<f64, String> {
    match s.trim().parse::<f64>() {
        Ok(x) if (0.0..=1.0).contains(&x) => Ok(x),
        _ => Err(format!("`{s}` is not a number from 0 to 1")),
    }
}

fn parse_fix(s: &str) -> Result<ReflectionFix, String> {
    ReflectionFix::parse(s).ok_or_else(|| format!("`{s}` is not one of geometric, none"))
}

fn parse_cull(s: &str) -> Result<Cull, String> {
    match s {
        "back" => Ok(Cull::Back),
        "none" => Ok(Cull::None),
        _ => Err(format!("`{s}` is not one of back, none")),
    }
}

/// The scene flags of the CLI contract.
#[derive(Debug, Clone, Default, Args)]
pub struct SceneArgs {
    /// A TOML scene file (camera, lights, objects); flags given here override it
    #[arg(long, value_name = "FILE.toml")]
    pub scene: Option<PathBuf>,
    /// Mesh: sphere:SxR, icosphere:L, torus:SxR, cube, plane, or an OBJ file [default: sphere:16x8]
    #[arg(long, value_name = "SPEC")]
    pub mesh: Option<String>,
    /// Image width in pixels [default: 512]
    #[arg(long, value_name = "N", value_parser = parse_size)]
    pub width: Option<u32>,
    /// Image height in pixels [default: 512]
    #[arg(long, value_name = "N", value_parser = parse_size)]
    pub height: Option<u32>,
    /// Camera position [default: 0,0,3]
    #[arg(long, value_name = "X,Y,Z", value_parser = parse_vec3, allow_hyphen_values = true)]
    pub eye: Option<DVec3>,
    /// Point the camera looks at [default: 0,0,0]
    #[arg(long, value_name = "X,Y,Z", value_parser = parse_vec3, allow_hyphen_values = true)]
    pub target: Option<DVec3>,
    /// Camera up direction [default: 0,1,0]
    #[arg(long, value_name = "X,Y,Z", value_parser = parse_vec3, allow_hyphen_values = true)]
    pub up: Option<DVec3>,
    /// Vertical field of view in degrees, in (0, 180) [default: 45]
    #[arg(long, value_name = "DEG", value_parser = parse_finite)]
    pub fov: Option<f64>,
    /// Near clip distance [default: 0.1]
    #[arg(long, value_name = "Z", value_parser = parse_finite)]
    pub near: Option<f64>,
    /// Far clip distance [default: 100]
    #[arg(long, value_name = "Z", value_parser = parse_finite)]
    pub far: Option<f64>,
    /// Model scale; non-uniform scales turn a sphere into an ellipsoid [default: 1,1,1]
    #[arg(long, value_name = "SX,SY,SZ", value_parser = parse_vec3, allow_hyphen_values = true)]
    pub model_scale: Option<DVec3>,
    /// Direction toward the (directional) light [default: 1,1,1]
    #[arg(long, value_name = "X,Y,Z", value_parser = parse_vec3, allow_hyphen_values = true)]
    pub light_dir: Option<DVec3>,
    /// Light colour, linear RGB [default: 1,1,1]
    #[arg(long, value_name = "R,G,B", value_parser = parse_vec3)]
    pub light_color: Option<DVec3>,
    /// Surface albedo, linear RGB in [0, 1] [default: 0.8,0.2,0.2]
    #[arg(long, value_name = "R,G,B", value_parser = parse_vec3)]
    pub albedo: Option<DVec3>,
    /// Ambient factor [default: 0.05]
    #[arg(long, value_name = "A", value_parser = parse_finite)]
    pub ambient: Option<f64>,
    /// Diffuse factor [default: 1.0]
    #[arg(long, value_name = "K", value_parser = parse_finite)]
    pub kd: Option<f64>,
    /// Specular factor; 0 disables the specular term [default: 0.5]
    #[arg(long, value_name = "K", value_parser = parse_finite)]
    pub ks: Option<f64>,
    /// Specular exponent [default: 64]
    #[arg(long, value_name = "S", value_parser = parse_finite)]
    pub shininess: Option<f64>,
    /// Specular lobe: phong or blinn [default: phong]
    #[arg(long, value_name = "MODEL", value_parser = parse_specular)]
    pub specular: Option<SpecularModel>,
    /// Mirror factor, 0 to 1: that much of the environment in the reflected view direction is added [default: 0]
    #[arg(long, value_name = "K", value_parser = parse_mirror, allow_hyphen_values = true)]
    pub mirror: Option<f64>,
    /// Reflections below the geometric triangle: geometric (bent onto it) or none (black) [default: geometric]
    #[arg(long, value_name = "FIX", value_parser = parse_fix)]
    pub reflection_fix: Option<ReflectionFix>,
    /// Back-face culling: back or none [default: none]
    #[arg(long, value_name = "MODE", value_parser = parse_cull)]
    pub cull: Option<Cull>,
    /// Vertex normals: exact (the mesh's own), or estimated with uniform, area or angle weights [default: exact]
    #[arg(long, value_name = "MODE", value_parser = parse_vertex_normals)]
    pub vertex_normals: Option<VertexNormals>,
    /// Crease angle in degrees (0 to 180): estimate vertex normals and split them along edges sharper than this [default: no splitting]
    #[arg(long, value_name = "DEG", value_parser = parse_crease, allow_hyphen_values = true)]
    pub crease: Option<f64>,
    /// Phong tessellation levels (0 to 6): each level splits every triangle into 4 on its curved patch, for round silhouettes [default: 0]
    #[arg(long, value_name = "N", value_parser = parse_tessellate, allow_hyphen_values = true)]
    pub tessellate: Option<u32>,
}

impl SceneArgs {
    /// The scene file (or the empty default) with every given flag written
    /// over it: flags on the command line win. Object flags apply to every
    /// object; `--light-dir`/`--light-color` replace the lights with one
    /// directional light.
    pub fn scene_file(&self) -> Result<SceneFile> {
        let mut f = match &self.scene {
            Some(path) => SceneFile::load(path)?,
            None => SceneFile::default(),
        };
        let a3 = |v: DVec3| v.to_array();
        f.width = self.width.or(f.width);
        f.height = self.height.or(f.height);
        if let Some(c) = self.cull {
            f.cull = Some(if c == Cull::Back { "back" } else { "none" }.into());
        }
        let cam = &mut f.camera;
        cam.eye = self.eye.map(a3).or(cam.eye);
        cam.target = self.target.map(a3).or(cam.target);
        cam.up = self.up.map(a3).or(cam.up);
        cam.fov = self.fov.or(cam.fov);
        cam.near = self.near.or(cam.near);
        cam.far = self.far.or(cam.far);
        if self.light_dir.is_some() || self.light_color.is_some() {
            f.lights = vec![LightDesc::Directional {
                direction: a3(self.light_dir.unwrap_or(DVec3::ONE)),
                color: self.light_color.map(a3),
            }];
        }
        if f.objects.is_empty() {
            f.objects.push(ObjectDesc::default());
        }
        for o in &mut f.objects {
            if let Some(m) = &self.mesh {
                o.mesh = Some(m.clone());
            }
            o.scale = self.model_scale.map(a3).or(o.scale);
            if let Some(v) = self.vertex_normals {
                o.vertex_normals = Some(v.name().into());
            }
            o.crease = self.crease.or(o.crease);
            o.tessellate = self.tessellate.or(o.tessellate);
            let m = &mut o.material;
            m.albedo = self.albedo.map(a3).or(m.albedo);
            m.ambient = self.ambient.or(m.ambient);
            m.kd = self.kd.or(m.kd);
            m.ks = self.ks.or(m.ks);
            m.shininess = self.shininess.or(m.shininess);
            if let Some(s) = self.specular {
                m.specular = Some(s.name().into());
            }
            m.mirror = self.mirror.or(m.mirror);
            if let Some(f) = self.reflection_fix {
                m.reflection_fix = Some(f.name().into());
            }
        }
        Ok(f)
    }

    /// Builds the scene the file and flags describe.
    pub fn build(&self) -> Result<BuiltScene> {
        Ok(self.scene_file()?.build()?)
    }

    /// [`build`](Self::build) with the meshes of `cache` (see
    /// [`shadelab::scene::MeshCache`]).
    pub fn build_cached(&self, cache: &shadelab::scene::MeshCache) -> Result<BuiltScene> {
        Ok(self.scene_file()?.build_cached(cache)?)
    }

    /// A label for the scene's mesh(es).
    pub fn mesh_label(built: &BuiltScene) -> String {
        let names: Vec<&str> = built.scene.objects.iter().map(|o| o.mesh.name()).collect();
        match names.as_slice() {
            [one] => one.to_string(),
            _ => format!("{} objects", names.len()),
        }
    }
}

/// An output path, checked before any work is done: its folder must exist.
pub fn check_output(path: &std::path::Path) -> Result<()> {
    let dir = path.parent().filter(|d| !d.as_os_str().is_empty());
    if let Some(d) = dir {
        if !d.is_dir() {
            return Err(anyhow!(
                "cannot write {}: folder {} does not exist",
                path.display(),
                d.display()
            ));
        }
    }
    if path.is_dir() {
        return Err(anyhow!("cannot write {}: it is a folder", path.display()));
    }
    Ok(())
}
