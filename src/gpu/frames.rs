//! Frames in flight: a fixed ring of slots, each owning its command buffer, fence,
//! uniform buffer with its descriptor set, and render target with its readback.
//!
//! [`FrameRing::submit`] records and submits a frame into a free slot and returns a
//! [`Ticket`]; [`FrameRing::wait`] waits for that frame's fence (with a bound) and
//! hands out its [`Pixels`], read where the frame put them. A slot is free again
//! once its ticket was waited for and the pixels were let go (they borrow the ring),
//! so at most `slots` frames are in flight and the caller decides the order.
//! This is the pattern of ash's examples (one fence per slot, waited before reuse)
//! and hypermine's `PIPELINE_DEPTH`.
//!
//! Deferred destruction: geometry replaced while frames that use it are in flight
//! is [retired](FrameRing::retire), remembered with the slots and serials in flight
//! at that moment, and destroyed only once each of those frames is known to be
//! finished (kajiya's `defer_release`). Nothing is destroyed early; nothing leaks:
//! [`FrameRing::destroy`] frees whatever is still waiting.

use super::buffer::Buffer;
use super::conv::{self, Winding};
use super::error::{GpuError, VkResultExt};
use super::geometry::Geometry;
use super::target::{Pixels, Target};
use super::Context;
use ash::vk;
use gpu_allocator::MemoryLocation;

/// The most frames in flight a ring may have.
pub const MAX_FRAMES_IN_FLIGHT: usize = 8;
/// The default: one frame drawing while the host reads the previous one.
pub const DEFAULT_FRAMES_IN_FLIGHT: usize = 2;

/// A submitted frame; redeem it with [`FrameRing::wait`].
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

/// One draw into a fresh target: plain values, nothing about scenes.
pub struct Draw<'a> {
    pub pipeline: vk::Pipeline,
    pub layout: vk::PipelineLayout,
    /// Whether the pipeline tests depth (the target then gets a depth attachment).
    pub depth_test: bool,
    pub geometry: &'a Geometry,
    /// The uniform block's bytes (std140), at most the ring's uniform size.
    pub uniforms: &'a [u8],
    pub width: u32,
    pub height: u32,
    /// The colour to clear to, or `None` when the draw writes every pixel (the old
    /// contents are then don't-care, and the clear's cost is saved).
    pub clear: Option<[f32; 4]>,
    pub front_face: Winding,
    /// Names the frame in errors ("frame 12 (eye)").
    pub label: String,
}

struct Slot {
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

/// Geometry waiting for the frames that may use it.
struct Retired {
    geometry: Geometry,
    /// (slot, serial) of each frame in flight when it was retired.
    waits_for: Vec<(usize, u64)>,
}

pub struct FrameRing {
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
    pub fn new(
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
        // SAFETY: valid device; create info lives across the call.
        let pool = unsafe { ctx.device.create_descriptor_pool(&pool_info, None) }.vk("vkCreateDescriptorPool")?;
        let mut ring = FrameRing { slots: Vec::new(), pool, next: 0, submitted: 0, retired: Vec::new(), uniform_size };
        for i in 0..slots {
            match Slot::new(ctx, pool, set_layout, uniform_size, i) {
                Ok(slot) => ring.slots.push(slot),
                Err(e) => {
                    ring.destroy(ctx);
                    return Err(e);
                }
            }
        }
        Ok(ring)
    }

    /// How many frames may be in flight.
    pub fn capacity(&self) -> usize {
        self.slots.len()
    }

    /// How many submitted frames have not been waited for.
    pub fn in_flight(&self) -> usize {
        self.slots.iter().filter(|s| s.in_flight.is_some()).count()
    }

