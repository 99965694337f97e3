//! The exact CPU reference: a [`Scene`] rendered in f64, per sample, with no
//! rasterization, no interpolation between pixels and no f32.
//!
//! Two tracers share the pixel loop and the shading ([`shade`]):
//! - a built-in plane, sphere or torus is traced on the **analytic surface** behind
//!   the mesh ([`Tracer`], below): no tessellation either;
//! - a mesh asset is traced on its **true triangles** ([`MeshTracer`], see
//!   [`mesh`]): exact given the mesh, with the attributes interpolated in f64, the
//!   MikkTSpace frame built per sample and the maps sampled as the GPU samples
//!   them, at the level it would pick.
//!
//! On an analytic surface, per sample position (by default one per pixel, at the pixel centre where the
//! rasterizer samples, [`PixelCamera::pixel_ray`]):
//!
//! 1. the eye-space ray of the scene's camera (perspective or orthographic) is
//!    mapped into model space by the inverse of `scene.model.matrix()`; its
//!    parameter stays the eye depth `d` (see [`intersect`](crate::math::intersect));
//! 2. the nearest intersection with the exact plane patch, sphere or torus with
//!    `near ≤ d ≤ far` is found ([`intersect::nearest`](crate::math::intersect::nearest); the torus is a quartic,
//!    [`quartic`](crate::math::quartic));
//! 3. the hit point's exact (s, t) come from inverting the parametrization
//!    ([`intersect::surface_params`](crate::math::intersect::surface_params), periodic parameters wrapped to `[0, 1)`), and
//!    its exact frame from [`Surface::frame`](crate::math::mesh::Surface::frame) carried into eye space as the vertex
//!    shaders carry a vertex's (`glsl/vertex_frame.glsl`): `B = normalize(M₃·b)`,
//!    `N = normalize(M₃⁻ᵀ·n)`, `T = sign(det M₃)·N × B`
//!    ([`Frame::from_normal_tangent`](crate::math::frame::Frame::from_normal_tangent)). `B ⊥ N` holds exactly for any invertible M₃
//!    (`(M₃b)·(M₃⁻ᵀn) = b·n = 0`), so this frame is orthonormal, and normalizing its
//!    columns as `glsl/eye.frag` does changes nothing;
//! 4. lighting is two-sided (see [`crate::math::shading`]): a point seen from behind
//!    is shaded with [`Frame::flipped`](crate::math::frame::Frame::flipped);
//! 5. the bump normal `bump::normal(s, t)` goes to eye space through the frame and
//!    is lit there with the exact per-point light and view vectors:
//!    `shade(normalize([B T N]·n), light_vector(P, N), view_vector(P))`; a sampled
//!    map's LOD comes from the exact derivatives of (s, t) per pixel (ray
//!    differentials, [`shade::st_derivatives`]).
//!
//! Front or back. The GPU's `gl_FrontFacing` is the winding of the projected
//! triangle, that is the side of the surface the *ray* comes from; the reference
//! takes the same side on the exact surface: back when `N·direction > 0`. Under a
//! perspective camera the ray direction is `P/d`, so this is the sign of `N·V`
//! (`V = view_vector(P)`); under an orthographic one the rays are parallel to −z
//! while `V` still points at the eye-space origin, and near a sphere's silhouette
//! `N·V < 0` on the side the camera sees: there only the ray direction agrees with
//! the rasterizer.
//!
//! Output. [`render`] returns a [`Reference`]: the RGBA8 image (RGB quantized as the
//! GPU's UNORM8 write does, `round(255·clamp(c, 0, 1))`, the background where
//! nothing is hit; alpha the coverage), the unquantized colours in levels
//! (`255·c`), and the coverage. With `samples = N` the pixel is sampled at the N×N
//! positions `((i + ½)/N, (j + ½)/N)` and box-filtered: the mean colour, a miss
//! counting as the background, and coverage = the fraction of samples that hit.
//! With one sample, the reference also keeps the (s, t) each pixel centre's ray hit
//! ([`Reference::st`]), the map a report's pixel inspector shows.
//!
//! Edges and depth. The plane patch includes its edges (`min ≤ (x, y) ≤ max`), where
//! the rasterizer applies its top-left rule; the depth range includes both ends, as
//! the GPU's clip volume does. The sphere's poles are single points whose longitude
//! is undefined: there `s = 0` and `B` is [`Surface::frame`](crate::math::mesh::Surface::frame)'s limit direction for
//! `s = 0`, `+x`. On the seams (`s = 0` on the sphere and torus, `t = 0` on the
//! torus) the wrapped parameter is 0, where the mesh also has vertices at 1.

