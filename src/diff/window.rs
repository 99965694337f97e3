//! The largest number of mismatched pixels in any N×N window (pixelmatch 8.0.0,
//! index.js, the `windowSize` post-pass).
//!
//! A window must lie wholly inside the image, and N is clamped to
//! [1, min(width, height)] as pixelmatch does, so an N larger than the image counts
//! the largest square that fits. A CI threshold on this number catches a compact
//! blob of changed pixels that a total count would let through among scattered noise.

use super::PixelClass;

/// The largest number of mismatched pixels (of `classes`, one per pixel) in any n×n
/// window of the `width × height` image.
pub(crate) fn max_count(classes: &[PixelClass], width: usize, height: usize, n: usize) -> u64 {
    let n = n.max(1).min(width).min(height);
    if n == 0 {
        return 0;
    }
    // Column sums over the last n rows, updated as a row enters and one leaves; a
    // horizontal running sum over them then gives every window ending on this row.
    let mut columns = vec![0u32; width];
    // All hits in the current band of n rows: no window in it can hold more, so bands
    // that cannot beat the best so far skip the horizontal scan.
    let mut band = 0u64;
    let mut best = 0u64;
    for y in 0..height {
        let entering = &classes[y * width..(y + 1) * width];
        for (c, &e) in columns.iter_mut().zip(entering) {
            let e = (e == PixelClass::Mismatched) as u32;
            *c += e;
            band += e as u64;
        }
        if y >= n {
            let leaving = &classes[(y - n) * width..(y - n + 1) * width];
            for (c, &l) in columns.iter_mut().zip(leaving) {
                let l = (l == PixelClass::Mismatched) as u32;
                *c -= l;
                band -= l as u64;
            }
        }
        if y + 1 < n || band <= best {
            continue;
        }
        let mut sum: u64 = columns[..n - 1].iter().map(|&c| c as u64).sum();
        for x in n - 1..width {
            sum += columns[x] as u64;
            best = best.max(sum);
            sum -= columns[x + 1 - n] as u64;
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The same maximum by brute force.
    fn brute(hits: &[u8], width: usize, height: usize, n: usize) -> u64 {
        let n = n.max(1).min(width).min(height);
        let mut best = 0;
        for y0 in 0..=height - n {
            for x0 in 0..=width - n {
                let s = (y0..y0 + n).flat_map(|y| (x0..x0 + n).map(move |x| hits[y * width + x] as u64)).sum();
                best = best.max(s);
            }
        }
        best
    }

    /// 1: mismatched; 0: any of the other classes, which count for nothing.
    fn classes(hits: &[u8]) -> Vec<PixelClass> {
        let others = [PixelClass::Equal, PixelClass::Within, PixelClass::AntiAliased, PixelClass::Ignored];
        hits.iter().enumerate().map(|(i, &h)| if h == 1 { PixelClass::Mismatched } else { others[i % 4] }).collect()
    }

    #[test]
    fn a_3x3_window_finds_the_densest_block() {
        // 6×4 with a diagonal in the top left and a full 2×2 block bottom right:
        //   1 0 0 0 0 0
        //   0 1 0 0 0 0
        //   0 0 1 0 1 1
        //   0 0 0 0 1 1
        // The diagonal gives 3 in the top-left window, the block 4 in the window with
        // its top-left corner at (3, 1) (the block plus nothing else): max 4.
        #[rustfmt::skip]
        let hits = [
            1, 0, 0, 0, 0, 0,
            0, 1, 0, 0, 0, 0,
            0, 0, 1, 0, 1, 1,
            0, 0, 0, 0, 1, 1,
        ];
        let hits = classes(&hits);
        assert_eq!(max_count(&hits, 6, 4, 3), 4);
        assert_eq!(max_count(&hits, 6, 4, 1), 1);
        assert_eq!(max_count(&hits, 6, 4, 2), 4);
        // n = 100 is clamped to 4 (the height): the three 4×4 windows, at x0 = 0, 1
        // and 2, hold 3, 4 and 5.
        assert_eq!(max_count(&hits, 6, 4, 100), 5);
    }

    #[test]
    fn agrees_with_brute_force_on_random_bitmaps() {
        let mut rng = fastrand::Rng::with_seed(7);
        for _ in 0..300 {
            let (w, h) = (rng.usize(1..20), rng.usize(1..20));
            let density = rng.f64();
            let hits: Vec<u8> = (0..w * h).map(|_| u8::from(rng.f64() < density)).collect();
            let n = rng.usize(0..25);
            assert_eq!(max_count(&classes(&hits), w, h, n), brute(&hits, w, h, n), "{w}x{h} n={n}");
        }
    }
}
