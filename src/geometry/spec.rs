//! `--mesh` specifications: built-in shapes or OBJ paths.

use std::fmt;
use std::path::PathBuf;

use super::mesh::{MAX_TRIANGLES, MAX_VERTICES};
use super::{builtin, Mesh};
use crate::error::{Error, Result};

/// The largest number of triangles a built-in spec may ask for: the mesh
/// limit [`MAX_TRIANGLES`] (2²⁶, about 67 million), so a typo cannot
/// exhaust memory. Vertices are limited to [`MAX_VERTICES`] likewise; both
/// are checked from the spec's parameters, before anything is built.
pub const MAX_BUILTIN_TRIANGLES: u64 = MAX_TRIANGLES;

/// A parsed `--mesh` value.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum MeshSpec {
    /// `sphere:SxR`: UV sphere, S ≥ 3 segments, R ≥ 2 rings.
    Sphere {
        /// Segments around the y axis.
        segments: u32,
        /// Rings from pole to pole.
        rings: u32,
    },
    /// `icosphere:L`: subdivided icosahedron, L ≤ 10 levels.
    Icosphere {
        /// Subdivision levels.
        levels: u32,
    },
    /// `torus:SxR`: S ≥ 3 segments around the axis, R ≥ 3 around the tube.
    Torus {
        /// Segments around the y axis.
        segments: u32,
        /// Segments around the tube.
        rings: u32,
    },
    /// `cube`: the cube [−1, 1]³.
    Cube,
    /// `plane`: the square [−1, 1]² at y = 0 facing +y.
    Plane,
    /// Anything else: a Wavefront OBJ file.
    Obj(PathBuf),
}

/// Triangles and vertices of a built-in `sphere:SxR`, `torus:SxR` or
/// `icosphere:L` (exact, in `u64`, so no parameters overflow).
fn builtin_counts(spec: &MeshSpec) -> Option<(u64, u64)> {
    Some(match *spec {
        // Saturating: the fields are public, so a spec built by hand may
        // hold parameters `parse` refuses.
        MeshSpec::Sphere { segments, rings } => {
            let (s, r) = (segments as u64, rings as u64);
            (2 * s * r.saturating_sub(1), (r + 1) * (s + 1))
        }
        MeshSpec::Torus { segments, rings } => {
            let (s, r) = (segments as u64, rings as u64);
            (2 * s * r, (s + 1) * (r + 1))
        }
        MeshSpec::Icosphere { levels } => {
            let k = 4u64.saturating_pow(levels);
            (k.saturating_mul(20), k.saturating_mul(10).saturating_add(2))
        }
        MeshSpec::Cube => (12, 24),
        MeshSpec::Plane => (2, 4),
        MeshSpec::Obj(_) => return None,
    })
}

fn spec_err(spec: &str, reason: impl Into<String>) -> Error {
    Error::MeshSpec {
        spec: spec.to_string(),
        reason: reason.into(),
    }
}

fn parse_count(spec: &str, s: &str, what: &str) -> Result<u32> {
    s.parse::<u32>()
        .map_err(|_| spec_err(spec, format!("{what} `{s}` is not a whole number")))
}

fn parse_pair(spec: &str, args: &str, what: (&str, &str)) -> Result<(u32, u32)> {
    let (a, b) = args.split_once('x').ok_or_else(|| {
        spec_err(
            spec,
            format!("expected {}x{} (two whole numbers)", what.0, what.1),
        )
    })?;
    Ok((parse_count(spec, a, what.0)?, parse_count(spec, b, what.1)?))
}

impl MeshSpec {
    /// Parses a spec. Names of built-ins (`sphere`, `icosphere`, `torus`,
    /// `cube`, `plane`, with or without `:…`) are never taken as paths.
    ///
    /// # Errors
    ///
    /// [`Error::MeshSpec`] for malformed parameters, [`Error::Limit`] for a
    /// built-in over [`MAX_TRIANGLES`] triangles or [`MAX_VERTICES`]
    /// vertices.
    pub fn parse(spec: &str) -> Result<Self> {
        let (name, args) = match spec.split_once(':') {
            Some((n, a)) => (n, Some(a)),
            None => (spec, None),
        };
        let parsed = Self::parse_unchecked(spec, name, args)?;
        if let Some((triangles, vertices)) = builtin_counts(&parsed) {
            if triangles > MAX_BUILTIN_TRIANGLES {
                return Err(Error::limit(
                    spec,
                    "triangles",
                    triangles,
                    MAX_BUILTIN_TRIANGLES,
                ));
            }
            if vertices > MAX_VERTICES {
                return Err(Error::limit(spec, "vertices", vertices, MAX_VERTICES));
            }
        }
        Ok(parsed)
    }

