//! The renderer: scenes in, pixels out, on one long-lived device with several
//! frames in flight.
//!
//! This layer maps a [`Scene`] onto the GPU layer's plain values: the uniform
//! block ([`uniforms`]), a pipeline key from the [`Variant`] and the scene's
//! pattern, model and light (`programs`), the mesh's vertex and index bytes, and
//! the Vulkan clip-space conventions (y flip, depth range) around the camera's
//! pixel → ray mapping (`crate::math::camera`).
//!
//! Three ways to drive it, from most to least control:
//! - [`Renderer::submit`] returns a [`Ticket`] at once; [`Renderer::wait`] redeems it
//!   for the frame's [`Pixels`], read where the GPU wrote them. Up to
//!   [`Renderer::frames_in_flight`] tickets may be outstanding, so the host can read
//!   one frame while the device draws the next.
//! - [`Renderer::stream`] keeps the ring full over a sequence of frames and hands
//!   each one to a closure in submission order.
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
//! # Ok(()) }
//! ```

mod coverage;
pub mod interface;
pub(crate) mod programs;
pub mod uniforms;
mod variant;

pub use crate::gpu::{DeviceChoice, Pixels, ReadbackPath, Ticket, Validation, DEFAULT_FRAMES_IN_FLIGHT};
pub use variant::{AblationStep, Variant};

use crate::gpu::{
    Context, ContextOptions, DeviceInfo, Draw, FrameRing, Geometry, GpuError, Pipelines, ValidationMonitor, Winding,
};
use crate::math::mesh::Mesh;
use crate::scene::{MeshSpec, Scene, SceneError};
use std::borrow::Borrow;
use std::collections::VecDeque;
use std::time::Duration;
use uniforms::Uniforms;

/// Why a frame could not be rendered.
#[derive(Debug, thiserror::Error)]
pub enum RenderError {
    /// The scene asks for something this device cannot do (e.g. an image larger
    /// than its limit); the message names the key and where it was set.
    #[error(transparent)]
    Scene(#[from] SceneError),
    #[error(transparent)]
    Gpu(#[from] GpuError),
}

impl RenderError {
    /// Whether the device is gone.
    pub fn is_device_lost(&self) -> bool {
        matches!(self, RenderError::Gpu(e) if e.is_device_lost())
    }
}

/// How to create a [`Renderer`].
#[derive(Clone, Debug)]
pub struct RendererOptions {
    pub device: DeviceChoice,
    /// Off by default: the library loads no layer unless asked.
    pub validation: Validation,
    /// The bound on waiting for one frame (default 60 s).
    pub wait_timeout: Duration,
    /// Frames in flight, `1..=MAX_FRAMES_IN_FLIGHT` (default 2).
    pub frames_in_flight: usize,
    pub readback: ReadbackPath,
    /// See [`ContextOptions::inject_device_lost`].
    #[doc(hidden)]
    pub inject_device_lost: Option<u64>,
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
            inject_device_lost: None,
        }
    }
}

/// The mesh on the device and the spec it was built from.
struct CurrentMesh {
    spec: MeshSpec,
    geometry: Geometry,
}

/// Renders scenes on one device; see the module docs.
pub struct Renderer {
    pipelines: Option<Pipelines>,
    ring: Option<FrameRing>,
    mesh: Option<CurrentMesh>,
    validation: Validation,
    /// Declared last: dropped after `Drop for Renderer` destroyed the objects above.
    ctx: Context,
}

