//! From a normal map's (filtered) texel to the surface-local normal `(s, t, h)` the
//! conventions use, and height maps turned into normal maps.
//!
//! A texel `(r, g, b)` in [0, 1] (UNORM) decodes as glTF's `normalTexture` does,
//! with two choices more:
//! 1. `x = 2r − 1`, `y = 2g − 1`, and `z = 2b − 1` (`channels = xyz`) or
//!    `z = √max(0, 1 − x² − y²)` (`channels = xy`, BC5/RG maps: after the remap,
//!    Falcor#478 is the bug of doing it before);
//! 2. `x` and `y` times `scale` (glTF's `normalTexture.scale`);
//! 3. into the project's frame, whose t runs *down* the image (see [`crate::asset`]):
//!    a green-up map (OpenGL, glTF, Blender) has +y *up* the image, so
//!    `(s, t, h) = (x, −y, z)`; a green-down map (DirectX) has +y down it, so
//!    `(s, t, h) = (x, y, z)`;
//! 4. normalized; a zero vector (a texel at exactly `(½, ½, ½)` with `xyz`) gives
//!    `(0, 0, 1)`.
//!
//! The GPU decodes after filtering (the texture holds the encoded texels), so the
//! CPU reference samples first ([`super::sampler`]), then decodes.

use super::sampler::Wrap;
use super::texture::Texture;
use glam::DVec3;

/// Which way a normal map's green channel points in the image.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Green {
    /// +y up the image: OpenGL, glTF, Blender.
    #[default]
    Up,
    /// +y down the image: DirectX.
    Down,
}

/// Which channels hold the normal.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Channels {
    /// r, g, b are x, y, z.
    #[default]
    Xyz,
    /// r, g are x, y; z is rebuilt.
    Xy,
}

/// How a normal map encodes its normals.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NormalEncoding {
    /// Applied to x and y after the remap (glTF's `normalTexture.scale`).
    pub scale: f64,
    /// Which way the green channel points.
    pub green: Green,
    /// Which channels hold the normal.
    pub channels: Channels,
}

impl Default for NormalEncoding {
    /// glTF's: scale 1, green up, xyz.
    fn default() -> Self {
        NormalEncoding { scale: 1.0, green: Green::Up, channels: Channels::Xyz }
    }
}

impl NormalEncoding {
    /// How [`height_to_normals`] encodes: scale 1, green down (the texel's y is t's
    /// component as it is), xyz.
    pub const DERIVED: NormalEncoding = NormalEncoding { scale: 1.0, green: Green::Down, channels: Channels::Xyz };

    /// The unit surface-local normal `(s, t, h)` of a sampled texel `rgb` (see the
    /// module notes).
    pub fn decode(&self, rgb: DVec3) -> DVec3 {
        let (x, y) = (2.0 * rgb.x - 1.0, 2.0 * rgb.y - 1.0);
        let z = match self.channels {
            Channels::Xyz => 2.0 * rgb.z - 1.0,
            Channels::Xy => (1.0 - x * x - y * y).max(0.0).sqrt(),
        };
        let (x, y) = (x * self.scale, y * self.scale);
        let t = match self.green {
            Green::Up => -y,
            Green::Down => y,
        };
        let n = DVec3::new(x, t, z);
        if n.length_squared() > 0.0 {
            n.normalize()
        } else {
            DVec3::Z
        }
    }

    /// The texel `rgb` in [0, 1] that [`decode`](Self::decode) turns back into the unit
    /// normal `n` (for `scale = 1`; `b` is written for `xy` maps too). For baking.
    pub fn encode(&self, n: DVec3) -> DVec3 {
        let y = match self.green {
            Green::Up => -n.y,
            Green::Down => n.y,
        };
        0.5 * DVec3::new(n.x, y, n.z) + DVec3::splat(0.5)
    }
}

