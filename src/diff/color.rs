//! The colour distance of pixelmatch 8.0.0: OKLab with the HyAB metric, folded into
//! a yes/no threshold test.
//!
//! Every formula here follows pixelmatch 8.0.0, index.js (`colorDelta`,
//! `colorDeltaOpaque`, `colorDeltaTransparent`, `oklabHyabDelta`, `lightness`,
//! `linLUT`, `cbrtLUT`), in the same order of f64 operations, because a count that
//! must equal pixelmatch's is decided by pixels whose distance lies within a rounding
//! error of the threshold. Two of its building blocks are not IEEE-exact operations
//! and so differ between maths libraries:
//!
//! - `**` (the sRGB decoding curve): node's V8 gives a result one ulp away from a
//!   correctly rounded `powf` for 32 of the 256 byte values, so the 256 decoded values
//!   are kept here bit for bit as node 20 computes them ([`SRGB_TO_LINEAR_BITS`]);
//! - `Math.cbrt`: V8 uses fdlibm's cube root (FreeBSD msun `s_cbrt.c`), which differs
//!   from glibc's in the last bit for about 8% of inputs; [`cbrt`] is a port of that
//!   algorithm and agrees with node on every value it was checked against.
//!
//! The rest (`+ - * /`, `sqrt`) is correctly rounded everywhere and Rust evaluates it
//! left to right without fusing, as JavaScript does.

use std::sync::LazyLock;

