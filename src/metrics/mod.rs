//! How far apart two images are, in 8-bit levels, over the pixels both cover.
//!
//! Pure functions on images seen as [`Levels`]: colour levels (`255·c`, f64, so
//! the exact reference keeps its unquantized values) with a coverage mask (the
//! GPU's alpha, the reference's hits). A GPU image and the reference are read
//! where they lie, not converted into a [`LevelImage`] first: the three copies
//! were 20 MB at 512² and 0.64 GB of a 4096² `compare`'s 3.24 GB peak. Where only
//! one of the two images covers a pixel, its colour is not compared at all: such
//! pixels are counted on their own ([`CoverageMismatch`]), never mixed into the
//! errors, because a silhouette that moves by a pixel is a different error
//! (geometry) from a wrong colour (lighting).
//!
//! Definitions (per pair, over the `compared` pixels, those covered in both):
//! - per channel `d = |a − b|` in levels;
//! - `max_abs = max d`, `mean_abs = mean d` and `rmse = √(mean d²)` over every
//!   channel of every compared pixel;
//! - `psnr = 20·log₁₀(255 / rmse)` dB, `None` (JSON `null`) when `rmse = 0`;
//! - `over`: how many compared pixels have their largest channel `d` **above** 1, 2,
//!   4 and 8 levels, and which fraction of the compared pixels that is;
//! - the per-pixel difference map holds that largest channel `d` (what the
//!   heatmaps show), with a histogram over power-of-two bins.

use serde::Serialize;

/// The thresholds of [`PairMetrics::over`], in levels.
pub const THRESHOLDS: [u32; 4] = [1, 2, 4, 8];

/// Why two images cannot be compared.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum MetricsError {
    /// The first image's width and height, then the second's.
    #[error("cannot compare a {0}×{1} image with a {2}×{3} one")]
    Size(u32, u32, u32, u32),
}

/// An image as [`compare`] reads it: its size, and pixel `i` (`row·width + col`)
/// as RGB levels and whether the surface covers it.
pub trait Levels: Sync {
    /// Width and height in pixels.
    fn size(&self) -> (u32, u32);
    /// Pixel `i`'s RGB levels (`255·c`) and coverage. `i < width·height`.
    fn pixel(&self, i: usize) -> ([f64; 3], bool);
}

/// A rendered image: its RGB bytes as levels, covered where alpha is not 0 (the
/// renderer clears alpha to 0 and its shaders write 1).
impl Levels for image::RgbaImage {
    fn size(&self) -> (u32, u32) {
        self.dimensions()
    }

    #[inline]
    fn pixel(&self, i: usize) -> ([f64; 3], bool) {
        let p = &self.as_raw()[4 * i..4 * i + 4];
        ([p[0] as f64, p[1] as f64, p[2] as f64], p[3] != 0)
    }
}

/// The exact reference: its unquantized levels and its coverage.
impl Levels for crate::reference::Reference {
    fn size(&self) -> (u32, u32) {
        (self.width, self.height)
    }

    #[inline]
    fn pixel(&self, i: usize) -> ([f64; 3], bool) {
        (self.levels[i], self.covered[i])
    }
}

impl Levels for LevelImage {
    fn size(&self) -> (u32, u32) {
        (self.width, self.height)
    }

    #[inline]
    fn pixel(&self, i: usize) -> ([f64; 3], bool) {
        (self.levels[i], self.covered[i])
    }
}

/// An image as colour levels with a coverage mask, held: what the attribution's
/// steps and a rounded reference are. Pixel `(col, row)` is entry
/// `row·width + col`.
#[derive(Clone, Debug, PartialEq)]
pub struct LevelImage {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// RGB in levels, `255·c`.
    pub levels: Vec<[f64; 3]>,
    /// Whether the surface covers the pixel.
    pub covered: Vec<bool>,
}

impl LevelImage {
    /// A rendered image: its RGB bytes as levels, covered where alpha is not 0 (the
    /// renderer clears alpha to 0 and its shaders write 1).
    pub fn from_rgba(image: &image::RgbaImage) -> LevelImage {
        let (levels, covered) = (0..image.width() as usize * image.height() as usize).map(|i| image.pixel(i)).unzip();
        LevelImage { width: image.width(), height: image.height(), levels, covered }
    }

