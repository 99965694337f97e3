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

/// Whether pixel (x, y) of `img` (which is `a` or `b`) is likely anti-aliasing
/// (pixelmatch 8.0.0, index.js, `antialiased`).
pub(crate) fn antialiased(img: &View, x: usize, y: usize, a: &View, b: &View) -> bool {
    let (x0, y0, x2, y2, border) = img.neighbourhood(x, y);
    let centre = img.rgba(y * img.width + x);
    // The missing side of a border pixel counts as one equal sibling.
    let mut equal = u32::from(border);
    let (mut min, mut max) = (0.0, 0.0);
    let (mut darkest, mut brightest) = ((0, 0), (0, 0));
    // Column by column, as pixelmatch does: the first of several equally dark (or
    // bright) neighbours is the one kept.
    for nx in x0..=x2 {
        for ny in y0..=y2 {
            if nx == x && ny == y {
                continue;
            }
            let delta = brightness_delta(centre, img.rgba(ny * img.width + nx));
            if delta == 0.0 {
                equal += 1;
                // More than 2 equal siblings: definitely not anti-aliasing.
                if equal > 2 {
                    return false;
                }
            } else if delta < min {
                min = delta;
                darkest = (nx, ny);
            } else if delta > max {
                max = delta;
                brightest = (nx, ny);
            }
        }
    }
    // Not both a darker and a brighter neighbour: no ramp.
    if min == 0.0 || max == 0.0 {
        return false;
    }
    let flat = |(x, y): (usize, usize)| has_many_siblings(a, x, y) && has_many_siblings(b, x, y);
    flat(darkest) || flat(brightest)
}

/// Whether pixel (x, y) has 3 or more neighbours of exactly its colour, counting the
/// missing side of a border pixel as one (pixelmatch 8.0.0, index.js,
/// `hasManySiblings`).
fn has_many_siblings(img: &View, x: usize, y: usize) -> bool {
    let (x0, y0, x2, y2, border) = img.neighbourhood(x, y);
    let centre = img.word(y * img.width + x);
    let mut equal = u32::from(border);
    for ny in y0..=y2 {
        for nx in x0..=x2 {
            if (nx != x || ny != y) && img.word(ny * img.width + nx) == centre {
                equal += 1;
                if equal > 2 {
                    return true;
                }
            }
        }
    }
    false
}

/// Signed brightness difference, centre minus neighbour, as Rec.601 luma in gamma
/// space (pixelmatch 8.0.0, index.js, `brightnessDelta`). Semi-transparent pixels are
/// composited over white; where that cancels out but alpha differs, half the alpha
/// difference gives the direction, so only pixels equal in both premultiplied luma and
/// alpha count as equal.
#[inline]
fn brightness_delta([r1, g1, b1, a1]: [u8; 4], [r2, g2, b2, a2]: [u8; 4]) -> f64 {
    let (r1, g1, b1, a1) = (r1 as f64, g1 as f64, b1 as f64, a1 as f64);
    let (r2, g2, b2, a2) = (r2 as f64, g2 as f64, b2 as f64, a2 as f64);
    let (dr, dg, db, da) = (r1 - r2, g1 - g2, b1 - b2, a1 - a2);
    if dr == 0.0 && dg == 0.0 && db == 0.0 && da == 0.0 {
        return 0.0;
    }
    if a1 < 255.0 || a2 < 255.0 {
        let dr = (r1 * a1 - r2 * a2 - 255.0 * da) / 255.0;
        let dg = (g1 * a1 - g2 * a2 - 255.0 * da) / 255.0;
        let db = (b1 * a1 - b2 * a2 - 255.0 * da) / 255.0;
        let d = dr * 0.29889531 + dg * 0.58662247 + db * 0.11448223;
        return if d == 0.0 && da != 0.0 { da / 2.0 } else { d };
    }
    dr * 0.29889531 + dg * 0.58662247 + db * 0.11448223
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
}