/// sRGB byte value → linear light in [0, 1], bit for bit as pixelmatch 8.0.0 builds its
/// `LIN` table under node 20: `c <= 0.04045 ? c / 12.92 : ((c + 0.055) / 1.055) ** 2.4`
/// with `c = i / 255`.
#[rustfmt::skip]
pub(crate) const SRGB_TO_LINEAR_BITS: [u64; 256] = [
    0x0000000000000000, 0x3f33e45677c176f7, 0x3f43e45677c176f7, 0x3f4dd681b3a23272, 0x3f53e45677c176f7, 0x3f58dd6c15b1d4b4,
    0x3f5dd681b3a23272, 0x3f6167cba8c94818, 0x3f63e45677c176f7, 0x3f6660e146b9a5d5, 0x3f68dd6c15b1d4b4, 0x3f6b6a31b5259c99,
    0x3f6e1e31d70c99dd, 0x3f707c38bf8583a9, 0x3f71fcc2beed6421, 0x3f7390ffaf95e279, 0x3f753936cc7bc928, 0x3f76f5addb50c915,
    0x3f78c6a94031b562, 0x3f7aac6c0fb97350, 0x3f7ca7381f9f602b, 0x3f7eb74e160978d0, 0x3f806e76bbda92b8, 0x3f818c2a5a8a8044,
    0x3f82b4e09b3f0ae3, 0x3f83e8b7b3bde964, 0x3f8527cd60af8b86, 0x3f86723eea8d3709, 0x3f87c8292a3db6b4, 0x3f8929a88d67b521,
    0x3f8a96d91a8016bd, 0x3f8c0fd67499fab6, 0x3f8d94bbdefd740e, 0x3f8f25a44089883f, 0x3f9061551372c694, 0x3f9135f3e4c2cce2,
    0x3f9210bb8642b172, 0x3f92f1b8c1ae46bd, 0x3f93d8f839b79c0b, 0x3f94c6866b3e9fa4, 0x3f95ba6fae794314, 0x3f96b4c0380d2dee,
    0x3f97b5841a1bf3ac, 0x3f98bcc74542addb, 0x3f99ca95898dc8b4, 0x3f9adefa9761c020, 0x3f9bfa0200597bda, 0x3f9d1bb7381aec1f,
    0x3f9e442595227bca, 0x3f9f73585185e1b5, 0x3fa054ad45d76878, 0x3fa0f31ba386ff26, 0x3fa194fcb663747b, 0x3fa23a55e62a662a,
    0x3fa2e32c8e148d11, 0x3fa38f85fd21eacf, 0x3fa43f67766310fe, 0x3fa4f2d6313fa8d0, 0x3fa5a9d759ba5ed0, 0x3fa6647010b254ee,
    0x3fa722a56c2239ee, 0x3fa7e47c775d2428, 0x3fa8a9fa33494b08, 0x3fa973239698b9cc, 0x3faa3ffd8e001389, 0x3fab108cfc6b7fbc,
    0x3fabe4d6bb31d522, 0x3facbcdf9a4616f2, 0x3fad98ac60675833, 0x3fae7841cb4f16df, 0x3faf5ba48fde2048, 0x3fb0216cad240765,
    0x3fb096f2671eb815, 0x3fb10e65c38a5192, 0x3fb187c90bf8bce2, 0x3fb2031e85f5d6da, 0x3fb28068731a1952, 0x3fb2ffa9111cb94b,
    0x3fb380e299e53f92, 0x3fb40417439ca10f, 0x3fb4894940bddbfa, 0x3fb5107ac0261e59, 0x3fb599aded247aac, 0x3fb624e4ef892ed4,
    0x3fb6b221ebb4817e, 0x3fb7416702a539d0, 0x3fb7d2b65206b528, 0x3fb86611f43e9e6a, 0x3fb8fb7c007a4a70, 0x3fb992f68abbbc89,
    0x3fba2c83a3e6566c, 0x3fbac82559cb3644, 0x3fbb65ddb7354604, 0x3fbc05aec3f4fe5e, 0x3fbca79a84ebe030, 0x3fbd4ba2fc17a6a5,
    0x3fbdf1ca289d34b8, 0x3fbe9a1206d34003, 0x3fbf447c904cbb4e, 0x3fbff10bbbe302c2, 0x3fc04fe0bedfe5f1, 0x3fc0a84fe3b36d8f,
    0x3fc101d443dfc06f, 0x3fc15c6ed58eefdf, 0x3fc1b8208da5fef0, 0x3fc214ea5fc9514a, 0x3fc272cd3e610123, 0x3fc2d1ca1a9d1cfb,
    0x3fc331e1e479cdf5, 0x3fc393158ac3674e, 0x3fc3f565fb1a5fd5, 0x3fc458d421f735df, 0x3fc4bd60eaae3e72, 0x3fc5230d3f736034,
    0x3fc589da095dbaa1, 0x3fc5f1c8306b3a3c, 0x3fc65ad89b841a2b, 0x3fc6c50c307e53c0, 0x3fc73063d420fc80, 0x3fc79ce06a279303,
    0x3fc80a82d5453b5d, 0x3fc8794bf727eb40, 0x3fc8e93cb07b867a, 0x3fc95a55e0ecec0b, 0x3fc9cc98672cf47e, 0x3fca400520f3619c,
    0x3fcab49ceb01c003, 0x3fcb2a60a1263b0a, 0x3fcba1511e3e632c, 0x3fcc196f3c39e770, 0x3fcc92bbd41d41fe, 0x3fcd0d37be045851,
    0x3fcd88e3d1250f68, 0x3fce05c0e3d1d3e0, 0x3fce83cfcb7c16f0, 0x3fcf03115cb6bfd3, 0x3fcf83866b38924d, 0x3fd00297e4ef4553,
    0x3fd044072557177a, 0x3fd086115f6beb3a, 0x3fd0c8b6fb5c735e, 0x3fd10bf860ef039a, 0x3fd14fd5f782a5a6, 0x3fd1945026102997,
    0x3fd1d967532b31b1, 0x3fd21f1be50339e7, 0x3fd2656e41649ae3, 0x3fd2ac5ecdb988f8, 0x3fd2f3edef0b0ed8, 0x3fd33c1c0a020438,
    0x3fd384e982e800b1, 0x3fd3ce56bda84a81, 0x3fd418641dd0c1bc, 0x3fd463120692c7af, 0x3fd4ae60dac4229d, 0x3fd4fa50fcdfde15,
    0x3fd546e2cf0727a9, 0x3fd59416b3022858, 0x3fd5e1ed0a40daac, 0x3fd6306635dbdd7b, 0x3fd67f82969543a2, 0x3fd6cf428cd96079,
    0x3fd71fa678bf915d, 0x3fd770aeba0b042a, 0x3fd7c25bb02b7ac5, 0x3fd814adba3e0bd8, 0x3fd867a5370de0b0, 0x3fd8bb428514f067,
    0x3fd90f86027cb84e, 0x3fd964700d1ef1b1, 0x3fd9ba0102864520, 0x3fda10393feefafd, 0x3fda67192247a9be, 0x3fdabea10631e195,
    0x3fdb16d14802d5ca, 0x3fdb6faa43c403bc, 0x3fdbc92c5533d784, 0x3fdc2357d7c64e5d, 0x3fdc7e2d26a596de, 0x3fdcd9ac9cb2aef2,
    0x3fdd35d69485ffc5, 0x3fdd92ab686ff782, 0x3fddf02b7279a10d, 0x3fde4e570c6539c5, 0x3fdead2e8faec526, 0x3fdf0cb2558c9ea4,
    0x3fdf6ce2b6f00983, 0x3fdfcdc00c85bec2, 0x3fe017a5575b3cb2, 0x3fe048c17ad3c04b, 0x3fe07a349c9d9837, 0x3fe0abfee888c050,
    0x3fe0de208a4444c8, 0x3fe11099ad5e83eb, 0x3fe1436a7d456eee, 0x3fe176932546ca12, 0x3fe1aa13d0906bda, 0x3fe1ddecaa307b85,
    0x3fe2121ddd15aece, 0x3fe246a7940f86d1, 0x3fe27b89f9ce8c4b, 0x3fe2b0c538e48b07, 0x3fe2e6597bc4cca0, 0x3fe31c46ecc4528d,
    0x3fe3528db61a0f73, 0x3fe3892e01df1fcc, 0x3fe3c027fa0f01eb, 0x3fe3f77bc887cd3b, 0x3fe42f29970a68f8, 0x3fe467318f3ac22d,
    0x3fe49f93daa00113, 0x3fe4d850a2a4bde1, 0x3fe51168109734e6, 0x3fe54ada4da97a1b, 0x3fe584a782f1ac23, 0x3fe5becfd96a2698,
    0x3fe5f95379f1b3ec, 0x3fe634328d4bbe97, 0x3fe66f6d3c2081cf, 0x3fe6ab03aefd39aa, 0x3fe6e6f60e5452b1, 0x3fe72344827d98f6,
    0x3fe75fef33b6669b, 0x3fe79cf64a21d1e2, 0x3fe7da59edc8dab0, 0x3fe8181a469a9787, 0x3fe856377c6c6224, 0x3fe894b1b6fa0378,
    0x3fe8d3891de5df49, 0x3fe912bdd8b91f45, 0x3fe952500ee3dda5, 0x3fe9923fe7bd4f67, 0x3fe9d28d8a83edfc, 0x3fea13391e5da09f,
    0x3fea5442ca57e52e, 0x3fea95aab567f88f, 0x3fead771066afec2, 0x3feb1995e4262a69, 0x3feb5c197546e3f8, 0x3feb9efbe062f086,
    0x3febe23d4bf8981c, 0x3fec25ddde6ecbbb, 0x3fec69ddbe154af1, 0x3fecae3d1124c90b, 0x3fecf2fbfdbf11f1, 0x3fed381aa9ef2e82,
    0x3fed7d993ba988d4, 0x3fedc377d8cc0fd5, 0x3fee09b6a71e5aa6, 0x3fee5055cc51cbb4, 0x3fee97556e01b351, 0x3feedeb5b1b37216,
    0x3fef2676bcd69ade, 0x3fef6e98b4c51466, 0x3fefb71bbec33ab2, 0x3ff0000000000000,
];

