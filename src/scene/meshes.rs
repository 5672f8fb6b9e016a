//! Meshes kept from one scene build to the next.
//!
//! A program that builds many scenes of the same meshes (the explorer
//! builds one per request, several per camera move) would otherwise parse
//! and prepare each OBJ every time: 100–250 ms for the Stanford bunny,
//! against a frame of under 10 ms. A [`MeshCache`] keeps the prepared
//! meshes; an OBJ's entry is keyed by its file's length and modification
//! time as well as its path, so a file changed on disk is read again.

use std::collections::HashMap;
use std::path::Path;
use std::sync::{Arc, Mutex};
use std::time::SystemTime;

use crate::geometry::{Mesh, MeshSpec, VertexNormals};

/// What a prepared mesh depends on: the spec, for an OBJ the file's length
/// and time, the vertex normals, the crease angle (bits) and the
/// tessellation levels.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub(crate) struct MeshKey {
    spec: String,
    file: Option<(u64, Option<SystemTime>)>,
    normals: VertexNormals,
    crease: Option<u64>,
    levels: u32,
}

impl MeshKey {
    /// The key of `spec` prepared so. For an OBJ that cannot be read (its
    /// metadata), `None`: nothing is cached, and loading it reports why.
    pub(crate) fn new(
        spec: &MeshSpec,
        normals: VertexNormals,
        crease: Option<f64>,
        levels: u32,
    ) -> Option<MeshKey> {
        let file = match spec {
            MeshSpec::Obj(p) => Some(file_stamp(p)?),
            _ => None,
        };
        Some(MeshKey {
            spec: spec.to_string(),
            file,
            normals,
            crease: crease.map(f64::to_bits),
            levels,
        })
    }

    /// The same mesh before tessellation.
    pub(crate) fn untessellated(&self) -> MeshKey {
        MeshKey {
            levels: 0,
            ..self.clone()
        }
    }
}

/// A file's length and modification time (where the system has one).
fn file_stamp(path: &Path) -> Option<(u64, Option<SystemTime>)> {
    let m = std::fs::metadata(path).ok()?;
    Some((m.len(), m.modified().ok()))
}

/// Prepared meshes (loaded, with their vertex normals, creases and
/// tessellation) shared by the scene builds that are given it
/// ([`SceneFile::build_cached`](super::file::SceneFile::build_cached)),
/// least recently used first out, within a number of meshes and of
/// triangles. Safe to share between threads; a build holds its lock only
/// to look up and to insert, never while it loads.
pub struct MeshCache {
    inner: Mutex<Entries>,
    max_meshes: usize,
    max_triangles: u64,
}

#[derive(Default)]
struct Entries {
    /// Each mesh with the tick of its last use.
    meshes: HashMap<MeshKey, (Arc<Mesh>, u64)>,
    tick: u64,
    triangles: u64,
}

impl MeshCache {
    /// A cache of at most `max_meshes` meshes and `max_triangles` triangles
    /// in all; a mesh larger than that alone is not kept.
    pub fn new(max_meshes: usize, max_triangles: u64) -> MeshCache {
        MeshCache {
            inner: Mutex::new(Entries::default()),
            max_meshes,
            max_triangles,
        }
    }

    /// How many meshes it holds.
    pub fn len(&self) -> usize {
        self.lock().meshes.len()
    }

    /// Whether it holds none.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, Entries> {
        // The entries stay consistent whatever panicked while it was held.
        self.inner.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// The mesh of `key`, marked as just used.
    pub(crate) fn get(&self, key: &MeshKey) -> Option<Arc<Mesh>> {
        let mut e = self.lock();
        e.tick += 1;
        let tick = e.tick;
        let (mesh, used) = e.meshes.get_mut(key)?;
        *used = tick;
        Some(Arc::clone(mesh))
    }

