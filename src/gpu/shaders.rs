//! The SPIR-V that build.rs compiled from `glsl/`.

use super::conv::Program;

macro_rules! spirv {
    ($file:literal) => {
        include_bytes!(concat!(env!("OUT_DIR"), "/", $file, ".spv"))
    };
}

/// (vertex, fragment) SPIR-V of a program, as bytes (`ash::util::read_spv` aligns them).
pub(crate) fn program_spirv(program: Program) -> (&'static [u8], &'static [u8]) {
    match program {
        Program::SurfaceLocal => (spirv!("surface_local.vert"), spirv!("surface_local.frag")),
        Program::Eye => (spirv!("eye.vert"), spirv!("eye.frag")),
        Program::Flat => (spirv!("flat.vert"), spirv!("flat.frag")),
    }
}
