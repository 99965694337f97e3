//! All mapping from this layer's plain values to Vulkan enums and formats, in one
//! place (as wgpu-hal's `vulkan/conv.rs`).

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
