//! The renderer: scenes in, pixels out, on one long-lived device with several
//! frames in flight.
//!
//! This layer maps a [`Scene`] onto the GPU layer's plain values: the uniform
//! block (`uniforms`), a pipeline key from the [`Variant`] and the scene's
//! pattern, model and light (`programs`), the mesh's vertex and index bytes, the
//! textures of its maps (a material), and the Vulkan clip-space conventions (y
//! flip, depth range) around the camera's pixel → ray mapping
//! (`crate::math::camera`).
//!
//! Assets: the renderer keeps an [`AssetCache`], so the frames of a job, a stream
//! or a suite that name the same files load them once; and it keeps the mesh and
//! the material on the device while frames keep using them (replaced ones are
//! destroyed after the frames in flight that use them).
//!
//! Three ways to drive it, from most to least control:
//! - [`Renderer::submit`] returns a [`Ticket`] at once; [`Renderer::wait`] redeems it
//!   for the frame's [`Pixels`], read where the GPU wrote them. Up to
//!   [`Renderer::frames_in_flight`] tickets may be outstanding, so the host can read
//!   one frame while the device draws the next.
//! - [`Renderer::stream`] keeps the ring full over a sequence of frames and hands
//!   each one to a closure in submission order, with the tag the caller gave it.
//! - [`Renderer::render`] / [`Renderer::render_variant`]: one frame, as an owned image.
//!
//! ```
//! use bumpmap::render::{Renderer, RendererOptions, Variant};
//! use bumpmap::scene::Scene;
//! # fn main() -> Result<(), Box<dyn std::error::Error>> {
//! let mut renderer = Renderer::new(&RendererOptions::default())?;
//! let scene = Scene::parse(bumpmap::scene::DEFAULT_SCENE_TOML, "default", &["width=32".into(), "height=32".into()])?;
//! let first = renderer.submit(&scene, Variant::SURFACE_LOCAL)?;
//! let second = renderer.submit(&scene, Variant::EYE)?; // drawn while we read the first
//! let local = renderer.wait(first)?.to_image();
//! let eye = renderer.wait(second)?.to_image();
//! assert_eq!((local.dimensions(), eye.dimensions()), ((32, 32), (32, 32)));
//!
//! // A stream hands each frame back with its tag: here, its variant's name.
//! let frames = [Variant::SURFACE_LOCAL, Variant::EYE].map(|v| (&scene, v, v.name()));
//! let mut seen = Vec::new();
//! renderer.stream(frames, |name, pixels| {
//!     seen.push((name, pixels.width));
//!     Ok::<_, bumpmap::render::RenderError>(())
//! })?;
//! assert_eq!(seen, [("surface-local", 32), ("eye", 32)]);
//! # Ok(()) }
//! ```
//!
//! Teardown: the renderer owns everything it made on the device; its `Drop` waits
//! for the device and destroys them before the context goes.

mod coverage;
/// The codes and ids the shaders share with Rust (`build.rs` writes `interface.glsl` from it).
pub mod interface;
pub(crate) mod programs;
pub(crate) mod uniforms;
mod variant;

pub use crate::gpu::{DeviceChoice, Pixels, ReadbackPath, Ticket, Validation, DEFAULT_FRAMES_IN_FLIGHT};
pub use variant::{AblationStep, Variant};

use crate::asset::cache::{AssetCache, SampledTexture, SceneAssets};
use crate::asset::mipmap::MipChain;
use crate::asset::texture::Texture;
use crate::asset::{AssetError, ErrorKind, Limits};
use crate::gpu::{
    Context, ContextOptions, DeviceInfo, Draw, FrameRing, Garbage, Geometry, GpuError, Material, Pipelines,
    TextureDesc, ValidationMonitor, Winding,
};
use crate::math::mesh::Mesh;
use crate::scene::{MeshSpec, Scene, SceneError};
use std::borrow::Borrow;
use std::collections::VecDeque;
use std::mem::ManuallyDrop;
use std::sync::Arc;
use std::time::Duration;
use uniforms::Uniforms;

