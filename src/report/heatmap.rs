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

/// The colour of a pixel of a difference map.
pub fn pixel_color(p: PixelDifference) -> Rgb {
    match p {
        PixelDifference::Outside => OUTSIDE,
        PixelDifference::Mismatch => MISMATCH,
        PixelDifference::Value(v) => color(v),
    }
}

/// The colours of differences of whole levels, `0..=255`: what a pair of two 8-bit
/// images has at every pixel.
pub fn level_colors() -> [Rgb; 256] {
    std::array::from_fn(|d| color(d as f64))
}

/// The map as an image, its rows coloured in parallel. A colour is a spline
/// evaluation; a difference of whole levels is looked up instead in
/// [`level_colors`] (a 512² map on one core: 14.5 ms of fractional levels, 2.5 ms
/// of whole ones).
pub fn map_image(map: &DifferenceMap) -> image::RgbImage {
    use rayon::prelude::*;
    let levels = level_colors();
    let width = map.width as usize;
    let mut rgb = vec![0u8; width * map.height as usize * 3];
    rgb.par_chunks_mut((width * 3).max(1)).zip(map.pixels.par_chunks(width.max(1))).for_each(|(line, pixels)| {
        for (out, pixel) in line.chunks_exact_mut(3).zip(pixels) {
            let color = match *pixel {
                PixelDifference::Value(v) if v.fract() == 0.0 && (0.0..=255.0).contains(&v) => levels[v as usize],
                p => pixel_color(p),
            };
            out.copy_from_slice(&color);
        }
    });
    image::RgbImage::from_raw(map.width, map.height, rgb).expect("width × height × 3 bytes")
}

/// The labelled ticks of the scale bar, in levels.
pub const TICKS: [f64; 10] = [0.0, 1.0, 2.0, 4.0, 8.0, 16.0, 32.0, 64.0, 128.0, 255.0];

/// The scale as data, for pages that draw its bar themselves (the viewer, `bumpmap
/// serve`'s `/api/heatmap-scale`): one home for the colours, here.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Scale {
    /// [`position`] in words.
    pub formula: &'static str,
    /// [`TICKS`].
    pub ticks: Vec<u32>,
    /// The colour at position `i / 255`, for `i` in `0..256`: the bar.
    pub colors: Vec<Rgb>,
    /// The colour of a difference of `d` whole levels, for `d` in `0..256`: what a
    /// page colours the difference of two 8-bit images with.
    pub levels: Vec<Rgb>,
    /// [`OUTSIDE`].
    pub outside: Rgb,
    /// [`MISMATCH`].
    pub mismatch: Rgb,
}

/// The scale every heatmap is drawn on.
pub fn scale() -> Scale {
    let at = |t: f64| {
        let c = colorous::MAGMA.eval_continuous(t);
        [c.r, c.g, c.b]
    };
    Scale {
        formula: "log2(1 + d) / 8",
        ticks: TICKS.iter().map(|&t| t as u32).collect(),
        colors: (0..256).map(|i| at(i as f64 / 255.0)).collect(),
        levels: level_colors().to_vec(),
        outside: OUTSIDE,
        mismatch: MISMATCH,
    }
}

/// Width of [`draw_scale`]'s drawing.
pub const SCALE_WIDTH: u32 = 150;
/// Height [`draw_scale`] needs at least; a shorter row takes [`draw_scale_across`].
pub const SCALE_MIN_HEIGHT: u32 = 240;
/// Height of [`draw_scale_across`]'s drawing.
pub const SCALE_ACROSS_HEIGHT: u32 = 86;
/// Width [`draw_scale_across`] needs at least.
pub const SCALE_ACROSS_MIN_WIDTH: u32 = 340;

/// Draws the scale bar, upright, and the legend of the two other colours in the
/// `SCALE_WIDTH × height` box at `(x, y)` (`height` at least [`SCALE_MIN_HEIGHT`]).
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