pub mod analytic;
pub mod bake;
pub mod mesh;
pub mod shade;

pub use self::analytic::Tracer;
pub use self::mesh::MeshTracer;
pub use self::shade::Hit;

use crate::asset::bvh::Bvh;
use crate::asset::cache::{AssetCache, SceneAssets};
use crate::asset::{AssetError, Limits};
use crate::math::camera::{PixelCamera, Ray};
use crate::scene::{MeshSpec, Projection, Scene};
use glam::{DMat3, DMat4, DVec2, DVec3};
use rayon::prelude::*;

/// The most sub-pixel positions per pixel side (`samples` = N gives N×N per pixel).
pub const MAX_SAMPLES: u32 = 16;

/// Why a scene has no reference image.
#[derive(Debug, thiserror::Error)]
pub enum ReferenceError {
    #[error(
        "samples = {samples} is out of range: the reference takes 1..={max} sub-pixel positions per pixel side \
         (N×N per pixel; 1 = the pixel centre)",
        max = MAX_SAMPLES
    )]
    /// `samples` outside `1..=MAX_SAMPLES`.
    Samples {
        /// The count asked for.
        samples: u32,
    },
    #[error(
        "the model transform is not invertible (det = {determinant:e}): the reference maps each ray into model \
         space with its inverse; every scale component must be non-zero"
    )]
    /// The model transform has no inverse (a zero scale).
    SingularModel {
        /// The model matrix's determinant.
        determinant: f64,
    },
    /// A scene the reference cannot trace.
    #[error("the exact reference cannot render this scene: {what}")]
    Unsupported {
        /// What it cannot do, in words.
        what: String,
    },
    /// [`RowHooks::stop`] said to stop.
    #[error("stopped after {rows} of {height} rows")]
    Stopped {
        /// The rows rendered before the stop.
        rows: u32,
        /// The image's rows.
        height: u32,
    },
    /// A band could not be written where [`render_bands`]' caller sends it.
    #[error(transparent)]
    Output(#[from] crate::output::OutputError),
    /// A file the scene names could not be read.
    #[error(transparent)]
    Asset(#[from] AssetError),
    /// A mesh file's triangles could not be put in the BVH.
    #[error("{path}: {source}")]
    Mesh {
        /// The mesh file, as the scene names it.
        path: String,
        /// What is wrong with its indices.
        #[source]
        source: crate::asset::bvh::BadIndex,
    },
}

/// How to render the reference.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ReferenceOptions {
    /// Sub-pixel positions per pixel side, `1..=MAX_SAMPLES`: N×N stratified positions
    /// per pixel, box-filtered. 1 samples the pixel centre only.
    pub samples: u32,
}

impl Default for ReferenceOptions {
    fn default() -> Self {
        ReferenceOptions { samples: 1 }
    }
}

/// A reference rendering. Pixel `(col, row)` is entry `row·width + col` of each vector.
#[derive(Clone, Debug)]
pub struct Reference {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// The `samples` it was rendered with (N×N per pixel).
    pub samples: u32,
    /// RGB: [`levels`](Self::levels) quantized as a UNORM8 write; alpha:
    /// `round(255·coverage)` (255 where the surface covers the pixel, 0 where not).
    pub image: image::RgbaImage,
    /// The exact colour in levels (`255·c`, in `0..=255`): the mean over the
    /// pixel's samples, misses counting as the background.
    pub levels: Vec<[f64; 3]>,
    /// The fraction of the pixel's samples that hit the surface (`k/N²`).
    pub coverage: Vec<f64>,
    /// Whether any sample of the pixel hit the surface (`coverage > 0`).
    pub covered: Vec<bool>,
    /// How many pixels are `covered`.
    pub covered_count: usize,
    /// With one sample per pixel, the `(s, t)` its centre's ray hit (`[NaN, NaN]`
    /// where it missed): the same values as [`surface_params`], kept from the trace
    /// so that a report's pixel inspector need not trace the image again. `None` with
    /// more samples (no sample lies on the pixel centre).
    pub st: Option<Vec<[f32; 2]>>,
}

