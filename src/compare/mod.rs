//! `compare`: one scene in both conventions on the GPU and exactly on the CPU, and
//! how far apart the three are; with `ablate`, which step of the surface-local
//! convention's pipeline its error comes from.
//!
//! The GPU images carry their own coverage (alpha: the clear writes 0, the shaders
//! 1), the reference its hits, so coverage mismatch is measured, not guessed from
//! the background colour. Errors against the reference use its unquantized f64
//! levels; see [`crate::metrics`] for the definitions.
//!
//! ## Error attribution
//!
//! The surface-local convention (step 0) differs from the exact answer through
//! nameable steps. The variants switch them on one at a time, **cumulatively**
//! (each keeps the steps before it), from surface-local toward the exact answer:
//!
//! | step | switched on | image |
//! |---|---|---|
//! | 0 | nothing: surface-local as the scene renders it | GPU |
//! | 1 | renormalize the interpolated L and E per fragment | GPU, [`AblationStep::Renormalized`] |
//! | 2 | L and E per fragment from the interpolated position, converted with the interpolated frame | GPU, [`AblationStep::PerFragmentVectors`] |
//! | 3 | the exact analytic frame at the fragment's (s, t) | GPU, [`AblationStep::ExactFrame`] |
//! | 4 | the exact geometry: the reference, rounded to 8 bits as the GPU writes | CPU |
//! | 5 | no 8-bit rounding: the reference's own levels | CPU |
//!
//! The metric is `mean_abs` against the (unquantized) reference, over the pixels
//! that every GPU step and the reference cover. With `e_k` the error of step k
//! (`e_5 = 0`), step k's **share** is `(e_{k−1} − e_k) / e_0`: the part of the
//! surface-local error that switching it on removed. The shares telescope: they
//! sum to `(e_0 − e_5)/e_0 = 1` exactly, whatever the images. A step that makes
//! things worse has a negative share. Step 5's share is the floor that rounding
//! to 8 bits leaves in any 8-bit image (about 0.25 level, the mean of a uniform
//! rounding error), not a fault of either convention.
//!
//! The steps are nested, not independent (per-fragment vectors make the
//! renormalization of interpolated ones moot; the exact frame only matters once
//! L and E are built per fragment), so "one at a time from the base" variants would
//! not mean much. What each step does on its own is its **change**: the mean
//! `|image_k − image_{k−1}|` over the same pixels. By the triangle inequality the
//! changes sum to at least `e_0`; how much more tells how much the steps' effects
//! cancel pixel by pixel.

pub mod sweep;

use crate::gpu::DeviceInfo;
use crate::metrics::{self, LevelImage, Pair, PairMetrics};
use crate::reference::{self, Reference, ReferenceError, ReferenceOptions};
use crate::render::{AblationStep, RenderError, Renderer, Variant};
use crate::scene::Scene;
use serde::Serialize;
use std::time::Instant;

/// Why a scene could not be compared.
#[derive(Debug, thiserror::Error)]
pub enum CompareError {
    #[error(transparent)]
    Render(#[from] RenderError),
    #[error("the exact reference: {0}")]
    Reference(#[from] ReferenceError),
    #[error(transparent)]
    Metrics(#[from] metrics::MetricsError),
}

/// What [`compare`] renders besides the two conventions and the reference.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct CompareOptions {
    /// Render the error attribution's steps too (three more GPU frames).
    pub ablate: bool,
}

/// The three pairs compared.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum PairKind {
    SurfaceLocalVsReference,
    EyeVsReference,
    SurfaceLocalVsEye,
}

impl PairKind {
    pub const ALL: [PairKind; 3] =
        [PairKind::SurfaceLocalVsReference, PairKind::EyeVsReference, PairKind::SurfaceLocalVsEye];

    /// The key in `metrics.json` and the CSV column prefix, e.g. `surface_local_vs_reference`.
    pub fn key(self) -> &'static str {
        match self {
            PairKind::SurfaceLocalVsReference => "surface_local_vs_reference",
            PairKind::EyeVsReference => "eye_vs_reference",
            PairKind::SurfaceLocalVsEye => "surface_local_vs_eye",
        }
    }

