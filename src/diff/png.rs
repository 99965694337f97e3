//! Reading a PNG into the RGBA8 pixels that pixelmatch's command line (through pngjs
//! 7) would compare.
//!
//! For 8-bit RGBA files any decoder agrees. The other formats are brought to RGBA8 the
//! way pngjs does it, so that the same file gives the same count:
//! - grey is replicated into R, G and B; a missing alpha channel is 255;
//! - 16-bit samples become `round(v × 255 / 65535)`;
//! - a pixel made transparent by a tRNS colour key becomes (0, 0, 0, 0), not the key
//!   colour with alpha 0 (pngjs zeroes all four channels). This matters to the
//!   anti-aliasing test, which compares neighbours bit for bit.
//!
//! No gamma or colour-profile correction is applied, in pngjs or here.

use image::RgbaImage;
use std::path::{Path, PathBuf};

/// A file that could not be read as a PNG.
#[derive(Debug, thiserror::Error)]
#[error("{}: {message}", path.display())]
pub struct ReadError {
    pub path: PathBuf,
    pub message: String,
}

const SIGNATURE: &[u8] = b"\x89PNG\r\n\x1a\n";

/// Reads the PNG file at `path` as pixelmatch's command line would see it.
pub fn read_png(path: &Path) -> Result<RgbaImage, ReadError> {
    let fail = |message: String| ReadError { path: path.to_path_buf(), message };
    let bytes = std::fs::read(path).map_err(|e| fail(format!("cannot read: {e}")))?;
    if !bytes.starts_with(SIGNATURE) {
        return Err(fail("not a PNG file".into()));
    }
    decode(&bytes).map_err(|e| fail(format!("invalid PNG: {e}")))
}

fn decode(bytes: &[u8]) -> Result<RgbaImage, png::DecodingError> {
    let mut decoder = png::Decoder::new(std::io::Cursor::new(bytes));
    // Palette → RGB(A), bit depths below 8 → 8, tRNS → an alpha channel.
    decoder.set_transformations(png::Transformations::EXPAND);
    let mut reader = decoder.read_info()?;
    let colour_key = reader.info().trns.is_some()
        && matches!(reader.info().color_type, png::ColorType::Grayscale | png::ColorType::Rgb);
    let size = reader.output_buffer_size().ok_or(png::DecodingError::LimitsExceeded)?;
    let mut buf = vec![0; size];
    let frame = reader.next_frame(&mut buf)?;
    buf.truncate(frame.buffer_size());
    let (width, height) = (frame.width, frame.height);

    let sixteen = frame.bit_depth == png::BitDepth::Sixteen;
    let samples = frame.color_type.samples();
    let mut rgba = if frame.color_type == png::ColorType::Rgba && !sixteen {
        buf
    } else {
        let sample = |s: &[u8], k: usize| -> u8 {
            if sixteen {
                // (v + 128) / 257 is round(v / 257) = round(v × 255 / 65535): pngjs'
                // `Math.floor(v * 255 / 65535 + 0.5)` (v / 257 is never a half).
                ((u16::from_be_bytes([s[2 * k], s[2 * k + 1]]) as u32 + 128) / 257) as u8
            } else {
                s[k]
            }
        };
        let stride = samples * if sixteen { 2 } else { 1 };
        let mut out = Vec::with_capacity(width as usize * height as usize * 4);
        for s in buf.chunks_exact(stride) {
            let px = match frame.color_type {
                png::ColorType::Grayscale => [sample(s, 0), sample(s, 0), sample(s, 0), 255],
                png::ColorType::GrayscaleAlpha => [sample(s, 0), sample(s, 0), sample(s, 0), sample(s, 1)],
                png::ColorType::Rgb => [sample(s, 0), sample(s, 1), sample(s, 2), 255],
                // Rgba (Indexed does not survive EXPAND).
                _ => [sample(s, 0), sample(s, 1), sample(s, 2), sample(s, 3)],
            };
            out.extend_from_slice(&px);
        }
        out
    };
    if colour_key {
        for px in rgba.chunks_exact_mut(4).filter(|px| px[3] == 0) {
            px.fill(0);
        }
    }
    Ok(RgbaImage::from_raw(width, height, rgba).expect("the decoder's buffer holds width × height pixels"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sixteen_bit_rounding_is_pngjs_rounding() {
        for v in 0..=u16::MAX as u32 {
            let pngjs = ((v * 255) as f64 / 65535.0 + 0.5).floor() as u32;
            assert_eq!((v + 128) / 257, pngjs, "v = {v}");
        }
    }

    #[test]
    fn a_file_that_is_not_a_png_is_named_in_the_error() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("a.png");
        std::fs::write(&path, b"GIF89a").unwrap();
        let e = read_png(&path).unwrap_err();
        assert_eq!(e.to_string(), format!("{}: not a PNG file", path.display()));
        let e = read_png(&dir.path().join("missing.png")).unwrap_err();
        assert!(e.to_string().contains("missing.png: cannot read: "), "{e}");
        // The signature, then garbage.
        std::fs::write(&path, b"\x89PNG\r\n\x1a\nxxxx").unwrap();
        assert!(read_png(&path).unwrap_err().to_string().contains("a.png: invalid PNG: "));
    }
}
