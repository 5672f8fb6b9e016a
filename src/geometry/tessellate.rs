//! Phong tessellation (Boubekeur & Alexa, "Phong Tessellation", 2008):
//! curved triangles from flat ones and their vertex normals, so that a
//! coarse mesh gets a round silhouette.
//!
//! A point with barycentric coordinates `(u, v, w)` of triangle
//! `(p₀, p₁, p₂)` with unit normals `(n₀, n₁, n₂)` moves from its flat
//! position `q = u·p₀ + v·p₁ + w·p₂` to
//!
//! ```text
//! p = (1 − α)·q + α·(u·π₀(q) + v·π₁(q) + w·π₂(q)),   πᵢ(q) = q − ((q − pᵢ)·nᵢ)·nᵢ,
//! ```
//!
//! the barycentric blend of `q`'s projections onto the three vertex tangent
//! planes, with the paper's shape factor `α = 3/4`; its normal is the
//! interpolated vertex normal, renormalized. On an edge the third weight
//! is 0, so an edge's points depend on its two ends alone: neighbouring
//! triangles agree, and the tessellated mesh has no cracks. Vertices are
//! computed once per original edge and shared, in `f64`, from the ends in
//! a fixed order, so even the duplicated vertices of a seam get the same
//! bits on both sides.

use std::collections::HashMap;

use glam::{DVec3, Vec3};

use super::mesh::{weld_key, Mesh, MAX_TRIANGLES};
use crate::error::{Error, Result};

/// A welded vertex: its position's and its normal's bit patterns.
type VertexKey = ([u32; 3], [u32; 3]);

/// The shape factor of the paper: 3/4 gives round silhouettes without
/// overshooting on typical meshes.
pub const SHAPE_FACTOR: f64 = 0.75;

/// The most levels `--tessellate` accepts: level `L` splits each triangle
/// into `4^L`.
pub const MAX_LEVELS: u32 = 6;

/// A point of a triangle's Phong patch at barycentric `b` (summing to 1).
fn patch(p: [DVec3; 3], n: [DVec3; 3], b: [f64; 3]) -> (DVec3, DVec3) {
    let q = p[0] * b[0] + p[1] * b[1] + p[2] * b[2];
    let mut proj = DVec3::ZERO;
    for i in 0..3 {
        if b[i] != 0.0 {
            proj += b[i] * (q - (q - p[i]).dot(n[i]) * n[i]);
        }
    }
    let pos = (1.0 - SHAPE_FACTOR) * q + SHAPE_FACTOR * proj;
    let nrm = (n[0] * b[0] + n[1] * b[1] + n[2] * b[2])
        .try_normalize()
        .unwrap_or(n[0]);
    (pos, nrm)
}

