//! Writing a PNG: 8-bit RGB or RGBA rows and a [`Record`], encoded at a compression
//! level and written atomically (a temporary file renamed over the destination, see
//! [`crate::output`]).

use super::Record;
use crate::output::{self, OutputError};
use image::{RgbImage, RgbaImage};
use png::ColorType;
use std::io::Write;
use std::path::Path;

/// The highest `--png-level`.
pub const MAX_PNG_LEVEL: u8 = 9;

/// How PNGs are encoded and written.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct PngOptions {
    /// Compression effort, `0..=MAX_PNG_LEVEL`: 0 stores the pixels; 1, the default,
    /// is fdeflate's ultra-fast mode with the Up filter (renders are smooth, so Up
    /// predicts them well and costs one subtraction a byte); 2 to 9 are zlib levels
    /// with adaptive filtering, 9 the smallest and slowest.
    pub level: u8,
    /// `fsync` each file before renaming it into place.
    pub fsync: bool,
}

impl Default for PngOptions {
    fn default() -> Self {
        PngOptions { level: 1, fsync: false }
    }
}

/// Packed 8-bit pixels to encode: `height` rows of `width` RGB or RGBA pixels.
#[derive(Clone, Copy, Debug)]
pub struct Pixels<'a> {
    /// Pixels a row.
    pub width: u32,
    /// Rows.
    pub height: u32,
    /// [`ColorType::Rgb`] or [`ColorType::Rgba`].
    pub color: ColorType,
    /// The rows, top first, with no padding.
    pub bytes: &'a [u8],
}

impl<'a> Pixels<'a> {
    /// The pixels of an RGBA image.
    pub fn rgba(image: &'a RgbaImage) -> Pixels<'a> {
        Pixels { width: image.width(), height: image.height(), color: ColorType::Rgba, bytes: image.as_raw() }
    }

    /// The pixels of an RGB image.
    pub fn rgb(image: &'a RgbImage) -> Pixels<'a> {
        Pixels { width: image.width(), height: image.height(), color: ColorType::Rgb, bytes: image.as_raw() }
    }
}

/// An 8-bit PNG encoder with the compression of `level` (see [`PngOptions::level`]),
/// for the callers that write more than one image (an animated PNG).
pub fn encoder<W: Write>(out: W, width: u32, height: u32, color: ColorType, level: u8) -> png::Encoder<'static, W> {
    let mut encoder = png::Encoder::new(out, width, height);
    encoder.set_color(color);
    encoder.set_depth(png::BitDepth::Eight);
    match level {
        0 => encoder.set_compression(png::Compression::NoCompression),
        1 => encoder.set_compression(png::Compression::Fastest),
        n => {
            encoder.set_deflate_compression(png::DeflateCompression::Level(n.min(MAX_PNG_LEVEL)));
            encoder.set_filter(png::Filter::Adaptive);
        }
    }
    encoder
}

/// Encodes `pixels` with `record` at compression `level` into `out`.
pub fn encode_png<W: Write>(out: W, pixels: &Pixels<'_>, level: u8, record: &Record) -> Result<(), String> {
    let failed = |e: png::EncodingError| format!("PNG encoding: {e}");
    let mut encoder = encoder(out, pixels.width, pixels.height, pixels.color, level);
    record.add_to(&mut encoder).map_err(failed)?;
    let mut writer = encoder.write_header().map_err(failed)?;
    writer.write_image_data(pixels.bytes).map_err(failed)?;
    writer.finish().map_err(failed)
}

/// Writes `pixels` with `record` as a PNG to `path` atomically, creating missing
/// parent folders.
pub fn write_png(path: &Path, pixels: &Pixels<'_>, options: &PngOptions, record: &Record) -> Result<(), OutputError> {
    output::write_atomically(path, options.fsync, |out| encode_png(out, pixels, options.level, record))
}

/// Writes a `width × height` PNG of `color` with `record` to `path` atomically, its
/// rows streamed: `rows` writes the packed rows, top first, into the encoder as they
/// are made, so the whole image is never held (a reference of any size, band by
/// band). The same pixels as [`write_png`]'s; an error from `rows`, or fewer bytes
/// than the image has, leaves `path` untouched.
pub fn write_png_rows(
    path: &Path,
    size: [u32; 2],
    color: ColorType,
    options: &PngOptions,
    record: &Record,
    rows: impl FnOnce(&mut dyn Write) -> Result<(), String>,
) -> Result<(), OutputError> {
    output::write_atomically(path, options.fsync, |out| {
        let failed = |e: png::EncodingError| format!("PNG encoding: {e}");
        let mut encoder = encoder(out, size[0], size[1], color, options.level);
        record.add_to(&mut encoder).map_err(failed)?;
        let mut writer = encoder.write_header().map_err(failed)?;
        let mut stream = writer.stream_writer().map_err(failed)?;
        rows(&mut stream)?;
        stream.finish().map_err(failed)
    })
}

/// A PNG written row by row as its rows are made, for a caller that writes several
/// at once (`compare` in bands: each image's band, then the next band): the rows go
/// through the encoder into the file, so the image is never held whole. For files
/// inside a [`crate::output::StagedDir`], which makes the whole folder appear at once
/// (a file left unfinished goes with the staging folder). The same pixels as
/// [`write_png`]'s.
pub struct RowWriter {
    path: std::path::PathBuf,
    /// Straight into the file: the stream writer gathers whole chunks itself.
    stream: png::StreamWriter<'static, std::fs::File>,
}

impl RowWriter {
    /// Creates `path` for a `width × height` image of `color` at compression `level`.
    pub fn create(path: &Path, size: [u32; 2], color: ColorType, level: u8) -> Result<RowWriter, OutputError> {
        let fail = |message: String| OutputError { path: path.to_path_buf(), message };
        let file = std::fs::File::create(path).map_err(|e| fail(e.to_string()))?;
        let writer = encoder(file, size[0], size[1], color, level).write_header().map_err(|e| fail(e.to_string()))?;
        let stream = writer.into_stream_writer().map_err(|e| fail(e.to_string()))?;
        Ok(RowWriter { path: path.to_path_buf(), stream })
    }

