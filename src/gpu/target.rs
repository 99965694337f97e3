//! One frame slot's render target: a colour image, a depth image when the draw
//! needs one, and the memory the host reads the pixels from.
//!
//! Two readback paths (chosen by the context, see [`ReadbackPath`]):
//! - **in place** (CPU devices, where all memory is host memory): the colour image is
//!   linear and host-visible, so after the frame's fence the host reads it where it
//!   was rendered, at the row pitch `vkGetImageSubresourceLayout` reports; no copy.
//! - **copy** (everything else): an optimal-tiling colour image, copied into a
//!   host-visible buffer in the same command buffer (Sascha Willems'
//!   `renderheadless` flow), tightly packed rows.
//!
//! Every barrier says which hazard it covers. A slot is reused only after its fence
//! was waited, and the barriers start from the stages that last touched each image
//! in the previous frame of this slot, so they are right also without that wait.
//!
//! [`ReadbackPath`]: super::ReadbackPath

use super::buffer::Buffer;
use super::conv::COLOR_FORMAT;
use super::error::{GpuError, VkResultExt};
use super::image::{subresource_range, Image, Placement};
use super::Context;
use ash::vk;
use gpu_allocator::MemoryLocation;

enum Readback {
    /// The colour image is linear and mapped; rows start at `offset` every `row_pitch` bytes.
    InPlace { offset: usize, row_pitch: usize },
    /// The colour image is copied into this buffer, rows tightly packed.
    Copy(Buffer),
}

pub(crate) struct Target {
    pub(crate) extent: vk::Extent2D,
    color: Image,
    depth: Option<Image>,
    readback: Readback,
}

/// The pixels of a finished frame: RGBA8 rows, row 0 at the top of the image, each
/// `row_pitch` bytes apart (at least `4·width`).
#[derive(Clone, Copy, Debug)]
pub struct Pixels<'a> {
    bytes: &'a [u8],
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// Bytes from the start of one row to the next (at least `4·width`).
    pub row_pitch: usize,
}

impl<'a> Pixels<'a> {
    /// Row `y` (`4·width` bytes).
    pub fn row(&self, y: u32) -> &'a [u8] {
        let start = y as usize * self.row_pitch;
        &self.bytes[start..start + 4 * self.width as usize]
    }

    /// The whole image as one tightly packed slice, when the rows are packed already
    /// (no copy); `None` when the rows are padded.
    pub fn packed(&self) -> Option<&'a [u8]> {
        (self.row_pitch == 4 * self.width as usize).then_some(self.bytes)
    }

    /// Copies the rows, packed, into `out` (replacing its contents, reusing its memory).
    pub fn copy_into(&self, out: &mut Vec<u8>) {
        out.clear();
        match self.packed() {
            Some(bytes) => out.extend_from_slice(bytes),
            None => (0..self.height).for_each(|y| out.extend_from_slice(self.row(y))),
        }
    }

    /// An owned image (one copy).
    pub fn to_image(&self) -> image::RgbaImage {
        let mut bytes = Vec::with_capacity(4 * self.width as usize * self.height as usize);
        self.copy_into(&mut bytes);
        image::RgbaImage::from_raw(self.width, self.height, bytes).expect("4·width·height bytes")
    }
}

impl Target {
    pub(crate) fn new(ctx: &mut Context, width: u32, height: u32) -> Result<Target, GpuError> {
        let extent = vk::Extent2D { width, height };
        if ctx.direct_readback && linear_target_supported(ctx, extent) {
            let color = Image::new(
                ctx,
                "colour target (read in place)",
                extent,
                COLOR_FORMAT,
                vk::ImageUsageFlags::COLOR_ATTACHMENT,
                vk::ImageAspectFlags::COLOR,
                Placement::HostLinear,
            )?;
            let subresource =
                vk::ImageSubresource { aspect_mask: vk::ImageAspectFlags::COLOR, mip_level: 0, array_layer: 0 };
            // SAFETY: `color` is a linear-tiling image of `ctx.device` (the query is
            // only defined for linear images), asked about its one colour subresource.
            let layout = unsafe { ctx.device.get_image_subresource_layout(color.handle, subresource) };
            let readback = Readback::InPlace { offset: layout.offset as usize, row_pitch: layout.row_pitch as usize };
            return Ok(Target { extent, color, depth: None, readback });
        }
        let color = Image::new(
            ctx,
            "colour target",
            extent,
            COLOR_FORMAT,
            vk::ImageUsageFlags::COLOR_ATTACHMENT | vk::ImageUsageFlags::TRANSFER_SRC,
            vk::ImageAspectFlags::COLOR,
            Placement::Device,
        )?;
        let size = width as u64 * height as u64 * 4;
        match Buffer::new(ctx, "readback buffer", size, vk::BufferUsageFlags::TRANSFER_DST, MemoryLocation::GpuToCpu) {
            Ok(buffer) => Ok(Target { extent, color, depth: None, readback: Readback::Copy(buffer) }),
            Err(e) => {
                // SAFETY: no command has referenced the image.
                unsafe { color.destroy(ctx) };
                Err(e)
            }
        }
    }

