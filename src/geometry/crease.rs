//! Crease-angle splitting of estimated vertex normals: hard edges stay
//! hard.
//!
//! Averaging the normals of every face around a vertex rounds off the
//! edges an artist meant to be sharp (a cube's corners, a mechanical
//! part's rims). With a crease angle, the faces around a vertex are
//! grouped: two faces that share an edge through the vertex fall in one
//! group when their normals differ by at most the angle, and each group
//! gets its own copy of the vertex with its own averaged normal. Edges
//! sharper than the angle keep separate normals on either side; smooth
//! ones are averaged as before.

use std::collections::HashMap;

use glam::{DVec3, Vec3};

use super::mesh::{weld_key, Mesh};
use super::normals::VertexNormals;
use crate::error::{Error, Result};

/// The crease angle in degrees, checked: finite and in [0, 180].
pub fn check_crease(degrees: f64) -> Result<f64> {
    if degrees.is_finite() && (0.0..=180.0).contains(&degrees) {
        Ok(degrees)
    } else {
        Err(Error::value(
            "crease",
            format!("the crease angle must be 0 to 180 degrees, got {degrees}"),
        ))
    }
}

fn find(parent: &mut [usize], mut i: usize) -> usize {
    while parent[i] != i {
        parent[i] = parent[parent[i]];
        i = parent[i];
    }
    i
}

