//! The library's error type, and the escaping that keeps it safe to print.
//!
//! Error messages quote their input: a spec, a file name, a word from an OBJ
//! line, a key from a scene file. That input can hold control characters (an
//! ESC sequence that recolours the terminal or moves the cursor, a newline
//! that forges a second message, a bidi override that reorders what follows),
//! so every [`Error`]'s `Display` escapes what it quotes (see [`escape`]):
//! a library user who prints an error is as safe as the `shadelab` binary.
//! Quoted words are also clipped (see [`MAX_QUOTE_CHARS`]), so a 3 MB line
//! cannot become a 3 MB message.

use std::borrow::Cow;
use std::fmt::{self, Write as _};
use std::path::PathBuf;

/// Everything that can go wrong in the library. Every variant carries enough
/// context to print a one-line message a user can act on.
///
/// `Display` escapes control characters in the text it quotes (see
/// [`escape`]); the fields themselves hold the input as given.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A `--mesh` specification that names no built-in mesh correctly.
    #[error("invalid mesh spec `{spec}`: {reason}", spec = Escaped(clip(.spec)), reason = Escaped(.reason))]
    MeshSpec {
        /// The spec as given.
        spec: String,
        /// What is wrong with it.
        reason: String,
    },
    /// An OBJ file that could not be read or is malformed.
    #[error("{path}:{line}: {reason}", path = Escaped(.path.display()), line = .line.map(|l| l.to_string()).unwrap_or_else(|| "-".into()), reason = Escaped(.reason))]
    Obj {
        /// The file.
        path: PathBuf,
        /// 1-based line number, when the problem is on one line.
        line: Option<usize>,
        /// What is wrong.
        reason: String,
    },
    /// A scene file that could not be parsed or holds a bad value.
    #[error("{path}{line}: {reason}", path = Escaped(.path.display()), line = .line.map(|l| format!(":{l}")).unwrap_or_default(), reason = Escaped(.reason))]
    SceneFile {
        /// The file.
        path: PathBuf,
        /// 1-based line number, when known.
        line: Option<usize>,
        /// What is wrong, naming the key.
        reason: String,
    },
    /// A mesh whose data is inconsistent (bad index, non-finite number, ...).
    #[error("invalid mesh: {}", Escaped(.0))]
    Mesh(String),
    /// An input over one of the documented resource limits, refused before
    /// the memory for it is allocated: triangles or vertices of a mesh or a
    /// scene ([`crate::geometry::MAX_TRIANGLES`],
    /// [`crate::geometry::MAX_VERTICES`]), the size of an OBJ or scene file
    /// ([`crate::geometry::MAX_OBJ_BYTES`],
    /// [`crate::scene::file::MAX_SCENE_FILE_BYTES`]), objects or lights in a
    /// scene ([`crate::scene::file::MAX_OBJECTS`],
    /// [`crate::scene::file::MAX_LIGHTS`]).
    #[error("{subject}: {count} {what} are over the limit of {limit}", subject = Escaped(.subject))]
    Limit {
        /// What is too big: a file, a mesh spec or a mesh's name.
        subject: String,
        /// What is counted (`"triangles"`, `"bytes"`, ...).
        what: &'static str,
        /// How many there are (at least this many, where counting stopped).
        count: u64,
        /// The limit.
        limit: u64,
    },
    /// A camera that cannot form a view (eye equal to target, up parallel to
    /// the view direction, bad field of view or clip planes).
    #[error("invalid camera: {}", Escaped(.0))]
    Camera(String),
    /// A value outside its documented range.
    #[error("invalid {what}: {reason}", what = Escaped(.what), reason = Escaped(.reason))]
    Value {
        /// The name of the value (a flag or field name).
        what: String,
        /// What is allowed.
        reason: String,
    },
    /// A shading mode that needs an analytic surface was asked for a mesh without one.
    #[error("shading `{mode}` needs an analytic surface, but mesh `{mesh}` has none (only the built-in sphere, icosphere, torus and plane carry one)", mode = Escaped(.mode), mesh = Escaped(.mesh))]
    NoSurface {
        /// The requested mode.
        mode: String,
        /// The mesh's name.
        mesh: String,
    },
    /// Image size zero or over the pixel limit.
    #[error("invalid image size {width}x{height}: {reason}", reason = Escaped(.reason))]
    ImageSize {
        /// Requested width.
        width: u32,
        /// Requested height.
        height: u32,
        /// Why it is refused.
        reason: String,
    },
    /// An I/O error while reading or writing a file.
    #[error("{path}: {source}", path = Escaped(.path.display()), source = Escaped(.source))]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// PNG encoding failed.
    #[error("{path}: cannot encode PNG: {reason}", path = Escaped(.path.display()), reason = Escaped(.reason))]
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

    pub(crate) fn limit(
        subject: impl Into<String>,
        what: &'static str,
        count: u64,
        limit: u64,
    ) -> Self {
        Error::Limit {
            subject: subject.into(),
            what,
            count,
            limit,
        }
    }
}

