//! Sampled textures and the descriptor set that binds them: a [`Material`].
//!
//! A texture is uploaded as it is given: every level of a mip chain
//! ([`MipChain`], made exactly on the host), as [`TEXTURE_FORMAT`] (RGBA f32), so
//! the shaders filter the very texels the CPU reference samples, with no
//! requantization and no mipmaps made by the device. Its sampler is the plain
//! [`Sampler`] description (filters, mipmap mode, wrapping, LOD range) turned into
//! a `VkSampler` (`conv`).
//!
//! A material is set 1 of every pipeline: binding 0 the normal map, binding 1 the
//! base colour, both combined image samplers read by the fragment stage. Every draw
//! binds one (a frame without maps binds a 1×1 flat material), since the shaders
//! name both bindings whatever their variant. A material in use by frames in flight
//! is handed to [`FrameRing::retire`](super::FrameRing::retire) when it is replaced.
//!
//! Upload: the levels of both textures are copied into one host-visible staging
//! buffer, and one command buffer copies each into its level, between two barriers,
//! submitted on the device's queue with a fence of its own. Nothing waits for it
//! on the host: the frames that sample the material are submitted after it on the
//! same queue, and its last barrier orders their fragment shaders' reads after the
//! copies. The staging buffer, the command buffer and the fence are freed once the
//! fence is seen signalled ([`Material::settle`], called before each frame that
//! binds the material), or when the material is destroyed (which waits for the
//! upload first).

use super::buffer::Buffer;
use super::conv::{self, TEXTURE_FORMAT};
use super::error::{GpuError, VkResultExt};
use super::frames::wait_fence;
use super::image::{subresource_range, Image, Placement};
use super::Context;
use crate::asset::mipmap::MipChain;
use crate::asset::sampler::{Filter, Sampler};
use ash::vk;

/// One texture to upload: its levels and how it is sampled.
pub(crate) struct TextureDesc<'a> {
    /// Names the image, its sampler and its allocation.
    pub(crate) name: &'a str,
    pub(crate) chain: &'a MipChain,
    pub(crate) sampler: Sampler,
}

/// A texture on the device: its image (all levels), its sampler.
struct Texture {
    image: Image,
    sampler: vk::Sampler,
}

/// The descriptor set layout of set 1: the normal map and the base colour.
pub(crate) fn create_set_layout(ctx: &Context) -> Result<vk::DescriptorSetLayout, GpuError> {
    let binding = |b: u32| {
        vk::DescriptorSetLayoutBinding::default()
            .binding(b)
            .descriptor_type(vk::DescriptorType::COMBINED_IMAGE_SAMPLER)
            .descriptor_count(1)
            .stage_flags(vk::ShaderStageFlags::FRAGMENT)
    };
    let bindings = [binding(0), binding(1)];
    // SAFETY: `ctx.device` is alive; the create info and the bindings it points to
    // are locals that live across the call.
    let layout = unsafe {
        ctx.device.create_descriptor_set_layout(&vk::DescriptorSetLayoutCreateInfo::default().bindings(&bindings), None)
    }
    .vk("vkCreateDescriptorSetLayout")?;
    ctx.set_name(layout, "material set layout");
    Ok(layout)
}

/// The textures of one draw and the set that binds them.
pub(crate) struct Material {
    /// Normal map, base colour.
    textures: Vec<Texture>,
    pool: vk::DescriptorPool,
    pub(crate) set: vk::DescriptorSet,
    /// The upload, until it is known to have finished.
    upload: Option<Upload>,
    name: String,
}

/// An upload submitted and not yet seen finished: what it needs until then.
struct Upload {
    staging: Buffer,
    cmd: vk::CommandBuffer,
    fence: vk::Fence,
}

