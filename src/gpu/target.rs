//! The offscreen render target: colour + depth images and a host-readable buffer
//! the colour image is copied into, in the same command buffer as the draw.
//!
//! The flow is Sascha Willems' `renderheadless`, with synchronization2 barriers:
//! UNDEFINED → attachment layouts, draw (dynamic rendering), colour →
//! TRANSFER_SRC, copy to the buffer (tightly packed rows: `bufferRowLength = 0`),
//! then a TRANSFER_WRITE → HOST_READ buffer barrier before the fence.

use super::buffer::Buffer;
use super::conv::{COLOR_FORMAT, DEPTH_FORMAT};
use super::error::GpuError;
use super::image::{subresource_range, Image};
use super::Context;
use ash::vk;
use gpu_allocator::MemoryLocation;

pub(crate) struct Target {
    pub(crate) extent: vk::Extent2D,
    color: Image,
    depth: Image,
    readback: Buffer,
}

impl Target {
    pub(crate) fn new(ctx: &mut Context, width: u32, height: u32) -> Result<Target, GpuError> {
        let extent = vk::Extent2D { width, height };
        let color = Image::new(
            ctx,
            "colour target",
            extent,
            COLOR_FORMAT,
            vk::ImageUsageFlags::COLOR_ATTACHMENT | vk::ImageUsageFlags::TRANSFER_SRC,
            vk::ImageAspectFlags::COLOR,
        )?;
        let depth = match Image::new(
            ctx,
            "depth target",
            extent,
            DEPTH_FORMAT,
            vk::ImageUsageFlags::DEPTH_STENCIL_ATTACHMENT,
            vk::ImageAspectFlags::DEPTH,
        ) {
            Ok(d) => d,
            Err(e) => {
                color.destroy(ctx);
                return Err(e);
            }
        };
        let size = width as u64 * height as u64 * 4;
        match Buffer::new(ctx, "readback buffer", size, vk::BufferUsageFlags::TRANSFER_DST, MemoryLocation::GpuToCpu) {
            Ok(readback) => Ok(Target { extent, color, depth, readback }),
            Err(e) => {
                color.destroy(ctx);
                depth.destroy(ctx);
                Err(e)
            }
        }
    }

    /// Transitions the attachments and begins rendering, cleared to `background`.
    pub(crate) fn begin(&self, ctx: &Context, cmd: vk::CommandBuffer, background: [f32; 4]) {
        let barriers = [
            vk::ImageMemoryBarrier2::default()
                .src_stage_mask(vk::PipelineStageFlags2::TOP_OF_PIPE)
                .dst_stage_mask(vk::PipelineStageFlags2::COLOR_ATTACHMENT_OUTPUT)
                .dst_access_mask(vk::AccessFlags2::COLOR_ATTACHMENT_WRITE)
                .old_layout(vk::ImageLayout::UNDEFINED)
                .new_layout(vk::ImageLayout::COLOR_ATTACHMENT_OPTIMAL)
                .image(self.color.handle)
                .subresource_range(subresource_range(vk::ImageAspectFlags::COLOR)),
            vk::ImageMemoryBarrier2::default()
                .src_stage_mask(vk::PipelineStageFlags2::LATE_FRAGMENT_TESTS)
                .src_access_mask(vk::AccessFlags2::DEPTH_STENCIL_ATTACHMENT_WRITE)
                .dst_stage_mask(
                    vk::PipelineStageFlags2::EARLY_FRAGMENT_TESTS | vk::PipelineStageFlags2::LATE_FRAGMENT_TESTS,
                )
                .dst_access_mask(
                    vk::AccessFlags2::DEPTH_STENCIL_ATTACHMENT_READ | vk::AccessFlags2::DEPTH_STENCIL_ATTACHMENT_WRITE,
                )
                .old_layout(vk::ImageLayout::UNDEFINED)
                .new_layout(vk::ImageLayout::DEPTH_ATTACHMENT_OPTIMAL)
                .image(self.depth.handle)
                .subresource_range(subresource_range(vk::ImageAspectFlags::DEPTH)),
        ];
        let color = [vk::RenderingAttachmentInfo::default()
            .image_view(self.color.view)
            .image_layout(vk::ImageLayout::COLOR_ATTACHMENT_OPTIMAL)
            .load_op(vk::AttachmentLoadOp::CLEAR)
            .store_op(vk::AttachmentStoreOp::STORE)
            .clear_value(vk::ClearValue { color: vk::ClearColorValue { float32: background } })];
        let depth = vk::RenderingAttachmentInfo::default()
            .image_view(self.depth.view)
            .image_layout(vk::ImageLayout::DEPTH_ATTACHMENT_OPTIMAL)
            .load_op(vk::AttachmentLoadOp::CLEAR)
            .store_op(vk::AttachmentStoreOp::DONT_CARE)
            .clear_value(vk::ClearValue { depth_stencil: vk::ClearDepthStencilValue { depth: 1.0, stencil: 0 } });
        let area = vk::Rect2D { offset: vk::Offset2D::default(), extent: self.extent };
        let rendering = vk::RenderingInfo::default()
            .render_area(area)
            .layer_count(1)
            .color_attachments(&color)
            .depth_attachment(&depth);
        let viewport = vk::Viewport {
            x: 0.0,
            y: 0.0,
            width: self.extent.width as f32,
            height: self.extent.height as f32,
            min_depth: 0.0,
            max_depth: 1.0,
        };
        // SAFETY: cmd is in the recording state; all structs live across the calls.
        unsafe {
            ctx.device.cmd_pipeline_barrier2(cmd, &vk::DependencyInfo::default().image_memory_barriers(&barriers));
            ctx.device.cmd_begin_rendering(cmd, &rendering);
            ctx.device.cmd_set_viewport(cmd, 0, &[viewport]);
            ctx.device.cmd_set_scissor(cmd, 0, &[area]);
        }
    }