/// Field by field, the `(s, t)` bit for bit (a miss is NaN in both).
impl PartialEq for Reference {
    fn eq(&self, other: &Reference) -> bool {
        let Reference { width, height, samples, image, levels, coverage, covered, covered_count, st } = self;
        let bits = |st: &Option<Vec<[f32; 2]>>| {
            st.as_ref().map(|st| st.iter().map(|p| p.map(f32::to_bits)).collect::<Vec<_>>())
        };
        (*width, *height, *samples, *covered_count) == (other.width, other.height, other.samples, other.covered_count)
            && (image, levels, coverage, covered) == (&other.image, &other.levels, &other.coverage, &other.covered)
            && bits(st) == bits(&other.st)
    }
}

impl Reference {
    /// The index of pixel `(col, row)` in the vectors.
    #[inline]
    pub fn index(&self, col: u32, row: u32) -> usize {
        row as usize * self.width as usize + col as usize
    }

    /// The exact colour of pixel `(col, row)` in levels.
    pub fn level(&self, col: u32, row: u32) -> [f64; 3] {
        self.levels[self.index(col, row)]
    }

    /// The fraction of pixel `(col, row)`'s samples that hit the surface.
    pub fn coverage_at(&self, col: u32, row: u32) -> f64 {
        self.coverage[self.index(col, row)]
    }

    /// Whether any sample of pixel `(col, row)` hit the surface.
    pub fn is_covered(&self, col: u32, row: u32) -> bool {
        self.covered[self.index(col, row)]
    }
}

/// A level (`255·c`) as a UNORM8 write stores it: `round(clamp(level, 0, 255))`.
#[inline]
pub fn quantize_level(level: f64) -> u8 {
    level.clamp(0.0, 255.0).round() as u8
}

/// A colour channel in `0..=1` as a UNORM8 write stores it: `round(255·clamp(c, 0, 1))`.
#[inline]
pub fn unorm8(c: f64) -> u8 {
    quantize_level(255.0 * c)
}

/// Renders `scene`'s exact reference, in parallel over rows, loading the files it
/// names (see [`render_with`]).
pub fn render(scene: &Scene, options: &ReferenceOptions) -> Result<Reference, ReferenceError> {
    check_samples(options)?;
    let assets = AssetCache::new(Limits::default()).assets(scene)?;
    render_with(scene, &assets, options)
}

/// Renders `scene`'s exact reference with its loaded `assets` (those the renderer
/// drew it with, say): on the analytic surface behind a built-in mesh, or on a mesh
/// file's true triangles (see [`mesh`]), the maps sampled as the GPU samples them.
pub fn render_with(
    scene: &Scene,
    assets: &SceneAssets,
    options: &ReferenceOptions,
) -> Result<Reference, ReferenceError> {
    match (&scene.mesh, &assets.mesh) {
        (MeshSpec::File(file), Some(loaded)) => {
            let bvh = Bvh::build(&loaded.mesh)
                .map_err(|source| ReferenceError::Mesh { path: file.path.resolved.display().to_string(), source })?;
            render_traced(&MeshTracer::new(scene, &loaded.mesh, &bvh, assets)?, scene, options.samples)
        }
        (MeshSpec::File(file), None) => Err(ReferenceError::Unsupported {
            what: format!("{} without its mesh loaded", file.path.resolved.display()),
        }),
        _ => render_traced(&Tracer::with_assets(scene, assets)?, scene, options.samples),
    }
}

