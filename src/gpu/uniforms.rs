//! The per-frame uniform block, mirroring `glsl/uniforms.glsl` (std140).
//!
//! Matrices are computed in f64 from the scene and rounded to f32 once. Every
//! member is a vec4/mat4 or a scalar run that std140 packs without gaps, so the
//! `repr(C)` layout equals the std140 one; a test checks the offsets.

use crate::scene::{BumpPattern, Light, Scene};
use glam::{DMat3, DMat4, DVec3};

#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Uniforms {
    pub mv_matrix: [[f32; 4]; 4],
    pub mvp_matrix: [[f32; 4]; 4],
    pub normal_matrix: [[f32; 4]; 4],
    pub light_position: [f32; 4],
    pub surface_color: [f32; 4],
    pub specular_color: [f32; 4],
    pub ka: f32,
    pub kd: f32,
    pub ks: f32,
    pub shininess: f32,
    pub specular_factor: f32,
    pub specular_exponent: f32,
    pub bump_density: f32,
    pub bump_size: f32,
    pub amplitude: f32,
    pub period: f32,
    pub angle: f32,
    pub time: f32,
    pub center: [f32; 2],
    /// sign(det(mv_matrix)): −1 when the model transform mirrors, which flips the
    /// orientation of cross(N, B) in the shaders.
    pub model_view_handedness: f32,
    pub _pad: f32,
}

fn mat(m: DMat4) -> [[f32; 4]; 4] {
    m.as_mat4().to_cols_array_2d()
}

fn vec4(v: DVec3, w: f64) -> [f32; 4] {
    [v.x as f32, v.y as f32, v.z as f32, w as f32]
}

impl Uniforms {
    pub fn from_scene(scene: &Scene) -> Uniforms {
        let mv = scene.model_matrix();
        let normal = DMat3::from_mat4(mv).inverse().transpose();
        let s = &scene.shading;
        let light_position = match scene.light {
            Light::Point { position } => vec4(position, 1.0),
            Light::Directional { direction } => vec4(direction, 0.0),
        };
        let mut u = Uniforms {
            mv_matrix: mat(mv),
            mvp_matrix: mat(scene.projection_matrix() * mv),
            normal_matrix: mat(DMat4::from_mat3(normal)),
            light_position,
            surface_color: vec4(s.color, 1.0),
            specular_color: vec4(s.specular_color, 1.0),
            ka: s.ka as f32,
            kd: s.kd as f32,
            ks: s.ks as f32,
            shininess: s.shininess as f32,
            specular_factor: s.specular_factor as f32,
            specular_exponent: s.specular_exponent as f32,
            model_view_handedness: if mv.determinant() < 0.0 { -1.0 } else { 1.0 },
            ..Default::default()
        };
        match scene.bump {
            BumpPattern::None => {}
            BumpPattern::RipplePlanar { amplitude, period, angle_deg, time } => {
                (u.amplitude, u.period, u.angle, u.time) =
                    (amplitude as f32, period as f32, angle_deg.to_radians() as f32, time as f32);
            }
            BumpPattern::RippleRadial { amplitude, period, center, time } => {
                (u.amplitude, u.period, u.time) = (amplitude as f32, period as f32, time as f32);
                u.center = [center[0] as f32, center[1] as f32];
            }
            BumpPattern::OrangeBook { density, size } => {
                (u.bump_density, u.bump_size) = (density as f32, size as f32);
            }
        }
        u
    }

