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
//! ### On a mesh file
//!
//! A mesh file has no analytic surface behind it: its triangles are the surface,
//! and the reference is exact *given the mesh* (see [`crate::reference`]). What
//! separates the surface-local convention from it is the vectors, the frame and
//! the sampling, so steps 3 and 4 change meaning ([`Ablation::steps`] names them):
//!
//! | step | switched on | image |
//! |---|---|---|
//! | 0 to 2 | as above | GPU |
//! | 3 | the per-fragment frame: the normal to eye space through the interpolated frame (a map's unnormalized, with T rebuilt: MikkTSpace's rule) and lit there | GPU, the eye convention |
//! | 4 | exact sampling: the reference (MikkTSpace's frame in f64, a map filtered in f64 at the exact LOD), rounded to 8 bits | CPU |
//! | 5 | no 8-bit rounding | CPU |
//!
//! Step 3 is the eye convention's own image: lit in eye space through the
//! per-fragment frame, which on a mesh is not orthonormal, so its transpose (what
//! step 2 converts L and E with) is not its inverse. What is left after it is the
//! GPU's texture filtering (its sub-texel precision, the LOD from differences over
//! 2×2 pixels) and f32 arithmetic.
//!
//! ### Against a truth
//!
//! With [`CompareOptions::truth`] everything is measured against another scene's
//! exact reference: the procedural surface a normal map was baked from, say
//! (`bake`), so that the map's own error counts. The attribution then has one step
//! more before the last: after the compared scene's own reference (rounded),
//! **truth**, the truth's reference rounded. Its share is what the map itself adds
//! to the surface-local error: its quantization, and its filtering (a mipmapped
//! map is the mean over a pixel's footprint, the truth the pattern at its centre).
//! The last step is the truth's unrounded levels.
//!
//! The steps are nested, not independent (per-fragment vectors make the
//! renormalization of interpolated ones moot; the exact frame only matters once
//! L and E are built per fragment), so "one at a time from the base" variants would
//! not mean much. What each step does on its own is its **change**: the mean
//! `|image_k − image_{k−1}|` over the same pixels. By the triangle inequality the
//! changes sum to at least `e_0`; how much more tells how much the steps' effects
//! cancel pixel by pixel.

pub mod banded;
pub mod sweep;

use crate::asset::cache::{AssetCache, SceneAssets};
use crate::asset::Limits;
use crate::gpu::DeviceInfo;
use crate::metrics::{self, LevelImage, Pair, PairMetrics};
use crate::reference::{self, Reference, ReferenceError, ReferenceOptions};
use crate::render::{AblationStep, RenderError, Renderer, Variant};
use crate::scene::{MeshSpec, Scene};
use serde::Serialize;
use std::time::Instant;

/// Why a scene could not be compared.
#[derive(Debug, thiserror::Error)]
pub enum CompareError {
    /// A GPU frame failed.
    #[error(transparent)]
    Render(#[from] RenderError),
    /// The CPU reference failed.
    #[error("the exact reference: {0}")]
    Reference(#[from] ReferenceError),
    /// The images could not be compared (their sizes differ).
    #[error(transparent)]
    Metrics(#[from] metrics::MetricsError),
    /// A band's files could not be written (a banded comparison's caller).
    #[error("{0}")]
    Output(String),
    /// [`CompareOptions::truth`] is not the compared scene's size.
    #[error(
        "the truth scene is {}×{} pixels and the compared scene {}×{}: they must be the same size",
        truth[0], truth[1], scene[0], scene[1]
    )]
    TruthSize {
        /// The truth scene's `[width, height]` in pixels.
        truth: [u32; 2],
        /// The compared scene's `[width, height]` in pixels.
        scene: [u32; 2],
    },
}

/// What [`compare`] renders besides the two conventions and the reference.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct CompareOptions<'a> {
    /// Render the error attribution's steps too (two or three more GPU frames).
    pub ablate: bool,
    /// Measure against this scene's exact reference instead of the compared
    /// scene's own (the same size): the procedural surface a map was baked from,
    /// say, so that the map's own error counts.
    pub truth: Option<&'a Scene>,
}

/// The three pairs compared.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum PairKind {
    /// The surface-local convention against the exact reference.
    SurfaceLocalVsReference,
    /// The eye convention against the exact reference.
    EyeVsReference,
    /// The two conventions against each other.
    SurfaceLocalVsEye,
}