    /// In words, e.g. `surface-local vs reference`.
    pub fn title(self) -> &'static str {
        match self {
            PairKind::SurfaceLocalVsReference => "surface-local vs reference",
            PairKind::EyeVsReference => "eye vs reference",
            PairKind::SurfaceLocalVsEye => "surface-local vs eye",
        }
    }

    /// The file name of its heatmap, e.g. `heatmap-surface-local-vs-reference.png`.
    pub fn heatmap_file(self) -> &'static str {
        match self {
            PairKind::SurfaceLocalVsReference => "heatmap-surface-local-vs-reference.png",
            PairKind::EyeVsReference => "heatmap-eye-vs-reference.png",
            PairKind::SurfaceLocalVsEye => "heatmap-surface-local-vs-eye.png",
        }
    }
}

/// The three pairs, compared.
#[derive(Clone, Debug, PartialEq)]
pub struct Pairs {
    pub surface_local_vs_reference: Pair,
    pub eye_vs_reference: Pair,
    pub surface_local_vs_eye: Pair,
}

impl Pairs {
    pub fn get(&self, kind: PairKind) -> &Pair {
        match kind {
            PairKind::SurfaceLocalVsReference => &self.surface_local_vs_reference,
            PairKind::EyeVsReference => &self.eye_vs_reference,
            PairKind::SurfaceLocalVsEye => &self.surface_local_vs_eye,
        }
    }

    /// The metrics of `kind`.
    pub fn metrics(&self, kind: PairKind) -> &PairMetrics {
        &self.get(kind).metrics
    }
}

/// The device that drew the GPU images, for reports.
#[derive(Clone, Debug, PartialEq, Eq, Serialize)]
pub struct DeviceSummary {
    pub name: String,
    pub device_type: String,
    pub driver: String,
    pub driver_info: String,
    /// The driver's identity ([`DeviceInfo::driver_key`]): `llvmpipe`, `swiftshader`, …
    pub driver_key: String,
    pub api_version: String,
    /// `name (driver driver_info)`, as [`DeviceInfo::describe`] says it.
    pub describe: String,
}

impl DeviceSummary {
    pub fn from_info(info: &DeviceInfo) -> DeviceSummary {
        DeviceSummary {
            name: info.name.clone(),
            device_type: info.device_type.clone(),
            driver: info.driver_name.clone(),
            driver_info: info.driver_info.clone(),
            driver_key: info.driver_key.clone(),
            api_version: info.api_version.clone(),
            describe: info.describe(),
        }
    }

    /// `name (driver driver_info)`.
    pub fn describe(&self) -> String {
        self.describe.clone()
    }
}

/// The same scene on another driver: how far each convention's render there is
/// from this one's. It is the drivers' own difference, the noise floor beneath
/// which a difference between the conventions says nothing.
#[derive(Clone, Debug, PartialEq)]
pub struct AcrossDrivers {
    /// The other device.
    pub device: DeviceSummary,
    /// This device's surface-local render against the other's.
    pub surface_local: PairMetrics,
    /// This device's eye render against the other's.
    pub eye: PairMetrics,
}

/// Renders the conventions of `c` on `other` (another driver's renderer) and
/// records in `c.across_drivers` how far they are from `c`'s own renders.
pub fn add_across_drivers(c: &mut Comparison, other: &mut Renderer) -> Result<(), CompareError> {
    let mut images = Vec::with_capacity(2);
    renderer_stream(other, &c.scene, &[Variant::SURFACE_LOCAL, Variant::EYE], &mut images)?;
    let levels = |img: &image::RgbaImage| LevelImage::from_rgba(img);
    c.across_drivers = Some(AcrossDrivers {
        device: DeviceSummary::from_info(other.device_info()),
        surface_local: metrics::compare(&levels(&c.surface_local), &levels(&images[0]))?.metrics,
        eye: metrics::compare(&levels(&c.eye), &levels(&images[1]))?.metrics,
    });
    Ok(())
}

