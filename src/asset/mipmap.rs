//! Mipmap chains, generated exactly, so that the GPU can upload the very texels the
//! CPU reference samples.
//!
//! Level sizes are Vulkan's: level `l + 1` is `max(1, ⌊w/2⌋) × max(1, ⌊h/2⌋)` of
//! level `l`, down to 1×1 (`⌊log₂ max(w, h)⌋ + 1` levels). Each level is made from
//! the one above by an exact box filter, separable: texel `i` of a row of `m` made
//! from a row of `n` covers `[i·n/m, (i+1)·n/m)` of it, and averages the texels it
//! covers weighted by how much of each it covers (for even `n` the plain mean of two;
//! for odd `n` three texels, the outer two weighted by the fraction inside). Rows are
//! filtered first, then columns, in f64, and the result is rounded to f32 once per
//! level. Every channel is filtered alike (the encoded normal map, as a GPU's blit
//! would; no renormalization). The GPU gets these exact values by uploading every
//! level as `R32G32B32A32_SFLOAT`.

use super::texture::Texture;

/// A texture's levels, level 0 the full-size image.
#[derive(Clone, Debug, PartialEq)]
pub struct MipChain {
    /// Level 0 the full size, each next level half as large (rounded down, at least 1).
    pub levels: Vec<Texture>,
}

impl MipChain {
    /// Just the base level (mipmaps off).
    pub fn single(base: Texture) -> MipChain {
        MipChain { levels: vec![base] }
    }

    /// The full chain down to 1×1 (see the module notes).
    pub fn generate(base: Texture) -> MipChain {
        let mut levels = vec![base];
        loop {
            let last = levels.last().expect("at least the base");
            if last.width == 1 && last.height == 1 {
                break;
            }
            let next = downsample(last);
            levels.push(next);
        }
        MipChain { levels }
    }

    /// The base level.
    pub fn base(&self) -> &Texture {
        &self.levels[0]
    }
}

/// For each texel of a row of `m` made from a row of `n`: the texels it covers and
/// their weights (summing to 1).
fn taps(n: u32, m: u32) -> Vec<Vec<(u32, f64)>> {
    let (n, m) = (n as u64, m as u64);
    (0..m)
        .map(|i| {
            // In units of 1/m source texels: [i·n, (i+1)·n).
            let (lo, hi) = (i * n, (i + 1) * n);
            (lo / m..hi.div_ceil(m))
                .map(|k| {
                    let overlap = hi.min((k + 1) * m) - lo.max(k * m);
                    (k as u32, overlap as f64 / n as f64)
                })
                .collect()
        })
        .collect()
}

fn downsample(src: &Texture) -> Texture {
    let (w, h) = ((src.width / 2).max(1), (src.height / 2).max(1));
    let (across, down) = (taps(src.width, w), taps(src.height, h));
    // Rows first: src.height rows of w texels, in f64.
    let mut rows = vec![[0.0f64; 4]; (w * src.height) as usize];
    for y in 0..src.height {
        for (x, taps) in across.iter().enumerate() {
            let out = &mut rows[(y * w) as usize + x];
            for &(k, weight) in taps {
                let t = src.texel(k, y);
                for c in 0..4 {
                    out[c] += weight * t[c] as f64;
                }
            }
        }
    }
    Texture::from_fn(w, h, |x, y| {
        let mut sum = [0.0f64; 4];
        for &(k, weight) in &down[y as usize] {
            let t = rows[(k * w + x) as usize];
            for c in 0..4 {
                sum[c] += weight * t[c];
            }
        }
        sum.map(|v| v as f32)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_box_filter_covers_odd_rows_by_fractions() {
        assert_eq!(taps(4, 2), [vec![(0, 0.5), (1, 0.5)], vec![(2, 0.5), (3, 0.5)]]);
        // 5 → 2: each covers 2.5 texels: 1, 1, ½ and ½, 1, 1 (divided by 2.5).
        assert_eq!(taps(5, 2), [vec![(0, 0.4), (1, 0.4), (2, 0.2)], vec![(2, 0.2), (3, 0.4), (4, 0.4)]]);
        assert_eq!(taps(1, 1), [vec![(0, 1.0)]]);
        // 3 → 1: the mean of three.
        let third = 1.0 / 3.0;
        assert_eq!(taps(3, 1), [vec![(0, third), (1, third), (2, third)]]);
    }

    #[test]
    fn a_5_by_2_image_makes_a_2_by_1_then_1_by_1_level_of_known_means() {
        let base = Texture::from_fn(5, 2, |x, y| [(x + 10 * y) as f32, 1.0, 0.0, 1.0]);
        let chain = MipChain::generate(base);
        let sizes: Vec<_> = chain.levels.iter().map(|l| (l.width, l.height)).collect();
        assert_eq!(sizes, [(5, 2), (2, 1), (1, 1)]);
        // Level 1, texel 0: rows 0 and 1 averaged (mean y-term 5), x: 0.4·0 + 0.4·1 + 0.2·2 = 0.8.
        assert_eq!(chain.levels[1].texel(0, 0), [5.8, 1.0, 0.0, 1.0]);
        // Texel 1: 0.2·2 + 0.4·3 + 0.4·4 = 3.2, + 5.
        assert_eq!(chain.levels[1].texel(1, 0), [8.2, 1.0, 0.0, 1.0]);
        // Level 2: 2 → 1, the mean: (5.8 + 8.2)/2 = 7 = the mean of the whole base.
        assert_eq!(chain.levels[2].texel(0, 0), [7.0, 1.0, 0.0, 1.0]);
    }
}
