//! A 2D `VkImage` with its view and gpu-allocator memory: one level (targets) or a
//! mip chain (sampled textures).
//!
//! Like a [`Buffer`](super::buffer::Buffer), an image is given back with the
//! `unsafe` [`Image::destroy`]; dropping one instead trips a debug assertion.

use super::error::{GpuError, VkResultExt};
use super::Context;
use ash::vk;
use gpu_allocator::vulkan::{Allocation, AllocationCreateDesc, AllocationScheme};
use gpu_allocator::MemoryLocation;

pub(crate) struct Image {
    pub(crate) handle: vk::Image,
    pub(crate) view: vk::ImageView,
    allocation: Option<Allocation>,
    name: String,
}

/// How an image is laid out and where its memory lives.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Placement {
    /// Optimal tiling in device memory.
    Device,
    /// Linear tiling in host-visible, mapped memory (read in place after a frame).
    HostLinear,
}

impl Image {
    /// A single-level image.
    pub(crate) fn new(
        ctx: &mut Context,
        name: &str,
        extent: vk::Extent2D,
        format: vk::Format,
        usage: vk::ImageUsageFlags,
        aspect: vk::ImageAspectFlags,
        placement: Placement,
    ) -> Result<Image, GpuError> {
        Image::with_levels(ctx, name, extent, format, usage, aspect, placement, 1)
    }

    /// An image of `levels` mip levels (Vulkan's sizes: each half the one above,
    /// rounded down, at least 1), its view covering them all.
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn with_levels(
        ctx: &mut Context,
        name: &str,
        extent: vk::Extent2D,
        format: vk::Format,
        usage: vk::ImageUsageFlags,
        aspect: vk::ImageAspectFlags,
        placement: Placement,
        levels: u32,
    ) -> Result<Image, GpuError> {
        let (tiling, location) = match placement {
            Placement::Device => (vk::ImageTiling::OPTIMAL, MemoryLocation::GpuOnly),
            Placement::HostLinear => (vk::ImageTiling::LINEAR, MemoryLocation::GpuToCpu),
        };
        let info = vk::ImageCreateInfo::default()
            .image_type(vk::ImageType::TYPE_2D)
            .format(format)
            .extent(vk::Extent3D { width: extent.width, height: extent.height, depth: 1 })
            .mip_levels(levels)
            .array_layers(1)
            .samples(vk::SampleCountFlags::TYPE_1)
            .tiling(tiling)
            .usage(usage)
            .sharing_mode(vk::SharingMode::EXCLUSIVE)
            .initial_layout(vk::ImageLayout::UNDEFINED);
        // SAFETY: `ctx.device` is alive; `info` describes a 2D image with exclusive
        // sharing and an undefined initial layout, and lives across the call. Its
        // format, tiling, usage and level count are ones the device supports: the
        // depth format was queried (`choose_depth_format`), `Target::new` checks
        // linear colour attachments before asking for one, and `texture::Material`
        // checks its format's features and the size (levels follow from it).
        let handle = unsafe { ctx.device.create_image(&info, None) }.vk("vkCreateImage")?;
        ctx.set_name(handle, name);
        let mut image = Image { handle, view: vk::ImageView::null(), allocation: None, name: name.to_string() };
        // SAFETY: `handle` was just created on `ctx.device`.
        let requirements = unsafe { ctx.device.get_image_memory_requirements(handle) };
        let allocated = ctx.allocate(&AllocationCreateDesc {
            name,
            requirements,
            location,
            linear: placement == Placement::HostLinear,
            // A host-linear image's mapped slice starts at its allocation, where the
            // image is bound (its first byte), sub-allocated or not; one of
            // `DEDICATED_FROM` bytes or more has memory of its own, as buffers do.
            allocation_scheme: match placement {
                Placement::HostLinear if requirements.size >= super::buffer::DEDICATED_FROM => {
                    AllocationScheme::DedicatedImage(handle)
                }
                _ => AllocationScheme::GpuAllocatorManaged,
            },
        });
        match allocated {
            Ok(a) => image.allocation = Some(a),
            Err(source) => {
                // SAFETY: no command has referenced the image.
                unsafe { image.destroy(ctx) };
                return Err(GpuError::allocation(name, source));
            }
        }
        let memory = image.allocation.as_ref().expect("just set");
        // SAFETY: `handle` has no memory bound yet; the allocation comes from this
        // device's allocator, made for `requirements`, at its offset.
        if let Err(result) = unsafe { ctx.device.bind_image_memory(handle, memory.memory(), memory.offset()) } {
            // SAFETY: no command has referenced the image.
            unsafe { image.destroy(ctx) };
            return Err(GpuError::from_vk("vkBindImageMemory", result, || name.to_string()));
        }
        let view_info = vk::ImageViewCreateInfo::default()
            .image(handle)
            .view_type(vk::ImageViewType::TYPE_2D)
            .format(format)
            .subresource_range(subresource_range(aspect).level_count(levels));
        // SAFETY: `handle` is an image of `ctx.device` with memory bound; the view has
        // the image's format and covers its levels and its layer with the aspect it
        // was made for; `view_info` lives across the call.
        match unsafe { ctx.device.create_image_view(&view_info, None) } {
            Ok(view) => image.view = view,
            Err(result) => {
                // SAFETY: no command has referenced the image.
                unsafe { image.destroy(ctx) };
                return Err(GpuError::from_vk("vkCreateImageView", result, || name.to_string()));
            }
        }
        Ok(image)
    }

