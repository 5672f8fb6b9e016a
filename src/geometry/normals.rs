//! Face normals and vertex-normal estimation.

use std::collections::HashMap;

use glam::{DVec3, Vec3};

/// How vertex normals are obtained.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum VertexNormals {
    /// Keep the mesh's own normals: exact for built-in meshes, the file's
    /// for OBJ meshes (computed with `Area` where the file has none).
    #[default]
    Exact,
    /// Average of the unit normals of the incident faces.
    Uniform,
    /// Average weighted by face area (the sum of the raw cross products).
    Area,
    /// Average weighted by the face's corner angle at the vertex.
    Angle,
}

impl VertexNormals {
    /// The CLI name.
    pub fn name(self) -> &'static str {
        match self {
            VertexNormals::Exact => "exact",
            VertexNormals::Uniform => "uniform",
            VertexNormals::Area => "area",
            VertexNormals::Angle => "angle",
        }
    }

    /// Parses `exact`, `uniform`, `area` or `angle`.
    pub fn parse(s: &str) -> Option<Self> {
        Some(match s {
            "exact" => VertexNormals::Exact,
            "uniform" => VertexNormals::Uniform,
            "area" => VertexNormals::Area,
            "angle" => VertexNormals::Angle,
            _ => return None,
        })
    }
}

/// The geometric normal of a triangle: the normalized cross product of two
/// edges, `normalize((b − a) × (c − a))`. `None` for a degenerate triangle.
pub fn face_normal(a: Vec3, b: Vec3, c: Vec3) -> Option<Vec3> {
    let n = (b.as_dvec3() - a.as_dvec3()).cross(c.as_dvec3() - a.as_dvec3());
    n.try_normalize().map(|n| n.as_vec3())
}

/// Estimates one normal per vertex by averaging incident face normals.
///
/// Vertices at bit-identical positions are welded for the average, so a
/// UV seam or a pole ring gets the same smooth normal on both sides (the
/// mesh keeps its vertices; only the sums are shared).
///
/// Where the weighted sum cancels (its length is below 10⁻⁶ of the sum of
/// its weights, a test independent of the mesh's scale), or a vertex has no
/// non-degenerate incident face, the fallback is the normal of the largest
/// incident face, and failing that `+z`. The result is never NaN.
pub(crate) fn estimate_vertex_normals(
    positions: &[Vec3],
    triangles: &[[u32; 3]],
    weighting: VertexNormals,
) -> Vec<Vec3> {
    // Weld by exact position so seams share sums.
    let mut slot_of = HashMap::with_capacity(positions.len());
    let slots: Vec<usize> = positions
        .iter()
        .map(|p| {
            let next = slot_of.len();
            *slot_of.entry(super::mesh::weld_key(*p)).or_insert(next)
        })
        .collect();
    let mut sums = vec![DVec3::ZERO; slot_of.len()];
    // The sum of the weights per slot: what the sum's length would be
    // without any cancellation.
    let mut weights = vec![0.0f64; slot_of.len()];
    // Largest incident face per slot, for the fallback.
    let mut largest = vec![(0.0f64, DVec3::ZERO); slot_of.len()];
    for tri in triangles {
        let p = tri.map(|i| positions[i as usize].as_dvec3());
        let cross = (p[1] - p[0]).cross(p[2] - p[0]);
        let len = cross.length();
        if !len.is_finite() || len <= 0.0 {
            continue;
        }
        let unit = cross / len;
        for k in 0..3 {
            let slot = slots[tri[k] as usize];
            let w = match weighting {
                VertexNormals::Uniform | VertexNormals::Exact => 1.0,
                VertexNormals::Area => len,
                VertexNormals::Angle => {
                    let e1 = p[(k + 1) % 3] - p[k];
                    let e2 = p[(k + 2) % 3] - p[k];
                    // atan2 of |cross| and dot: accurate for tiny and obtuse angles.
                    e1.cross(e2).length().atan2(e1.dot(e2))
                }
            };
            sums[slot] += w * unit;
            weights[slot] += w;
            if len > largest[slot].0 {
                largest[slot] = (len, unit);
            }
        }
    }
    slots
        .iter()
        .map(|&s| {
            let sum = sums[s];
            let fallback = if largest[s].0 > 0.0 {
                largest[s].1
            } else {
                DVec3::Z
            };
            // A sum much shorter than its weights has cancelled: its
            // direction is noise. Relative, so that area weights (which
            // scale with the mesh's size squared) are judged alike at any
            // scale.
            if sum.length() > 1e-6 * weights[s] {
                sum.normalize().as_vec3()
            } else {
                fallback.as_vec3()
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn face_normal_is_ccw_cross_product() {
        let n = face_normal(Vec3::ZERO, Vec3::X, Vec3::Y).unwrap();
        assert_eq!(n, Vec3::Z);
        assert!(face_normal(Vec3::ZERO, Vec3::X, Vec3::X * 2.0).is_none());
    }

    #[test]
    fn cancelling_sum_falls_back_to_a_face_normal() {
        // Two coincident triangles with opposite windings: the sum is zero.
        let p = vec![Vec3::ZERO, Vec3::X, Vec3::Y];
        let t = vec![[0, 1, 2], [0, 2, 1]];
        for w in [
            VertexNormals::Uniform,
            VertexNormals::Area,
            VertexNormals::Angle,
        ] {
            let n = estimate_vertex_normals(&p, &t, w);
            for v in n {
                assert!(v.is_finite() && (v.length() - 1.0).abs() < 1e-6);
                assert_eq!(v.z.abs(), 1.0);
            }
        }
    }

    #[test]
    fn weightings_differ_as_documented() {
        // A vertex shared by a big face in the xy plane and a small one in xz.
        let p = vec![
            Vec3::ZERO,
            Vec3::new(4.0, 0.0, 0.0),
            Vec3::new(0.0, 4.0, 0.0),
            Vec3::new(0.0, 0.0, -1.0),
        ];
        let t = vec![[0, 1, 2], [0, 1, 3]];
        let u = estimate_vertex_normals(&p, &t, VertexNormals::Uniform)[0];
        let a = estimate_vertex_normals(&p, &t, VertexNormals::Area)[0];
        let g = estimate_vertex_normals(&p, &t, VertexNormals::Angle)[0];
        // Uniform and angle (both corners are right angles) agree: 45°.
        assert!((u - Vec3::new(0.0, 1.0, 1.0).normalize()).length() < 1e-6);
        assert!((g - u).length() < 1e-6);
        // Area favours the big face (area 8 against 2).
        assert!((a - Vec3::new(0.0, 1.0, 4.0).normalize()).length() < 1e-6);
    }
}