/// Every variant of `scene` on `renderer`, in order, into `images`.
fn renderer_stream(
    renderer: &mut Renderer,
    scene: &Scene,
    variants: &[Variant],
    images: &mut Vec<image::RgbaImage>,
) -> Result<(), RenderError> {
    renderer.stream(variants.iter().map(|&v| (scene, v, ())), |(), pixels| {
        images.push(pixels.to_image());
        Ok::<_, RenderError>(())
    })
}

/// Where the time went, in milliseconds.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct Timings {
    /// Every GPU frame, waited for and copied out.
    pub gpu_ms: f64,
    /// The exact reference.
    pub reference_ms: f64,
    /// Metrics, difference maps and the attribution.
    pub metrics_ms: f64,
}

/// One step of the error attribution (see the module notes).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct AblationEntry {
    /// 0 to 5.
    pub step: usize,
    pub name: &'static str,
    pub description: &'static str,
    /// `mean_abs` against the reference with this step (and those before it)
    /// switched on, in levels.
    pub error: f64,
    /// The largest channel difference against the reference, in levels.
    pub max_abs: f64,
    /// `(previous error − error) / step 0's error`; `None` for step 0, and when
    /// step 0 has no error.
    pub share: Option<f64>,
    /// `mean |image − previous image|`, in levels: this step alone, pixel by pixel;
    /// `None` for step 0.
    pub change: Option<f64>,
}

/// The error attribution of the surface-local convention's error.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Ablation {
    /// `mean_abs`.
    pub metric: &'static str,
    /// `cumulative`: each step keeps the ones before it.
    pub order: &'static str,
    /// The pixels measured: covered by every GPU step and by the reference.
    pub compared: usize,
    pub steps: Vec<AblationEntry>,
    /// The shares' sum (1 up to rounding, by construction; `None` without shares).
    pub share_sum: Option<f64>,
    /// The changes' sum, at least step 0's error.
    pub change_sum: f64,
    /// The GPU images of steps 1 to 3.
    #[serde(skip)]
    pub images: Vec<(AblationStep, image::RgbaImage)>,
}

impl Ablation {
    /// Step 0's error: the whole that the shares divide.
    pub fn total(&self) -> f64 {
        self.steps[0].error
    }
}

/// A scene compared.
#[derive(Clone, Debug)]
pub struct Comparison {
    pub scene: Scene,
    /// The surface-local convention (alpha = coverage).
    pub surface_local: image::RgbaImage,
    /// The eye convention (alpha = coverage).
    pub eye: image::RgbaImage,
    /// The exact reference, one sample per pixel centre.
    pub reference: Reference,
    pub pairs: Pairs,
    pub ablation: Option<Ablation>,
    pub device: DeviceSummary,
    /// The conventions on another driver ([`add_across_drivers`]), if asked for.
    pub across_drivers: Option<AcrossDrivers>,
    pub timings: Timings,
}

