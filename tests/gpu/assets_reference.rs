//! The exact reference of mesh assets against the GPU (lavapipe and SwiftShader, validation
//! required): the eye convention on a normal-mapped mesh sits at the rounding
//! floor of the reference; the mip level the reference picks from exact
//! derivatives is the GPU's; the error attribution on a normal-mapped torus; a
//! baked map against the procedural surface it was baked from (`--truth`).
//!
//! Numbers were measured on lavapipe (Mesa 22.3.6, LLVM 15) at the sizes below.

use crate::common::{self, Driver};
use crate::on_each_driver;
use bumpmap::asset::write::obj_text;
use bumpmap::compare::{self, Ablation, CompareError, CompareOptions, Comparison};
use bumpmap::math::mesh::Mesh;
use bumpmap::metrics::{self, LevelImage};
use bumpmap::reference::bake::{bake, BakeOptions};
use bumpmap::reference::{self, ReferenceOptions};
use bumpmap::render::Renderer;
use bumpmap::scene::{MeshSpec, Scene};
use std::path::Path;

fn run(r: &mut Renderer, scene: &Scene, ablate: bool, truth: Option<&Scene>) -> Comparison {
    compare::compare(r, scene, &CompareOptions { ablate, truth }).unwrap_or_else(|e| panic!("{e}"))
}

/// `lo ≤ v ≤ hi`, with the measured value in the message.
fn assert_within(v: f64, lo: f64, hi: f64, what: &str) {
    assert!(v >= lo && v <= hi, "{what} = {v:.4}, expected in [{lo}, {hi}]");
}

fn repo(path: &str) -> String {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(path).display().to_string()
}

/// A scene file `name` in `dir`: a perspective view of a mesh file at `mesh` tilted
/// `tilt_deg` about x, under a near point light, with the `[bump]` table `bump`.
fn write_scene(dir: &Path, name: &str, mesh: &str, tilt_deg: f64, distance: f64, bump: &str) -> Scene {
    let text = format!(
        "width = 192\nheight = 192\nbackground = [0.08, 0.08, 0.1]\n\
         [camera]\nprojection = \"perspective\"\nfov_y_deg = 40.0\nnear = 0.1\nfar = 20.0\n\
         [model]\ntranslate = [0.0, 0.0, {z}]\nrotate_deg = [{tilt_deg}, 0.0, 0.0]\n\
         [mesh]\nshape = \"{shape}\"\npath = {mesh:?}\n\
         [light]\nkind = \"point\"\nposition = [0.2, 0.3, {light}]\n\
         [bump]\n{bump}\n\
         [shading]\nmodel = \"ads\"\ncolor = [0.8, 0.55, 0.2]\nka = 0.1\nkd = 0.7\nks = 0.5\nshininess = 40.0\n",
        z = -distance,
        light = 0.3 - distance,
        shape = if mesh.ends_with(".obj") { "obj" } else { "gltf" },
    );
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    Scene::load(&path, &[]).unwrap_or_else(|e| panic!("{e}"))
}

/// Bakes `procedural`'s pattern into `dir/map` and writes the scene that draws it
/// instead: the same mesh and view, `bump.pattern = "normal-map"`.
fn bake_into(dir: &Path, procedural: &Scene, map: &str, options: BakeOptions, sampling: &str) -> Scene {
    let loaded = match &procedural.mesh {
        MeshSpec::File(file) => bumpmap::asset::load_mesh(&file.path.resolved, &Default::default()).unwrap(),
        _ => unreachable!("a mesh file"),
    };
    std::fs::write(dir.join(map), bake(procedural, Some(&loaded), &options).unwrap()).unwrap();
    let text = bumpmap::scene::Scene::to_toml(procedural);
    let bump_at = text.find("[bump]").unwrap();
    let rest = &text[bump_at..];
    let end = rest[1..].find("\n[").map_or(rest.len(), |i| i + 1);
    let baked =
        format!("{}[bump]\npattern = \"normal-map\"\nimage = {map:?}\n{sampling}\n{}", &text[..bump_at], &rest[end..]);
    let path = dir.join(format!("{map}.toml"));
    std::fs::write(&path, baked).unwrap();
    Scene::load(&path, &[]).unwrap_or_else(|e| panic!("{e}"))
}

