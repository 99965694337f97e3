//! Frames in flight: a fixed ring of slots, each owning its command buffer, fence,
//! uniform buffer with its descriptor set, and render target with its readback.
//!
//! [`FrameRing::submit`] records and submits a frame into a free slot and returns a
//! [`Ticket`]; [`FrameRing::wait`] waits for that frame's fence (with a bound) and
//! hands out its [`Pixels`], read where the frame put them. A slot is free again
//! once its ticket was waited for and the pixels were let go (they borrow the ring),
//! so at most `slots` frames are in flight and the caller decides the order.
//! This is the pattern of ash's examples (one fence per slot, waited before reuse)
//! and hypermine's `PIPELINE_DEPTH`. Pixels come only out of `wait`, so the host
//! never reads memory a frame in flight still writes.
//!
//! Deferred destruction: geometry or a material replaced while frames that use it
//! are in flight is [retired](FrameRing::retire), remembered with the slots and serials in flight
//! at that moment, and destroyed only once each of those frames is known to be
//! finished (kajiya's `defer_release`). Nothing is destroyed early; nothing leaks:
//! [`FrameRing::destroy`] frees whatever is still waiting; it is `unsafe`, since
//! only its caller knows that no frame is pending any more.

use super::buffer::Buffer;
use super::conv::{self, Winding};
use super::error::{GpuError, VkResultExt};
use super::fault::Fault;
use super::geometry::Geometry;
use super::pipeline::Pipeline;
use super::target::{Pixels, Target};
use super::texture::Material;
use super::Context;
use ash::vk;
use gpu_allocator::MemoryLocation;

/// The most frames in flight a ring may have.
pub const MAX_FRAMES_IN_FLIGHT: usize = 8;
/// The default: one frame drawing while the host reads the previous one.
pub const DEFAULT_FRAMES_IN_FLIGHT: usize = 2;

/// A submitted frame; redeem it with [`Renderer::wait`](crate::render::Renderer::wait).
#[must_use = "a ticket holds its slot until it is waited for"]
#[derive(Debug, PartialEq, Eq)]
pub struct Ticket {
    serial: u64,
    slot: usize,
}

impl Ticket {
    /// 0 for the first frame a ring submits, then 1, 2, …
    pub fn index(&self) -> u64 {
        self.serial - 1
    }
}

/// One draw into a fresh target: plain values, nothing about scenes. The pipeline
/// and the geometry are borrowed from their owners, so neither can be destroyed
/// while the draw is being submitted; after that, their `unsafe` `destroy` says
/// they must outlive the frame.
pub(crate) struct Draw<'a> {
    /// From the ring's [`Pipelines`](super::Pipelines); whether it tests depth
    /// decides whether the target gets a depth attachment.
    pub(crate) pipeline: &'a Pipeline,
    pub(crate) geometry: &'a Geometry,
    /// Set 1: the textures the shaders sample.
    pub(crate) material: &'a Material,
    /// The uniform block's bytes (std140), at most the ring's uniform size.
    pub(crate) uniforms: &'a [u8],
    pub(crate) width: u32,
    /// The whole frame's height.
    pub(crate) height: u32,
    /// The frame's rows drawn (the target holds these alone): `0..height` for the
    /// whole frame, a band of it otherwise.
    pub(crate) rows: std::ops::Range<u32>,
    /// The colour to clear to, or `None` when the draw writes every pixel (the old
    /// contents are then don't-care, and the clear's cost is saved).
    pub(crate) clear: Option<[f32; 4]>,
    pub(crate) front_face: Winding,
    /// Names the frame in errors ("frame 12 (eye)").
    pub(crate) label: String,
}

struct Slot {
    /// The slot's own command pool, reset whole before each frame is recorded (a
    /// pool per slot, as the validation layer's best practices prefer to resetting
    /// one buffer of a shared pool), and its one command buffer.
    pool: vk::CommandPool,
    cmd: vk::CommandBuffer,
    fence: vk::Fence,
    uniforms: Buffer,
    set: vk::DescriptorSet,
    target: Option<Target>,
    /// The serial of the frame submitted here and not yet waited for.
    in_flight: Option<u64>,
    /// The highest serial known to have finished here.
    finished: u64,
    label: String,
}

