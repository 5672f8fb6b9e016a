//! Animated PNG (APNG) output: frames of one size, each shown for a fixed
//! delay, looping forever. Browsers and most image viewers play it; those
//! that do not show the first frame.

use crate::error::{Error, Result};
use crate::image::Image;

/// Encodes frames one at a time into an APNG in memory (write the bytes
/// with [`write_atomic`](super::write_atomic)).
pub struct ApngWriter {
    writer: png::Writer<Shared>,
    bytes: Shared,
    size: (u32, u32),
    frames: u32,
    written: u32,
}

/// The encoder's output buffer, shared so that the bytes can be taken back
/// after `png::Writer::finish`, which consumes the writer.
#[derive(Clone, Default)]
struct Shared(std::sync::Arc<std::sync::Mutex<Vec<u8>>>);

impl std::io::Write for Shared {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        self.0
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .extend_from_slice(buf);
        Ok(buf.len())
    }
    fn flush(&mut self) -> std::io::Result<()> {
        Ok(())
    }
}

fn encode_err(e: impl std::fmt::Display) -> Error {
    Error::Encode {
        path: "<animation>".into(),
        reason: e.to_string(),
    }
}

impl ApngWriter {
    /// An animation of `frames` frames of `width`×`height`, each shown
    /// for `delay_ms` milliseconds.
    pub fn new(width: u32, height: u32, frames: u32, delay_ms: u16) -> Result<Self> {
        if width == 0 || height == 0 || frames == 0 {
            return Err(Error::value(
                "animation",
                "needs at least one frame of at least 1x1 pixels",
            ));
        }
        let bytes = Shared::default();
        let mut enc = png::Encoder::new(bytes.clone(), width, height);
        enc.set_color(png::ColorType::Rgba);
        enc.set_depth(png::BitDepth::Eight);
        // Animations are large; the slower, tighter compression pays.
        enc.set_compression(png::Compression::High);
        enc.set_animated(frames, 0).map_err(encode_err)?;
        enc.set_frame_delay(delay_ms.max(1), 1000)
            .map_err(encode_err)?;
        let writer = enc.write_header().map_err(encode_err)?;
        Ok(ApngWriter {
            writer,
            bytes,
            size: (width, height),
            frames,
            written: 0,
        })
    }

    /// Adds the next frame; it must have the animation's size.
    pub fn push(&mut self, frame: &Image) -> Result<()> {
        if (frame.width(), frame.height()) != self.size {
            return Err(Error::value(
                "animation frame",
                format!(
                    "is {}x{}, the animation is {}x{}",
                    frame.width(),
                    frame.height(),
                    self.size.0,
                    self.size.1
                ),
            ));
        }
        if self.written == self.frames {
            return Err(Error::value(
                "animation",
                format!("has room for {} frames only", self.frames),
            ));
        }
        self.writer
            .write_image_data(frame.as_rgba())
            .map_err(encode_err)?;
        self.written += 1;
        Ok(())
    }

    /// The finished file's bytes; every announced frame must have been pushed.
    pub fn finish(self) -> Result<Vec<u8>> {
        if self.written != self.frames {
            return Err(Error::value(
                "animation",
                format!("{} of {} frames were written", self.written, self.frames),
            ));
        }
        self.writer.finish().map_err(encode_err)?;
        let mut out = self.bytes.0.lock().unwrap_or_else(|e| e.into_inner());
        Ok(std::mem::take(&mut *out))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn solid(w: u32, h: u32, v: u8) -> Image {
        Image::from_rgba(w, h, [v, 255 - v, 7, 255].repeat((w * h) as usize)).unwrap()
    }

    #[test]
    fn frames_decode_back_in_order() {
        let mut a = ApngWriter::new(5, 3, 3, 80).unwrap();
        for v in [10, 120, 250] {
            a.push(&solid(5, 3, v)).unwrap();
        }
        let bytes = a.finish().unwrap();
        let mut dec = png::Decoder::new(std::io::Cursor::new(bytes))
            .read_info()
            .unwrap();
        let info = dec.info();
        let actl = info.animation_control.expect("an acTL chunk");
        assert_eq!((actl.num_frames, actl.num_plays), (3, 0));
        let mut buf = vec![0; dec.output_buffer_size().unwrap()];
        for v in [10u8, 120, 250] {
            let f = dec.next_frame(&mut buf).unwrap();
            assert_eq!((f.width, f.height), (5, 3));
            assert_eq!(&buf[..4], &[v, 255 - v, 7, 255]);
            let fc = dec.info().frame_control.expect("an fcTL chunk");
            assert_eq!((fc.delay_num, fc.delay_den), (80, 1000));
        }
    }

    #[test]
    fn bad_frames_are_errors() {
        assert!(ApngWriter::new(0, 3, 1, 80).is_err());
        assert!(ApngWriter::new(3, 3, 0, 80).is_err());
        let mut a = ApngWriter::new(4, 4, 1, 80).unwrap();
        assert!(a.push(&solid(4, 3, 0)).is_err());
        a.push(&solid(4, 4, 0)).unwrap();
        assert!(a.push(&solid(4, 4, 0)).is_err());
        let b = ApngWriter::new(4, 4, 2, 80).unwrap();
        assert!(b.finish().is_err());
    }
}
