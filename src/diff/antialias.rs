//! Anti-aliasing detection: pixelmatch 8.0.0's `antialiased` and `hasManySiblings`
//! (index.js), after V. Vysniauskas, "Anti-aliased Pixel and Intensity Slope
//! Detector" (2009).
//!
//! A pixel counts as anti-aliasing when, among its 8 neighbours, at most two equal it
//! (fewer than two where it sits on the image border), it has both a darker and a
//! brighter neighbour, and the darkest or the brightest of those lies inside a flat
//! region (3 or more equal neighbours) in *both* images: the pixel is then a step on
//! a ramp between two flat areas, which is what an anti-aliased edge looks like.
//!
//! The last condition is also the cheapest filter: unless some neighbour of a pixel
//! is flat in both images, neither image can call it anti-aliased. Where many pixels
//! need the test (noise, or a shifted texture), [`FlatMap`] marks the flat pixels of
//! a band of rows once, and pixels with no flat neighbour skip the test.
//!
//! Brightness here is gamma-space Rec.601 luma of the colour over plain white, not
//! the OKLab distance of [`super::color`]: pixelmatch keeps it because the test only
//! needs a monotonic scalar to find the ramp's direction.

/// An RGBA8 image as pixelmatch sees it: `width × height` pixels, 4 bytes each.
#[derive(Clone, Copy)]
pub(crate) struct View<'a> {
    pub px: &'a [u8],
    pub width: usize,
    pub height: usize,
}

impl View<'_> {
    #[inline]
    pub fn rgba(&self, i: usize) -> [u8; 4] {
        let p = &self.px[4 * i..4 * i + 4];
        [p[0], p[1], p[2], p[3]]
    }

    /// The pixel as one 32-bit word, for exact equality (pixelmatch's `a32`/`b32`).
    #[inline]
    pub fn word(&self, i: usize) -> u32 {
        u32::from_ne_bytes(self.rgba(i))
    }

    /// The pixels x − 1 ..= x + 1 of rows y − 1, y and y + 1, for (x, y) not on the border.
    #[inline]
    fn rows_around(&self, x: usize, y: usize) -> [&[u8; 12]; 3] {
        let row = |y: usize| {
            let start = 4 * (y * self.width + x - 1);
            <&[u8; 12]>::try_from(&self.px[start..start + 12]).expect("12 bytes")
        };
        [row(y - 1), row(y), row(y + 1)]
    }

    /// The bounds of the 3×3 neighbourhood of (x, y), clipped to the image, and
    /// whether (x, y) lies on the border (then one side of it is missing).
    #[inline]
    fn neighbourhood(&self, x: usize, y: usize) -> (usize, usize, usize, usize, bool) {
        let x0 = x.saturating_sub(1);
        let y0 = y.saturating_sub(1);
        let x2 = (x + 1).min(self.width - 1);
        let y2 = (y + 1).min(self.height - 1);
        let border = x == x0 || x == x2 || y == y0 || y == y2;
        (x0, y0, x2, y2, border)
    }
}

/// The 8 neighbours as (dx, dy), column by column (x outer, y inner), the order in
/// which pixelmatch visits them: of several equally dark (or bright) neighbours, the
/// first in this order is the one kept.
const AROUND: [(isize, isize); 8] = [(-1, -1), (-1, 0), (-1, 1), (0, -1), (0, 1), (1, -1), (1, 0), (1, 1)];

