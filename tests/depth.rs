//! Depth precision: surfaces 10⁻⁴ apart (relative to their distance)
//! resolve in either draw order for near planes from 10⁻³ to 0.1 and
//! `far/near` up to 10⁶; a mesh that cuts itself at a shallow angle shows
//! the cut where the analytic line projects; the far plane still clips.
//!
//! The oracles are independent of the renderer: rays and planes in `f64`
//! and the projection of CONVENTIONS.md (`common::project`).

mod common;

use glam::{DVec3, Vec3};
use shadelab::geometry::Mesh;
use shadelab::{Camera, Light, Material, Object, RenderOptions, Renderer, Scene, Shading, Skips};

const FOV: f64 = 45.0;

/// A camera at the origin looking along `dir`.
fn camera(near: f64, far: f64, dir: DVec3) -> Camera {
    Camera {
        eye: DVec3::ZERO,
        target: dir,
        up: DVec3::Y,
        fov_y_deg: FOV,
        near,
        far,
    }
}

/// A parallelogram `centre ± ex ± ey` whose vertex normals are `normal`.
#[derive(Clone, Copy)]
struct Quad {
    centre: DVec3,
    ex: DVec3,
    ey: DVec3,
    normal: DVec3,
}

impl Quad {
    fn corners(&self) -> [DVec3; 4] {
        let (c, x, y) = (self.centre, self.ex, self.ey);
        [c - x - y, c + x - y, c + x + y, c - x + y]
    }

    /// The plane's unit normal (not the shading normal).
    fn plane_normal(&self) -> DVec3 {
        self.ex.cross(self.ey).normalize()
    }

    /// Where the ray from the origin along `r` meets the plane, as the ray
    /// parameter and the local coordinates (±1 at the edges).
    fn hit(&self, r: DVec3) -> (f64, f64, f64) {
        let n = self.plane_normal();
        let t = n.dot(self.centre) / n.dot(r);
        let p = t * r - self.centre;
        (
            t,
            p.dot(self.ex) / self.ex.length_squared(),
            p.dot(self.ey) / self.ey.length_squared(),
        )
    }
}

/// One mesh holding `quads` in order (world coordinates, two triangles
/// each).
fn mesh(quads: &[Quad]) -> Mesh {
    let (mut pos, mut nrm, mut tri) = (Vec::new(), Vec::new(), Vec::new());
    for q in quads {
        let base = pos.len() as u32;
        for c in q.corners() {
            pos.push(c.as_vec3());
            nrm.push(q.normal.as_vec3());
        }
        tri.push([base, base + 1, base + 2]);
        tri.push([base, base + 2, base + 3]);
    }
    Mesh::new("quads", pos, nrm, tri).unwrap()
}

/// White, lit by a light along `light`: a quad whose normals face the
/// light is white (255), one whose normals face away is the ambient 0.2
/// (124 in sRGB).
fn scene(cam: Camera, light: DVec3, meshes: Vec<Mesh>) -> Scene {
    let material = Material {
        albedo: Vec3::ONE,
        ambient: 0.2,
        kd: 0.8,
        ks: 0.0,
        ..Material::default()
    };
    Scene {
        camera: cam,
        lights: vec![Light::Directional {
            direction: light,
            color: Vec3::ONE,
        }],
        objects: meshes
            .into_iter()
            .map(|m| Object::new(m).with_material(material))
            .collect(),
        background: Vec3::ZERO,
    }
}

/// What a pixel shows: 0 background, 1 a lit quad, 2 an unlit one, 3
/// anything else.
fn class(px: [u8; 4]) -> u8 {
    match px[0] {
        0 => 0,
        250..=255 => 1,
        100..=150 => 2,
        _ => 3,
    }
}

fn render(scene: &Scene, w: u32, h: u32, skips: Skips) -> Vec<u8> {
    let opts = RenderOptions {
        skips,
        threads: 1,
        ..RenderOptions::new(w, h, Shading::Phong)
    };
    let img = Renderer::new().render(scene, &opts).unwrap();
    img.as_rgba()
        .chunks_exact(4)
        .map(|p| class([p[0], p[1], p[2], p[3]]))
        .collect()
}