/// What frames in flight may still use after it was replaced.
pub(crate) enum Garbage {
    Geometry(Geometry),
    Material(Material),
}

impl Garbage {
    /// # Safety
    /// As the destroy of what it holds: no frame that uses it is pending.
    unsafe fn destroy(self, ctx: &mut Context) {
        // SAFETY: this function's contract is the one of both.
        unsafe {
            match self {
                Garbage::Geometry(g) => g.destroy(ctx),
                Garbage::Material(m) => m.destroy(ctx),
            }
        }
    }
}

/// Something waiting for the frames that may use it.
struct Retired {
    garbage: Garbage,
    /// (slot, serial) of each frame in flight when it was retired.
    waits_for: Vec<(usize, u64)>,
}

/// The frames in flight; see the module notes.
pub(crate) struct FrameRing {
    slots: Vec<Slot>,
    pool: vk::DescriptorPool,
    next: usize,
    submitted: u64,
    retired: Vec<Retired>,
    uniform_size: u64,
}

impl FrameRing {
    /// `slots` in `1..=MAX_FRAMES_IN_FLIGHT`, each with a uniform buffer of
    /// `uniform_size` bytes bound at set 0, binding 0 of `set_layout`.
    pub(crate) fn new(
        ctx: &mut Context,
        set_layout: vk::DescriptorSetLayout,
        slots: usize,
        uniform_size: u64,
    ) -> Result<FrameRing, GpuError> {
        if !(1..=MAX_FRAMES_IN_FLIGHT).contains(&slots) {
            return Err(GpuError::Usage(format!("{slots} frames in flight: must be in 1..={MAX_FRAMES_IN_FLIGHT}")));
        }
        let sizes = [vk::DescriptorPoolSize { ty: vk::DescriptorType::UNIFORM_BUFFER, descriptor_count: slots as u32 }];
        let pool_info = vk::DescriptorPoolCreateInfo::default().max_sets(slots as u32).pool_sizes(&sizes);
        // SAFETY: `ctx.device` is alive; `pool_info` and the sizes it points to are
        // locals that live across the call.
        let pool = unsafe { ctx.device.create_descriptor_pool(&pool_info, None) }.vk("vkCreateDescriptorPool")?;
        let mut ring = FrameRing { slots: Vec::new(), pool, next: 0, submitted: 0, retired: Vec::new(), uniform_size };
        for i in 0..slots {
            match Slot::new(ctx, pool, set_layout, uniform_size, i) {
                Ok(slot) => ring.slots.push(slot),
                Err(e) => {
                    // SAFETY: nothing was submitted on the ring yet.
                    unsafe { ring.destroy(ctx) };
                    return Err(e);
                }
            }
        }
        Ok(ring)
    }

    /// How many frames may be in flight.
    pub(crate) fn capacity(&self) -> usize {
        self.slots.len()
    }