/// Samples of the cube root over [0, 1] (pixelmatch's `CBRT_N`).
const CBRT_STEPS: usize = 4096;
/// Below this many steps the cube root curves too hard to interpolate, and is computed
/// exactly (pixelmatch's `CBRT_EXACT`).
const CBRT_EXACT: i32 = 8;

/// Toe of Ottosson's corrected OKLab lightness Lr.
const TOE_K1: f64 = 0.206;
const TOE_K2: f64 = 0.03;
const TOE_K3: f64 = (1.0 + TOE_K1) / (1.0 + TOE_K2);

/// The lookup tables, built once: sRGB → linear (with a 257th entry equal to the 256th,
/// so interpolation at 255 needs no branch) and the sampled cube root.
pub(crate) struct Tables {
    lin: [f64; 257],
    cbrt: Vec<f64>,
}

pub(crate) static TABLES: LazyLock<Tables> = LazyLock::new(|| {
    let mut lin = [0.0; 257];
    for (l, bits) in lin.iter_mut().zip(SRGB_TO_LINEAR_BITS) {
        *l = f64::from_bits(bits);
    }
    lin[256] = lin[255];
    let cbrt = (0..=CBRT_STEPS + 1).map(|i| cbrt(i as f64 / CBRT_STEPS as f64)).collect();
    Tables { lin, cbrt }
});

