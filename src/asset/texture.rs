//! PNG images as textures: RGBA f32 texels in [0, 1], row 0 the top of the image.
//!
//! 8- and 16-bit samples become UNORM values `c / (2ᵇ − 1)`, computed in f64 and
//! rounded once to f32, the value Vulkan's `_UNORM` formats give a shader (1-, 2- and
//! 4-bit grey is first widened to 8 bits by the PNG decoder, which keeps `c/(2ᵇ−1)`
//! exact). What each role accepts:
//!
//! | role | RGB, RGBA | palette | grey | grey + alpha |
//! |------|-----------|---------|------|--------------|
//! | normal map (UNORM, never sRGB) | read | converted to RGB | refused | refused |
//! | height map (UNORM) | refused | refused | read (grey in r, g, b) | converted (alpha dropped) |
//! | base colour (sRGB → linear) | read | converted | converted to RGB | converted |
//!
//! A base colour's r, g, b are decoded from sRGB as glTF defines
//! (`c ≤ 0.04045 ? c/12.92 : ((c + 0.055)/1.055)^2.4`); alpha is linear. A missing
//! alpha is 1. No gamma chunk or colour profile is applied (glTF ignores them too).

use super::error::{AssetError, ErrorKind, Limits};
use super::files::read_limited;
use super::gltf::ImageSource;
use std::path::Path;

/// What an image is used for, which decides what it may be and how it is decoded.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Role {
    /// A tangent-space normal map: an RGB(A) image, read as UNORM (not sRGB).
    NormalMap,
    /// A height map: a grey image, read as UNORM.
    HeightMap,
    /// A base colour: RGB(A) or grey, sRGB-encoded, decoded to linear (alpha as is).
    BaseColor,
}

impl Role {
    fn name(self) -> &'static str {
        match self {
            Role::NormalMap => "a normal map",
            Role::HeightMap => "a height map",
            Role::BaseColor => "a base colour",
        }
    }
}

/// One image level: `width × height` RGBA texels, row by row from the top.
#[derive(Clone, Debug, PartialEq)]
pub struct Texture {
    /// Width in texels.
    pub width: u32,
    /// Height in texels.
    pub height: u32,
    /// `width·height` texels, row-major from the top row.
    pub texels: Vec<[f32; 4]>,
}

impl Texture {
    /// A texture whose texel at column x, row y is `f(x, y)`.
    pub fn from_fn(width: u32, height: u32, mut f: impl FnMut(u32, u32) -> [f32; 4]) -> Texture {
        let texels = (0..height).flat_map(|y| (0..width).map(move |x| (x, y))).map(|(x, y)| f(x, y)).collect();
        Texture { width, height, texels }
    }

    /// The texel at column `x`, row `y` (row 0 at the top).
    #[inline]
    pub fn texel(&self, x: u32, y: u32) -> [f32; 4] {
        self.texels[y as usize * self.width as usize + x as usize]
    }
}

/// Reads the PNG file at `path` as a texture for `role`.
pub fn load_texture(path: &Path, role: Role, limits: &Limits) -> Result<Texture, AssetError> {
    let bytes = read_limited(path, limits)?;
    decode_png(&bytes, path, role, limits)
}

/// Reads a glTF material's image (a file, or bytes inside the glTF file) for `role`.
/// Errors about bytes inside the file name `gltf_path` and the image.
pub fn load_image(source: &ImageSource, gltf_path: &Path, role: Role, limits: &Limits) -> Result<Texture, AssetError> {
    match source {
        ImageSource::Path(path) => load_texture(path, role, limits),
        ImageSource::Bytes { bytes, origin, .. } => decode_png(bytes, gltf_path, role, limits).map_err(|mut e| {
            e.kind = match e.kind {
                ErrorKind::Png(m) => ErrorKind::Png(format!("{origin}: {m}")),
                ErrorKind::ImageKind(m) => ErrorKind::ImageKind(format!("{origin}: {m}")),
                ErrorKind::Unsupported(m) => ErrorKind::Unsupported(format!("{origin}: {m}")),
                other => other,
            };
            e
        }),
    }
}

