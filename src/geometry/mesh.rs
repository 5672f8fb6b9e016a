//! The indexed triangle mesh every stage consumes.

use glam::Vec3;

use super::normals::{estimate_vertex_normals, VertexNormals};
use super::Surface;
use crate::error::{Error, Result};

/// The most triangles one mesh may have, and all the objects of a scene
/// together (each object counts its mesh's triangles, shared or not):
/// 2²⁶, about 67 million. A frame costs roughly 85 bytes per triangle, and
/// loading an OBJ file of separate triangles roughly 250 at its peak, so
/// at the limit a frame takes about 6 GiB and the largest OBJ load about
/// 10 GiB (with [`super::MAX_OBJ_BYTES`]). Inputs over it are refused with
/// [`Error::Limit`] before their arrays are allocated (built-in specs from
/// their parameters, OBJ files from a first counting pass).
pub const MAX_TRIANGLES: u64 = 1 << 26;

/// The most vertices one mesh may have, and all the objects of a scene
/// together: 2²⁶. For an OBJ file this also bounds its `v` and `vn`
/// statements, used or not.
pub const MAX_VERTICES: u64 = 1 << 26;

/// The key under which vertices at the same position are welded: the bit
/// pattern, with −0 read as +0 (a UV sphere's pole ring has both).
pub(crate) fn weld_key(p: Vec3) -> [u32; 3] {
    let q = p + Vec3::ZERO;
    [q.x.to_bits(), q.y.to_bits(), q.z.to_bits()]
}

/// [`Mesh::is_closed`]: welds equal positions, then checks that every
/// undirected edge of a non-degenerate triangle is used exactly once in
/// each direction.
///
/// By sorting, not hashing: with the standard hasher the edge map of the
/// Stanford bunny took 73 M instructions of its first frame.
fn closed(positions: &[Vec3], triangles: &[[u32; 3]]) -> bool {
    let weld = weld_ids(positions);
    // Each edge a→b as `min << 32 | max`, in `forward` where a < b and in
    // `backward` where a > b: closed means the two hold the same edges,
    // each once.
    let mut forward = Vec::with_capacity(triangles.len() * 3 / 2);
    let mut backward = Vec::with_capacity(triangles.len() * 3 / 2);
    for t in triangles {
        let w = t.map(|i| weld[i as usize]);
        if w[0] == w[1] || w[1] == w[2] || w[2] == w[0] {
            // Collapsed after welding: contributes no surface.
            continue;
        }
        for k in 0..3 {
            let (a, b) = (w[k], w[(k + 1) % 3]);
            let key = |lo: u32, hi: u32| u64::from(lo) << 32 | u64::from(hi);
            if a < b {
                forward.push(key(a, b));
            } else {
                backward.push(key(b, a));
            }
        }
    }
    forward.sort_unstable();
    backward.sort_unstable();
    !forward.is_empty() && forward == backward && forward.windows(2).all(|p| p[0] < p[1])
}

/// Per position, an id shared exactly by the positions of equal
/// [`weld_key`].
fn weld_ids(positions: &[Vec3]) -> Vec<u32> {
    let keys: Vec<[u32; 3]> = positions.iter().map(|&p| weld_key(p)).collect();
    let mut order: Vec<u32> = (0..positions.len() as u32).collect();
    order.sort_unstable_by_key(|&i| keys[i as usize]);
    let mut ids = vec![0; positions.len()];
    let mut next = 0;
    for (j, &i) in order.iter().enumerate() {
        if j > 0 && keys[i as usize] != keys[order[j - 1] as usize] {
            next += 1;
        }
        ids[i as usize] = next;
    }
    ids
}

