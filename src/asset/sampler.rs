//! An f64 texture sampler that does what a Vulkan sampler does (Vulkan spec,
//! "Texel Filtering", "Level-of-Detail Operation", "Texel Coordinate Wrapping"), for
//! the CPU reference.
//!
//! - Texel space: `u = s·width_l`, `v = t·height_l` at level `l`.
//! - Nearest: texel `(⌊u⌋, ⌊v⌋)`. Linear: `i₀ = ⌊u − ½⌋`, `α = frac(u − ½)`, the four
//!   texels `i₀, i₀ + 1` × `j₀, j₀ + 1` weighted `(1 − α)`/`α` and `(1 − β)`/`β`.
//! - Wrapping on the integer texel index: repeat `i mod size`, clamp to edge
//!   `clamp(i, 0, size − 1)`, mirrored repeat `(size − 1) − mirror((i mod 2·size) − size)`
//!   with `mirror(a) = a ≥ 0 ? a : −(1 + a)`.
//! - LOD from the screen-space derivatives of `(s, t)` (exact ones, where the GPU
//!   takes differences over a 2×2 quad): `ρ_x = |(∂u/∂x, ∂v/∂x)|`,
//!   `ρ_y = |(∂u/∂y, ∂v/∂y)|` with u, v at level 0, `λ_base = log₂ max(ρ_x, ρ_y)`
//!   (no anisotropy), `λ = clamp(λ_base + lod_bias, min_lod, max_lod)`.
//! - `λ ≤ 0` magnifies (`mag_filter`), `λ > 0` minifies (`min_filter`).
//! - Level: `d = clamp(λ, 0, q)`, `q` the last level. Mipmap mode nearest reads level
//!   `⌈d + ½⌉ − 1` (the spec's preferred rounding); linear reads `⌊d⌋` and `⌊d⌋ + 1`
//!   (clamped to q) blended by `frac(d)`.
//!
//! Real GPUs filter with a few bits of sub-texel precision; this is the exact value
//! they approximate.

use super::mipmap::MipChain;
use super::texture::Texture;
use glam::{DVec2, DVec4};

/// A filter within one level.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Filter {
    /// The texel nearest the sample point.
    Nearest,
    /// The 2×2 texels around it, blended bilinearly.
    #[default]
    Linear,
}

/// How levels are chosen and combined.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum MipmapMode {
    /// The nearest level.
    Nearest,
    /// The two levels around λ, blended (trilinear with linear filters).
    #[default]
    Linear,
}

/// What happens past the texture's edge.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Wrap {
    /// The texture tiles: index modulo size.
    #[default]
    Repeat,
    /// The edge texel repeats.
    ClampToEdge,
    /// The texture tiles, every other copy mirrored.
    MirroredRepeat,
}

impl Wrap {
    /// The texel index that index `i` reads in a row of `size` texels.
    #[inline]
    pub fn index(self, i: i64, size: i64) -> i64 {
        match self {
            Wrap::Repeat => i.rem_euclid(size),
            Wrap::ClampToEdge => i.clamp(0, size - 1),
            Wrap::MirroredRepeat => {
                let a = i.rem_euclid(2 * size) - size;
                (size - 1) - if a >= 0 { a } else { -(1 + a) }
            }
        }
    }
}

/// The parts of `VkSamplerCreateInfo` that the asset textures use.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sampler {
    /// `magFilter`: when a texel covers more than a pixel (λ ≤ 0).
    pub mag_filter: Filter,
    /// `minFilter`: when a pixel covers more than a texel (λ > 0).
    pub min_filter: Filter,
    /// `mipmapMode`: how levels are chosen and blended.
    pub mipmap_mode: MipmapMode,
    /// `addressModeU` (across s).
    pub wrap_s: Wrap,
    /// `addressModeV` (along t).
    pub wrap_t: Wrap,
    /// `mipLodBias`, added to λ.
    pub lod_bias: f64,
    /// `minLod`: λ is clamped to at least this.
    pub min_lod: f64,
    /// `VK_LOD_CLAMP_NONE` is `f64::INFINITY` here.
    pub max_lod: f64,
}