    /// Creates the depth image the first time a draw into this target needs one.
    pub(crate) fn ensure_depth(&mut self, ctx: &mut Context) -> Result<(), GpuError> {
        if self.depth.is_none() {
            self.depth = Some(Image::new(
                ctx,
                "depth target",
                self.extent,
                ctx.depth_format,
                vk::ImageUsageFlags::DEPTH_STENCIL_ATTACHMENT,
                vk::ImageAspectFlags::DEPTH,
                Placement::Device,
            )?);
        }
        Ok(())
    }

    /// Records the attachments' transitions and the start of rendering, cleared to
    /// `clear` (or not cleared, when the draw writes every pixel), with the depth
    /// attachment when `depth` (see [`Target::ensure_depth`]). `band` places the
    /// target in a taller frame: `(first_row, frame_height)`, the target's rows being
    /// the frame's rows from `first_row` on; `None`: the target is the whole frame.
    ///
    /// # Safety
    /// `cmd` is a command buffer of `ctx.device` in the recording state, outside any
    /// rendering, and not used by another thread meanwhile.
    pub(crate) unsafe fn begin(
        &self,
        ctx: &Context,
        cmd: vk::CommandBuffer,
        clear: Option<[f32; 4]>,
        depth: bool,
        band: Option<(u32, u32)>,
    ) {
        let mut barriers = vec![
            // Colour, WAR and WAW against this slot's previous frame: its copy out of
            // this image (COPY, copy path) and its attachment writes must be done
            // before the layout transition and the clear. UNDEFINED: the old contents
            // are discarded.
            vk::ImageMemoryBarrier2::default()
                .src_stage_mask(vk::PipelineStageFlags2::COPY | vk::PipelineStageFlags2::COLOR_ATTACHMENT_OUTPUT)
                .src_access_mask(vk::AccessFlags2::COLOR_ATTACHMENT_WRITE)
                .dst_stage_mask(vk::PipelineStageFlags2::COLOR_ATTACHMENT_OUTPUT)
                .dst_access_mask(vk::AccessFlags2::COLOR_ATTACHMENT_WRITE)
                .old_layout(vk::ImageLayout::UNDEFINED)
                .new_layout(vk::ImageLayout::COLOR_ATTACHMENT_OPTIMAL)
                .image(self.color.handle)
                .subresource_range(subresource_range(vk::ImageAspectFlags::COLOR)),
        ];
        let depth_image = self.depth.as_ref().filter(|_| depth);
        if let Some(d) = depth_image {
            // Depth, WAW against the previous frame's depth writes (same slot).
            barriers.push(
                vk::ImageMemoryBarrier2::default()
                    .src_stage_mask(vk::PipelineStageFlags2::LATE_FRAGMENT_TESTS)
                    .src_access_mask(vk::AccessFlags2::DEPTH_STENCIL_ATTACHMENT_WRITE)
                    .dst_stage_mask(
                        vk::PipelineStageFlags2::EARLY_FRAGMENT_TESTS | vk::PipelineStageFlags2::LATE_FRAGMENT_TESTS,
                    )
                    .dst_access_mask(
                        vk::AccessFlags2::DEPTH_STENCIL_ATTACHMENT_READ
                            | vk::AccessFlags2::DEPTH_STENCIL_ATTACHMENT_WRITE,
                    )
                    .old_layout(vk::ImageLayout::UNDEFINED)
                    .new_layout(vk::ImageLayout::DEPTH_ATTACHMENT_OPTIMAL)
                    .image(d.handle)
                    .subresource_range(subresource_range(vk::ImageAspectFlags::DEPTH)),
            );
        }
        let color = [vk::RenderingAttachmentInfo::default()
            .image_view(self.color.view)
            .image_layout(vk::ImageLayout::COLOR_ATTACHMENT_OPTIMAL)
            .load_op(if clear.is_some() { vk::AttachmentLoadOp::CLEAR } else { vk::AttachmentLoadOp::DONT_CARE })
            .store_op(vk::AttachmentStoreOp::STORE)
            .clear_value(vk::ClearValue { color: vk::ClearColorValue { float32: clear.unwrap_or_default() } })];
        let depth_attachment = depth_image.map(|d| {
            vk::RenderingAttachmentInfo::default()
                .image_view(d.view)
                .image_layout(vk::ImageLayout::DEPTH_ATTACHMENT_OPTIMAL)
                .load_op(vk::AttachmentLoadOp::CLEAR)
                .store_op(vk::AttachmentStoreOp::DONT_CARE)
                .clear_value(vk::ClearValue { depth_stencil: vk::ClearDepthStencilValue { depth: 1.0, stencil: 0 } })
        });
        let area = vk::Rect2D { offset: vk::Offset2D::default(), extent: self.extent };
        let mut rendering = vk::RenderingInfo::default().render_area(area).layer_count(1).color_attachments(&color);
        if let Some(d) = &depth_attachment {
            rendering = rendering.depth_attachment(d);
        }
        // A band: the whole frame's viewport moved up by the band's first row, so
        // that each framebuffer row is the frame's row `first_row` below it (the
        // scissor, the render area, keeps the draw inside the band's target).
        let (y, height) = band.map_or((0.0, self.extent.height as f32), |(first, h)| (-(first as f32), h as f32));
        let viewport =
            vk::Viewport { x: 0.0, y, width: self.extent.width as f32, height, min_depth: 0.0, max_depth: 1.0 };
        // SAFETY: `cmd` is recording, outside rendering (this function's contract);
        // the barriers, attachments and rendering info are locals that live across
        // the calls, and name this target's own images and views. Viewport and
        // scissor are the pipelines' dynamic state, set inside the rendering.
        unsafe {
            ctx.device.cmd_pipeline_barrier2(cmd, &vk::DependencyInfo::default().image_memory_barriers(&barriers));
            ctx.device.cmd_begin_rendering(cmd, &rendering);
            ctx.device.cmd_set_viewport(cmd, 0, &[viewport]);
            ctx.device.cmd_set_scissor(cmd, 0, &[area]);
        }
    }