/// The ray from the eye through the centre of pixel `(i, j)`, from the
/// conventions (NDC from the pixel centre, then the camera frame).
fn ray(cam: &Camera, w: u32, h: u32, i: u32, j: u32) -> DVec3 {
    let f = (cam.target - cam.eye).normalize();
    let s = f.cross(cam.up).normalize();
    let u = s.cross(f);
    let t = (cam.fov_y_deg.to_radians() / 2.0).tan();
    let x = ((i as f64 + 0.5) / w as f64) * 2.0 - 1.0;
    let y = 1.0 - ((j as f64 + 0.5) / h as f64) * 2.0;
    f + s * (x * t * w as f64 / h as f64) + u * (y * t)
}

fn project(cam: &Camera, w: u32, h: u32, p: DVec3) -> (f64, f64) {
    common::project(cam.eye, cam.target, cam.up, cam.fov_y_deg, w, h, p)
}

/// The signed distance in pixels from `p` to the line through `a` and `b`.
fn line_distance(a: (f64, f64), b: (f64, f64), p: (f64, f64)) -> f64 {
    let (dx, dy) = (b.0 - a.0, b.1 - a.1);
    ((p.0 - a.0) * dy - (p.1 - a.1) * dx) / (dx * dx + dy * dy).sqrt()
}

/// The quads facing the camera along `dir` at `distance`, the far one
/// `gap·distance` behind the near one and larger, both turned by `tilt`
/// about an axis across the view: (near, far). The near one's normals
/// face the light (along −`dir`), the far one's away from it.
fn facing_pair(dir: DVec3, distance: f64, gap: f64, tilt: f64) -> (Quad, Quad) {
    let f = dir.normalize();
    let s = f.cross(DVec3::Y).normalize();
    let u = s.cross(f);
    // The plane normal toward the camera, turned about `u`.
    let n = -f * tilt.cos() + s * tilt.sin();
    let ex = u.cross(n).normalize();
    let ey = n.cross(ex);
    let c = f * distance;
    let near = Quad {
        centre: c,
        ex: ex * 0.2 * distance,
        ey: ey * 0.2 * distance,
        normal: -f,
    };
    let far = Quad {
        centre: c - n * gap * distance,
        ex: ex * 0.3 * distance,
        ey: ey * 0.3 * distance,
        normal: f,
    };
    (near, far)
}

