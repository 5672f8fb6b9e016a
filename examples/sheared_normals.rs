//! Why normals need the inverse transpose: shear a sphere, transform its
//! normals both ways, and measure how far each is from perpendicular to the
//! sheared surface.
//!
//! `cargo run --release --example sheared_normals`

use glam::{DAffine3, DMat3, DVec3};
use shadelab::geometry::uv_sphere;
use shadelab::scene::{normal_matrix, transform_normal};
use shadelab::{Object, RenderOptions, Scene, Shading};

fn main() -> Result<(), shadelab::Error> {
    // x' = x + 0.8·y: a positive x-shear.
    let shear = DMat3::from_cols(DVec3::X, DVec3::new(0.8, 1.0, 0.0), DVec3::Z);
    let nm = normal_matrix(shear)?;
    let mesh = uv_sphere(32, 16)?;

    // A normal is right when it is perpendicular to the transformed tangents.
    let (mut worst_naive, mut worst_right) = (0.0f64, 0.0f64);
    for n in mesh.normals().iter().skip(40).take(200) {
        let n64 = n.as_dvec3();
        let t1 = n64.any_orthonormal_vector();
        let t2 = n64.cross(t1);
        let (a1, a2) = (shear * t1, shear * t2);
        let naive = (shear * n64).normalize();
        let right = transform_normal(&nm, *n).as_dvec3();
        for t in [a1.normalize(), a2.normalize()] {
            worst_naive = worst_naive.max(naive.dot(t).abs());
            worst_right = worst_right.max(right.dot(t).abs());
        }
    }
    println!("largest |n·t| over 200 vertices of the sheared sphere:");
    println!("  normals transformed like directions (A·n):  {worst_naive:.3}");
    println!("  normals transformed by the inverse transpose: {worst_right:.2e}");

    let model = DAffine3::from_mat3(shear);
    let scene = Scene::with_object(Object::new(mesh).with_model(model));
    let image = shadelab::render(&scene, &RenderOptions::new(384, 384, Shading::Phong))?;
    image.save_png(std::path::Path::new("sheared.png"))?;
    println!("wrote sheared.png");
    Ok(())
}
