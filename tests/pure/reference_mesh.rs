//! The exact reference of a mesh asset (`reference::render_mesh`): hand-computed
//! pixels on a one-triangle mesh (interpolated, unnormalized MikkTSpace frame, map
//! addressing and decoding), the mip level from the exact derivatives, the side
//! from the winding, and the mesh files of the built-in surfaces against the
//! analytic reference.

use crate::common;
use bumpmap::asset::bvh::Bvh;
use bumpmap::asset::cache::{NormalTexture, SampledTexture, SceneAssets};
use bumpmap::asset::mipmap::MipChain;
use bumpmap::asset::normal_map::NormalEncoding;
use bumpmap::asset::sampler::{Filter, Wrap};
use bumpmap::asset::texture::Texture;
use bumpmap::asset::write::{gltf_files, write_files, GltfAsset, IndexType, Layout};
use bumpmap::asset::{load_mesh, MeshOptions};
use bumpmap::asset::{LoadedMesh, Primitive, Provenance};
use bumpmap::math::mesh::{Mesh, Vertex};
use bumpmap::math::shading;
use bumpmap::metrics::{self, LevelImage};
use bumpmap::reference::{self, MeshTracer, Reference, ReferenceError, ReferenceOptions};
use bumpmap::scene::Sampling;
use bumpmap::scene::Scene;
use glam::DVec3;
use std::sync::Arc;

fn scene(text: &str, overrides: &[&str]) -> Scene {
    let overrides: Vec<String> = overrides.iter().map(|s| s.to_string()).collect();
    Scene::parse(text, "test scene", &overrides).unwrap_or_else(|e| panic!("{e}"))
}

/// `mesh` as a loaded mesh file, one primitive with texture coordinates.
fn loaded(mesh: Mesh) -> Arc<LoadedMesh> {
    let primitive = Primitive {
        name: "test mesh".into(),
        triangles: 0..mesh.indices.len() / 3,
        has_st: true,
        normals: Provenance::File,
        tangents: Provenance::File,
        material: None,
    };
    Arc::new(LoadedMesh { mesh, primitives: vec![primitive] })
}

/// A normal map of `chain`, green up, sampled as `sampling` says.
fn normal_map(chain: MipChain, sampling: Sampling) -> NormalTexture {
    NormalTexture {
        texture: Arc::new(SampledTexture { origin: "test map".into(), chain, sampling }),
        encoding: NormalEncoding::default(),
    }
}

/// The reference of `s` drawn with `mesh` (a mesh file's, whatever `s.mesh` says).
fn render_mesh(s: &Scene, mesh: &Mesh, map: Option<NormalTexture>) -> Reference {
    let mut s = s.clone();
    // Any mesh file: only the mesh given here is traced.
    let text = bumpmap::scene::DEFAULT_SCENE_TOML.replace(
        "shape = \"plane\"\nmin = [-1.0, -1.0]\nmax = [1.0, 1.0]\nsubdivisions = 8",
        "shape = \"obj\"\npath = \"assets/plane/plane.obj\"",
    );
    s.mesh = Scene::parse(&text, "Cargo.toml", &[]).unwrap_or_else(|e| panic!("{e}")).mesh;
    let assets = SceneAssets { mesh: Some(loaded(mesh.clone())), normal_map: map, base_color: None };
    reference::render_with(&s, &assets, &ReferenceOptions::default()).unwrap_or_else(|e| panic!("{e}"))
}

fn vertex(position: [f32; 3], normal: [f32; 3], st: [f32; 2]) -> Vertex {
    Vertex { position, normal, tangent: [1.0, 0.0, 0.0, 1.0], st }
}

/// A 4×4 orthographic view of [−1, 1]² at eye z = −2; a directional light from
/// (0, −0.6, 0.8); ads with a highlight.
const TINY_VIEW: &str = r#"
width = 4
height = 4
background = [0.0, 0.0, 1.0]
[camera]
projection = "orthographic"
left = -1.0
right = 1.0
bottom = -1.0
top = 1.0
near = 0.1
far = 10.0
[model]
translate = [0.0, 0.0, -2.0]
[mesh]
shape = "plane"
[light]
kind = "directional"
position = [0.0, -0.6, 0.8]
[bump]
pattern = "none"
[shading]
model = "ads"
color = [1.0, 0.5, 0.25]
ka = 0.1
kd = 0.6
ks = 0.3
shininess = 8.0
"#;