/// Why a frame could not be rendered.
#[derive(Debug, thiserror::Error)]
pub enum RenderError {
    /// The scene asks for something this device cannot do (e.g. an image larger
    /// than its limit); the message names the key and where it was set.
    #[error(transparent)]
    Scene(#[from] SceneError),
    /// The GPU layer failed (out of memory, device lost, a timed-out wait, …).
    #[error(transparent)]
    Gpu(#[from] GpuError),
    /// A file the scene names could not be used.
    #[error(transparent)]
    Asset(#[from] AssetError),
}

impl RenderError {
    /// Whether the device is gone.
    pub fn is_device_lost(&self) -> bool {
        matches!(self, RenderError::Gpu(e) if e.is_device_lost())
    }

    /// The GPU layer's error, when that is what failed.
    pub fn gpu(&self) -> Option<&GpuError> {
        match self {
            RenderError::Gpu(e) => Some(e),
            RenderError::Scene(_) | RenderError::Asset(_) => None,
        }
    }
}

/// How to create a [`Renderer`].
#[derive(Clone, Debug)]
pub struct RendererOptions {
    /// Which physical device to render on (default: prefer a CPU device, lavapipe).
    pub device: DeviceChoice,
    /// Off by default: the library loads no layer unless asked.
    pub validation: Validation,
    /// The bound on waiting for one frame (default 60 s).
    pub wait_timeout: Duration,
    /// Frames in flight, `1..=MAX_FRAMES_IN_FLIGHT` (default 2).
    pub frames_in_flight: usize,
    /// How frames reach the host (default: in place on a CPU device, else a copy).
    pub readback: ReadbackPath,
}

impl Default for RendererOptions {
    fn default() -> Self {
        let gpu = ContextOptions::default();
        RendererOptions {
            device: gpu.device,
            validation: gpu.validation,
            wait_timeout: gpu.wait_timeout,
            frames_in_flight: DEFAULT_FRAMES_IN_FLIGHT,
            readback: gpu.readback,
        }
    }
}

/// The mesh on the device and the spec it was built from.
struct CurrentMesh {
    spec: MeshSpec,
    geometry: Geometry,
}

/// The material on the device and the textures it was made from (`None`: the
/// 1×1 stand-in). Holding the textures keeps their identity (`Arc::ptr_eq`) valid.
struct CurrentMaterial {
    normal: Option<Arc<SampledTexture>>,
    color: Option<Arc<SampledTexture>>,
    material: Material,
}

/// What the renderer made on the device.
struct DeviceObjects {
    pipelines: Pipelines,
    ring: FrameRing,
    /// `None` until the first frame.
    mesh: Option<CurrentMesh>,
    /// `None` until the first frame.
    material: Option<CurrentMaterial>,
}

impl DeviceObjects {
    /// # Safety
    /// `ctx` made them, and no frame submitted on the ring is pending.
    unsafe fn destroy(self, ctx: &mut Context) {
        // SAFETY: no frame is pending (this function's contract), and each of these
        // was made on `ctx`: the current mesh, the ring with whatever it retired, then
        // the pipelines the ring's frames were recorded with.
        unsafe {
            if let Some(mesh) = self.mesh {
                mesh.geometry.destroy(ctx);
            }
            if let Some(material) = self.material {
                material.material.destroy(ctx);
            }
            self.ring.destroy(ctx);
            self.pipelines.destroy(ctx);
        }
    }
}

/// Renders scenes on one device; see the module docs.
pub struct Renderer {
    /// Taken and destroyed in `Drop`, before the context goes.
    gpu: ManuallyDrop<DeviceObjects>,
    validation: Validation,
    assets: AssetCache,
    /// Declared last: dropped after `Drop for Renderer` destroyed `gpu`.
    ctx: Context,
}

impl Renderer {
    /// Opens the device (see [`RendererOptions`]) and creates the frame ring.
    pub fn new(options: &RendererOptions) -> Result<Renderer, RenderError> {
        let mut ctx = Context::headless(&ContextOptions {
            device: options.device.clone(),
            validation: options.validation,
            wait_timeout: options.wait_timeout,
            readback: options.readback,
        })?;
        let pipelines = Pipelines::new(&ctx)?;
        let uniform_size = std::mem::size_of::<Uniforms>() as u64;
        let ring = match FrameRing::new(&mut ctx, pipelines.set_layout, options.frames_in_flight, uniform_size) {
            Ok(ring) => ring,
            Err(e) => {
                // SAFETY: made on `ctx` just now; nothing was recorded with it.
                unsafe { pipelines.destroy(&ctx) };
                return Err(e.into());
            }
        };
        let gpu = ManuallyDrop::new(DeviceObjects { pipelines, ring, mesh: None, material: None });
        let assets = AssetCache::new(Limits::default());
        let renderer = Renderer { gpu, validation: options.validation, assets, ctx };
        check_validation(&renderer.ctx, renderer.validation, || "device setup".to_string())?;
        Ok(renderer)
    }

    /// The device this renderer draws on.
    pub fn device_info(&self) -> &DeviceInfo {
        self.ctx.device_info()
    }

    /// Whether the validation layer is loaded.
    pub fn validation_active(&self) -> bool {
        self.ctx.validation_active()
    }

    /// Whether frames are read where they were rendered (no copy; CPU devices).
    pub fn reads_in_place(&self) -> bool {
        self.ctx.reads_in_place()
    }

    /// How many frames may be in flight at once.
    pub fn frames_in_flight(&self) -> usize {
        self.gpu.ring.capacity()
    }

    /// Counts validation failures and leaks, also those reported after this
    /// renderer is dropped.
    pub fn validation_monitor(&self) -> ValidationMonitor {
        self.ctx.validation_monitor()
    }

    /// Names of GPU allocations still live (the ring's, the mesh's and any retired
    /// geometry waiting for its frames).
    pub fn live_allocations(&self) -> Vec<String> {
        self.ctx.live_allocations()
    }

    /// The loaded assets, kept between frames.
    pub fn assets(&self) -> &AssetCache {
        &self.assets
    }

    /// Takes `cache` as this renderer's asset cache (in place of its own): assets
    /// loaded before the device was opened ([`crate::compare::compare_opening`]'s
    /// reference) are then not loaded again.
    pub fn adopt_assets(&mut self, cache: AssetCache) {
        self.assets = cache;
    }

    /// `scene`'s assets as this renderer draws them (loaded once, from its cache):
    /// what the CPU reference of a compared scene samples.
    pub fn scene_assets(&mut self, scene: &Scene) -> Result<SceneAssets, AssetError> {
        self.assets.assets(scene)
    }

    /// How many replaced meshes and materials still wait for frames in flight.
    pub fn retired_pending(&self) -> usize {
        self.gpu.ring.retired_pending()
    }

    /// Checks, without drawing, what [`submit`](Self::submit) would refuse in
    /// `scene` before it touches the device: a size beyond the device's limit, an
    /// asset that cannot be loaded or lacks what `variant` needs (assets are loaded
    /// into the cache, as a render would).
    pub fn check(&mut self, scene: &Scene, variant: Variant) -> Result<(), RenderError> {
        self.check_size(scene)?;
        let assets = self.assets.assets(scene)?;
        check_assets(scene, &assets, variant)
    }

    /// Records and submits one frame of `scene` drawn as `variant`, and returns at
    /// once. Fails with a usage error if all [`frames_in_flight`](Self::frames_in_flight)
    /// slots hold frames that were not waited for yet.
    pub fn submit(&mut self, scene: &Scene, variant: Variant) -> Result<Ticket, RenderError> {
        self.submit_rows(scene, variant, 0..scene.height)
    }

    /// [`submit`](Self::submit) for the frame's `rows` alone (a band, top row
    /// first): the frame's viewport moved up by `rows.start` over a target
    /// `rows.len()` rows high, so the band's pixels are the whole frame's, and a
    /// frame of any height renders in the memory of a band. Fails with a usage error
    /// for an empty band or one past the frame's last row.
    pub fn submit_rows(
        &mut self,
        scene: &Scene,
        variant: Variant,
        rows: std::ops::Range<u32>,
    ) -> Result<Ticket, RenderError> {
        self.check_size(scene)?;
        let assets = self.assets.assets(scene)?;
        check_assets(scene, &assets, variant)?;
        let DeviceObjects { pipelines, ring, mesh, material } = &mut *self.gpu;
        let geometry = prepare_mesh(mesh, ring, &mut self.ctx, &scene.mesh, &assets)?;
        let material = prepare_material(material, ring, &mut self.ctx, pipelines.material_layout, &assets)?;
        let pipeline = pipelines.get(&self.ctx, programs::pipeline_key(scene, &assets, variant))?;
        let mut uniforms = Uniforms::from_scene(scene);
        if let Some(map) = &assets.normal_map {
            uniforms.set_normal_encoding(&map.encoding);
        }
        let bg = scene.background;
        // sign(det MV), as the uniforms carry it for the shaders.
        let mirrored = uniforms.model_view_handedness < 0.0;
        let draw = Draw {
            pipeline,
            geometry,
            material,
            uniforms: bytemuck::bytes_of(&uniforms),
            width: scene.width,
            height: scene.height,
            rows,
            // Alpha 0: pixels the surface does not cover (the shaders write alpha 1).
            // No clear at all when the plane provably writes every pixel.
            clear: (!coverage::covers_every_pixel(scene)).then_some([bg.x as f32, bg.y as f32, bg.z as f32, 0.0]),
            // Triangles are counter-clockwise seen from the normal side, and the
            // image is upright, so front faces are counter-clockwise on screen
            // unless the model transform mirrors.
            front_face: if mirrored { Winding::Clockwise } else { Winding::CounterClockwise },
            label: format!("frame {} ({variant})", ring.submitted()),
        };
        let ticket = ring.submit(&mut self.ctx, &draw)?;
        check_validation(&self.ctx, self.validation, || format!("submitting frame {} ({variant})", ticket.index()))?;
        Ok(ticket)
    }

    /// Waits for a submitted frame (bounded by the wait timeout) and returns its
    /// pixels, valid until the renderer is used again.
    pub fn wait(&mut self, ticket: Ticket) -> Result<Pixels<'_>, RenderError> {
        let index = ticket.index();
        let pixels = self.gpu.ring.wait(&mut self.ctx, ticket)?;
        check_validation(&self.ctx, self.validation, || format!("frame {index}"))?;
        Ok(pixels)
    }

    /// Whether a submitted frame has finished, without waiting for it.
    pub fn is_done(&self, ticket: &Ticket) -> Result<bool, RenderError> {
        Ok(self.gpu.ring.is_done(&self.ctx, ticket)?)
    }

    /// Renders a sequence of frames with the ring kept full, and hands each finished
    /// frame to `each` with the tag the caller gave it, in submission order: the tag
    /// says which frame the pixels are (an index, a file to write, a test case).
    /// On an error the frames still in flight are waited for and dropped, with
    /// their tags, so the renderer stays usable.
    pub fn stream<S, T, E, F>(&mut self, frames: impl IntoIterator<Item = (S, Variant, T)>, each: F) -> Result<(), E>
    where
        S: Borrow<Scene>,
        E: From<RenderError>,
        F: FnMut(T, Pixels<'_>) -> Result<(), E>,
    {
        let frames = frames.into_iter().map(|(scene, variant, tag)| {
            let rows = 0..scene.borrow().height;
            (scene, variant, rows, tag)
        });
        self.stream_rows(frames, each)
    }

    /// [`stream`](Self::stream) of bands: each frame is the given rows of its scene's
    /// image ([`submit_rows`](Self::submit_rows)), its pixels those rows alone.
    pub fn stream_rows<S, T, E, F>(
        &mut self,
        frames: impl IntoIterator<Item = (S, Variant, std::ops::Range<u32>, T)>,
        mut each: F,
    ) -> Result<(), E>
    where
        S: Borrow<Scene>,
        E: From<RenderError>,
        F: FnMut(T, Pixels<'_>) -> Result<(), E>,
    {
        let mut queue: VecDeque<(Ticket, T)> = VecDeque::new();
        let result = (|| {
            for (scene, variant, rows, tag) in frames {
                if queue.len() == self.frames_in_flight() {
                    if let Some((ticket, tag)) = queue.pop_front() {
                        each(tag, self.wait(ticket)?)?;
                    }
                }
                queue.push_back((self.submit_rows(scene.borrow(), variant, rows)?, tag));
            }
            while let Some((ticket, tag)) = queue.pop_front() {
                each(tag, self.wait(ticket)?)?;
            }
            Ok(())
        })();
        if result.is_err() {
            for (ticket, _) in queue {
                let _ = self.gpu.ring.finish(&mut self.ctx, ticket);
            }
        }
        result
    }

    /// Renders `scene` in its own convention, as an owned image whose alpha is the
    /// coverage (255 where the surface covers the pixel centre, 0 elsewhere).
    pub fn render(&mut self, scene: &Scene) -> Result<image::RgbaImage, RenderError> {
        self.render_variant(scene, Variant::Convention(scene.convention))
    }

    /// Renders `scene` drawn as `variant` (another convention, or the flat floor).
    pub fn render_variant(&mut self, scene: &Scene, variant: Variant) -> Result<image::RgbaImage, RenderError> {
        let ticket = self.submit(scene, variant)?;
        Ok(self.wait(ticket)?.to_image())
    }

    fn check_size(&self, scene: &Scene) -> Result<(), SceneError> {
        let info = self.ctx.device_info();
        let max = info.max_image_dimension_2d;
        for (key, value) in [("width", scene.width), ("height", scene.height)] {
            if value == 0 || value > max {
                return Err(SceneError::Key {
                    at: scene.origin_of(key).unwrap_or("the scene").to_string(),
                    key: key.to_string(),
                    message: format!(
                        "{key} = {value} is beyond the limit of device \"{}\": must be in 1..={max}",
                        info.name
                    ),
                });
            }
        }
        Ok(())
    }
}

/// What a scene's assets must have for its variant: texture coordinates for a map,
/// an analytic surface for the exact-frame attribution step.
fn check_assets(scene: &Scene, assets: &SceneAssets, variant: Variant) -> Result<(), RenderError> {
    if let (Some(mesh), Some(_), MeshSpec::File(file)) = (&assets.mesh, &assets.normal_map, &scene.mesh) {
        if let Some(p) = mesh.primitives.iter().find(|p| !p.has_st) {
            let why = format!("{} has no texture coordinates, which a {} needs", p.name, scene.bump.name());
            return Err(AssetError { path: file.path.resolved.clone(), kind: ErrorKind::Missing(why) }.into());
        }
    }
    if variant == Variant::Ablation(AblationStep::ExactFrame) && programs::surface_kind(&scene.mesh).is_none() {
        return Err(SceneError::Key {
            at: scene.origin_of("mesh.shape").unwrap_or("the scene").to_string(),
            key: "mesh.shape".into(),
            message: format!(
                "mesh.shape = {:?}: the exact-frame attribution step needs an analytic surface (plane, sphere, \
                 torus), and a mesh file has none",
                scene.mesh.shape()
            ),
        }
        .into());
    }
    Ok(())
}

/// The geometry of `spec`, built (or taken from the loaded mesh file) if the
/// current mesh is another: the old one is retired, destroyed once the frames in
/// flight that draw it are finished.
fn prepare_mesh<'a>(
    current: &'a mut Option<CurrentMesh>,
    ring: &mut FrameRing,
    ctx: &mut Context,
    spec: &MeshSpec,
    assets: &SceneAssets,
) -> Result<&'a Geometry, GpuError> {
    if let Some(stale) = current.take_if(|m| &m.spec != spec) {
        ring.retire(ctx, Garbage::Geometry(stale.geometry))?;
    }
    let mesh = match current {
        Some(mesh) => mesh,
        None => {
            let built;
            let mesh = match &assets.mesh {
                Some(loaded) => &loaded.mesh,
                None => {
                    built = Mesh::build(spec).expect("a built-in surface (a mesh file comes with its assets)");
                    &built
                }
            };
            let geometry = Geometry::new(ctx, "mesh", mesh.vertex_bytes(), &mesh.indices)?;
            current.insert(CurrentMesh { spec: spec.clone(), geometry })
        }
    };
    Ok(&mesh.geometry)
}

/// The material of the scene's textures, made if the current one is of others
/// (the old one is retired as a mesh is). A missing texture is a 1×1 stand-in: a
/// flat normal (0.5, 0.5, 1) or white.
fn prepare_material<'a>(
    current: &'a mut Option<CurrentMaterial>,
    ring: &mut FrameRing,
    ctx: &mut Context,
    layout: ash::vk::DescriptorSetLayout,
    assets: &SceneAssets,
) -> Result<&'a Material, GpuError> {
    let normal = assets.normal_map.as_ref().map(|m| m.texture.clone());
    let color = assets.base_color.clone();
    let same = |a: &Option<Arc<SampledTexture>>, b: &Option<Arc<SampledTexture>>| match (a, b) {
        (Some(a), Some(b)) => Arc::ptr_eq(a, b),
        (None, None) => true,
        _ => false,
    };
    if let Some(stale) = current.take_if(|m| !(same(&m.normal, &normal) && same(&m.color, &color))) {
        ring.retire(ctx, Garbage::Material(stale.material))?;
    }
    if current.is_none() {
        let flat = MipChain::single(Texture::from_fn(1, 1, |_, _| [0.5, 0.5, 1.0, 1.0]));
        let white = MipChain::single(Texture::from_fn(1, 1, |_, _| [1.0; 4]));
        let name = |t: &Option<Arc<SampledTexture>>, what: &str| {
            t.as_ref().map_or_else(|| format!("{what} (none)"), |t| format!("{what} {}", t.origin))
        };
        fn desc<'t>(t: &'t Option<Arc<SampledTexture>>, stand_in: &'t MipChain, name: &'t str) -> TextureDesc<'t> {
            TextureDesc {
                name,
                chain: t.as_ref().map_or(stand_in, |t| &t.chain),
                sampler: t.as_ref().map_or_else(Default::default, |t| t.sampling.sampler()),
            }
        }
        let (normal_name, color_name) = (name(&normal, "normal map"), name(&color, "base colour"));
        let material = Material::new(
            ctx,
            layout,
            "material",
            &desc(&normal, &flat, &normal_name),
            &desc(&color, &white, &color_name),
        )?;
        *current = Some(CurrentMaterial { normal, color, material });
    }
    let made = current.as_mut().expect("made above");
    made.material.settle(ctx)?;
    Ok(&made.material)
}