/// Decodes PNG `bytes` (from `path`, for messages) as a texture for `role`; the
/// image's size is checked against `limits` before its pixels are allocated.
pub fn decode_png(bytes: &[u8], path: &Path, role: Role, limits: &Limits) -> Result<Texture, AssetError> {
    let fail = |kind| AssetError::new(path, kind);
    if bytes.starts_with(&[0xFF, 0xD8, 0xFF]) {
        return Err(fail(ErrorKind::Unsupported("a JPEG image (textures are read from PNG files)".into())));
    }
    if !bytes.starts_with(b"\x89PNG\r\n\x1a\n") {
        return Err(fail(ErrorKind::Png("not a PNG file".into())));
    }
    let png_error = |e: png::DecodingError| fail(ErrorKind::Png(e.to_string()));
    // The decoder's own allocations: the widest image the pixel limit allows, plus room.
    let budget = (limits.max_texture_pixels.saturating_mul(8).saturating_add(64 << 20)).min(usize::MAX as u64);
    let mut decoder =
        png::Decoder::new_with_limits(std::io::Cursor::new(bytes), png::Limits { bytes: budget as usize });
    decoder.ignore_checksums(false);
    decoder.set_transformations(png::Transformations::EXPAND);
    let mut reader = decoder.read_info().map_err(png_error)?;
    let info = reader.info();
    let (width, height, source, bits) = (info.width, info.height, info.color_type, info.bit_depth as u8);
    for (what, side) in [("the image width", width), ("the image height", height)] {
        Limits::check(what, "max_texture_side", limits.max_texture_side as u64, side as u64).map_err(fail)?;
    }
    Limits::check(
        "the number of texels",
        "max_texture_pixels",
        limits.max_texture_pixels,
        width as u64 * height as u64,
    )
    .map_err(fail)?;
    use png::ColorType::*;
    let kind = match source {
        Grayscale => "grey",
        GrayscaleAlpha => "grey + alpha",
        Rgb => "RGB",
        Rgba => "RGBA",
        Indexed => "palette",
    };
    let refuse = |needs: &str| {
        fail(ErrorKind::ImageKind(format!("{} needs {needs}; this PNG is {kind} ({bits}-bit)", role.name())))
    };
    match (role, source) {
        (Role::NormalMap, Grayscale | GrayscaleAlpha) => return Err(refuse("an RGB or RGBA image")),
        (Role::HeightMap, Rgb | Rgba | Indexed) => return Err(refuse("a grey image")),
        (Role::NormalMap, Indexed)
        | (Role::HeightMap, GrayscaleAlpha)
        | (Role::BaseColor, Indexed | Grayscale | GrayscaleAlpha) => {
            log::info!("{}: {kind} image converted for {}", path.display(), role.name())
        }
        _ => {}
    }
    let size = reader.output_buffer_size().ok_or_else(|| fail(ErrorKind::Png("image too large".into())))?;
    let mut buf = vec![0u8; size];
    let frame = reader.next_frame(&mut buf).map_err(png_error)?;
    reader.finish().map_err(png_error)?;
    let sixteen = frame.bit_depth == png::BitDepth::Sixteen;
    let channels = frame.color_type.samples();
    let max = if sixteen { 65535.0 } else { 255.0 };
    let sample = |px: &[u8], k: usize| -> f64 {
        let c = if sixteen { u16::from_be_bytes([px[2 * k], px[2 * k + 1]]) as f64 } else { px[k] as f64 };
        c / max
    };
    let stride = channels * if sixteen { 2 } else { 1 };
    let srgb = role == Role::BaseColor;
    let color = |c: f64| if srgb { srgb_to_linear(c) } else { c } as f32;
    let texels = buf[..frame.buffer_size()]
        .chunks_exact(stride)
        .map(|px| {
            let (rgb, a) = match channels {
                1 | 2 => {
                    ([sample(px, 0); 3], if channels == 2 && role == Role::BaseColor { sample(px, 1) } else { 1.0 })
                }
                _ => ([sample(px, 0), sample(px, 1), sample(px, 2)], if channels == 4 { sample(px, 3) } else { 1.0 }),
            };
            [color(rgb[0]), color(rgb[1]), color(rgb[2]), a as f32]
        })
        .collect();
    Ok(Texture { width: frame.width, height: frame.height, texels })
}

/// The sRGB transfer function's inverse (IEC 61966-2-1), as glTF's base colour uses it.
pub fn srgb_to_linear(c: f64) -> f64 {
    if c <= 0.04045 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}
