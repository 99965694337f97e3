//! The per-frame uniform block, mirroring `glsl/uniforms.glsl` (std140), and the
//! Vulkan clip-space conventions it bakes in.
//!
//! Matrices are computed in f64 from the scene and rounded to f32 once. Every
//! member is a vec4/mat4 or a scalar run that std140 packs without gaps, so the
//! `repr(C)` layout equals the std140 one; a test checks the offsets against the
//! SPIR-V. Periodic parameters are reduced in f64 before they are rounded to f32:
//! the ripple angle modulo 360°, the animation time modulo 1 (the patterns' phase
//! is `2π·Time`), so a large time or angle keeps its precision.

use crate::asset::normal_map::{Green, NormalEncoding};
use crate::math::camera::{Frustum, PixelCamera};
use crate::math::frame::Frame;
use crate::scene::{BumpPattern, Light, MeshSpec, Scene};
use bytemuck::{Pod, Zeroable};
use glam::{DMat3, DMat4, DVec3};

#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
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
    /// The frame of a mesh whose frame is the same at every vertex (a plane), in eye
    /// coordinates, for the `ConstantFrame` variant: B with the handedness in w, and N.
    pub frame_s: [f32; 4],
    pub frame_n: [f32; 4],
    /// A normal map's x and y are multiplied by this (glTF's `normalTexture.scale`).
    pub map_scale: f32,
    /// A normal map's t is this times its y: −1 for a green-up map (its +y runs up
    /// the image, the project's t down it), +1 for green down.
    pub map_green: f32,
    pub _pad_end: [f32; 2],
}

fn mat(m: DMat4) -> [[f32; 4]; 4] {
    m.as_mat4().to_cols_array_2d()
}

fn vec4(v: DVec3, w: f64) -> [f32; 4] {
    [v.x as f32, v.y as f32, v.z as f32, w as f32]
}

/// Eye → Vulkan clip coordinates for `frustum`: OpenGL's `glFrustum`/`glOrtho`
/// matrices with the depth range remapped to Vulkan's `[0, 1]` (near → 0, far → 1)
/// and y flipped, so that eye +y is image row 0 (Vulkan's framebuffer y points
/// down). The viewport then maps NDC `x, y ∈ [−1, 1]` to `[0, width] × [0, height]`.
/// `crate::math::camera` is the inverse: its ray for image position `(x, y)`
/// projects back to `(x, y)` through this matrix (tested below).
pub fn clip_from_eye(f: &Frustum) -> DMat4 {
    let (l, r, b, t, n, far) = (f.left, f.right, f.bottom, f.top, f.near, f.far);
    let rows = if f.orthographic {
        [
            [2.0 / (r - l), 0.0, 0.0, -(r + l) / (r - l)],
            [0.0, -2.0 / (t - b), 0.0, (t + b) / (t - b)],
            [0.0, 0.0, -1.0 / (far - n), -n / (far - n)],
            [0.0, 0.0, 0.0, 1.0],
        ]
    } else {
        [
            [2.0 * n / (r - l), 0.0, (r + l) / (r - l), 0.0],
            [0.0, -2.0 * n / (t - b), -(t + b) / (t - b), 0.0],
            [0.0, 0.0, far / (n - far), n * far / (n - far)],
            [0.0, 0.0, -1.0, 0.0],
        ]
    };
    DMat4::from_cols_array_2d(&rows).transpose()
}

impl Uniforms {
    /// Sets how the normal map's filtered texels decode (`glsl/bump.glsl`'s
    /// `mapNormal`): the scale, and the green channel's direction. Two-channel maps
    /// are a variant (specialization constant), not a uniform.
    pub fn set_normal_encoding(&mut self, encoding: &NormalEncoding) {
        self.map_scale = encoding.scale as f32;
        self.map_green = match encoding.green {
            Green::Up => -1.0,
            Green::Down => 1.0,
        };
    }

