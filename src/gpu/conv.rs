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
pub(crate) enum Program {
    SurfaceLocal,
    Eye,
    /// Constant colour, no bump, no lighting: the benchmark floor.
    Flat,
}

impl From<Convention> for Program {
    fn from(c: Convention) -> Self {
        match c {
            Convention::SurfaceLocal => Program::SurfaceLocal,
            Convention::Eye => Program::Eye,
        }
    }
}

/// Everything that selects a pipeline: the program and its specialization constants
/// (see `glsl/uniforms.glsl`, constant_id 0..=3).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub(crate) struct PipelineKey {
    pub program: Program,
    pub bump_pattern: i32,
    pub shading_model: i32,
    pub directional_light: bool,
    pub renormalize: bool,
}

impl PipelineKey {
    pub(crate) fn for_scene(scene: &Scene, program: Program) -> PipelineKey {
        PipelineKey {
            program,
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
