//! The shader programs `build.rs` compiled from `glsl/`, and how a scene and a
//! variant select one with its specialization constants (see `interface.rs`).

use super::interface::*;
use super::{AblationStep, Variant};
use crate::asset::cache::SceneAssets;
use crate::asset::normal_map::Channels;
use crate::gpu::{PipelineKey, Program, VertexAttribute, VertexFormat, MAX_SPECIALIZATION};
use crate::math::mesh::Vertex;
use crate::scene::{BumpPattern, Convention, Light, MeshSpec, Scene, ShadingModel};

macro_rules! spirv {
    ($file:literal) => {
        include_bytes!(concat!(env!("OUT_DIR"), "/", $file, ".spv"))
    };
}

/// Where the vertex shaders read each field of [`Vertex`].
const VERTEX_ATTRIBUTES: [VertexAttribute; 4] = [
    VertexAttribute { location: 0, format: VertexFormat::Float3, offset: Vertex::POSITION_OFFSET },
    VertexAttribute { location: 1, format: VertexFormat::Float3, offset: Vertex::NORMAL_OFFSET },
    VertexAttribute { location: 2, format: VertexFormat::Float4, offset: Vertex::TANGENT_OFFSET },
    VertexAttribute { location: 3, format: VertexFormat::Float2, offset: Vertex::ST_OFFSET },
];

pub(crate) static SURFACE_LOCAL: Program = Program {
    name: "surface-local",
    vertex_spirv: spirv!("surface_local.vert"),
    fragment_spirv: spirv!("surface_local.frag"),
    stride: Vertex::STRIDE,
    attributes: &VERTEX_ATTRIBUTES,
};

pub(crate) static EYE: Program = Program {
    name: "eye",
    vertex_spirv: spirv!("eye.vert"),
    fragment_spirv: spirv!("eye.frag"),
    stride: Vertex::STRIDE,
    attributes: &VERTEX_ATTRIBUTES,
};

/// The error attribution's steps 2 and 3: surface-local lighting with L and E
/// built per fragment (`glsl/surface_local_fragment.*`).
pub(crate) static SURFACE_LOCAL_PER_FRAGMENT: Program = Program {
    name: "surface-local per fragment",
    vertex_spirv: spirv!("surface_local_fragment.vert"),
    fragment_spirv: spirv!("surface_local_fragment.frag"),
    stride: Vertex::STRIDE,
    attributes: &VERTEX_ATTRIBUTES,
};

/// The flat floor reads positions only.
pub(crate) static FLAT: Program = Program {
    name: "flat",
    vertex_spirv: spirv!("flat.vert"),
    fragment_spirv: spirv!("flat.frag"),
    stride: Vertex::STRIDE,
    attributes: &[VERTEX_ATTRIBUTES[0]],
};

/// Every program, for tests that inspect the SPIR-V.
#[cfg(test)]
pub(crate) const PROGRAMS: [&Program; 4] = [&SURFACE_LOCAL, &EYE, &FLAT, &SURFACE_LOCAL_PER_FRAGMENT];

pub(crate) fn program(variant: Variant) -> &'static Program {
    match variant {
        Variant::Convention(Convention::SurfaceLocal) => &SURFACE_LOCAL,
        Variant::Convention(Convention::Eye) => &EYE,
        Variant::FlatFloor => &FLAT,
        Variant::Ablation(AblationStep::Renormalized) => &SURFACE_LOCAL,
        Variant::Ablation(AblationStep::PerFragmentVectors | AblationStep::ExactFrame) => &SURFACE_LOCAL_PER_FRAGMENT,
    }
}

/// The `SurfaceKind` code of a mesh's analytic surface; `None` for a mesh file.
pub(crate) fn surface_kind(mesh: &MeshSpec) -> Option<u32> {
    match mesh {
        MeshSpec::Plane { .. } => Some(SURFACE_PLANE),
        MeshSpec::Sphere { .. } => Some(SURFACE_SPHERE),
        MeshSpec::Torus { .. } => Some(SURFACE_TORUS),
        MeshSpec::File(_) => None,
    }
}

/// `exponent` as the `IntegerExponent` specialization constant takes it: itself
/// when it is a whole number from 1 to [`MAX_INTEGER_EXPONENT`], else 0 (`pow`).
/// It is in the pipeline key, so each distinct exponent a run draws compiles a
/// pipeline of its own (lazily, on first use), and the squaring loop unrolls on it.
pub(crate) fn integer_exponent(exponent: f64) -> u32 {
    if exponent.fract() == 0.0 && (1.0..=MAX_INTEGER_EXPONENT as f64).contains(&exponent) {
        exponent as u32
    } else {
        0
    }
}

