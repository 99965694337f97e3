//! All mapping from scene enums and image conventions to Vulkan values, in one place.

use crate::scene::{BumpPattern, Convention, Light, Scene, ShadingModel};
use ash::vk;

/// Colour target: 8-bit UNORM, values written as computed (no sRGB encoding), like
/// the classic shaders this program reproduces.
pub(crate) const COLOR_FORMAT: vk::Format = vk::Format::R8G8B8A8_UNORM;
/// Depth target; D32_SFLOAT is mandatory for depth attachments on every device.
pub(crate) const DEPTH_FORMAT: vk::Format = vk::Format::D32_SFLOAT;

/// Which shader pair a pipeline runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Shader {
    /// The scene's convention, or another one for comparison.
    Convention(Convention),
    /// Constant colour, same mesh and transform, no frame, bump or lighting: the
    /// floor `bench` measures against.
    FlatFloor,
}

/// Everything that selects a pipeline: the program and its specialization constants
/// (see `glsl/uniforms.glsl`, constant_id 0..=3).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub(crate) struct PipelineKey {
    pub shader: Shader,
    pub bump_pattern: i32,
    pub shading_model: i32,
    pub directional_light: bool,
    pub renormalize: bool,
}

impl PipelineKey {
    /// The key for `scene` drawn with `shader`. Constants a shader does not read
    /// are zeroed, so it never compiles the same pipeline twice.
    pub(crate) fn for_scene(scene: &Scene, shader: Shader) -> PipelineKey {
        let key = PipelineKey {
            shader,
            bump_pattern: match scene.bump {
                BumpPattern::None => 0,
                BumpPattern::RipplePlanar { .. } => 1,
                BumpPattern::RippleRadial { .. } => 2,
                BumpPattern::OrangeBook { .. } => 3,
            },
            shading_model: match scene.shading.model {
                ShadingModel::Ads => 0,
                ShadingModel::OrangeBook => 1,
            },
            directional_light: matches!(scene.light, Light::Directional { .. }),
            renormalize: scene.shading.renormalize,
        };
        match shader {
            Shader::Convention(Convention::SurfaceLocal) => key,
            Shader::Convention(Convention::Eye) => PipelineKey { renormalize: false, ..key },
            Shader::FlatFloor => {
                PipelineKey { shader, bump_pattern: 0, shading_model: 0, directional_light: false, renormalize: false }
            }
        }
    }

    /// The specialization data, laid out as `SPEC_ENTRIES` says.
    pub(crate) fn spec_data(&self) -> [u32; 4] {
        [self.bump_pattern as u32, self.shading_model as u32, self.directional_light as u32, self.renormalize as u32]
    }
}

/// constant_id i at byte offset 4·i; bools are 32-bit (VkBool32).
pub(crate) const SPEC_ENTRIES: [vk::SpecializationMapEntry; 4] = [
    vk::SpecializationMapEntry { constant_id: 0, offset: 0, size: 4 },
    vk::SpecializationMapEntry { constant_id: 1, offset: 4, size: 4 },
    vk::SpecializationMapEntry { constant_id: 2, offset: 8, size: 4 },
    vk::SpecializationMapEntry { constant_id: 3, offset: 12, size: 4 },
];
