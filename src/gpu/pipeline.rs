//! Graphics pipelines: one layout (a single uniform buffer), one pipeline per
//! [`PipelineKey`], created on first use and kept for the renderer's life.
//!
//! Variants are specialization constants on shared SPIR-V, so a batch that
//! switches pattern or model pays for each pipeline once.

use super::conv::{PipelineKey, Shader, COLOR_FORMAT, DEPTH_FORMAT, SPEC_ENTRIES};
use super::error::{GpuError, VkResultExt};
use super::shaders::shader_spirv;
use super::Context;
use crate::math::mesh::Vertex;
use ash::vk;
use std::collections::HashMap;

pub(crate) struct Pipelines {
    set_layout: vk::DescriptorSetLayout,
    pub(crate) layout: vk::PipelineLayout,
    pool: vk::DescriptorPool,
    /// The descriptor set, bound to the uniform buffer given to `new`.
    pub(crate) set: vk::DescriptorSet,
    modules: HashMap<Shader, (vk::ShaderModule, vk::ShaderModule)>,
    pipelines: HashMap<PipelineKey, vk::Pipeline>,
}

impl Pipelines {
    pub(crate) fn new(ctx: &Context, uniform_buffer: vk::Buffer, uniform_size: u64) -> Result<Pipelines, GpuError> {
        let mut p = Pipelines {
            set_layout: vk::DescriptorSetLayout::null(),
            layout: vk::PipelineLayout::null(),
            pool: vk::DescriptorPool::null(),
            set: vk::DescriptorSet::null(),
            modules: HashMap::new(),
            pipelines: HashMap::new(),
        };
        if let Err(e) = p.create_layout(ctx, uniform_buffer, uniform_size) {
            p.destroy(ctx);
            return Err(e);
        }
        Ok(p)
    }

    fn create_layout(&mut self, ctx: &Context, uniform_buffer: vk::Buffer, uniform_size: u64) -> Result<(), GpuError> {
        let d = &ctx.device;
        let bindings = [vk::DescriptorSetLayoutBinding::default()
            .binding(0)
            .descriptor_type(vk::DescriptorType::UNIFORM_BUFFER)
            .descriptor_count(1)
            .stage_flags(vk::ShaderStageFlags::VERTEX | vk::ShaderStageFlags::FRAGMENT)];
        // SAFETY: valid device; create infos live across each call.
        unsafe {
            self.set_layout = d
                .create_descriptor_set_layout(&vk::DescriptorSetLayoutCreateInfo::default().bindings(&bindings), None)
                .vk("vkCreateDescriptorSetLayout")?;
            let set_layouts = [self.set_layout];
            self.layout = d
                .create_pipeline_layout(&vk::PipelineLayoutCreateInfo::default().set_layouts(&set_layouts), None)
                .vk("vkCreatePipelineLayout")?;
            let sizes = [vk::DescriptorPoolSize { ty: vk::DescriptorType::UNIFORM_BUFFER, descriptor_count: 1 }];
            self.pool = d
                .create_descriptor_pool(&vk::DescriptorPoolCreateInfo::default().max_sets(1).pool_sizes(&sizes), None)
                .vk("vkCreateDescriptorPool")?;
            let alloc = vk::DescriptorSetAllocateInfo::default().descriptor_pool(self.pool).set_layouts(&set_layouts);
            self.set = d.allocate_descriptor_sets(&alloc).vk("vkAllocateDescriptorSets")?[0];
            let buffer_info = [vk::DescriptorBufferInfo { buffer: uniform_buffer, offset: 0, range: uniform_size }];
            let write = vk::WriteDescriptorSet::default()
                .dst_set(self.set)
                .dst_binding(0)
                .descriptor_type(vk::DescriptorType::UNIFORM_BUFFER)
                .buffer_info(&buffer_info);
            d.update_descriptor_sets(&[write], &[]);
        }
        Ok(())
    }

    /// The pipeline for `key`, created on first use.
    pub(crate) fn get(&mut self, ctx: &Context, key: PipelineKey) -> Result<vk::Pipeline, GpuError> {
        if let Some(&p) = self.pipelines.get(&key) {
            return Ok(p);
        }
        let (vert, frag) = self.modules(ctx, key.shader)?;
        let pipeline = create_pipeline(ctx, self.layout, vert, frag, key)?;
        log::debug!("created pipeline {key:?}");
        self.pipelines.insert(key, pipeline);
        Ok(pipeline)
    }

    fn modules(&mut self, ctx: &Context, shader: Shader) -> Result<(vk::ShaderModule, vk::ShaderModule), GpuError> {
        if let Some(&m) = self.modules.get(&shader) {
            return Ok(m);
        }
        let (vert, frag) = shader_spirv(shader);
        let vert = shader_module(ctx, vert)?;
        let frag = match shader_module(ctx, frag) {
            Ok(m) => m,
            Err(e) => {
                // SAFETY: unused module of this device.
                unsafe { ctx.device.destroy_shader_module(vert, None) };
                return Err(e);
            }
        };
        self.modules.insert(shader, (vert, frag));
        Ok((vert, frag))
    }

