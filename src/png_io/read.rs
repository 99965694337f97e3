//! Reading a PNG: the whole file is decoded (every chunk's CRC and the image
//! data's Adler-32 checked, up to the end chunk), into the RGBA8 pixels that
//! pixelmatch's command line (through pngjs 7) would compare, with the format the
//! file stores and its [`Record`].
//!
//! For 8-bit RGBA files any decoder agrees. The other formats are brought to RGBA8 the
//! way pngjs does it, so that the same file gives the same count:
//! - grey is replicated into R, G and B; a missing alpha channel is 255;
//! - 16-bit samples become `round(v × 255 / 65535)`;
//! - a pixel made transparent by a tRNS colour key becomes (0, 0, 0, 0), not the key
//!   colour with alpha 0 (pngjs zeroes all four channels). This matters to the
//!   anti-aliasing test, which compares neighbours bit for bit.
//!
//! No gamma or colour-profile correction is applied, in pngjs or here. pngjs, too,
//! refuses a file with a bad CRC or Adler-32, or one that ends before its end chunk.

use super::Record;
use image::RgbaImage;
use std::path::{Path, PathBuf};

/// A file that could not be read as a PNG.
#[derive(Debug, thiserror::Error)]
#[error("{}: {message}", path.display())]
pub struct ReadError {
    /// The file.
    pub path: PathBuf,
    /// Why: it cannot be read, is not a PNG, or not a complete and valid one.
    pub message: String,
}

/// A decoded PNG.
#[derive(Clone, Debug)]
pub struct Png {
    /// The pixels as pngjs decodes them.
    pub image: RgbaImage,
    /// The colour type the file stores.
    pub color: png::ColorType,
    /// The bit depth the file stores.
    pub bit_depth: u8,
    /// What the file records about how it was made.
    pub record: Record,
}

const SIGNATURE: &[u8] = b"\x89PNG\r\n\x1a\n";

/// Reads and decodes the PNG file at `path`.
pub fn read_png(path: &Path) -> Result<Png, ReadError> {
    let fail = |message: String| ReadError { path: path.to_path_buf(), message };
    let bytes = std::fs::read(path).map_err(|e| fail(format!("cannot read: {e}")))?;
    decode_png(&bytes).map_err(fail)
}

/// Reads the PNG file at `path` as pixelmatch's command line would see it.
pub fn read_rgba(path: &Path) -> Result<RgbaImage, ReadError> {
    read_png(path).map(|png| png.image)
}

/// Decodes a PNG file's bytes; the error says why they are not a complete PNG.
pub fn decode_png(bytes: &[u8]) -> Result<Png, String> {
    if !bytes.starts_with(SIGNATURE) {
        return Err("not a PNG file".into());
    }
    let invalid = |e: png::DecodingError| format!("invalid PNG: {e}");
    let mut decoder = png::Decoder::new(std::io::Cursor::new(bytes));
    decoder.ignore_checksums(false);
    // Palette → RGB(A), bit depths below 8 → 8, tRNS → an alpha channel.
    decoder.set_transformations(png::Transformations::EXPAND);
    let mut reader = decoder.read_info().map_err(invalid)?;
    let (color, bit_depth) = (reader.info().color_type, reader.info().bit_depth as u8);
    let colour_key = reader.info().trns.is_some() && matches!(color, png::ColorType::Grayscale | png::ColorType::Rgb);
    let size = reader.output_buffer_size().ok_or("invalid PNG: the image is too large")?;
    let mut buf = vec![0; size];
    let frame = reader.next_frame(&mut buf).map_err(invalid)?;
    // To the end chunk: a file cut after its image data is not complete, and text
    // chunks may follow the image data.
    reader.finish().map_err(invalid)?;
    let record = Record::from_info(reader.info()).map_err(|e| format!("invalid PNG: {e}"))?;
    buf.truncate(frame.buffer_size());
    let image = to_rgba(buf, &frame, colour_key);
    Ok(Png { image, color, bit_depth, record })
}

/// The decoder's output (after EXPAND) as pngjs' RGBA8.
fn to_rgba(buf: Vec<u8>, frame: &png::OutputInfo, colour_key: bool) -> RgbaImage {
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
    RgbaImage::from_raw(width, height, rgba).expect("the decoder's buffer holds width × height pixels")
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

    #[test]
    fn a_truncated_or_corrupt_png_is_not_read_as_complete() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("a.png");
        let img = RgbaImage::from_fn(64, 64, |x, y| image::Rgba([(x * 3) as u8, (y * 5) as u8, 7, 255]));
        crate::png_io::write_rgba(&path, &img).unwrap();
        let bytes = std::fs::read(&path).unwrap();
        assert_eq!(read_rgba(&path).unwrap(), img);
        for cut in [bytes.len() - 1, bytes.len() - 12, bytes.len() / 2, 40, 8, 0] {
            std::fs::write(&path, &bytes[..cut]).unwrap();
            assert!(read_png(&path).is_err(), "cut at {cut} of {}", bytes.len());
        }
        let mut flipped = bytes.clone();
        flipped[bytes.len() / 2] ^= 0x40;
        std::fs::write(&path, &flipped).unwrap();
        assert!(read_png(&path).is_err(), "a flipped bit in the pixel data");
    }

    #[test]
    fn a_bad_adler32_is_refused_although_every_crc_is_right() {
        // Stored (level 0) deflate: the Adler-32 is the last 4 bytes of the IDAT data.
        let img = RgbaImage::from_pixel(4, 4, image::Rgba([1, 2, 3, 255]));
        let mut bytes = Vec::new();
        let pixels = crate::png_io::Pixels::rgba(&img);
        crate::png_io::encode_png(&mut bytes, &pixels, 0, &Record::default()).unwrap();
        let idat = bytes.windows(4).position(|w| w == b"IDAT").unwrap();
        let len = u32::from_be_bytes(bytes[idat - 4..idat].try_into().unwrap()) as usize;
        let data_end = idat + 4 + len;
        bytes[data_end - 1] ^= 1;
        let crc = crc32(&bytes[idat..data_end]);
        bytes[data_end..data_end + 4].copy_from_slice(&crc.to_be_bytes());
        let e = decode_png(&bytes).unwrap_err();
        assert!(e.starts_with("invalid PNG: "), "{e}");
    }

    /// CRC-32 as PNG chunks use it (over the chunk type and data).
    fn crc32(bytes: &[u8]) -> u32 {
        let mut crc = !0u32;
        for &b in bytes {
            crc ^= b as u32;
            for _ in 0..8 {
                crc = if crc & 1 == 1 { (crc >> 1) ^ 0xEDB8_8320 } else { crc >> 1 };
            }
        }
        !crc
    }
}