/// With validation required, any error the layer reported fails the frame.
/// `during` names the work, and is only formatted when there is an error.
fn check_validation(ctx: &Context, validation: Validation, during: impl FnOnce() -> String) -> Result<(), GpuError> {
    let (count, messages) = ctx.take_validation_errors();
    if count > 0 && validation == Validation::Required {
        return Err(GpuError::Validation {
            count,
            during: during(),
            first: messages.first().cloned().unwrap_or_default(),
        });
    }
    Ok(())
}

impl Drop for Renderer {
    fn drop(&mut self) {
        // SAFETY: `gpu` is taken here, in `drop`, and never touched again.
        let gpu = unsafe { ManuallyDrop::take(&mut self.gpu) };
        if let Err(e) = self.ctx.wait_idle() {
            log::debug!("tearing the renderer down: {e}");
        }
        // SAFETY: the device is idle, or lost (when the wait fails at once, no frame
        // runs any more and destroying is allowed), so no frame is pending; `gpu` was
        // made on `self.ctx`, which is dropped after this.
        unsafe { gpu.destroy(&mut self.ctx) };
    }
}

/// How many pixels a frame covers (alpha ≠ 0).
pub fn covered_pixels(pixels: &Pixels) -> usize {
    (0..pixels.height).map(|y| pixels.row(y).chunks_exact(4).filter(|p| p[3] != 0).count()).sum()
}