    pub fn from_scene(scene: &Scene) -> Uniforms {
        let mv = scene.model.matrix();
        let normal = DMat3::from_mat4(mv).inverse().transpose();
        let camera = PixelCamera::new(&scene.camera, scene.width, scene.height);
        let s = &scene.shading;
        let light_position = match scene.light {
            Light::Point { position } => vec4(position, 1.0),
            Light::Directional { direction } => vec4(direction, 0.0),
        };
        let mut u = Uniforms {
            mv_matrix: mat(mv),
            mvp_matrix: mat(clip_from_eye(&camera.frustum) * mv),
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
        if let Some((frame_s, frame_n)) = eye_frame(scene) {
            (u.frame_s, u.frame_n) = (frame_s, frame_n);
        }
        let time = |t: f64| t.rem_euclid(1.0) as f32;
        match scene.bump {
            BumpPattern::None => {}
            BumpPattern::RipplePlanar { amplitude, period, angle_deg, time: t } => {
                (u.amplitude, u.period, u.time) = (amplitude as f32, period as f32, time(t));
                u.angle = angle_deg.rem_euclid(360.0).to_radians() as f32;
            }
            BumpPattern::RippleRadial { amplitude, period, center, time: t } => {
                (u.amplitude, u.period, u.time) = (amplitude as f32, period as f32, time(t));
                u.center = [center[0] as f32, center[1] as f32];
            }
            BumpPattern::OrangeBook { density, size } => {
                (u.bump_density, u.bump_size) = (density as f32, size as f32);
            }
            BumpPattern::NormalMap(_) | BumpPattern::HeightMap(_) => {}
        }
        u
    }
}

/// The uniforms `FrameS` and `FrameN` of a mesh with a [`constant_frame`]: its B
/// (w: the handedness of (B, T, N)) and N in eye coordinates, as
/// vertex_frame.glsl computes them at each vertex. `None` for curved meshes.
fn eye_frame(scene: &Scene) -> Option<([f32; 4], [f32; 4])> {
    let frame = constant_frame(&scene.mesh)?;
    let mv = scene.model.matrix();
    let normal = DMat3::from_mat4(mv).inverse().transpose();
    let b = (DMat3::from_mat4(mv) * frame.tangent_s).normalize();
    let n = (normal * frame.normal).normalize();
    let handedness = if mv.determinant() < 0.0 { -1.0 } else { 1.0 };
    Some((vec4(b, handedness), vec4(n, 0.0)))
}

/// Whether `scene`'s mesh has a constant frame that is, in the f32 uniforms the
/// shaders read, exactly the identity in eye space: B = (1, 0, 0) with handedness
/// +1 and N = (0, 0, 1), so T = h·N × B = (0, 1, 0) (the `IdentityFrame` variant).
pub(crate) fn identity_eye_frame(scene: &Scene) -> bool {
    eye_frame(scene) == Some(([1.0, 0.0, 0.0, 1.0], [0.0, 0.0, 1.0, 0.0]))
}

/// The model-space frame of a mesh whose frame is the same at every vertex: the
/// plane's (s along x, t along y, normal +z). `None` for curved meshes.
pub fn constant_frame(mesh: &MeshSpec) -> Option<Frame> {
    match mesh {
        MeshSpec::Plane { .. } => Some(Frame::IDENTITY),
        MeshSpec::Sphere { .. } | MeshSpec::Torus { .. } | MeshSpec::File(_) => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::render::programs::{program, PROGRAMS};
    use crate::render::Variant;
    use crate::scene::{Camera, Convention, Projection};
    use glam::DVec4;
    use std::mem::offset_of;

    /// Where eye-space point `p` lands in the framebuffer through `clip`: `(x, y)` in
    /// pixels (y down) and the depth in `[0, 1]`.
    fn framebuffer_position(clip: DMat4, p: DVec3, width: u32, height: u32) -> (f64, f64, f64) {
        let c: DVec4 = clip * p.extend(1.0);
        let ndc = c.truncate() / c.w;
        ((ndc.x + 1.0) / 2.0 * width as f64, (ndc.y + 1.0) / 2.0 * height as f64, ndc.z)
    }

    #[test]
    fn every_camera_ray_lands_on_its_pixel_through_the_clip_matrix() {
        let cameras = [
            Camera { projection: Projection::Perspective { fov_y_deg: 40.0 }, near: 0.1, far: 20.0 },
            Camera { projection: Projection::Perspective { fov_y_deg: 100.0 }, near: 1.5, far: 9.0 },
            Camera {
                projection: Projection::Orthographic { left: -2.0, right: 1.0, bottom: 0.5, top: 3.0 },
                near: 0.0,
                far: 7.0,
            },
        ];
        for camera in cameras {
            let pc = PixelCamera::new(&camera, 160, 90);
            let clip = clip_from_eye(&pc.frustum);
            for (x, y) in [(0.5, 0.5), (80.0, 45.0), (159.5, 0.5), (3.25, 88.75)] {
                let ray = pc.ray(x, y);
                let (n, f) = (camera.near.max(1e-9), camera.far);
                for (d, depth) in [(n, 0.0), (f, 1.0)] {
                    let (px, py, pz) = framebuffer_position(clip, ray.at(d), 160, 90);
                    assert!((px - x).abs() < 1e-9 && (py - y).abs() < 1e-9, "{camera:?}: ({x},{y}) -> ({px},{py})");
                    assert!((pz - depth).abs() < 1e-9 || camera.near == 0.0, "{camera:?}: depth {pz} at d = {d}");
                }
            }
        }
    }

    #[test]
    fn periodic_parameters_are_reduced_before_rounding_to_f32() {
        let mut scene = Scene::default_scene();
        scene.bump =
            BumpPattern::RipplePlanar { amplitude: 0.01, period: 0.1, angle_deg: 720.0 + 30.0, time: 1e9 + 0.25 };
        let u = Uniforms::from_scene(&scene);
        assert!((u.angle - 30f32.to_radians()).abs() < 1e-6, "angle {}", u.angle);
        assert_eq!(u.time, 0.25);
        scene.bump = BumpPattern::RipplePlanar { amplitude: 0.01, period: 0.1, angle_deg: -90.0, time: -0.25 };
        let u = Uniforms::from_scene(&scene);
        assert!((u.angle - 270f32.to_radians()).abs() < 1e-6 && u.time == 0.75, "{} {}", u.angle, u.time);
    }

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
            offset_of!(Uniforms, frame_s),
            offset_of!(Uniforms, frame_n),
            offset_of!(Uniforms, map_scale),
            offset_of!(Uniforms, map_green),
        ]
        .map(|o| o as u32)
        .to_vec()
    }

