//! `bumpmap::diff` on small images made by hand, where the answer follows from
//! pixelmatch 8.0.0's rules by reasoning alone: the threshold scale, anti-aliased
//! edges, alpha over the checkerboard or white, the ignore mask, windows, the
//! statistics and the diff image.

use bumpmap::diff::{diff, DiffError, DiffOptions, DiffResult, IgnoreMask};
use image::{Rgba, RgbaImage};

const WHITE: [u8; 4] = [255, 255, 255, 255];
const BLACK: [u8; 4] = [0, 0, 0, 255];

fn run(a: &RgbaImage, b: &RgbaImage, opts: DiffOptions) -> DiffResult {
    diff(a, b, &opts, None).unwrap()
}

fn with_image() -> DiffOptions {
    DiffOptions { diff_image: true, ..DiffOptions::default() }
}

/// An image from rows of pixels.
fn image<const W: usize>(rows: &[[[u8; 4]; W]]) -> RgbaImage {
    RgbaImage::from_fn(W as u32, rows.len() as u32, |x, y| Rgba(rows[y as usize][x as usize]))
}

#[test]
fn identical_images_match_and_draw_a_faded_grey_copy() {
    let a = image(&[[WHITE, BLACK, [255, 0, 0, 255], [0, 0, 0, 0]]]);
    let r = run(&a, &a.clone(), with_image());
    assert_eq!((r.mismatched, r.total, r.max_abs, r.mean_abs), (0, 4, 0, 0.0));
    let d = r.diff_image.unwrap();
    // Grey = 255 + (luma − 255) × alpha × A / 255, stored truncated:
    // white: luma 255.0000026 → 255; black: 255 − 255 × 0.1 = 229.5 → 229;
    // red: luma 76.22 → 255 − 178.78 × 0.1 = 237.12 → 237; transparent: 255.
    assert_eq!(d.get_pixel(0, 0).0, [255, 255, 255, 255]);
    assert_eq!(d.get_pixel(1, 0).0, [229, 229, 229, 255]);
    assert_eq!(d.get_pixel(2, 0).0, [237, 237, 237, 255]);
    assert_eq!(d.get_pixel(3, 0).0, [255, 255, 255, 255]);
    // With diff_mask nothing is drawn: all transparent black.
    let r = run(&a, &a.clone(), DiffOptions { diff_mask: true, ..with_image() });
    assert!(r.diff_image.unwrap().pixels().all(|p| p.0 == [0, 0, 0, 0]));
}

#[test]
fn threshold_is_an_oklab_distance_with_black_to_white_one() {
    // Mid grey 119 has Lr ≈ 0.5 (the toe-corrected lightness is near perceptual):
    // it is 0.5005 from black and 0.4995 from white, so more than 0.4 from black and
    // less than 0.6.
    let black = image(&[[BLACK]]);
    let grey = image(&[[[119, 119, 119, 255]]]);
    assert_eq!(run(&black, &grey, DiffOptions { threshold: 0.4, ..DiffOptions::default() }).mismatched, 1);
    assert_eq!(run(&black, &grey, DiffOptions { threshold: 0.6, ..DiffOptions::default() }).mismatched, 0);
    // One level of one channel is below the default 0.1 anywhere; threshold 0 counts
    // any pixel that differs at all.
    let a = image(&[[[200, 100, 50, 255]]]);
    let b = image(&[[[201, 100, 50, 255]]]);
    assert_eq!(run(&a, &b, DiffOptions::default()).mismatched, 0);
    assert_eq!(run(&a, &b, DiffOptions { threshold: 0.0, ..DiffOptions::default() }).mismatched, 1);
}

#[test]
fn lighter_and_darker_mismatches_get_their_colours() {
    let a = image(&[[WHITE, BLACK]]);
    let b = image(&[[BLACK, WHITE]]);
    let opts = DiffOptions { diff_color: [1, 2, 3], diff_color_alt: Some([4, 5, 6]), ..with_image() };
    let r = run(&a, &b, opts);
    // A 2×1 image: each pixel's only neighbour is the other one, so neither can be
    // anti-aliasing (it needs a darker and a brighter neighbour).
    assert_eq!(r.mismatched, 2);
    let d = r.diff_image.unwrap();
    assert_eq!(d.get_pixel(0, 0).0, [4, 5, 6, 255], "white → black: darker in b");
    assert_eq!(d.get_pixel(1, 0).0, [1, 2, 3, 255], "black → white: lighter in b");
    // Without diff_color_alt both are diff_color (default red).
    let d = run(&a, &b, with_image()).diff_image.unwrap();
    assert_eq!((d.get_pixel(0, 0).0, d.get_pixel(1, 0).0), ([255, 0, 0, 255], [255, 0, 0, 255]));
}