impl PairKind {
    /// The three pairs in report order.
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
    /// The surface-local image against the reference.
    pub surface_local_vs_reference: Pair,
    /// The eye image against the reference.
    pub eye_vs_reference: Pair,
    /// The two GPU images against each other.
    pub surface_local_vs_eye: Pair,
}

impl Pairs {
    /// The pair of `kind`.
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
    /// The device name the driver reports.
    pub name: String,
    /// `cpu`, `discrete gpu`, … (see [`DeviceInfo::device_type`]).
    pub device_type: String,
    /// The driver's name (`llvmpipe`).
    pub driver: String,
    /// The driver's version text.
    pub driver_info: String,
    /// The driver's identity ([`DeviceInfo::driver_key`]): `llvmpipe`, `swiftshader`, …
    pub driver_key: String,
    /// The Vulkan version the device supports.
    pub api_version: String,
    /// `name (driver driver_info)`, as [`DeviceInfo::describe`] says it.
    pub describe: String,
}

impl DeviceSummary {
    /// The summary of a device the renderer reports.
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

    /// The device and driver in one line, as [`DeviceInfo::describe`] has them.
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
    c.across_drivers = Some(AcrossDrivers {
        device: DeviceSummary::from_info(other.device_info()),
        surface_local: metrics::compare(&c.surface_local, &images[0])?.metrics,
        eye: metrics::compare(&c.eye, &images[1])?.metrics,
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
    /// The step's short name: `surface-local`, a GPU step's (`renormalize`, …),
    /// `exact-geometry`, `no-rounding`.
    pub name: &'static str,
    /// What the step switches on, in words.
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
    /// Steps 0 to 5, in order.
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

    /// The numbers alone (what a sweep keeps of each point).
    pub fn without_images(&self) -> Ablation {
        Ablation {
            metric: self.metric,
            order: self.order,
            compared: self.compared,
            steps: self.steps.clone(),
            share_sum: self.share_sum,
            change_sum: self.change_sum,
            images: Vec::new(),
        }
    }
}

/// A scene compared.
#[derive(Clone, Debug)]
pub struct Comparison {
    /// The scene compared, as resolved.
    pub scene: Scene,
    /// The surface-local convention (alpha = coverage).
    pub surface_local: image::RgbaImage,
    /// The eye convention (alpha = coverage).
    pub eye: image::RgbaImage,
    /// The scene whose exact reference [`reference`](Self::reference) is, when it is
    /// not the compared scene ([`CompareOptions::truth`]).
    pub truth: Option<Scene>,
    /// The exact reference everything is measured against, one sample per pixel
    /// centre: the scene's own, or the truth's.
    pub reference: Reference,
    /// The three pairs' metrics and difference maps.
    pub pairs: Pairs,
    /// The error attribution, with [`CompareOptions::ablate`].
    pub ablation: Option<Ablation>,
    /// The device that drew the GPU images.
    pub device: DeviceSummary,
    /// The conventions on another driver ([`add_across_drivers`]), if asked for.
    pub across_drivers: Option<AcrossDrivers>,
    /// Where the time went.
    pub timings: Timings,
}

/// Renders `scene` in both conventions (and with `options.ablate` the attribution's
/// steps) on `renderer`, renders the exact reference (its own, or `options.truth`'s)
/// with the assets the renderer drew, and compares them. The reference is computed
/// on another thread while the GPU frames render (pipeline creation and the frames'
/// waits leave a core free on a CPU device).
pub fn compare(renderer: &mut Renderer, scene: &Scene, options: &CompareOptions) -> Result<Comparison, CompareError> {
    check_truth(scene, options)?;
    let own = renderer.scene_assets(scene).map_err(RenderError::from)?;
    let truth = options.truth.map(|t| renderer.scene_assets(t)).transpose().map_err(RenderError::from)?;
    let (rendered, references) = std::thread::scope(|s| {
        let exact = s.spawn(|| references(scene, &own, truth.as_ref(), options));
        let rendered = render(renderer, scene, options);
        (rendered, exact.join().unwrap_or_else(|panic| std::panic::resume_unwind(panic)))
    });
    let ((rendered, gpu_ms), (references, reference_ms)) = (rendered?, references?);
    let timings = Timings { gpu_ms, reference_ms, metrics_ms: 0.0 };
    measure(scene, rendered, references, DeviceSummary::from_info(renderer.device_info()), timings)
}

/// [`compare`] on the renderer that `open` makes, opened while the reference is
/// computed: opening a device (loading its driver) and the reference then share the
/// cores instead of taking turns. The assets are loaded first, once, for both: the
/// renderer gets their cache ([`Renderer::adopt_assets`]). Returns the renderer too,
/// and what `early` made of the references ([`References::against`]): it runs on the
/// reference's thread as soon as they are traced, while the GPU still renders (a
/// report's files that need only the reference: the second core is otherwise idle
/// while the driver compiles and draws on the first).
///
/// Every thread the reference needs is running before the device is opened. Opening it
/// `dlopen`s the driver (lavapipe: 117 MB of libLLVM to map and relocate) under glibc's
/// loader locks, which creating a thread meanwhile waits for too (`pthread_create`
/// allocates the new thread's TLS under one, and a thread's first thread-local with a
/// destructor registers under another): a scheduler trace of `compare` on the default
/// scene showed rayon's pool, started by the reference's first parallel loop, held up
/// for 33 ms of the open, one core idle.
pub fn compare_opening<E: Send>(
    open: impl FnOnce() -> Result<Renderer, RenderError>,
    scene: &Scene,
    options: &CompareOptions,
    early: impl FnOnce(&References) -> E + Send,
) -> Result<(Renderer, Comparison, E), CompareError> {
    check_truth(scene, options)?;
    let mut cache = AssetCache::new(Limits::default());
    let own = cache.assets(scene).map_err(RenderError::from)?;
    let truth = options.truth.map(|t| cache.assets(t)).transpose().map_err(RenderError::from)?;
    // Rayon's threads, each through its first job.
    rayon::broadcast(|_| ());
    let (rendered, references) = std::thread::scope(|s| {
        // The reference's own thread, once it runs its closure (started: its TLS
        // made, its thread-locals registered).
        let (started, running) = std::sync::mpsc::channel();
        let exact = s.spawn(move || {
            let _ = started.send(());
            references(scene, &own, truth.as_ref(), options)
                .map(|(references, ms)| (early(&references), references, ms))
        });
        let _ = running.recv();
        let rendered = open().map(|mut renderer| {
            renderer.adopt_assets(cache);
            let rendered = render(&mut renderer, scene, options);
            (renderer, rendered)
        });
        (rendered, exact.join().unwrap_or_else(|panic| std::panic::resume_unwind(panic)))
    });
    let (renderer, rendered) = rendered?;
    let ((rendered, gpu_ms), (made, references, reference_ms)) = (rendered?, references?);
    let timings = Timings { gpu_ms, reference_ms, metrics_ms: 0.0 };
    let device = DeviceSummary::from_info(renderer.device_info());
    let comparison = measure(scene, rendered, references, device, timings)?;
    Ok((renderer, comparison, made))
}

/// Refuses a truth of another size than the scene's.
fn check_truth(scene: &Scene, options: &CompareOptions) -> Result<(), CompareError> {
    match options.truth {
        Some(truth) if (truth.width, truth.height) != (scene.width, scene.height) => {
            Err(CompareError::TruthSize { truth: [truth.width, truth.height], scene: [scene.width, scene.height] })
        }
        _ => Ok(()),
    }
}

/// The GPU frames [`compare`] needs (both conventions; with `options.ablate` the
/// attribution's steps too), and the milliseconds they took.
fn render(renderer: &mut Renderer, scene: &Scene, options: &CompareOptions) -> Result<(Rendered, f64), CompareError> {
    let steps = gpu_steps(scene);
    let mut variants = vec![Variant::SURFACE_LOCAL, Variant::EYE];
    if options.ablate {
        variants.extend(steps.iter().map(|&step| Variant::Ablation(step)));
    }
    let start = Instant::now();
    let mut images = Vec::with_capacity(variants.len());
    renderer_stream(renderer, scene, &variants, &mut images)?;
    let gpu_ms = start.elapsed().as_secs_f64() * 1e3;
    let mut images = images.into_iter();
    let (surface_local, eye) = (images.next().expect("rendered"), images.next().expect("rendered"));
    let steps = options.ablate.then(|| steps.iter().copied().zip(images).collect());
    Ok((Rendered { surface_local, eye, steps }, gpu_ms))
}

/// The exact references [`compare`] measures against, from the scene's assets (and
/// the truth's), and the milliseconds they took.
fn references(
    scene: &Scene,
    own: &SceneAssets,
    truth_assets: Option<&SceneAssets>,
    options: &CompareOptions,
) -> Result<(References, f64), CompareError> {
    let start = Instant::now();
    let exact =
        |scene: &Scene, assets: &SceneAssets| reference::render_with(scene, assets, &ReferenceOptions::default());
    // The scene's own reference, unless only the truth's is needed.
    let own = if options.truth.is_none() || options.ablate { Some(exact(scene, own)?) } else { None };
    // A truth's (s, t) are another scene's surface, which no page shows: not kept.
    let truth = match (options.truth, truth_assets) {
        (Some(truth), Some(assets)) => Some((truth.clone(), Reference { st: None, ..exact(truth, assets)? })),
        _ => None,
    };
    Ok((References { own, truth }, start.elapsed().as_secs_f64() * 1e3))
}

/// The GPU images of a scene, rendered by the caller, for [`measure`].
#[derive(Clone, Debug)]
pub struct Rendered {
    /// `Variant::SURFACE_LOCAL` (alpha = coverage).
    pub surface_local: image::RgbaImage,
    /// `Variant::EYE` (alpha = coverage).
    pub eye: image::RgbaImage,
    /// The attribution's GPU steps (`gpu_steps`: 1 to 3, or 1 and 2 on a mesh
    /// file), in order, when it is wanted.
    pub steps: Option<Vec<(AblationStep, image::RgbaImage)>>,
}

/// The exact references a comparison is measured against, for [`measure`].
#[derive(Clone, Debug)]
pub struct References {
    /// The scene's own: needed without a truth, and by the attribution.
    pub own: Option<Reference>,
    /// Another scene and its exact reference, measured against instead
    /// ([`CompareOptions::truth`]).
    pub truth: Option<(Scene, Reference)>,
}

impl References {
    /// The reference everything is measured against: the truth's when there is one,
    /// else the scene's own ([`Comparison::reference`]).
    ///
    /// # Panics
    ///
    /// If neither is there.
    pub fn against(&self) -> &Reference {
        match (&self.truth, &self.own) {
            (Some((_, truth)), _) => truth,
            (None, Some(own)) => own,
            (None, None) => panic!("{NO_REFERENCE}"),
        }
    }

    /// [`against`](Self::against)'s reference, moved out, not copied, with the
    /// truth's scene and the scene's own reference beside it when there is a truth
    /// (what the attribution needs of them).
    ///
    /// # Panics
    ///
    /// If neither is there.
    fn split(self) -> (Option<Scene>, Reference, Option<Reference>) {
        match (self.truth, self.own) {
            (Some((truth_scene, truth)), own) => (Some(truth_scene), truth, own),
            (None, Some(own)) => (None, own, None),
            (None, None) => panic!("{NO_REFERENCE}"),
        }
    }
}

const NO_REFERENCE: &str = "References: neither the scene's own reference nor a truth";

/// Compares `scene`'s GPU images with the exact references: what [`compare`] does
/// after rendering, for callers that render the images and the references apart
/// (the server computes the reference off its render thread).
/// `timings.metrics_ms` is measured here.
///
/// # Panics
///
/// If `references.own` is `None` while `references.truth` is too, or while
/// `rendered.steps` asks for the attribution (which measures the scene's own
/// exactness).
pub fn measure(
    scene: &Scene,
    rendered: Rendered,
    references: References,
    device: DeviceSummary,
    timings: Timings,
) -> Result<Comparison, CompareError> {
    let start = Instant::now();
    let Rendered { surface_local, eye, steps } = rendered;
    let (truth_scene, reference, own) = references.split();
    // The three pairs in parallel, each reading the images where they lie (the
    // same sums in the same order as one after the other).
    let (local_vs_exact, (eye_vs_exact, local_vs_eye)) = rayon::join(
        || metrics::compare(&surface_local, &reference),
        || rayon::join(|| metrics::compare(&eye, &reference), || metrics::compare(&surface_local, &eye)),
    );
    let pairs = Pairs {
        surface_local_vs_reference: local_vs_exact?,
        eye_vs_reference: eye_vs_exact?,
        surface_local_vs_eye: local_vs_eye?,
    };
    let ablation = match steps {
        Some(steps) => {
            let exact = LevelImage::from_reference(&reference);
            let own_levels = match (&own, &truth_scene) {
                (Some(own), _) => Some(LevelImage::from_reference(own)),
                (None, None) => None,
                (None, Some(_)) => panic!("the attribution needs the scene's own reference"),
            };
            let own = own_levels.as_ref().unwrap_or(&exact);
            let truth = truth_scene.as_ref().map(|_| &exact);
            let (local, eye) = (LevelImage::from_rgba(&surface_local), LevelImage::from_rgba(&eye));
            let chain = Chain { local: &local, eye: &eye, own, truth };
            Some(attribute(scene, &chain, steps)?)
        }
        None => None,
    };
    let metrics_ms = start.elapsed().as_secs_f64() * 1e3;
    Ok(Comparison {
        scene: scene.clone(),
        truth: truth_scene,
        surface_local,
        eye,
        reference,
        pairs,
        ablation,
        device,
        across_drivers: None,
        timings: Timings { metrics_ms, ..timings },
    })
}

/// The attribution's GPU steps for `scene`: all three on an analytic surface; on a
/// mesh file, which has no exact frame to draw, the first two (step 3 is the eye
/// convention's image).
fn gpu_steps(scene: &Scene) -> &'static [AblationStep] {
    match scene.mesh {
        MeshSpec::File(_) => &AblationStep::ALL[..2],
        _ => &AblationStep::ALL,
    }
}

/// The images the attribution runs through besides the GPU steps.
struct Chain<'a> {
    /// Step 0.
    local: &'a LevelImage,
    /// The eye convention: step 3 on a mesh file.
    eye: &'a LevelImage,
    /// The scene's own exact reference.
    own: &'a LevelImage,
    /// The truth's exact reference, if the scene is measured against one.
    truth: Option<&'a LevelImage>,
}