    pub fn as_bytes(&self) -> &[u8] {
        // SAFETY: repr(C) struct of f32 only, no padding bytes (size is a multiple of
        // 4 and every field is 4-aligned); any byte view of it is initialized.
        unsafe { std::slice::from_raw_parts(self as *const Self as *const u8, std::mem::size_of::<Self>()) }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::gpu::conv::Shader;
    use crate::gpu::shaders::shader_spirv;
    use crate::scene::Convention;
    use std::mem::offset_of;

    /// The Rust offsets of the block's members, in GLSL declaration order.
    fn rust_offsets() -> Vec<u32> {
        [
            offset_of!(Uniforms, mv_matrix),
            offset_of!(Uniforms, mvp_matrix),
            offset_of!(Uniforms, normal_matrix),
            offset_of!(Uniforms, light_position),
            offset_of!(Uniforms, surface_color),
            offset_of!(Uniforms, specular_color),
            offset_of!(Uniforms, ka),
            offset_of!(Uniforms, kd),
            offset_of!(Uniforms, ks),
            offset_of!(Uniforms, shininess),
            offset_of!(Uniforms, specular_factor),
            offset_of!(Uniforms, specular_exponent),
            offset_of!(Uniforms, bump_density),
            offset_of!(Uniforms, bump_size),
            offset_of!(Uniforms, amplitude),
            offset_of!(Uniforms, period),
            offset_of!(Uniforms, angle),
            offset_of!(Uniforms, time),
            offset_of!(Uniforms, center),
            offset_of!(Uniforms, model_view_handedness),
        ]
        .map(|o| o as u32)
        .to_vec()
    }

    /// `OpMemberDecorate … Offset` of the one `Block`-decorated struct in a module.
    fn block_member_offsets(spirv: &[u8]) -> Vec<(u32, u32)> {
        const OP_DECORATE: u32 = 71;
        const OP_MEMBER_DECORATE: u32 = 72;
        const DECORATION_BLOCK: u32 = 2;
        const DECORATION_OFFSET: u32 = 35;
        let words = ash::util::read_spv(&mut std::io::Cursor::new(spirv)).unwrap();
        let mut instructions = Vec::new();
        let mut i = 5; // after the header
        while i < words.len() {
            let (count, opcode) = ((words[i] >> 16) as usize, words[i] & 0xffff);
            instructions.push((opcode, &words[i + 1..i + count]));
            i += count;
        }
        let blocks: Vec<u32> = instructions
            .iter()
            .filter(|(op, args)| *op == OP_DECORATE && args[1] == DECORATION_BLOCK)
            .map(|(_, args)| args[0])
            .collect();
        // gl_PerVertex is a Block too, but its members are BuiltIns, not Offsets.
        let with_offsets: Vec<Vec<(u32, u32)>> = blocks
            .iter()
            .map(|&block| {
                let mut offsets: Vec<(u32, u32)> = instructions
                    .iter()
                    .filter(|(op, args)| *op == OP_MEMBER_DECORATE && args[0] == block && args[2] == DECORATION_OFFSET)
                    .map(|(_, args)| (args[1], args[3]))
                    .collect();
                offsets.sort();
                offsets
            })
            .filter(|offsets| !offsets.is_empty())
            .collect();
        assert_eq!(with_offsets.len(), 1, "one uniform block per shader");
        with_offsets.into_iter().next().unwrap()
    }

    #[test]
    fn layout_matches_the_std140_offsets_shaderc_gave_the_uniform_block() {
        let rust = rust_offsets();
        let mut seen = std::collections::BTreeSet::new();
        let shaders =
            [Shader::Convention(Convention::SurfaceLocal), Shader::Convention(Convention::Eye), Shader::FlatFloor];
        for shader in shaders {
            let (vert, frag) = shader_spirv(shader);
            for (stage, spirv) in [("vertex", vert), ("fragment", frag)] {
                let offsets = block_member_offsets(spirv);
                assert!(!offsets.is_empty(), "{shader:?} {stage}: no block members found");
                for (member, offset) in offsets {
                    assert_eq!(rust.get(member as usize), Some(&offset), "{shader:?} {stage}: member {member}");
                    seen.insert(member);
                }
            }
        }
        assert_eq!(seen.len(), rust.len(), "every member of the GLSL block has a Rust twin and vice versa");
        // std140 rounds the block to 16 bytes: 300 → 304.
        assert_eq!(std::mem::size_of::<Uniforms>(), 304);
    }
}