fn the_eye_convention_on_the_shipped_normal_mapped_plane_is_at_the_references_rounding_floor(driver: Driver) {
    // scenes/normal-mapped-plane.toml: the glTF plane, its material's normal map, at
    // 192×192. The eye convention takes the map's normal through MikkTSpace's frame
    // per fragment, as the reference does in f64: only 8-bit rounding is left.
    let s = Scene::load(
        Path::new(&repo("scenes/normal-mapped-plane.toml")),
        &["width=192".to_string(), "height=192".to_string()],
    )
    .unwrap();
    let mut r = common::renderer(driver);
    let c = run(&mut r, &s, false, None);
    let eye = &c.pairs.eye_vs_reference.metrics;
    // Measured: mean 0.249, max 0.73 levels over 17496 pixels; surface-local 4.45.
    // SwiftShader: mean 0.257, max 2.30, and 2 edge pixels it covers and the
    // reference does not, from its vertices snapped to 1/16 pixel (tests/gpu/drivers.rs).
    assert!(eye.compared > 15000, "{}", eye.compared);
    assert_within(eye.mean_abs, 0.2, 0.26, "eye mean");
    let max_hi = common::per_driver(driver, 1.0, 2.5);
    assert_within(eye.max_abs, 0.5, max_hi, "eye max");
    assert_eq!(eye.coverage_mismatch.total, common::per_driver(driver, 0, 2));
    assert_within(c.pairs.surface_local_vs_reference.metrics.mean_abs, 4.2, 4.7, "surface-local mean");
}
on_each_driver!(the_eye_convention_on_the_shipped_normal_mapped_plane_is_at_the_references_rounding_floor);

fn on_a_minified_normal_mapped_plane_the_reference_reads_the_mip_level_the_gpu_reads(driver: Driver) {
    // The shipped plane mesh, tilted 75° and 6 units away, with a 512² map of Orange
    // Book bumps 32 to a side baked on it: the map is minified by 2 to 30 times
    // across the image. The reference's LOD from exact derivatives matches the
    // GPU's from 2×2 differences; reading level 0 instead (mipmaps off on the
    // reference side only) is far off.
    let dir = tempfile::tempdir().unwrap();
    let plane = repo("assets/plane/plane.gltf");
    let bumps = "pattern = \"orange-book\"\ndensity = 32.0\nsize = 0.15";
    let procedural = write_scene(dir.path(), "procedural.toml", &plane, -75.0, 6.0, bumps);
    let baked = bake_into(dir.path(), &procedural, "bumps.png", BakeOptions { size: 512, bits: 8 }, "");
    let mut r = common::renderer(driver);
    let c = run(&mut r, &baked, false, None);
    let eye = c.pairs.eye_vs_reference.metrics.clone();
    let mut level_zero = baked.clone();
    if let bumpmap::scene::BumpPattern::NormalMap(map) = &mut level_zero.bump {
        map.sampling.mipmaps = false;
    }
    let no_mips = reference::render(&level_zero, &ReferenceOptions::default()).unwrap();
    let off = metrics::compare(&LevelImage::from_rgba(&c.eye), &LevelImage::from_reference(&no_mips)).unwrap();
    // Measured: the GPU against the reference, mean 0.248 and max 0.74 levels over
    // 2170 pixels; against level 0, mean 6.37 and max 111.
    assert!(eye.compared > 2000, "{}", eye.compared);
    assert_within(eye.mean_abs, 0.2, 0.27, "eye vs the reference, mean");
    assert_within(eye.max_abs, 0.5, 1.0, "eye vs the reference, max");
    assert!(off.metrics.mean_abs > 5.0 && off.metrics.max_abs > 80.0, "level 0: {:?}", off.metrics);
}
on_each_driver!(on_a_minified_normal_mapped_plane_the_reference_reads_the_mip_level_the_gpu_reads);

