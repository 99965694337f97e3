//! Heatmaps of per-pixel differences in a perceptually uniform colour map
//! (`colorous`' magma: black → purple → orange → pale yellow, lightness rising
//! evenly), with a scale bar labelled in 8-bit levels.
//!
//! The scale is logarithmic and fixed: a difference of `d` levels sits at
//! `log₂(1 + d) / 8` of the way along the map, so 0 is black, the 0.5-level
//! rounding floor is barely above it, 1, 2, 4, 8 (the metrics' thresholds), 16, …,
//! 128 are evenly spaced, and 255 (the largest possible difference) is the top.
//! One scale for every heatmap of every scene: the colours compare across pairs,
//! scenes and sweep points, and both a 1-level error and a 100-level highlight
//! show. (A linear scale up to the largest difference leaves everything but the
//! highlights black.)
//!
//! Pixels covered by neither image are grey and pixels covered by one only are
//! green: neither colour occurs in magma, so they cannot be read as a difference.

use super::canvas::{Align, Canvas, Rgb};
use super::ReportError;
use crate::metrics::{DifferenceMap, PixelDifference};

/// Covered by neither image.
pub const OUTSIDE: Rgb = [72, 72, 72];
/// Covered by one image only.
pub const MISMATCH: Rgb = [0, 200, 60];
/// Text and frame colour on the dark sheets.
pub const INK: Rgb = [230, 230, 230];
/// The sheets' background.
pub const PAPER: Rgb = [24, 24, 28];

/// Where `levels` sits on the scale, from 0 (no difference) to 1 (255 levels):
/// `log₂(1 + levels) / 8`, clamped.
pub fn position(levels: f64) -> f64 {
    ((1.0 + levels.max(0.0)).log2() / 8.0).clamp(0.0, 1.0)
}

/// The colour of a difference of `levels`.
pub fn color(levels: f64) -> Rgb {
    let c = colorous::MAGMA.eval_continuous(position(levels));
    [c.r, c.g, c.b]
}

/// The map as an image.
pub fn map_image(map: &DifferenceMap) -> image::RgbImage {
    image::RgbImage::from_fn(map.width, map.height, |x, y| {
        image::Rgb(match map.pixels[(y * map.width + x) as usize] {
            PixelDifference::Outside => OUTSIDE,
            PixelDifference::Mismatch => MISMATCH,
            PixelDifference::Value(v) => color(v),
        })
    })
}

/// The labelled ticks of the scale bar, in levels.
pub const TICKS: [f64; 10] = [0.0, 1.0, 2.0, 4.0, 8.0, 16.0, 32.0, 64.0, 128.0, 255.0];

/// Width of [`draw_scale`]'s drawing.
pub const SCALE_WIDTH: u32 = 150;
/// Height [`draw_scale`] needs at least.
pub const SCALE_MIN_HEIGHT: u32 = 240;

/// Draws the scale bar and the legend of the two other colours in the
/// `SCALE_WIDTH × height` box at `(x, y)`.
pub fn draw_scale(canvas: &mut Canvas, x: u32, y: u32, height: u32) -> Result<(), ReportError> {
    let height = height.max(SCALE_MIN_HEIGHT);
    canvas.text("|difference|", x as i32 + 4, y as i32, 15.0, INK, Align::Left)?;
    canvas.text("8-bit levels, log", x as i32 + 4, y as i32 + 18, 13.0, INK, Align::Left)?;
    let (bar_x, bar_y, bar_w) = (x + 8, y + 44, 22);
    let bar_h = height.saturating_sub(44 + 70).max(100);
    for row in 0..bar_h {
        let t = 1.0 - row as f64 / (bar_h - 1) as f64;
        let c = colorous::MAGMA.eval_continuous(t);
        canvas.fill(bar_x, bar_y + row, bar_w, 1, [c.r, c.g, c.b]);
    }
    canvas.outline(bar_x - 1, bar_y - 1, bar_w + 2, bar_h + 2, INK);
    for v in TICKS {
        let ty = bar_y + ((1.0 - position(v)) * (bar_h - 1) as f64).round() as u32;
        canvas.fill(bar_x + bar_w, ty, 6, 1, INK);
        canvas.text(&format!("{v:.0}"), (bar_x + bar_w + 10) as i32, ty as i32 - 8, 14.0, INK, Align::Left)?;
    }
    let legend_y = bar_y + bar_h + 16;
    canvas.fill(bar_x, legend_y, 14, 14, OUTSIDE);
    canvas.text("no surface", (bar_x + 20) as i32, legend_y as i32, 13.0, INK, Align::Left)?;
    canvas.fill(bar_x, legend_y + 22, 14, 14, MISMATCH);
    canvas.text("in one image only", (bar_x + 20) as i32, legend_y as i32 + 22, 13.0, INK, Align::Left)?;
    Ok(())
}

