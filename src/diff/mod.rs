//! Image diff with the semantics of pixelmatch 8.0.0, so that a count (and a diff
//! image) from here equals what that tool gives for the same two images and options.
//!
//! CI jobs compare renders against golden images, and a golden workflow that started
//! with pixelmatch keeps its thresholds and expectations only if the count is the same
//! to the pixel. So this is not "a perceptual diff like pixelmatch's" but its exact
//! arithmetic, in Rust and faster:
//!
//! - colour distance: OKLab with the HyAB metric |ΔLr| + √(Δa² + Δb²), Lr being
//!   Ottosson's toe-corrected lightness; black vs white is 1 (`color.rs`);
//! - semi-transparent pixels are composited before the distance, over a per-pixel
//!   pseudo-random "checkerboard" of 8 dark/light colours or over plain white;
//! - pixels beyond the threshold that look like anti-aliasing are detected
//!   (`antialias.rs`) and, unless [`DiffOptions::include_aa`], not counted;
//! - optionally the maximum count over N×N windows instead of the total.
//!
//! Beyond pixelmatch, [`DiffResult`] also has the largest and mean absolute channel
//! difference and, on request, what became of each pixel ([`PixelClass`]: equal,
//! within the threshold, excused as anti-aliasing, mismatched or ignored), so that a
//! caller never has to read it back out of the diff image's colours; and
//! [`IgnoreMask::from_image`] turns a mask PNG into pixelmatch's one-flag-per-pixel
//! `ignoreMask`. [`crate::png_io::read_rgba`] decodes a file to the very pixels
//! pixelmatch's command line (pngjs) compares, for every PNG colour type.
//!
//! Speed, without changing a result: pixels that are bit-for-bit equal skip the colour
//! maths, answers are remembered per colour and per pixel pair (renders repeat them),
//! a map of flat pixels spares most pixels the anti-aliasing test, and bands of rows
//! are compared in parallel. On 1024×1024 pairs (two renders, or noise) that is about
//! 8× faster than pixelmatch's own loop on two cores, 4–5× on one
//! (`cargo bench --bench diff`).
//!
//! ```
//! use bumpmap::diff::{diff, DiffOptions};
//! use image::{Rgba, RgbaImage};
//!
//! let a = RgbaImage::from_pixel(4, 4, Rgba([255, 255, 255, 255]));
//! let mut b = a.clone();
//! b.put_pixel(1, 2, Rgba([0, 0, 0, 255]));
//! let result = diff(&a, &b, &DiffOptions::default(), None).unwrap();
//! assert_eq!((result.mismatched, result.total, result.max_abs), (1, 16, 255));
//! ```

mod antialias;
mod color;
mod window;

use antialias::{FlatMap, View};
use color::{Change, Memo, Tables, TABLES};
use image::RgbaImage;
use rayon::prelude::*;

/// The options of pixelmatch 8.0.0, with its defaults ([`Default`]).
#[derive(Clone, Debug, PartialEq)]
pub struct DiffOptions {
    /// The largest OKLab HyAB distance at which two pixels still match, in [0, 1]
    /// (1 is black vs white). Default 0.1.
    pub threshold: f64,
    /// Count anti-aliased pixels as mismatches instead of detecting and excusing them.
    /// Default false.
    pub include_aa: bool,
    /// Composite semi-transparent pixels over pixelmatch's pseudo-random checkerboard
    /// (true) or over plain white (false) before comparing. Default true.
    pub checkerboard: bool,
    /// Also report the largest count of mismatched pixels in any N×N window
    /// ([`DiffResult::window_max`]); N ≥ 1, clamped to the smaller image side.
    /// Default none.
    pub window: Option<u32>,
    /// Make [`DiffResult::diff_image`]. Default false.
    pub diff_image: bool,
    /// Make [`DiffResult::classes`]. Default false.
    pub classify: bool,
    /// Opacity of the first image in the diff image's grey background, in [0, 1].
    /// Default 0.1.
    pub alpha: f64,
    /// Colour of excused anti-aliased pixels in the diff image. Default yellow.
    pub aa_color: [u8; 3],
    /// Colour of mismatched pixels in the diff image. Default red.
    pub diff_color: [u8; 3],
    /// Colour of mismatched pixels that are darker in the second image, to tell
    /// "added" from "removed"; `None` uses [`Self::diff_color`]. Default none.
    pub diff_color_alt: Option<[u8; 3]>,
    /// Draw only the mismatched pixels, over a transparent background (no grey image,
    /// no anti-aliased pixels). Default false.
    pub diff_mask: bool,
}