/// One triangle (−1,−1), (1,−1), (−1,1) in z = 0, counter-clockwise from +z, with
/// `(s, t) = ((x + 1)/2, (y + 1)/2)`, tangent +x, and the normal of the second
/// corner tilted 45° toward +x.
fn tilted_triangle() -> Mesh {
    let h = std::f32::consts::FRAC_1_SQRT_2;
    Mesh {
        vertices: vec![
            vertex([-1.0, -1.0, 0.0], [0.0, 0.0, 1.0], [0.0, 0.0]),
            vertex([1.0, -1.0, 0.0], [h, 0.0, h], [1.0, 0.0]),
            vertex([-1.0, 1.0, 0.0], [0.0, 0.0, 1.0], [0.0, 1.0]),
        ],
        indices: vec![0, 1, 2],
    }
}

/// A 2×2 normal map (green up), nearest, one level: texel (0, 0) is (0.625, 0.5,
/// 0.875) = (x, y, z) (0.25, 0, 0.75), texel (1, 0) is (0.5, 0.75, 0.875) = (0, 0.5,
/// 0.75), which in (s, t, h) is (0, −0.5, 0.75).
fn two_by_two_map() -> NormalTexture {
    let texels = [[0.625, 0.5, 0.875, 1.0], [0.5, 0.75, 0.875, 1.0], [0.5, 0.5, 1.0, 1.0], [0.5, 0.5, 1.0, 1.0]];
    let base = Texture::from_fn(2, 2, |x, y| texels[(2 * y + x) as usize]);
    normal_map(MipChain::single(base), Sampling { filter: Filter::Nearest, wrap: Wrap::Repeat, mipmaps: false })
}

/// The colour in levels for the eye-space normal `n` (any length) at eye point `p`
/// of `TINY_VIEW`, lit by the scene's formulas.
fn lit(s: &Scene, n: DVec3, p: DVec3) -> [f64; 3] {
    let l = DVec3::new(0.0, -0.6, 0.8);
    (255.0 * shading::shade(&s.shading, n.normalize(), l, shading::view_vector(p))).to_array()
}

fn assert_levels(r: &Reference, col: u32, row: u32, expected: [f64; 3], tol: f64, what: &str) {
    let got = r.level(col, row);
    for c in 0..3 {
        assert!(
            (got[c] - expected[c]).abs() <= tol,
            "{what}: pixel ({col},{row}) channel {c} is {:.9} levels, the hand value {:.9}",
            got[c],
            expected[c]
        );
    }
}

#[test]
fn a_one_triangle_mesh_with_a_map_gives_the_hand_computed_colours() {
    let s = scene(TINY_VIEW, &[]);
    let r = render_mesh(&s, &tilted_triangle(), Some(two_by_two_map()));
    let h = std::f64::consts::FRAC_1_SQRT_2;

    // Pixel (0, 3): centre (−0.75, −0.75), weights (0.75, 0.125, 0.125), (s, t) =
    // (0.125, 0.125): texel (0, 0). N = 0.75·z + 0.125·(h, 0, h) + 0.125·z, not
    // normalized; B = x; T = N × B = (0, N.z, 0); the map's (0.25, 0, 0.75) gives
    // 0.25·B + 0.75·N.
    let n = DVec3::new(0.125 * h, 0.0, 0.875 + 0.125 * h);
    let expected = lit(&s, 0.25 * DVec3::X + 0.75 * n, DVec3::new(-0.75, -0.75, -2.0));
    assert_levels(&r, 0, 3, expected, 1e-9, "texel (0, 0)");

    // Pixel (2, 3): centre (0.25, −0.75), weights (0.25, 0.625, 0.125), (s, t) =
    // (0.625, 0.125): texel (1, 0), (s, t, h) = (0, −0.5, 0.75): −0.5·T + 0.75·N.
    let n = DVec3::new(0.625 * h, 0.0, 0.375 + 0.625 * h);
    let t = DVec3::new(0.0, n.z, 0.0);
    let expected = lit(&s, -0.5 * t + 0.75 * n, DVec3::new(0.25, -0.75, -2.0));
    assert_levels(&r, 2, 3, expected, 1e-9, "texel (1, 0)");
    // Had the frame been normalized first, pixel (2, 3) would be this far off: the
    // unnormalized rule is what is being checked.
    let normalized = lit(&s, -0.5 * DVec3::Y + 0.75 * n.normalize(), DVec3::new(0.25, -0.75, -2.0));
    assert!((normalized[0] - expected[0]).abs() > 1.0, "{normalized:?} vs {expected:?}");

    // Pixel (3, 0): centre (0.75, 0.75), past the hypotenuse: the background, uncovered.
    assert_eq!(r.level(3, 0), [0.0, 0.0, 255.0]);
    assert!(!r.is_covered(3, 0) && r.is_covered(0, 3));
    assert_eq!(r.covered_count, 10, "the pixel centres with x + y ≤ 0 (the hypotenuse included)");
}