    /// The exact reference: its unquantized levels and its coverage.
    pub fn from_reference(reference: &crate::reference::Reference) -> LevelImage {
        LevelImage {
            width: reference.width,
            height: reference.height,
            levels: reference.levels.clone(),
            covered: reference.covered.clone(),
        }
    }

    /// The reference as an 8-bit image would hold it (each level rounded as a UNORM8
    /// write rounds), with its coverage.
    pub fn quantized(&self) -> LevelImage {
        LevelImage {
            levels: self.levels.iter().map(|l| l.map(|v| crate::reference::quantize_level(v) as f64)).collect(),
            ..self.clone()
        }
    }

    /// How many pixels are covered.
    pub fn covered_count(&self) -> usize {
        self.covered.iter().filter(|&&c| c).count()
    }
}

/// One row of [`PairMetrics::over`].
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Over {
    /// The threshold, in levels.
    pub levels: u32,
    /// Compared pixels whose largest channel difference is above it.
    pub count: usize,
    /// `count / compared` (0 when nothing is compared).
    pub fraction: f64,
}

/// Pixels covered in one image of a pair only.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize)]
pub struct CoverageMismatch {
    /// Covered in the first image only.
    pub first_only: usize,
    /// Covered in the second image only.
    pub second_only: usize,
    /// `first_only + second_only`.
    pub total: usize,
}

/// One bin of the histogram of per-pixel differences: `from ≤ d < to` levels.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Bin {
    /// The bin's lower edge, in levels (inclusive).
    pub from: f64,
    /// Its upper edge (exclusive, except 256 for the last bin).
    pub to: f64,
    /// Compared pixels in the bin.
    pub count: usize,
}

/// How far apart two images are; see the module notes for the definitions.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PairMetrics {
    /// Pixels covered in both images: the ones whose colours are compared.
    pub compared: usize,
    /// The largest channel difference, in levels (0 when nothing is compared).
    pub max_abs: f64,
    /// The mean channel difference, in levels.
    pub mean_abs: f64,
    /// The root mean square channel difference, in levels.
    pub rmse: f64,
    /// dB; `None` when the images are identical on the compared pixels.
    pub psnr: Option<f64>,
    /// Above 1, 2, 4 and 8 levels.
    pub over: Vec<Over>,
    /// Pixels covered in one image only (not in the errors above).
    pub coverage_mismatch: CoverageMismatch,
    /// Per-pixel largest channel difference, in bins `[0, 1), [1, 2), [2, 4), …,
    /// [128, 256]`.
    pub histogram: Vec<Bin>,
}

impl PairMetrics {
    /// The `over` row of `levels`, if it is one of [`THRESHOLDS`].
    pub fn over(&self, levels: u32) -> Option<&Over> {
        self.over.iter().find(|o| o.levels == levels)
    }
}

/// What a pixel of a [`DifferenceMap`] holds.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum PixelDifference {
    /// Covered in neither image.
    Outside,
    /// Covered in one image only.
    Mismatch,
    /// Covered in both: the largest channel difference, in levels.
    Value(f64),
}

/// The per-pixel difference of a pair, for heatmaps.
#[derive(Clone, Debug, PartialEq)]
pub struct DifferenceMap {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// Pixel `(col, row)` at `row·width + col`.
    pub pixels: Vec<PixelDifference>,
}

impl DifferenceMap {
    /// The largest value (0 when no pixel is compared).
    pub fn max(&self) -> f64 {
        self.pixels.iter().fold(0.0, |m, p| if let PixelDifference::Value(v) = p { m.max(*v) } else { m })
    }
}

/// A pair compared: its metrics and its difference map.
#[derive(Clone, Debug, PartialEq)]
pub struct Pair {
    /// The errors over the compared pixels.
    pub metrics: PairMetrics,
    /// The per-pixel largest channel difference, for the heatmap.
    pub map: DifferenceMap,
}