    /// Destroys every pipeline, module and layout; the device must be idle.
    pub(crate) fn destroy(self, ctx: &Context) {
        let d = &ctx.device;
        // SAFETY: the caller guarantees no pending GPU use; null handles are ignored
        // by the destroy functions.
        unsafe {
            for (_, p) in self.pipelines {
                d.destroy_pipeline(p, None);
            }
            for (_, (v, f)) in self.modules {
                d.destroy_shader_module(v, None);
                d.destroy_shader_module(f, None);
            }
            d.destroy_descriptor_pool(self.pool, None);
            d.destroy_pipeline_layout(self.layout, None);
            d.destroy_descriptor_set_layout(self.set_layout, None);
        }
    }
}

fn shader_module(ctx: &Context, bytes: &[u8]) -> Result<vk::ShaderModule, GpuError> {
    let code = ash::util::read_spv(&mut std::io::Cursor::new(bytes)).expect("build.rs wrote whole SPIR-V words");
    // SAFETY: valid SPIR-V from shaderc.
    unsafe { ctx.device.create_shader_module(&vk::ShaderModuleCreateInfo::default().code(&code), None) }
        .vk("vkCreateShaderModule")
}

fn create_pipeline(
    ctx: &Context,
    layout: vk::PipelineLayout,
    vert: vk::ShaderModule,
    frag: vk::ShaderModule,
    key: PipelineKey,
) -> Result<vk::Pipeline, GpuError> {
    let spec_data = key.spec_data();
    // SAFETY: [u32; 4] viewed as its 16 bytes.
    let spec_bytes = unsafe { std::slice::from_raw_parts(spec_data.as_ptr() as *const u8, 16) };
    let spec = vk::SpecializationInfo::default().map_entries(&SPEC_ENTRIES).data(spec_bytes);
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
    let bindings = [vk::VertexInputBindingDescription {
        binding: 0,
        stride: Vertex::STRIDE,
        input_rate: vk::VertexInputRate::VERTEX,
    }];
    let all_attributes = [
        attribute(0, vk::Format::R32G32B32_SFLOAT, Vertex::POSITION_OFFSET),
        attribute(1, vk::Format::R32G32B32_SFLOAT, Vertex::NORMAL_OFFSET),
        attribute(2, vk::Format::R32G32B32A32_SFLOAT, Vertex::TANGENT_OFFSET),
        attribute(3, vk::Format::R32G32_SFLOAT, Vertex::ST_OFFSET),
    ];
    // The flat floor reads positions only.
    let attributes = if key.shader == Shader::FlatFloor { &all_attributes[..1] } else { &all_attributes[..] };
    let vertex_input = vk::PipelineVertexInputStateCreateInfo::default()
        .vertex_binding_descriptions(&bindings)
        .vertex_attribute_descriptions(attributes);
    let input_assembly =
        vk::PipelineInputAssemblyStateCreateInfo::default().topology(vk::PrimitiveTopology::TRIANGLE_LIST);
    let viewport = vk::PipelineViewportStateCreateInfo::default().viewport_count(1).scissor_count(1);
    // No culling: a plane seen from behind is still drawn, and closed meshes rely on depth.
    let raster = vk::PipelineRasterizationStateCreateInfo::default()
        .polygon_mode(vk::PolygonMode::FILL)
        .cull_mode(vk::CullModeFlags::NONE)
        .front_face(vk::FrontFace::COUNTER_CLOCKWISE)
        .line_width(1.0);
    let multisample =
        vk::PipelineMultisampleStateCreateInfo::default().rasterization_samples(vk::SampleCountFlags::TYPE_1);
    let depth = vk::PipelineDepthStencilStateCreateInfo::default()
        .depth_test_enable(true)
        .depth_write_enable(true)
        .depth_compare_op(vk::CompareOp::LESS);
    let blend_attachments =
        [vk::PipelineColorBlendAttachmentState::default().color_write_mask(vk::ColorComponentFlags::RGBA)];
    let blend = vk::PipelineColorBlendStateCreateInfo::default().attachments(&blend_attachments);
    let dynamic_states = [vk::DynamicState::VIEWPORT, vk::DynamicState::SCISSOR];
    let dynamic = vk::PipelineDynamicStateCreateInfo::default().dynamic_states(&dynamic_states);
    let color_formats = [COLOR_FORMAT];
    let mut rendering = vk::PipelineRenderingCreateInfo::default()
        .color_attachment_formats(&color_formats)
        .depth_attachment_format(DEPTH_FORMAT);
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
    // SAFETY: every referenced state struct lives across the call.
    let pipelines = unsafe { ctx.device.create_graphics_pipelines(vk::PipelineCache::null(), &[info], None) }
        .map_err(|(_, result)| GpuError::Vulkan { call: "vkCreateGraphicsPipelines", result })?;
    Ok(pipelines[0])
}

fn attribute(location: u32, format: vk::Format, offset: u32) -> vk::VertexInputAttributeDescription {
    vk::VertexInputAttributeDescription { location, binding: 0, format, offset }
}