/// A torus of `segments` as an OBJ in `dir` (no tangents: MikkTSpace makes them).
fn write_torus(dir: &Path, segments: [u32; 2]) -> String {
    let spec = MeshSpec::Torus { major_radius: 1.0, minor_radius: 0.4, segments };
    let mesh = Mesh::build(&spec).expect("a built-in torus");
    let path = dir.join("torus.obj");
    std::fs::write(&path, obj_text(&mesh, "torus")).unwrap();
    path.display().to_string()
}

fn names(a: &Ablation) -> Vec<&str> {
    a.steps.iter().map(|e| e.name).collect()
}

fn on_a_coarse_normal_mapped_torus_every_step_toward_the_reference_helps_and_the_shares_sum_to_one(driver: Driver) {
    let dir = tempfile::tempdir().unwrap();
    let torus = write_torus(dir.path(), [16, 8]);
    let bumps = "pattern = \"orange-book\"\ndensity = 8.0\nsize = 0.15";
    let procedural = write_scene(dir.path(), "procedural.toml", &torus, -60.0, 4.0, bumps);
    let baked = bake_into(dir.path(), &procedural, "torus.png", BakeOptions { size: 512, bits: 8 }, "");
    let mut r = common::renderer(driver);
    let c = run(&mut r, &baked, true, None);
    let a = c.ablation.as_ref().unwrap();
    // Measured: 1.990, 0.522, 0.271, 0.205, 0.201, 0; eye against the reference 0.205.
    assert_within(c.pairs.eye_vs_reference.metrics.mean_abs, 0.18, 0.23, "eye mean");
    assert_eq!(
        names(a),
        ["surface-local", "renormalize", "per-fragment-vectors", "per-fragment-frame", "exact-sampling", "no-rounding"]
    );
    let sum = a.share_sum.expect("shares");
    assert!((sum - 1.0).abs() < 1e-12, "shares sum to {sum}");
    let e: Vec<f64> = a.steps.iter().map(|s| s.error).collect();
    for k in 1..e.len() {
        assert!(e[k] < e[k - 1], "step {k} ({}) does not reduce the error: {e:?}", a.steps[k].name);
    }
    // Measured shares: renormalize 73.8%, per-fragment vectors 12.6%, the per-fragment
    // frame 3.3% (16 × 8 segments: the interpolated N and B are far from
    // perpendicular and unit), exact sampling 0.2%, rounding 10.1%.
    let share = |name: &str| a.steps.iter().find(|s| s.name == name).and_then(|s| s.share).unwrap();
    assert_within(share("renormalize"), 0.70, 0.78, "renormalize");
    assert_within(share("per-fragment-vectors"), 0.10, 0.15, "per-fragment vectors");
    assert_within(share("per-fragment-frame"), 0.02, 0.045, "the per-fragment frame");
    assert_within(share("exact-sampling"), 0.0, 0.01, "exact sampling");
}
on_each_driver!(on_a_coarse_normal_mapped_torus_every_step_toward_the_reference_helps_and_the_shares_sum_to_one);

