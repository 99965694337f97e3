//! Scene files: what they may say, the defaults for what they leave out, and the
//! error messages (which must name the key, the line and the allowed values).

use bumpmap::scene::*;
use glam::DVec3;

/// The three required keys, as the last six lines of a scene.
const REQUIRED: &str = "[mesh]\nshape = \"plane\"\n[bump]\npattern = \"none\"\n[shading]\nmodel = \"ads\"\n";

fn parse(text: &str) -> Result<Scene, SceneError> {
    Scene::parse(text, "x.toml", &[])
}

/// `head` (top-level keys and/or other tables), then the required tables.
fn with_required(head: &str) -> String {
    format!("{head}\n{REQUIRED}")
}

fn error(text: &str) -> String {
    match parse(text) {
        Ok(_) => panic!("expected an error for:\n{text}"),
        Err(e) => e.to_string(),
    }
}

fn error_with(text: &str, overrides: &[&str]) -> String {
    let overrides: Vec<String> = overrides.iter().map(|s| s.to_string()).collect();
    match Scene::parse(text, "x.toml", &overrides) {
        Ok(_) => panic!("expected an error for {overrides:?} on:\n{text}"),
        Err(e) => e.to_string(),
    }
}

fn parse_with(text: &str, overrides: &[&str]) -> Scene {
    let overrides: Vec<String> = overrides.iter().map(|s| s.to_string()).collect();
    Scene::parse(text, "x.toml", &overrides).unwrap_or_else(|e| panic!("{e}"))
}

fn ok(text: &str) -> Scene {
    parse(text).unwrap_or_else(|e| panic!("{e}\nin:\n{text}"))
}

fn assert_has(message: &str, parts: &[&str]) {
    for part in parts {
        assert!(message.contains(part), "message {message:?} lacks {part:?}");
    }
}

// ---- valid scenes -------------------------------------------------------------

#[test]
fn default_scene_parses_with_the_values_in_scenes_default_toml() {
    let s = Scene::default_scene();
    assert_eq!((s.width, s.height), (512, 512));
    assert_eq!(s.convention, Convention::SurfaceLocal);
    assert_eq!(s.background, DVec3::new(0.08, 0.08, 0.1));
    assert_eq!(s.camera, Camera { projection: Projection::Perspective { fov_y_deg: 40.0 }, near: 0.1, far: 20.0 });
    assert_eq!(
        s.model,
        ModelTransform {
            translate: DVec3::new(0.0, 0.0, -3.2),
            rotate_deg: DVec3::new(-55.0, 0.0, 0.0),
            scale: DVec3::ONE,
        }
    );
    assert_eq!(s.mesh, MeshSpec::Plane { min: [-1.0, -1.0], max: [1.0, 1.0], subdivisions: 8 });
    assert_eq!(s.light, Light::Point { position: DVec3::new(0.2, 0.3, -2.9) });
    assert_eq!(s.bump, BumpPattern::RippleRadial { amplitude: 0.012, period: 0.2, center: [0.0, 0.0], time: 0.0 });
    assert_eq!(
        s.shading,
        Shading {
            model: ShadingModel::Ads,
            color: DVec3::new(0.8, 0.55, 0.2),
            specular_color: DVec3::ONE,
            ka: 0.1,
            kd: 0.7,
            ks: 0.5,
            shininess: 40.0,
            specular_factor: 0.5,
            specular_exponent: 1.0,
            renormalize: false,
            color_image: None,
        }
    );
}

#[test]
fn minimal_scene_with_only_the_required_keys_gets_every_default() {
    let s = ok(REQUIRED);
    assert_eq!((s.width, s.height), (512, 512));
    assert_eq!(s.convention, Convention::SurfaceLocal);
    assert_eq!(s.background, DVec3::ZERO);
    assert_eq!(s.camera, Camera { projection: Projection::Perspective { fov_y_deg: 45.0 }, near: 0.1, far: 100.0 });
    assert_eq!(s.model, ModelTransform { translate: DVec3::ZERO, rotate_deg: DVec3::ZERO, scale: DVec3::ONE });
    assert_eq!(s.mesh, MeshSpec::Plane { min: [-1.0, -1.0], max: [1.0, 1.0], subdivisions: 32 });
    assert_eq!(s.light, Light::Point { position: DVec3::new(1.0, 1.0, 2.0) });
    assert_eq!(s.bump, BumpPattern::None);
    assert_eq!(
        s.shading,
        Shading {
            model: ShadingModel::Ads,
            color: DVec3::new(0.7, 0.6, 0.18),
            specular_color: DVec3::ONE,
            ka: 0.1,
            kd: 0.7,
            ks: 0.4,
            shininess: 32.0,
            specular_factor: 0.5,
            specular_exponent: 1.0,
            renormalize: false,
            color_image: None,
        }
    );
}