    /// Ends rendering and copies the colour image into the readback buffer.
    pub(crate) fn end_and_copy(&self, ctx: &Context, cmd: vk::CommandBuffer) {
        let to_transfer = [vk::ImageMemoryBarrier2::default()
            .src_stage_mask(vk::PipelineStageFlags2::COLOR_ATTACHMENT_OUTPUT)
            .src_access_mask(vk::AccessFlags2::COLOR_ATTACHMENT_WRITE)
            .dst_stage_mask(vk::PipelineStageFlags2::COPY)
            .dst_access_mask(vk::AccessFlags2::TRANSFER_READ)
            .old_layout(vk::ImageLayout::COLOR_ATTACHMENT_OPTIMAL)
            .new_layout(vk::ImageLayout::TRANSFER_SRC_OPTIMAL)
            .image(self.color.handle)
            .subresource_range(subresource_range(vk::ImageAspectFlags::COLOR))];
        let region = vk::BufferImageCopy::default()
            .buffer_offset(0)
            .buffer_row_length(0)
            .buffer_image_height(0)
            .image_subresource(vk::ImageSubresourceLayers {
                aspect_mask: vk::ImageAspectFlags::COLOR,
                mip_level: 0,
                base_array_layer: 0,
                layer_count: 1,
            })
            .image_extent(vk::Extent3D { width: self.extent.width, height: self.extent.height, depth: 1 });
        let to_host = [vk::BufferMemoryBarrier2::default()
            .src_stage_mask(vk::PipelineStageFlags2::COPY)
            .src_access_mask(vk::AccessFlags2::TRANSFER_WRITE)
            .dst_stage_mask(vk::PipelineStageFlags2::HOST)
            .dst_access_mask(vk::AccessFlags2::HOST_READ)
            .buffer(self.readback.handle)
            .offset(0)
            .size(vk::WHOLE_SIZE)];
        // SAFETY: cmd is recording inside the rendering begun by `begin`.
        unsafe {
            ctx.device.cmd_end_rendering(cmd);
            ctx.device.cmd_pipeline_barrier2(cmd, &vk::DependencyInfo::default().image_memory_barriers(&to_transfer));
            ctx.device.cmd_copy_image_to_buffer(
                cmd,
                self.color.handle,
                vk::ImageLayout::TRANSFER_SRC_OPTIMAL,
                self.readback.handle,
                &[region],
            );
            ctx.device.cmd_pipeline_barrier2(cmd, &vk::DependencyInfo::default().buffer_memory_barriers(&to_host));
        }
    }

    /// The rendered RGBA8 pixels, row 0 first; call after the frame's fence.
    pub(crate) fn pixels<'a>(&'a self, ctx: &Context) -> Result<&'a [u8], GpuError> {
        let len = self.extent.width as usize * self.extent.height as usize * 4;
        self.readback.read(ctx, len)
    }

    pub(crate) fn destroy(self, ctx: &mut Context) {
        self.color.destroy(ctx);
        self.depth.destroy(ctx);
        self.readback.destroy(ctx);
    }
}