/// Whether pixel (x, y) of `img` (which is `a` or `b`) is likely anti-aliasing
/// (pixelmatch 8.0.0, index.js, `antialiased`).
pub(crate) fn antialiased(img: &View, x: usize, y: usize, a: &View, b: &View) -> bool {
    let (x0, y0, x2, y2, border) = img.neighbourhood(x, y);
    let centre = img.rgba(y * img.width + x);
    let (mut equal, mut min, mut max) = (u32::from(border), 0.0, 0.0);
    let (mut darkest, mut brightest) = ((0, 0), (0, 0));
    // pixelmatch tests `delta === 0`, then `delta < min`, then `delta > max`; as
    // min ≤ 0 ≤ max throughout, the three are exclusive and need no `else`. It also
    // returns false as soon as a third equal sibling appears, which is the same as
    // testing the count at the end.
    let mut visit = |(nx, ny): (usize, usize), neighbour: [u8; 4]| {
        let delta = brightness_delta(centre, neighbour);
        equal += u32::from(delta == 0.0);
        if delta < min {
            min = delta;
            darkest = (nx, ny);
        }
        if delta > max {
            max = delta;
            brightest = (nx, ny);
        }
    };
    if border {
        // The missing side counts as one equal sibling (`equal` starts at 1).
        for nx in x0..=x2 {
            for ny in y0..=y2 {
                if nx != x || ny != y {
                    visit((nx, ny), img.rgba(ny * img.width + nx));
                }
            }
        }
    } else {
        // The same visit, unrolled over the three rows around (x, y): the 8 deltas
        // first, then the first minimum and the first maximum by a tree, which keeps
        // pixelmatch's choice (the earliest of equals) with a shorter dependency chain.
        let rows = img.rows_around(x, y);
        let deltas = AROUND.map(|(dx, dy)| {
            let k = (dx + 1) as usize;
            let p = &rows[(dy + 1) as usize][4 * k..4 * k + 4];
            brightness_delta(centre, [p[0], p[1], p[2], p[3]])
        });
        equal += deltas.iter().map(|&d| u32::from(d == 0.0)).sum::<u32>();
        let lowest = first_best(&deltas, |a, b| a < b);
        let highest = first_best(&deltas, |a, b| a > b);
        let at = |k: usize| (x.wrapping_add_signed(AROUND[k].0), y.wrapping_add_signed(AROUND[k].1));
        if deltas[lowest] < 0.0 {
            (min, darkest) = (deltas[lowest], at(lowest));
        }
        if deltas[highest] > 0.0 {
            (max, brightest) = (deltas[highest], at(highest));
        }
    }
    // More than 2 equal siblings: definitely not anti-aliasing. Not both a darker and
    // a brighter neighbour: no ramp.
    if equal > 2 || min == 0.0 || max == 0.0 {
        return false;
    }
    let flat = |(x, y)| has_many_siblings(a, x, y) && has_many_siblings(b, x, y);
    flat(darkest) || flat(brightest)
}

/// The index of the first of the 8 values that no later one beats (`better(a, b)`: a
/// beats b), by a tournament in which the left side wins ties.
#[inline]
fn first_best(v: &[f64; 8], better: impl Fn(f64, f64) -> bool) -> usize {
    let pick = |i: usize, j: usize| if better(v[j], v[i]) { j } else { i };
    let (a, b, c, d) = (pick(0, 1), pick(2, 3), pick(4, 5), pick(6, 7));
    pick(pick(a, b), pick(c, d))
}

/// Whether pixel (x, y) has 3 or more neighbours of exactly its colour, counting the
/// missing side of a border pixel as one (pixelmatch 8.0.0, index.js,
/// `hasManySiblings`).
fn has_many_siblings(img: &View, x: usize, y: usize) -> bool {
    let (x0, y0, x2, y2, border) = img.neighbourhood(x, y);
    let centre = img.word(y * img.width + x);
    if !border {
        let rows = img.rows_around(x, y);
        let equal = AROUND
            .iter()
            .filter(|&&(dx, dy)| {
                let k = (dx + 1) as usize;
                let row = rows[(dy + 1) as usize];
                u32::from_ne_bytes([row[4 * k], row[4 * k + 1], row[4 * k + 2], row[4 * k + 3]]) == centre
            })
            .count();
        return equal > 2;
    }
    let mut equal = 1;
    for ny in y0..=y2 {
        for nx in x0..=x2 {
            if (nx != x || ny != y) && img.word(ny * img.width + nx) == centre {
                equal += 1;
            }
        }
    }
    equal > 2
}

/// The pixels of some rows that are flat in both images (`hasManySiblings` in `a`
/// and in `b`), the only ones that can make a neighbour anti-aliased.
pub(crate) struct FlatMap {
    /// The first row held, and one flag per pixel from there on.
    first_row: usize,
    width: usize,
    flat: Vec<bool>,
}