impl Default for DiffOptions {
    fn default() -> Self {
        // pixelmatch 8.0.0, index.js: the defaults of its options object.
        Self {
            threshold: 0.1,
            include_aa: false,
            checkerboard: true,
            window: None,
            diff_image: false,
            classify: false,
            alpha: 0.1,
            aa_color: [255, 255, 0],
            diff_color: [255, 0, 0],
            diff_color_alt: None,
            diff_mask: false,
        }
    }
}

impl DiffOptions {
    /// Checks the ranges pixelmatch assumes but does not check: `threshold` and
    /// `alpha` in [0, 1], `window` at least 1.
    pub fn validate(&self) -> Result<(), DiffError> {
        let unit = |option: &'static str, v: f64| {
            if (0.0..=1.0).contains(&v) {
                Ok(())
            } else {
                Err(DiffError::InvalidOption { option, value: v.to_string(), rule: "must be in [0, 1]" })
            }
        };
        unit("threshold", self.threshold)?;
        unit("alpha", self.alpha)?;
        if self.window == Some(0) {
            return Err(DiffError::InvalidOption { option: "window", value: "0".into(), rule: "must be at least 1" });
        }
        Ok(())
    }
}

/// Pixels left out of the comparison: they count neither as mismatched nor in
/// [`DiffResult::max_abs`] and [`DiffResult::mean_abs`], and are drawn as matching.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct IgnoreMask {
    width: u32,
    height: u32,
    ignored: Vec<bool>,
}

impl IgnoreMask {
    /// From a mask image: a pixel is ignored where the mask pixel is visible and not
    /// black, i.e. its alpha is non-zero and any of R, G, B is non-zero. So an opaque
    /// black-and-white mask ignores its white (or grey) parts, and a transparent mask
    /// ignores what is painted on it in any colour but black.
    pub fn from_image(mask: &RgbaImage) -> Self {
        let ignored = mask.pixels().map(|p| p[3] != 0 && (p[0] | p[1] | p[2]) != 0).collect();
        Self { width: mask.width(), height: mask.height(), ignored }
    }

    /// From a rule, `ignore(x, y)`. pixelmatch's own `ignoreMask` (one byte per pixel,
    /// non-zero ignored) is `from_fn(w, h, |x, y| bytes[(y * w + x) as usize] != 0)`.
    pub fn from_fn(width: u32, height: u32, mut ignore: impl FnMut(u32, u32) -> bool) -> Self {
        let ignored = (0..height).flat_map(|y| (0..width).map(move |x| (x, y))).map(|(x, y)| ignore(x, y)).collect();
        Self { width, height, ignored }
    }

    /// Width and height in pixels.
    pub fn dimensions(&self) -> (u32, u32) {
        (self.width, self.height)
    }

    /// Whether pixel (x, y) is ignored; false outside the mask.
    pub fn is_ignored(&self, x: u32, y: u32) -> bool {
        x < self.width && y < self.height && self.ignored[(y as usize) * self.width as usize + x as usize]
    }
}

/// What [`diff`] made of one pixel.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[repr(u8)]
pub enum PixelClass {
    /// Bit-for-bit equal in both images.
    Equal,
    /// Different, but within the threshold: pixelmatch counts it as matching.
    Within,
    /// Beyond the threshold and excused as anti-aliasing (never with
    /// [`DiffOptions::include_aa`]).
    AntiAliased,
    /// Beyond the threshold and counted in [`DiffResult::mismatched`].
    Mismatched,
    /// Left out by the ignore mask, whatever its colours.
    Ignored,
}

