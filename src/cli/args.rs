//! Scene options shared by every subcommand (CONVENTIONS.md's contract).
//!
//! Every scene flag is optional here so that a `--scene` file can supply
//! it; the defaults are applied when the scene is built.

use std::path::PathBuf;

use anyhow::{anyhow, Context, Result};
use clap::Args;
use glam::{DAffine3, DVec3, Vec3};
use shadelab::geometry::{MeshSpec, VertexNormals};
use shadelab::{Cull, Light, Material, Object, Scene, SpecularModel};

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

fn parse_specular(s: &str) -> Result<SpecularModel, String> {
    SpecularModel::parse(s).ok_or_else(|| format!("`{s}` is not one of phong, blinn"))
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
    /// Back-face culling: back or none [default: none]
    #[arg(long, value_name = "MODE", value_parser = parse_cull)]
    pub cull: Option<Cull>,
    /// Vertex normals: exact (the mesh's own), or estimated with uniform, area or angle weights [default: exact]
    #[arg(long, value_name = "MODE", value_parser = parse_vertex_normals)]
    pub vertex_normals: Option<VertexNormals>,
}

/// A scene built from the flags, with the image settings that go with it.
pub struct BuiltScene {
    /// The scene.
    pub scene: Scene,
    /// Image width.
    pub width: u32,
    /// Image height.
    pub height: u32,
    /// Culling.
    pub cull: Cull,
    /// The mesh spec as given (for labels).
    pub mesh_label: String,
}

fn v3(v: DVec3) -> Vec3 {
    v.as_vec3()
}

impl SceneArgs {
    /// The spec string with its default.
    pub fn mesh_spec(&self) -> &str {
        self.mesh.as_deref().unwrap_or("sphere:16x8")
    }

    /// Loads the mesh (after `--vertex-normals`) and its model transform.
    pub fn load_mesh(&self) -> Result<(shadelab::geometry::Mesh, DAffine3)> {
        let spec = MeshSpec::parse(self.mesh_spec())?;
        let mesh = spec
            .load()?
            .with_vertex_normals(self.vertex_normals.unwrap_or_default());
        let scale = self.model_scale.unwrap_or(DVec3::ONE);
        if scale.x * scale.y * scale.z == 0.0 {
            return Err(anyhow!("invalid --model-scale: no component may be 0"));
        }
        Ok((mesh, DAffine3::from_scale(scale)))
    }

    /// Builds the scene the flags describe.
    pub fn build(&self) -> Result<BuiltScene> {
        let (mesh, model) = self.load_mesh()?;
        let d = Material::default();
        let material = Material {
            albedo: self.albedo.map(v3).unwrap_or(d.albedo),
            ambient: self.ambient.map_or(d.ambient, |x| x as f32),
            kd: self.kd.map_or(d.kd, |x| x as f32),
            ks: self.ks.map_or(d.ks, |x| x as f32),
            shininess: self.shininess.map_or(d.shininess, |x| x as f32),
            specular: self.specular.unwrap_or(d.specular),
        };
        let mut scene =
            Scene::with_object(Object::new(mesh).with_model(model).with_material(material));
        scene.lights = vec![Light::Directional {
            direction: self.light_dir.unwrap_or(DVec3::ONE),
            color: self.light_color.map(v3).unwrap_or(Vec3::ONE),
        }];
        let c = &mut scene.camera;
        c.eye = self.eye.unwrap_or(c.eye);
        c.target = self.target.unwrap_or(c.target);
        c.up = self.up.unwrap_or(c.up);
        c.fov_y_deg = self.fov.unwrap_or(c.fov_y_deg);
        c.near = self.near.unwrap_or(c.near);
        c.far = self.far.unwrap_or(c.far);
        scene.validate().context("invalid scene")?;
        Ok(BuiltScene {
            scene,
            width: self.width.unwrap_or(512),
            height: self.height.unwrap_or(512),
            cull: self.cull.unwrap_or_default(),
            mesh_label: self.mesh_spec().to_string(),
        })
    }
}

/// An output path, checked before any work is done: its folder must exist.
pub fn check_output(path: &PathBuf) -> Result<()> {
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