    /// The mapped bytes of a [`Placement::HostLinear`] image, from its first byte.
    pub(crate) fn mapped(&self) -> Option<&[u8]> {
        self.allocation.as_ref()?.mapped_slice()
    }

    /// The range an invalidate of the image's mapped memory takes (its own bytes,
    /// widened to `atom`, the device's `nonCoherentAtomSize`), and whether the memory
    /// is coherent (needs none).
    pub(crate) fn mapped_memory(&self, atom: u64) -> Option<(vk::MappedMemoryRange<'static>, bool)> {
        let a = self.allocation.as_ref()?;
        let (offset, size) = super::buffer::mapped_range(a, atom);
        // SAFETY: the memory handle is only used for an invalidate while the
        // allocation (borrowed through `self`) is alive; it is not freed through it.
        let range = vk::MappedMemoryRange::default().memory(unsafe { a.memory() }).offset(offset).size(size);
        Some((range, a.memory_properties().contains(vk::MemoryPropertyFlags::HOST_COHERENT)))
    }

    /// Destroys view, image and memory.
    ///
    /// # Safety
    /// `ctx` is the context that created the image, and no command buffer that
    /// references it may be pending (its frames' fences were waited for, or the
    /// device is idle).
    pub(crate) unsafe fn destroy(mut self, ctx: &mut Context) {
        // SAFETY: view and image belong to `ctx.device` and no pending command uses
        // them (this function's contract); a view not yet created is skipped.
        unsafe {
            if self.view != vk::ImageView::null() {
                ctx.device.destroy_image_view(self.view, None);
            }
            ctx.device.destroy_image(self.handle, None);
        }
        self.handle = vk::Image::null();
        if let Some(allocation) = self.allocation.take() {
            if let Err(e) = ctx.allocator().free(allocation) {
                log::error!("freeing image memory: {e}");
            }
        }
    }
}

impl Drop for Image {
    fn drop(&mut self) {
        if self.handle != vk::Image::null() {
            log::error!("GPU image \"{}\" dropped without Image::destroy: its memory leaks", self.name);
            if !std::thread::panicking() {
                debug_assert!(false, "GPU image \"{}\" dropped without Image::destroy", self.name);
            }
        }
    }
}

pub(crate) fn subresource_range(aspect: vk::ImageAspectFlags) -> vk::ImageSubresourceRange {
    vk::ImageSubresourceRange::default().aspect_mask(aspect).level_count(1).layer_count(1)
}