/// The [`integer_exponent`] of the specular exponent of `scene`'s shading model.
pub(crate) fn integer_power(scene: &Scene) -> u32 {
    integer_exponent(match scene.shading.model {
        ShadingModel::Ads => scene.shading.shininess,
        ShadingModel::OrangeBook => scene.shading.specular_exponent,
    })
}

/// A single plane never occludes itself: it is drawn without a depth attachment.
/// Closed meshes, and mesh files (which may be anything), need the depth test.
pub(crate) fn needs_depth(mesh: &MeshSpec) -> bool {
    !matches!(mesh, MeshSpec::Plane { .. })
}

/// The pipeline for `scene` (with its loaded `assets`) drawn as `variant`.
/// Constants a program does not read stay zero, so it never compiles the same
/// pipeline twice.
pub(crate) fn pipeline_key(scene: &Scene, assets: &SceneAssets, variant: Variant) -> PipelineKey {
    let mut spec = [0u32; MAX_SPECIALIZATION];
    let mut set = |id: u32, value: u32| spec[id as usize] = value;
    if variant != Variant::FlatFloor {
        set(
            SPEC_BUMP_PATTERN,
            match scene.bump {
                BumpPattern::None => BUMP_NONE,
                BumpPattern::RipplePlanar { .. } => BUMP_RIPPLE_PLANAR,
                BumpPattern::RippleRadial { .. } => BUMP_RIPPLE_RADIAL,
                BumpPattern::OrangeBook { .. } => BUMP_ORANGE_BOOK,
                BumpPattern::NormalMap(_) | BumpPattern::HeightMap(_) => BUMP_NORMAL_MAP,
            },
        );
        if let Some(map) = &assets.normal_map {
            set(SPEC_MAP_TWO_CHANNEL, (map.encoding.channels == Channels::Xy) as u32);
        }
        set(SPEC_COLOR_IMAGE, assets.base_color.is_some() as u32);
        set(
            SPEC_SHADING_MODEL,
            match scene.shading.model {
                ShadingModel::Ads => SHADING_ADS,
                ShadingModel::OrangeBook => SHADING_ORANGE_BOOK,
            },
        );
        set(SPEC_DIRECTIONAL_LIGHT, matches!(scene.light, Light::Directional { .. }) as u32);
        set(SPEC_INTEGER_EXPONENT, integer_power(scene));
    }
    if variant == Variant::SURFACE_LOCAL {
        set(SPEC_RENORMALIZE, scene.shading.renormalize as u32);
    }
    if variant == Variant::Ablation(AblationStep::Renormalized) {
        set(SPEC_RENORMALIZE, 1);
    }
    if variant == Variant::Ablation(AblationStep::ExactFrame) {
        set(SPEC_EXACT_FRAME, 1);
        set(SPEC_SURFACE_KIND, surface_kind(&scene.mesh).unwrap_or(SURFACE_PLANE));
    }
    if variant == Variant::EYE {
        // A frame that is the same at every vertex is a uniform, not three varyings
        // normalized per fragment (the surface-local convention uses it per vertex only).
        set(SPEC_CONSTANT_FRAME, super::uniforms::constant_frame(&scene.mesh).is_some() as u32);
        // And when that frame is the identity, there is nothing to convert.
        set(SPEC_IDENTITY_FRAME, super::uniforms::identity_eye_frame(scene) as u32);
    }
    PipelineKey { program: program(variant), specialization: spec, depth_test: needs_depth(&scene.mesh) }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The `SpecId` decorations of a module (shaderc's optimizer strips `OpName`s,
    /// so the ids are all that is left to compare).
    fn spec_ids(spirv: &[u8]) -> std::collections::BTreeSet<u32> {
        const OP_DECORATE: u32 = 71;
        const DECORATION_SPEC_ID: u32 = 1;
        let words = ash::util::read_spv(&mut std::io::Cursor::new(spirv)).unwrap();
        let mut ids = std::collections::BTreeSet::new();
        let mut i = 5;
        while i < words.len() {
            let (count, opcode) = ((words[i] >> 16) as usize, words[i] & 0xffff);
            if opcode == OP_DECORATE && words[i + 2] == DECORATION_SPEC_ID {
                ids.insert(words[i + 3]);
            }
            i += count;
        }
        ids
    }

    #[test]
    fn the_shaders_use_only_the_specialization_ids_of_interface_rs() {
        // build.rs generates the declarations from interface.rs; a `constant_id`
        // written by hand in a shader with another id would show here.
        let declared: std::collections::BTreeSet<u32> = SPECIALIZATION.iter().map(|&(id, ..)| id).collect();
        for program in PROGRAMS {
            for spirv in [program.vertex_spirv, program.fragment_spirv] {
                let used = spec_ids(spirv);
                assert!(used.is_subset(&declared), "{}: {used:?} vs {declared:?}", program.name);
            }
        }
        let used = spec_ids(SURFACE_LOCAL.fragment_spirv);
        for id in [SPEC_BUMP_PATTERN, SPEC_SHADING_MODEL, SPEC_RENORMALIZE] {
            assert!(used.contains(&id), "surface-local fragment shader reads constant {id}: {used:?}");
        }
        assert!(!spec_ids(EYE.fragment_spirv).contains(&SPEC_RENORMALIZE), "eye does not renormalize");
        assert!(spec_ids(EYE.fragment_spirv).contains(&SPEC_CONSTANT_FRAME));
        let used = spec_ids(SURFACE_LOCAL_PER_FRAGMENT.fragment_spirv);
        for id in [SPEC_BUMP_PATTERN, SPEC_SHADING_MODEL, SPEC_DIRECTIONAL_LIGHT, SPEC_EXACT_FRAME, SPEC_SURFACE_KIND] {
            assert!(used.contains(&id), "the per-fragment surface-local shader reads constant {id}: {used:?}");
        }
        assert!(!used.contains(&SPEC_RENORMALIZE), "it always normalizes L and E");
        for program in [&SURFACE_LOCAL, &EYE, &SURFACE_LOCAL_PER_FRAGMENT] {
            let used = spec_ids(program.fragment_spirv);
            for id in [SPEC_MAP_TWO_CHANNEL, SPEC_COLOR_IMAGE] {
                assert!(used.contains(&id), "{} reads the map's constant {id}: {used:?}", program.name);
            }
        }
    }

    #[test]
    fn ablation_steps_switch_one_constant_each_on_top_of_surface_local() {
        let mut scene = Scene::default_scene();
        scene.mesh = MeshSpec::Torus { major_radius: 1.0, minor_radius: 0.3, segments: [8, 4] };
        let base = pipeline_key(&scene, &SceneAssets::default(), Variant::SURFACE_LOCAL);
        let key = |step| pipeline_key(&scene, &SceneAssets::default(), Variant::Ablation(step));
        let renorm = key(AblationStep::Renormalized);
        assert!(std::ptr::eq(renorm.program, &SURFACE_LOCAL));
        let mut expected = base.specialization;
        expected[SPEC_RENORMALIZE as usize] = 1;
        assert_eq!(renorm.specialization, expected);
        let per_fragment = key(AblationStep::PerFragmentVectors);
        assert!(std::ptr::eq(per_fragment.program, &SURFACE_LOCAL_PER_FRAGMENT));
        assert_eq!(per_fragment.specialization, base.specialization);
        let exact = key(AblationStep::ExactFrame);
        let mut expected = base.specialization;
        expected[SPEC_EXACT_FRAME as usize] = 1;
        expected[SPEC_SURFACE_KIND as usize] = SURFACE_TORUS;
        assert_eq!(exact.specialization, expected);
        assert!(exact.depth_test, "a torus needs the depth test in every step");
    }

    #[test]
    fn a_whole_number_exponent_of_the_model_in_use_is_the_constant_and_any_other_is_pow() {
        assert_eq!([integer_exponent(30.0), integer_exponent(1.0), integer_exponent(127.0)], [30, 1, 127]);
        for e in [30.5, 0.5, 0.0, -2.0, 128.0, f64::NAN, f64::INFINITY] {
            assert_eq!(integer_exponent(e), 0, "{e}");
        }
        let mut scene = Scene::default_scene();
        let key = |scene: &Scene, v| pipeline_key(scene, &SceneAssets::default(), v).specialization;
        scene.shading.shininess = 30.0;
        scene.shading.specular_exponent = 6.0;
        for v in [Variant::SURFACE_LOCAL, Variant::EYE, Variant::Ablation(AblationStep::ExactFrame)] {
            assert_eq!(key(&scene, v)[SPEC_INTEGER_EXPONENT as usize], 30, "{v}: ads uses the shininess");
        }
        assert_eq!(key(&scene, Variant::FlatFloor)[SPEC_INTEGER_EXPONENT as usize], 0, "the floor has no highlight");
        scene.shading.model = ShadingModel::OrangeBook;
        assert_eq!(key(&scene, Variant::EYE)[SPEC_INTEGER_EXPONENT as usize], 6, "the orange book's exponent");
        let six = pipeline_key(&scene, &SceneAssets::default(), Variant::EYE);
        scene.shading.specular_exponent = 7.0;
        assert_ne!(pipeline_key(&scene, &SceneAssets::default(), Variant::EYE), six, "one pipeline per exponent");
        scene.shading.specular_exponent = 6.5;
        assert_eq!(key(&scene, Variant::EYE)[SPEC_INTEGER_EXPONENT as usize], 0);
        for program in [&SURFACE_LOCAL, &EYE, &SURFACE_LOCAL_PER_FRAGMENT] {
            assert!(spec_ids(program.fragment_spirv).contains(&SPEC_INTEGER_EXPONENT), "{}", program.name);
        }
    }

    #[test]
    fn epsilons_shared_with_glsl_equal_the_f64_formulas_ones() {
        assert_eq!(RADIAL_CENTER_EPSILON, crate::math::bump::RADIAL_CENTER_EPSILON);
        assert_eq!(LIGHT_AT_SURFACE_EPSILON, crate::math::shading::LIGHT_AT_SURFACE_EPSILON);
    }

    #[test]
    fn keys_zero_what_a_program_does_not_read_and_planes_skip_depth() {
        let mut scene = Scene::default_scene();
        scene.shading.renormalize = true;
        let eye = pipeline_key(&scene, &SceneAssets::default(), Variant::EYE);
        assert_eq!(eye.specialization[SPEC_RENORMALIZE as usize], 0);
        assert_eq!(
            pipeline_key(&scene, &SceneAssets::default(), Variant::SURFACE_LOCAL).specialization
                [SPEC_RENORMALIZE as usize],
            1
        );
        assert_eq!(
            pipeline_key(&scene, &SceneAssets::default(), Variant::FlatFloor).specialization,
            [0; MAX_SPECIALIZATION]
        );
        assert!(!eye.depth_test, "the default scene is a plane");
        assert_eq!(eye.specialization[SPEC_CONSTANT_FRAME as usize], 1, "a plane's frame is constant");
        scene.mesh = MeshSpec::Sphere { radius: 1.0, segments: [8, 4] };
        let eye = pipeline_key(&scene, &SceneAssets::default(), Variant::EYE);
        assert!(eye.depth_test);
        assert_eq!(eye.specialization[SPEC_CONSTANT_FRAME as usize], 0);
        assert_eq!(eye.specialization[SPEC_IDENTITY_FRAME as usize], 0);
    }

    #[test]
    fn only_a_plane_without_rotation_or_mirroring_has_the_identity_frame() {
        let identity = |rotate_deg: [f64; 3], scale: [f64; 3], variant| {
            let mut scene = Scene::default_scene();
            scene.mesh = MeshSpec::Plane { min: [-1.0; 2], max: [1.0; 2], subdivisions: 1 };
            scene.model.translate = glam::DVec3::new(0.3, -0.2, -3.0);
            scene.model.rotate_deg = rotate_deg.into();
            scene.model.scale = scale.into();
            pipeline_key(&scene, &SceneAssets::default(), variant).specialization[SPEC_IDENTITY_FRAME as usize]
        };
        assert_eq!(identity([0.0; 3], [1.0; 3], Variant::EYE), 1, "scenes/fullframe.toml's kind of plane");
        assert_eq!(identity([0.0; 3], [2.0, 0.5, 1.0], Variant::EYE), 1, "a positive scale keeps the axes");
        assert_eq!(identity([0.0; 3], [1.0; 3], Variant::SURFACE_LOCAL), 0, "surface-local has no eye frame");
        assert_eq!(identity([0.0, 0.0, 90.0], [1.0; 3], Variant::EYE), 0, "B = (cos 90°, 1, 0) in f32");
        assert_eq!(identity([1e-3, 0.0, 0.0], [1.0; 3], Variant::EYE), 0, "N tilted by 1e-3 degrees");
        assert_eq!(identity([0.0; 3], [-1.0, 1.0, 1.0], Variant::EYE), 0, "mirrored: B = -x, handedness -1");
    }
}
