//! The RGBA8 sRGB framebuffer, PNG and APNG output, atomic writes.

mod apng;

pub use apng::ApngWriter;

use std::io::Write;
use std::path::Path;

use crate::error::{Error, Result};

/// An 8-bit sRGB RGBA image, rows top to bottom, alpha 255 where drawn.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Image {
    width: u32,
    height: u32,
    data: Vec<u8>,
}

impl Image {
    /// A transparent black image.
    pub fn new(width: u32, height: u32) -> Self {
        Image {
            width,
            height,
            data: vec![0; width as usize * height as usize * 4],
        }
    }

    /// Wraps RGBA8 data; `None` if the length does not match.
    pub fn from_rgba(width: u32, height: u32, data: Vec<u8>) -> Option<Self> {
        (data.len() == width as usize * height as usize * 4).then_some(Image {
            width,
            height,
            data,
        })
    }

    /// Width in pixels.
    pub fn width(&self) -> u32 {
        self.width
    }

    /// Height in pixels.
    pub fn height(&self) -> u32 {
        self.height
    }

    /// The RGBA8 bytes, row-major from the top row.
    pub fn as_rgba(&self) -> &[u8] {
        &self.data
    }

    /// Mutable RGBA8 bytes.
    pub fn as_rgba_mut(&mut self) -> &mut [u8] {
        &mut self.data
    }

    /// The pixel at column `x`, row `y` (row 0 is the top). Panics if out of
    /// range, like slice indexing.
    pub fn pixel(&self, x: u32, y: u32) -> [u8; 4] {
        assert!(
            x < self.width && y < self.height,
            "pixel ({x}, {y}) outside {}x{}",
            self.width,
            self.height
        );
        let i = (y as usize * self.width as usize + x as usize) * 4;
        [
            self.data[i],
            self.data[i + 1],
            self.data[i + 2],
            self.data[i + 3],
        ]
    }

    /// Resizes (contents unspecified afterwards); reuses the allocation.
    pub(crate) fn resize(&mut self, width: u32, height: u32) {
        self.width = width;
        self.height = height;
        self.data.resize(width as usize * height as usize * 4, 0);
    }

    /// Encodes the image as PNG bytes.
    pub fn to_png(&self) -> Result<Vec<u8>> {
        let mut out = Vec::new();
        let enc = image::codecs::png::PngEncoder::new(&mut out);
        image::ImageEncoder::write_image(
            enc,
            &self.data,
            self.width,
            self.height,
            image::ExtendedColorType::Rgba8,
        )
        .map_err(|e| Error::Encode {
            path: "<memory>".into(),
            reason: e.to_string(),
        })?;
        Ok(out)
    }

    /// Writes the image as a PNG file, completely or not at all.
    pub fn save_png(&self, path: &Path) -> Result<()> {
        let bytes = self.to_png().map_err(|e| match e {
            Error::Encode { reason, .. } => Error::Encode {
                path: path.to_path_buf(),
                reason,
            },
            other => other,
        })?;
        write_atomic(path, &bytes)
    }
}

/// Writes `bytes` to `path` completely or not at all; see
/// [`write_atomic_with`]. Every file the library and the binary write
/// (PNG, OBJ, CSV, SVG) goes through here.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    write_atomic_with(path, |w| w.write_all(bytes))
}

/// Writes a file completely or not at all: `write` fills a new temporary
/// file beside `path` (through a buffer), which is then flushed, synced to
/// disk and renamed over `path` in one step. A reader, or a crash or kill
/// at any moment, sees the old file (or none) or the whole new one, never a
/// part. On any error (from `write`, which is how a failing disk shows, or
/// from the flush, sync or rename) the temporary file is removed and `path`
/// is left as it was.
///
/// The temporary file is `.NAME.PID.N.tmp` in the same folder (a rename
/// cannot cross file systems), created exclusively so it never replaces an
/// existing file; only a kill between its creation and the rename leaves it
/// behind, hidden and never under the final name.
///
/// A symbolic link is followed: the file it points to is replaced and the
/// link kept. A `path` that exists and is neither a file nor a folder (a
/// device such as `/dev/null`, a named pipe) is written directly, since a
/// rename would replace the device itself; such a write is not atomic.
///
/// # Errors
///
/// [`Error::Io`] naming `path`.
pub fn write_atomic_with<F>(path: &Path, write: F) -> Result<()>
where
    F: FnOnce(&mut dyn Write) -> std::io::Result<()>,
{
    use std::sync::atomic::{AtomicU64, Ordering};
    // Distinct per call, so threads writing the same path do not share a
    // temporary file.
    static NEXT: AtomicU64 = AtomicU64::new(0);

    let io = |source| Error::Io {
        path: path.to_path_buf(),
        source,
    };
    let target;
    let path = match std::fs::metadata(path) {
        Ok(m) if !m.is_file() && !m.is_dir() => {
            let file = std::fs::OpenOptions::new()
                .write(true)
                .open(path)
                .map_err(io)?;
            let mut out = std::io::BufWriter::new(file);
            return write(&mut out).and_then(|()| out.flush()).map_err(io);
        }
        // Replace what a link points to, not the link (a dangling link is
        // replaced itself).
        _ if path.is_symlink() => match std::fs::canonicalize(path) {
            Ok(t) => {
                target = t;
                target.as_path()
            }
            Err(_) => path,
        },
        _ => path,
    };
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    let name = path.file_name().ok_or_else(|| {
        io(std::io::Error::new(
            std::io::ErrorKind::InvalidInput,
            "not a file name",
        ))
    })?;
    let (tmp, file) = loop {
        let tmp = dir.join(format!(
            ".{}.{}.{}.tmp",
            name.to_string_lossy(),
            std::process::id(),
            NEXT.fetch_add(1, Ordering::Relaxed)
        ));
        match std::fs::OpenOptions::new()
            .write(true)
            .create_new(true)
            .open(&tmp)
        {
            Ok(f) => break (tmp, f),
            // A leftover of a killed process with the same id: next name.
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => continue,
            Err(e) => return Err(io(e)),
        }
    };
    let result = (|| {
        let mut out = std::io::BufWriter::with_capacity(1 << 16, file);
        write(&mut out)?;
        let file = out.into_inner().map_err(|e| e.into_error())?;
        file.sync_all()?;
        drop(file);
        std::fs::rename(&tmp, path)
    })();
    if let Err(e) = result {
        let _ = std::fs::remove_file(&tmp);
        return Err(io(e));
    }
    // Make the rename itself durable; the file is complete either way.
    #[cfg(unix)]
    if let Ok(d) = std::fs::File::open(dir) {
        let _ = d.sync_all();
    }
    Ok(())
}