/// What [`diff`] found.
#[derive(Clone, Debug, PartialEq)]
pub struct DiffResult {
    /// Pixels whose colours differ by more than the threshold, anti-aliasing excused
    /// unless [`DiffOptions::include_aa`]: pixelmatch's return value (without a window).
    pub mismatched: u64,
    /// All pixels, width × height.
    pub total: u64,
    /// Pixels skipped by the ignore mask.
    pub ignored: u64,
    /// Pixels beyond the threshold that were excused as anti-aliasing (0 with
    /// [`DiffOptions::include_aa`]).
    pub anti_aliased: u64,
    /// Largest absolute difference of any channel (R, G, B or A, as stored, in 8-bit
    /// levels) over the compared pixels.
    pub max_abs: u8,
    /// Mean absolute difference per channel over all four channels (R, G, B, A) of the
    /// compared pixels, in 8-bit levels; 0 when every pixel is ignored.
    pub mean_abs: f64,
    /// With [`DiffOptions::window`]: the largest number of mismatched pixels in any
    /// N×N window lying inside the image (pixelmatch's return value with `windowSize`).
    pub window_max: Option<u64>,
    /// With [`DiffOptions::diff_image`]: pixelmatch's diff image. Matching pixels are
    /// the first image in grey, faded towards white by `alpha`; mismatched ones are
    /// `diff_color` (or `diff_color_alt` where the second image is darker); excused
    /// anti-aliased ones `aa_color`. With `diff_mask`, only the mismatched pixels,
    /// over transparent black.
    pub diff_image: Option<RgbaImage>,
    /// With [`DiffOptions::classify`]: each pixel's class, row by row (`y * width + x`).
    pub classes: Option<Vec<PixelClass>>,
}

impl DiffResult {
    /// Pixels that were compared: `total − ignored`.
    pub fn compared(&self) -> u64 {
        self.total - self.ignored
    }
}

/// Why two images could not be compared.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum DiffError {
    /// The two images are not the same size.
    #[error("the images differ in size: {}x{} and {}x{}", .a.0, .a.1, .b.0, .b.1)]
    SizeMismatch {
        /// The first image's (width, height).
        a: (u32, u32),
        /// The second image's.
        b: (u32, u32),
    },
    /// The ignore mask is not the images' size.
    #[error("the ignore mask is {}x{} but the images are {}x{}", .mask.0, .mask.1, .image.0, .image.1)]
    MaskSizeMismatch {
        /// The mask's (width, height).
        mask: (u32, u32),
        /// The images' (width, height).
        image: (u32, u32),
    },
    /// A [`DiffOptions`] field out of its range.
    #[error("{option} {value}: {rule}")]
    InvalidOption {
        /// The field's name (`threshold`).
        option: &'static str,
        /// The value given, as written.
        value: String,
        /// What it must be (`must be in [0, 1]`).
        rule: &'static str,
    },
}

/// Compares `a` (the expected image) with `b` (the actual one) as pixelmatch 8.0.0
/// does, skipping the pixels of `mask`.
pub fn diff(
    a: &RgbaImage,
    b: &RgbaImage,
    opts: &DiffOptions,
    mask: Option<&IgnoreMask>,
) -> Result<DiffResult, DiffError> {
    opts.validate()?;
    if a.dimensions() != b.dimensions() {
        return Err(DiffError::SizeMismatch { a: a.dimensions(), b: b.dimensions() });
    }
    if let Some(m) = mask {
        if m.dimensions() != a.dimensions() {
            return Err(DiffError::MaskSizeMismatch { mask: m.dimensions(), image: a.dimensions() });
        }
    }
    let (width, height) = (a.width() as usize, a.height() as usize);
    let scan = Scan {
        a: View { px: a.as_raw(), width, height },
        b: View { px: b.as_raw(), width, height },
        tables: &TABLES,
        opts,
        mask: mask.map(|m| m.ignored.as_slice()),
    };

    let mut image = opts.diff_image.then(|| vec![0u8; width * height * 4]);
    // The window's count is made from the classes too.
    let mut classes = (opts.classify || opts.window.is_some()).then(|| match mask {
        Some(m) => m.ignored.iter().map(|&i| if i { PixelClass::Ignored } else { PixelClass::Equal }).collect(),
        None => vec![PixelClass::Equal; width * height],
    });
    // Bands of rows, several per thread so that an uneven image still balances.
    let rows_per_band = height.div_ceil(rayon::current_num_threads() * 4).max(1);
    let bands = split(image.as_deref_mut(), rows_per_band * width * 4)
        .zip(split(classes.as_deref_mut(), rows_per_band * width))
        .enumerate()
        .take(height.div_ceil(rows_per_band))
        .collect::<Vec<_>>();
    let totals = bands
        .into_par_iter()
        .map_init(
            || Memo::new(opts.threshold),
            |memo, (band, (image, classes))| {
                let rows = band * rows_per_band..((band + 1) * rows_per_band).min(height);
                scan.rows(memo, rows, image, classes)
            },
        )
        .reduce(Tally::default, Tally::add);

    if let Some(classes) = classes.as_mut().filter(|_| opts.classify) {
        mark_within(classes, a.as_raw(), b.as_raw());
    }
    let ignored = mask.map_or(0, |m| m.ignored.iter().filter(|&&i| i).count() as u64);
    let compared = (width * height) as u64 - ignored;
    let window_max = opts.window.map(|n| match (&classes, totals.mismatched) {
        (_, 0) => 0,
        (Some(classes), _) => window::max_count(classes, width, height, n as usize),
        (None, _) => unreachable!("classes are kept when a window is asked for"),
    });
    Ok(DiffResult {
        mismatched: totals.mismatched,
        total: (width * height) as u64,
        ignored,
        anti_aliased: totals.anti_aliased,
        max_abs: totals.max_abs,
        mean_abs: if compared == 0 { 0.0 } else { totals.sum_abs as f64 / (4 * compared) as f64 },
        window_max,
        diff_image: image.map(|px| RgbaImage::from_raw(a.width(), a.height(), px).expect("buffer sized to the image")),
        classes: classes.filter(|_| opts.classify),
    })
}