    /// The triangles and vertices the spec makes, for a built-in; `None`
    /// for an OBJ file, whose counts are known only once it is read.
    pub fn counts(&self) -> Option<(u64, u64)> {
        builtin_counts(self)
    }

    fn parse_unchecked(spec: &str, name: &str, args: Option<&str>) -> Result<Self> {
        match (name, args) {
            ("sphere", Some(a)) => {
                let (segments, rings) = parse_pair(spec, a, ("segments", "rings"))?;
                if segments < 3 || rings < 2 {
                    return Err(spec_err(
                        spec,
                        "a UV sphere needs at least 3 segments and 2 rings",
                    ));
                }
                Ok(MeshSpec::Sphere { segments, rings })
            }
            ("torus", Some(a)) => {
                let (segments, rings) = parse_pair(spec, a, ("segments", "rings"))?;
                if segments < 3 || rings < 3 {
                    return Err(spec_err(
                        spec,
                        "a torus needs at least 3 segments and 3 rings",
                    ));
                }
                Ok(MeshSpec::Torus { segments, rings })
            }
            ("icosphere", Some(a)) => {
                let levels = parse_count(spec, a, "levels")?;
                if levels > 10 {
                    return Err(spec_err(spec, "at most 10 subdivision levels"));
                }
                Ok(MeshSpec::Icosphere { levels })
            }
            ("cube", None) => Ok(MeshSpec::Cube),
            ("plane", None) => Ok(MeshSpec::Plane),
            ("sphere" | "torus", None) => Err(spec_err(
                spec,
                format!("expected {name}:SxR, e.g. {name}:32x16"),
            )),
            ("icosphere", None) => Err(spec_err(spec, "expected icosphere:L, e.g. icosphere:3")),
            ("cube" | "plane", Some(_)) => {
                Err(spec_err(spec, format!("`{name}` takes no parameters")))
            }
            _ if spec.is_empty() => Err(spec_err(spec, "empty mesh spec")),
            _ => Ok(MeshSpec::Obj(PathBuf::from(spec))),
        }
    }

    /// Builds (or loads) the mesh.
    ///
    /// # Errors
    ///
    /// As [`MeshSpec::parse`] for a spec built by hand with parameters it
    /// would refuse; as [`super::load_obj`] for a file.
    pub fn load(&self) -> Result<Mesh> {
        if !matches!(self, MeshSpec::Obj(_)) {
            // The fields are public: check what `parse` checks.
            MeshSpec::parse(&self.to_string())?;
        }
        match self {
            MeshSpec::Sphere { segments, rings } => builtin::uv_sphere(*segments, *rings),
            MeshSpec::Icosphere { levels } => builtin::icosphere(*levels),
            MeshSpec::Torus { segments, rings } => builtin::torus(*segments, *rings),
            MeshSpec::Cube => builtin::cube(),
            MeshSpec::Plane => builtin::plane(),
            MeshSpec::Obj(path) => super::load_obj(path),
        }
    }
}

impl std::str::FromStr for MeshSpec {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self> {
        MeshSpec::parse(s)
    }
}

impl fmt::Display for MeshSpec {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            MeshSpec::Sphere { segments, rings } => write!(f, "sphere:{segments}x{rings}"),
            MeshSpec::Icosphere { levels } => write!(f, "icosphere:{levels}"),
            MeshSpec::Torus { segments, rings } => write!(f, "torus:{segments}x{rings}"),
            MeshSpec::Cube => write!(f, "cube"),
            MeshSpec::Plane => write!(f, "plane"),
            MeshSpec::Obj(p) => write!(f, "{}", p.display()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_and_rejects() {
        assert_eq!(
            MeshSpec::parse("sphere:16x8").unwrap(),
            MeshSpec::Sphere {
                segments: 16,
                rings: 8
            }
        );
        assert_eq!(
            MeshSpec::parse("sphere:16x8").unwrap().to_string(),
            "sphere:16x8"
        );
        for bad in [
            "sphere:0x0",
            "sphere:2x1",
            "sphere:3x1",
            "sphere",
            "sphere:16",
            "sphere:ax8",
            "sphere:-3x4",
            "torus:2x8",
            "icosphere:11",
            "icosphere:x",
            "cube:3",
            "sphere:100000x100000",
            "",
        ] {
            assert!(MeshSpec::parse(bad).is_err(), "{bad} accepted");
        }
        assert_eq!(
            MeshSpec::parse("bunny.obj").unwrap(),
            MeshSpec::Obj("bunny.obj".into())
        );
    }
}
