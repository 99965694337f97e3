//! Graphics pipelines: one layout (set 0: the frame's uniform buffer; set 1: a
//! [`Material`](super::Material)'s two textures), one pipeline per [`PipelineKey`],
//! created on first use and kept for the cache's life.
//!
//! This layer knows programs only as SPIR-V, a vertex layout and a handful of
//! specialization constants; what the constants mean is the render layer's business.
//! Variants are specialization constants on shared SPIR-V, so a batch that
//! switches variant pays for each pipeline once. Pipelines are never replaced, so
//! they are destroyed only with the cache (`unsafe`: after the device is idle). A
//! draw names its pipeline by a [`Pipeline`] borrowed from the cache, so the cache
//! cannot be destroyed while a draw that names one is being built.

use super::conv::{self, VertexFormat, COLOR_FORMAT};
use super::error::{GpuError, VkResultExt};
use super::Context;
use ash::vk;
use std::collections::HashMap;

/// How many specialization constants a key carries: constant_id `i` is
/// `specialization[i]`, a 32-bit value (a `bool` is a VkBool32).
pub(crate) const MAX_SPECIALIZATION: usize = 11;

/// A vertex attribute: shader location, format, byte offset in the vertex.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub(crate) struct VertexAttribute {
    pub(crate) location: u32,
    pub(crate) format: VertexFormat,
    pub(crate) offset: u32,
}

/// A vertex + fragment shader pair and the vertex layout it reads.
#[derive(Debug)]
pub(crate) struct Program {
    /// Unique; identifies the program in the cache and in debug names.
    pub(crate) name: &'static str,
    pub(crate) vertex_spirv: &'static [u8],
    pub(crate) fragment_spirv: &'static [u8],
    /// Bytes from one vertex to the next.
    pub(crate) stride: u32,
    pub(crate) attributes: &'static [VertexAttribute],
}

/// Everything that selects a pipeline.
#[derive(Clone, Copy, Debug)]
pub(crate) struct PipelineKey {
    pub(crate) program: &'static Program,
    pub(crate) specialization: [u32; MAX_SPECIALIZATION],
    /// Depth test and write against a depth attachment; without it the pipeline
    /// has no depth attachment at all.
    pub(crate) depth_test: bool,
}

impl PartialEq for PipelineKey {
    fn eq(&self, other: &Self) -> bool {
        self.program.name == other.program.name
            && self.specialization == other.specialization
            && self.depth_test == other.depth_test
    }
}

impl Eq for PipelineKey {}

impl std::hash::Hash for PipelineKey {
    fn hash<H: std::hash::Hasher>(&self, state: &mut H) {
        (self.program.name, self.specialization, self.depth_test).hash(state);
    }
}

/// One pipeline of the cache, with the layout it was made with.
#[derive(Debug)]
pub(crate) struct Pipeline {
    pub(crate) handle: vk::Pipeline,
    pub(crate) layout: vk::PipelineLayout,
    /// Whether it tests depth (a draw then needs a depth attachment).
    pub(crate) depth_test: bool,
    /// Bytes per vertex its program reads.
    pub(crate) stride: u32,
}

/// The pipeline cache: the layout every program shares and one pipeline per key.
pub(crate) struct Pipelines {
    /// Set 0: the uniform buffer.
    pub(crate) set_layout: vk::DescriptorSetLayout,
    /// Set 1: a material's textures.
    pub(crate) material_layout: vk::DescriptorSetLayout,
    layout: vk::PipelineLayout,
    modules: HashMap<&'static str, (vk::ShaderModule, vk::ShaderModule)>,
    pipelines: HashMap<PipelineKey, Pipeline>,
}

impl Pipelines {
    pub(crate) fn new(ctx: &Context) -> Result<Pipelines, GpuError> {
        let mut p = Pipelines {
            set_layout: vk::DescriptorSetLayout::null(),
            material_layout: vk::DescriptorSetLayout::null(),
            layout: vk::PipelineLayout::null(),
            modules: HashMap::new(),
            pipelines: HashMap::new(),
        };
        if let Err(e) = p.create_layout(ctx) {
            // SAFETY: nothing was recorded with the cache's objects yet.
            unsafe { p.destroy(ctx) };
            return Err(e);
        }
        Ok(p)
    }