/// The bin edges of the histogram, in levels: 0, 1, 2, 4, …, 128, 256.
pub const HISTOGRAM_EDGES: [f64; 10] = [0.0, 1.0, 2.0, 4.0, 8.0, 16.0, 32.0, 64.0, 128.0, 256.0];

fn check_size(a: &(impl Levels + ?Sized), b: &(impl Levels + ?Sized)) -> Result<(u32, u32), MetricsError> {
    let ((aw, ah), (bw, bh)) = (a.size(), b.size());
    if (aw, ah) != (bw, bh) {
        return Err(MetricsError::Size(aw, ah, bw, bh));
    }
    Ok((aw, ah))
}

/// Compares `a` with `b` (the pair is "a vs b": `first_only` counts pixels only `a`
/// covers).
pub fn compare(a: &(impl Levels + ?Sized), b: &(impl Levels + ?Sized)) -> Result<Pair, MetricsError> {
    let (width, height) = check_size(a, b)?;
    let mut sums = PairSums::default();
    let pixels = (0..width as usize * height as usize)
        .map(|i| {
            let ((la, ca), (lb, cb)) = (a.pixel(i), b.pixel(i));
            sums.add(la, ca, lb, cb)
        })
        .collect();
    Ok(Pair { metrics: sums.finish(), map: DifferenceMap { width, height, pixels } })
}

/// A pair's metrics accumulated pixel by pixel, so that an image too large to hold
/// whole is measured band by band: pixels added in the same order (row by row, top
/// first) give the same metrics as [`compare`], to the last bit (the sums are
/// accumulated in that order either way).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct PairSums {
    compared: usize,
    max_abs: f64,
    sum: f64,
    sum_sq: f64,
    over: [usize; THRESHOLDS.len()],
    histogram: [usize; HISTOGRAM_EDGES.len() - 1],
    mismatch: CoverageMismatch,
}

impl PairSums {
    /// Adds one pixel of each image (its levels and coverage) and returns its
    /// difference, as the difference map holds it.
    #[inline]
    pub fn add(&mut self, a: [f64; 3], a_covered: bool, b: [f64; 3], b_covered: bool) -> PixelDifference {
        match (a_covered, b_covered) {
            (false, false) => PixelDifference::Outside,
            (true, false) => {
                self.mismatch.first_only += 1;
                PixelDifference::Mismatch
            }
            (false, true) => {
                self.mismatch.second_only += 1;
                PixelDifference::Mismatch
            }
            (true, true) => {
                self.compared += 1;
                let mut largest = 0.0f64;
                for c in 0..3 {
                    let d = (a[c] - b[c]).abs();
                    largest = largest.max(d);
                    self.sum += d;
                    self.sum_sq += d * d;
                }
                self.max_abs = self.max_abs.max(largest);
                for (count, &t) in self.over.iter_mut().zip(&THRESHOLDS) {
                    *count += (largest > t as f64) as usize;
                }
                let last = self.histogram.len() - 1;
                let bin = HISTOGRAM_EDGES[1..].iter().position(|&edge| largest < edge).unwrap_or(last);
                self.histogram[bin] += 1;
                PixelDifference::Value(largest)
            }
        }
    }

    /// The metrics of the pixels added.
    pub fn finish(&self) -> PairMetrics {
        let compared = self.compared;
        let mut mismatch = self.mismatch.clone();
        mismatch.total = mismatch.first_only + mismatch.second_only;
        let samples = 3.0 * compared as f64;
        let (mean_abs, rmse) =
            if compared == 0 { (0.0, 0.0) } else { (self.sum / samples, (self.sum_sq / samples).sqrt()) };
        let fraction = |count: usize| if compared == 0 { 0.0 } else { count as f64 / compared as f64 };
        PairMetrics {
            compared,
            max_abs: self.max_abs,
            mean_abs,
            rmse,
            psnr: (rmse > 0.0).then(|| 20.0 * (255.0 / rmse).log10()),
            over: THRESHOLDS
                .iter()
                .zip(self.over)
                .map(|(&levels, count)| Over { levels, count, fraction: fraction(count) })
                .collect(),
            coverage_mismatch: mismatch,
            histogram: HISTOGRAM_EDGES
                .windows(2)
                .zip(self.histogram)
                .map(|(edges, count)| Bin { from: edges[0], to: edges[1], count })
                .collect(),
        }
    }
}

