//! All mapping from this layer's plain values to Vulkan enums and formats, in one
//! place (as wgpu-hal's `vulkan/conv.rs`).

use crate::asset::sampler::{Filter, MipmapMode, Wrap};
use ash::vk;

/// Colour target: 8-bit UNORM, values written as computed (no sRGB encoding), like
/// the classic shaders this program reproduces. Alpha carries coverage: the clear
/// writes 0 and the shaders write 1.
pub(crate) const COLOR_FORMAT: vk::Format = vk::Format::R8G8B8A8_UNORM;

/// The format of one vertex attribute.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub(crate) enum VertexFormat {
    Float2,
    Float3,
    Float4,
}

pub(crate) fn vertex_format(format: VertexFormat) -> vk::Format {
    match format {
        VertexFormat::Float2 => vk::Format::R32G32_SFLOAT,
        VertexFormat::Float3 => vk::Format::R32G32B32_SFLOAT,
        VertexFormat::Float4 => vk::Format::R32G32B32A32_SFLOAT,
    }
}

/// Which screen-space winding is a front face.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub(crate) enum Winding {
    /// Counter-clockwise on the upright image.
    CounterClockwise,
    Clockwise,
}

pub(crate) fn front_face(winding: Winding) -> vk::FrontFace {
    match winding {
        Winding::CounterClockwise => vk::FrontFace::COUNTER_CLOCKWISE,
        Winding::Clockwise => vk::FrontFace::CLOCKWISE,
    }
}

/// Sampled textures: RGBA 32-bit float, so the shader samples the very texels of
/// the exact f64-made mip chain (`asset::mipmap`), rounded once to f32, with no
/// 8- or 16-bit requantization.
pub(crate) const TEXTURE_FORMAT: vk::Format = vk::Format::R32G32B32A32_SFLOAT;

pub(crate) fn filter(filter: Filter) -> vk::Filter {
    match filter {
        Filter::Nearest => vk::Filter::NEAREST,
        Filter::Linear => vk::Filter::LINEAR,
    }
}

pub(crate) fn mipmap_mode(mode: MipmapMode) -> vk::SamplerMipmapMode {
    match mode {
        MipmapMode::Nearest => vk::SamplerMipmapMode::NEAREST,
        MipmapMode::Linear => vk::SamplerMipmapMode::LINEAR,
    }
}

pub(crate) fn address_mode(wrap: Wrap) -> vk::SamplerAddressMode {
    match wrap {
        Wrap::Repeat => vk::SamplerAddressMode::REPEAT,
        Wrap::ClampToEdge => vk::SamplerAddressMode::CLAMP_TO_EDGE,
        Wrap::MirroredRepeat => vk::SamplerAddressMode::MIRRORED_REPEAT,
    }
}

/// `VK_LOD_CLAMP_NONE` for an unbounded LOD.
pub(crate) fn lod(lod: f64) -> f32 {
    if lod.is_finite() {
        lod as f32
    } else {
        vk::LOD_CLAMP_NONE
    }
}