    fn create_layout(&mut self, ctx: &Context) -> Result<(), GpuError> {
        let d = &ctx.device;
        let bindings = [vk::DescriptorSetLayoutBinding::default()
            .binding(0)
            .descriptor_type(vk::DescriptorType::UNIFORM_BUFFER)
            .descriptor_count(1)
            .stage_flags(vk::ShaderStageFlags::VERTEX | vk::ShaderStageFlags::FRAGMENT)];
        // SAFETY: `ctx.device` is alive; each create info, and the binding and set
        // layout arrays it points to, are locals that live across its call; the
        // pipeline layout is made from the set layout created just before it.
        unsafe {
            self.set_layout = d
                .create_descriptor_set_layout(&vk::DescriptorSetLayoutCreateInfo::default().bindings(&bindings), None)
                .vk("vkCreateDescriptorSetLayout")?;
            self.material_layout = super::texture::create_set_layout(ctx)?;
            let set_layouts = [self.set_layout, self.material_layout];
            self.layout = d
                .create_pipeline_layout(&vk::PipelineLayoutCreateInfo::default().set_layouts(&set_layouts), None)
                .vk("vkCreatePipelineLayout")?;
        }
        Ok(())
    }

    /// The pipeline for `key`, created on first use.
    pub(crate) fn get(&mut self, ctx: &Context, key: PipelineKey) -> Result<&Pipeline, GpuError> {
        if !self.pipelines.contains_key(&key) {
            let (vert, frag) = self.modules(ctx, key.program)?;
            let handle = create_pipeline(ctx, self.layout, vert, frag, &key)?;
            ctx.set_name(handle, key.program.name);
            log::debug!("created pipeline {} {:?} depth {}", key.program.name, key.specialization, key.depth_test);
            self.pipelines.insert(
                key,
                Pipeline { handle, layout: self.layout, depth_test: key.depth_test, stride: key.program.stride },
            );
        }
        Ok(&self.pipelines[&key])
    }

    fn modules(&mut self, ctx: &Context, program: &Program) -> Result<(vk::ShaderModule, vk::ShaderModule), GpuError> {
        if let Some(&m) = self.modules.get(program.name) {
            return Ok(m);
        }
        let vert = shader_module(ctx, program.vertex_spirv)?;
        let frag = match shader_module(ctx, program.fragment_spirv) {
            Ok(m) => m,
            Err(e) => {
                // SAFETY: `vert` was just made on `ctx.device` and no pipeline was
                // created from it.
                unsafe { ctx.device.destroy_shader_module(vert, None) };
                return Err(e);
            }
        };
        ctx.set_name(vert, program.name);
        ctx.set_name(frag, program.name);
        self.modules.insert(program.name, (vert, frag));
        Ok((vert, frag))
    }

    /// Destroys every pipeline, module and layout.
    ///
    /// # Safety
    /// `ctx` made the cache, and no command buffer recorded with one of its
    /// pipelines or its layout is pending (every frame's fence was waited for, or the
    /// device is idle).
    pub(crate) unsafe fn destroy(self, ctx: &Context) {
        let d = &ctx.device;
        // SAFETY: every handle is this cache's, made on `ctx.device`, and no pending
        // command uses one (this function's contract); the layouts go after the
        // pipelines made with them, and destroying a null handle (a layout not yet
        // made) is a no-op.
        unsafe {
            for (_, p) in self.pipelines {
                d.destroy_pipeline(p.handle, None);
            }
            for (_, (v, f)) in self.modules {
                d.destroy_shader_module(v, None);
                d.destroy_shader_module(f, None);
            }
            d.destroy_pipeline_layout(self.layout, None);
            d.destroy_descriptor_set_layout(self.set_layout, None);
            d.destroy_descriptor_set_layout(self.material_layout, None);
        }
    }
}

fn shader_module(ctx: &Context, bytes: &[u8]) -> Result<vk::ShaderModule, GpuError> {
    let code = ash::util::read_spv(&mut std::io::Cursor::new(bytes))
        .map_err(|e| GpuError::Unsupported(format!("malformed SPIR-V: {e}")))?;
    // SAFETY: `ctx.device` is alive; `code` is whole, aligned SPIR-V words
    // (`read_spv` checked the magic number and length) that shaderc compiled and
    // validated in build.rs; the create info lives across the call.
    unsafe { ctx.device.create_shader_module(&vk::ShaderModuleCreateInfo::default().code(&code), None) }
        .vk("vkCreateShaderModule")
}

/// constant_id i at byte offset 4·i.
const SPEC_ENTRIES: [vk::SpecializationMapEntry; MAX_SPECIALIZATION] = {
    let mut entries = [vk::SpecializationMapEntry { constant_id: 0, offset: 0, size: 4 }; MAX_SPECIALIZATION];
    let mut i = 0;
    while i < MAX_SPECIALIZATION {
        entries[i] = vk::SpecializationMapEntry { constant_id: i as u32, offset: 4 * i as u32, size: 4 };
        i += 1;
    }
    entries
};