/// An indexed triangle mesh with one normal per vertex.
///
/// A vertex is a (position, normal) pair, as a GPU sees it: a seam where the
/// normal jumps is two vertices at one position. Triangles wind
/// counter-clockwise seen from outside. A mesh may carry the analytic
/// [`Surface`] it approximates, which the `exact` and `reference` shading
/// modes need.
///
/// Invariants, checked by [`Mesh::new`]: equal numbers of positions and
/// normals, every index in range, every coordinate finite, every normal unit
/// length (within 1e-3; they are renormalized), at least one triangle, at
/// most [`MAX_TRIANGLES`] triangles and [`MAX_VERTICES`] vertices, and a
/// bounding sphere whose radius is finite in `f32` (coordinates spanning
/// more than about 1.7e38 are refused).
#[derive(Debug, Clone)]
pub struct Mesh {
    name: String,
    positions: Vec<Vec3>,
    normals: Vec<Vec3>,
    /// Every index is below `positions.len()`: `new` checks it, nothing
    /// changes either after, and the renderer's setup reads vertices by
    /// these indices unchecked.
    triangles: Vec<[u32; 3]>,
    surface: Option<Surface>,
    /// Bounding sphere (centre, radius) of the positions.
    bounds: (Vec3, f32),
    /// Whether the surface is closed; computed on first use.
    closed: std::sync::OnceLock<bool>,
    /// Per [`CLUSTER`] triangles, their bounds; computed on first use.
    clusters: std::sync::OnceLock<Vec<Cluster>>,
}

/// Triangles per [`Cluster`]: consecutive runs of this many, in order (the
/// renderer's setup chunks).
pub(crate) const CLUSTER: usize = 4096;

/// What a run of [`CLUSTER`] consecutive triangles of a mesh touches: for
/// culling it whole, before any of its vertex work.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Cluster {
    /// The box `[lo, hi]` of its triangles' vertices (exact: the least and
    /// largest coordinates).
    pub(crate) lo: Vec3,
    pub(crate) hi: Vec3,
    /// The range of vertex indices its triangles use, `[first, end)`.
    pub(crate) vertices: [u32; 2],
}

impl Mesh {
    /// Builds a mesh, validating the invariants listed on [`Mesh`].
    ///
    /// Normals are renormalized; a zero or non-finite normal is an error,
    /// and so are counts over the limits ([`Error::Limit`]).
    pub fn new(
        name: impl Into<String>,
        positions: Vec<Vec3>,
        normals: Vec<Vec3>,
        triangles: Vec<[u32; 3]>,
    ) -> Result<Self> {
        let name = name.into();
        if positions.len() != normals.len() {
            return Err(Error::Mesh(format!(
                "{name}: {} positions but {} normals",
                positions.len(),
                normals.len()
            )));
        }
        if triangles.is_empty() {
            return Err(Error::Mesh(format!("{name}: no triangles")));
        }
        if triangles.len() as u64 > MAX_TRIANGLES {
            let n = triangles.len() as u64;
            return Err(Error::limit(name, "triangles", n, MAX_TRIANGLES));
        }
        if positions.len() as u64 > MAX_VERTICES {
            let n = positions.len() as u64;
            return Err(Error::limit(name, "vertices", n, MAX_VERTICES));
        }
        if let Some(i) = positions.iter().position(|p| !p.is_finite()) {
            return Err(Error::Mesh(format!(
                "{name}: vertex {i} has a non-finite position"
            )));
        }
        let n = positions.len() as u32;
        if let Some((t, _)) = triangles
            .iter()
            .enumerate()
            .find(|(_, t)| t.iter().any(|&i| i >= n))
        {
            return Err(Error::Mesh(format!(
                "{name}: triangle {t} has a vertex index out of range (mesh has {n} vertices)"
            )));
        }
        let mut normals = normals;
        for (i, nrm) in normals.iter_mut().enumerate() {
            let len = nrm.length();
            if !len.is_finite() || len < 1e-20 {
                return Err(Error::Mesh(format!(
                    "{name}: vertex {i} has a zero or non-finite normal"
                )));
            }
            *nrm /= len;
        }
        let (lo, hi) = positions.iter().fold(
            (Vec3::splat(f32::MAX), Vec3::splat(f32::MIN)),
            |(lo, hi), p| (lo.min(*p), hi.max(*p)),
        );
        // In f64: `lo + hi`, and distances across a mesh spanning ±3e38,
        // overflow f32.
        // The distances are from the centre as stored (rounded to f32),
        // and the slack is relative, so the sphere holds every vertex at
        // any scale (an absolute 1e-6 was most of the radius of a mesh of
        // size 1e-7, and 1e24 once scaled up by 1e30).
        let centre = ((lo.as_dvec3() + hi.as_dvec3()) * 0.5).as_vec3().as_dvec3();
        let exact = positions
            .iter()
            .map(|p| p.as_dvec3().distance(centre))
            .fold(0.0f64, f64::max);
        let mut radius = (exact * (1.0 + 1e-5)) as f32;
        if (radius as f64) < exact {
            // Subnormal: the cast lost the slack.
            radius = f32::from_bits(radius.to_bits() + 1);
        }
        if !radius.is_finite() {
            return Err(Error::Mesh(format!(
                "{name}: the coordinates span more than f32 can measure (bounding radius {exact:.3e})"
            )));
        }
        let centre = centre.as_vec3();
        Ok(Mesh {
            name,
            positions,
            normals,
            triangles,
            surface: None,
            // A hair larger, so rounding never puts a vertex outside.
            bounds: (centre, radius),
            closed: std::sync::OnceLock::new(),
            clusters: std::sync::OnceLock::new(),
        })
    }