/// Draws the scale bar lying down, for rows too short for [`draw_scale`]: the
/// title, the bar with its ticks under it, and the legend, in the
/// `width × SCALE_ACROSS_HEIGHT` box at `(x, y)` (`width` at least
/// [`SCALE_ACROSS_MIN_WIDTH`]).
pub fn draw_scale_across(canvas: &mut Canvas, x: u32, y: u32, width: u32) -> Result<(), ReportError> {
    let width = width.max(SCALE_ACROSS_MIN_WIDTH);
    canvas.text("|difference|, 8-bit levels, log", x as i32, y as i32, 13.0, INK, Align::Left)?;
    let (bar_x, bar_y, bar_h) = (x + 8, y + 20, 14);
    let bar_w = width - 24;
    for col in 0..bar_w {
        let c = colorous::MAGMA.eval_continuous(col as f64 / (bar_w - 1) as f64);
        canvas.fill(bar_x + col, bar_y, 1, bar_h, [c.r, c.g, c.b]);
    }
    canvas.outline(bar_x - 1, bar_y - 1, bar_w + 2, bar_h + 2, INK);
    for v in TICKS {
        let tx = bar_x + (position(v) * (bar_w - 1) as f64).round() as u32;
        canvas.fill(tx, bar_y + bar_h, 1, 5, INK);
        canvas.text(&format!("{v:.0}"), tx as i32, (bar_y + bar_h + 6) as i32, 12.0, INK, Align::Center)?;
    }
    let legend_y = bar_y + bar_h + 28;
    canvas.fill(bar_x, legend_y, 14, 14, OUTSIDE);
    canvas.text("no surface", (bar_x + 20) as i32, legend_y as i32, 13.0, INK, Align::Left)?;
    canvas.fill(bar_x + 120, legend_y, 14, 14, MISMATCH);
    canvas.text("in one image only", (bar_x + 140) as i32, legend_y as i32, 13.0, INK, Align::Left)?;
    Ok(())
}

/// The size images are shown at on sheets: as they are up to 512 pixels, larger
/// ones shrunk to 512, smaller than 256 enlarged by a whole factor (each pixel a
/// square block, so single pixels stay visible).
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

/// `img` at `size`: unchanged (borrowed, not copied), enlarged by repeating pixels,
/// or shrunk (smoothly if `smooth`, else by picking pixels).
pub fn fit(img: &image::RgbImage, size: (u32, u32), smooth: bool) -> std::borrow::Cow<'_, image::RgbImage> {
    if img.dimensions() == size {
        return std::borrow::Cow::Borrowed(img);
    }
    let filter = if smooth && size.0 < img.width() {
        image::imageops::FilterType::Triangle
    } else {
        image::imageops::FilterType::Nearest
    };
    std::borrow::Cow::Owned(image::imageops::resize(img, size.0, size.1, filter))
}

/// A heatmap file's image: the map at the render's own size, one pixel per pixel
/// (never resampled, so a single-pixel error is a pixel of the file), with the scale
/// bar to its right, or under it when the map is shorter than the upright bar.
pub fn heatmap(map: &DifferenceMap) -> Result<image::RgbImage, ReportError> {
    framed(&map_image(map))
}