fn create_pipeline(
    ctx: &Context,
    layout: vk::PipelineLayout,
    vert: vk::ShaderModule,
    frag: vk::ShaderModule,
    key: &PipelineKey,
) -> Result<vk::Pipeline, GpuError> {
    let spec =
        vk::SpecializationInfo::default().map_entries(&SPEC_ENTRIES).data(bytemuck::cast_slice(&key.specialization));
    let stages = [
        vk::PipelineShaderStageCreateInfo::default()
            .stage(vk::ShaderStageFlags::VERTEX)
            .module(vert)
            .name(c"main")
            .specialization_info(&spec),
        vk::PipelineShaderStageCreateInfo::default()
            .stage(vk::ShaderStageFlags::FRAGMENT)
            .module(frag)
            .name(c"main")
            .specialization_info(&spec),
    ];
    let program = key.program;
    let bindings = [vk::VertexInputBindingDescription {
        binding: 0,
        stride: program.stride,
        input_rate: vk::VertexInputRate::VERTEX,
    }];
    let attributes: Vec<vk::VertexInputAttributeDescription> = program
        .attributes
        .iter()
        .map(|a| vk::VertexInputAttributeDescription {
            location: a.location,
            binding: 0,
            format: conv::vertex_format(a.format),
            offset: a.offset,
        })
        .collect();
    let vertex_input = vk::PipelineVertexInputStateCreateInfo::default()
        .vertex_binding_descriptions(&bindings)
        .vertex_attribute_descriptions(&attributes);
    let input_assembly =
        vk::PipelineInputAssemblyStateCreateInfo::default().topology(vk::PrimitiveTopology::TRIANGLE_LIST);
    let viewport = vk::PipelineViewportStateCreateInfo::default().viewport_count(1).scissor_count(1);
    // No culling: both sides of a surface are drawn (two-sided lighting), and closed
    // meshes rely on depth. The front face is dynamic: a mirroring transform flips it.
    let raster = vk::PipelineRasterizationStateCreateInfo::default()
        .polygon_mode(vk::PolygonMode::FILL)
        .cull_mode(vk::CullModeFlags::NONE)
        .line_width(1.0);
    let multisample =
        vk::PipelineMultisampleStateCreateInfo::default().rasterization_samples(vk::SampleCountFlags::TYPE_1);
    let depth = vk::PipelineDepthStencilStateCreateInfo::default()
        .depth_test_enable(key.depth_test)
        .depth_write_enable(key.depth_test)
        .depth_compare_op(vk::CompareOp::LESS);
    let blend_attachments =
        [vk::PipelineColorBlendAttachmentState::default().color_write_mask(vk::ColorComponentFlags::RGBA)];
    let blend = vk::PipelineColorBlendStateCreateInfo::default().attachments(&blend_attachments);
    let dynamic_states = [vk::DynamicState::VIEWPORT, vk::DynamicState::SCISSOR, vk::DynamicState::FRONT_FACE];
    let dynamic = vk::PipelineDynamicStateCreateInfo::default().dynamic_states(&dynamic_states);
    let color_formats = [COLOR_FORMAT];
    let depth_format = if key.depth_test { ctx.depth_format } else { vk::Format::UNDEFINED };
    let mut rendering = vk::PipelineRenderingCreateInfo::default()
        .color_attachment_formats(&color_formats)
        .depth_attachment_format(depth_format);
    let info = vk::GraphicsPipelineCreateInfo::default()
        .stages(&stages)
        .vertex_input_state(&vertex_input)
        .input_assembly_state(&input_assembly)
        .viewport_state(&viewport)
        .rasterization_state(&raster)
        .multisample_state(&multisample)
        .depth_stencil_state(&depth)
        .color_blend_state(&blend)
        .dynamic_state(&dynamic)
        .layout(layout)
        .push_next(&mut rendering);
    // SAFETY: `ctx.device` is alive; `layout` and both modules were made on it and
    // are alive; every state struct `info` points to is a local that lives across
    // the call; the colour and depth formats given for dynamic rendering are ones the
    // device renders to (the depth format was queried for it).
    let pipelines = unsafe { ctx.device.create_graphics_pipelines(vk::PipelineCache::null(), &[info], None) }
        .map_err(|(_, result)| GpuError::from_vk("vkCreateGraphicsPipelines", result, || program.name.to_string()))?;
    Ok(pipelines[0])
}
