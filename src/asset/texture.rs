//! PNG images as textures: RGBA f32 texels in [0, 1], row 0 the top of the image,
//! decoded by the program's one PNG reader (`crate::png_io::decode_samples`).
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
use crate::png_io::{decode_samples, Header, SampleLimits, SamplesError};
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

/// Decodes PNG `bytes` (from `path`, for messages) as a texture for `role`, through
/// the program's one PNG decoder ([`crate::png_io::decode_samples`]); the image's
/// size and kind are checked from its header, before its pixels are allocated.
pub fn decode_png(bytes: &[u8], path: &Path, role: Role, limits: &Limits) -> Result<Texture, AssetError> {
    let fail = |kind| AssetError::new(path, kind);
    if bytes.starts_with(&[0xFF, 0xD8, 0xFF]) {
        return Err(fail(ErrorKind::Unsupported("a JPEG image (textures are read from PNG files)".into())));
    }
    // The decoder's own allocations: the widest image the pixel limit allows, plus room.
    let budget = (limits.max_texture_pixels.saturating_mul(8).saturating_add(64 << 20)).min(usize::MAX as u64);
    let check = |header: &Header| -> Result<(), ErrorKind> {
        for (what, side) in [("the image width", header.width), ("the image height", header.height)] {
            Limits::check(what, "max_texture_side", limits.max_texture_side as u64, side as u64)?;
        }
        let texels = header.width as u64 * header.height as u64;
        Limits::check("the number of texels", "max_texture_pixels", limits.max_texture_pixels, texels)?;
        check_kind(role, header, path)
    };
    let samples =
        decode_samples(bytes, &SampleLimits { decoder_bytes: budget as usize }, check).map_err(|e| match e {
            SamplesError::Png(message) => fail(ErrorKind::Png(message.trim_start_matches("invalid PNG: ").to_string())),
            SamplesError::Refused(kind) => fail(kind),
        })?;
    let max = samples.max() as f64;
    let srgb = role == Role::BaseColor;
    let color = |c: f64| if srgb { srgb_to_linear(c) } else { c } as f32;
    let channels = samples.channels();
    let texels = (0..samples.width as usize * samples.height as usize)
        .map(|i| {
            let at = |k: usize| samples.sample(i, k) as f64 / max;
            let (rgb, a) = match channels {
                1 | 2 => ([at(0); 3], if channels == 2 && role == Role::BaseColor { at(1) } else { 1.0 }),
                _ => ([at(0), at(1), at(2)], if channels == 4 { at(3) } else { 1.0 }),
            };
            [color(rgb[0]), color(rgb[1]), color(rgb[2]), a as f32]
        })
        .collect();
    Ok(Texture { width: samples.width, height: samples.height, texels })
}

/// Refuses an image whose colour type cannot serve `role` (see the module notes),
/// and logs one that is converted.
fn check_kind(role: Role, header: &Header, path: &Path) -> Result<(), ErrorKind> {
    use crate::png_io::ColorType::*;
    let kind = match header.color {
        Grayscale => "grey",
        GrayscaleAlpha => "grey + alpha",
        Rgb => "RGB",
        Rgba => "RGBA",
        Indexed => "palette",
    };
    let bits = header.bit_depth;
    let refuse = |needs: &str| {
        Err(ErrorKind::ImageKind(format!("{} needs {needs}; this PNG is {kind} ({bits}-bit)", role.name())))
    };
    match (role, header.color) {
        (Role::NormalMap, Grayscale | GrayscaleAlpha) => refuse("an RGB or RGBA image"),
        (Role::HeightMap, Rgb | Rgba | Indexed) => refuse("a grey image"),
        (Role::NormalMap, Indexed)
        | (Role::HeightMap, GrayscaleAlpha)
        | (Role::BaseColor, Indexed | Grayscale | GrayscaleAlpha) => {
            log::info!("{}: {kind} image converted for {}", path.display(), role.name());
            Ok(())
        }
        _ => Ok(()),
    }
}

/// The sRGB transfer function's inverse (IEC 61966-2-1), as glTF's base colour uses it.
pub fn srgb_to_linear(c: f64) -> f64 {
    if c <= 0.04045 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}
