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
    pub _pad: [f32; 2],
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
    use std::mem::offset_of;

    #[test]
    fn layout_matches_std140_block_in_uniforms_glsl() {
        // std140 offsets of the GLSL block, member by member.
        assert_eq!(offset_of!(Uniforms, mv_matrix), 0);
        assert_eq!(offset_of!(Uniforms, mvp_matrix), 64);
        assert_eq!(offset_of!(Uniforms, normal_matrix), 128);
        assert_eq!(offset_of!(Uniforms, light_position), 192);
        assert_eq!(offset_of!(Uniforms, surface_color), 208);
        assert_eq!(offset_of!(Uniforms, specular_color), 224);
        assert_eq!(offset_of!(Uniforms, ka), 240);
        assert_eq!(offset_of!(Uniforms, specular_factor), 256);
        assert_eq!(offset_of!(Uniforms, bump_density), 264);
        assert_eq!(offset_of!(Uniforms, amplitude), 272);
        assert_eq!(offset_of!(Uniforms, time), 284);
        assert_eq!(offset_of!(Uniforms, center), 288);
        assert_eq!(std::mem::size_of::<Uniforms>(), 304);
    }
}