/// The mean absolute channel difference of `a` and `b` over the pixels where
/// `mask` is true (whatever their own coverage), and how many those are.
pub fn mean_abs_where(a: &LevelImage, b: &LevelImage, mask: &[bool]) -> Result<(f64, usize), MetricsError> {
    check_size(a, b)?;
    let (mut sum, mut count) = (0.0, 0usize);
    for ((la, lb), _) in a.levels.iter().zip(&b.levels).zip(mask).filter(|(_, &m)| m) {
        count += 1;
        sum += (0..3).map(|c| (la[c] - lb[c]).abs()).sum::<f64>();
    }
    Ok((if count == 0 { 0.0 } else { sum / (3.0 * count as f64) }, count))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A 4×1 image from (RGB levels, covered) per pixel.
    fn image(pixels: [([f64; 3], bool); 4]) -> LevelImage {
        LevelImage {
            width: 4,
            height: 1,
            levels: pixels.iter().map(|p| p.0).collect(),
            covered: pixels.iter().map(|p| p.1).collect(),
        }
    }

    #[test]
    fn metrics_by_hand_over_the_pixels_both_cover() {
        // Pixel 0: d = (0, 3, 0); pixel 1: d = (1.5, 0, 0); pixel 2 covered by `a`
        // only (its 200-level difference must not count); pixel 3 by neither.
        let a = image([([10.0, 13.0, 0.0], true), ([1.5, 0.0, 0.0], true), ([200.0; 3], true), ([0.0; 3], false)]);
        let b = image([([10.0, 10.0, 0.0], true), ([0.0, 0.0, 0.0], true), ([0.0; 3], false), ([9.0; 3], false)]);
        let pair = compare(&a, &b).unwrap();
        let m = &pair.metrics;
        assert_eq!(m.compared, 2);
        assert_eq!(m.max_abs, 3.0);
        // Six channel differences: 0, 3, 0, 1.5, 0, 0.
        assert!((m.mean_abs - 4.5 / 6.0).abs() < 1e-12, "{}", m.mean_abs);
        let rmse = ((9.0 + 2.25) / 6.0f64).sqrt();
        assert!((m.rmse - rmse).abs() < 1e-12);
        assert!((m.psnr.unwrap() - 20.0 * (255.0 / rmse).log10()).abs() < 1e-9);
        // Largest channel per pixel: 3 and 1.5; "above" is strict.
        let over: Vec<_> = m.over.iter().map(|o| (o.levels, o.count, o.fraction)).collect();
        assert_eq!(over, [(1, 2, 1.0), (2, 1, 0.5), (4, 0, 0.0), (8, 0, 0.0)]);
        assert_eq!(m.coverage_mismatch, CoverageMismatch { first_only: 1, second_only: 0, total: 1 });
        assert_eq!(m.histogram.iter().map(|b| b.count).collect::<Vec<_>>(), [0, 1, 1, 0, 0, 0, 0, 0, 0]);
        assert_eq!(
            pair.map.pixels,
            [
                PixelDifference::Value(3.0),
                PixelDifference::Value(1.5),
                PixelDifference::Mismatch,
                PixelDifference::Outside
            ]
        );
        assert_eq!(pair.map.max(), 3.0);
        // The other way round: the same numbers, the mismatch on the other side.
        let back = compare(&b, &a).unwrap().metrics;
        assert_eq!((back.mean_abs, back.max_abs), (m.mean_abs, m.max_abs));
        assert_eq!(back.coverage_mismatch, CoverageMismatch { first_only: 0, second_only: 1, total: 1 });
    }

    #[test]
    fn identical_images_have_no_psnr_and_nothing_compared_is_all_zero() {
        let a = image([([1.0; 3], true), ([2.0; 3], true), ([3.0; 3], false), ([4.0; 3], false)]);
        let m = compare(&a, &a).unwrap().metrics;
        assert_eq!((m.compared, m.max_abs, m.mean_abs, m.rmse, m.psnr), (2, 0.0, 0.0, 0.0, None));
        let none = image([([0.0; 3], false); 4]);
        let m = compare(&a, &none).unwrap().metrics;
        assert_eq!((m.compared, m.mean_abs, m.coverage_mismatch.total), (0, 0.0, 2));
        assert!(m.over.iter().all(|o| o.count == 0 && o.fraction == 0.0));
    }

    #[test]
    fn a_255_level_difference_lands_in_the_last_bin_and_sizes_must_match() {
        let a = image([([255.0; 3], true), ([0.0; 3], true), ([0.0; 3], true), ([0.0; 3], true)]);
        let b = image([([0.0; 3], true), ([0.0; 3], true), ([0.0; 3], true), ([0.0; 3], true)]);
        let m = compare(&a, &b).unwrap().metrics;
        assert_eq!(m.histogram.last().unwrap().count, 1);
        assert_eq!(m.histogram[0].count, 3);
        assert!((m.psnr.unwrap() - 20.0 * (255.0f64 / (255.0f64.powi(2) / 4.0).sqrt()).log10()).abs() < 1e-9);
        let wide = LevelImage { width: 2, height: 2, ..a.clone() };
        assert_eq!(compare(&a, &wide).unwrap_err().to_string(), "cannot compare a 4×1 image with a 2×2 one");
    }

    #[test]
    fn rgba_alpha_is_coverage_and_the_reference_rounds_like_unorm8() {
        let mut img = image::RgbaImage::new(2, 1);
        img.put_pixel(0, 0, image::Rgba([1, 2, 3, 255]));
        img.put_pixel(1, 0, image::Rgba([9, 9, 9, 0]));
        let l = LevelImage::from_rgba(&img);
        assert_eq!(l.levels, [[1.0, 2.0, 3.0], [9.0; 3]]);
        assert_eq!((l.covered.clone(), l.covered_count()), (vec![true, false], 1));
        let exact = LevelImage { levels: vec![[0.49, 0.5, 254.6], [300.0, -2.0, 7.5]], ..l };
        assert_eq!(exact.quantized().levels, [[0.0, 1.0, 255.0], [255.0, 0.0, 8.0]]);
    }

    #[test]
    fn an_rgba_image_read_in_place_compares_as_its_level_image() {
        // Pixel 0 differs by (4, 0, 1), pixel 1 is covered by `a` only (alpha 0 in
        // `b`), pixel 2 by neither: the same metrics and map either way.
        let a = image::RgbaImage::from_raw(3, 1, vec![10, 20, 30, 255, 5, 5, 5, 255, 0, 0, 0, 0]).unwrap();
        let b = image::RgbaImage::from_raw(3, 1, vec![14, 20, 29, 255, 5, 5, 5, 0, 1, 1, 1, 0]).unwrap();
        let in_place = compare(&a, &b).unwrap();
        assert_eq!(in_place, compare(&LevelImage::from_rgba(&a), &LevelImage::from_rgba(&b)).unwrap());
        assert_eq!(
            in_place.map.pixels,
            [PixelDifference::Value(4.0), PixelDifference::Mismatch, PixelDifference::Outside]
        );
        assert_eq!((in_place.metrics.compared, in_place.metrics.coverage_mismatch.first_only), (1, 1));
        assert!((in_place.metrics.mean_abs - 5.0 / 3.0).abs() < 1e-12);
        let small = image::RgbaImage::new(1, 1);
        assert_eq!(compare(&a, &small).unwrap_err(), MetricsError::Size(3, 1, 1, 1));
    }

    #[test]
    fn mean_abs_where_uses_the_mask_not_the_coverage() {
        let a = image([([3.0; 3], true), ([6.0; 3], false), ([0.0; 3], true), ([0.0; 3], true)]);
        let b = image([([0.0; 3], true); 4]);
        assert_eq!(mean_abs_where(&a, &b, &[true, true, false, false]).unwrap(), (4.5, 2));
        assert_eq!(mean_abs_where(&a, &b, &[false; 4]).unwrap(), (0.0, 0));
    }
}