impl FlatMap {
    /// For `rows` (a range of image rows), from images `a` and `b` of the same size.
    pub(crate) fn new(a: &View, b: &View, rows: std::ops::Range<usize>) -> Self {
        let width = a.width;
        let mut flat = vec![false; rows.len() * width];
        for (y, out) in rows.clone().zip(flat.chunks_mut(width.max(1))) {
            flat_row(a, y, out, false);
            flat_row(b, y, out, true);
        }
        FlatMap { first_row: rows.start, width, flat }
    }

    /// Whether any neighbour of (x, y) is flat in both images; (x, y) must lie in the
    /// rows held, and so must its neighbours inside the image.
    pub(crate) fn any_around(&self, x: usize, y: usize) -> bool {
        let (x0, x2) = (x.saturating_sub(1), (x + 1).min(self.width - 1));
        let rows = self.flat.len() / self.width;
        let (y0, y2) = ((y - self.first_row).saturating_sub(1), (y - self.first_row + 1).min(rows - 1));
        // The centre itself is included: it does not matter whether it is flat, but
        // a flat centre with no flat neighbour only costs a test that fails.
        (y0..=y2).any(|r| self.flat[r * self.width + x0..=r * self.width + x2].iter().any(|&f| f))
    }
}

/// `out[x]` = has_many_siblings(img, x, y), or with `and`, `out[x] && …`; the interior
/// in a loop the compiler can vectorize.
fn flat_row(img: &View, y: usize, out: &mut [bool], and: bool) {
    let (w, h) = (img.width, img.height);
    let set = |out: &mut bool, v: bool| *out = if and { *out && v } else { v };
    if y == 0 || y + 1 >= h || w < 3 {
        for (x, o) in out.iter_mut().enumerate() {
            set(o, has_many_siblings(img, x, y));
        }
        return;
    }
    let words = |y: usize| -> Vec<u32> {
        img.px[4 * y * w..4 * (y + 1) * w].as_chunks::<4>().0.iter().map(|&p| u32::from_ne_bytes(p)).collect()
    };
    let (up, row, down) = (words(y - 1), words(y), words(y + 1));
    for x in 1..w - 1 {
        let c = row[x];
        let equal = [up[x - 1], up[x], up[x + 1], row[x - 1], row[x + 1], down[x - 1], down[x], down[x + 1]]
            .iter()
            .map(|&n| u8::from(n == c))
            .sum::<u8>();
        set(&mut out[x], equal > 2);
    }
    set(&mut out[0], has_many_siblings(img, 0, y));
    set(&mut out[w - 1], has_many_siblings(img, w - 1, y));
}