    /// Records and submits `draw` into a free slot.
    pub fn submit(&mut self, ctx: &mut Context, draw: &Draw) -> Result<Ticket, GpuError> {
        let index = (0..self.slots.len())
            .map(|k| (self.next + k) % self.slots.len())
            .find(|&i| self.slots[i].in_flight.is_none())
            .ok_or_else(|| {
                GpuError::Usage(format!(
                    "all {} frame slots hold frames not waited for; wait for a ticket before submitting more",
                    self.slots.len()
                ))
            })?;
        if draw.uniforms.len() as u64 > self.uniform_size {
            return Err(GpuError::Usage(format!(
                "{} bytes of uniforms for a {}-byte uniform buffer",
                draw.uniforms.len(),
                self.uniform_size
            )));
        }
        self.collect_garbage(ctx)?;
        let serial = self.submitted + 1;
        let slot = &mut self.slots[index];
        // The slot's previous frame was waited for (its ticket was redeemed), so its
        // fence is signalled and nothing of the slot is in use; wait anyway, bounded,
        // before touching the slot's memory (ash's examples do the same).
        wait_fence(ctx, slot.fence, &slot.label, None)?;
        // SAFETY: the fence is signalled and belongs to this device.
        unsafe { ctx.device.reset_fences(&[slot.fence]) }.vk("vkResetFences")?;
        slot.prepare_target(ctx, draw.width, draw.height, draw.depth_test)?;
        slot.uniforms.write(ctx, draw.uniforms)?;
        slot.record(ctx, draw)?;
        let buffers = [slot.cmd];
        let submit = vk::SubmitInfo::default().command_buffers(&buffers);
        // SAFETY: the command buffer is fully recorded; the fence is unsignalled.
        unsafe { ctx.device.queue_submit(ctx.queue, &[submit], slot.fence) }
            .map_err(|r| GpuError::from_vk("vkQueueSubmit", r, || draw.label.clone()))?;
        slot.in_flight = Some(serial);
        slot.label.clone_from(&draw.label);
        self.submitted = serial;
        self.next = (index + 1) % self.slots.len();
        Ok(Ticket { serial, slot: index })
    }

    /// Waits (bounded by the context's wait timeout) for the ticket's frame and
    /// returns its pixels, valid until the ring is used again.
    pub fn wait(&mut self, ctx: &mut Context, ticket: Ticket) -> Result<Pixels<'_>, GpuError> {
        let slot = self.finish(ctx, ticket)?;
        self.pixels(ctx, slot)
    }

    /// Waits for the ticket's frame and frees its slot for the next submit; the
    /// pixels stay readable with [`FrameRing::pixels`] until then. Retired geometry
    /// that only this frame still used is destroyed now.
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