fn check_samples(options: &ReferenceOptions) -> Result<(), ReferenceError> {
    match options.samples {
        1..=MAX_SAMPLES => Ok(()),
        samples => Err(ReferenceError::Samples { samples }),
    }
}

/// What the pixel loop asks of a prepared scene.
pub trait Trace: Sync {
    /// What the ray through image position `(x, y)` (framebuffer pixels, y down) sees:
    /// the colour, each channel in `[0, 1]`, and the surface's `(s, t)` there; `None`
    /// where the ray misses.
    fn sample(&self, x: f64, y: f64) -> Option<(DVec3, DVec2)>;
}

/// Every pixel of `scene`'s image (its size and background) traced by `tracer` with
/// `n × n` samples, in parallel over rows.
pub fn render_traced(tracer: &impl Trace, scene: &Scene, n: u32) -> Result<Reference, ReferenceError> {
    use rayon::prelude::*;
    check_samples(&ReferenceOptions { samples: n })?;
    let (width, height) = (scene.width as usize, scene.height as usize);
    // Traced straight into the whole image's buffers (no band to copy from), and
    // the RGBA8 image and the coverage flags made from them in parallel too: at 512²
    // the copy and the two serial loops had been 15 ms on one core.
    let mut levels = vec![[0.0; 3]; width * height];
    let mut coverage = vec![0.0; width * height];
    let mut st = vec![[f32::NAN; 2]; if n == 1 { width * height } else { 0 }];
    trace_rows(tracer, scene, n, &RowHooks::NONE, 0, &mut levels, &mut coverage, &mut st)?;
    let mut raw = vec![0u8; width * height * 4];
    let mut covered = vec![false; width * height];
    let row = width.max(1);
    raw.par_chunks_mut(4 * row)
        .zip(covered.par_chunks_mut(row))
        .zip(levels.par_chunks(row).zip(coverage.par_chunks(row)))
        .for_each(|((rgba, covered), (levels, coverage))| {
            for (i, (level, &cov)) in levels.iter().zip(coverage).enumerate() {
                rgba[4 * i..4 * i + 4].copy_from_slice(&rgba_of(*level, cov));
                covered[i] = cov > 0.0;
            }
        });
    let image = image::RgbaImage::from_raw(scene.width, scene.height, raw).ok_or_else(|| {
        ReferenceError::Unsupported { what: format!("an image of {} × {} pixels", scene.width, scene.height) }
    })?;
    let covered_count = covered.par_iter().filter(|&&c| c).count();
    Ok(Reference {
        width: scene.width,
        height: scene.height,
        samples: n,
        image,
        levels,
        coverage,
        covered,
        covered_count,
        st: (n == 1).then_some(st),
    })
}

/// A pixel of [`Reference::image`]: its levels quantized as a UNORM8 write, its
/// coverage as alpha.
fn rgba_of(level: [f64; 3], coverage: f64) -> [u8; 4] {
    let [r, g, b] = level.map(quantize_level);
    [r, g, b, unorm8(coverage)]
}

/// Appends the RGBA8 pixels of `levels` and `coverage` to `rgba`, as
/// [`Reference::image`] has them.
fn push_rgba(levels: &[[f64; 3]], coverage: &[f64], rgba: &mut Vec<u8>) {
    for (level, &cov) in levels.iter().zip(coverage) {
        rgba.extend(rgba_of(*level, cov));
    }
}

/// Pixels a band of [`render_bands`] holds at most (fewer rows on wider images;
/// one row at least): 2²⁰, 32 MiB of f64 levels and coverage, so a reference of any
/// size renders in bounded memory.
pub const BAND_PIXELS: usize = 1 << 20;

/// The bytes a [`Band`] holds a pixel (levels and coverage in f64).
pub const BAND_BYTES_PER_PIXEL: usize = std::mem::size_of::<[f64; 3]>() + std::mem::size_of::<f64>();