    /// Keeps `mesh` as `key`'s, dropping the least recently used meshes
    /// until both bounds hold.
    pub(crate) fn insert(&self, key: MeshKey, mesh: &Arc<Mesh>) {
        let triangles = mesh.triangles().len() as u64;
        if triangles > self.max_triangles || self.max_meshes == 0 {
            return;
        }
        let mut e = self.lock();
        e.tick += 1;
        let tick = e.tick;
        if let Some((old, _)) = e.meshes.insert(key, (Arc::clone(mesh), tick)) {
            e.triangles -= old.triangles().len() as u64;
        }
        e.triangles += triangles;
        while e.meshes.len() > self.max_meshes || e.triangles > self.max_triangles {
            let Some(oldest) = e
                .meshes
                .iter()
                .min_by_key(|(_, (_, used))| *used)
                .map(|(k, _)| k.clone())
            else {
                break;
            };
            if let Some((m, _)) = e.meshes.remove(&oldest) {
                e.triangles -= m.triangles().len() as u64;
            }
        }
    }

    /// The mesh of `key` from the cache, else made by `make` and kept.
    /// Without a key (or a cache), `make` runs and nothing is kept.
    pub(crate) fn get_or_make<E>(
        cache: Option<&MeshCache>,
        key: Option<&MeshKey>,
        make: impl FnOnce() -> Result<Mesh, E>,
    ) -> Result<Arc<Mesh>, E> {
        let (Some(cache), Some(key)) = (cache, key) else {
            return make().map(Arc::new);
        };
        if let Some(m) = cache.get(key) {
            return Ok(m);
        }
        let m = Arc::new(make()?);
        cache.insert(key.clone(), &m);
        Ok(m)
    }
}

impl std::fmt::Debug for MeshCache {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let e = self.lock();
        f.debug_struct("MeshCache")
            .field("meshes", &e.meshes.len())
            .field("triangles", &e.triangles)
            .field("max_meshes", &self.max_meshes)
            .field("max_triangles", &self.max_triangles)
            .finish()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::uv_sphere;

    fn key(n: u32) -> MeshKey {
        let spec = MeshSpec::Sphere {
            segments: 3 + n,
            rings: 2,
        };
        MeshKey::new(&spec, VertexNormals::Exact, None, 0).unwrap()
    }

    #[test]
    fn keeps_the_most_recently_used_within_its_bounds() {
        let cache = MeshCache::new(2, u64::MAX);
        let m = Arc::new(uv_sphere(8, 4).unwrap());
        for n in 0..3 {
            cache.insert(key(n), &m);
        }
        assert_eq!(cache.len(), 2);
        assert!(cache.get(&key(0)).is_none(), "the oldest went first");
        // Using 1 makes 2 the oldest.
        assert!(cache.get(&key(1)).is_some());
        cache.insert(key(3), &m);
        assert!(cache.get(&key(1)).is_some());
        assert!(cache.get(&key(2)).is_none());
        assert!(cache.get(&key(3)).is_some());
    }

    #[test]
    fn holds_no_more_triangles_than_its_bound() {
        let m = Arc::new(uv_sphere(8, 4).unwrap());
        let t = m.triangles().len() as u64;
        let cache = MeshCache::new(100, 2 * t);
        for n in 0..5 {
            cache.insert(key(n), &m);
            assert!(cache.lock().triangles <= 2 * t);
        }
        assert_eq!(cache.len(), 2);
        // Too large alone: not kept.
        let small = MeshCache::new(100, t - 1);
        small.insert(key(0), &m);
        assert!(small.is_empty());
        // Replacing an entry counts its triangles once.
        let one = MeshCache::new(100, t);
        one.insert(key(0), &m);
        one.insert(key(0), &m);
        assert_eq!((one.len(), one.lock().triangles), (1, t));
    }

    #[test]
    fn an_unreadable_obj_has_no_key() {
        let spec = MeshSpec::Obj("/nonexistent/shadelab-no-such.obj".into());
        assert!(MeshKey::new(&spec, VertexNormals::Exact, None, 0).is_none());
    }
}