impl Material {
    /// Makes the images and samplers of `normal` and `color`, submits their upload
    /// and writes the set (layout `set_layout`, from [`create_set_layout`]).
    pub(crate) fn new(
        ctx: &mut Context,
        set_layout: vk::DescriptorSetLayout,
        name: &str,
        normal: &TextureDesc,
        color: &TextureDesc,
    ) -> Result<Material, GpuError> {
        let mut material = Material {
            textures: Vec::new(),
            pool: vk::DescriptorPool::null(),
            set: vk::DescriptorSet::null(),
            upload: None,
            name: name.to_string(),
        };
        if let Err(e) = material.create(ctx, set_layout, [normal, color]) {
            // SAFETY: no frame has bound the material; `destroy` waits for its upload,
            // if it was submitted.
            unsafe { material.destroy(ctx) };
            return Err(e);
        }
        Ok(material)
    }

    fn create(
        &mut self,
        ctx: &mut Context,
        set_layout: vk::DescriptorSetLayout,
        descs: [&TextureDesc; 2],
    ) -> Result<(), GpuError> {
        for desc in descs {
            let texture = Texture::new(ctx, desc)?;
            self.textures.push(texture);
        }
        self.upload = Some(upload(ctx, &self.name, &self.textures, descs)?);
        let sizes = [vk::DescriptorPoolSize { ty: vk::DescriptorType::COMBINED_IMAGE_SAMPLER, descriptor_count: 2 }];
        let pool_info = vk::DescriptorPoolCreateInfo::default().max_sets(1).pool_sizes(&sizes);
        let set_layouts = [set_layout];
        // SAFETY: `ctx.device` is alive; each create and allocate info, and what it
        // points to, are locals that live across its call; the pool has room for the
        // one set of two combined image samplers that `set_layout` describes.
        unsafe {
            self.pool = ctx.device.create_descriptor_pool(&pool_info, None).vk("vkCreateDescriptorPool")?;
            let alloc = vk::DescriptorSetAllocateInfo::default().descriptor_pool(self.pool).set_layouts(&set_layouts);
            self.set = ctx.device.allocate_descriptor_sets(&alloc).vk("vkAllocateDescriptorSets")?[0];
        }
        ctx.set_name(self.set, &self.name);
        let infos: Vec<[vk::DescriptorImageInfo; 1]> = self
            .textures
            .iter()
            .map(|t| {
                [vk::DescriptorImageInfo {
                    sampler: t.sampler,
                    image_view: t.image.view,
                    image_layout: vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL,
                }]
            })
            .collect();
        let writes: Vec<vk::WriteDescriptorSet> = infos
            .iter()
            .enumerate()
            .map(|(binding, info)| {
                vk::WriteDescriptorSet::default()
                    .dst_set(self.set)
                    .dst_binding(binding as u32)
                    .descriptor_type(vk::DescriptorType::COMBINED_IMAGE_SAMPLER)
                    .image_info(info)
            })
            .collect();
        // SAFETY: the set was just allocated and no command has bound it; each write
        // names one of its two combined-image-sampler bindings, with a live sampler
        // and a view of an image the upload (submitted before any frame that binds
        // the set) leaves in SHADER_READ_ONLY_OPTIMAL.
        unsafe { ctx.device.update_descriptor_sets(&writes, &[]) };
        Ok(())
    }

    /// Frees what the upload needed once it has finished (without waiting for it).
    pub(crate) fn settle(&mut self, ctx: &mut Context) -> Result<(), GpuError> {
        let Some(upload) = &self.upload else { return Ok(()) };
        // SAFETY: the fence is this material's, made on `ctx.device` and alive; the
        // status query only reads it.
        if unsafe { ctx.device.get_fence_status(upload.fence) }.vk("vkGetFenceStatus")? {
            let upload = self.upload.take().expect("checked");
            // SAFETY: its fence is signalled: the upload finished.
            unsafe { upload.free(ctx) };
        }
        Ok(())
    }

