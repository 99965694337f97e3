//! Reading a PNG: the whole file is decoded (every chunk's CRC and the image
//! data's Adler-32 checked, up to the end chunk), into its samples as stored
//! ([`decode_samples`]: 8 or 16 bits, grey or colour, what textures read, with a
//! check of the header before the pixels are allocated), and from them into the
//! RGBA8 pixels that pixelmatch's command line (through pngjs 7) would compare
//! ([`decode_png`]), with the format the file stores and its [`Record`].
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

/// The `[width, height]` a PNG file's header gives, read without decoding its
/// pixels (to estimate the memory decoding takes).
pub fn dimensions(path: &Path) -> Result<[u32; 2], ReadError> {
    let fail = |message: String| ReadError { path: path.to_path_buf(), message };
    let file = std::fs::File::open(path).map_err(|e| fail(format!("cannot read: {e}")))?;
    let reader = png::Decoder::new(std::io::BufReader::new(file))
        .read_info()
        .map_err(|e| fail(format!("not a PNG file: {e}")))?;
    let info = reader.info();
    Ok([info.width, info.height])
}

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
    // No image the program makes is larger than its largest scene; a header that
    // says more is refused before its pixels are allocated (fuzzing found one asking
    // for 2 TB, which aborted the process).
    let side = crate::scene::schema::top::WIDTH.max.max(crate::scene::schema::top::HEIGHT.max);
    let check = |h: &Header| match u64::from(h.width) * u64::from(h.height) <= u64::from(side) * u64::from(side) {
        true => Ok(()),
        false => Err(format!(
            "the image is {}x{}, more pixels than the largest image bumpmap makes ({side}x{side})",
            h.width, h.height
        )),
    };
    let samples = decode_samples(bytes, &SampleLimits::default(), check).map_err(|e| match e {
        SamplesError::Png(message) | SamplesError::Refused(message) => message,
    })?;
    let (color, bit_depth) = (samples.stored, samples.bit_depth);
    let record = samples.record.clone();
    Ok(Png { image: to_rgba(&samples), color, bit_depth, record })
}

/// What a PNG's header says, for a caller to refuse the file before its pixels
/// are allocated.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Header {
    /// Pixels per row.
    pub width: u32,
    /// Rows.
    pub height: u32,
    /// The colour type the file stores (`Indexed` for a palette).
    pub color: png::ColorType,
    /// The bit depth the file stores: 1, 2, 4, 8 or 16.
    pub bit_depth: u8,
}

/// A PNG's samples as the file stores them, with only what makes every file
/// alike: a palette becomes RGB (RGBA with a tRNS chunk), grey of 1, 2 or 4 bits
/// becomes 8 (keeping `c/(2ᵇ − 1)`), a tRNS colour key becomes an alpha channel.
/// 16-bit samples stay 16-bit (what a texture wants; `diff` rounds them to 8).
#[derive(Clone, Debug)]
pub struct Samples {
    /// Pixels per row.
    pub width: u32,
    /// Rows.
    pub height: u32,
    /// The channels of `data`: grey, grey + alpha, RGB or RGBA.
    pub color: png::ColorType,
    /// The colour type and bit depth the file stores.
    pub stored: png::ColorType,
    /// Bits per sample of `data`: 8 or 16.
    pub bit_depth: u8,
    /// Whether a tRNS colour key made the alpha channel.
    pub colour_key: bool,
    /// Row by row from the top; 16-bit samples big-endian.
    pub data: Vec<u8>,
    /// What bumpmap recorded in the file's text chunks (scene, device, driver).
    pub record: Record,
}

impl Samples {
    /// Samples per pixel.
    pub fn channels(&self) -> usize {
        self.color.samples()
    }

    /// Whether samples are 16-bit.
    pub fn is_sixteen(&self) -> bool {
        self.data.len() == 2 * self.width as usize * self.height as usize * self.channels()
    }

    /// The largest sample value: 255 or 65535.
    pub fn max(&self) -> u16 {
        if self.is_sixteen() {
            u16::MAX
        } else {
            255
        }
    }

    /// Sample `k` of pixel `i` (row by row), as stored.
    #[inline]
    pub fn sample(&self, i: usize, k: usize) -> u16 {
        let at = i * self.channels() + k;
        if self.is_sixteen() {
            u16::from_be_bytes([self.data[2 * at], self.data[2 * at + 1]])
        } else {
            self.data[at] as u16
        }
    }
}

/// Bounds on what decoding a PNG may allocate.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct SampleLimits {
    /// Bytes the decoder may allocate for its own buffers (the png crate's limit).
    pub decoder_bytes: usize,
}