/// Marks as within the threshold the pixels that differ but the scan neither counted,
/// excused nor ignored (still [`PixelClass::Equal`]).
fn mark_within(classes: &mut [PixelClass], a: &[u8], b: &[u8]) {
    let pixels = a.as_chunks::<4>().0.iter().zip(b.as_chunks::<4>().0);
    for (c, (p, q)) in classes.iter_mut().zip(pixels) {
        if *c == PixelClass::Equal && p != q {
            *c = PixelClass::Within;
        }
    }
}

/// `buf` cut into pieces of `len` (the last one shorter), or an endless run of `None`
/// when there is no buffer.
fn split<T>(buf: Option<&mut [T]>, len: usize) -> Box<dyn Iterator<Item = Option<&mut [T]>> + '_> {
    match buf {
        Some(buf) => Box::new(buf.chunks_mut(len.max(1)).map(Some)),
        None => Box::new(std::iter::repeat_with(|| None)),
    }
}

/// Counts from a band of rows; added up over the bands.
#[derive(Clone, Copy, Default)]
struct Tally {
    mismatched: u64,
    anti_aliased: u64,
    max_abs: u8,
    sum_abs: u64,
}

impl Tally {
    fn add(self, o: Tally) -> Tally {
        Tally {
            mismatched: self.mismatched + o.mismatched,
            anti_aliased: self.anti_aliased + o.anti_aliased,
            max_abs: self.max_abs.max(o.max_abs),
            sum_abs: self.sum_abs + o.sum_abs,
        }
    }
}

/// Everything a band needs, shared read-only between threads.
struct Scan<'a> {
    a: View<'a>,
    b: View<'a>,
    tables: &'a Tables,
    opts: &'a DiffOptions,
    mask: Option<&'a [bool]>,
}