    /// Writes the next packed rows.
    pub fn write(&mut self, rows: &[u8]) -> Result<(), OutputError> {
        self.stream.write_all(rows).map_err(|e| OutputError { path: self.path.clone(), message: e.to_string() })
    }

    /// Ends the image (every row must have been written) and flushes the file.
    pub fn finish(self) -> Result<std::path::PathBuf, OutputError> {
        let path = self.path;
        let fail = |message: String| OutputError { path: path.clone(), message };
        self.stream.finish().map_err(|e| fail(e.to_string()))?;
        Ok(path)
    }
}

/// Writes an RGBA image with the default options and no record (diff images, the
/// reports' images).
pub fn write_rgba(path: &Path, image: &RgbaImage) -> Result<(), OutputError> {
    write_png(path, &Pixels::rgba(image), &PngOptions::default(), &Record::default())
}

/// Appends the RGB bytes of packed RGBA pixels (the alpha dropped) to `rgb`.
pub fn push_rgb(rgba: &[u8], rgb: &mut Vec<u8>) {
    let start = rgb.len();
    rgb.resize(start + rgba.len() / 4 * 3, 0);
    for (d, s) in rgb[start..].chunks_exact_mut(3).zip(rgba.chunks_exact(4)) {
        d.copy_from_slice(&s[..3]);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::png_io::read_png;

    #[test]
    fn rgb_output_drops_alpha_and_round_trips_with_its_record_at_every_level() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("rgb.png");
        let mut pixels = vec![9];
        push_rgb(&[1, 2, 3, 0, 4, 5, 6, 255], &mut pixels);
        assert_eq!(pixels, [9, 1, 2, 3, 4, 5, 6]);
        pixels.remove(0);
        let record = Record { scene_sha256: Some("ab".repeat(32)), device: Some("GPU ü".into()), ..Record::default() };
        for level in 0..=MAX_PNG_LEVEL {
            let options = PngOptions { level, fsync: level == 9 };
            let rgb = Pixels { width: 2, height: 1, color: ColorType::Rgb, bytes: &pixels };
            write_png(&path, &rgb, &options, &record).unwrap();
            let back = image::open(&path).unwrap();
            assert_eq!(back.color(), image::ColorType::Rgb8);
            assert_eq!(back.to_rgb8().into_raw(), pixels, "level {level}");
            let png = read_png(&path).unwrap();
            assert_eq!((png.image.dimensions(), png.color, png.bit_depth), ((2, 1), ColorType::Rgb, 8));
            assert_eq!(png.image.into_raw(), [1, 2, 3, 255, 4, 5, 6, 255]);
            assert_eq!(png.record, record, "level {level}");
        }
    }

    #[test]
    fn the_same_pixels_and_record_make_the_same_bytes() {
        let image = RgbaImage::from_fn(16, 8, |x, y| image::Rgba([x as u8 * 16, y as u8 * 32, 7, 255]));
        let record =
            Record { scene: Some("width = 16\n".into()), software: Some("bumpmap".into()), ..Record::default() };
        let encoded = |level| {
            let mut bytes = Vec::new();
            encode_png(&mut bytes, &Pixels::rgba(&image), level, &record).unwrap();
            bytes
        };
        for level in [1, 9] {
            assert_eq!(encoded(level), encoded(level), "level {level}: no timestamp, nothing random");
        }
        assert!(encoded(9).len() < encoded(0).len());
    }
}