/// `round(v·(2ᵇ − 1))` for `v` clamped to [0, 1]: the `bits`-bit sample (8 or 16) a PNG
/// stores for the UNORM value `v`.
pub fn quantize(v: f64, bits: u8) -> u16 {
    let max = ((1u32 << bits) - 1) as f64;
    (v.clamp(0.0, 1.0) * max).round() as u16
}

/// Bakes a normal map: the texel at column x, row y holds `encoding.encode(normal(st))`
/// at its centre `st = ((x + ½)/width, (y + ½)/height)` (the project's top-left
/// `(s, t)`), `normal` giving the unit (s, t, h) normal there; as an RGB PNG of
/// `bits` (8 or 16) bits per sample, maximally compressed.
pub fn bake_png(
    width: u32,
    height: u32,
    bits: u8,
    encoding: &NormalEncoding,
    normal: impl Fn(glam::DVec2) -> DVec3,
) -> Result<Vec<u8>, String> {
    let mut samples: Vec<u8> = Vec::with_capacity((width * height * 3 * bits as u32 / 8) as usize);
    for y in 0..height {
        for x in 0..width {
            let st = glam::DVec2::new((x as f64 + 0.5) / width as f64, (y as f64 + 0.5) / height as f64);
            for c in encoding.encode(normal(st)).to_array() {
                let q = quantize(c, bits);
                if bits == 16 {
                    samples.extend(q.to_be_bytes());
                } else {
                    samples.push(q as u8);
                }
            }
        }
    }
    // The project's PNG writer is 8-bit only; a baked map may be 16-bit.
    let mut png = Vec::new();
    let mut encoder = png::Encoder::new(&mut png, width, height);
    encoder.set_color(png::ColorType::Rgb);
    encoder.set_depth(if bits == 16 { png::BitDepth::Sixteen } else { png::BitDepth::Eight });
    encoder.set_deflate_compression(png::DeflateCompression::Level(9));
    encoder.set_filter(png::Filter::Adaptive);
    let mut writer = encoder.write_header().map_err(|e| e.to_string())?;
    writer.write_image_data(&samples).map_err(|e| e.to_string())?;
    writer.finish().map_err(|e| e.to_string())?;
    Ok(png)
}