/// Signed brightness difference, centre minus neighbour, as Rec.601 luma in gamma
/// space (pixelmatch 8.0.0, index.js, `brightnessDelta`). Semi-transparent pixels are
/// composited over white; where that cancels out but alpha differs, half the alpha
/// difference gives the direction, so only pixels equal in both premultiplied luma and
/// alpha count as equal. (pixelmatch returns 0 early for equal pixels; both formulas
/// give exactly 0 there anyway.)
#[inline]
fn brightness_delta([r1, g1, b1, a1]: [u8; 4], [r2, g2, b2, a2]: [u8; 4]) -> f64 {
    const R: f64 = 0.29889531;
    const G: f64 = 0.58662247;
    const B: f64 = 0.11448223;
    if a1 == 255 && a2 == 255 {
        let d = |c1: u8, c2: u8| (c1 as i32 - c2 as i32) as f64;
        return d(r1, r2) * R + d(g1, g2) * G + d(b1, b2) * B;
    }
    let (a1, a2) = (a1 as f64, a2 as f64);
    let da = a1 - a2;
    let d = |c1: u8, c2: u8| (c1 as f64 * a1 - c2 as f64 * a2 - 255.0 * da) / 255.0;
    let luma = d(r1, r2) * R + d(g1, g2) * G + d(b1, b2) * B;
    if luma == 0.0 && da != 0.0 {
        da / 2.0
    } else {
        luma
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn view(px: &[u8], width: usize) -> View<'_> {
        View { px, width, height: px.len() / 4 / width }
    }

    #[test]
    fn brightness_is_rec601_luma_over_white() {
        assert_eq!(brightness_delta([10, 10, 10, 255], [10, 10, 10, 255]), 0.0);
        // White minus black: 255 × (0.29889531 + 0.58662247 + 0.11448223).
        let d = brightness_delta([255, 255, 255, 255], [0, 0, 0, 255]);
        assert!((d - 255.0000026).abs() < 1e-6, "{d}");
        // Transparent black over white is white: brighter than opaque black by 255.
        let d = brightness_delta([0, 0, 0, 0], [0, 0, 0, 255]);
        assert!((d - 255.0).abs() < 1e-3, "{d}");
        // Opaque white and transparent anything look the same over white; the alpha
        // difference then says which way: 255 / 2.
        assert_eq!(brightness_delta([255, 255, 255, 255], [7, 8, 9, 0]), 127.5);
    }

    #[test]
    fn border_pixels_count_the_missing_side_as_a_sibling() {
        // A 3×1 row of one colour: every pixel is on the border. The middle one has 2
        // equal neighbours plus the border (3: many), an end one 1 plus the border.
        let px = [5u8, 5, 5, 255].repeat(3);
        let img = view(&px, 3);
        assert!(has_many_siblings(&img, 1, 0));
        assert!(!has_many_siblings(&img, 0, 0));
        // 3×3 with a different centre: a corner has 2 equal neighbours plus the border,
        // the centre none at all.
        let mut px = [5u8, 5, 5, 255].repeat(9);
        px[16..20].copy_from_slice(&[9, 9, 9, 255]);
        let img = view(&px, 3);
        assert!(has_many_siblings(&img, 0, 0));
        assert!(!has_many_siblings(&img, 1, 1));
    }

    #[test]
    fn a_ramp_between_two_flat_areas_is_anti_aliasing() {
        // 5×3: black columns 0–1, a grey step in column 2, white columns 3–4. The grey
        // pixel (2, 1) has no equal neighbour, a darker and a brighter one, and both
        // lie in flat areas (each has 5 equal neighbours).
        let mut px = Vec::new();
        for _y in 0..3 {
            for v in [0u8, 0, 128, 255, 255] {
                px.extend([v, v, v, 255]);
            }
        }
        let img = view(&px, 5);
        assert!(antialiased(&img, 2, 1, &img, &img));
        // A flat pixel is not: it has too many equal neighbours.
        assert!(!antialiased(&img, 0, 1, &img, &img));
    }

    #[test]
    fn the_flat_map_only_skips_pixels_that_are_not_anti_aliasing() {
        // Random images of few colours, so that flat pixels, ramps and anti-aliasing
        // all occur, and b a copy of a with some pixels changed.
        let mut rng = fastrand::Rng::with_seed(11);
        let (mut skipped, mut tested, mut anti_aliased) = (0, 0, 0);
        for _ in 0..40 {
            let (w, h) = (rng.usize(1..24), rng.usize(1..24));
            let colours = [[0u8, 0, 0, 255], [128, 128, 128, 255], [255, 255, 255, 255], [255, 0, 0, 90]];
            let pa: Vec<u8> = (0..w * h).flat_map(|_| colours[rng.usize(..4)]).collect();
            let mut pb = pa.clone();
            for _ in 0..w * h / 4 {
                let i = rng.usize(..w * h);
                pb[4 * i..4 * i + 4].copy_from_slice(&colours[rng.usize(..4)]);
            }
            let (a, b) = (View { px: &pa, width: w, height: h }, View { px: &pb, width: w, height: h });
            let map = FlatMap::new(&a, &b, 0..h);
            for y in 0..h {
                for x in 0..w {
                    let i = y * w + x;
                    assert_eq!(
                        map.flat[i],
                        has_many_siblings(&a, x, y) && has_many_siblings(&b, x, y),
                        "{w}x{h} ({x}, {y})"
                    );
                    let aa = antialiased(&a, x, y, &a, &b) || antialiased(&b, x, y, &a, &b);
                    if map.any_around(x, y) {
                        tested += 1;
                        anti_aliased += usize::from(aa);
                    } else {
                        skipped += 1;
                        assert!(!aa, "{w}x{h} ({x}, {y}) is anti-aliasing but was skipped");
                    }
                }
            }
        }
        // Not a vacuous check: all three kinds occur.
        assert!(skipped > 1000 && tested > 1000 && anti_aliased > 50, "{skipped} {tested} {anti_aliased}");
    }
}
