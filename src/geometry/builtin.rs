//! Built-in meshes with exact vertex normals and their analytic surfaces.

use std::collections::HashMap;
use std::f64::consts::PI;

use glam::{DVec3, Vec3};

use super::{Mesh, Surface};
use crate::error::Result;

/// The UV sphere `sphere:SxR` of `docs/conventions.md`: radius 1, `segments` ≥ 3
/// around the y axis, `rings` ≥ 2 from the north pole, exact normals,
/// `2·S·(R−1)` triangles, vertex layout identical to `tools/glref/uvsphere.py`.
///
/// The caller validates the counts ([`super::MeshSpec`] does).
pub fn uv_sphere(segments: u32, rings: u32) -> Result<Mesh> {
    let (s, r) = (segments as usize, rings as usize);
    let mut positions = Vec::with_capacity((r + 1) * (s + 1));
    for i in 0..=r {
        // Pole rings sit exactly on the poles.
        let (st, ct) = if i == 0 {
            (0.0, 1.0)
        } else if i == r {
            (0.0, -1.0)
        } else {
            (PI * i as f64 / r as f64).sin_cos()
        };
        for j in 0..=s {
            let phi = 2.0 * PI * (j % s) as f64 / s as f64;
            let (sp, cp) = phi.sin_cos();
            positions.push(DVec3::new(-st * sp, ct, -st * cp).as_vec3());
        }
    }
    let idx = |i: usize, j: usize| (i * (s + 1) + j) as u32;
    let mut triangles = Vec::with_capacity(2 * s * (r - 1));
    for i in 0..r {
        for j in 0..s {
            let (a, b, c, d) = (idx(i, j), idx(i + 1, j), idx(i + 1, j + 1), idx(i, j + 1));
            if i == 0 {
                triangles.push([a, b, c]);
            } else if i == r - 1 {
                triangles.push([a, b, d]);
            } else {
                triangles.push([a, b, c]);
                triangles.push([a, c, d]);
            }
        }
    }
    let normals = positions.clone();
    Ok(Mesh::new(
        format!("sphere:{segments}x{rings}"),
        positions,
        normals,
        triangles,
    )?
    .with_surface(Surface::Sphere))
}

/// The icosphere `icosphere:L`: an icosahedron whose faces are split in
/// four `levels` times, vertices pushed to the unit sphere; `20·4^L`
/// triangles, exact normals.
pub fn icosphere(levels: u32) -> Result<Mesh> {
    let t = (1.0 + 5f64.sqrt()) / 2.0;
    let mut pts: Vec<DVec3> = [
        (-1.0, t, 0.0),
        (1.0, t, 0.0),
        (-1.0, -t, 0.0),
        (1.0, -t, 0.0),
        (0.0, -1.0, t),
        (0.0, 1.0, t),
        (0.0, -1.0, -t),
        (0.0, 1.0, -t),
        (t, 0.0, -1.0),
        (t, 0.0, 1.0),
        (-t, 0.0, -1.0),
        (-t, 0.0, 1.0),
    ]
    .iter()
    .map(|&(x, y, z)| DVec3::new(x, y, z).normalize())
    .collect();
    let mut tris: Vec<[u32; 3]> = vec![
        [0, 11, 5],
        [0, 5, 1],
        [0, 1, 7],
        [0, 7, 10],
        [0, 10, 11],
        [1, 5, 9],
        [5, 11, 4],
        [11, 10, 2],
        [10, 7, 6],
        [7, 1, 8],
        [3, 9, 4],
        [3, 4, 2],
        [3, 2, 6],
        [3, 6, 8],
        [3, 8, 9],
        [4, 9, 5],
        [2, 4, 11],
        [6, 2, 10],
        [8, 6, 7],
        [9, 8, 1],
    ];
    for _ in 0..levels {
        let mut mid: HashMap<(u32, u32), u32> = HashMap::new();
        let mut midpoint = |a: u32, b: u32, pts: &mut Vec<DVec3>| {
            let key = (a.min(b), a.max(b));
            *mid.entry(key).or_insert_with(|| {
                pts.push((pts[a as usize] + pts[b as usize]).normalize());
                (pts.len() - 1) as u32
            })
        };
        let mut next = Vec::with_capacity(tris.len() * 4);
        for &[a, b, c] in &tris {
            let ab = midpoint(a, b, &mut pts);
            let bc = midpoint(b, c, &mut pts);
            let ca = midpoint(c, a, &mut pts);
            next.extend([[a, ab, ca], [b, bc, ab], [c, ca, bc], [ab, bc, ca]]);
        }
        tris = next;
    }
    let positions: Vec<Vec3> = pts.iter().map(|p| p.as_vec3()).collect();
    let normals = positions.clone();
    Ok(
        Mesh::new(format!("icosphere:{levels}"), positions, normals, tris)?
            .with_surface(Surface::Sphere),
    )
}

/// Major radius of the built-in torus.
pub const TORUS_MAJOR: f64 = 1.0;
/// Minor (tube) radius of the built-in torus.
pub const TORUS_MINOR: f64 = 0.25;