fn a_baked_map_in_the_eye_convention_is_within_a_bound_of_the_procedural_surface(driver: Driver) {
    let dir = tempfile::tempdir().unwrap();
    let plane = repo("assets/plane/plane.gltf");
    let ripple = "pattern = \"ripple-radial\"\namplitude = 0.006\nperiod = 0.1\ncenter = [0.5, 0.5]";
    let procedural = write_scene(dir.path(), "procedural.toml", &plane, -55.0, 3.2, ripple);
    // The eye convention on the baked map against the procedural surface's exact
    // reference (`--truth`), and the attribution's "truth" step: what the map adds.
    let mut r = common::renderer(driver);
    let mut measure = |size: u32, bits: u8, mipmaps: bool| {
        let name = format!("map-{size}-{bits}-{mipmaps}.png");
        let sampling = format!("wrap = \"clamp\"\nmipmaps = {mipmaps}");
        let baked = bake_into(dir.path(), &procedural, &name, BakeOptions { size, bits }, &sampling);
        let c = run(&mut r, &baked, true, Some(&procedural));
        let a = c.ablation.unwrap();
        let map_share = a.steps.iter().find(|s| s.name == "truth").and_then(|s| s.share).unwrap();
        (c.pairs.eye_vs_reference.metrics, map_share)
    };
    // Measured (mean, max levels; the map's share of surface-local's error):
    // mipmaps on:  64² 8-bit 1.843, 133, 33.1%; 256² 8-bit 1.097, 63, 20.1%;
    //              256² 16-bit 1.087; 1024² 8-bit 1.129.
    // mipmaps off: 256² 8-bit 0.352, 40; 1024² 8-bit 0.289, 6.9; 1024² 16-bit 0.2535, 6.0.
    // SwiftShader: the same within 0.03 with mipmaps; without, 0.386, 0.326 and 0.3015
    // (max 5.5): its interpolation on a 1/16-pixel grid adds about 0.05 (tests/gpu/drivers.rs).
    let (coarse, coarse_share) = measure(64, 8, true);
    let (mip_256, mip_share) = measure(256, 8, true);
    let (mip_1024, _) = measure(1024, 8, true);
    let (flat_256, _) = measure(256, 8, false);
    let (flat_1024_8, _) = measure(1024, 8, false);
    let (flat_1024_16, _) = measure(1024, 16, false);
    // Finer maps come closer...
    assert!(coarse.mean_abs > 1.5 * mip_256.mean_abs, "{} → {}", coarse.mean_abs, mip_256.mean_abs);
    assert!(flat_256.mean_abs > flat_1024_8.mean_abs + 0.04, "{} → {}", flat_256.mean_abs, flat_1024_8.mean_abs);
    assert!(coarse_share > mip_share, "{coarse_share} → {mip_share}");
    // ...until, with mipmaps, the filtering over the pixel's footprint is what is left:
    // the truth is the pattern at the pixel centre, the map its mean over the footprint.
    assert_within(mip_256.mean_abs, 1.0, 1.2, "mipmapped 256²");
    assert_within(mip_1024.mean_abs, 1.0, 1.2, "mipmapped 1024²");
    assert_within(mip_share, 0.17, 0.23, "the map's share at 256², mipmapped");
    // Without mipmaps a 1024² 16-bit map is at the rounding floor of the procedural
    // surface: the stated bound. 8 bits add what their quantization adds.
    let (lo, hi) = common::per_driver(driver, (0.24, 0.26), (0.29, 0.31));
    assert_within(flat_1024_16.mean_abs, lo, hi, "1024² 16-bit, no mipmaps, mean");
    assert!(flat_1024_16.max_abs < 7.0, "1024² 16-bit, no mipmaps, max {}", flat_1024_16.max_abs);
    let quantization = flat_1024_8.mean_abs - flat_1024_16.mean_abs;
    assert_within(quantization, 0.02, 0.05, "8-bit against 16-bit at 1024², no mipmaps");
}
on_each_driver!(a_baked_map_in_the_eye_convention_is_within_a_bound_of_the_procedural_surface);

fn a_truth_of_another_size_is_refused(driver: Driver) {
    let s = Scene::default_scene();
    let mut truth = s.clone();
    truth.width = 100;
    let mut r = common::renderer(driver);
    let e = compare::compare(&mut r, &s, &CompareOptions { ablate: false, truth: Some(&truth) }).unwrap_err();
    assert!(matches!(e, CompareError::TruthSize { truth: [100, 512], scene: [512, 512] }), "{e}");
    assert_eq!(
        e.to_string(),
        "the truth scene is 100×512 pixels and the compared scene 512×512: they must be the same size"
    );
}
on_each_driver!(a_truth_of_another_size_is_refused);