/// log2 of the number of remembered colours and of remembered pixel pairs.
const COLOUR_BITS: u32 = 12;
const PAIR_BITS: u32 = 14;
/// The low 56 bits of a pair key: all but the first pixel's alpha, which is always
/// 255 in a remembered pair and so holds the answer instead.
const PAIR_KEY: u64 = (1 << 56) - 1;

/// Answers already computed, in direct-mapped tables (pixelmatch 8.0.0 keeps one of
/// 4096 colours, `OKLAB_CACHE_*`). Two renders of one scene have few distinct colours
/// and fewer distinct pairs among the pixels that differ: 4027 colours and 11387
/// pairs over 449143 differing pixels in a 1024×1024 pair of the default scene. So
/// almost every opaque pixel becomes one lookup of its pair, and most of the rest a
/// lookup of its two colours. Memoizing changes no result: the same inputs give the
/// same f64s. Each thread has its own.
pub(crate) struct Memo {
    /// The threshold the remembered answers are for.
    threshold: f64,
    /// Whether to use the tables: where pairs rarely repeat (noise), looking them up
    /// costs more than it saves, and the caller switches them off for a while.
    pub(crate) enabled: bool,
    /// Opaque pairs not found, for the caller to count hits by.
    pub(crate) misses: u32,
    /// (RGB as 0x00RRGGBB + 1, so that 0 means empty; the colour).
    colours: Vec<(u32, Lms)>,
    /// Opaque pairs: the two pixels as little-endian u32s, first << 32 | second, with
    /// the first's alpha byte (bits 56..64) replaced by the answer: 0 within the
    /// threshold, 1 lighter, 2 darker. Empty is 0, which no key's low 56 bits are (the
    /// second pixel's alpha, bits 24..32, is 255).
    pairs: Vec<u64>,
}

impl Memo {
    /// An empty memo for comparisons at `threshold`.
    pub(crate) fn new(threshold: f64) -> Self {
        Self {
            threshold,
            enabled: true,
            misses: 0,
            colours: vec![(0, Lms::default()); 1 << COLOUR_BITS],
            pairs: vec![0; 1 << PAIR_BITS],
        }
    }
}

/// Whether a pixel that differs is lighter or darker in the second image; pixelmatch
/// draws the two with `diffColor` and `diffColorAlt`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Change {
    /// The second image's pixel is at least as light (`diffColor`).
    Lighter,
    /// The second image's pixel is darker (`diffColorAlt`).
    Darker,
}