/// Consecutive whole rows of a reference, as [`render_bands`] hands them over.
#[derive(Clone, Copy, Debug)]
pub struct Band<'a> {
    /// The first row (0: the top).
    pub first_row: u32,
    /// The rows' exact colours in levels, row by row (see [`Reference::levels`]).
    pub levels: &'a [[f64; 3]],
    /// The rows' coverage (see [`Reference::coverage`]).
    pub coverage: &'a [f64],
    /// The rows' `(s, t)` at the pixel centres (see [`Reference::st`]) when the whole
    /// reference keeps them; empty in the bands of [`render_bands`].
    pub st: &'a [[f32; 2]],
}

impl Band<'_> {
    /// The band's RGBA8 pixels, row by row, as [`Reference::image`] has them.
    pub fn rgba(&self) -> Vec<u8> {
        let mut rgba = Vec::with_capacity(self.levels.len() * 4);
        push_rgba(self.levels, self.coverage, &mut rgba);
        rgba
    }
}

/// What the row loop asks and tells as it goes: whether to stop (asked before each
/// row), and that a row is done (from the worker threads, for a progress bar).
#[derive(Clone, Copy)]
pub struct RowHooks<'a> {
    /// True once the loop should stop: it then ends with [`ReferenceError::Stopped`]
    /// after the rows under way (a row's time at most).
    pub stop: &'a (dyn Fn() -> bool + Sync),
    /// Called once per row rendered.
    pub row_done: &'a (dyn Fn() + Sync),
}

impl RowHooks<'static> {
    /// Never stop, tell nothing.
    pub const NONE: RowHooks<'static> = RowHooks { stop: &|| false, row_done: &|| {} };
}