#[test]
fn a_grey_step_between_black_and_white_is_excused_as_anti_aliasing() {
    // 5×3: columns black, black, grey, white, white in a; the grey column is black in
    // b. Each grey pixel in a has at most 2 equal neighbours (the grey ones above and
    // below; on the top and bottom rows the border counts as the second), a darker
    // neighbour (black, column 1) and a brighter one (white, column 3), each of which
    // has 3 or more equal neighbours in both images: anti-aliasing. So the 3 pixels
    // that differ are excused, unless include_aa.
    let g = [128, 128, 128, 255];
    let a = image(&[[BLACK, BLACK, g, WHITE, WHITE]; 3]);
    let b = image(&[[BLACK, BLACK, BLACK, WHITE, WHITE]; 3]);
    let r = run(&a, &b, with_image());
    assert_eq!((r.mismatched, r.anti_aliased), (0, 3));
    assert_eq!(r.diff_image.unwrap().get_pixel(2, 1).0, [255, 255, 0, 255], "yellow: anti-aliased");
    let r = run(&a, &b, DiffOptions { include_aa: true, ..DiffOptions::default() });
    assert_eq!((r.mismatched, r.anti_aliased), (3, 0));
    // A grey column in the middle of white is no ramp (no darker neighbour): counted.
    let a = image(&[[WHITE, WHITE, g, WHITE, WHITE]; 3]);
    let b = image(&[[WHITE; 5]; 3]);
    assert_eq!(run(&a, &b, DiffOptions::default()).mismatched, 3);
}

#[test]
fn semi_transparent_pixels_are_compared_over_the_checkerboard_or_white() {
    // Opaque white against fully transparent: over white they look the same; over
    // the checkerboard the transparent pixel shows a background whose channels are
    // 48 or 207, at least 0.17 darker in Lr than white: all 16 mismatch.
    let a = RgbaImage::from_pixel(4, 4, Rgba(WHITE));
    let b = RgbaImage::from_pixel(4, 4, Rgba([0, 0, 0, 0]));
    assert_eq!(run(&a, &b, DiffOptions::default()).mismatched, 16);
    assert_eq!(run(&a, &b, DiffOptions { checkerboard: false, ..DiffOptions::default() }).mismatched, 0);
    // Two invisible pixels are equal whatever their RGB.
    let c = RgbaImage::from_pixel(4, 4, Rgba([255, 0, 0, 0]));
    assert_eq!(run(&b, &c, DiffOptions::default()).mismatched, 0);
    // Red at alpha 128 against red at alpha 255: over white, pink vs red is 0.238
    // apart.
    let half = RgbaImage::from_pixel(4, 4, Rgba([255, 0, 0, 128]));
    let red = RgbaImage::from_pixel(4, 4, Rgba([255, 0, 0, 255]));
    assert_eq!(run(&half, &red, DiffOptions { checkerboard: false, ..DiffOptions::default() }).mismatched, 16);
}