    /// Records and submits `draw` into a free slot.
    pub(crate) fn submit(&mut self, ctx: &mut Context, draw: &Draw) -> Result<Ticket, GpuError> {
        let index = (0..self.slots.len())
            .map(|k| (self.next + k) % self.slots.len())
            .find(|&i| self.slots[i].in_flight.is_none())
            .ok_or_else(|| {
                GpuError::Usage(format!(
                    "all {} frame slots hold frames not waited for; wait for a ticket before submitting more",
                    self.slots.len()
                ))
            })?;
        if draw.rows.is_empty() || draw.rows.end > draw.height {
            return Err(GpuError::Usage(format!(
                "{}: rows {:?} of a frame {} rows high",
                draw.label, draw.rows, draw.height
            )));
        }
        if draw.uniforms.len() as u64 > self.uniform_size {
            return Err(GpuError::Usage(format!(
                "{} bytes of uniforms for a {}-byte uniform buffer",
                draw.uniforms.len(),
                self.uniform_size
            )));
        }
        if !draw.geometry.fits_stride(draw.pipeline.stride) {
            return Err(GpuError::Usage(format!(
                "{}: an index is beyond the vertex buffer for {}-byte vertices",
                draw.label, draw.pipeline.stride
            )));
        }
        self.collect_garbage(ctx)?;
        let serial = self.submitted + 1;
        let slot = &mut self.slots[index];
        // The slot's previous frame was waited for (its ticket was redeemed), so its
        // fence is signalled and nothing of the slot is in use; wait anyway, bounded,
        // before touching the slot's memory (ash's examples do the same).
        wait_fence(ctx, slot.fence, &slot.label, None)?;
        // SAFETY: the fence is this slot's, on `ctx.device`, and signalled (just
        // waited for), so no queue operation is pending on it.
        unsafe { ctx.device.reset_fences(&[slot.fence]) }.vk("vkResetFences")?;
        slot.prepare_target(ctx, draw.width, draw.rows.len() as u32, draw.pipeline.depth_test)?;
        // SAFETY: the slot's previous frame finished (its fence was signalled), so
        // nothing reads its uniform buffer.
        unsafe { slot.uniforms.write(ctx, draw.uniforms) }?;
        // SAFETY: the same signalled fence says the slot's command buffer is not pending.
        unsafe { slot.record(ctx, draw) }?;
        let buffers = [slot.cmd];
        let submit = vk::SubmitInfo::default().command_buffers(&buffers);
        // A test's injected hang: the frame runs, but nothing ever signals its fence.
        let hung = ctx.fault == Some(Fault::Hang { frame: serial - 1 });
        let fence = if hung { vk::Fence::null() } else { slot.fence };
        // SAFETY: `ctx.queue` is the device's one queue, and nothing else uses it
        // meanwhile (`ctx` is borrowed mutably); the command buffer was recorded completely
        // just now and references only live objects of this device (the draw borrows
        // the pipeline and geometry); the fence was reset above and is unsignalled.
        unsafe { ctx.device.queue_submit(ctx.queue, &[submit], fence) }
            .map_err(|r| GpuError::from_vk("vkQueueSubmit", r, || draw.label.clone()))?;
        slot.in_flight = Some(serial);
        slot.label.clone_from(&draw.label);
        self.submitted = serial;
        self.next = (index + 1) % self.slots.len();
        Ok(Ticket { serial, slot: index })
    }