/// A colour in the form the distance needs: the cube-rooted LMS values and the
/// toe-corrected lightness Lr.
#[derive(Clone, Copy, Debug, Default)]
struct Lms {
    l: f64,
    m: f64,
    s: f64,
    lr: f64,
}

impl Tables {
    /// sRGB → linear for a fractional channel value in [0, 255], interpolating the
    /// table (pixelmatch 8.0.0, index.js, `linLUT`).
    #[inline]
    fn lin_lut(&self, x: f64) -> f64 {
        let i = x as usize;
        self.lin[i] + (self.lin[i + 1] - self.lin[i]) * (x - i as f64)
    }

    /// Cube root over [0, 1] by interpolation, exact near zero (pixelmatch 8.0.0,
    /// index.js, `cbrtLUT`).
    #[inline]
    fn cbrt_lut(&self, x: f64) -> f64 {
        let t = x * CBRT_STEPS as f64;
        // `t | 0` in JavaScript: truncation toward zero (t is in [0, 4097)).
        let i = t as i32;
        if i < CBRT_EXACT {
            return cbrt(x);
        }
        let i = i as usize;
        self.cbrt[i] + (self.cbrt[i + 1] - self.cbrt[i]) * (t - i as f64)
    }

    /// Linear RGB → cube-rooted LMS and Lr. The products and sums are in
    /// pixelmatch's order: its opaque path adds the precomputed products
    /// `L_R[r] + L_G[g] + L_B[b]`, which are the same f64 values as these.
    #[inline]
    fn lms(&self, r: f64, g: f64, b: f64) -> Lms {
        let l = self.cbrt_lut(0.4122214708 * r + 0.5363325363 * g + 0.0514459929 * b);
        let m = self.cbrt_lut(0.2119034982 * r + 0.6806995451 * g + 0.1073969566 * b);
        let s = self.cbrt_lut(0.0883024619 * r + 0.2817188376 * g + 0.6299787005 * b);
        Lms { l, m, s, lr: lightness(l, m, s) }
    }

    /// An opaque sRGB colour (alpha 255), through the memo.
    #[inline]
    fn lms_opaque(&self, memo: &mut Memo, [r, g, b]: [u8; 3]) -> Lms {
        let rgb = u32::from_be_bytes([0, r, g, b]);
        let slot = &mut memo.colours[(rgb.wrapping_mul(0x9e37_79b1) >> (32 - COLOUR_BITS)) as usize];
        if slot.0 != rgb + 1 {
            *slot = (rgb + 1, self.lms(self.lin[r as usize], self.lin[g as usize], self.lin[b as usize]));
        }
        slot.1
    }

    /// Whether two different pixels are further apart than the memo's threshold
    /// (pixelmatch 8.0.0, index.js, `colorDelta`), and if so which way the lightness
    /// went.
    /// `index` is the pixel's index in the image (y × width + x), which picks its
    /// checkerboard colour.
    #[inline]
    pub(crate) fn delta(
        &self,
        memo: &mut Memo,
        p: [u8; 4],
        q: [u8; 4],
        index: usize,
        checkerboard: bool,
    ) -> Option<Change> {
        let threshold = memo.threshold;
        if p[3] != 255 || q[3] != 255 {
            let bg = background(index, checkerboard);
            let (c1, c2) = (self.lms_blended(p, bg), self.lms_blended(q, bg));
            return hyab_exceeds(c1.lr - c2.lr, c1.l - c2.l, c1.m - c2.m, c1.s - c2.s, threshold);
        }
        if !memo.enabled {
            let c1 = self.lms(self.lin[p[0] as usize], self.lin[p[1] as usize], self.lin[p[2] as usize]);
            let c2 = self.lms(self.lin[q[0] as usize], self.lin[q[1] as usize], self.lin[q[2] as usize]);
            return hyab_exceeds(c1.lr - c2.lr, c1.l - c2.l, c1.m - c2.m, c1.s - c2.s, threshold);
        }
        let key = (u64::from(u32::from_le_bytes(p)) << 32 | u64::from(u32::from_le_bytes(q))) & PAIR_KEY;
        let slot = (key.wrapping_mul(0x9e37_79b9_7f4a_7c15) >> (64 - PAIR_BITS)) as usize;
        let stored = memo.pairs[slot];
        if stored & PAIR_KEY == key {
            return match stored >> 56 {
                0 => None,
                1 => Some(Change::Lighter),
                _ => Some(Change::Darker),
            };
        }
        memo.misses += 1;
        let c1 = self.lms_opaque(memo, [p[0], p[1], p[2]]);
        let c2 = self.lms_opaque(memo, [q[0], q[1], q[2]]);
        let answer = hyab_exceeds(c1.lr - c2.lr, c1.l - c2.l, c1.m - c2.m, c1.s - c2.s, threshold);
        let code = match answer {
            None => 0,
            Some(Change::Lighter) => 1,
            Some(Change::Darker) => 2,
        };
        memo.pairs[slot] = key | code << 56;
        answer
    }