impl Scan<'_> {
    /// Compares the pixels of `rows` (pixelmatch 8.0.0, index.js, the main loop of
    /// `pixelmatch`), drawing into `image` (those rows of the diff image) and marking
    /// the pixels it counts or excuses in `classes` (those rows of the classes, which
    /// start as equal or ignored).
    fn rows(
        &self,
        memo: &mut Memo,
        rows: std::ops::Range<usize>,
        mut image: Option<&mut [u8]>,
        mut classes: Option<&mut [PixelClass]>,
    ) -> Tally {
        let opts = self.opts;
        let width = self.a.width;
        let first = rows.start * width;
        let draw_grey = image.is_some() && !opts.diff_mask;
        let mut t = Tally::default();
        let mut aa = AaGate { tests: 0, flat: None, rows: rows.clone() };
        // Rows left before the memo is tried again, after one where it rarely helped.
        let mut memo_rest = 0;
        memo.enabled = true;
        for y in rows {
            let row = y * width * 4..(y + 1) * width * 4;
            let (row_a, row_b) = (&self.a.px[row.clone()], &self.b.px[row]);
            let (pixels_a, pixels_b) = (row_a.as_chunks::<4>().0, row_b.as_chunks::<4>().0);
            // Equal and ignored pixels are drawn as matching: draw every pixel so, and
            // the ones that differ over it below.
            if let Some(image) = image.as_deref_mut().filter(|_| draw_grey) {
                let out = &mut image[4 * (y * width - first)..4 * ((y + 1) * width - first)];
                // Runs of one colour are common: compute each grey once per run.
                let mut last = ([0, 0, 0, 0], grey(opts.alpha, [0, 0, 0, 0]));
                for (o, &p) in out.as_chunks_mut::<4>().0.iter_mut().zip(pixels_a) {
                    if p != last.0 {
                        last = (p, grey(opts.alpha, p));
                    }
                    *o = [last.1, last.1, last.1, 255];
                }
            }
            // Most rows of two renders of one scene are equal: nothing to count.
            if row_a == row_b {
                continue;
            }
            let ignored_row = self.mask.map(|m| &m[y * width..(y + 1) * width]);
            match ignored_row {
                None => {
                    let (max, sum) = abs_diff_stats(row_a, row_b);
                    t.max_abs = t.max_abs.max(max);
                    t.sum_abs += sum;
                }
                Some(ignored) => {
                    for ((p, q), _) in pixels_a.iter().zip(pixels_b).zip(ignored).filter(|(_, &i)| !i) {
                        let (max, sum) = abs_diff_stats(p, q);
                        t.max_abs = t.max_abs.max(max);
                        t.sum_abs += sum;
                    }
                }
            }
            memo.misses = 0;
            let mut visited = 0;
            // 64 pixels at a time: a bit for each that differs and is not ignored,
            // then a visit of the set bits. Which pixels differ is as good as random,
            // so a branch per pixel would mostly be mispredicted.
            for (start, (chunk_a, chunk_b)) in (0..).step_by(64).zip(pixels_a.chunks(64).zip(pixels_b.chunks(64))) {
                let mut bits = chunk_a
                    .iter()
                    .zip(chunk_b)
                    .enumerate()
                    .fold(0u64, |bits, (k, (p, q))| bits | (u64::from(p != q) << k));
                if let Some(ignored) = ignored_row {
                    let chunk = &ignored[start..start + chunk_a.len()];
                    bits &= !chunk.iter().enumerate().fold(0u64, |bits, (k, &i)| bits | (u64::from(i) << k));
                }
                visited += bits.count_ones();
                while bits != 0 {
                    let x = start + bits.trailing_zeros() as usize;
                    bits &= bits - 1;
                    self.pixel(memo, &mut aa, &mut t, x, y, first, image.as_deref_mut(), classes.as_deref_mut());
                }
            }
            // Fewer than 1 in 8 found in the memo: rest it for 16 rows (a hit saves
            // ~5× its cost, a miss adds ~30%).
            if memo.enabled && visited >= 64 && memo.misses * 8 > visited * 7 {
                (memo.enabled, memo_rest) = (false, 16);
            } else if !memo.enabled {
                memo_rest -= 1;
                memo.enabled = memo_rest == 0;
            }
        }
        t
    }

    /// One pixel that differs and is not ignored: counted, excused or within the
    /// threshold.
    #[inline]
    #[allow(clippy::too_many_arguments)]
    fn pixel(
        &self,
        memo: &mut Memo,
        aa: &mut AaGate,
        t: &mut Tally,
        x: usize,
        y: usize,
        first: usize,
        image: Option<&mut [u8]>,
        classes: Option<&mut [PixelClass]>,
    ) {
        let opts = self.opts;
        let i = y * self.a.width + x;
        let (p, q) = (self.a.rgba(i), self.b.rgba(i));
        // Within the threshold: marked after the scan (`mark_within`), so that this,
        // the common case, costs nothing more without classes.
        let Some(change) = self.tables.delta(memo, p, q, i, opts.checkerboard) else {
            return;
        };
        let excused = !opts.include_aa && self.antialiased(aa, x, y);
        if excused {
            t.anti_aliased += 1;
            if let Some(c) = classes {
                c[i - first] = PixelClass::AntiAliased;
            }
            if !opts.diff_mask {
                draw_pixel(image, i - first, opts.aa_color);
            }
        } else {
            t.mismatched += 1;
            if let Some(c) = classes {
                c[i - first] = PixelClass::Mismatched;
            }
            let colour = match change {
                Change::Lighter => opts.diff_color,
                Change::Darker => opts.diff_color_alt.unwrap_or(opts.diff_color),
            };
            draw_pixel(image, i - first, colour);
        }
    }
}

