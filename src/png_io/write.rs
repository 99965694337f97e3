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

/// [`encode_png`] with the compression shared by the cores, for levels 2 and up
/// (lower levels, which cost little, are [`encode_png`]'s), and the rows not
/// filtered: for pictures of flat areas, text and many images side by side (the
/// compare sheet) no filter compresses as well as the adaptive choice or better
/// (the default scene's sheet at level 3: 673 KB against 751, the sphere's 1128
/// against 1144) at no cost, while choosing one per row cost more than the
/// compression saved. The rows are cut into strips, each strip deflated on its own
/// thread with the 32 KiB before it as its dictionary and ended on a sync flush but
/// the last, and the strips' streams joined into one zlib stream (pigz's way). The
/// same pixels as [`encode_png`]'s; the bytes differ. The sheet, about 1800 × 1340,
/// took 30 ms on one core at level 3.
pub fn encode_png_parallel<W: Write>(out: W, pixels: &Pixels<'_>, level: u8, record: &Record) -> Result<(), String> {
    if level < 2 {
        return encode_png(out, pixels, level, record);
    }
    let strips = rayon::current_num_threads().min(pixels.bytes.len() / MIN_STRIP_BYTES).max(1);
    encode_in_strips(out, pixels, level, record, strips)
}

/// [`encode_png_parallel`] in `strips` strips.
fn encode_in_strips<W: Write>(
    out: W,
    pixels: &Pixels<'_>,
    level: u8,
    record: &Record,
    strips: usize,
) -> Result<(), String> {
    let failed = |e: png::EncodingError| format!("PNG encoding: {e}");
    let mut encoder = encoder(out, pixels.width, pixels.height, pixels.color, level);
    record.add_to(&mut encoder).map_err(failed)?;
    // The header first: it refuses an image without rows or columns.
    let mut writer = encoder.write_header().map_err(failed)?;
    let zlib = zlib_in_strips(pixels, level.clamp(2, MAX_PNG_LEVEL), strips)?;
    // In chunks of at most 1 GiB (a chunk holds less than 2³¹ bytes).
    for idat in zlib.chunks(1 << 30) {
        writer.write_chunk(png::chunk::IDAT, idat).map_err(failed)?;
    }
    writer.finish().map_err(failed)
}

/// A strip smaller than this is not worth a thread of its own.
const MIN_STRIP_BYTES: usize = 256 << 10;

/// The deflate window: what a strip's dictionary holds of the data before it.
const WINDOW: usize = 32 << 10;

/// `pixels`' rows, each after its filter type byte (0, none), zlib-compressed at
/// `level` (2 to 9) in `strips` strips of whole rows, as one zlib stream. At least
/// one row.
fn zlib_in_strips(pixels: &Pixels<'_>, level: u8, strips: usize) -> Result<Vec<u8>, String> {
    use rayon::prelude::*;
    let bpp = if pixels.color == ColorType::Rgba { 4 } else { 3 };
    let row = pixels.width as usize * bpp;
    let height = pixels.height as usize;
    if pixels.bytes.len() != row * height {
        return Err(format!("PNG encoding: {} bytes for {height} rows of {row}", pixels.bytes.len()));
    }
    // Each row after its filter type byte, 0: none.
    let mut filtered = vec![0u8; height * (row + 1)];
    if row > 0 {
        for (out, line) in filtered.chunks_exact_mut(row + 1).zip(pixels.bytes.chunks_exact(row)) {
            out[1..].copy_from_slice(line);
        }
    }
    let rows_each = height.div_ceil(strips.max(1)).max(1);
    let bounds: Vec<(usize, usize)> =
        (0..height).step_by(rows_each).map(|y| (y * (row + 1), (y + rows_each).min(height) * (row + 1))).collect();
    let last = bounds.len().saturating_sub(1);
    let streams: Vec<Result<Vec<u8>, String>> = bounds
        .par_iter()
        .enumerate()
        .map(|(k, &(start, end))| {
            let dictionary = &filtered[start.saturating_sub(WINDOW)..start];
            deflate_strip(&filtered[start..end], dictionary, level, k == last)
        })
        .collect();
    // The zlib header: deflate with a 32 KiB window, FLEVEL from the level, no
    // preset dictionary, FCHECK making it a multiple of 31 (RFC 1950 § 2.2).
    let flevel: u8 = match level {
        ..=5 => 1,
        6 => 2,
        _ => 3,
    };
    let cmf = 0x78u8;
    let flg = flevel << 6;
    let flg = flg + (31 - ((cmf as u16 * 256 + flg as u16) % 31) as u8) % 31;
    let mut zlib = vec![cmf, flg];
    for stream in streams {
        zlib.extend(stream?);
    }
    let mut adler = simd_adler32::Adler32::new();
    adler.write(&filtered);
    zlib.extend(adler.finish().to_be_bytes());
    Ok(zlib)
}