/// The mesh with every triangle split into `4^levels` along its Phong
/// patch (the original vertices stay where they are). The analytic
/// surface, if any, stays attached: the tessellated mesh approximates the
/// same shape, better. `levels = 0` returns a copy.
///
/// Errors: more than [`MAX_LEVELS`] levels, or a result over the triangle
/// limit.
pub fn phong_tessellate(mesh: &Mesh, levels: u32) -> Result<Mesh> {
    if levels > MAX_LEVELS {
        return Err(Error::value(
            "tessellate",
            format!("at most {MAX_LEVELS} levels (each level multiplies the triangles by 4), got {levels}"),
        ));
    }
    let k = 1usize << levels; // segments per edge
    let tris = mesh.triangles();
    let out_tris = tris.len() as u64 * (k * k) as u64;
    if out_tris > MAX_TRIANGLES {
        return Err(Error::value(
            "tessellate",
            format!(
                "{levels} levels of {} would make {out_tris} triangles, over the limit of {MAX_TRIANGLES}",
                mesh.name()
            ),
        ));
    }
    if levels == 0 {
        return Ok(mesh.clone());
    }
    let (pos, nor) = (mesh.positions(), mesh.normals());
    let mut positions: Vec<Vec3> = pos.to_vec();
    let mut normals: Vec<Vec3> = nor.to_vec();
    // Interior points of an edge, keyed by its ends (welded by position
    // and normal, so seams share them too), from the lower end.
    let mut edges: HashMap<(VertexKey, VertexKey), Vec<u32>> = HashMap::new();
    let key = |i: u32| (weld_key(pos[i as usize]), weld_key(nor[i as usize]));
    let mut triangles = Vec::with_capacity(out_tris as usize);
    for t in tris {
        let p = t.map(|i| pos[i as usize].as_dvec3());
        let n = t.map(|i| nor[i as usize].as_dvec3());
        // Grid index (a, b): the point with barycentrics
        // ((k − a − b)/k, a/k, b/k), a + b ≤ k.
        let mut grid = vec![u32::MAX; (k + 1) * (k + 1)];
        let at = |a: usize, b: usize| a * (k + 1) + b;
        grid[at(0, 0)] = t[0];
        grid[at(k, 0)] = t[1];
        grid[at(0, k)] = t[2];
        // The three edges: (v0, v1) along a, (v0, v2) along b, (v1, v2).
        for (e, (i, j)) in [(0usize, 1usize), (0, 2), (1, 2)].into_iter().enumerate() {
            let (ki, kj) = (key(t[i]), key(t[j]));
            let flip = kj < ki;
            let (lo, hi) = if flip { (j, i) } else { (i, j) };
            let ids = edges
                .entry(if flip { (kj, ki) } else { (ki, kj) })
                .or_insert_with(|| {
                    (1..k)
                        .map(|s| {
                            let f = s as f64 / k as f64;
                            let (pl, nl) = ([p[lo], p[hi], p[lo]], [n[lo], n[hi], n[lo]]);
                            let (q, m) = patch(pl, nl, [1.0 - f, f, 0.0]);
                            positions.push(q.as_vec3());
                            normals.push(m.as_vec3());
                            (positions.len() - 1) as u32
                        })
                        .collect()
                })
                .clone();
            for s in 1..k {
                // Step s from `i` toward `j`.
                let id = if flip { ids[k - s - 1] } else { ids[s - 1] };
                let (a, b) = match e {
                    0 => (s, 0),
                    1 => (0, s),
                    _ => (k - s, s),
                };
                grid[at(a, b)] = id;
            }
        }
        for a in 1..k {
            for b in 1..k - a {
                let (fa, fb) = (a as f64 / k as f64, b as f64 / k as f64);
                let (q, m) = patch(p, n, [1.0 - fa - fb, fa, fb]);
                positions.push(q.as_vec3());
                normals.push(m.as_vec3());
                grid[at(a, b)] = (positions.len() - 1) as u32;
            }
        }
        // Two triangles per grid cell, one at the far corner of the row;
        // the winding of the original (a: toward v1, b: toward v2).
        for a in 0..k {
            for b in 0..k - a {
                triangles.push([grid[at(a, b)], grid[at(a + 1, b)], grid[at(a, b + 1)]]);
                if a + b + 1 < k {
                    triangles.push([
                        grid[at(a + 1, b)],
                        grid[at(a + 1, b + 1)],
                        grid[at(a, b + 1)],
                    ]);
                }
            }
        }
    }
    let name = format!("{} tessellated {levels}", mesh.name());
    let out = Mesh::new(name, positions, normals, triangles)?;
    Ok(match mesh.surface() {
        Some(s) => out.with_surface(*s),
        None => out,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::{plane, uv_sphere};

    #[test]
    fn counts_and_limits() {
        let m = uv_sphere(8, 4).unwrap();
        for l in 0..=3 {
            let t = phong_tessellate(&m, l).unwrap();
            assert_eq!(t.triangles().len(), m.triangles().len() << (2 * l));
        }
        assert!(phong_tessellate(&m, MAX_LEVELS + 1).is_err());
        assert!(phong_tessellate(&uv_sphere(4096, 2048).unwrap(), 6).is_err());
    }

    #[test]
    fn a_flat_mesh_stays_flat_and_exact_normals_round_a_sphere() {
        // Equal normals: the tangent planes are the plane itself.
        let p = phong_tessellate(&plane().unwrap(), 3).unwrap();
        assert!(p.positions().iter().all(|q| q.y.abs() < 1e-7));
        // On a sphere with exact normals every new point moves out, toward
        // the sphere: much closer to radius 1 than the flat facets.
        let m = uv_sphere(8, 4).unwrap();
        let t = phong_tessellate(&m, 3).unwrap();
        let worst = |mesh: &Mesh| {
            // The flat facets' worst point: their centroids.
            mesh.triangles()
                .iter()
                .map(|tr| {
                    let c = tr
                        .iter()
                        .map(|&i| mesh.positions()[i as usize])
                        .sum::<Vec3>()
                        / 3.0;
                    (1.0 - c.length()).abs()
                })
                .fold(0.0f32, f32::max)
        };
        let (before, after) = (worst(&m), worst(&t));
        assert!(after < before / 4.0, "{before} -> {after}");
        assert!(t.surface().is_some());
    }

    #[test]
    fn neighbours_share_their_edge_vertices() {
        // A closed mesh stays closed (every edge used twice, welded by
        // position): no cracks.
        let m = uv_sphere(6, 3).unwrap();
        let t = phong_tessellate(&m, 2).unwrap();
        assert!(m.is_closed() && t.is_closed());
    }
}
