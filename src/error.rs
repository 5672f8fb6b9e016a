//! The library's error type.

use std::path::PathBuf;

/// Everything that can go wrong in the library. Every variant carries enough
/// context to print a one-line message a user can act on.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A `--mesh` specification that names no built-in mesh correctly.
    #[error("invalid mesh spec `{spec}`: {reason}")]
    MeshSpec {
        /// The spec as given.
        spec: String,
        /// What is wrong with it.
        reason: String,
    },
    /// An OBJ file that could not be read or is malformed.
    #[error("{path}:{line}: {reason}", path = .path.display(), line = .line.map(|l| l.to_string()).unwrap_or_else(|| "-".into()))]
    Obj {
        /// The file.
        path: PathBuf,
        /// 1-based line number, when the problem is on one line.
        line: Option<usize>,
        /// What is wrong.
        reason: String,
    },
    /// A scene file that could not be parsed or holds a bad value.
    #[error("{path}{line}: {reason}", path = .path.display(), line = .line.map(|l| format!(":{l}")).unwrap_or_default())]
    SceneFile {
        /// The file.
        path: PathBuf,
        /// 1-based line number, when known.
        line: Option<usize>,
        /// What is wrong, naming the key.
        reason: String,
    },
    /// A mesh whose data is inconsistent (bad index, non-finite number, ...).
    #[error("invalid mesh: {0}")]
    Mesh(String),
    /// A camera that cannot form a view (eye equal to target, up parallel to
    /// the view direction, bad field of view or clip planes).
    #[error("invalid camera: {0}")]
    Camera(String),
    /// A value outside its documented range.
    #[error("invalid {what}: {reason}")]
    Value {
        /// The name of the value (a flag or field name).
        what: String,
        /// What is allowed.
        reason: String,
    },
    /// A shading mode that needs an analytic surface was asked for a mesh without one.
    #[error("shading `{mode}` needs an analytic surface, but mesh `{mesh}` has none (only the built-in sphere, icosphere, torus and plane carry one)")]
    NoSurface {
        /// The requested mode.
        mode: String,
        /// The mesh's name.
        mesh: String,
    },
    /// Image size zero or over the pixel limit.
    #[error("invalid image size {width}x{height}: {reason}")]
    ImageSize {
        /// Requested width.
        width: u32,
        /// Requested height.
        height: u32,
        /// Why it is refused.
        reason: String,
    },
    /// An I/O error while reading or writing a file.
    #[error("{path}: {source}", path = .path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// PNG encoding failed.
    #[error("{path}: cannot encode PNG: {reason}", path = .path.display())]
    Encode {
        /// The file.
        path: PathBuf,
        /// The encoder's message.
        reason: String,
    },
}

/// Shorthand for `Result<T, shadelab::Error>`.
pub type Result<T, E = Error> = std::result::Result<T, E>;

impl Error {
    pub(crate) fn value(what: impl Into<String>, reason: impl Into<String>) -> Self {
        Error::Value {
            what: what.into(),
            reason: reason.into(),
        }
    }
}