/// The attribution over the steps of the module notes: 0, the GPU `steps`, on a mesh
/// file step 3 (the eye convention), the own reference rounded, with a truth the
/// truth rounded, and last what everything is measured against (error 0).
fn attribute(
    scene: &Scene,
    chain: &Chain,
    steps: Vec<(AblationStep, image::RgbaImage)>,
) -> Result<Ablation, CompareError> {
    let step_levels: Vec<LevelImage> = steps.iter().map(|(_, img)| LevelImage::from_rgba(img)).collect();
    let local = if scene.shading.renormalize {
        "the surface-local convention as the scene renders it (shading.renormalize = true)"
    } else {
        "the Orange Book: L and E per vertex, normalized, interpolated, not renormalized"
    };
    let mut named: Vec<(&'static str, &'static str, &LevelImage)> = vec![("surface-local", local, chain.local)];
    named.extend(steps.iter().zip(&step_levels).map(|((step, _), levels)| (step.name(), step.description(), levels)));
    let own_rounded = chain.own.quantized();
    if matches!(scene.mesh, MeshSpec::File(_)) {
        named.push((
            "per-fragment-frame",
            "the normal to eye space through the interpolated frame (a map's unnormalized, T rebuilt: \
             MikkTSpace's rule), lit there: the eye convention",
            chain.eye,
        ));
        named.push((
            "exact-sampling",
            "exact given the mesh (MikkTSpace's frame and the map's filtering in f64, at the exact LOD): the \
             reference, rounded to 8 bits as the GPU writes",
            &own_rounded,
        ));
    } else {
        named.push((
            "exact-geometry",
            "the exact surface: the reference, rounded to 8 bits as the GPU writes",
            &own_rounded,
        ));
    }
    let truth_rounded = chain.truth.map(LevelImage::quantized);
    let exact = match (chain.truth, &truth_rounded) {
        (Some(truth), Some(rounded)) => {
            named.push((
                "truth",
                "the truth scene's exact reference (the procedural pattern a map was baked from, say), rounded to \
                 8 bits: it removes what the map itself adds, its quantization and filtering",
                rounded,
            ));
            truth
        }
        _ => chain.own,
    };
    named.push(("no-rounding", "the exact reference's own unrounded levels (what is left is 8-bit rounding)", exact));

    let mask: Vec<bool> =
        (0..exact.covered.len()).map(|i| named.iter().all(|(_, _, image)| image.covered[i])).collect();
    let compared = mask.iter().filter(|&&m| m).count();
    let mut entries = Vec::with_capacity(named.len());
    for (k, &(name, description, image)) in named.iter().enumerate() {
        let (error, _) = metrics::mean_abs_where(image, exact, &mask)?;
        let max_abs = (0..mask.len())
            .filter(|&i| mask[i])
            .flat_map(|i| (0..3).map(move |c| (i, c)))
            .fold(0.0f64, |m, (i, c)| m.max((image.levels[i][c] - exact.levels[i][c]).abs()));
        let change = if k == 0 { None } else { Some(metrics::mean_abs_where(named[k - 1].2, image, &mask)?.0) };
        entries.push(AblationEntry { step: k, name, description, error, max_abs, share: None, change });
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