    /// A semi-transparent pixel composited over `bg`; the blended channels are
    /// fractional, so the sRGB table is interpolated (`colorDeltaTransparent`).
    #[inline]
    fn lms_blended(&self, [r, g, b, a]: [u8; 4], bg: [f64; 3]) -> Lms {
        let a = a as f64;
        let blend = |c: u8, bg: f64| (c as f64 * a + bg * (255.0 - a)) / 255.0;
        self.lms(self.lin_lut(blend(r, bg[0])), self.lin_lut(blend(g, bg[1])), self.lin_lut(blend(b, bg[2])))
    }
}

/// What a semi-transparent pixel is blended against: plain white, or one of 8 colours
/// whose channels are each 48 or 207, chosen by the top 3 bits of a Fibonacci hash of
/// the pixel's index (pixelmatch 8.0.0, index.js, `colorDeltaTransparent`). The
/// pseudo-random pattern means two colours that differ only in alpha cannot look
/// alike over more than 1/8 of the pixels.
pub(crate) fn background(index: usize, checkerboard: bool) -> [f64; 3] {
    if !checkerboard {
        return [255.0; 3];
    }
    // `Math.imul(k >> 2, 0x9e3779b1)` with k = 4 × index: both operands are taken as
    // 32-bit integers and the product wraps.
    let k = (index as u32).wrapping_mul(4) as i32 >> 2;
    let h = (k as u32).wrapping_mul(0x9e37_79b1);
    let channel = |bit: u32| 48.0 + 159.0 * ((h >> bit) & 1) as f64;
    [channel(31), channel(30), channel(29)]
}

/// Toe-corrected OKLab lightness Lr from cube-rooted LMS values (pixelmatch 8.0.0,
/// index.js, `lightness`; Ottosson's Lr).
#[inline]
fn lightness(l: f64, m: f64, s: f64) -> f64 {
    let big_l = 0.2104542553 * l + 0.7936177850 * m - 0.0040720468 * s;
    let x = TOE_K3 * big_l - TOE_K1;
    0.5 * (x + (x * x + 4.0 * TOE_K2 * TOE_K3 * big_l).sqrt())
}

/// The HyAB distance |ΔLr| + √(Δa² + Δb²) compared with `threshold` without the square
/// root: it stays within iff |ΔLr| ≤ threshold and Δa² + Δb² ≤ (threshold − |ΔLr|)²
/// (pixelmatch 8.0.0, index.js, `oklabHyabDelta`). Δa and Δb come from the LMS
/// differences through OKLab's second matrix.
#[inline]
fn hyab_exceeds(d_lr: f64, dl: f64, dm: f64, ds: f64, threshold: f64) -> Option<Change> {
    let rest = threshold - d_lr.abs();
    if rest >= 0.0 {
        let da = 1.9779984951 * dl - 2.4285922050 * dm + 0.4505937099 * ds;
        let db = 0.0259040371 * dl + 0.7827717662 * dm - 0.8086757660 * ds;
        if da * da + db * db <= rest * rest {
            return None;
        }
    }
    // Lr1 > Lr2: the second image is darker there.
    Some(if d_lr > 0.0 { Change::Darker } else { Change::Lighter })
}