impl Default for SampleLimits {
    /// The png crate's default (64 MiB).
    fn default() -> Self {
        SampleLimits { decoder_bytes: png::Limits::default().bytes }
    }
}

/// Why PNG bytes were not decoded: not a complete, valid PNG, or refused by the
/// caller's check of its header.
#[derive(Debug, PartialEq)]
pub enum SamplesError<E> {
    /// Not a complete, valid PNG: the decoder's message.
    Png(String),
    /// The caller's header check refused it.
    Refused(E),
}

/// Decodes PNG bytes into their [`Samples`] (every CRC and the Adler-32 checked, to
/// the end chunk). `check` sees the header before any pixel is allocated, and may
/// refuse the file (its size, its colour type).
pub fn decode_samples<E>(
    bytes: &[u8],
    limits: &SampleLimits,
    check: impl FnOnce(&Header) -> Result<(), E>,
) -> Result<Samples, SamplesError<E>> {
    if !bytes.starts_with(SIGNATURE) {
        return Err(SamplesError::Png("not a PNG file".into()));
    }
    let invalid = |e: png::DecodingError| SamplesError::Png(format!("invalid PNG: {e}"));
    let mut decoder =
        png::Decoder::new_with_limits(std::io::Cursor::new(bytes), png::Limits { bytes: limits.decoder_bytes });
    decoder.ignore_checksums(false);
    // Palette → RGB(A), bit depths below 8 → 8, tRNS → an alpha channel.
    decoder.set_transformations(png::Transformations::EXPAND);
    let mut reader = decoder.read_info().map_err(invalid)?;
    let info = reader.info();
    let header =
        Header { width: info.width, height: info.height, color: info.color_type, bit_depth: info.bit_depth as u8 };
    check(&header).map_err(SamplesError::Refused)?;
    plausible_size(bytes, &header).map_err(SamplesError::Png)?;
    let colour_key = info.trns.is_some() && matches!(header.color, png::ColorType::Grayscale | png::ColorType::Rgb);
    let too_large = || SamplesError::Png("invalid PNG: the image is too large".into());
    let size = reader.output_buffer_size().ok_or_else(too_large)?;
    // An allocation that fails is an error, not an abort.
    let mut data = Vec::new();
    data.try_reserve_exact(size)
        .map_err(|_| SamplesError::Png(format!("cannot allocate {size} bytes for the image")))?;
    data.resize(size, 0);
    let frame = reader.next_frame(&mut data).map_err(invalid)?;
    // To the end chunk: a file cut after its image data is not complete, and text
    // chunks may follow the image data.
    reader.finish().map_err(invalid)?;
    let record = Record::from_info(reader.info()).map_err(|e| SamplesError::Png(format!("invalid PNG: {e}")))?;
    data.truncate(frame.buffer_size());
    Ok(Samples {
        width: frame.width,
        height: frame.height,
        color: frame.color_type,
        stored: header.color,
        bit_depth: header.bit_depth,
        colour_key,
        data,
        record,
    })
}

/// The most a deflate stream expands: 1032 to 1 (zlib's technical notes, "Maximum
/// compression factor": a 258-byte match per 2 bits, after the stream's headers).
const DEFLATE_MAX_RATIO: u64 = 1032;

/// Refuses a header whose pixels the file's image data could not hold, before they
/// are allocated: fuzzing found 154 bytes declaring 30 × 4 194 334 pixels, which
/// allocated 500 MB and took seconds to find the stream short.
fn plausible_size(bytes: &[u8], header: &Header) -> Result<(), String> {
    let channels = header.color.samples() as u64;
    // The filtered rows hold at least the packed pixels (more with interlacing).
    let row = (u64::from(header.width) * channels * u64::from(header.bit_depth)).div_ceil(8);
    let pixels = row * u64::from(header.height);
    let compressed = image_data_bytes(bytes);
    match pixels <= DEFLATE_MAX_RATIO * (compressed + 1) {
        true => Ok(()),
        false => Err(format!(
            "invalid PNG: its image data is {compressed} bytes, which no deflate stream expands to the {} bytes \
             of a {}x{} image (at most {DEFLATE_MAX_RATIO} to 1)",
            pixels, header.width, header.height
        )),
    }
}

