//! Loads an OBJ file, estimates its normals if it has none, and renders it
//! with Phong shading.
//!
//! `cargo run --release --example load_obj -- model.obj [out.png]`
//!
//! Without arguments it writes a small OBJ (a torus) to the temp folder
//! first, so the example runs anywhere.

use glam::DVec3;
use shadelab::geometry::{load_obj, torus};
use shadelab::{Object, RenderOptions, Scene, Shading};

fn main() -> Result<(), shadelab::Error> {
    let mut args = std::env::args().skip(1);
    let path = match args.next() {
        Some(p) => std::path::PathBuf::from(p),
        None => {
            let p = std::env::temp_dir().join("shadelab-example-torus.obj");
            let mut text = Vec::new();
            torus(48, 24)?
                .write_obj(&mut text)
                .map_err(|source| shadelab::Error::Io {
                    path: p.clone(),
                    source,
                })?;
            shadelab::image::write_atomic(&p, &text)?;
            p
        }
    };
    let out = args.next().unwrap_or_else(|| "load_obj.png".into());
    let mesh = load_obj(&path)?;
    println!(
        "{}: {} vertices, {} triangles",
        mesh.name(),
        mesh.positions().len(),
        mesh.triangles().len()
    );

    // Frame the mesh: look at its bounding-box centre from a distance that fits it.
    let (lo, hi) = mesh.positions().iter().fold(
        (DVec3::splat(f64::MAX), DVec3::splat(f64::MIN)),
        |(lo, hi), p| (lo.min(p.as_dvec3()), hi.max(p.as_dvec3())),
    );
    let centre = (lo + hi) / 2.0;
    let radius = (hi - lo).length() / 2.0;
    let mut scene = Scene::with_object(Object::new(mesh));
    scene.camera.target = centre;
    scene.camera.eye = centre + DVec3::new(0.3, 0.4, 1.0).normalize() * radius * 2.8;
    scene.camera.near = radius * 0.01;
    scene.camera.far = radius * 10.0;
    let image = shadelab::render(&scene, &RenderOptions::new(512, 512, Shading::Phong))?;
    image.save_png(std::path::Path::new(&out))?;
    println!("wrote {out}");
    Ok(())
}