/// Renders `scene`'s exact reference with its loaded `assets` band by band (at
/// most [`BAND_PIXELS`] pixels each, top first), handing each to `on_band`, so that
/// memory stays bounded whatever the size: the same pixels, bit for bit, as
/// [`render_with`]'s. Stops with [`ReferenceError::Stopped`] once `hooks.stop` says
/// so, and with `on_band`'s first error.
pub fn render_bands(
    scene: &Scene,
    assets: &SceneAssets,
    options: &ReferenceOptions,
    hooks: &RowHooks<'_>,
    on_band: &mut dyn FnMut(Band<'_>) -> Result<(), ReferenceError>,
) -> Result<(), ReferenceError> {
    let rows = (BAND_PIXELS / (scene.width as usize).max(1)).max(1);
    render_row_bands(scene, assets, options, hooks, rows.min(u32::MAX as usize) as u32, on_band)
}

/// [`render_bands`] in bands of `band_rows` rows (the last one shorter; one row at
/// least): the same pixels, bit for bit, whatever the bands.
pub fn render_row_bands(
    scene: &Scene,
    assets: &SceneAssets,
    options: &ReferenceOptions,
    hooks: &RowHooks<'_>,
    band_rows: u32,
    on_band: &mut dyn FnMut(Band<'_>) -> Result<(), ReferenceError>,
) -> Result<(), ReferenceError> {
    check_samples(options)?;
    let n = options.samples;
    let band_pixels = (band_rows.max(1) as usize).saturating_mul(scene.width as usize);
    match (&scene.mesh, &assets.mesh) {
        (MeshSpec::File(file), Some(loaded)) => {
            let bvh = Bvh::build(&loaded.mesh)
                .map_err(|source| ReferenceError::Mesh { path: file.path.resolved.display().to_string(), source })?;
            let tracer = MeshTracer::new(scene, &loaded.mesh, &bvh, assets)?;
            bands_traced(&tracer, scene, n, false, hooks, band_pixels, on_band)
        }
        (MeshSpec::File(file), None) => Err(ReferenceError::Unsupported {
            what: format!("{} without its mesh loaded", file.path.resolved.display()),
        }),
        _ => bands_traced(&Tracer::with_assets(scene, assets)?, scene, n, false, hooks, band_pixels, on_band),
    }
}

/// The row loop: bands of at most `band_pixels` pixels (whole rows, one at least),
/// each rendered in parallel over its rows; with one sample and `keep_st`, each
/// pixel centre's `(s, t)` kept too ([`Band::st`]).
fn bands_traced(
    tracer: &impl Trace,
    scene: &Scene,
    n: u32,
    keep_st: bool,
    hooks: &RowHooks<'_>,
    band_pixels: usize,
    on_band: &mut dyn FnMut(Band<'_>) -> Result<(), ReferenceError>,
) -> Result<(), ReferenceError> {
    check_samples(&ReferenceOptions { samples: n })?;
    let (width, height) = (scene.width as usize, scene.height as usize);
    if width == 0 || height == 0 {
        return Ok(());
    }
    let keep_st = keep_st && n == 1;
    let band_rows = (band_pixels / width).clamp(1, height);
    let mut levels = vec![[0.0; 3]; band_rows * width];
    let mut coverage = vec![0.0; band_rows * width];
    let mut st = vec![[f32::NAN; 2]; if keep_st { band_rows * width } else { 0 }];
    for first in (0..height).step_by(band_rows) {
        let rows = band_rows.min(height - first);
        let (levels, coverage) = (&mut levels[..rows * width], &mut coverage[..rows * width]);
        let st = if keep_st { &mut st[..rows * width] } else { &mut [] };
        trace_rows(tracer, scene, n, hooks, first, levels, coverage, st)?;
        on_band(Band { first_row: first as u32, levels, coverage, st })?;
    }
    Ok(())
}

/// Traces the whole rows from `first` that `levels` and `coverage` hold (and the
/// pixel centres' `(s, t)` into `st` unless it is empty), in parallel over rows.
#[allow(clippy::too_many_arguments)]
fn trace_rows(
    tracer: &impl Trace,
    scene: &Scene,
    n: u32,
    hooks: &RowHooks<'_>,
    first: usize,
    levels: &mut [[f64; 3]],
    coverage: &mut [f64],
    st: &mut [[f32; 2]],
) -> Result<(), ReferenceError> {
    use std::sync::atomic::{AtomicBool, AtomicU32, Ordering::Relaxed};
    let width = scene.width as usize;
    if width == 0 {
        return Ok(());
    }
    let stopped = AtomicBool::new(false);
    let done = AtomicU32::new(first as u32);
    let row = |i: usize, levels: &mut [[f64; 3]], coverage: &mut [f64], mut st: Option<&mut [[f32; 2]]>| {
        if stopped.load(Relaxed) || (hooks.stop)() {
            stopped.store(true, Relaxed);
            return;
        }
        for col in 0..width {
            let (level, cov, at) = pixel(tracer, scene.background, col as u32, (first + i) as u32, n);
            (levels[col], coverage[col]) = (level, cov);
            if let Some(st) = st.as_deref_mut() {
                st[col] = at;
            }
        }
        done.fetch_add(1, Relaxed);
        (hooks.row_done)();
    };
    let lines = levels.par_chunks_mut(width).zip(coverage.par_chunks_mut(width)).enumerate();
    if st.is_empty() {
        lines.for_each(|(i, (l, c))| row(i, l, c, None));
    } else {
        lines.zip(st.par_chunks_mut(width)).for_each(|((i, (l, c)), st)| row(i, l, c, Some(st)));
    }
    if stopped.into_inner() {
        return Err(ReferenceError::Stopped { rows: done.into_inner(), height: scene.height });
    }
    Ok(())
}

/// The exact `(s, t)` of the surface point each pixel centre sees, row 0 (the top)
/// first, `[NaN, NaN]` where the ray misses: what the pages' pixel inspector shows
/// (`bumpmap serve`'s `/st.bin`, the reports' viewer). On a mesh file, the (s, t)
/// interpolated on its true triangles.
pub fn surface_params(scene: &Scene) -> Result<Vec<[f32; 2]>, ReferenceError> {
    let assets = AssetCache::new(Limits::default()).assets(scene)?;
    let camera = PixelCamera::new(&scene.camera, scene.width, scene.height);
    match (&scene.mesh, &assets.mesh) {
        (MeshSpec::File(file), Some(loaded)) => {
            let bvh = Bvh::build(&loaded.mesh)
                .map_err(|source| ReferenceError::Mesh { path: file.path.resolved.display().to_string(), source })?;
            let tracer = MeshTracer::new(scene, &loaded.mesh, &bvh, &assets)?;
            Ok(params_of(scene, &camera, |ray| tracer.hit(ray)))
        }
        (MeshSpec::File(file), None) => Err(ReferenceError::Unsupported {
            what: format!("{} without its mesh loaded", file.path.resolved.display()),
        }),
        _ => {
            let tracer = Tracer::with_assets(scene, &assets)?;
            Ok(params_of(scene, &camera, |ray| tracer.hit(ray)))
        }
    }
}

/// Each pixel centre's (s, t) where `hit` finds the surface, in parallel over rows.
fn params_of(scene: &Scene, camera: &PixelCamera, hit: impl Fn(&Ray) -> Option<Hit> + Sync) -> Vec<[f32; 2]> {
    let width = scene.width as usize;
    let mut st = vec![[f32::NAN; 2]; width * scene.height as usize];
    st.par_chunks_mut(width.max(1)).enumerate().for_each(|(row, line)| {
        for (col, out) in line.iter_mut().enumerate() {
            if let Some(hit) = hit(&camera.pixel_ray(col as u32, row as u32)) {
                *out = [hit.st.x as f32, hit.st.y as f32];
            }
        }
    });
    st
}

/// Pixel `(col, row)` with `n × n` samples: (colour in levels, coverage, the `(s, t)`
/// of the last sample that hit, `[NaN, NaN]` if none did: with one sample, the pixel
/// centre's); a miss counts as the `background`.
fn pixel(tracer: &impl Trace, background: DVec3, col: u32, row: u32, n: u32) -> ([f64; 3], f64, [f32; 2]) {
    let step = 1.0 / n as f64;
    let mut sum = DVec3::ZERO;
    let mut hits = 0u32;
    let mut st = [f32::NAN; 2];
    for j in 0..n {
        let y = row as f64 + (j as f64 + 0.5) * step;
        for i in 0..n {
            let x = col as f64 + (i as f64 + 0.5) * step;
            match tracer.sample(x, y) {
                Some((c, at)) => {
                    sum += c;
                    hits += 1;
                    st = [at.x as f32, at.y as f32];
                }
                None => sum += background,
            }
        }
    }
    let count = (n * n) as f64;
    ((255.0 * (sum / count)).to_array(), hits as f64 / count, st)
}

/// The camera and the model transform as both tracers use them.
#[derive(Clone, Copy, Debug)]
pub(crate) struct View {
    pub(crate) camera: PixelCamera,
    /// The camera's per-pixel ray derivatives, in model coordinates.
    pub(crate) ray_derivatives: [Ray; 2],
    /// Eye → model.
    to_model: DMat4,
    /// `M₃`: carries tangents from model to eye coordinates.
    pub(crate) linear: DMat3,
    /// `M₃⁻ᵀ`: carries normals.
    pub(crate) normal_matrix: DMat3,
    /// `sign(det M₃)`: −1 for a mirroring transform.
    pub(crate) handedness: f64,
}

impl View {
    /// Fails for a singular model transform and for cameras outside what the scene
    /// parser accepts (possible in scenes built in code).
    fn new(scene: &Scene) -> Result<View, ReferenceError> {
        check_camera(scene)?;
        let model = scene.model.matrix();
        let linear = DMat3::from_mat4(model);
        let determinant = linear.determinant();
        if !(determinant != 0.0 && determinant.is_finite()) {
            return Err(ReferenceError::SingularModel { determinant });
        }
        let to_model = model.inverse();
        if !to_model.is_finite() {
            return Err(ReferenceError::SingularModel { determinant });
        }
        let camera = PixelCamera::new(&scene.camera, scene.width, scene.height);
        Ok(View {
            camera,
            ray_derivatives: camera.ray_derivatives().map(|d| d.transformed_derivative(&to_model)),
            to_model,
            linear,
            normal_matrix: linear.inverse().transpose(),
            handedness: determinant.signum(),
        })
    }

    /// The eye-space `ray` in model coordinates, still parametrized by eye depth.
    pub(crate) fn ray_in_model(&self, ray: &Ray) -> Ray {
        ray.transformed(&self.to_model)
    }
}

/// The scene parser's ranges for the camera, for scenes built in code.
fn check_camera(scene: &Scene) -> Result<(), ReferenceError> {
    let unsupported = |what: String| Err(ReferenceError::Unsupported { what });
    let c = &scene.camera;
    let near_ok = match c.projection {
        Projection::Perspective { fov_y_deg } => {
            if !(fov_y_deg > 0.0 && fov_y_deg < 180.0) {
                return unsupported(format!("a perspective camera with fov_y_deg = {fov_y_deg} (needs 0 < fov < 180)"));
            }
            c.near > 0.0
        }
        Projection::Orthographic { .. } => c.near >= 0.0,
    };
    if !(near_ok && c.near < c.far && c.far.is_finite()) {
        return unsupported(format!(
            "a camera with near = {} and far = {} (needs 0 < near < far for perspective, 0 ≤ near < far for \
             orthographic)",
            c.near, c.far
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::atomic::{AtomicU32, Ordering};

    fn scene(overrides: &[&str]) -> Scene {
        let o: Vec<String> = overrides.iter().map(|s| s.to_string()).collect();
        Scene::parse(crate::scene::DEFAULT_SCENE_TOML, "default", &o).unwrap()
    }

    #[test]
    fn bands_of_any_height_give_the_whole_images_numbers_bit_for_bit() {
        let s = scene(&["width=37", "height=29"]);
        let assets = SceneAssets::default();
        let tracer = Tracer::with_assets(&s, &assets).unwrap();
        let whole = render_traced(&tracer, &s, 2).unwrap();
        assert!(whole.covered_count > 0 && whole.covered_count < 37 * 29, "edges in view");
        // 1 row, 4 rows (the last band 1), 7 rows (the last 1), and a band under one row.
        for band_pixels in [37, 4 * 37 + 5, 7 * 37, 3] {
            let (mut levels, mut coverage, mut rgba, mut firsts) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
            bands_traced(&tracer, &s, 2, false, &RowHooks::NONE, band_pixels, &mut |band| {
                firsts.push(band.first_row);
                levels.extend_from_slice(band.levels);
                coverage.extend_from_slice(band.coverage);
                rgba.extend(band.rgba());
                Ok(())
            })
            .unwrap();
            let rows = (band_pixels / 37).max(1) as u32;
            assert_eq!(firsts, (0..29).step_by(rows as usize).collect::<Vec<u32>>(), "{band_pixels}");
            assert_eq!(levels, whole.levels, "{band_pixels}");
            assert_eq!(coverage, whole.coverage, "{band_pixels}");
            assert_eq!(rgba, whole.image.as_raw().as_slice(), "{band_pixels}");
        }
    }

    #[test]
    fn the_row_loop_stops_when_asked_and_hands_over_no_band_after() {
        let s = scene(&["width=16", "height=40"]);
        let assets = SceneAssets::default();
        let tracer = Tracer::with_assets(&s, &assets).unwrap();
        let rows = AtomicU32::new(0);
        let stop = || rows.load(Ordering::SeqCst) >= 12;
        let row_done = || {
            rows.fetch_add(1, Ordering::SeqCst);
        };
        let hooks = RowHooks { stop: &stop, row_done: &row_done };
        let mut bands = 0u32;
        let err = bands_traced(&tracer, &s, 1, false, &hooks, 16 * 5, &mut |_| {
            bands += 1;
            Ok(())
        })
        .unwrap_err();
        // Bands of 5 rows: the two before the 12th row are handed over whole; the
        // band under way when the stop comes is not (on 2 cores: 13 rows done, 2 bands;
        // with a thread a row, the third band may finish before any row sees the stop).
        let ReferenceError::Stopped { rows: done, height: 40 } = err else { panic!("{err}") };
        assert!((2..=3).contains(&bands), "{bands} bands");
        assert!(done >= 12 && done > bands * 5 - 1 && done <= bands * 5 + 5, "{done} rows, {bands} bands");
        assert_eq!(ReferenceError::Stopped { rows: 12, height: 40 }.to_string(), "stopped after 12 of 40 rows");
    }
}