/// `data` as raw deflate at `level`, after `dictionary` (the data just before it),
/// ended on a sync flush (byte-aligned, not final: another strip follows) or, for
/// the `last`, finished.
fn deflate_strip(data: &[u8], dictionary: &[u8], level: u8, last: bool) -> Result<Vec<u8>, String> {
    use flate2::{Compress, Compression, FlushCompress, Status};
    let failed = |e: flate2::CompressError| format!("PNG encoding: deflate: {e}");
    let mut z = Compress::new(Compression::new(level as u32), false);
    if !dictionary.is_empty() {
        z.set_dictionary(dictionary).map_err(failed)?;
    }
    let flush = if last { FlushCompress::Finish } else { FlushCompress::Sync };
    let mut out = Vec::with_capacity(data.len() / 2 + 64);
    loop {
        let consumed = z.total_in() as usize;
        let status = z.compress_vec(&data[consumed..], &mut out, flush).map_err(failed)?;
        let done_in = z.total_in() as usize == data.len();
        match status {
            Status::StreamEnd => break,
            // A sync flush is complete once all input is in and room was left over.
            _ if !last && done_in && out.len() < out.capacity() => break,
            _ => out.reserve(out.capacity().max(64)),
        }
    }
    Ok(out)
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

    /// A `width × height` image of `bpp` channels whose rows differ and repeat (so
    /// that long matches across strips occur).
    fn pattern(width: u32, height: u32, bpp: usize) -> Vec<u8> {
        (0..width as usize * height as usize * bpp)
            .map(|i| {
                let (px, c) = (i / bpp, i % bpp);
                let (x, y) = (px % width as usize, px / width as usize);
                ((x * 7 + (y % 5) * 13 + c * 50) % 251) as u8 ^ if y % 7 == 3 { 0x55 } else { 0 }
            })
            .collect()
    }

    /// The IDAT chunks' data of a PNG, joined.
    fn idat(png: &[u8]) -> Vec<u8> {
        let (mut at, mut data) = (8, Vec::new());
        while at + 8 <= png.len() {
            let len = u32::from_be_bytes(png[at..at + 4].try_into().unwrap()) as usize;
            if &png[at + 4..at + 8] == b"IDAT" {
                data.extend_from_slice(&png[at + 8..at + 8 + len]);
            }
            at += 12 + len;
        }
        data
    }

    #[test]
    fn the_strips_compressed_apart_decode_to_the_same_pixels_and_record_as_the_serial_encoder() {
        let record =
            Record { scene: Some("width = 16\n".into()), software: Some("bumpmap".into()), ..Record::default() };
        for (width, height, color) in
            [(97, 61, ColorType::Rgb), (64, 300, ColorType::Rgba), (1, 1, ColorType::Rgb), (3, 2, ColorType::Rgba)]
        {
            let bpp = if color == ColorType::Rgba { 4 } else { 3 };
            let bytes = pattern(width, height, bpp);
            let pixels = Pixels { width, height, color, bytes: &bytes };
            let mut serial = Vec::new();
            encode_png(&mut serial, &pixels, 6, &record).unwrap();
            let serial = crate::png_io::decode_png(&serial).unwrap();
            // More strips than rows too: a strip a row.
            for (strips, level) in [(1, 2), (3, 6), (7, 9), (400, 3)] {
                let mut parallel = Vec::new();
                encode_in_strips(&mut parallel, &pixels, level, &record, strips).unwrap();
                let at = format!("{width}×{height} {color:?}, {strips} strips, level {level}");
                // One zlib stream with its checksum right (which the png crate's
                // decoder does not check): inflated whole, a filter byte a row.
                let idat = idat(&parallel);
                let mut inflated = Vec::new();
                std::io::Read::read_to_end(&mut flate2::read::ZlibDecoder::new(&idat[..]), &mut inflated)
                    .unwrap_or_else(|e| panic!("{at}: {e}"));
                assert_eq!(inflated.len(), height as usize * (width as usize * bpp + 1), "{at}");
                let parallel = crate::png_io::decode_png(&parallel).unwrap_or_else(|e| panic!("{at}: {e}"));
                assert_eq!(parallel.image, serial.image, "{at}");
                assert_eq!(parallel.record, record, "{at}");
            }
        }
        // No rows: refused by the header, as the serial encoder refuses it.
        let empty = Pixels { width: 5, height: 0, color: ColorType::Rgba, bytes: &[] };
        for strips in [1, 2] {
            let err = encode_in_strips(&mut Vec::new(), &empty, 3, &record, strips).unwrap_err();
            assert_eq!(err, encode_png(&mut Vec::new(), &empty, 6, &record).unwrap_err());
        }
    }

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