    /// Waits (bounded by the context's wait timeout) for the ticket's frame and
    /// returns its pixels, valid until the ring is used again.
    pub(crate) fn wait(&mut self, ctx: &mut Context, ticket: Ticket) -> Result<Pixels<'_>, GpuError> {
        let slot = self.finish(ctx, ticket)?;
        let target = self.slots[slot].target.as_ref().expect("a submitted slot has a target");
        // SAFETY: `finish` waited for the fence of the frame last rendered into this
        // target, and the pixels borrow the ring, so no later frame can reuse it
        // while they are read.
        unsafe { target.pixels(ctx) }
    }

    /// Waits for the ticket's frame and frees its slot for the next submit, its
    /// pixels unread: what a caller does with a frame it no longer wants. Retired
    /// geometry that only this frame still used is destroyed now. Returns the slot.
    pub(crate) fn finish(&mut self, ctx: &mut Context, ticket: Ticket) -> Result<usize, GpuError> {
        let slot = self
            .slots
            .get_mut(ticket.slot)
            .filter(|s| s.in_flight == Some(ticket.serial))
            .ok_or_else(|| GpuError::Usage(format!("ticket for frame {} is not in flight", ticket.index())))?;
        wait_fence(ctx, slot.fence, &slot.label, Some(ticket.serial))?;
        slot.in_flight = None;
        slot.finished = ticket.serial;
        self.collect_garbage(ctx)?;
        Ok(ticket.slot)
    }

    /// How many frames were submitted so far (the next frame's index).
    pub(crate) fn submitted(&self) -> u64 {
        self.submitted
    }

    /// Whether the ticket's frame has finished, without waiting. The ticket stays
    /// valid: [`FrameRing::wait`] still redeems it (at once, when this says so).
    pub(crate) fn is_done(&self, ctx: &Context, ticket: &Ticket) -> Result<bool, GpuError> {
        let slot = self
            .slots
            .get(ticket.slot)
            .filter(|s| s.in_flight == Some(ticket.serial))
            .ok_or_else(|| GpuError::Usage(format!("ticket for frame {} is not in flight", ticket.index())))?;
        // SAFETY: the fence is this slot's, made on `ctx.device` and alive; the
        // status query only reads it.
        unsafe { ctx.device.get_fence_status(slot.fence) }
            .map_err(|r| GpuError::from_vk("vkGetFenceStatus", r, || slot.label.clone()))
    }

    /// Destroys `garbage` once the frames now in flight are finished.
    pub(crate) fn retire(&mut self, ctx: &mut Context, garbage: Garbage) -> Result<(), GpuError> {
        let waits_for: Vec<(usize, u64)> =
            self.slots.iter().enumerate().filter_map(|(i, s)| s.in_flight.map(|serial| (i, serial))).collect();
        self.retired.push(Retired { garbage, waits_for });
        self.collect_garbage(ctx)
    }

    /// How many retired objects still wait for frames in flight.
    pub(crate) fn retired_pending(&self) -> usize {
        self.retired.len()
    }

    /// Destroys retired geometry whose frames are finished, polling the fences of
    /// frames not yet waited for.
    fn collect_garbage(&mut self, ctx: &mut Context) -> Result<(), GpuError> {
        if self.retired.is_empty() {
            return Ok(());
        }
        for slot in &mut self.slots {
            if let Some(serial) = slot.in_flight {
                // SAFETY: as in `is_done`: a live fence of this device, only read.
                if unsafe { ctx.device.get_fence_status(slot.fence) }.vk("vkGetFenceStatus")? {
                    slot.finished = slot.finished.max(serial);
                }
            }
        }
        let slots = &self.slots;
        let (done, pending): (Vec<Retired>, Vec<Retired>) = std::mem::take(&mut self.retired)
            .into_iter()
            .partition(|r| r.waits_for.iter().all(|&(i, serial)| slots[i].finished >= serial));
        self.retired = pending;
        for r in done {
            // SAFETY: every frame in flight when it was retired has finished (its
            // fence was waited for or seen signalled), and frames submitted since
            // use what replaced it.
            unsafe { r.garbage.destroy(ctx) };
        }
        Ok(())
    }

    /// Destroys the slots, the descriptor pool and whatever retired geometry still
    /// waits.
    ///
    /// # Safety
    /// `ctx` made the ring, and no frame submitted on it is pending: every ticket
    /// was waited for, or the device is idle (`vkDeviceWaitIdle`).
    pub(crate) unsafe fn destroy(self, ctx: &mut Context) {
        // SAFETY: no frame of the ring is pending (this function's contract), so
        // neither the retired geometry nor any slot's objects are in use; the
        // descriptor sets are freed with their pool, after the slots.
        unsafe {
            for r in self.retired {
                r.garbage.destroy(ctx);
            }
            for slot in self.slots {
                slot.destroy(ctx);
            }
            ctx.device.destroy_descriptor_pool(self.pool, None);
        }
    }
}

impl Slot {
    fn new(
        ctx: &mut Context,
        pool: vk::DescriptorPool,
        set_layout: vk::DescriptorSetLayout,
        uniform_size: u64,
        index: usize,
    ) -> Result<Slot, GpuError> {
        let uniforms = Buffer::new(
            ctx,
            &format!("uniforms (slot {index})"),
            uniform_size,
            vk::BufferUsageFlags::UNIFORM_BUFFER,
            MemoryLocation::CpuToGpu,
        )?;
        let mut slot = Slot {
            pool: vk::CommandPool::null(),
            cmd: vk::CommandBuffer::null(),
            fence: vk::Fence::null(),
            uniforms,
            set: vk::DescriptorSet::null(),
            target: None,
            in_flight: None,
            finished: 0,
            label: format!("slot {index}"),
        };
        if let Err(e) = slot.create_objects(ctx, pool, set_layout, uniform_size) {
            // SAFETY: nothing was submitted with the slot's objects.
            unsafe { slot.destroy(ctx) };
            return Err(e);
        }
        ctx.set_name(slot.cmd, &format!("frame slot {index}"));
        ctx.set_name(slot.fence, &format!("frame slot {index}"));
        Ok(slot)
    }