/// The size images are shown at on sheets and heatmap files: as they are up to
/// 512 pixels, larger ones shrunk to 512, smaller than 256 enlarged by a whole
/// factor (each pixel a square block, so single pixels stay visible).
pub fn display_size(width: u32, height: u32) -> (u32, u32) {
    let longest = width.max(height).max(1);
    if longest > 512 {
        let f = 512.0 / longest as f64;
        (((width as f64 * f).round() as u32).max(1), ((height as f64 * f).round() as u32).max(1))
    } else if longest < 256 {
        let k = 256u32.div_ceil(longest);
        (width * k, height * k)
    } else {
        (width, height)
    }
}

/// `img` at `size`: unchanged, enlarged by repeating pixels, or shrunk (smoothly
/// if `smooth`, else by picking pixels).
pub fn fit(img: &image::RgbImage, size: (u32, u32), smooth: bool) -> image::RgbImage {
    if img.dimensions() == size {
        return img.clone();
    }
    let filter = if smooth && size.0 < img.width() {
        image::imageops::FilterType::Triangle
    } else {
        image::imageops::FilterType::Nearest
    };
    image::imageops::resize(img, size.0, size.1, filter)
}

/// A heatmap file's image: the map at [`display_size`], with the scale bar and
/// legend to its right.
pub fn heatmap(map: &DifferenceMap) -> Result<image::RgbImage, ReportError> {
    let (w, h) = display_size(map.width, map.height);
    let height = h.max(SCALE_MIN_HEIGHT);
    let mut canvas = Canvas::new(w + SCALE_WIDTH + 8, height, PAPER);
    canvas.blit(&fit(&map_image(map), (w, h), false), 0, 0);
    draw_scale(&mut canvas, w + 8, 4, height - 4)?;
    Ok(canvas.into_image())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn magma_runs_from_black_to_pale_yellow_on_a_log_scale_and_never_hits_the_legend_colours() {
        assert_eq!(color(0.0), [0, 0, 4]);
        assert_eq!(color(255.0), [252, 253, 191]);
        assert_eq!(color(1000.0), color(255.0), "clamped above 255");
        // log₂(1 + d)/8: 1 level is 1/8 of the way, 15 levels half way.
        assert_eq!([position(1.0), position(15.0), position(255.0)], [0.125, 0.5, 1.0]);
        // Perceptually uniform: lightness (here the luma) rises at every tick.
        let luma = |c: Rgb| 0.2126 * c[0] as f64 + 0.7152 * c[1] as f64 + 0.0722 * c[2] as f64;
        let steps: Vec<f64> = TICKS.iter().map(|&v| luma(color(v))).collect();
        assert!(steps.windows(2).all(|w| w[1] > w[0]), "{steps:?}");
        for i in 0..=255 {
            let c = color(i as f64);
            assert_ne!(c, OUTSIDE);
            assert_ne!(c, MISMATCH);
        }
    }

    #[test]
    fn images_keep_mid_sizes_shrink_large_and_grow_small_by_whole_factors() {
        assert_eq!(display_size(512, 512), (512, 512));
        assert_eq!(display_size(300, 260), (300, 260));
        assert_eq!(display_size(1024, 512), (512, 256));
        assert_eq!(display_size(64, 64), (256, 256));
        assert_eq!(display_size(100, 50), (300, 150));
    }

    #[test]
    fn a_heatmap_has_the_map_left_and_the_scale_right() {
        let map = DifferenceMap {
            width: 3,
            height: 1,
            pixels: vec![PixelDifference::Outside, PixelDifference::Mismatch, PixelDifference::Value(5.0)],
        };
        // 3×1 is enlarged 86 times to 258×86, each pixel a block.
        let img = heatmap(&map).unwrap();
        assert_eq!(img.dimensions(), (258 + SCALE_WIDTH + 8, SCALE_MIN_HEIGHT));
        assert_eq!(img.get_pixel(0, 0).0, OUTSIDE);
        assert_eq!(img.get_pixel(85, 85).0, OUTSIDE);
        assert_eq!(img.get_pixel(86, 0).0, MISMATCH);
        assert_eq!(img.get_pixel(200, 40).0, color(5.0));
        // The labels drew something light on the panel.
        let ink = img.pixels().filter(|p| p.0.iter().all(|&c| c > 200)).count();
        assert!(ink > 100, "{ink} light pixels");
    }
}
