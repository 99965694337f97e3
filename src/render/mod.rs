//! The renderer: a scene in, an RGBA image out, on one long-lived device.
//!
//! This is a batch renderer: the device, pipelines, target, uniform buffer and mesh
//! buffers are created once and reused; a frame only rewrites the uniforms, rebuilds
//! what changed (mesh, image size) and records one command buffer (draw + copy to a
//! readback buffer), submitted with one fence.

use crate::gpu::conv::PipelineKey;
use crate::gpu::pipeline::Pipelines;
use crate::gpu::target::Target;
use crate::gpu::uniforms::Uniforms;
use crate::gpu::{Buffer, Context, ContextOptions, DeviceInfo, GpuError, Validation, VkResultExt};
use crate::math::mesh::Mesh;
use crate::scene::{MeshSpec, Scene};
use ash::vk;
use gpu_allocator::MemoryLocation;

pub use crate::gpu::{DeviceChoice, Shader};

/// How to create a [`Renderer`].
pub type RendererOptions = ContextOptions;

struct GpuMesh {
    spec: MeshSpec,
    vertices: Buffer,
    indices: Buffer,
    index_count: u32,
}

impl GpuMesh {
    fn destroy(self, ctx: &mut Context) {
        self.vertices.destroy(ctx);
        self.indices.destroy(ctx);
    }
}

/// Renders scenes to images on one device; see the module docs.
pub struct Renderer {
    pipelines: Option<Pipelines>,
    uniforms: Option<Buffer>,
    target: Option<Target>,
    mesh: Option<GpuMesh>,
    command_buffer: vk::CommandBuffer,
    fence: vk::Fence,
    validation: Validation,
    /// Declared last: dropped after `Drop for Renderer` destroyed the objects above.
    ctx: Context,
}