impl Renderer {
    /// Opens the device (see [`RendererOptions`]) and creates the frame ring.
    pub fn new(options: &RendererOptions) -> Result<Renderer, RenderError> {
        let ctx = Context::headless(&ContextOptions {
            device: options.device.clone(),
            validation: options.validation,
            wait_timeout: options.wait_timeout,
            readback: options.readback,
            inject_device_lost: options.inject_device_lost,
        })?;
        // Owned by the renderer before anything else can fail, so Drop frees it.
        let mut renderer = Renderer { pipelines: None, ring: None, mesh: None, validation: options.validation, ctx };
        let pipelines = Pipelines::new(&renderer.ctx)?;
        let set_layout = pipelines.set_layout;
        renderer.pipelines = Some(pipelines);
        renderer.ring = Some(FrameRing::new(
            &mut renderer.ctx,
            set_layout,
            options.frames_in_flight,
            std::mem::size_of::<Uniforms>() as u64,
        )?);
        renderer.check_validation(|| "device setup".to_string())?;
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
        self.ring().capacity()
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

    /// How many replaced meshes still wait for frames in flight.
    pub fn retired_pending(&self) -> usize {
        self.ring().retired_pending()
    }

    fn ring(&self) -> &FrameRing {
        self.ring.as_ref().expect("the ring lives until Drop")
    }

    /// Records and submits one frame of `scene` drawn as `variant`, and returns at
    /// once. Fails with a usage error if all [`frames_in_flight`](Self::frames_in_flight)
    /// slots hold frames that were not waited for yet.
    pub fn submit(&mut self, scene: &Scene, variant: Variant) -> Result<Ticket, RenderError> {
        self.check_size(scene)?;
        self.prepare_mesh(&scene.mesh)?;
        let key = programs::pipeline_key(scene, variant);
        let pipelines = self.pipelines.as_mut().expect("live");
        let pipeline = pipelines.get(&self.ctx, key)?;
        let layout = pipelines.layout;
        let uniforms = Uniforms::from_scene(scene);
        let bg = scene.background;
        // sign(det MV), as the uniforms carry it for the shaders.
        let mirrored = uniforms.model_view_handedness < 0.0;
        let ring = self.ring.as_mut().expect("live");
        let draw = Draw {
            pipeline,
            layout,
            depth_test: key.depth_test,
            geometry: &self.mesh.as_ref().expect("prepared").geometry,
            uniforms: bytemuck::bytes_of(&uniforms),
            width: scene.width,
            height: scene.height,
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
        self.check_validation(|| format!("submitting frame {} ({variant})", ticket.index()))?;
        Ok(ticket)
    }

    /// Waits for a submitted frame (bounded by the wait timeout) and returns its
    /// pixels, valid until the renderer is used again.
    pub fn wait(&mut self, ticket: Ticket) -> Result<Pixels<'_>, RenderError> {
        let index = ticket.index();
        let slot = self.ring.as_mut().expect("live").finish(&mut self.ctx, ticket)?;
        self.check_validation(|| format!("frame {index}"))?;
        Ok(self.ring().pixels(&self.ctx, slot)?)
    }

    /// Whether a submitted frame has finished, without waiting for it.
    pub fn is_done(&self, ticket: &Ticket) -> Result<bool, RenderError> {
        Ok(self.ring().is_done(&self.ctx, ticket)?)
    }

    /// Renders a sequence of frames with the ring kept full, and hands each finished
    /// frame to `each` with its index, in submission order. On an error the frames
    /// still in flight are waited for and dropped, so the renderer stays usable.
    pub fn stream<S, E, F>(&mut self, frames: impl IntoIterator<Item = (S, Variant)>, mut each: F) -> Result<(), E>
    where
        S: Borrow<Scene>,
        E: From<RenderError>,
        F: FnMut(u64, Pixels<'_>) -> Result<(), E>,
    {
        let mut queue: VecDeque<Ticket> = VecDeque::new();
        let result = (|| {
            for (scene, variant) in frames {
                if queue.len() == self.frames_in_flight() {
                    let ticket = queue.pop_front().expect("full");
                    let index = ticket.index();
                    each(index, self.wait(ticket)?)?;
                }
                queue.push_back(self.submit(scene.borrow(), variant)?);
            }
            while let Some(ticket) = queue.pop_front() {
                let index = ticket.index();
                each(index, self.wait(ticket)?)?;
            }
            Ok(())
        })();
        if result.is_err() {
            for ticket in queue {
                let _ = self.ring.as_mut().expect("live").finish(&mut self.ctx, ticket);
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

    /// Builds the mesh if it changed; the old one is retired, destroyed once the
    /// frames in flight that draw it are finished.
    fn prepare_mesh(&mut self, spec: &MeshSpec) -> Result<(), GpuError> {
        if self.mesh.as_ref().is_some_and(|m| &m.spec == spec) {
            return Ok(());
        }
        let mesh = Mesh::build(spec);
        let geometry = Geometry::new(&mut self.ctx, "mesh", mesh.vertex_bytes(), &mesh.indices)?;
        if let Some(old) = self.mesh.replace(CurrentMesh { spec: spec.clone(), geometry }) {
            self.ring.as_mut().expect("live").retire(&mut self.ctx, old.geometry)?;
        }
        Ok(())
    }

    /// With validation required, any error the layer reported fails the frame.
    /// `during` names the work, and is only formatted when there is an error.
    fn check_validation(&self, during: impl FnOnce() -> String) -> Result<(), GpuError> {
        let (count, messages) = self.ctx.take_validation_errors();
        if count > 0 && self.validation == Validation::Required {
            return Err(GpuError::Validation {
                count,
                during: during(),
                first: messages.first().cloned().unwrap_or_default(),
            });
        }
        Ok(())
    }
}

impl Drop for Renderer {
    fn drop(&mut self) {
        // SAFETY: wait for the device before destroying anything it may still use.
        // After a lost device this fails at once; destroying is still allowed.
        unsafe {
            let _ = self.ctx.device.device_wait_idle();
        }
        if let Some(mesh) = self.mesh.take() {
            mesh.geometry.destroy(&mut self.ctx);
        }
        if let Some(ring) = self.ring.take() {
            ring.destroy(&mut self.ctx);
        }
        if let Some(pipelines) = self.pipelines.take() {
            pipelines.destroy(&self.ctx);
        }
    }
}

/// How many pixels a frame covers (alpha ≠ 0).
pub fn covered_pixels(pixels: &Pixels) -> usize {
    (0..pixels.height).map(|y| pixels.row(y).chunks_exact(4).filter(|p| p[3] != 0).count()).sum()
}