/// The anti-aliasing test of a band: after enough tests, a map of the pixels that
/// can make a neighbour anti-aliased lets most of the others skip it.
struct AaGate {
    tests: usize,
    flat: Option<FlatMap>,
    /// The band's rows.
    rows: std::ops::Range<usize>,
}

impl Scan<'_> {
    /// Whether (x, y) is anti-aliasing in either image (pixelmatch 8.0.0, index.js:
    /// `antialiased(img1, …) || antialiased(img2, …)`).
    fn antialiased(&self, aa: &mut AaGate, x: usize, y: usize) -> bool {
        aa.tests += 1;
        // Building the map costs about as much as 1 test in 16 pixels of the band.
        if aa.flat.is_none() && aa.tests > aa.rows.len() * self.a.width / 16 {
            let rows = aa.rows.start.saturating_sub(1)..(aa.rows.end + 1).min(self.a.height);
            aa.flat = Some(FlatMap::new(&self.a, &self.b, rows));
        }
        if aa.flat.as_ref().is_some_and(|f| !f.any_around(x, y)) {
            return false;
        }
        antialias::antialiased(&self.a, x, y, &self.a, &self.b)
            || antialias::antialiased(&self.b, x, y, &self.a, &self.b)
    }
}

/// The largest and the sum of the absolute differences of `a` and `b`, byte by byte
/// (a loop the compiler vectorizes).
fn abs_diff_stats(a: &[u8], b: &[u8]) -> (u8, u64) {
    let (mut max, mut sum) = (0u8, 0u64);
    // u32 sums of at most 2^16 bytes cannot overflow.
    for (a, b) in a.chunks(1 << 16).zip(b.chunks(1 << 16)) {
        let mut part = 0u32;
        for (&x, &y) in a.iter().zip(b) {
            let d = x.abs_diff(y);
            max = max.max(d);
            part += d as u32;
        }
        sum += part as u64;
    }
    (max, sum)
}

/// An opaque pixel of the diff image (pixelmatch 8.0.0, index.js, `drawPixel`).
#[inline]
fn draw_pixel(image: Option<&mut [u8]>, i: usize, [r, g, b]: [u8; 3]) {
    if let Some(image) = image {
        image[4 * i..4 * i + 4].copy_from_slice(&[r, g, b, 255]);
    }
}