/// The bytes of the IDAT chunks the file holds, walking the chunk structure: a
/// chunk cut short counts with what is there (fuzzing's second find declared 11 MB
/// of image data in a 44-byte file), and ends the walk, as a malformed one does
/// (the decoder reports them).
fn image_data_bytes(bytes: &[u8]) -> u64 {
    let mut at = SIGNATURE.len();
    let mut total = 0u64;
    while let Some(head) = bytes.get(at..at + 8) {
        let length = u64::from(u32::from_be_bytes([head[0], head[1], head[2], head[3]]));
        if &head[4..8] == b"IDAT" {
            total += length.min((bytes.len() - (at + 8)) as u64);
        }
        // Length, type, data and CRC.
        match usize::try_from(length).ok().and_then(|n| at.checked_add(12 + n)) {
            Some(next) => at = next,
            None => break,
        }
    }
    total
}

/// Samples as pngjs' RGBA8.
fn to_rgba(samples: &Samples) -> RgbaImage {
    let (width, height) = (samples.width, samples.height);
    let sixteen = samples.is_sixteen();
    let mut rgba = if samples.color == png::ColorType::Rgba && !sixteen {
        samples.data.clone()
    } else {
        let sample = |i: usize, k: usize| -> u8 {
            let v = samples.sample(i, k);
            if sixteen {
                // (v + 128) / 257 is round(v / 257) = round(v × 255 / 65535): pngjs'
                // `Math.floor(v * 255 / 65535 + 0.5)` (v / 257 is never a half).
                ((v as u32 + 128) / 257) as u8
            } else {
                v as u8
            }
        };
        let mut out = Vec::with_capacity(width as usize * height as usize * 4);
        for i in 0..width as usize * height as usize {
            let px = match samples.color {
                png::ColorType::Grayscale => [sample(i, 0), sample(i, 0), sample(i, 0), 255],
                png::ColorType::GrayscaleAlpha => [sample(i, 0), sample(i, 0), sample(i, 0), sample(i, 1)],
                png::ColorType::Rgb => [sample(i, 0), sample(i, 1), sample(i, 2), 255],
                // Rgba (Indexed does not survive EXPAND).
                _ => [sample(i, 0), sample(i, 1), sample(i, 2), sample(i, 3)],
            };
            out.extend_from_slice(&px);
        }
        out
    };
    if samples.colour_key {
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
    fn an_image_compressed_as_far_as_deflate_goes_is_read_and_one_beyond_it_is_refused_unallocated() {
        // A solid 4096² RGBA image at the highest compression: 64 MiB of pixels in about
        // 65 KB, near deflate's 1032:1; it must still be read.
        let (w, h) = (4096u32, 4096u32);
        let mut file = Vec::new();
        let mut encoder = png::Encoder::new(&mut file, w, h);
        encoder.set_color(png::ColorType::Rgba);
        encoder.set_compression(png::Compression::High);
        let mut writer = encoder.write_header().unwrap();
        writer.write_image_data(&vec![0u8; (w * h * 4) as usize]).unwrap();
        writer.finish().unwrap();
        let ratio = (w * h * 4) as f64 / image_data_bytes(&file) as f64;
        assert!(ratio > 500.0, "compressed {ratio:.0} to 1");
        let png = decode_png(&file).unwrap();
        assert_eq!(png.image.dimensions(), (w, h));
        // The same data under a header of 4097 times as many rows cannot be it.
        let header = Header { width: w, height: h * 4097, color: png::ColorType::Rgba, bit_depth: 8 };
        let e = plausible_size(&file, &header).unwrap_err();
        assert!(e.starts_with("invalid PNG: its image data is "), "{e}");
        assert!(e.ends_with(&format!("bytes of a 4096x{} image (at most 1032 to 1)", h * 4097)), "{e}");
    }

    #[test]
    fn the_image_data_is_the_sum_of_the_idat_bytes_present_and_a_cut_chunk_ends_the_walk() {
        let chunk = |kind: &[u8], n: usize| {
            let mut c = (n as u32).to_be_bytes().to_vec();
            c.extend_from_slice(kind);
            c.extend(std::iter::repeat_n(0u8, n + 4));
            c
        };
        let mut file = SIGNATURE.to_vec();
        for (kind, n) in [(&b"IHDR"[..], 13), (b"IDAT", 100), (b"tEXt", 7), (b"IDAT", 28), (b"IEND", 0)] {
            file.extend(chunk(kind, n));
        }
        assert_eq!(image_data_bytes(&file), 128);
        file.extend_from_slice(&u32::MAX.to_be_bytes());
        file.extend_from_slice(b"IDAT");
        file.extend_from_slice(&[0; 10]);
        assert_eq!(image_data_bytes(&file), 128 + 10, "a chunk cut short counts what is there");
        assert_eq!(image_data_bytes(&SIGNATURE[..4]), 0);
    }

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