impl Renderer {
    /// Opens the device (see [`ContextOptions`]) and creates the per-renderer objects.
    pub fn new(options: &RendererOptions) -> Result<Renderer, GpuError> {
        let mut ctx = Context::headless(options)?;
        let uniforms = Buffer::new(
            &mut ctx,
            "uniforms",
            std::mem::size_of::<Uniforms>() as u64,
            vk::BufferUsageFlags::UNIFORM_BUFFER,
            MemoryLocation::CpuToGpu,
        )?;
        let (handle, size) = (uniforms.handle, uniforms.size);
        // Owned by the renderer before anything else can fail, so Drop frees it.
        let mut renderer = Renderer {
            pipelines: None,
            uniforms: Some(uniforms),
            target: None,
            mesh: None,
            command_buffer: vk::CommandBuffer::null(),
            fence: vk::Fence::null(),
            validation: options.validation,
            ctx,
        };
        renderer.pipelines = Some(Pipelines::new(&renderer.ctx, handle, size)?);
        let alloc = vk::CommandBufferAllocateInfo::default()
            .command_pool(renderer.ctx.command_pool)
            .level(vk::CommandBufferLevel::PRIMARY)
            .command_buffer_count(1);
        // SAFETY: valid device and pool; freed with the pool.
        renderer.command_buffer =
            unsafe { renderer.ctx.device.allocate_command_buffers(&alloc) }.vk("vkAllocateCommandBuffers")?[0];
        // SAFETY: valid device.
        renderer.fence =
            unsafe { renderer.ctx.device.create_fence(&vk::FenceCreateInfo::default(), None) }.vk("vkCreateFence")?;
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

    /// Counts validation failures, also those reported after this renderer is dropped.
    pub fn validation_monitor(&self) -> crate::gpu::ValidationMonitor {
        self.ctx.validation_monitor()
    }

    /// Renders `scene` in its own convention.
    pub fn render(&mut self, scene: &Scene) -> Result<image::RgbaImage, GpuError> {
        self.render_with(scene, Shader::Convention(scene.convention))
    }

    /// Renders `scene` with the given shader (another convention, or the flat floor).
    pub fn render_with(&mut self, scene: &Scene, shader: Shader) -> Result<image::RgbaImage, GpuError> {
        self.check_size(scene)?;
        self.prepare_target(scene.width, scene.height)?;
        self.prepare_mesh(&scene.mesh)?;
        let key = PipelineKey::for_scene(scene, shader);
        let pipeline = self.pipelines.as_mut().expect("live").get(&self.ctx, key)?;
        self.uniforms.as_mut().expect("live").write(&self.ctx, Uniforms::from_scene(scene).as_bytes())?;
        self.record_and_submit(pipeline, scene)?;
        let target = self.target.as_ref().expect("prepared");
        let pixels = target.pixels(&self.ctx)?.to_vec();
        self.check_validation(|| format!("rendering with {shader:?}"))?;
        Ok(image::RgbaImage::from_raw(scene.width, scene.height, pixels).expect("readback is width·height·4 bytes"))
    }

    fn check_size(&self, scene: &Scene) -> Result<(), GpuError> {
        let max = self.ctx.device_info().max_image_dimension_2d;
        for (key, value) in [("width", scene.width), ("height", scene.height)] {
            if value == 0 || value > max {
                let origin = scene.origin_of(key).map(|o| format!("{o}: ")).unwrap_or_default();
                return Err(GpuError::Limit(format!(
                    "{origin}{key} = {value} is beyond the limit of device \"{}\": must be in 1..={max}",
                    self.ctx.device_info().name
                )));
            }
        }
        Ok(())
    }

    fn prepare_target(&mut self, width: u32, height: u32) -> Result<(), GpuError> {
        if let Some(t) = &self.target {
            if t.extent.width == width && t.extent.height == height {
                return Ok(());
            }
        }
        if let Some(old) = self.target.take() {
            old.destroy(&mut self.ctx);
        }
        self.target = Some(Target::new(&mut self.ctx, width, height)?);
        Ok(())
    }

    fn prepare_mesh(&mut self, spec: &MeshSpec) -> Result<(), GpuError> {
        if self.mesh.as_ref().is_some_and(|m| &m.spec == spec) {
            return Ok(());
        }
        if let Some(old) = self.mesh.take() {
            old.destroy(&mut self.ctx);
        }
        let mesh = Mesh::build(spec);
        let vertices = Buffer::with_data(
            &mut self.ctx,
            "mesh vertices",
            mesh.vertex_bytes(),
            vk::BufferUsageFlags::VERTEX_BUFFER,
        )?;
        let indices = match Buffer::with_data(
            &mut self.ctx,
            "mesh indices",
            mesh.index_bytes(),
            vk::BufferUsageFlags::INDEX_BUFFER,
        ) {
            Ok(b) => b,
            Err(e) => {
                vertices.destroy(&mut self.ctx);
                return Err(e);
            }
        };
        self.mesh = Some(GpuMesh { spec: spec.clone(), vertices, indices, index_count: mesh.indices.len() as u32 });
        Ok(())
    }

    fn record_and_submit(&mut self, pipeline: vk::Pipeline, scene: &Scene) -> Result<(), GpuError> {
        let d = &self.ctx.device;
        let cmd = self.command_buffer;
        let target = self.target.as_ref().expect("prepared");
        let mesh = self.mesh.as_ref().expect("prepared");
        let pipelines = self.pipelines.as_ref().expect("live");
        let bg = scene.background;
        // SAFETY: the previous frame's fence was waited on, so the command buffer and
        // every resource it references are idle; all handles belong to this device.
        unsafe {
            d.reset_command_buffer(cmd, vk::CommandBufferResetFlags::empty()).vk("vkResetCommandBuffer")?;
            let begin = vk::CommandBufferBeginInfo::default().flags(vk::CommandBufferUsageFlags::ONE_TIME_SUBMIT);
            d.begin_command_buffer(cmd, &begin).vk("vkBeginCommandBuffer")?;
            target.begin(&self.ctx, cmd, [bg.x as f32, bg.y as f32, bg.z as f32, 1.0]);
            d.cmd_bind_pipeline(cmd, vk::PipelineBindPoint::GRAPHICS, pipeline);
            d.cmd_bind_descriptor_sets(
                cmd,
                vk::PipelineBindPoint::GRAPHICS,
                pipelines.layout,
                0,
                &[pipelines.set],
                &[],
            );
            d.cmd_bind_vertex_buffers(cmd, 0, &[mesh.vertices.handle], &[0]);
            d.cmd_bind_index_buffer(cmd, mesh.indices.handle, 0, vk::IndexType::UINT32);
            d.cmd_draw_indexed(cmd, mesh.index_count, 1, 0, 0, 0);
            target.end_and_copy(&self.ctx, cmd);
            d.end_command_buffer(cmd).vk("vkEndCommandBuffer")?;
            let buffers = [cmd];
            let submit = vk::SubmitInfo::default().command_buffers(&buffers);
            d.queue_submit(self.ctx.queue, &[submit], self.fence).vk("vkQueueSubmit")?;
            d.wait_for_fences(&[self.fence], true, u64::MAX).vk("vkWaitForFences")?;
            d.reset_fences(&[self.fence]).vk("vkResetFences")?;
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
        unsafe {
            let _ = self.ctx.device.device_wait_idle();
            self.ctx.device.destroy_fence(self.fence, None);
        }
        if let Some(mesh) = self.mesh.take() {
            mesh.destroy(&mut self.ctx);
        }
        if let Some(target) = self.target.take() {
            target.destroy(&mut self.ctx);
        }
        if let Some(pipelines) = self.pipelines.take() {
            pipelines.destroy(&self.ctx);
        }
        if let Some(uniforms) = self.uniforms.take() {
            uniforms.destroy(&mut self.ctx);
        }
    }
}