    fn create_objects(
        &mut self,
        ctx: &Context,
        pool: vk::DescriptorPool,
        set_layout: vk::DescriptorSetLayout,
        uniform_size: u64,
    ) -> Result<(), GpuError> {
        let d = &ctx.device;
        let pool_info = vk::CommandPoolCreateInfo::default()
            .queue_family_index(ctx.queue_family)
            .flags(vk::CommandPoolCreateFlags::TRANSIENT);
        let set_layouts = [set_layout];
        // SAFETY: `ctx.device`, `pool` and `set_layout` are alive; the command pool is
        // made for the family of the context's queue; the descriptor pool has room for
        // one set per slot (`FrameRing::new`); every create and allocate info, and the
        // arrays it points to, are locals that live across its call; the descriptor
        // write names the uniform buffer of this slot, of `uniform_size` bytes, for the
        // uniform-buffer binding 0 of `set_layout`.
        unsafe {
            self.pool = d.create_command_pool(&pool_info, None).vk("vkCreateCommandPool")?;
            let alloc = vk::CommandBufferAllocateInfo::default()
                .command_pool(self.pool)
                .level(vk::CommandBufferLevel::PRIMARY)
                .command_buffer_count(1);
            self.cmd = d.allocate_command_buffers(&alloc).vk("vkAllocateCommandBuffers")?[0];
            // Created signalled, so the first submit's wait-before-reuse passes at once.
            let fence_info = vk::FenceCreateInfo::default().flags(vk::FenceCreateFlags::SIGNALED);
            self.fence = d.create_fence(&fence_info, None).vk("vkCreateFence")?;
            let alloc = vk::DescriptorSetAllocateInfo::default().descriptor_pool(pool).set_layouts(&set_layouts);
            self.set = d.allocate_descriptor_sets(&alloc).vk("vkAllocateDescriptorSets")?[0];
            let buffer_info =
                [vk::DescriptorBufferInfo { buffer: self.uniforms.handle, offset: 0, range: uniform_size }];
            let write = vk::WriteDescriptorSet::default()
                .dst_set(self.set)
                .dst_binding(0)
                .descriptor_type(vk::DescriptorType::UNIFORM_BUFFER)
                .buffer_info(&buffer_info);
            d.update_descriptor_sets(&[write], &[]);
        }
        Ok(())
    }

    /// A target of this size (and a depth image if needed). The slot's previous
    /// frame is finished, so an old target of another size is destroyed at once.
    fn prepare_target(&mut self, ctx: &mut Context, width: u32, height: u32, depth: bool) -> Result<(), GpuError> {
        if let Some(old) = self.target.take_if(|t| (t.extent.width, t.extent.height) != (width, height)) {
            // SAFETY: the slot's last frame finished (`submit` waited for its fence).
            unsafe { old.destroy(ctx) };
        }
        if self.target.is_none() {
            self.target = Some(Target::new(ctx, width, height)?);
        }
        if depth {
            self.target.as_mut().expect("just made").ensure_depth(ctx)?;
        }
        Ok(())
    }

    /// Records `draw` into the slot's command buffer.
    ///
    /// # Safety
    /// The slot's command buffer is not pending (its last frame's fence was
    /// waited for).
    unsafe fn record(&self, ctx: &Context, draw: &Draw) -> Result<(), GpuError> {
        let d = &ctx.device;
        let cmd = self.cmd;
        let target = self.target.as_ref().expect("prepare_target made one");
        let g = draw.geometry;
        let p = draw.pipeline;
        // SAFETY: the command buffer is not pending (this function's contract), and it
        // is the only one of the slot's pool, so resetting the pool resets nothing
        // else; only this thread records into it (the ring is borrowed mutably).
        // Between begin and end: rendering begins and ends around the draw
        // (`Target::begin`/`end`); the pipeline, its layout, the slot's descriptor set and
        // the geometry's buffers are live objects of this device; the set matches set 0 of
        // the layout every pipeline shares; the target has a depth attachment exactly when
        // the pipeline tests depth (`prepare_target`); viewport, scissor and front face,
        // the pipelines' dynamic state, are set before the draw; every index names a whole
        // vertex (`submit` checked `fits_stride`). The material's set matches set 1 of the
        // layout, and its images were uploaded (and waited for) when it was made.
        unsafe {
            d.reset_command_pool(self.pool, vk::CommandPoolResetFlags::empty()).vk("vkResetCommandPool")?;
            let begin = vk::CommandBufferBeginInfo::default().flags(vk::CommandBufferUsageFlags::ONE_TIME_SUBMIT);
            d.begin_command_buffer(cmd, &begin).vk("vkBeginCommandBuffer")?;
            let whole = draw.rows == (0..draw.height);
            target.begin(ctx, cmd, draw.clear, p.depth_test, (!whole).then_some((draw.rows.start, draw.height)));
            d.cmd_bind_pipeline(cmd, vk::PipelineBindPoint::GRAPHICS, p.handle);
            d.cmd_set_front_face(cmd, conv::front_face(draw.front_face));
            d.cmd_bind_descriptor_sets(
                cmd,
                vk::PipelineBindPoint::GRAPHICS,
                p.layout,
                0,
                &[self.set, draw.material.set],
                &[],
            );
            d.cmd_bind_vertex_buffers(cmd, 0, &[g.vertices.handle], &[0]);
            d.cmd_bind_index_buffer(cmd, g.indices.handle, 0, vk::IndexType::UINT32);
            d.cmd_draw_indexed(cmd, g.index_count, 1, 0, 0, 0);
            target.end(ctx, cmd);
            d.end_command_buffer(cmd).vk("vkEndCommandBuffer")?;
        }
        Ok(())
    }

