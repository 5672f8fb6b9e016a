//! Renders a glossy sphere in every shading mode and writes one PNG each.
//!
//! `cargo run --release --example every_mode [OUT_DIR]`

use shadelab::geometry::uv_sphere;
use shadelab::{Material, Object, RenderOptions, Renderer, Scene, Shading};

fn main() -> Result<(), shadelab::Error> {
    let out = std::env::args().nth(1).unwrap_or_else(|| ".".into());
    // A coarse sphere shows where each scheme goes wrong.
    let sphere = Object::new(uv_sphere(16, 8)?).with_material(Material {
        shininess: 100.0,
        ..Material::default()
    });
    let scene = Scene::with_object(sphere);
    let mut renderer = Renderer::new();
    for mode in Shading::ALL {
        let image = renderer.render(&scene, &RenderOptions::new(384, 384, mode))?;
        let path = std::path::Path::new(&out).join(format!("sphere-{mode}.png"));
        image.save_png(&path)?;
        println!("wrote {}", path.display());
    }
    Ok(())
}