/// The cube root as node computes `Math.cbrt`: V8 uses fdlibm's algorithm (FreeBSD
/// msun `s_cbrt.c`): a 5-bit estimate from the exponent, a polynomial to 23 bits,
/// rounding to 23 bits, then one Newton step. Ported so that the table and the exact
/// branch of the cube root agree with node to the last bit, which glibc's `cbrt`
/// (behind `f64::cbrt`) does not.
#[allow(clippy::excessive_precision)]
pub(crate) fn cbrt(x: f64) -> f64 {
    // B1 = (1023 − 1023/3 − 0.03306235651) × 2^20, B2 the same less 54/3 (subnormals).
    const B1: u32 = 715_094_163;
    const B2: u32 = 696_219_795;
    // |1/cbrt(x) − p(x)| < 2^−23.5; the digits as fdlibm prints them.
    const P0: f64 = 1.87595182427177009643;
    const P1: f64 = -1.88497979543377169875;
    const P2: f64 = 1.621429720105354466140;
    const P3: f64 = -0.758397934778766047437;
    const P4: f64 = 0.145996192886612446982;

    let bits = x.to_bits();
    let sign = (bits >> 32) as u32 & 0x8000_0000;
    let high = (bits >> 32) as u32 & 0x7fff_ffff;
    let low = bits as u32;
    if high >= 0x7ff0_0000 {
        return x + x; // NaN, ±∞
    }
    let high_word = |h: u32| f64::from_bits((h as u64) << 32);
    // Rough cube root to 5 bits: divide the exponent by 3.
    let mut t = if high < 0x0010_0000 {
        if high | low == 0 {
            return x; // ±0
        }
        // Subnormal: scale by 2^54 first.
        let scaled = high_word(0x4350_0000) * x;
        high_word(sign | (((scaled.to_bits() >> 32) as u32 & 0x7fff_ffff) / 3 + B2))
    } else {
        high_word(sign | (high / 3 + B1))
    };
    // To 23 bits: cbrt(x) = t × cbrt(x / t³) ≈ t × P(t³ / x).
    let r = (t * t) * (t / x);
    t *= (P0 + r * (P1 + r * P2)) + ((r * r) * r) * (P3 + r * P4);
    // Round t away from zero to 23 bits, so that t × t below is exact.
    t = f64::from_bits(t.to_bits().wrapping_add(0x8000_0000) & 0xffff_ffff_c000_0000);
    // One Newton step to 53 bits.
    let s = t * t;
    let r = x / s;
    let w = t + t;
    let r = (r - t) / (w + r);
    t + t * r
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cbrt_matches_node_where_glibc_does_not() {
        // (x, Math.cbrt(x)) as node 20 computes them; f64::cbrt (glibc) is one ulp off
        // on the first three. The last two are subnormal.
        for (x, node) in [
            (0x3f3022455a7f6bbe_u64, 0x3fb00b645528bfb0_u64),
            (0x3f4896360a6d407a, 0x3fb74335b4b2af74),
            (0x3f4869033394b342, 0x3fb734ebb8b9430f),
            (0x0000000000000001, 0x2990000000000000),
            (0x000012688b70e62b, 0x2a7a9d1b0b5d7427),
        ] {
            let x = f64::from_bits(x);
            assert_eq!(cbrt(x).to_bits(), node, "cbrt({x:e})");
        }
        assert_eq!(cbrt(0.0), 0.0);
        assert_eq!(cbrt(1.0), 1.0);
        assert_eq!(cbrt(0.125), 0.5);
        assert_eq!(cbrt(-27.0), -3.0);
    }

    #[test]
    fn srgb_table_is_the_srgb_curve_to_within_one_ulp() {
        let mut off_by_one_ulp = 0;
        for (i, bits) in SRGB_TO_LINEAR_BITS.into_iter().enumerate() {
            let c = i as f64 / 255.0;
            let exact = if c <= 0.04045 { c / 12.92 } else { ((c + 0.055) / 1.055).powf(2.4) };
            let ulps = (bits as i64 - exact.to_bits() as i64).abs();
            assert!(ulps <= 1, "entry {i}: {} ulps from the sRGB curve", ulps);
            off_by_one_ulp += ulps;
        }
        assert_eq!(SRGB_TO_LINEAR_BITS[255], 1.0_f64.to_bits());
        // Node's `**` and a correctly rounded pow disagree on this many entries.
        assert_eq!(off_by_one_ulp, 32);
    }

    #[test]
    fn black_and_white_are_one_apart() {
        // The threshold scale: black vs white is 1 (Lr goes 0 → 1), except that the
        // 10-digit OKLab coefficients leave white at Lr = 0.9999999924 with a chroma of
        // 3.7e-8, so the distance is 1.00000003: beyond even threshold 1, as in
        // pixelmatch (which counts 1 mismatch there too).
        let t = &*TABLES;
        let delta = |p, q, threshold| t.delta(&mut Memo::new(threshold), p, q, 0, true);
        let black = [0, 0, 0, 255];
        let white = [255, 255, 255, 255];
        assert_eq!(delta(black, white, 0.99), Some(Change::Lighter));
        assert_eq!(delta(white, black, 0.99), Some(Change::Darker));
        assert_eq!(delta(black, white, 1.0), Some(Change::Lighter));
        // Mid grey (Lr ≈ 0.54) is within 0.6 of both.
        let grey = [119, 119, 119, 255];
        assert_eq!(delta(black, grey, 0.6), None);
        assert_eq!(delta(white, grey, 0.6), None);
        assert_eq!(delta(black, grey, 0.4), Some(Change::Lighter));
    }

    #[test]
    fn remembered_answers_are_the_computed_ones() {
        // The same pairs twice through one memo (the second time from it), then
        // each through a fresh one.
        let t = &*TABLES;
        let mut rng = fastrand::Rng::with_seed(3);
        let pairs: Vec<([u8; 4], [u8; 4])> = (0..2000)
            .map(|_| {
                let p = [rng.u8(..), rng.u8(..), rng.u8(..), 255];
                let q = p.map(|c| c.saturating_add(rng.u8(..40)).saturating_sub(rng.u8(..40)));
                (p, [q[0], q[1], q[2], 255])
            })
            .collect();
        let mut memo = Memo::new(0.03);
        let first: Vec<_> = pairs.iter().map(|&(p, q)| t.delta(&mut memo, p, q, 0, true)).collect();
        let again: Vec<_> = pairs.iter().map(|&(p, q)| t.delta(&mut memo, p, q, 0, true)).collect();
        let fresh: Vec<_> = pairs.iter().map(|&(p, q)| t.delta(&mut Memo::new(0.03), p, q, 0, true)).collect();
        assert_eq!(first, fresh);
        assert_eq!(again, fresh);
        let mismatched = fresh.iter().filter(|d| d.is_some()).count();
        assert!(mismatched > 100 && mismatched < 1900, "{mismatched}: the pairs straddle the threshold");
    }

    #[test]
    fn checkerboard_colours_are_48_or_207_per_channel() {
        let mut seen = std::collections::HashSet::new();
        for i in 0..64 {
            let bg = background(i, true);
            assert!(bg.iter().all(|&c| c == 48.0 || c == 207.0), "{bg:?}");
            seen.insert(bg.map(|c| c as u8));
        }
        assert_eq!(seen.len(), 8, "all 8 colours appear within 64 pixels");
        // Pixel 0 hashes to 0: the darkest colour.
        assert_eq!(background(0, true), [48.0; 3]);
        assert_eq!(background(5, false), [255.0; 3]);
    }
}