    /// Attaches the analytic surface this mesh approximates.
    pub fn with_surface(mut self, surface: Surface) -> Self {
        self.surface = Some(surface);
        self
    }

    /// Replaces the vertex normals by estimates averaged from the incident
    /// faces (see [`VertexNormals`]). [`VertexNormals::Exact`] keeps them.
    pub fn with_vertex_normals(mut self, weighting: VertexNormals) -> Self {
        if weighting != VertexNormals::Exact {
            self.normals = estimate_vertex_normals(&self.positions, &self.triangles, weighting);
        }
        self
    }

    /// A short name for messages and labels (the spec or the file name).
    pub fn name(&self) -> &str {
        &self.name
    }

    /// Object-space vertex positions.
    pub fn positions(&self) -> &[Vec3] {
        &self.positions
    }

    /// Unit vertex normals, one per position.
    pub fn normals(&self) -> &[Vec3] {
        &self.normals
    }

    /// Triangles as vertex-index triples, counter-clockwise from outside.
    pub fn triangles(&self) -> &[[u32; 3]] {
        &self.triangles
    }

    /// A sphere `(centre, radius)` containing every vertex.
    pub fn bounding_sphere(&self) -> (Vec3, f32) {
        self.bounds
    }

    /// The bounds of each run of [`CLUSTER`] triangles, in order.
    pub(crate) fn clusters(&self) -> &[Cluster] {
        self.clusters.get_or_init(|| {
            self.triangles
                .chunks(CLUSTER)
                .map(|tris| {
                    let mut c = Cluster {
                        lo: Vec3::splat(f32::MAX),
                        hi: Vec3::splat(f32::MIN),
                        vertices: [u32::MAX, 0],
                    };
                    for &i in tris.iter().flatten() {
                        let p = self.positions[i as usize];
                        (c.lo, c.hi) = (c.lo.min(p), c.hi.max(p));
                        c.vertices = [c.vertices[0].min(i), c.vertices[1].max(i + 1)];
                    }
                    c
                })
                .collect()
        })
    }

    /// Whether the mesh is a closed, consistently wound surface: with
    /// vertices at identical positions welded, every edge is used by exactly
    /// two triangles, once in each direction. From outside, such a mesh
    /// never shows a back face.
    pub fn is_closed(&self) -> bool {
        *self
            .closed
            .get_or_init(|| closed(&self.positions, &self.triangles))
    }

    /// The analytic surface, if the mesh approximates one.
    pub fn surface(&self) -> Option<&Surface> {
        self.surface.as_ref()
    }

    /// Writes the mesh as Wavefront OBJ text (positions, normals, `f v//n`).
    pub fn write_obj(&self, out: &mut (impl std::io::Write + ?Sized)) -> std::io::Result<()> {
        writeln!(out, "# shadelab mesh {}", self.name)?;
        writeln!(
            out,
            "# {} vertices, {} triangles",
            self.positions.len(),
            self.triangles.len()
        )?;
        for p in &self.positions {
            writeln!(out, "v {} {} {}", p.x, p.y, p.z)?;
        }
        for n in &self.normals {
            writeln!(out, "vn {} {} {}", n.x, n.y, n.z)?;
        }
        for t in &self.triangles {
            let [a, b, c] = t.map(|i| i + 1);
            writeln!(out, "f {a}//{a} {b}//{b} {c}//{c}")?;
        }
        Ok(())
    }