impl Default for Sampler {
    /// Trilinear, repeat, no bias, no LOD clamp.
    fn default() -> Self {
        Sampler {
            mag_filter: Filter::Linear,
            min_filter: Filter::Linear,
            mipmap_mode: MipmapMode::Linear,
            wrap_s: Wrap::Repeat,
            wrap_t: Wrap::Repeat,
            lod_bias: 0.0,
            min_lod: 0.0,
            max_lod: f64::INFINITY,
        }
    }
}

impl Sampler {
    /// λ for `chain` at a fragment whose `(s, t)` changes by `d_dx` per pixel to the
    /// right and `d_dy` per pixel down: `clamp(log₂ ρ_max + lod_bias, min_lod, max_lod)`.
    pub fn lod(&self, chain: &MipChain, d_dx: DVec2, d_dy: DVec2) -> f64 {
        let base = chain.base();
        let size = DVec2::new(base.width as f64, base.height as f64);
        let rho = (d_dx * size).length().max((d_dy * size).length());
        (rho.log2() + self.lod_bias).clamp(self.min_lod, self.max_lod)
    }

    /// The filtered RGBA at `st`, at the LOD the derivatives give.
    pub fn sample(&self, chain: &MipChain, st: DVec2, d_dx: DVec2, d_dy: DVec2) -> DVec4 {
        self.sample_lod(chain, st, self.lod(chain, d_dx, d_dy))
    }

    /// The filtered RGBA at `st` at LOD `lambda` (already biased and clamped).
    pub fn sample_lod(&self, chain: &MipChain, st: DVec2, lambda: f64) -> DVec4 {
        let filter = if lambda <= 0.0 { self.mag_filter } else { self.min_filter };
        let q = (chain.levels.len() - 1) as f64;
        let d = if lambda.is_nan() { 0.0 } else { lambda.clamp(0.0, q) };
        match self.mipmap_mode {
            MipmapMode::Nearest => {
                let level = ((d + 0.5).ceil() - 1.0).max(0.0) as usize;
                self.sample_level(&chain.levels[level], filter, st)
            }
            MipmapMode::Linear => {
                let hi = d.floor() as usize;
                let lo = (hi + 1).min(chain.levels.len() - 1);
                let delta = d - d.floor();
                let a = self.sample_level(&chain.levels[hi], filter, st);
                if delta == 0.0 {
                    return a;
                }
                (1.0 - delta) * a + delta * self.sample_level(&chain.levels[lo], filter, st)
            }
        }
    }

    /// The RGBA at `st` in one level with one filter.
    pub fn sample_level(&self, level: &Texture, filter: Filter, st: DVec2) -> DVec4 {
        let (w, h) = (level.width as i64, level.height as i64);
        let (u, v) = (st.x * w as f64, st.y * h as f64);
        let fetch = |i: i64, j: i64| {
            let t = level.texel(self.wrap_s.index(i, w) as u32, self.wrap_t.index(j, h) as u32);
            DVec4::from_array(t.map(f64::from))
        };
        match filter {
            Filter::Nearest => fetch(u.floor() as i64, v.floor() as i64),
            Filter::Linear => {
                let (u, v) = (u - 0.5, v - 0.5);
                let (i, j) = (u.floor(), v.floor());
                let (a, b) = (u - i, v - j);
                let (i, j) = (i as i64, j as i64);
                (1.0 - a) * (1.0 - b) * fetch(i, j)
                    + a * (1.0 - b) * fetch(i + 1, j)
                    + (1.0 - a) * b * fetch(i, j + 1)
                    + a * b * fetch(i + 1, j + 1)
            }
        }
    }
}