    /// SPIR-V instructions of a module: (opcode, operands).
    fn instructions(spirv: &[u8]) -> Vec<(u32, Vec<u32>)> {
        let words = ash::util::read_spv(&mut std::io::Cursor::new(spirv)).unwrap();
        let mut out = Vec::new();
        let mut i = 5; // after the header
        while i < words.len() {
            let (count, opcode) = ((words[i] >> 16) as usize, words[i] & 0xffff);
            out.push((opcode, words[i + 1..i + count].to_vec()));
            i += count;
        }
        out
    }

    /// `OpMemberDecorate … Offset` of the one `Block`-decorated struct with offsets.
    fn block_member_offsets(spirv: &[u8]) -> Vec<(u32, u32)> {
        const OP_DECORATE: u32 = 71;
        const OP_MEMBER_DECORATE: u32 = 72;
        const DECORATION_BLOCK: u32 = 2;
        const DECORATION_OFFSET: u32 = 35;
        let instructions = instructions(spirv);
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
        for program in PROGRAMS {
            for (stage, spirv) in [("vertex", program.vertex_spirv), ("fragment", program.fragment_spirv)] {
                let offsets = block_member_offsets(spirv);
                assert!(!offsets.is_empty(), "{} {stage}: no block members found", program.name);
                for (member, offset) in offsets {
                    assert_eq!(rust.get(member as usize), Some(&offset), "{} {stage}: member {member}", program.name);
                    seen.insert(member);
                }
            }
        }
        assert_eq!(seen.len(), rust.len(), "every member of the GLSL block has a Rust twin and vice versa");
        // std140 rounds the scalars to 16 bytes (300 → 304), then two vec4s and the
        // map's two scalars, padded to 16 bytes.
        assert_eq!(std::mem::size_of::<Uniforms>(), 352);
        let _ = program(Variant::Convention(Convention::Eye));
    }
}