/// Renders `scene` in both conventions (and with `options.ablate` the attribution's
/// steps) on `renderer`, renders its exact reference, and compares them.
pub fn compare(renderer: &mut Renderer, scene: &Scene, options: &CompareOptions) -> Result<Comparison, CompareError> {
    let mut variants = vec![Variant::SURFACE_LOCAL, Variant::EYE];
    if options.ablate {
        variants.extend(AblationStep::ALL.map(Variant::Ablation));
    }
    let start = Instant::now();
    let mut images = Vec::with_capacity(variants.len());
    renderer_stream(renderer, scene, &variants, &mut images)?;
    let gpu_ms = start.elapsed().as_secs_f64() * 1e3;

    let start = Instant::now();
    let reference = reference::render(scene, &ReferenceOptions::default())?;
    let reference_ms = start.elapsed().as_secs_f64() * 1e3;

    let start = Instant::now();
    let mut images = images.into_iter();
    let (surface_local, eye) = (images.next().expect("rendered"), images.next().expect("rendered"));
    let (local_levels, eye_levels) = (LevelImage::from_rgba(&surface_local), LevelImage::from_rgba(&eye));
    let exact = LevelImage::from_reference(&reference);
    let pairs = Pairs {
        surface_local_vs_reference: metrics::compare(&local_levels, &exact)?,
        eye_vs_reference: metrics::compare(&eye_levels, &exact)?,
        surface_local_vs_eye: metrics::compare(&local_levels, &eye_levels)?,
    };
    let ablation = if options.ablate {
        let steps: Vec<(AblationStep, image::RgbaImage)> = AblationStep::ALL.into_iter().zip(images).collect();
        Some(attribute(scene, &local_levels, steps, &exact)?)
    } else {
        None
    };
    let metrics_ms = start.elapsed().as_secs_f64() * 1e3;
    Ok(Comparison {
        scene: scene.clone(),
        surface_local,
        eye,
        reference,
        pairs,
        ablation,
        device: DeviceSummary::from_info(renderer.device_info()),
        across_drivers: None,
        timings: Timings { gpu_ms, reference_ms, metrics_ms },
    })
}

/// The attribution over steps 0 (`local`), 1 to 3 (`steps`), 4 (the reference
/// rounded) and 5 (`exact`); see the module notes.
fn attribute(
    scene: &Scene,
    local: &LevelImage,
    steps: Vec<(AblationStep, image::RgbaImage)>,
    exact: &LevelImage,
) -> Result<Ablation, CompareError> {
    let step_levels: Vec<LevelImage> = steps.iter().map(|(_, img)| LevelImage::from_rgba(img)).collect();
    let mut chain: Vec<&LevelImage> = vec![local];
    chain.extend(&step_levels);
    let rounded = exact.quantized();
    chain.push(&rounded);
    chain.push(exact);
    let mask: Vec<bool> = (0..exact.covered.len())
        .map(|i| exact.covered[i] && local.covered[i] && step_levels.iter().all(|s| s.covered[i]))
        .collect();
    let compared = mask.iter().filter(|&&m| m).count();
    let mut names: Vec<(&'static str, &'static str)> = vec![(
        "surface-local",
        if scene.shading.renormalize {
            "the surface-local convention as the scene renders it (shading.renormalize = true)"
        } else {
            "the Orange Book: L and E per vertex, normalized, interpolated, not renormalized"
        },
    )];
    names.extend(steps.iter().map(|(step, _)| (step.name(), step.description())));
    names.push(("exact-geometry", "the exact surface: the reference, rounded to 8 bits as the GPU writes"));
    names.push(("no-rounding", "the reference's own unrounded levels (what is left is 8-bit rounding)"));

    let mut entries = Vec::with_capacity(chain.len());
    for (k, image) in chain.iter().enumerate() {
        let (error, _) = metrics::mean_abs_where(image, exact, &mask)?;
        let max_abs = (0..mask.len())
            .filter(|&i| mask[i])
            .flat_map(|i| (0..3).map(move |c| (i, c)))
            .fold(0.0f64, |m, (i, c)| m.max((image.levels[i][c] - exact.levels[i][c]).abs()));
        let change = if k == 0 { None } else { Some(metrics::mean_abs_where(chain[k - 1], image, &mask)?.0) };
        entries.push(AblationEntry {
            step: k,
            name: names[k].0,
            description: names[k].1,
            error,
            max_abs,
            share: None,
            change,
        });
    }
    let total = entries[0].error;
    if total > 0.0 {
        for k in 1..entries.len() {
            entries[k].share = Some((entries[k - 1].error - entries[k].error) / total);
        }
    }
    let share_sum = (total > 0.0).then(|| entries.iter().filter_map(|e| e.share).sum());
    let change_sum = entries.iter().filter_map(|e| e.change).sum();
    Ok(Ablation {
        metric: "mean_abs",
        order: "cumulative",
        compared,
        steps: entries,
        share_sum,
        change_sum,
        images: steps,
    })
}