#[test]
fn each_variant_gets_its_own_defaults() {
    let s = ok("[camera]\nprojection = \"orthographic\"\n[mesh]\nshape = \"sphere\"\n[bump]\npattern = \"ripple-planar\"\n[shading]\nmodel = \"orange-book\"\n");
    assert_eq!(
        s.camera,
        Camera {
            projection: Projection::Orthographic { left: -1.0, right: 1.0, bottom: -1.0, top: 1.0 },
            near: 0.1,
            far: 100.0
        }
    );
    assert_eq!(s.mesh, MeshSpec::Sphere { radius: 1.0, segments: [64, 32] });
    assert_eq!(s.bump, BumpPattern::RipplePlanar { amplitude: 0.01, period: 0.1, angle_deg: 0.0, time: 0.0 });
    assert_eq!(s.shading.model, ShadingModel::OrangeBook);
    assert_eq!((s.shading.specular_factor, s.shading.specular_exponent), (0.5, 1.0));

    let s = ok("[mesh]\nshape = \"torus\"\n[bump]\npattern = \"orange-book\"\n[shading]\nmodel = \"ads\"\n");
    assert_eq!(s.mesh, MeshSpec::Torus { major_radius: 1.0, minor_radius: 0.25, segments: [64, 32] });
    assert_eq!(s.bump, BumpPattern::OrangeBook { density: 4.0, size: 0.15 });
}