#[test]
fn the_winding_decides_the_side_not_the_normals() {
    // The triangle wound clockwise from +z, normals still +z: the GPU draws it as a
    // back face, so the frame is flipped and the light from +z is behind it:
    // ambient only, ka·C.
    let s = scene(TINY_VIEW, &["light.position=[0.0, 0.0, 1.0]"]);
    let mut mesh = tilted_triangle();
    mesh.indices = vec![0, 2, 1];
    let r = render_mesh(&s, &mesh, None);
    assert_levels(&r, 0, 3, [25.5, 12.75, 6.375], 1e-9, "the back face");
    // Wound counter-clockwise it is lit: n·L = N.z/|N| > 0.99 at pixel (0, 3).
    mesh.indices = vec![0, 1, 2];
    let r = render_mesh(&s, &mesh, None);
    assert!(r.level(0, 3)[0] > 25.5 + 0.6 * 255.0 * 0.99, "{:?}", r.level(0, 3));
}

/// A 16×16 map whose five levels are made by hand, each one flat normal
/// `(sin θ_l, 0, cos θ_l)` with θ_l = 12°·l, so the colour tells the level;
/// trilinear.
fn leveled_map() -> NormalTexture {
    let levels = (0..5)
        .map(|l| {
            let side = 16 >> l;
            let theta = (12.0 * l as f64).to_radians();
            let texel = NormalEncoding::default().encode(DVec3::new(theta.sin(), 0.0, theta.cos())).as_vec3();
            Texture::from_fn(side, side, |_, _| [texel.x, texel.y, texel.z, 1.0])
        })
        .collect();
    normal_map(MipChain { levels }, Sampling::default())
}

/// A square of [−1, 1]² as two triangles, (s, t) = ((x + 1)/2, (1 − y)/2) (t down,
/// so w = −1), facing +z.
fn square() -> Mesh {
    let v = |x: f32, y: f32| Vertex {
        tangent: [1.0, 0.0, 0.0, -1.0],
        ..vertex([x, y, 0.0], [0.0, 0.0, 1.0], [(x + 1.0) / 2.0, (1.0 - y) / 2.0])
    };
    Mesh { vertices: vec![v(-1.0, -1.0), v(1.0, -1.0), v(1.0, 1.0), v(-1.0, 1.0)], indices: vec![0, 1, 2, 0, 2, 3] }
}

#[test]
fn a_minified_map_is_read_at_log2_of_its_texels_per_pixel() {
    // With the light along +z and no highlight the colour is C·(ka + kd·cos θ): it
    // tells θ, hence the level. The square spans the view: (s, t) changes by 1/width
    // per pixel, so a 16-texel map has 16/width texels per pixel, λ = log₂(16/width).
    let angle_of = |r: &Reference| {
        let red = r.level(r.width / 2, r.height / 2)[0] / 255.0;
        ((red - 0.1) / 0.6).acos().to_degrees()
    };
    for (width, lambda) in [(4u32, 2.0), (8, 1.0), (16, 0.0), (32, -1.0), (2, 3.0), (1, 4.0)] {
        let s = scene(
            TINY_VIEW,
            &[
                "light.position=[0.0, 0.0, 1.0]",
                "shading.ks=0.0",
                &format!("width={width}"),
                &format!("height={width}"),
            ],
        );
        let r = render_mesh(&s, &square(), Some(leveled_map()));
        let level = f64::max(lambda, 0.0);
        let theta = angle_of(&r);
        assert!((theta - 12.0 * level).abs() < 1e-4, "{width} px: θ = {theta}° for λ = {lambda}, level {level}");
    }
    // Trilinear between levels: a view √2 times wider (4 pixels over 2√2 units) puts
    // 16·√2/4 texels in a pixel, λ = 2.5, which blends levels 2 and 3 half and half,
    // before decoding: the normal of the mean texel.
    let r2 = std::f64::consts::SQRT_2;
    let s = scene(
        TINY_VIEW,
        &[
            "light.position=[0.0, 0.0, 1.0]",
            "shading.ks=0.0",
            &format!("camera.left={}", -r2),
            &format!("camera.right={r2}"),
            &format!("camera.bottom={}", -r2),
            &format!("camera.top={r2}"),
        ],
    );
    let r = render_mesh(&s, &square(), Some(leveled_map()));
    let e = NormalEncoding::default();
    let (t2, t3) = (24f64.to_radians(), 36f64.to_radians());
    let mean = 0.5 * (e.encode(DVec3::new(t2.sin(), 0.0, t2.cos())) + e.encode(DVec3::new(t3.sin(), 0.0, t3.cos())));
    let n = e.decode(mean);
    let expected = 255.0 * (0.1 + 0.6 * n.z);
    // The centre pixels straddle x = 0; pixel (1, 1) is at (−√2/4, √2/4), on the square.
    assert!((r.level(1, 1)[0] - expected).abs() < 1e-4, "{} against {expected}", r.level(1, 1)[0]);
}

