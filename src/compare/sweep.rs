//! `sweep`: [`compare`](super::compare) over a [`Grid`] of `--set`-style overrides
//! with one renderer, keeping each point's metrics (not its images).

use super::banded::{BandedComparison, ComparedBand};
use super::{Ablation, CompareError, CompareOptions, Comparison, DeviceSummary, PairKind};
use crate::metrics::PairMetrics;
use crate::reference::RowHooks;
use crate::render::Renderer;
use crate::scene::grid::Grid;
use crate::scene::{Scene, SceneError};
use std::time::Instant;

/// Why a sweep stopped.
#[derive(Debug, thiserror::Error)]
pub enum SweepError {
    /// A point's overrides do not make a valid scene.
    #[error("grid point {point} ({overrides}): {source}")]
    Scene {
        /// The point's index in the grid (row-major).
        point: usize,
        /// Its overrides, `key=value` joined by spaces.
        overrides: String,
        /// What is wrong with the scene.
        #[source]
        source: SceneError,
    },
    /// A point's scene could not be compared.
    #[error("grid point {point} ({overrides}): {source}")]
    Compare {
        /// The point's index in the grid (row-major).
        point: usize,
        /// Its overrides, `key=value` joined by spaces.
        overrides: String,
        /// Why the comparison failed.
        #[source]
        source: CompareError,
    },
}

/// One grid point compared.
#[derive(Clone, Debug, PartialEq)]
pub struct SweepPoint {
    /// Its index in the grid (row-major).
    pub index: usize,
    /// Its value on each axis, as given.
    pub values: Vec<String>,
    /// Its scene: the base with the point's overrides.
    pub scene: Scene,
    /// The three pairs' metrics, in [`PairKind::ALL`] order.
    pub metrics: Vec<PairMetrics>,
    /// The attribution (without its images), with `ablate`.
    pub ablation: Option<Ablation>,
    /// Milliseconds this point took.
    pub ms: f64,
}

impl SweepPoint {
    /// The metrics of `kind`.
    pub fn pair(&self, kind: PairKind) -> &PairMetrics {
        &self.metrics[PairKind::ALL.iter().position(|&k| k == kind).expect("every kind")]
    }
}

/// A finished sweep.
#[derive(Clone, Debug, PartialEq)]
pub struct Sweep {
    /// The axes swept.
    pub grid: Grid,
    /// Every point, in grid order.
    pub points: Vec<SweepPoint>,
    /// The device that drew the GPU images.
    pub device: DeviceSummary,
    /// The base scene's size (the first point's, unless the grid varies it).
    pub width: u32,
    /// The base scene's height, as `width`.
    pub height: u32,
}

/// A point's comparison, as [`sweep`] hands it over.
#[derive(Clone, Copy, Debug)]
pub enum PointComparison<'a> {
    /// With its whole images.
    Whole(&'a Comparison),
    /// Compared in bands ([`super::banded`]): its bands went to the sweep's `on_band`.
    Banded(&'a BandedComparison),
}

/// How [`sweep`] compares each point, and where a banded point's bands go.
pub struct PointBands<'a> {
    /// The rows of a band for a point to compare in bands (its whole images would
    /// not fit), `None` for one to compare whole.
    pub rows: &'a dyn Fn(&Scene) -> Option<u32>,
    /// Each band of a banded point, top first.
    pub on_band: &'a mut dyn FnMut(&Scene, ComparedBand<'_>) -> Result<(), CompareError>,
}

/// Compares every point of `grid` (the scene `text` from `origin` with
/// `base_overrides`, then the point's), in order, handing each to `each` as it
/// finishes, with its comparison (for progress and the point's images; an error
/// from it stops the sweep): whole, or in bands where `bands.rows` says so. The
/// sweep keeps the metrics, not the images.
#[allow(clippy::too_many_arguments)]
pub fn sweep<E, F>(
    renderer: &mut Renderer,
    text: &str,
    origin: &str,
    base_overrides: &[String],
    grid: &Grid,
    options: &CompareOptions,
    bands: PointBands<'_>,
    mut each: F,
) -> Result<Sweep, E>
where
    E: From<SweepError>,
    F: FnMut(&SweepPoint, PointComparison<'_>, usize) -> Result<(), E>,
{
    let PointBands { rows: band_rows, on_band } = bands;
    let mut points = Vec::with_capacity(grid.len());
    let (mut width, mut height) = (0, 0);
    for n in 0..grid.len() {
        let start = Instant::now();
        let overrides = || grid.overrides(n).join(" ");
        let scene = grid.scene(text, origin, None, base_overrides, n).map_err(|source| SweepError::Scene {
            point: n,
            overrides: overrides(),
            source,
        })?;
        if n == 0 {
            (width, height) = (scene.width, scene.height);
        }
        let failed = |source| SweepError::Compare { point: n, overrides: overrides(), source };
        let (whole, banded) = match band_rows(&scene) {
            Some(rows) => {
                let b = super::banded::compare_banded(renderer, &scene, rows, &RowHooks::NONE, &mut |band| {
                    on_band(&scene, band)
                });
                (None, Some(b.map_err(failed)?))
            }
            None => (Some(super::compare(renderer, &scene, options).map_err(failed)?), None),
        };
        let (metrics, ablation, compared) = match (&whole, &banded) {
            (Some(c), _) => (
                PairKind::ALL.iter().map(|&k| c.pairs.metrics(k).clone()).collect(),
                c.ablation.as_ref().map(Ablation::without_images),
                PointComparison::Whole(c),
            ),
            (None, Some(b)) => (b.pairs.to_vec(), None, PointComparison::Banded(b)),
            (None, None) => unreachable!("one of the two"),
        };
        let point = SweepPoint {
            index: n,
            values: grid.coordinates(n).iter().zip(&grid.axes).map(|(&i, a)| a.values[i].clone()).collect(),
            scene,
            metrics,
            ablation,
            ms: start.elapsed().as_secs_f64() * 1e3,
        };
        each(&point, compared, grid.len())?;
        points.push(point);
    }
    Ok(Sweep { grid: grid.clone(), points, device: DeviceSummary::from_info(renderer.device_info()), width, height })
}