    /// Waits for the upload if it has not finished, then destroys the set's pool,
    /// the samplers and the images.
    ///
    /// # Safety
    /// `ctx` made the material, and no frame that binds it is pending: each such
    /// frame's fence was waited for, or the device is idle.
    pub(crate) unsafe fn destroy(self, ctx: &mut Context) {
        if let Some(upload) = self.upload {
            let label = format!("uploading {}", self.name);
            if let Err(e) = wait_fence(ctx, upload.fence, &label, None) {
                log::error!("{e}; waiting for the device to be idle before freeing it");
                let _ = ctx.wait_idle();
            }
            // SAFETY: the upload finished (its fence was waited for, or the device
            // is idle or lost).
            unsafe { upload.free(ctx) };
        }
        // SAFETY: no pending frame binds the set or reads the images (this
        // function's contract), and the upload that wrote the images finished
        // (above); the set is freed with its pool; a pool not yet made is null,
        // which vkDestroyDescriptorPool ignores.
        unsafe {
            ctx.device.destroy_descriptor_pool(self.pool, None);
            for t in self.textures {
                ctx.device.destroy_sampler(t.sampler, None);
                t.image.destroy(ctx);
            }
        }
    }
}

impl Upload {
    /// # Safety
    /// The upload finished (its fence was signalled), or it was never submitted.
    unsafe fn free(self, ctx: &mut Context) {
        // SAFETY: nothing pending uses the fence, the command buffer or the staging
        // buffer (this function's contract); the command buffer goes back to the
        // context's pool it was allocated from.
        unsafe {
            ctx.device.destroy_fence(self.fence, None);
            ctx.device.free_command_buffers(ctx.command_pool, &[self.cmd]);
            self.staging.destroy(ctx);
        }
    }
}

impl Texture {
    /// The image (its levels written by the upload) and its sampler.
    fn new(ctx: &mut Context, desc: &TextureDesc) -> Result<Texture, GpuError> {
        let base = desc.chain.base();
        check_format(ctx, desc)?;
        let max = ctx.device_info().max_image_dimension_2d;
        if base.width > max || base.height > max {
            return Err(GpuError::Unsupported(format!(
                "{}: a {}×{} texture, beyond the device's limit of {max} texels a side",
                desc.name, base.width, base.height
            )));
        }
        let image = Image::with_levels(
            ctx,
            desc.name,
            vk::Extent2D { width: base.width, height: base.height },
            TEXTURE_FORMAT,
            vk::ImageUsageFlags::SAMPLED | vk::ImageUsageFlags::TRANSFER_DST,
            vk::ImageAspectFlags::COLOR,
            Placement::Device,
            desc.chain.levels.len() as u32,
        )?;
        let s = &desc.sampler;
        let info = vk::SamplerCreateInfo::default()
            .mag_filter(conv::filter(s.mag_filter))
            .min_filter(conv::filter(s.min_filter))
            .mipmap_mode(conv::mipmap_mode(s.mipmap_mode))
            .address_mode_u(conv::address_mode(s.wrap_s))
            .address_mode_v(conv::address_mode(s.wrap_t))
            .address_mode_w(conv::address_mode(s.wrap_t))
            .mip_lod_bias(s.lod_bias as f32)
            .min_lod(conv::lod(s.min_lod))
            .max_lod(conv::lod(s.max_lod));
        // SAFETY: `ctx.device` is alive; `info` (no anisotropy, no compare, normalized
        // coordinates) lives across the call.
        match unsafe { ctx.device.create_sampler(&info, None) } {
            Ok(sampler) => {
                ctx.set_name(sampler, desc.name);
                Ok(Texture { image, sampler })
            }
            Err(result) => {
                // SAFETY: the image was just made; no command references it.
                unsafe { image.destroy(ctx) };
                Err(GpuError::from_vk("vkCreateSampler", result, || desc.name.to_string()))
            }
        }
    }
}