    /// The pixels of the frame last finished in `slot`.
    pub(crate) fn pixels(&self, ctx: &Context, slot: usize) -> Result<Pixels<'_>, GpuError> {
        self.slots[slot].target.as_ref().expect("a submitted slot has a target").pixels(ctx)
    }

    /// How many frames were submitted so far (the next frame's index).
    pub fn submitted(&self) -> u64 {
        self.submitted
    }

    /// Whether the ticket's frame has finished, without waiting. The ticket stays
    /// valid: [`FrameRing::wait`] still redeems it (at once, when this says so).
    pub fn is_done(&self, ctx: &Context, ticket: &Ticket) -> Result<bool, GpuError> {
        let slot = self
            .slots
            .get(ticket.slot)
            .filter(|s| s.in_flight == Some(ticket.serial))
            .ok_or_else(|| GpuError::Usage(format!("ticket for frame {} is not in flight", ticket.index())))?;
        // SAFETY: a fence of this device.
        unsafe { ctx.device.get_fence_status(slot.fence) }
            .map_err(|r| GpuError::from_vk("vkGetFenceStatus", r, || slot.label.clone()))
    }

    /// Destroys `geometry` once the frames now in flight are finished.
    pub fn retire(&mut self, ctx: &mut Context, geometry: Geometry) -> Result<(), GpuError> {
        let waits_for: Vec<(usize, u64)> =
            self.slots.iter().enumerate().filter_map(|(i, s)| s.in_flight.map(|serial| (i, serial))).collect();
        self.retired.push(Retired { geometry, waits_for });
        self.collect_garbage(ctx)
    }

    /// How many retired objects still wait for frames in flight.
    pub fn retired_pending(&self) -> usize {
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
                // SAFETY: a fence of this device.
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
            r.geometry.destroy(ctx);
        }
        Ok(())
    }

    /// Destroys everything; the device must be idle (`vkDeviceWaitIdle`).
    pub fn destroy(self, ctx: &mut Context) {
        for r in self.retired {
            r.geometry.destroy(ctx);
        }
        for slot in self.slots {
            slot.destroy(ctx);
        }
        // SAFETY: idle device; the sets are freed with the pool.
        unsafe { ctx.device.destroy_descriptor_pool(self.pool, None) };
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
            slot.destroy(ctx);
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
        let alloc = vk::CommandBufferAllocateInfo::default()
            .command_pool(ctx.command_pool)
            .level(vk::CommandBufferLevel::PRIMARY)
            .command_buffer_count(1);
        let set_layouts = [set_layout];
        // SAFETY: valid device, pool and layouts; create infos live across the calls.
        unsafe {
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
        if self.target.as_ref().is_some_and(|t| (t.extent.width, t.extent.height) != (width, height)) {
            self.target.take().expect("checked").destroy(ctx);
        }
        if self.target.is_none() {
            self.target = Some(Target::new(ctx, width, height)?);
        }
        if depth {
            self.target.as_mut().expect("just made").ensure_depth(ctx)?;
        }
        Ok(())
    }

    fn record(&self, ctx: &Context, draw: &Draw) -> Result<(), GpuError> {
        let d = &ctx.device;
        let cmd = self.cmd;
        let target = self.target.as_ref().expect("prepared");
        let g = draw.geometry;
        // SAFETY: the slot's fence was waited for, so the command buffer and every
        // resource it references are idle; all handles belong to this device.
        unsafe {
            d.reset_command_buffer(cmd, vk::CommandBufferResetFlags::empty()).vk("vkResetCommandBuffer")?;
            let begin = vk::CommandBufferBeginInfo::default().flags(vk::CommandBufferUsageFlags::ONE_TIME_SUBMIT);
            d.begin_command_buffer(cmd, &begin).vk("vkBeginCommandBuffer")?;
            target.begin(ctx, cmd, draw.clear, draw.depth_test);
            d.cmd_bind_pipeline(cmd, vk::PipelineBindPoint::GRAPHICS, draw.pipeline);
            d.cmd_set_front_face(cmd, conv::front_face(draw.front_face));
            d.cmd_bind_descriptor_sets(cmd, vk::PipelineBindPoint::GRAPHICS, draw.layout, 0, &[self.set], &[]);
            d.cmd_bind_vertex_buffers(cmd, 0, &[g.vertices.handle], &[0]);
            d.cmd_bind_index_buffer(cmd, g.indices.handle, 0, vk::IndexType::UINT32);
            d.cmd_draw_indexed(cmd, g.index_count, 1, 0, 0, 0);
            target.end(ctx, cmd);
            d.end_command_buffer(cmd).vk("vkEndCommandBuffer")?;
        }
        Ok(())
    }

    fn destroy(self, ctx: &mut Context) {
        // SAFETY: idle device; null handles are ignored; the command buffer is freed
        // with the context's pool.
        unsafe { ctx.device.destroy_fence(self.fence, None) };
        if let Some(target) = self.target {
            target.destroy(ctx);
        }
        self.uniforms.destroy(ctx);
    }
}

/// Waits for `fence` within the context's bound. `serial`, when given, is the frame
/// the wait is for (the device-lost test hook counts frames by it).
fn wait_fence(ctx: &Context, fence: vk::Fence, label: &str, serial: Option<u64>) -> Result<(), GpuError> {
    if serial.is_some_and(|s| ctx.inject_device_lost == Some(s - 1)) {
        return Err(GpuError::DeviceLost {
            call: "vkWaitForFences",
            during: label.to_string(),
            source: vk::Result::ERROR_DEVICE_LOST,
        });
    }
    let timeout = ctx.wait_timeout;
    let nanos = u64::try_from(timeout.as_nanos()).unwrap_or(u64::MAX);
    // SAFETY: a fence of this device.
    match unsafe { ctx.device.wait_for_fences(&[fence], true, nanos) } {
        Ok(()) => Ok(()),
        Err(vk::Result::TIMEOUT) => Err(GpuError::Timeout { during: label.to_string(), after: timeout }),
        Err(result) => Err(GpuError::from_vk("vkWaitForFences", result, || label.to_string())),
    }
}
