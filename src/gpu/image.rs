//! A 2D `VkImage` with its view and gpu-allocator memory (device-local).

use super::error::{GpuError, VkResultExt};
use super::Context;
use ash::vk;
use gpu_allocator::vulkan::{Allocation, AllocationCreateDesc, AllocationScheme};
use gpu_allocator::MemoryLocation;

pub(crate) struct Image {
    pub(crate) handle: vk::Image,
    pub(crate) view: vk::ImageView,
    allocation: Option<Allocation>,
}

impl Image {
    pub(crate) fn new(
        ctx: &mut Context,
        name: &str,
        extent: vk::Extent2D,
        format: vk::Format,
        usage: vk::ImageUsageFlags,
        aspect: vk::ImageAspectFlags,
    ) -> Result<Image, GpuError> {
        let info = vk::ImageCreateInfo::default()
            .image_type(vk::ImageType::TYPE_2D)
            .format(format)
            .extent(vk::Extent3D { width: extent.width, height: extent.height, depth: 1 })
            .mip_levels(1)
            .array_layers(1)
            .samples(vk::SampleCountFlags::TYPE_1)
            .tiling(vk::ImageTiling::OPTIMAL)
            .usage(usage)
            .sharing_mode(vk::SharingMode::EXCLUSIVE)
            .initial_layout(vk::ImageLayout::UNDEFINED);
        // SAFETY: valid device and create info.
        let handle = unsafe { ctx.device.create_image(&info, None) }.vk("vkCreateImage")?;
        let mut image = Image { handle, view: vk::ImageView::null(), allocation: None };
        // SAFETY: handle was just created on this device.
        let requirements = unsafe { ctx.device.get_image_memory_requirements(handle) };
        let allocated = ctx.allocator().allocate(&AllocationCreateDesc {
            name,
            requirements,
            location: MemoryLocation::GpuOnly,
            linear: false,
            allocation_scheme: AllocationScheme::GpuAllocatorManaged,
        });
        match allocated {
            Ok(a) => image.allocation = Some(a),
            Err(source) => {
                image.destroy(ctx);
                return Err(GpuError::Memory { what: name.to_string(), source });
            }
        }
        let memory = image.allocation.as_ref().expect("just set");
        // SAFETY: memory from this device's allocator, sized by the requirements.
        if let Err(result) = unsafe { ctx.device.bind_image_memory(handle, memory.memory(), memory.offset()) } {
            image.destroy(ctx);
            return Err(GpuError::Vulkan { call: "vkBindImageMemory", result });
        }
        let view_info = vk::ImageViewCreateInfo::default()
            .image(handle)
            .view_type(vk::ImageViewType::TYPE_2D)
            .format(format)
            .subresource_range(subresource_range(aspect));
        // SAFETY: bound image of this device.
        match unsafe { ctx.device.create_image_view(&view_info, None) } {
            Ok(view) => image.view = view,
            Err(result) => {
                image.destroy(ctx);
                return Err(GpuError::Vulkan { call: "vkCreateImageView", result });
            }
        }
        Ok(image)
    }

    /// Destroys view, image and memory; the device must be done with them.
    pub(crate) fn destroy(self, ctx: &mut Context) {
        // SAFETY: the caller guarantees no pending GPU use; null view is skipped.
        unsafe {
            if self.view != vk::ImageView::null() {
                ctx.device.destroy_image_view(self.view, None);
            }
            ctx.device.destroy_image(self.handle, None);
        }
        if let Some(allocation) = self.allocation {
            if let Err(e) = ctx.allocator().free(allocation) {
                log::error!("freeing image memory: {e}");
            }
        }
    }
}

pub(crate) fn subresource_range(aspect: vk::ImageAspectFlags) -> vk::ImageSubresourceRange {
    vk::ImageSubresourceRange::default().aspect_mask(aspect).level_count(1).layer_count(1)
}