/// Whether the device samples [`TEXTURE_FORMAT`] (with linear filtering if asked)
/// and copies into it, in optimal tiling.
fn check_format(ctx: &Context, desc: &TextureDesc) -> Result<(), GpuError> {
    // SAFETY: `ctx.physical` is the instance's physical device the context was made on.
    let props = unsafe { ctx.instance().get_physical_device_format_properties(ctx.physical, TEXTURE_FORMAT) };
    let mut needed = vk::FormatFeatureFlags::SAMPLED_IMAGE | vk::FormatFeatureFlags::TRANSFER_DST;
    let s = &desc.sampler;
    if [s.mag_filter, s.min_filter].contains(&Filter::Linear) {
        needed |= vk::FormatFeatureFlags::SAMPLED_IMAGE_FILTER_LINEAR;
    }
    if !props.optimal_tiling_features.contains(needed) {
        return Err(GpuError::Unsupported(format!(
            "{}: device \"{}\" cannot sample {TEXTURE_FORMAT:?} images as needed ({needed:?}; it offers {:?})",
            desc.name,
            ctx.device_info().name,
            props.optimal_tiling_features
        )));
    }
    Ok(())
}

/// The barrier that moves every level of `image` from `old` to `new` layout,
/// ordering `dst` after `src`.
fn barrier(
    image: vk::Image,
    levels: usize,
    (src_stage, src_access, old): (vk::PipelineStageFlags2, vk::AccessFlags2, vk::ImageLayout),
    (dst_stage, dst_access, new): (vk::PipelineStageFlags2, vk::AccessFlags2, vk::ImageLayout),
) -> vk::ImageMemoryBarrier2<'static> {
    vk::ImageMemoryBarrier2::default()
        .src_stage_mask(src_stage)
        .src_access_mask(src_access)
        .dst_stage_mask(dst_stage)
        .dst_access_mask(dst_access)
        .old_layout(old)
        .new_layout(new)
        .image(image)
        .subresource_range(subresource_range(vk::ImageAspectFlags::COLOR).level_count(levels as u32))
}