/// Whether `c` must not reach a terminal raw: the C0 controls (including
/// tab, newline and carriage return), DEL, the C1 controls (U+0080 to
/// U+009F; `\u{9b}` is a one-character CSI on some terminals), the bidi
/// embedding, override and isolate controls and marks (U+061C, U+200E,
/// U+200F, U+202A to U+202E, U+2066 to U+2069), which reorder the text that
/// follows them, and the line and paragraph separators U+2028 and U+2029.
pub fn is_unsafe_char(c: char) -> bool {
    c.is_control()
        || matches!(
            c,
            '\u{061c}'
                | '\u{200e}'
                | '\u{200f}'
                | '\u{202a}'..='\u{202e}'
                | '\u{2066}'..='\u{2069}'
                | '\u{2028}'
                | '\u{2029}'
        )
}

/// Writes `c` escaped: `\t`, `\n`, `\r`, `\x1b` below U+0080, `\u{202e}`
/// above.
fn write_escaped(out: &mut impl fmt::Write, c: char) -> fmt::Result {
    match c {
        '\t' => out.write_str("\\t"),
        '\n' => out.write_str("\\n"),
        '\r' => out.write_str("\\r"),
        c if (c as u32) < 0x80 => write!(out, "\\x{:02x}", c as u32),
        c => write!(out, "\\u{{{:x}}}", c as u32),
    }
}

/// `text` with every character [`is_unsafe_char`] calls unsafe written as an
/// escape (`\x1b`, `\n`, `\u{202e}`); borrowed when there is none.
///
/// Backslashes are left alone, so escaping is idempotent: the binary escapes
/// its final `error:` line again (it also holds text from outside the
/// library) without doubling what an [`Error`] escaped. The price is that a
/// name holding a literal `\x1b` reads like one holding ESC; for a
/// diagnostic that is the better trade than doubling every backslash of a
/// Windows path.
pub fn escape(text: &str) -> Cow<'_, str> {
    if !text.chars().any(is_unsafe_char) {
        return Cow::Borrowed(text);
    }
    let mut out = String::with_capacity(text.len() + 8);
    let _ = EscapeWriter(&mut out).write_str(text);
    Cow::Owned(out)
}

/// A `fmt::Write` adaptor that escapes what passes through it.
struct EscapeWriter<W>(W);

impl<W: fmt::Write> fmt::Write for EscapeWriter<W> {
    fn write_str(&mut self, s: &str) -> fmt::Result {
        let mut rest = s;
        while let Some((at, c)) = rest.char_indices().find(|&(_, c)| is_unsafe_char(c)) {
            self.0.write_str(&rest[..at])?;
            write_escaped(&mut self.0, c)?;
            rest = &rest[at + c.len_utf8()..];
        }
        self.0.write_str(rest)
    }
}

/// Displays its content with [`escape`] applied, without an intermediate
/// string: `format!("{}", Escaped(path.display()))`.
pub struct Escaped<T>(pub T);

impl<T: fmt::Display> fmt::Display for Escaped<T> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(EscapeWriter(&mut *f), "{}", self.0)
    }
}

/// The most characters of one input word (a number, an index, a key, a
/// spec) that an error message quotes; longer words are cut and end in `…`.
pub const MAX_QUOTE_CHARS: usize = 64;

/// `word` cut to [`MAX_QUOTE_CHARS`] characters, with `…` where it was cut.
pub(crate) fn clip(word: &str) -> Cow<'_, str> {
    match word.char_indices().nth(MAX_QUOTE_CHARS) {
        None => Cow::Borrowed(word),
        Some((at, _)) => Cow::Owned(format!("{}…", &word[..at])),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn escapes_controls_and_bidi_and_is_idempotent() {
        let raw = "a\x1b[31mb\nc\td\r\x7f\u{9b}\u{202e}é\\x";
        let e = escape(raw);
        assert_eq!(e, "a\\x1b[31mb\\nc\\td\\r\\x7f\\u{9b}\\u{202e}é\\x");
        assert_eq!(escape(&e), e);
        assert!(matches!(escape("plain é ✓"), Cow::Borrowed(_)));
        assert_eq!(Escaped("x\u{2066}y").to_string(), "x\\u{2066}y");
    }

    #[test]
    fn clips_long_words_on_character_boundaries() {
        assert_eq!(clip("short"), "short");
        let long = "é".repeat(100);
        let c = clip(&long);
        assert_eq!(c.chars().count(), MAX_QUOTE_CHARS + 1);
        assert!(c.ends_with('…'));
    }

    #[test]
    fn error_display_escapes_what_it_quotes() {
        let e = Error::Obj {
            path: "a\nb\x1b.obj".into(),
            line: Some(3),
            reason: "vertex index `\x1b[2J` is not a whole number".into(),
        };
        let msg = e.to_string();
        assert!(!msg.chars().any(is_unsafe_char), "{msg:?}");
        assert!(msg.starts_with("a\\nb\\x1b.obj:3: "), "{msg}");
        let e = Error::MeshSpec {
            spec: format!("\u{202e}{}", "x".repeat(1000)),
            reason: "r".into(),
        };
        let msg = e.to_string();
        assert!(msg.len() < 200 && msg.contains("\\u{202e}"), "{msg}");
    }
}
