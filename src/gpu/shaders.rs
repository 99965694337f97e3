//! The SPIR-V that build.rs compiled from `glsl/`.

use super::conv::Shader;
use crate::scene::Convention;

macro_rules! spirv {
    ($file:literal) => {
        include_bytes!(concat!(env!("OUT_DIR"), "/", $file, ".spv"))
    };
}

/// (vertex, fragment) SPIR-V of a program, as bytes (`ash::util::read_spv` aligns them).
pub(crate) fn shader_spirv(shader: Shader) -> (&'static [u8], &'static [u8]) {
    match shader {
        Shader::Convention(Convention::SurfaceLocal) => (spirv!("surface_local.vert"), spirv!("surface_local.frag")),
        Shader::Convention(Convention::Eye) => (spirv!("eye.vert"), spirv!("eye.frag")),
        Shader::FlatFloor => (spirv!("flat.vert"), spirv!("flat.frag")),
    }
}