#[test]
fn the_ignore_mask_skips_pixels_by_the_visible_non_black_rule() {
    // 4×1, every pixel differs by black ↔ white.
    let a = image(&[[WHITE; 4]]);
    let b = image(&[[BLACK; 4]]);
    // Mask pixels: opaque black (kept), opaque white (ignored), transparent white
    // (kept: invisible), dark red (ignored: not black).
    let mask = IgnoreMask::from_image(&image(&[[BLACK, WHITE, [255, 255, 255, 0], [1, 0, 0, 255]]]));
    assert!(!mask.is_ignored(0, 0) && mask.is_ignored(1, 0) && !mask.is_ignored(2, 0) && mask.is_ignored(3, 0));
    let r = diff(&a, &b, &with_image(), Some(&mask)).unwrap();
    assert_eq!((r.mismatched, r.ignored, r.compared()), (2, 2, 2));
    // Ignored pixels are drawn as matching ones: the faded grey of a.
    assert_eq!(r.diff_image.unwrap().get_pixel(1, 0).0, [255, 255, 255, 255]);
    // The statistics leave them out too: over the 2 compared pixels, each channel but
    // alpha differs by 255: mean (3 × 255) / 4.
    assert_eq!((r.max_abs, r.mean_abs), (255, 191.25));
    // pixelmatch's own form, one byte per pixel.
    let bytes = [0u8, 7, 0, 0];
    let mask = IgnoreMask::from_fn(4, 1, |x, y| bytes[(y * 4 + x) as usize] != 0);
    assert_eq!(diff(&a, &b, &DiffOptions::default(), Some(&mask)).unwrap().mismatched, 3);
}

#[test]
fn a_window_reports_the_densest_square() {
    // 10×10 white; b has a 3×3 black block at (5..8, 5..8) and 4 lone black pixels.
    // None is anti-aliasing (a block pixel has 3 or more black neighbours; a lone one
    // has no brighter neighbour), so 13 are counted. Any 3×3 window holds at most
    // the block: 9. A 2×2 window: 4. Window 100 is clamped to 10: the whole image.
    let a = RgbaImage::from_pixel(10, 10, Rgba(WHITE));
    let mut b = a.clone();
    for (x, y) in (5..8).flat_map(|x| (5..8).map(move |y| (x, y))).chain([(0, 0), (9, 0), (2, 3), (0, 9)]) {
        b.put_pixel(x, y, Rgba(BLACK));
    }
    let window = |n| run(&a, &b, DiffOptions { window: Some(n), ..DiffOptions::default() });
    let r = window(3);
    assert_eq!((r.mismatched, r.window_max), (13, Some(9)));
    assert_eq!(window(2).window_max, Some(4));
    assert_eq!(window(1).window_max, Some(1));
    assert_eq!(window(100).window_max, Some(13));
    assert_eq!(run(&a, &b, DiffOptions::default()).window_max, None);
    assert_eq!(run(&a, &a, DiffOptions { window: Some(3), ..DiffOptions::default() }).window_max, Some(0));
}

#[test]
fn max_and_mean_abs_are_over_all_four_channels() {
    let a = image(&[[[10, 20, 30, 255], [0, 0, 0, 255]]]);
    let b = image(&[[[13, 20, 30, 250], [0, 0, 0, 255]]]);
    let r = run(&a, &b, DiffOptions::default());
    // |13 − 10| + |250 − 255| = 8 over 2 pixels × 4 channels.
    assert_eq!((r.max_abs, r.mean_abs), (5, 1.0));
}

#[test]
fn one_pixel_images_work() {
    let r = run(&image(&[[BLACK]]), &image(&[[WHITE]]), with_image());
    assert_eq!((r.mismatched, r.total), (1, 1));
    assert_eq!(r.diff_image.unwrap().get_pixel(0, 0).0, [255, 0, 0, 255]);
}

#[test]
fn sizes_and_options_are_checked() {
    let a = RgbaImage::new(4, 4);
    let b = RgbaImage::new(4, 5);
    assert_eq!(
        diff(&a, &b, &DiffOptions::default(), None).unwrap_err(),
        DiffError::SizeMismatch { a: (4, 4), b: (4, 5) }
    );
    let mask = IgnoreMask::from_fn(3, 4, |_, _| false);
    let e = diff(&a, &a, &DiffOptions::default(), Some(&mask)).unwrap_err();
    assert_eq!(e.to_string(), "the ignore mask is 3x4 but the images are 4x4");
    let bad = |opts: DiffOptions| diff(&a, &a, &opts, None).unwrap_err().to_string();
    assert_eq!(bad(DiffOptions { threshold: 1.5, ..DiffOptions::default() }), "threshold 1.5: must be in [0, 1]");
    assert_eq!(bad(DiffOptions { alpha: -1.0, ..DiffOptions::default() }), "alpha -1: must be in [0, 1]");
    assert_eq!(bad(DiffOptions { window: Some(0), ..DiffOptions::default() }), "window 0: must be at least 1");
}