/// Submits the copies of every level of `descs[i].chain` into `textures[i]`,
/// leaving the images in `SHADER_READ_ONLY_OPTIMAL`; see the module notes.
fn upload(ctx: &mut Context, name: &str, textures: &[Texture], descs: [&TextureDesc; 2]) -> Result<Upload, GpuError> {
    let mut bytes: Vec<u8> = Vec::new();
    let mut regions: Vec<Vec<vk::BufferImageCopy>> = Vec::new();
    for desc in descs {
        let mut levels = Vec::new();
        for (level, l) in desc.chain.levels.iter().enumerate() {
            levels.push(
                vk::BufferImageCopy::default()
                    .buffer_offset(bytes.len() as u64)
                    .image_subresource(vk::ImageSubresourceLayers {
                        aspect_mask: vk::ImageAspectFlags::COLOR,
                        mip_level: level as u32,
                        base_array_layer: 0,
                        layer_count: 1,
                    })
                    .image_extent(vk::Extent3D { width: l.width, height: l.height, depth: 1 }),
            );
            bytes.extend_from_slice(bytemuck::cast_slice::<[f32; 4], u8>(&l.texels));
        }
        regions.push(levels);
    }
    let staging = Buffer::with_data(ctx, &format!("{name} (upload)"), &bytes, vk::BufferUsageFlags::TRANSFER_SRC)?;
    drop(bytes);
    use vk::{AccessFlags2 as A, ImageLayout as L, PipelineStageFlags2 as S};
    let images: Vec<(vk::Image, usize)> =
        textures.iter().zip(&descs).map(|(t, d)| (t.image.handle, d.chain.levels.len())).collect();
    // WAW: the copies write the whole of each image; its old contents are discarded.
    let to_transfer: Vec<_> = images
        .iter()
        .map(|&(i, n)| {
            barrier(i, n, (S::NONE, A::NONE, L::UNDEFINED), (S::COPY, A::TRANSFER_WRITE, L::TRANSFER_DST_OPTIMAL))
        })
        .collect();
    // RAW: every later frame's fragment shader samples what the copies wrote (later
    // submissions on this queue are in the barrier's second scope). SHADER_READ,
    // which includes synchronization2's SHADER_SAMPLED_READ: the best-practices
    // layer of 1.3.239 (Debian 12) knows only the Vulkan 1.0 access bits for
    // SHADER_READ_ONLY_OPTIMAL and warns of the narrower one
    // (BestPractices-ImageBarrierAccessLayout).
    let to_shader: Vec<_> = images
        .iter()
        .map(|&(i, n)| {
            barrier(
                i,
                n,
                (S::COPY, A::TRANSFER_WRITE, L::TRANSFER_DST_OPTIMAL),
                (S::FRAGMENT_SHADER, A::SHADER_READ, L::SHADER_READ_ONLY_OPTIMAL),
            )
        })
        .collect();
    let alloc = vk::CommandBufferAllocateInfo::default()
        .command_pool(ctx.command_pool)
        .level(vk::CommandBufferLevel::PRIMARY)
        .command_buffer_count(1);
    // SAFETY: `ctx.device` and its command pool are alive, and only this thread uses
    // them (`ctx` is borrowed mutably); the allocate and create infos live across
    // their calls; a command buffer freed on the error path was never submitted.
    let made = unsafe {
        ctx.device.allocate_command_buffers(&alloc).vk("vkAllocateCommandBuffers").map(|c| c[0]).and_then(|cmd| {
            match ctx.device.create_fence(&vk::FenceCreateInfo::default(), None) {
                Ok(fence) => Ok((cmd, fence)),
                Err(result) => {
                    ctx.device.free_command_buffers(ctx.command_pool, &[cmd]);
                    Err(GpuError::from_vk("vkCreateFence", result, || name.to_string()))
                }
            }
        })
    };
    let (cmd, fence) = match made {
        Ok(made) => made,
        Err(e) => {
            // SAFETY: nothing was submitted that reads the staging buffer.
            unsafe { staging.destroy(ctx) };
            return Err(e);
        }
    };
    ctx.set_name(cmd, &format!("{name} (upload)"));
    ctx.set_name(fence, &format!("{name} (upload)"));
    let label = format!("uploading {name}");
    // SAFETY: `cmd` was just allocated, so it is in the initial state and only this
    // thread records it. Between begin and end: each image is in the layout each
    // barrier names as old; the copy regions lie inside the staging buffer (the levels
    // were packed into it in this order, 16 bytes a texel) and inside their levels.
    // The submit uses the device's one queue (nobody else meanwhile, `ctx` is
    // borrowed mutably) with a fresh unsignalled fence; the staging buffer, the
    // command buffer and the fence are kept until that fence is signalled.
    let submitted = unsafe {
        (|| {
            let d = &ctx.device;
            let begin = vk::CommandBufferBeginInfo::default().flags(vk::CommandBufferUsageFlags::ONE_TIME_SUBMIT);
            d.begin_command_buffer(cmd, &begin).vk("vkBeginCommandBuffer")?;
            d.cmd_pipeline_barrier2(cmd, &vk::DependencyInfo::default().image_memory_barriers(&to_transfer));
            for ((image, _), regions) in images.iter().zip(&regions) {
                d.cmd_copy_buffer_to_image(cmd, staging.handle, *image, vk::ImageLayout::TRANSFER_DST_OPTIMAL, regions);
            }
            d.cmd_pipeline_barrier2(cmd, &vk::DependencyInfo::default().image_memory_barriers(&to_shader));
            d.end_command_buffer(cmd).vk("vkEndCommandBuffer")?;
            let buffers = [cmd];
            let submit = vk::SubmitInfo::default().command_buffers(&buffers);
            d.queue_submit(ctx.queue, &[submit], fence)
                .map_err(|r| GpuError::from_vk("vkQueueSubmit", r, || label.clone()))
        })()
    };
    let upload = Upload { staging, cmd, fence };
    match submitted {
        Ok(()) => Ok(upload),
        Err(e) => {
            // SAFETY: the submit failed, so nothing of the upload is pending (a
            // recording error never reached the queue).
            unsafe { upload.free(ctx) };
            Err(e)
        }
    }
}
