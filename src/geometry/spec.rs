//! `--mesh` specifications: built-in shapes or OBJ paths.

use std::fmt;
use std::path::PathBuf;

use super::{builtin, Mesh};
use crate::error::{Error, Result};

/// The largest number of triangles a built-in spec may ask for (2²⁶, about
/// 67 million), so a typo cannot exhaust memory.
pub const MAX_BUILTIN_TRIANGLES: u64 = 1 << 26;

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
    pub fn parse(spec: &str) -> Result<Self> {
        let (name, args) = match spec.split_once(':') {
            Some((n, a)) => (n, Some(a)),
            None => (spec, None),
        };
        let too_many = |tris: u64| -> Result<()> {
            if tris > MAX_BUILTIN_TRIANGLES {
                Err(spec_err(
                    spec,
                    format!("{tris} triangles is over the limit of {MAX_BUILTIN_TRIANGLES}"),
                ))
            } else {
                Ok(())
            }
        };
        match (name, args) {
            ("sphere", Some(a)) => {
                let (segments, rings) = parse_pair(spec, a, ("segments", "rings"))?;
                if segments < 3 || rings < 2 {
                    return Err(spec_err(
                        spec,
                        "a UV sphere needs at least 3 segments and 2 rings",
                    ));
                }
                too_many(2 * segments as u64 * (rings as u64 - 1))?;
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
                too_many(2 * segments as u64 * rings as u64)?;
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
    pub fn load(&self) -> Result<Mesh> {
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
