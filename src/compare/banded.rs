//! `compare` in bounded memory: the image in bands of whole rows, each band
//! rendered on the GPU ([`Renderer::stream_rows`]), traced by the reference
//! ([`reference::render_row_bands`]), measured ([`PairSums`]) and handed to the
//! caller (who streams it into its files), then dropped. Memory is a band's,
//! whatever the image's size.
//!
//! The numbers are those of [`super::compare`] for the same pixels, to the last bit:
//! the sums run over the pixels in the same order, row by row. The pixels are the
//! same on SwiftShader; on lavapipe a band's GPU pixels may differ from the whole
//! frame's by one level in a few pixels in 10⁴ (see [`Renderer::submit_rows`]).
//!
//! Not banded: the error attribution (`ablate`), a truth, and another driver's
//! renders; their comparisons hold whole images ([`super::Comparison`]).

use super::{CompareError, DeviceSummary, PairKind, Timings};
use crate::metrics::{PairMetrics, PairSums, PixelDifference};
use crate::reference::{self, ReferenceError, ReferenceOptions, RowHooks};
use crate::render::{RenderError, Renderer, Variant};
use crate::scene::Scene;
use std::time::Instant;

/// One band of a banded comparison: rows `first_row..first_row + rows`, packed.
#[derive(Clone, Copy, Debug)]
pub struct ComparedBand<'a> {
    /// The band's first row (0: the top).
    pub first_row: u32,
    /// Its rows.
    pub rows: u32,
    /// The surface-local convention's RGBA pixels (alpha: coverage), row by row.
    pub surface_local: &'a [u8],
    /// The eye convention's RGBA pixels.
    pub eye: &'a [u8],
    /// The reference's RGBA8 pixels, as [`crate::reference::Reference::image`] has them.
    pub reference: &'a [u8],
    /// The per-pixel differences of the three pairs, in [`PairKind::ALL`]'s order.
    pub maps: [&'a [PixelDifference]; 3],
}

/// What a banded comparison keeps: the numbers, no image.
#[derive(Clone, Debug)]
pub struct BandedComparison {
    /// The scene compared, as resolved.
    pub scene: Scene,
    /// The device that drew the GPU images.
    pub device: DeviceSummary,
    /// The reference's samples per pixel side.
    pub samples: u32,
    /// Pixels covered by the surface-local image, the eye image and the reference.
    pub covered: [usize; 3],
    /// The three pairs' metrics, in [`PairKind::ALL`]'s order.
    pub pairs: [PairMetrics; 3],
    /// The rows of a band (the last one may be shorter).
    pub band_rows: u32,
    /// Where the time went: `reference_ms` the tracing alone, `metrics_ms` the
    /// measuring and the caller's writing.
    pub timings: Timings,
}

impl BandedComparison {
    /// The metrics of `kind`.
    pub fn metrics(&self, kind: PairKind) -> &PairMetrics {
        let i = PairKind::ALL.iter().position(|&k| k == kind).expect("one of ALL");
        &self.pairs[i]
    }
}

/// Compares `scene` (both conventions on `renderer` and its exact reference) in
/// bands of `band_rows` rows, handing each band to `on_band` top first; stops with
/// [`ReferenceError::Stopped`] once `hooks.stop` says so, and with `on_band`'s
/// first error.
pub fn compare_banded(
    renderer: &mut Renderer,
    scene: &Scene,
    band_rows: u32,
    hooks: &RowHooks<'_>,
    on_band: &mut dyn FnMut(ComparedBand<'_>) -> Result<(), CompareError>,
) -> Result<BandedComparison, CompareError> {
    let assets = renderer.scene_assets(scene).map_err(RenderError::from)?;
    let device = DeviceSummary::from_info(renderer.device_info());
    let width = scene.width as usize;
    let mut sums: [PairSums; 3] = Default::default();
    let mut covered = [0usize; 3];
    let (mut local, mut eye, mut exact) = (Vec::new(), Vec::new(), Vec::new());
    let mut maps: [Vec<PixelDifference>; 3] = Default::default();
    let (mut gpu, mut measuring) = (0.0f64, 0.0f64);
    // `on_band` may fail with anything; the reference's loop passes on its own errors
    // only, so the first one is kept here and the loop told to stop.
    let mut failure: Option<CompareError> = None;
    let start = Instant::now();
    let traced =
        reference::render_row_bands(scene, &assets, &ReferenceOptions::default(), hooks, band_rows, &mut |band| {
            let rows = (band.levels.len() / width.max(1)) as u32;
            let range = band.first_row..band.first_row + rows;
            let t = Instant::now();
            let variants = [(Variant::SURFACE_LOCAL, 0usize), (Variant::EYE, 1)];
            let frames = variants.map(|(v, i)| (scene, v, range.clone(), i));
            let (local, eye) = (&mut local, &mut eye);
            let rendered = renderer.stream_rows(frames, |i, pixels| {
                let out = if i == 0 { &mut *local } else { &mut *eye };
                out.clear();
                (0..pixels.height).for_each(|y| out.extend_from_slice(pixels.row(y)));
                Ok::<_, RenderError>(())
            });
            gpu += t.elapsed().as_secs_f64() * 1e3;
            let t = Instant::now();
            let result = rendered.map_err(CompareError::from).and_then(|()| {
                exact.clear();
                exact.extend_from_slice(&band.rgba());
                maps.iter_mut().for_each(Vec::clear);
                let gpu_pixel = |bytes: &[u8], i: usize| {
                    let p = &bytes[4 * i..4 * i + 4];
                    ([p[0] as f64, p[1] as f64, p[2] as f64], p[3] != 0)
                };
                for i in 0..band.levels.len() {
                    let (l, l_cov) = gpu_pixel(local, i);
                    let (e, e_cov) = gpu_pixel(eye, i);
                    let (r, r_cov) = (band.levels[i], band.coverage[i] > 0.0);
                    covered[0] += l_cov as usize;
                    covered[1] += e_cov as usize;
                    covered[2] += r_cov as usize;
                    maps[0].push(sums[0].add(l, l_cov, r, r_cov));
                    maps[1].push(sums[1].add(e, e_cov, r, r_cov));
                    maps[2].push(sums[2].add(l, l_cov, e, e_cov));
                }
                on_band(ComparedBand {
                    first_row: band.first_row,
                    rows,
                    surface_local: local,
                    eye,
                    reference: &exact,
                    maps: [&maps[0], &maps[1], &maps[2]],
                })
            });
            measuring += t.elapsed().as_secs_f64() * 1e3;
            result.map_err(|e| {
                failure = Some(e);
                ReferenceError::Unsupported { what: "a band that could not be compared".into() }
            })
        });
    if let Some(e) = failure {
        return Err(e);
    }
    traced?;
    let total = start.elapsed().as_secs_f64() * 1e3;
    Ok(BandedComparison {
        scene: scene.clone(),
        device,
        samples: 1,
        covered,
        pairs: sums.map(|s| s.finish()),
        band_rows,
        timings: Timings { gpu_ms: gpu, reference_ms: total - gpu - measuring, metrics_ms: measuring },
    })
}