/// [`heatmap`] of a map already coloured by [`map_image`] (for callers that show
/// the coloured map elsewhere too).
pub fn framed(map: &image::RgbImage) -> Result<image::RgbImage, ReportError> {
    let (w, h) = map.dimensions();
    let mut canvas;
    if h >= SCALE_MIN_HEIGHT {
        canvas = Canvas::new(w + SCALE_WIDTH + 8, h, PAPER);
        draw_scale(&mut canvas, w + 8, 4, h - 4)?;
    } else {
        let width = w.max(SCALE_ACROSS_MIN_WIDTH + 8);
        canvas = Canvas::new(width, h + 12 + SCALE_ACROSS_HEIGHT, PAPER);
        draw_scale_across(&mut canvas, 4, h + 12, width - 8)?;
    }
    canvas.blit(map, 0, 0);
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
    fn a_map_image_colours_every_pixel_as_pixel_color_does_whole_levels_from_its_table() {
        // Every half level from 0 to 300 (whole ones in the table and above it), the
        // floats either side of each whole level, the special values, and the
        // legend's two.
        let mut values: Vec<f64> = (0..=600).map(|i| i as f64 * 0.5).collect();
        values.extend((0..=256).flat_map(|d| [(d as f64).next_down(), (d as f64).next_up()]));
        values.extend([-0.0, -1.0, -0.5, f64::NAN, -f64::NAN, f64::INFINITY, f64::NEG_INFINITY]);
        values.extend([f64::MIN_POSITIVE / 2.0, 2f64.powi(52), 1e300]);
        let mut pixels: Vec<PixelDifference> = values.into_iter().map(PixelDifference::Value).collect();
        pixels.extend([PixelDifference::Outside, PixelDifference::Mismatch]);
        let mut map = DifferenceMap { width: 16, height: pixels.len().div_ceil(16) as u32, pixels: pixels.clone() };
        map.pixels.resize((map.width * map.height) as usize, PixelDifference::Outside);
        let image = map_image(&map);
        for (i, p) in map.pixels.iter().enumerate() {
            assert_eq!(image.get_pixel(i as u32 % 16, i as u32 / 16).0, pixel_color(*p), "{p:?}");
        }
        assert_ne!(pixel_color(pixels[2]), pixel_color(pixels[3]), "1 and 1.5 levels differ in colour");
    }

    #[test]
    fn a_heatmap_file_holds_the_map_pixel_for_pixel_with_the_scale_beside_or_under_it() {
        let value = |x: u32, y: u32| match (x + y) % 7 {
            0 => PixelDifference::Outside,
            1 => PixelDifference::Mismatch,
            k => PixelDifference::Value(k as f64 * 30.0),
        };
        let map = |w: u32, h: u32| DifferenceMap {
            width: w,
            height: h,
            pixels: (0..h).flat_map(|y| (0..w).map(move |x| value(x, y))).collect(),
        };
        let expect = |x: u32, y: u32| match value(x, y) {
            PixelDifference::Outside => OUTSIDE,
            PixelDifference::Mismatch => MISMATCH,
            PixelDifference::Value(v) => color(v),
        };
        // 1024 tall: the upright bar to the right, the map not halved to 512.
        let img = heatmap(&map(600, 1024)).unwrap();
        assert_eq!(img.dimensions(), (600 + SCALE_WIDTH + 8, 1024));
        for (x, y) in [(0, 0), (1, 0), (599, 1023), (300, 517), (598, 1)] {
            assert_eq!(img.get_pixel(x, y).0, expect(x, y), "({x}, {y})");
        }
        // 3×1: not enlarged either; the bar lies under it.
        let img = heatmap(&map(3, 1)).unwrap();
        assert_eq!(img.dimensions(), (SCALE_ACROSS_MIN_WIDTH + 8, 1 + 12 + SCALE_ACROSS_HEIGHT));
        assert_eq!(
            [img.get_pixel(0, 0).0, img.get_pixel(1, 0).0, img.get_pixel(2, 0).0],
            [expect(0, 0), expect(1, 0), expect(2, 0)]
        );
        assert_eq!(img.get_pixel(3, 0).0, PAPER, "nothing beside the map");
        // The labels drew something light under it.
        let ink = img.pixels().filter(|p| p.0.iter().all(|&c| c > 200)).count();
        assert!(ink > 100, "{ink} light pixels");
    }

    #[test]
    fn the_scale_as_data_has_the_bar_and_the_colour_of_every_whole_level() {
        let s = scale();
        assert_eq!((s.colors.len(), s.levels.len()), (256, 256));
        assert_eq!((s.colors[0], s.colors[255]), ([0, 0, 4], [252, 253, 191]));
        for d in [0u32, 1, 2, 7, 15, 100, 255] {
            assert_eq!(s.levels[d as usize], color(d as f64), "level {d}");
        }
        // Level 15 is half way along the bar.
        assert_eq!(s.levels[15], {
            let c = colorous::MAGMA.eval_continuous(0.5);
            [c.r, c.g, c.b]
        });
        assert_eq!(s.ticks, [0, 1, 2, 4, 8, 16, 32, 64, 128, 255]);
        assert_eq!((s.outside, s.mismatch), (OUTSIDE, MISMATCH));
    }
}