    /// Records the end of rendering and what makes the pixels readable by the host
    /// after the fence.
    ///
    /// # Safety
    /// `cmd` is recording inside the rendering that [`Target::begin`] began on it.
    pub(crate) unsafe fn end(&self, ctx: &Context, cmd: vk::CommandBuffer) {
        let color = subresource_range(vk::ImageAspectFlags::COLOR);
        // SAFETY: `cmd` is recording inside the rendering `begin` began (this
        // function's contract).
        unsafe { ctx.device.cmd_end_rendering(cmd) };
        match &self.readback {
            Readback::InPlace { .. } => {
                // RAW: the host reads what the attachment writes wrote. Host access to
                // a linear image is defined in the GENERAL layout.
                let to_host = [vk::ImageMemoryBarrier2::default()
                    .src_stage_mask(vk::PipelineStageFlags2::COLOR_ATTACHMENT_OUTPUT)
                    .src_access_mask(vk::AccessFlags2::COLOR_ATTACHMENT_WRITE)
                    .dst_stage_mask(vk::PipelineStageFlags2::HOST)
                    .dst_access_mask(vk::AccessFlags2::HOST_READ)
                    .old_layout(vk::ImageLayout::COLOR_ATTACHMENT_OPTIMAL)
                    .new_layout(vk::ImageLayout::GENERAL)
                    .image(self.color.handle)
                    .subresource_range(color)];
                // SAFETY: `cmd` is recording, now outside rendering; the barrier is a
                // local naming this target's colour image, in the layout rendering
                // left it in.
                unsafe {
                    ctx.device
                        .cmd_pipeline_barrier2(cmd, &vk::DependencyInfo::default().image_memory_barriers(&to_host))
                };
            }
            Readback::Copy(buffer) => {
                // RAW: the copy reads what the attachment writes wrote.
                let to_transfer = [vk::ImageMemoryBarrier2::default()
                    .src_stage_mask(vk::PipelineStageFlags2::COLOR_ATTACHMENT_OUTPUT)
                    .src_access_mask(vk::AccessFlags2::COLOR_ATTACHMENT_WRITE)
                    .dst_stage_mask(vk::PipelineStageFlags2::COPY)
                    .dst_access_mask(vk::AccessFlags2::TRANSFER_READ)
                    .old_layout(vk::ImageLayout::COLOR_ATTACHMENT_OPTIMAL)
                    .new_layout(vk::ImageLayout::TRANSFER_SRC_OPTIMAL)
                    .image(self.color.handle)
                    .subresource_range(color)];
                let region = vk::BufferImageCopy::default()
                    .image_subresource(vk::ImageSubresourceLayers {
                        aspect_mask: vk::ImageAspectFlags::COLOR,
                        mip_level: 0,
                        base_array_layer: 0,
                        layer_count: 1,
                    })
                    .image_extent(vk::Extent3D { width: self.extent.width, height: self.extent.height, depth: 1 });
                // RAW: the host reads what the copy wrote. (WAR against the host's read
                // of the previous frame in this buffer: that read happened before this
                // submission, which orders it.)
                let to_host = [vk::BufferMemoryBarrier2::default()
                    .src_stage_mask(vk::PipelineStageFlags2::COPY)
                    .src_access_mask(vk::AccessFlags2::TRANSFER_WRITE)
                    .dst_stage_mask(vk::PipelineStageFlags2::HOST)
                    .dst_access_mask(vk::AccessFlags2::HOST_READ)
                    .buffer(buffer.handle)
                    .offset(0)
                    .size(vk::WHOLE_SIZE)];
                // SAFETY: `cmd` is recording, now outside rendering; the barriers and
                // region are locals naming this target's colour image (in the layout
                // each barrier leaves it in) and its readback buffer, which holds
                // exactly `4·width·height` bytes.
                unsafe {
                    let d = &ctx.device;
                    d.cmd_pipeline_barrier2(cmd, &vk::DependencyInfo::default().image_memory_barriers(&to_transfer));
                    d.cmd_copy_image_to_buffer(
                        cmd,
                        self.color.handle,
                        vk::ImageLayout::TRANSFER_SRC_OPTIMAL,
                        buffer.handle,
                        &[region],
                    );
                    d.cmd_pipeline_barrier2(cmd, &vk::DependencyInfo::default().buffer_memory_barriers(&to_host));
                }
            }
        }
    }