/// `mesh` with vertex normals estimated from its faces (`weighting`:
/// uniform, area or angle; `Exact` counts as uniform here) and split along
/// edges whose faces meet at more than `degrees`. Vertices at one position
/// are welded first, so a mesh whose corners are shared and one whose
/// faces have their own corners give the same result. Degenerate faces
/// count for nothing. The analytic surface, if any, stays attached.
pub fn with_crease(mesh: &Mesh, weighting: VertexNormals, degrees: f64) -> Result<Mesh> {
    let degrees = check_crease(degrees)?;
    let cos_limit = degrees.to_radians().cos();
    let pos = mesh.positions();
    let tris = mesh.triangles();
    // Weld by position.
    let mut slot_of: HashMap<[u32; 3], u32> = HashMap::with_capacity(pos.len());
    let weld: Vec<u32> = pos
        .iter()
        .map(|p| {
            let next = slot_of.len() as u32;
            *slot_of.entry(weld_key(*p)).or_insert(next)
        })
        .collect();
    let faces: Vec<Option<DVec3>> = tris
        .iter()
        .map(|t| {
            let p = t.map(|i| pos[i as usize].as_dvec3());
            (p[1] - p[0]).cross(p[2] - p[0]).try_normalize()
        })
        .collect();
    // Corners: (face, corner) for every face around each welded vertex.
    let mut corners: HashMap<u32, Vec<(usize, usize)>> = HashMap::new();
    for (f, t) in tris.iter().enumerate() {
        for c in 0..3 {
            corners.entry(weld[t[c] as usize]).or_default().push((f, c));
        }
    }
    let mut positions = Vec::new();
    let mut normals = Vec::new();
    let mut triangles = tris.to_vec();
    let mut slots: Vec<(&u32, &Vec<(usize, usize)>)> = corners.iter().collect();
    // A fixed order, so the output does not depend on hashing.
    slots.sort_by_key(|(s, _)| **s);
    for (&v, around) in slots {
        let n = around.len();
        let mut parent: Vec<usize> = (0..n).collect();
        // Faces around v that share an edge through v: the other end of
        // the edge is a welded vertex both faces contain.
        let others = |f: usize| -> [u32; 2] {
            let t = tris[f].map(|i| weld[i as usize]);
            let mut o = [u32::MAX; 2];
            let mut k = 0;
            for w in t {
                if w != v && k < 2 {
                    o[k] = w;
                    k += 1;
                }
            }
            o
        };
        for a in 0..n {
            for b in a + 1..n {
                let (fa, fb) = (around[a].0, around[b].0);
                let (oa, ob) = (others(fa), others(fb));
                let share = oa.iter().any(|x| *x != u32::MAX && ob.contains(x));
                let smooth = match (faces[fa], faces[fb]) {
                    (Some(na), Some(nb)) => na.dot(nb) >= cos_limit - 1e-12,
                    // A degenerate face joins whatever it touches.
                    _ => true,
                };
                if share && smooth {
                    let (ra, rb) = (find(&mut parent, a), find(&mut parent, b));
                    parent[ra.max(rb)] = ra.min(rb);
                }
            }
        }
        let mut group_vertex: HashMap<usize, u32> = HashMap::new();
        let mut sums: HashMap<usize, DVec3> = HashMap::new();
        for (i, &(f, c)) in around.iter().enumerate() {
            let g = find(&mut parent, i);
            if let Some(nf) = faces[f] {
                let p = tris[f].map(|k| pos[k as usize].as_dvec3());
                let w = match weighting {
                    VertexNormals::Exact | VertexNormals::Uniform => 1.0,
                    VertexNormals::Area => (p[1] - p[0]).cross(p[2] - p[0]).length(),
                    VertexNormals::Angle => {
                        let (e1, e2) = (p[(c + 1) % 3] - p[c], p[(c + 2) % 3] - p[c]);
                        e1.cross(e2).length().atan2(e1.dot(e2))
                    }
                };
                *sums.entry(g).or_default() += w * nf;
            }
            let id = *group_vertex.entry(g).or_insert_with(|| {
                positions.push(pos[tris[f][c] as usize]);
                normals.push(Vec3::ZERO);
                (positions.len() - 1) as u32
            });
            triangles[f][c] = id;
        }
        for (g, id) in group_vertex {
            let s = sums.get(&g).copied().unwrap_or(DVec3::ZERO);
            // A group whose faces cancel (or are all degenerate) gets +z, a
            // finite unit normal.
            normals[id as usize] = s.try_normalize().unwrap_or(DVec3::Z).as_vec3();
        }
    }
    let name = format!("{} crease {degrees}°", mesh.name());
    let out = Mesh::new(name, positions, normals, triangles)?;
    Ok(match mesh.surface() {
        Some(s) => out.with_surface(*s),
        None => out,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The cube [−1, 1]³ with its 8 corners shared by all faces.
    fn shared_cube() -> Mesh {
        let p: Vec<Vec3> = (0..8)
            .map(|i| {
                Vec3::new(
                    if i & 1 == 0 { -1.0 } else { 1.0 },
                    if i & 2 == 0 { -1.0 } else { 1.0 },
                    if i & 4 == 0 { -1.0 } else { 1.0 },
                )
            })
            .collect();
        let quads = [
            [0, 2, 3, 1],
            [4, 5, 7, 6],
            [0, 1, 5, 4],
            [2, 6, 7, 3],
            [0, 4, 6, 2],
            [1, 3, 7, 5],
        ];
        let t: Vec<[u32; 3]> = quads
            .iter()
            .flat_map(|q| [[q[0], q[1], q[2]], [q[0], q[2], q[3]]])
            .collect();
        Mesh::new("cube", p.clone(), p, t).unwrap()
    }

    #[test]
    fn a_cube_keeps_its_face_normals() {
        let c = with_crease(&shared_cube(), VertexNormals::Angle, 30.0).unwrap();
        // Every corner splits three ways: 8 × 3 vertices.
        assert_eq!(c.positions().len(), 24);
        for t in c.triangles() {
            let p = t.map(|i| c.positions()[i as usize]);
            let face = (p[1] - p[0]).cross(p[2] - p[0]).normalize();
            for &i in t {
                assert!((c.normals()[i as usize] - face).length() < 1e-6);
            }
        }
        // With a crease of 180° nothing splits: the corners average.
        let smooth = with_crease(&shared_cube(), VertexNormals::Angle, 180.0).unwrap();
        assert_eq!(smooth.positions().len(), 8);
        let n = smooth.normals()[7];
        assert!((n - Vec3::ONE.normalize()).length() < 1e-6);
    }

    #[test]
    fn smooth_meshes_do_not_split() {
        let s = crate::geometry::uv_sphere(32, 16).unwrap();
        let c = with_crease(&s, VertexNormals::Area, 30.0).unwrap();
        // The 16x8 facets meet at 11.25°: no edge is a crease, every
        // welded position keeps one vertex.
        let welded: std::collections::HashSet<_> =
            s.positions().iter().map(|p| weld_key(*p)).collect();
        assert_eq!(c.positions().len(), welded.len());
        assert!(c.surface().is_some());
    }

    #[test]
    fn bad_angles_are_errors() {
        for d in [-1.0, 181.0, f64::NAN, f64::INFINITY] {
            assert!(
                with_crease(&shared_cube(), VertexNormals::Uniform, d).is_err(),
                "{d}"
            );
        }
    }
}