#[test]
fn every_key_of_every_variant_is_read() {
    let s = ok(r#"width = 640
height = 480
convention = "eye"
background = [0.1, 0.2, 0.3]
[camera]
projection = "orthographic"
left = -2.0
right = 3.0
bottom = -1.5
top = 2.5
near = 0.0
far = 9.0
[model]
scale = [2.0, -1.0, 0.5]
[mesh]
shape = "torus"
major_radius = 2.0
minor_radius = 0.5
segments = [96, 48]
[light]
kind = "directional"
position = [0.0, 0.0, 1.0]
[bump]
pattern = "orange-book"
density = 8.0
size = 0.5
[shading]
model = "orange-book"
color = [1.0, 0.0, 0.5]
renormalize = true
specular_factor = 0.0
specular_exponent = 6.0
"#);
    assert_eq!((s.width, s.height, s.convention), (640, 480, Convention::Eye));
    assert_eq!(s.background, DVec3::new(0.1, 0.2, 0.3));
    assert_eq!(
        s.camera,
        Camera {
            projection: Projection::Orthographic { left: -2.0, right: 3.0, bottom: -1.5, top: 2.5 },
            near: 0.0,
            far: 9.0
        }
    );
    assert_eq!(s.model.scale, DVec3::new(2.0, -1.0, 0.5));
    assert_eq!(s.mesh, MeshSpec::Torus { major_radius: 2.0, minor_radius: 0.5, segments: [96, 48] });
    assert_eq!(s.light, Light::Directional { direction: DVec3::Z });
    assert_eq!(s.bump, BumpPattern::OrangeBook { density: 8.0, size: 0.5 });
    assert!(s.shading.renormalize);
    assert_eq!((s.shading.specular_factor, s.shading.specular_exponent), (0.0, 6.0));
    assert_eq!(s.shading.shininess, 32.0, "ads-only fields keep their defaults");

    let s = ok(r#"[mesh]
shape = "sphere"
radius = 0.5
segments = [3, 2]
[bump]
pattern = "ripple-planar"
amplitude = -0.02
period = 0.5
angle_deg = 30.0
time = 0.25
[shading]
model = "ads"
specular_color = [0.5, 0.5, 0.0]
ka = 0.0
kd = 1.0
ks = 0.2
shininess = 8.0
"#);
    assert_eq!(s.mesh, MeshSpec::Sphere { radius: 0.5, segments: [3, 2] });
    assert_eq!(s.bump, BumpPattern::RipplePlanar { amplitude: -0.02, period: 0.5, angle_deg: 30.0, time: 0.25 });
    assert_eq!(s.shading.specular_color, DVec3::new(0.5, 0.5, 0.0));
    assert_eq!((s.shading.ka, s.shading.kd, s.shading.ks, s.shading.shininess), (0.0, 1.0, 0.2, 8.0));
}

#[test]
fn integer_is_accepted_for_a_float_key() {
    let s = ok(&with_required("[camera]\nnear = 1\nfar = 20\nfov_y_deg = 60\n[model]\ntranslate = [0, 1, -3]"));
    assert_eq!((s.camera.near, s.camera.far), (1.0, 20.0));
    assert_eq!(s.camera.projection, Projection::Perspective { fov_y_deg: 60.0 });
    assert_eq!(s.model.translate, DVec3::new(0.0, 1.0, -3.0));
}

#[test]
fn inline_and_dotted_tables_are_the_same_tables() {
    let s = ok(&with_required("camera = { fov_y_deg = 30.0 }\nmodel.scale = [2, 2, 2]"));
    assert_eq!(s.camera.projection, Projection::Perspective { fov_y_deg: 30.0 });
    assert_eq!(s.model.scale, DVec3::splat(2.0));
}

#[test]
fn origins_record_file_and_line_of_every_key_present() {
    let s = Scene::default_scene();
    assert_eq!(s.origin_of("width"), Some("scenes/default.toml:3"));
    assert_eq!(s.origin_of("height"), Some("scenes/default.toml:4"));
    assert_eq!(s.origin_of("camera.far"), Some("scenes/default.toml:12"));
    assert_eq!(s.origin_of("bump.amplitude"), Some("scenes/default.toml:30"));
    assert_eq!(s.origin_of("shading.shininess"), Some("scenes/default.toml:40"));
    assert_eq!(s.origin_of("model.scale"), None, "a defaulted key has no origin");
    assert_eq!(s.origins.len(), 26, "4 top-level keys and 22 in tables");
}

#[test]
fn every_scene_file_in_scenes_parses() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes");
    let mut paths: Vec<_> = std::fs::read_dir(&dir)
        .expect("scenes/ exists")
        .map(|entry| entry.expect("readable directory entry").path())
        .filter(|path| path.extension().is_some_and(|e| e == "toml"))
        .collect();
    paths.sort();
    assert!(paths.iter().any(|p| p.ends_with("default.toml")), "no default.toml in {}", dir.display());
    let failures: Vec<String> = paths.iter().filter_map(|p| Scene::load(p, &[]).err()).map(|e| e.to_string()).collect();
    assert!(failures.is_empty(), "scene files that do not parse:\n{}", failures.join("\n"));
}

#[test]
fn unreadable_file_is_an_io_error_naming_the_path() {
    let e = Scene::load(std::path::Path::new("scenes/no-such-scene.toml"), &[]).unwrap_err();
    assert!(matches!(e, SceneError::Io { .. }), "{e:?}");
    assert_has(&e.to_string(), &["scenes/no-such-scene.toml: cannot read the scene file"]);
}

// ---- unknown keys -------------------------------------------------------------

#[test]
fn unknown_top_level_key_is_an_error_listing_the_top_level_keys() {
    let e = error(&with_required("width = 64\ncolour = \"red\""));
    assert_has(
        &e,
        &["x.toml:2: unknown key colour; the top level takes width, height, convention, background", "[camera]"],
    );
}

#[test]
fn unknown_key_in_a_table_lists_the_keys_of_that_table() {
    let e = error(&with_required("[camera]\nfovy = 40"));
    assert_eq!(
        e,
        "x.toml:2: unknown key camera.fovy (did you mean camera.fov_y_deg?); [camera] takes projection, left, right, bottom, top, fov_y_deg, near, far"
    );
}

#[test]
fn unknown_table_is_an_unknown_key() {
    let e = error(&with_required("[lights]\nkind = \"point\""));
    assert_has(&e, &["x.toml:1: unknown key lights (did you mean light?); the top level takes", "[light]"]);
    let e = error(&with_required("[camera.lens]\nzoom = 2"));
    assert_has(&e, &["x.toml:1: unknown key camera.lens; [camera] takes projection"]);
}

#[test]
fn a_table_given_as_a_value_is_a_type_error() {
    let e = error(&with_required("camera = 3"));
    assert_eq!(e, "x.toml:1: camera = 3: expected a table [camera]");
}

// ---- wrong types --------------------------------------------------------------

#[test]
fn wrong_type_names_the_key_line_and_expected_type() {
    assert_eq!(error(&with_required("width = \"big\"")), "x.toml:1: width = \"big\": expected an integer in 1..=16384");
    assert_eq!(
        error(&with_required("[camera]\nnear = \"0.1\"")),
        "x.toml:2: camera.near = \"0.1\": expected a number in [1e-6, 1e9]"
    );
    assert_eq!(
        error(&with_required("convention = \"world\"")),
        "x.toml:1: convention = \"world\": expected one of \"surface-local\", \"eye\""
    );
    assert_eq!(
        error("[mesh]\nshape = \"cube\"\n[bump]\npattern = \"none\"\n[shading]\nmodel = \"ads\"\n"),
        "x.toml:2: mesh.shape = \"cube\": expected one of \"plane\", \"sphere\", \"torus\", \"obj\", \"gltf\""
    );
    assert_eq!(
        error("[mesh]\nshape = \"plane\"\n[bump]\npattern = \"none\"\n[shading]\nmodel = \"ads\"\nrenormalize = 1\n"),
        "x.toml:7: shading.renormalize = 1: expected true or false"
    );
    assert_has(
        &error(&with_required("background = 0.5")),
        &["x.toml:1: background = 0.5: expected an array of 3 numbers, each in [0, 1]"],
    );
    assert_has(&error(&with_required("background = [0, \"a\", 0]")), &["x.toml:1:", "expected an array of 3 numbers"]);
}

#[test]
fn float_is_rejected_for_an_integer_key() {
    assert_eq!(error(&with_required("width = 512.0")), "x.toml:1: width = 512.0: expected an integer in 1..=16384");
    let e = error(
        "[mesh]\nshape = \"plane\"\nsubdivisions = 8.5\n[bump]\npattern = \"none\"\n[shading]\nmodel = \"ads\"\n",
    );
    assert_eq!(e, "x.toml:3: mesh.subdivisions = 8.5: expected an integer in 1..=2048");
    let e = error(
        "[mesh]\nshape = \"sphere\"\nsegments = [64.0, 32]\n[bump]\npattern = \"none\"\n[shading]\nmodel = \"ads\"\n",
    );
    assert_has(&e, &["x.toml:3: mesh.segments = [64.0, 32]: expected an array of 2 integers [around in 3..=4096, pole_to_pole in 2..=4096]"]);
}

#[test]
fn wrong_array_length_is_an_error_naming_the_length() {
    let e = error(&with_required("background = [1.0, 0.0]"));
    assert_eq!(e, "x.toml:1: background = [1.0, 0.0]: expected an array of 3 numbers, each in [0, 1]; it has 2");
    let e = error(&with_required("[model]\ntranslate = [0, 0, 0, 1]"));
    assert_has(&e, &["x.toml:2: model.translate", "expected an array of 3 numbers", "it has 4"]);
    let e =
        error("[mesh]\nshape = \"torus\"\nsegments = [64]\n[bump]\npattern = \"none\"\n[shading]\nmodel = \"ads\"\n");
    assert_has(&e, &["x.toml:3: mesh.segments = [64]: expected an array of 2 integers [around in 3..=4096, around_tube in 3..=4096]"]);
}

#[test]
fn non_finite_numbers_are_rejected() {
    let e = error(&with_required("[camera]\nfar = inf"));
    assert_eq!(e, "x.toml:2: camera.far = inf is not a finite number: expected a number in [0, 1e9]");
    let e = error(
        "[mesh]\nshape = \"plane\"\n[bump]\npattern = \"ripple-planar\"\namplitude = nan\n[shading]\nmodel = \"ads\"\n",
    );
    assert_eq!(e, "x.toml:5: bump.amplitude = nan is not a finite number: expected a number in [-100, 100]");
    let e = error(
        "[mesh]\nshape = \"plane\"\n[bump]\npattern = \"ripple-planar\"\nperiod = inf\n[shading]\nmodel = \"ads\"\n",
    );
    assert_has(&e, &["x.toml:5: bump.period = inf is not a finite number: expected a number in [1e-4, 10000]"]);
    let e = error(&with_required("[light]\nposition = [0, -inf, 1]"));
    assert_has(&e, &["x.toml:2: light.position = [0, -inf, 1] has a non-finite component"]);
}

// ---- out of range -------------------------------------------------------------

#[test]
fn image_size_must_be_in_1_to_16384() {
    assert_eq!(error(&with_required("width = 0")), "x.toml:1: width = 0 is out of range: must be in 1..=16384");
    assert_eq!(
        error(&with_required("width = 8\nheight = 16385")),
        "x.toml:2: height = 16385 is out of range: must be in 1..=16384"
    );
    assert_has(&error(&with_required("height = -4")), &["x.toml:1: height = -4 is out of range: must be in 1..=16384"]);
    assert_eq!(ok(&with_required("width = 16384\nheight = 1")).width, 16384);
}

fn bump_error(bump: &str) -> String {
    error(&format!("[mesh]\nshape = \"plane\"\n[bump]\n{bump}\n[shading]\nmodel = \"ads\"\n"))
}

#[test]
fn ripple_period_must_be_positive() {
    assert_eq!(
        bump_error("pattern = \"ripple-planar\"\nperiod = 0"),
        "x.toml:5: bump.period = 0 is out of range: must be in [1e-4, 10000]"
    );
    assert_eq!(
        bump_error("pattern = \"ripple-radial\"\nperiod = -0.5"),
        "x.toml:5: bump.period = -0.5 is out of range: must be in [1e-4, 10000]"
    );
}

#[test]
fn orange_book_bump_size_must_be_in_0_to_half() {
    assert_eq!(
        bump_error("pattern = \"orange-book\"\nsize = 0"),
        "x.toml:5: bump.size = 0 is out of range: must be in (0, 0.5]"
    );
    assert_has(
        &bump_error("pattern = \"orange-book\"\nsize = 0.6"),
        &["x.toml:5: bump.size = 0.6 is out of range: must be in (0, 0.5]"],
    );
    assert_has(
        &bump_error("pattern = \"orange-book\"\ndensity = 0"),
        &["x.toml:5: bump.density = 0 is out of range: must be in (0, 10000]"],
    );
}

#[test]
fn far_must_be_beyond_near() {
    let e = error(&with_required("[camera]\nnear = 1.0\nfar = 1.0"));
    assert_eq!(e, "x.toml:3: camera.far = 1 is out of range: must be greater than camera.near = 1");
    let e = error(&with_required("[camera]\nnear = 200.0"));
    assert_eq!(e, "x.toml:2: camera.near = 200 is out of range: must be less than camera.far = 100 (the default)");
}

#[test]
fn near_must_be_positive_for_perspective_and_non_negative_for_orthographic() {
    let e = error(&with_required("[camera]\nnear = 0"));
    assert_eq!(e, "x.toml:2: camera.near = 0 is out of range: must be in [1e-6, 1e9]");
    let e = error(&with_required("[camera]\nprojection = \"orthographic\"\nnear = -1"));
    assert_eq!(e, "x.toml:3: camera.near = -1 is out of range: must be in [0, 1e9]");
    assert_eq!(ok(&with_required("[camera]\nprojection = \"orthographic\"\nnear = 0")).camera.near, 0.0);
}

#[test]
fn field_of_view_must_be_between_0_and_180() {
    for fov in ["0", "180", "-10"] {
        let e = error(&with_required(&format!("[camera]\nfov_y_deg = {fov}")));
        assert_eq!(e, format!("x.toml:2: camera.fov_y_deg = {fov} is out of range: must be in (0, 180)"));
    }
}

#[test]
fn orthographic_extents_must_be_ordered() {
    let e = error(&with_required("[camera]\nprojection = \"orthographic\"\nleft = 1.0\nright = -1.0"));
    assert_eq!(e, "x.toml:4: camera.right = -1 is out of range: must be greater than camera.left = 1");
    let e = error(&with_required("[camera]\nprojection = \"orthographic\"\ntop = -1.0"));
    assert_eq!(e, "x.toml:3: camera.top = -1 is out of range: must be greater than camera.bottom = -1 (the default)");
}

fn mesh_error(mesh: &str) -> String {
    error(&format!("[mesh]\n{mesh}\n[bump]\npattern = \"none\"\n[shading]\nmodel = \"ads\"\n"))
}

#[test]
fn torus_minor_radius_must_be_less_than_major() {
    let e = mesh_error("shape = \"torus\"\nminor_radius = 1.5");
    assert_eq!(
        e,
        "x.toml:3: mesh.minor_radius = 1.5 is out of range: must be less than mesh.major_radius = 1 (the default)"
    );
    let e = mesh_error("shape = \"torus\"\nmajor_radius = 0.5\nminor_radius = 0.5");
    assert_has(
        &e,
        &["x.toml:3: mesh.major_radius = 0.5 is out of range: must be greater than mesh.minor_radius = 0.5"],
    );
}

#[test]
fn mesh_sizes_and_counts_must_be_in_range() {
    assert_has(
        &mesh_error("shape = \"sphere\"\nradius = 0"),
        &["x.toml:3: mesh.radius = 0 is out of range: must be in [1e-6, 1e6]"],
    );
    assert_eq!(
        mesh_error("shape = \"sphere\"\nsegments = [2, 32]"),
        "x.toml:3: mesh.segments = [2, 32] is out of range: around must be in 3..=4096"
    );
    assert_eq!(
        mesh_error("shape = \"torus\"\nsegments = [64, 5000]"),
        "x.toml:3: mesh.segments = [64, 5000] is out of range: around_tube must be in 3..=4096"
    );
    assert_eq!(
        mesh_error("shape = \"plane\"\nsubdivisions = 0"),
        "x.toml:3: mesh.subdivisions = 0 is out of range: must be in 1..=2048"
    );
    assert_eq!(
        mesh_error("shape = \"plane\"\nmax = [1.0, -1.0]"),
        "x.toml:3: mesh.max = [1, -1] is out of range: must be greater than mesh.min = [-1, -1] (the default) in each component"
    );
}

#[test]
fn model_scale_components_must_be_non_zero() {
    let e = error(&with_required("[model]\nscale = [1.0, 0.0, 1.0]"));
    assert_eq!(e, "x.toml:2: model.scale = [1.0, 0.0, 1.0] is out of range: each component must be non-zero, with magnitude in [1e-6, 1e6]");
}

#[test]
fn colours_must_be_in_0_to_1() {
    let e = error(&with_required("background = [0.0, 1.5, 0.0]"));
    assert_eq!(e, "x.toml:1: background = [0.0, 1.5, 0.0] is out of range: each component must be in [0, 1]");
    let e = error("[mesh]\nshape = \"plane\"\n[bump]\npattern = \"none\"\n[shading]\nmodel = \"ads\"\nks = 2\n");
    assert_eq!(e, "x.toml:7: shading.ks = 2 is out of range: must be in [0, 1]");
}

#[test]
fn directional_light_needs_a_non_zero_direction() {
    let e = error(&with_required("[light]\nkind = \"directional\"\nposition = [0, 0, 0]"));
    assert_has(&e, &["x.toml:3: light.position = [0, 0, 0] is out of range", "must be non-zero"]);
    // A point light may sit at the eye.
    assert_eq!(ok(&with_required("[light]\nposition = [0, 0, 0]")).light, Light::Point { position: DVec3::ZERO });
}

// ---- keys of another variant --------------------------------------------------

#[test]
fn key_of_another_variant_is_an_error_listing_what_the_chosen_variant_takes() {
    assert_eq!(
        mesh_error("shape = \"plane\"\nradius = 2.0"),
        "x.toml:3: mesh.radius does not apply when shape = \"plane\"; [mesh] then takes shape, min, max, subdivisions"
    );
    assert_eq!(
        bump_error("pattern = \"ripple-planar\"\ndensity = 4.0"),
        "x.toml:5: bump.density does not apply when pattern = \"ripple-planar\"; [bump] then takes pattern, amplitude, period, angle_deg, time"
    );
    assert_eq!(
        bump_error("pattern = \"none\"\namplitude = 0.1"),
        "x.toml:5: bump.amplitude does not apply when pattern = \"none\"; [bump] then takes pattern"
    );
    let e = error(
        "[mesh]\nshape = \"plane\"\n[bump]\npattern = \"none\"\n[shading]\nmodel = \"orange-book\"\nshininess = 40\n",
    );
    assert_eq!(
        e,
        "x.toml:7: shading.shininess does not apply when model = \"orange-book\"; [shading] then takes model, color, renormalize, color_image, specular_factor, specular_exponent"
    );
    let e = error(&with_required("[camera]\nleft = -2"));
    assert_eq!(
        e,
        "x.toml:2: camera.left does not apply when projection = \"perspective\" (the default); [camera] then takes projection, fov_y_deg, near, far"
    );
    let e = error(&with_required("[camera]\nprojection = \"orthographic\"\nfov_y_deg = 30"));
    assert_has(
        &e,
        &["x.toml:3: camera.fov_y_deg does not apply when projection = \"orthographic\"", "left, right, bottom, top"],
    );
}

// ---- required keys and syntax -------------------------------------------------

#[test]
fn missing_required_key_names_the_key_and_its_choices() {
    let e = error("[bump]\npattern = \"none\"\n[shading]\nmodel = \"ads\"\n");
    assert_eq!(e, "x.toml: missing key mesh.shape: one of \"plane\", \"sphere\", \"torus\", \"obj\", \"gltf\"");
    let e = error("[mesh]\nshape = \"plane\"\n[bump]\namplitude = 1\n[shading]\nmodel = \"ads\"\n");
    assert_eq!(
        e,
        "x.toml: missing key bump.pattern: one of \"none\", \"ripple-planar\", \"ripple-radial\", \"orange-book\", \"normal-map\", \"height-map\""
    );
    let e = error("[mesh]\nshape = \"plane\"\n[bump]\npattern = \"none\"\n");
    assert_eq!(e, "x.toml: missing key shading.model: one of \"ads\", \"orange-book\"");
}

#[test]
fn syntax_error_names_line_and_column() {
    let e = parse("width = 512\nheight = = 3\n").unwrap_err();
    match &e {
        SceneError::Syntax { origin, line, column, .. } => {
            assert_eq!((origin.as_str(), *line, *column), ("x.toml", 2, 10));
        }
        other => panic!("expected a syntax error, got {other:?}"),
    }
    assert_has(&e.to_string(), &["x.toml:2:10: TOML syntax error: "]);
    let e = error("[mesh]\nshape = \"plane\"\nshape = \"sphere\"\n");
    assert_has(&e, &["x.toml:3:", "TOML syntax error"]);
}

// ---- overrides ----------------------------------------------------------------

#[test]
fn override_changes_the_value_and_the_origin() {
    let s = parse_with(DEFAULT_SCENE_TOML, &["bump.amplitude=0.03"]);
    assert_eq!(s.bump, BumpPattern::RippleRadial { amplitude: 0.03, period: 0.2, center: [0.0, 0.0], time: 0.0 });
    assert_eq!(s.origin_of("bump.amplitude"), Some("--set bump.amplitude=0.03"));
    assert_eq!(s.origin_of("bump.period"), Some("x.toml:31"));
}

#[test]
fn override_takes_a_bare_word_as_a_string() {
    let s = parse_with(REQUIRED, &["convention=eye", "shading.model=orange-book", "background = [1, 1, 1]"]);
    assert_eq!(s.convention, Convention::Eye);
    assert_eq!(s.shading.model, ShadingModel::OrangeBook);
    assert_eq!(s.background, DVec3::ONE);
    assert_eq!(s.origin_of("convention"), Some("--set convention=eye"));
}

#[test]
fn override_can_set_a_key_of_a_table_the_file_lacks() {
    let s = parse_with(REQUIRED, &["camera.fov_y_deg=30", "width=64"]);
    assert_eq!(s.camera.projection, Projection::Perspective { fov_y_deg: 30.0 });
    assert_eq!(s.width, 64);
}

#[test]
fn override_of_an_unknown_key_is_an_error_naming_the_set_argument() {
    assert_eq!(
        error_with(REQUIRED, &["bump.amplitdue=1"]),
        "--set bump.amplitdue=1: unknown key bump.amplitdue (did you mean bump.amplitude?); [bump] takes pattern, amplitude, period, angle_deg, center, time, density, size, image, scale, green, channels, filter, wrap, mipmaps"
    );
    assert_has(
        &error_with(REQUIRED, &["lens.zoom=2"]),
        &["--set lens.zoom=2: unknown key lens.zoom; the tables are camera, model"],
    );
    assert_has(
        &error_with(REQUIRED, &["hieght=2"]),
        &["--set hieght=2: unknown key hieght (did you mean height?); the top level takes"],
    );
}

#[test]
fn override_with_a_bad_value_names_the_set_argument_and_the_range() {
    let e = error_with(DEFAULT_SCENE_TOML, &["bump.amplitude=abc"]);
    assert_eq!(e, "--set bump.amplitude=abc: bump.amplitude = \"abc\": expected a number in [-100, 100]");
    let e = error_with(DEFAULT_SCENE_TOML, &["width=0"]);
    assert_eq!(e, "--set width=0: width = 0 is out of range: must be in 1..=16384");
}

#[test]
fn override_without_equals_sign_or_key_is_an_error() {
    let e = error_with(REQUIRED, &["bump.amplitude"]);
    assert_has(&e, &["--set bump.amplitude: expected key=value", "--set bump.amplitude=0.03"]);
    assert!(matches!(Scene::parse(REQUIRED, "x.toml", &["=3".to_string()]), Err(SceneError::Override { .. })));
    assert_has(&error_with(REQUIRED, &["camera=1"]), &["--set camera=1: camera is a table"]);
}

#[test]
fn an_override_that_switches_variant_drops_the_replaced_variants_keys() {
    // The file is a plane with min, max, subdivisions; a sphere takes none of them.
    let s = parse_with(DEFAULT_SCENE_TOML, &["mesh.shape=sphere"]);
    assert_eq!(s.mesh, MeshSpec::Sphere { radius: 1.0, segments: [64, 32] });
    // camera.projection switches from the file's perspective: fov_y_deg is dropped,
    // near and far (which both take) are kept.
    let s = parse_with(DEFAULT_SCENE_TOML, &["camera.projection=orthographic", "camera.left=-3"]);
    assert_eq!(s.camera.projection, Projection::Orthographic { left: -3.0, right: 1.0, bottom: -1.0, top: 1.0 });
    assert_eq!((s.camera.near, s.camera.far), (0.1, 20.0));
    // Switching the bump pattern drops the ripple's keys, but not other overrides'.
    let e = error_with(DEFAULT_SCENE_TOML, &["bump.amplitude=0.5", "bump.pattern=orange-book"]);
    assert_eq!(
        e,
        "--set bump.amplitude=0.5: bump.amplitude does not apply when pattern = \"orange-book\"; [bump] then takes pattern, density, size"
    );
    let s = parse_with(DEFAULT_SCENE_TOML, &["bump.pattern=orange-book"]);
    assert_eq!(s.bump, BumpPattern::OrangeBook { density: 4.0, size: 0.15 });
    let s = parse_with(DEFAULT_SCENE_TOML, &["shading.model=orange-book"]);
    assert_eq!((s.shading.specular_factor, s.shading.color), (0.5, DVec3::new(0.8, 0.55, 0.2)));
}

#[test]
fn an_error_caused_by_an_override_names_the_set_argument() {
    // minor < major is checked between two keys; the one just typed is blamed.
    let torus =
        "[mesh]\nshape = \"torus\"\nmajor_radius = 1.0\n[bump]\npattern = \"none\"\n[shading]\nmodel = \"ads\"\n";
    let e = error_with(torus, &["mesh.minor_radius=2"]);
    assert_eq!(
        e,
        "--set mesh.minor_radius=2: mesh.minor_radius = 2 is out of range: must be less than mesh.major_radius = 1"
    );
    let e = error_with(DEFAULT_SCENE_TOML, &["camera.near=50"]);
    assert_has(&e, &["--set camera.near=50: camera.near = 50 is out of range: must be less than camera.far = 20"]);
}

#[test]
fn model_scale_takes_one_number_for_all_axes() {
    assert_eq!(parse_with(DEFAULT_SCENE_TOML, &["model.scale=2"]).model.scale, DVec3::splat(2.0));
    assert_eq!(ok(&with_required("[model]\nscale = 0.5")).model.scale, DVec3::splat(0.5));
    assert_eq!(ok(&with_required("[model]\nscale = [1, 2, 3]")).model.scale, DVec3::new(1.0, 2.0, 3.0));
    let e = error(&with_required("[model]\nscale = 0"));
    assert_eq!(e, "x.toml:2: model.scale = 0 is out of range: must be non-zero, with magnitude in [1e-6, 1e6]");
}

#[test]
fn values_that_overflow_or_lose_precision_in_f32_are_rejected_with_the_range() {
    for (set, message) in [
        ("bump.angle_deg=1e300", "bump.angle_deg = 1e300 is out of range: must be in [-1e6, 1e6]"),
        ("bump.period=1e-300", "bump.period = 1e-300 is out of range: must be in [1e-4, 10000]"),
        ("bump.amplitude=1e39", "bump.amplitude = 1e39 is out of range: must be in [-100, 100]"),
        ("bump.time=1e20", "bump.time = 1e20 is out of range: must be in [-1e9, 1e9]"),
        (
            "model.translate=[0,0,1e39]",
            "model.translate = [0, 0, 1e39] is out of range: each component must be in [-1e6, 1e6]",
        ),
        (
            "light.position=[1e300,0,0]",
            "light.position = [1e300, 0, 0] is out of range: each component must be in [-1e6, 1e6]",
        ),
        ("camera.far=1e300", "camera.far = 1e300 is out of range: must be in [0, 1e9]"),
    ] {
        let e = error_with(
            &DEFAULT_SCENE_TOML.replace("ripple-radial", "ripple-planar").replace("center = [0.0, 0.0]\n", ""),
            &[set],
        );
        assert_eq!(e, format!("--set {set}: {message}"));
    }
}

#[test]
fn a_mistyped_key_gets_a_did_you_mean() {
    let e = error_with(REQUIRED, &["shading.shinyness=3"]);
    assert_has(&e, &["unknown key shading.shinyness (did you mean shading.shininess?)"]);
    let e = error(&with_required("[camera]\nfar_plane = 3"));
    assert_has(&e, &["x.toml:2: unknown key camera.far_plane (did you mean camera.far?)"]);
    assert_has(&error_with(REQUIRED, &["bmp.amplitude=1"]), &["unknown key bmp.amplitude (did you mean bump?)"]);
    // Nothing close: no guess.
    let e = error(&with_required("[camera]\nzzz = 3"));
    assert!(!e.contains("did you mean"), "{e}");
}

#[test]
fn shipped_scenes_have_no_seams_and_the_spheres_seam_faces_away() {
    for entry in std::fs::read_dir("scenes").unwrap() {
        let path = entry.unwrap().path();
        let s = Scene::load(&path, &[]).unwrap();
        assert_eq!(s.warnings(), Vec::<String>::new(), "{}", path.display());
    }
    // The seam meridian s = 0 at the equator: its eye-space normal points away from
    // the viewer at the origin.
    let s = Scene::load(std::path::Path::new("scenes/sphere.toml"), &[]).unwrap();
    let m = s.model.matrix();
    let surface = bumpmap::math::mesh::Surface::from_spec(&s.mesh).unwrap();
    let p = m.transform_point3(surface.point(0.0, 0.5));
    let n = m.transform_vector3(surface.frame(0.0, 0.5).normal);
    assert!(n.dot(-p.normalize()) < -0.5, "seam normal {n} at {p} faces the camera");
}

#[test]
fn a_table_named_as_extra_is_handed_over_whole_and_everything_else_stays_strict() {
    let text = with_required("width = 64\n\n[regress]\nmax_abs = 3\nanything = \"the caller checks\"");
    let (scene, extra) = Scene::parse_with_extra(&text, "x.toml", &[], &["regress"]).unwrap();
    assert_eq!(scene.to_toml(), ok(&with_required("width = 64")).to_toml());
    let table = extra["regress"].as_table().expect("a table");
    assert_eq!(table.get("max_abs").and_then(|v| v.as_integer()), Some(3));
    assert_eq!(extra.len(), 1);
    // Its lines are those of the text, for the caller's messages.
    let span = table.get_key_value("anything").and_then(|(k, _)| k.span()).expect("spans are kept");
    assert_eq!(text[..span.start].lines().count() + 1, 5);
    // Absent: nothing handed over. Not asked for: an unknown key, as ever.
    assert!(Scene::parse_with_extra(&with_required(""), "x.toml", &[], &["regress"]).unwrap().1.is_empty());
    // Every scene reader accepts a suite scene's [regress] table (render, compare, …
    // leave it to `bumpmap regress`); another unknown table is an error, as ever.
    assert_eq!(ok(&text).to_toml(), ok(&with_required("width = 64")).to_toml());
    let typo = with_required("[regres]\nmax_abs = 3");
    assert_has(&error(&typo), &["x.toml:1: unknown key regres (did you mean regress?)"]);
    // Still strict about the scene's own keys next to it.
    let bad = with_required("widht = 64\n[regress]\nmax_abs = 3");
    let e = Scene::parse_with_extra(&bad, "x.toml", &[], &["regress"]).unwrap_err().to_string();
    assert_has(&e, &["x.toml:1: unknown key widht (did you mean width?)"]);
}