    /// The rendered pixels.
    ///
    /// # Safety
    /// The last frame rendered into this target has finished: its fence was waited
    /// for, so no device write to the memory read here is pending.
    pub(crate) unsafe fn pixels<'a>(&'a self, ctx: &Context) -> Result<Pixels<'a>, GpuError> {
        let (width, height) = (self.extent.width, self.extent.height);
        let packed_row = 4 * width as usize;
        match &self.readback {
            Readback::Copy(buffer) => {
                // SAFETY: the frame's copy into the buffer, made available to the host
                // by its HOST_READ barrier, finished (this function's contract).
                let bytes = unsafe { buffer.read(ctx, packed_row * height as usize) }?;
                Ok(Pixels { bytes, width, height, row_pitch: packed_row })
            }
            Readback::InPlace { offset, row_pitch } => {
                let (range, coherent) =
                    self.color.mapped_memory(ctx.non_coherent_atom_size).expect("a live image has memory");
                if !coherent {
                    // SAFETY: the image's bytes in mapped memory of this device, aligned
                    // as `buffer::mapped_range` says, whose frame finished (this
                    // function's contract); host writes to the block's buffers are
                    // flushed as they are made, so widening to the atom loses none.
                    unsafe { ctx.device.invalidate_mapped_memory_ranges(&[range]) }
                        .vk("vkInvalidateMappedMemoryRanges")?;
                }
                let mapped = self.color.mapped().expect("a linear target is mapped");
                let len = row_pitch * (height as usize - 1) + packed_row;
                Ok(Pixels { bytes: &mapped[*offset..offset + len], width, height, row_pitch: *row_pitch })
            }
        }
    }

    /// Destroys the images and the readback buffer.
    ///
    /// # Safety
    /// `ctx` made this target, and no frame rendered into it is pending.
    pub(crate) unsafe fn destroy(self, ctx: &mut Context) {
        // SAFETY: each is this target's, made on `ctx`, and no frame that uses it is
        // pending (this function's contract).
        unsafe {
            self.color.destroy(ctx);
            if let Some(depth) = self.depth {
                depth.destroy(ctx);
            }
            if let Readback::Copy(buffer) = self.readback {
                buffer.destroy(ctx);
            }
        }
    }
}

/// Whether the device can render into a linear image of this size.
fn linear_target_supported(ctx: &Context, extent: vk::Extent2D) -> bool {
    // SAFETY: `ctx.physical` was enumerated from `ctx.instance()`, which is alive;
    // the query only reads.
    let props = unsafe {
        ctx.instance().get_physical_device_image_format_properties(
            ctx.physical,
            COLOR_FORMAT,
            vk::ImageType::TYPE_2D,
            vk::ImageTiling::LINEAR,
            vk::ImageUsageFlags::COLOR_ATTACHMENT,
            vk::ImageCreateFlags::empty(),
        )
    };
    props.is_ok_and(|p| p.max_extent.width >= extent.width && p.max_extent.height >= extent.height)
}