    /// Writes the mesh as an OBJ file (see [`Mesh::write_obj`]), completely
    /// or not at all ([`crate::image::write_atomic_with`]).
    pub fn save_obj(&self, path: &std::path::Path) -> Result<()> {
        crate::image::write_atomic_with(path, |w| self.write_obj(w))
    }

    /// The mesh with an affine map applied: positions by `m`, normals by its
    /// normal matrix (renormalized), and, under a mirroring `m`, triangle
    /// corners swapped so faces still wind counter-clockwise from outside.
    /// The result carries no analytic surface (it is in another frame).
    pub fn transformed(&self, m: glam::DMat4) -> Result<Mesh> {
        let nm = crate::scene::normal_matrix(glam::DMat3::from_mat4(m))?;
        let positions = self
            .positions
            .iter()
            .map(|p| m.transform_point3(p.as_dvec3()).as_vec3())
            .collect();
        let normals = self
            .normals
            .iter()
            .map(|n| crate::scene::transform_normal(&nm, *n))
            .collect();
        let mirrored = glam::DMat3::from_mat4(m).determinant() < 0.0;
        let triangles = if mirrored {
            // A mirror flips the winding; swap two corners so faces stay
            // counter-clockwise seen from outside.
            self.triangles.iter().map(|&[a, b, c]| [a, c, b]).collect()
        } else {
            self.triangles.clone()
        };
        Mesh::new(self.name.clone(), positions, normals, triangles)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::{cube, icosphere, torus, uv_sphere};

    /// The oracle: every undirected edge counted by direction, pair by
    /// pair, no hashing, no sorting (quadratic: small meshes only).
    fn closed_by_counting(positions: &[Vec3], triangles: &[[u32; 3]]) -> bool {
        let same =
            |a: u32, b: u32| weld_key(positions[a as usize]) == weld_key(positions[b as usize]);
        let edges: Vec<(u32, u32)> = triangles
            .iter()
            .filter(|t| !(same(t[0], t[1]) || same(t[1], t[2]) || same(t[2], t[0])))
            .flat_map(|t| [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])])
            .collect();
        !edges.is_empty()
            && edges.iter().all(|&(a, b)| {
                let along = edges
                    .iter()
                    .filter(|&&(c, d)| same(a, c) && same(b, d))
                    .count();
                let against = edges
                    .iter()
                    .filter(|&&(c, d)| same(a, d) && same(b, c))
                    .count();
                along == 1 && against == 1
            })
    }

    #[test]
    fn closed_meshes_and_every_one_triangle_break_of_them() {
        let meshes = [
            cube().unwrap(),
            uv_sphere(6, 4).unwrap(),
            icosphere(1).unwrap(),
            torus(6, 4).unwrap(),
        ];
        for m in &meshes {
            let (p, t) = (m.positions(), m.triangles());
            assert!(closed(p, t) && closed_by_counting(p, t), "{}", m.name());
            for i in 0..t.len() {
                let mut removed = t.to_vec();
                removed.remove(i);
                let mut flipped = t.to_vec();
                flipped[i].swap(0, 1);
                let mut doubled = t.to_vec();
                doubled.push(t[i]);
                let mut twice = t.to_vec();
                twice.push(t[i]);
                twice.push([t[i][0], t[i][2], t[i][1]]);
                for (what, tris) in [
                    ("removed", removed),
                    ("flipped", flipped),
                    ("doubled", doubled),
                    ("twice", twice),
                ] {
                    assert_eq!(closed(p, &tris), closed_by_counting(p, &tris), "{what} {i}");
                    assert!(!closed(p, &tris), "{} {what} {i}", m.name());
                }
            }
        }
    }

    #[test]
    fn welding_and_degenerate_triangles() {
        // A tetrahedron whose corners repeat (as at seams), plus a
        // triangle collapsed after welding: still closed.
        let v = [
            Vec3::ZERO,
            Vec3::X,
            Vec3::Y,
            Vec3::Z,
            Vec3::X,
            Vec3::new(-0.0, 0.0, 0.0),
        ];
        let t = [[0, 2, 1], [5, 1, 3], [4, 2, 3], [0, 3, 2], [0, 4, 5]];
        assert!(closed(&v, &t));
        assert!(closed_by_counting(&v, &t));
        // Only degenerate triangles: no surface, not closed.
        assert!(!closed(&v, &[[0, 5, 1]]));
        assert!(!closed(&v, &[]));
    }
}