/// The torus `torus:SxR` around the y axis: major radius 1, minor 0.25,
/// `segments` ≥ 3 around the axis, `rings` ≥ 3 around the tube, exact normals,
/// `2·S·R` triangles.
pub fn torus(segments: u32, rings: u32) -> Result<Mesh> {
    let (s, r) = (segments as usize, rings as usize);
    let mut positions = Vec::with_capacity((s + 1) * (r + 1));
    let mut normals = Vec::with_capacity((s + 1) * (r + 1));
    for i in 0..=s {
        let (su, cu) = (2.0 * PI * (i % s) as f64 / s as f64).sin_cos();
        let radial = DVec3::new(su, 0.0, cu);
        for j in 0..=r {
            let (sv, cv) = (2.0 * PI * (j % r) as f64 / r as f64).sin_cos();
            let n = cv * radial + DVec3::new(0.0, sv, 0.0);
            positions.push((TORUS_MAJOR * radial + TORUS_MINOR * n).as_vec3());
            normals.push(n.as_vec3());
        }
    }
    let idx = |i: usize, j: usize| (i * (r + 1) + j) as u32;
    let mut triangles = Vec::with_capacity(2 * s * r);
    for i in 0..s {
        for j in 0..r {
            let (a, b, c, d) = (idx(i, j), idx(i + 1, j), idx(i + 1, j + 1), idx(i, j + 1));
            triangles.push([a, b, c]);
            triangles.push([a, c, d]);
        }
    }
    Ok(Mesh::new(
        format!("torus:{segments}x{rings}"),
        positions,
        normals,
        triangles,
    )?
    .with_surface(Surface::Torus {
        major: TORUS_MAJOR,
        minor: TORUS_MINOR,
    }))
}

/// The cube `[−1, 1]³`: 24 vertices (each face its own four, with the face
/// normal), 12 triangles. It carries no analytic surface.
pub fn cube() -> Result<Mesh> {
    let mut positions = Vec::with_capacity(24);
    let mut normals = Vec::with_capacity(24);
    let mut triangles = Vec::with_capacity(12);
    for axis in 0..3 {
        for sign in [1.0f32, -1.0] {
            let mut n = Vec3::ZERO;
            n[axis] = sign;
            // Two tangents u, v with u × v = n, so corners go counter-clockwise.
            let mut u = Vec3::ZERO;
            u[(axis + 1) % 3] = 1.0;
            let v = n.cross(u);
            let base = positions.len() as u32;
            for (a, b) in [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)] {
                positions.push(n + a * u + b * v);
                normals.push(n);
            }
            triangles.push([base, base + 1, base + 2]);
            triangles.push([base, base + 2, base + 3]);
        }
    }
    Mesh::new("cube", positions, normals, triangles)
}

/// The square `[−1, 1]²` of the plane `y = 0`, facing `+y`: 4 vertices,
/// 2 triangles, carrying its analytic plane.
pub fn plane() -> Result<Mesh> {
    let positions = vec![
        Vec3::new(-1.0, 0.0, -1.0),
        Vec3::new(-1.0, 0.0, 1.0),
        Vec3::new(1.0, 0.0, 1.0),
        Vec3::new(1.0, 0.0, -1.0),
    ];
    let normals = vec![Vec3::Y; 4];
    Ok(
        Mesh::new("plane", positions, normals, vec![[0, 1, 2], [0, 2, 3]])?
            .with_surface(Surface::Plane { half_extent: 1.0 }),
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::face_normal;

    /// Every face winds counter-clockwise from outside: its geometric normal
    /// agrees with the vertex normals, and exact normals are unit.
    fn check_outward(mesh: &Mesh) {
        let (p, n) = (mesh.positions(), mesh.normals());
        for t in mesh.triangles() {
            let f = face_normal(p[t[0] as usize], p[t[1] as usize], p[t[2] as usize])
                .unwrap_or_else(|| panic!("{}: degenerate triangle {t:?}", mesh.name()));
            for &i in t {
                assert!(
                    f.dot(n[i as usize]) > 0.0,
                    "{}: face {t:?} winds inward",
                    mesh.name()
                );
            }
        }
        for v in n {
            assert!((v.length() - 1.0).abs() < 1e-6);
        }
    }

    #[test]
    fn sphere_counts_layout_and_winding() {
        let m = uv_sphere(16, 8).unwrap();
        assert_eq!(m.triangles().len(), 2 * 16 * 7);
        assert_eq!(m.positions().len(), 9 * 17);
        // Vertex (1, 0) is at phi = 0, i.e. on -z.
        let v = m.positions()[17];
        assert!(v.x.abs() < 1e-7 && v.z < 0.0);
        assert_eq!(m.positions()[0], Vec3::Y);
        check_outward(&m);
    }

    #[test]
    fn other_builtins_wind_outward() {
        let ico = icosphere(2).unwrap();
        assert_eq!(ico.triangles().len(), 320);
        check_outward(&ico);
        let tor = torus(24, 12).unwrap();
        assert_eq!(tor.triangles().len(), 2 * 24 * 12);
        check_outward(&tor);
        check_outward(&cube().unwrap());
        check_outward(&plane().unwrap());
    }

    #[test]
    fn builtin_vertices_lie_on_their_surfaces() {
        for m in [
            uv_sphere(12, 6).unwrap(),
            icosphere(1).unwrap(),
            torus(12, 8).unwrap(),
            plane().unwrap(),
        ] {
            let s = m.surface().unwrap();
            for (p, n) in m.positions().iter().zip(m.normals()) {
                let p = p.as_dvec3();
                assert!(s.value(p).abs() < 1e-6, "{}: {p} off surface", m.name());
                assert!((s.normal(p) - n.as_dvec3()).length() < 1e-6);
            }
        }
    }
}