/// Facing quads 10⁻⁴ apart (relative to their distance) at distances
/// across each range, square on and turned, drawn near-first and
/// far-first as two objects (with the occlusion skips, which reorder
/// objects, and without) and as one mesh: at every pixel more than a pixel
/// inside the near quad's outline the near quad shows.
#[test]
fn facing_quads_a_ten_thousandth_apart_resolve_in_either_order() {
    let (w, h) = (96, 72);
    let dir = DVec3::new(0.3, -0.2, -1.0).normalize();
    let mut checked = 0usize;
    let mut failures = Vec::new();
    for near in [1e-3, 1e-2, 0.1] {
        for ratio in [1e3, 1e6] {
            let far = near * ratio;
            let cam = camera(near, far, dir);
            // From just beyond the near plane to half the far distance.
            let mut distances = vec![near * (1.0 + 1e-3)];
            distances.extend((0..5).map(|k| 2.0 * near * (ratio / 4.0).powf(k as f64 / 4.0)));
            for &d in &distances {
                for tilt in [0.0, 0.6] {
                    let (nq, fq) = facing_pair(dir, d, 1e-4, tilt);
                    let orders: [(&str, Vec<Mesh>, Skips); 6] = [
                        ("near first", vec![mesh(&[nq]), mesh(&[fq])], Skips::ALL),
                        ("far first", vec![mesh(&[fq]), mesh(&[nq])], Skips::ALL),
                        (
                            "near first, no skips",
                            vec![mesh(&[nq]), mesh(&[fq])],
                            Skips::NONE,
                        ),
                        (
                            "far first, no skips",
                            vec![mesh(&[fq]), mesh(&[nq])],
                            Skips::NONE,
                        ),
                        ("one mesh, near first", vec![mesh(&[nq, fq])], Skips::ALL),
                        ("one mesh, far first", vec![mesh(&[fq, nq])], Skips::ALL),
                    ];
                    for (order, meshes, skips) in orders {
                        let img = render(&scene(cam, -dir, meshes), w, h, skips);
                        let (mut wrong, mut inside, mut far_seen) = (0, 0, 0);
                        for j in 0..h {
                            for i in 0..w {
                                let px = img[(j * w + i) as usize];
                                far_seen += (px == 2) as usize;
                                let r = ray(&cam, w, h, i, j);
                                let (t, a, b) = nq.hit(r);
                                // Well inside the near quad (a pixel is at
                                // most this much of it), not cut by the
                                // near plane.
                                let px_size = 2.0 * (FOV.to_radians() / 2.0).tan() / h as f64;
                                let edge = 1.0 - 3.0 * px_size * t / (0.2 * d * tilt.cos());
                                let depth = t * r.dot(dir);
                                if a.abs() > edge || b.abs() > edge || depth < near * (1.0 + 1e-5) {
                                    continue;
                                }
                                inside += 1;
                                if px != 1 {
                                    wrong += 1;
                                }
                            }
                        }
                        checked += inside;
                        assert!(inside > 200, "near {near}, far {far}, d {d}: {inside} px");
                        // The far quad is drawn (its rim shows around the
                        // near one), unless the near plane cuts the view.
                        if d > 2.0 * near {
                            assert!(far_seen > 50, "{order}, d {d}: far quad not drawn");
                        }
                        if wrong > 0 {
                            failures.push(format!(
                                "near {near:e}, far {far:e}, distance {d:e}, tilt {tilt}, \
                                 {order}: {wrong} of {inside} pixels show the far quad"
                            ));
                        }
                    }
                }
            }
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
    assert!(checked > 250_000, "{checked}");
}

/// One mesh of two large quads that cross at `angle` along a line: lit
/// quad A (normals toward the light) and unlit quad B. Returns the quads
/// and two points of their common line.
fn crossing(dir: DVec3, distance: f64, angle: f64) -> (Quad, Quad, DVec3, DVec3) {
    let f = dir.normalize();
    let s = f.cross(DVec3::Y).normalize();
    let u = s.cross(f);
    // A: turned 0.2 rad from square on.
    let na = (-f * 0.2f64.cos() + (s + 0.5 * u).normalize() * 0.2f64.sin()).normalize();
    let a1 = u.cross(na).normalize();
    let a2 = na.cross(a1);
    let c = f * distance;
    // The line: through a point off the centre, slanted across the view.
    let p0 = c + a1 * (0.05 * distance) - a2 * (0.03 * distance);
    let l = (a1 * 0.5f64.cos() + a2 * 0.5f64.sin()).normalize();
    // B: A turned by `angle` about the line.
    let nb = na * angle.cos() + l.cross(na) * angle.sin();
    let b2 = nb.cross(l);
    let half = 1.1 * distance;
    let qa = Quad {
        centre: c,
        ex: a1 * half,
        ey: a2 * half,
        normal: na,
    };
    let qb = Quad {
        centre: p0,
        ex: l * half,
        ey: b2 * half,
        normal: -nb,
    };
    (qa, qb, p0 - l * distance, p0 + l * distance)
}

/// A mesh cutting itself at 0.01 and 0.005 rad: every pixel more than
/// a pixel from the analytic intersection line (projected with the
/// conventions) shows the quad that is nearer along its ray, at distances
/// across a `far/near` of 10⁶ and at the default planes, with either
/// quad's triangles first.
#[test]
fn a_shallow_self_intersection_lands_on_the_analytic_line() {
    let (w, h) = (160, 120);
    let dir = DVec3::new(0.2, 0.1, -1.0).normalize();
    let cases = [
        (1e-3, 1e3, 0.01),
        (1e-3, 1e3, 1.0),
        (1e-3, 1e3, 100.0),
        (1e-3, 1e3, 500.0),
        (1e-2, 1e4, 5e3),
        (0.1, 100.0, 1.0),
        (0.1, 100.0, 50.0),
    ];
    let mut failures = Vec::new();
    for (near, far, d) in cases {
        let cam = camera(near, far, dir);
        for angle in [0.01, 0.005] {
            let (qa, qb, l0, l1) = crossing(dir, d, angle);
            let (s0, s1) = (project(&cam, w, h, l0), project(&cam, w, h, l1));
            for (order, quads) in [("A first", [qa, qb]), ("B first", [qb, qa])] {
                let light = qa.normal;
                let img = render(&scene(cam, light, vec![mesh(&quads)]), w, h, Skips::ALL);
                let (mut wrong, mut seen) = (0, [0usize; 2]);
                for j in 0..h {
                    for i in 0..w {
                        let c = (i as f64 + 0.5, j as f64 + 0.5);
                        if line_distance(s0, s1, c).abs() <= 1.0 {
                            continue;
                        }
                        let r = ray(&cam, w, h, i, j);
                        let (ta, aa, ab) = qa.hit(r);
                        let (tb, ba, bb) = qb.hit(r);
                        let inside = |x: f64, y: f64| x.abs() < 0.99 && y.abs() < 0.99;
                        let depth = ta.min(tb) * r.dot(dir);
                        if !(inside(aa, ab) && inside(ba, bb)) || depth > 0.999 * far {
                            continue;
                        }
                        let want = if ta < tb { 1 } else { 2 };
                        let got = img[(j * w + i) as usize];
                        seen[want as usize - 1] += 1;
                        if got != want {
                            wrong += 1;
                        }
                    }
                }
                assert!(
                    seen[0] > 1000 && seen[1] > 1000,
                    "near {near}, d {d}: the line does not cross the view ({seen:?})"
                );
                if wrong > 0 {
                    failures.push(format!(
                        "near {near:e}, far {far:e}, distance {d:e}, angle {angle}, {order}: \
                         {wrong} pixels off the line show the wrong quad"
                    ));
                }
            }
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

/// A ground plane running past the far plane ends on the far plane's
/// line on screen (within a pixel), and a quad just beyond `far` is not
/// drawn while one just inside is, for `far/near` up to 10⁶.
#[test]
fn the_far_plane_clips() {
    let (w, h) = (160, 128);
    let dir = DVec3::new(0.0, 0.0, -1.0);
    let t = (FOV.to_radians() / 2.0).tan();
    for near in [1e-3, 0.1] {
        for ratio in [1e3, 1e6] {
            let far = near * ratio;
            let cam = camera(near, far, dir);
            for skips in [Skips::ALL, Skips::NONE] {
                // The ground y = −h0 from 0.2·far to 2·far: its far edge
                // would be above the far plane's line, at NDC y = −0.7.
                let h0 = 0.7 * far * t;
                let ground = Quad {
                    centre: DVec3::new(0.0, -h0, -1.1 * far),
                    ex: DVec3::new(2.0 * far, 0.0, 0.0),
                    ey: DVec3::new(0.0, 0.0, 0.9 * far),
                    normal: DVec3::Y,
                };
                let img = render(&scene(cam, DVec3::Y, vec![mesh(&[ground])]), w, h, skips);
                // Rows whose centres lie more than a pixel below the far
                // line are ground, more than a pixel above are background.
                let line = (1.0 + 0.7) * 0.5 * h as f64;
                let mut wrong = 0;
                for j in 0..h {
                    let y = j as f64 + 0.5;
                    let want = if y > line + 1.0 {
                        1
                    } else if y < line - 1.0 {
                        0
                    } else {
                        continue;
                    };
                    for i in 0..w {
                        wrong += (img[(j * w + i) as usize] != want) as usize;
                    }
                }
                assert_eq!(
                    wrong, 0,
                    "near {near}, far {far}, {skips:?}: ground vs far line"
                );
                // A square-on quad just beyond far, and just inside.
                for (at, drawn) in [(1.0 + 1e-3, false), (1.0 - 1e-3, true)] {
                    let d = far * at;
                    let q = Quad {
                        centre: dir * d,
                        ex: DVec3::X * 0.2 * d,
                        ey: DVec3::Y * 0.2 * d,
                        normal: -dir,
                    };
                    let img = render(&scene(cam, -dir, vec![mesh(&[q])]), w, h, skips);
                    let lit = img.iter().filter(|&&c| c == 1).count();
                    // Its projection: 0.2/t of the half height, square.
                    let area = (0.2 / t * h as f64).powi(2);
                    if drawn {
                        assert!(
                            (lit as f64 - area).abs() < 0.05 * area,
                            "near {near}, far {far}: {lit} px lit, want {area}"
                        );
                    } else {
                        assert_eq!(lit, 0, "near {near}, far {far}: drawn beyond far");
                    }
                }
            }
        }
    }
}