/// `mesh` written as a `.glb` (with its tangents) and loaded back, as a user's file
/// would be.
fn through_a_file(mesh: &Mesh) -> Mesh {
    let dir = tempfile::tempdir().unwrap();
    let asset = GltfAsset {
        name: "surface",
        mesh,
        tangents: true,
        indices: IndexType::U32,
        normal_map: None,
        base_color: None,
    };
    let path = write_files(dir.path(), &gltf_files(&asset, Layout::Binary).unwrap()).unwrap().remove(0);
    load_mesh(&path, &MeshOptions::default()).unwrap_or_else(|e| panic!("{e}")).mesh
}

/// `mean_abs` and `max_abs` (levels) of `mesh_ref` against `exact` over the pixels
/// both cover, and how many those are.
fn difference(mesh_ref: &Reference, exact: &Reference) -> (f64, f64, usize) {
    let m = metrics::compare(&LevelImage::from_reference(mesh_ref), &LevelImage::from_reference(exact)).unwrap();
    (m.metrics.mean_abs, m.metrics.max_abs, m.metrics.compared)
}

#[test]
fn the_default_plane_as_a_mesh_file_is_the_analytic_plane_up_to_f32() {
    // The default scene (radial ripple, perspective, point light) on its 8×8 plane,
    // written to a .glb and traced on the triangles: a plane's triangles are the
    // plane, its frame is constant and its vertices (multiples of ¼) are exact in
    // f32, so the two tracers agree up to f64 rounding.
    let s = scene(bumpmap::scene::DEFAULT_SCENE_TOML, &["width=128", "height=128"]);
    let exact = reference::render(&s, &ReferenceOptions::default()).unwrap();
    let mesh = through_a_file(&Mesh::build(&s.mesh).expect("a built-in plane"));
    let r = render_mesh(&s, &mesh, None);
    let (mean, max, compared) = difference(&r, &exact);
    assert_eq!(r.covered, exact.covered, "the same pixels");
    assert!(compared > 7000, "{compared}");
    // Measured: mean 8.7e-14, max 4.4e-12 levels.
    assert!(mean < 1e-9 && max < 1e-9, "mean {mean:e}, max {max:e} levels");
}

#[test]
fn a_sphere_mesh_file_converges_on_the_analytic_sphere() {
    // A unit sphere with Orange Book bumps and a highlight, orthographic, 100×100.
    let s = scene(
        common::SPHERE_VIEW,
        &["bump.pattern=orange-book", "bump.density=8.0", "bump.size=0.15", "shading.ks=0.4", "shading.shininess=20.0"],
    );
    let exact = reference::render(&s, &ReferenceOptions::default()).unwrap();
    let mut errors = vec![];
    for segments in [[32, 16], [128, 64], [512, 256]] {
        let spec = bumpmap::scene::MeshSpec::Sphere { radius: 1.0, segments };
        let mesh = through_a_file(&Mesh::build(&spec).expect("a built-in sphere"));
        let r = render_mesh(&s, &mesh, None);
        errors.push(difference(&r, &exact));
    }
    let [(coarse, _, _), (mid, _, _), (fine, fine_max, compared)] = errors[..] else { unreachable!() };
    assert!(compared > 1900, "{compared}");
    // Measured: mean 1.17, 0.0531 and 0.00310 levels; max at 512×256 0.157 (the
    // facets' sag there is 1.9e-5 of the radius).
    assert!(fine < 0.005 && fine_max < 0.3, "512×256: mean {fine}, max {fine_max}");
    // Each 4× refinement shrinks the error 17 to 22× (the facets' sag goes with the
    // square of their size).
    assert!(coarse / mid > 10.0 && mid / fine > 10.0, "{coarse} → {mid} → {fine}");
}

#[test]
fn a_hierarchy_over_another_mesh_is_refused() {
    let s = scene(TINY_VIEW, &[]);
    let (bvh, mesh) = (Bvh::build(&square()).unwrap(), tilted_triangle());
    match MeshTracer::new(&s, &mesh, &bvh, &SceneAssets::default()) {
        Err(ReferenceError::Unsupported { what }) => {
            assert_eq!(what, "a hierarchy of 2 triangles over a mesh of 1")
        }
        other => panic!("{:?}", other.err()),
    }
}