/// The normal map of a height map, per texel, by central differences in texel space:
/// with `h` the height image's first channel and `A = amplitude` (the height, in
/// texel widths, of a step from 0 to 1 in the image),
/// `n = normalize(−A·(h[x+1, y] − h[x−1, y])/2, −A·(h[x, y+1] − h[x, y−1])/2, 1)`,
/// the neighbours addressed as `wrap` says (s across, t down). Row `y + 1` is the next
/// row down, which is increasing t, so `n` is `(s, t, h)` as it is, encoded with
/// [`NormalEncoding::DERIVED`]: texel `0.5 + 0.5·n` in f32, alpha 1.
pub fn height_to_normals(height: &Texture, amplitude: f64, wrap: [Wrap; 2]) -> Texture {
    let (w, h) = (height.width as i64, height.height as i64);
    let at = |x: i64, y: i64| height.texel(wrap[0].index(x, w) as u32, wrap[1].index(y, h) as u32)[0] as f64;
    Texture::from_fn(height.width, height.height, |x, y| {
        let (x, y) = (x as i64, y as i64);
        let ds = (at(x + 1, y) - at(x - 1, y)) / 2.0;
        let dt = (at(x, y + 1) - at(x, y - 1)) / 2.0;
        let n = DVec3::new(-amplitude * ds, -amplitude * dt, 1.0).normalize();
        let e = NormalEncoding::DERIVED.encode(n).as_vec3();
        [e.x, e.y, e.z, 1.0]
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_green_up_texel_pointing_up_the_image_is_minus_t() {
        let up = NormalEncoding::default();
        // (0.5, 1, 0.5): x = 0, y = 1, z = 0 — straight up the image.
        assert_eq!(up.decode(DVec3::new(0.5, 1.0, 0.5)), DVec3::new(0.0, -1.0, 0.0));
        let down = NormalEncoding { green: Green::Down, ..up };
        assert_eq!(down.decode(DVec3::new(0.5, 1.0, 0.5)), DVec3::new(0.0, 1.0, 0.0));
        // The flat texel.
        assert_eq!(up.decode(DVec3::new(0.5, 0.5, 1.0)), DVec3::Z);
        assert_eq!(up.decode(DVec3::splat(0.5)), DVec3::Z, "a zero vector falls back to +h");
    }

    #[test]
    fn two_channel_maps_rebuild_z_after_the_remap_then_scale() {
        let xy = NormalEncoding { scale: 2.0, green: Green::Down, channels: Channels::Xy };
        // r = 0.8, g = 0.5: x = 0.6, y = 0, z = √(1 − 0.36) = 0.8; scaled (1.2, 0, 0.8).
        let n = xy.decode(DVec3::new(0.8, 0.5, 0.0));
        let expected = DVec3::new(1.2, 0.0, 0.8).normalize();
        assert!((n - expected).length() < 1e-15, "{n}");
        // Past the unit circle z is 0, not NaN.
        assert_eq!(xy.decode(DVec3::new(1.0, 1.0, 0.0)), DVec3::new(1.0, 1.0, 0.0).normalize());
    }

    #[test]
    fn encode_inverts_decode_and_quantize_rounds() {
        for green in [Green::Up, Green::Down] {
            let e = NormalEncoding { green, ..Default::default() };
            let n = DVec3::new(0.3, -0.4, 0.5).normalize();
            assert!((e.decode(e.encode(n)) - n).length() < 1e-15);
        }
        assert_eq!([quantize(0.5, 8), quantize(1.2, 8), quantize(-1.0, 16), quantize(0.5, 16)], [128, 255, 0, 32768]);
    }

    /// The decoded normal of a derived map's texel.
    fn normal_at(map: &Texture, x: u32, y: u32) -> DVec3 {
        let [r, g, b, _] = map.texel(x, y).map(f64::from);
        NormalEncoding::DERIVED.decode(DVec3::new(r, g, b))
    }

    #[test]
    fn a_height_ramp_tilts_its_normal_against_the_slope_by_central_differences() {
        // h = x/3 across 4 columns (0, 1/3, 2/3, 1), the same on every row.
        let ramp = Texture::from_fn(4, 2, |x, _| [x as f32 / 3.0, 0.0, 0.0, 1.0]);
        let n = height_to_normals(&ramp, 3.0, [Wrap::ClampToEdge; 2]);
        // Inside: dh/dx = 1/3 per texel, A = 3: n ∝ (−1, 0, 1).
        let inner = normal_at(&n, 1, 0);
        assert!((inner - DVec3::new(-1.0, 0.0, 1.0).normalize()).length() < 1e-6, "{inner}");
        // At the clamped edge: (h[1] − h[0])/2 = 1/6: n ∝ (−½, 0, 1).
        let edge = normal_at(&n, 0, 1);
        assert!((edge - DVec3::new(-0.5, 0.0, 1.0).normalize()).length() < 1e-6, "{edge}");
        // Repeat wraps: at x = 0 the left neighbour is x = 3 (h = 1): (1/3 − 1)/2 = −1/3.
        let n = height_to_normals(&ramp, 3.0, [Wrap::Repeat; 2]);
        let wrapped = normal_at(&n, 0, 0);
        assert!((wrapped - DVec3::new(1.0, 0.0, 1.0).normalize()).length() < 1e-6, "{wrapped}");
        // A ramp down the rows tilts t: h = y (rows 0, 1), clamped: (1 − 0)/2 = ½, A = 2: n ∝ (0, −1, 1).
        let rows = Texture::from_fn(1, 2, |_, y| [y as f32, 0.0, 0.0, 1.0]);
        let n = height_to_normals(&rows, 2.0, [Wrap::ClampToEdge; 2]);
        let t = normal_at(&n, 0, 0);
        assert!((t - DVec3::new(0.0, -1.0, 1.0).normalize()).length() < 1e-6, "{t}");
    }
}