    /// # Safety
    /// No frame submitted in this slot is pending.
    unsafe fn destroy(self, ctx: &mut Context) {
        // SAFETY: no frame of the slot is pending (this function's contract), so no
        // queue operation uses the fence, the command buffer, the target or the
        // uniforms; a fence or pool not yet made is null, which vkDestroyFence and
        // vkDestroyCommandPool ignore. Destroying the pool frees the command buffer;
        // the descriptor set goes with the ring's pool.
        unsafe {
            ctx.device.destroy_fence(self.fence, None);
            ctx.device.destroy_command_pool(self.pool, None);
            if let Some(target) = self.target {
                target.destroy(ctx);
            }
            self.uniforms.destroy(ctx);
        }
    }
}

/// Waits for `fence` within the context's bound. `serial`, when given, is the frame
/// the wait is for (an injected fault counts frames by it).
pub(crate) fn wait_fence(ctx: &Context, fence: vk::Fence, label: &str, serial: Option<u64>) -> Result<(), GpuError> {
    if serial.is_some_and(|s| ctx.fault == Some(Fault::DeviceLost { frame: s - 1 })) {
        return Err(GpuError::DeviceLost {
            call: "vkWaitForFences",
            during: label.to_string(),
            source: vk::Result::ERROR_DEVICE_LOST,
        });
    }
    let timeout = ctx.wait_timeout;
    let nanos = u64::try_from(timeout.as_nanos()).unwrap_or(u64::MAX);
    // SAFETY: `fence` is a slot's fence, made on `ctx.device` and alive; waiting
    // does not change it, and the wait is bounded.
    match unsafe { ctx.device.wait_for_fences(&[fence], true, nanos) } {
        Ok(()) => Ok(()),
        Err(vk::Result::TIMEOUT) => Err(GpuError::Timeout { during: label.to_string(), after: timeout }),
        Err(result) => Err(GpuError::from_vk("vkWaitForFences", result, || label.to_string())),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::gpu::ContextOptions;
    use std::time::{Duration, Instant};

    #[test]
    fn a_wait_for_a_fence_nothing_signals_is_a_timeout_naming_the_frame() {
        let bound = Duration::from_millis(5);
        let ctx = Context::headless(&ContextOptions { wait_timeout: bound, ..Default::default() }).expect("lavapipe");
        // SAFETY: `ctx.device` is alive; the create info (unsignalled, no flags)
        // lives across the call.
        let fence = unsafe { ctx.device.create_fence(&vk::FenceCreateInfo::default(), None) }.unwrap();
        let start = Instant::now();
        let e = wait_fence(&ctx, fence, "frame 7 (eye)", Some(8)).unwrap_err();
        assert!(start.elapsed() >= bound, "returned after {:?}", start.elapsed());
        assert!(matches!(e, GpuError::Timeout { after, .. } if after == bound), "{e:?}");
        assert_eq!(e.to_string(), "frame 7 (eye) did not finish within 5ms");
        // SAFETY: the fence was never submitted, so no queue operation uses it.
        unsafe { ctx.device.destroy_fence(fence, None) };
    }
}