/// The grey of a matching pixel: its Rec.601 luma, blended with white by `alpha` ×
/// its own alpha (pixelmatch 8.0.0, index.js, `drawGrayPixel`). The value is stored
/// into a byte array as JavaScript does it for a `Uint8Array` (pngjs' buffer):
/// truncated.
#[inline]
fn grey(alpha: f64, [r, g, b, a]: [u8; 4]) -> u8 {
    let luma = r as f64 * 0.29889531 + g as f64 * 0.58662247 + b as f64 * 0.11448223;
    // In [0, 255.0000026] for alpha in [0, 1]; `as` truncates like ToUint8 there.
    (255.0 + (luma - 255.0) * alpha * a as f64 / 255.0) as u8
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The count by the plain definition: every pixel through the colour distance
    /// with no memo, and no anti-aliasing test.
    fn plain_count(a: &RgbaImage, b: &RgbaImage, threshold: f64) -> u64 {
        let mut memo = Memo::new(threshold);
        memo.enabled = false;
        let pixels = a.pixels().zip(b.pixels()).enumerate();
        pixels.filter(|(i, (p, q))| p != q && TABLES.delta(&mut memo, p.0, q.0, *i, true).is_some()).count() as u64
    }

    #[test]
    fn each_pixel_is_classified_as_counted_and_drawn() {
        // 4x1: equal, 3 levels apart (within 0.1), black vs white (mismatched), and a
        // masked pixel that differs.
        let a = RgbaImage::from_pixel(4, 1, image::Rgba([100, 100, 100, 255]));
        let mut b = a.clone();
        b.put_pixel(1, 0, image::Rgba([103, 100, 100, 255]));
        b.put_pixel(2, 0, image::Rgba([255, 255, 255, 255]));
        b.put_pixel(3, 0, image::Rgba([0, 0, 0, 255]));
        let mask = IgnoreMask::from_fn(4, 1, |x, _| x == 3);
        let classify = DiffOptions { classify: true, ..DiffOptions::default() };
        let r = diff(&a, &b, &classify, Some(&mask)).unwrap();
        use PixelClass::*;
        assert_eq!(r.classes.as_deref(), Some(&[Equal, Within, Mismatched, Ignored][..]));
        assert_eq!(diff(&a, &b, &DiffOptions::default(), Some(&mask)).unwrap().classes, None, "only when asked");

        // Noise with some transparency above, flat bands with one-pixel ramps between
        // them below (which look anti-aliased when the ramp changes), and a mask,
        // anti-aliasing excused or not: the classes add up to the counts, and the rest
        // of the result is the same.
        let mut rng = fastrand::Rng::with_seed(11);
        let mut picture = |ramp: u8| {
            RgbaImage::from_fn(96, 64, |x, y| match (y < 32, x % 16) {
                (true, _) => {
                    let v = rng.u8(..4) * 60;
                    image::Rgba([v, v, rng.u8(..4) * 60, if rng.u8(..) < 30 { rng.u8(..) } else { 255 }])
                }
                (false, 7 | 15) => image::Rgba([ramp, ramp, ramp, 255]),
                (false, x) => {
                    if x < 7 {
                        image::Rgba([0, 0, 0, 255])
                    } else {
                        image::Rgba([255, 255, 255, 255])
                    }
                }
            })
        };
        let (a, b) = (picture(128), picture(40));
        let mask = IgnoreMask::from_fn(96, 64, |x, y| (x + y) % 7 == 0);
        for include_aa in [false, true] {
            let plain = DiffOptions { include_aa, window: Some(5), diff_image: true, ..DiffOptions::default() };
            let with = diff(&a, &b, &DiffOptions { classify: true, ..plain.clone() }, Some(&mask)).unwrap();
            let classes = with.classes.clone().unwrap();
            let count = |c: PixelClass| classes.iter().filter(|&&k| k == c).count() as u64;
            assert_eq!(count(Mismatched), with.mismatched);
            assert_eq!(count(AntiAliased), with.anti_aliased);
            assert_eq!(count(Ignored), with.ignored);
            assert!(with.mismatched > 500 && count(Within) > 100 && count(Equal) > 100, "{with:?}");
            assert_eq!(with.anti_aliased > 0, !include_aa);
            assert_eq!(DiffResult { classes: None, ..with.clone() }, diff(&a, &b, &plain, Some(&mask)).unwrap());
            // With the default colours the diff image draws exactly the matching and
            // ignored pixels grey.
            let image = with.diff_image.unwrap();
            for (p, c) in image.pixels().zip(&classes) {
                assert_eq!(p[0] == p[1] && p[1] == p[2], matches!(c, Equal | Within | Ignored), "{p:?} {c:?}");
            }
        }
    }

    #[test]
    fn memo_on_or_resting_the_count_is_the_same() {
        // Noise rows of 512: the memo finds almost nothing and rests; a copy of a few
        // colours: it finds almost everything. Both against the plain count, with some
        // semi-transparent pixels, which never go through the memo.
        let mut rng = fastrand::Rng::with_seed(5);
        let mut noise = |levels: u8| {
            RgbaImage::from_fn(512, 48, |_, _| {
                let alpha = if rng.u8(..) < 20 { rng.u8(..) } else { 255 };
                image::Rgba([rng.u8(..levels), rng.u8(..levels), rng.u8(..levels), alpha])
            })
        };
        for levels in [255, 4] {
            let (a, b) = (noise(levels), noise(levels));
            for threshold in [0.05, 0.3] {
                let opts = DiffOptions { threshold, include_aa: true, ..DiffOptions::default() };
                let r = diff(&a, &b, &opts, None).unwrap();
                assert_eq!(r.mismatched, plain_count(&a, &b, threshold), "levels {levels}, threshold {threshold}");
                assert!(r.mismatched > 1000 && r.mismatched < 512 * 48, "{}", r.mismatched);
            }
        }
    }
}
