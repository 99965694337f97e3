//! `bumpmap bake`: the map it writes is the library's, byte for byte, in the bits
//! asked for; every bad input exits 2 with a message naming what is wrong, and
//! writes nothing.

use crate::common;
use bumpmap::reference::bake::{bake, BakeOptions};
use bumpmap::scene::Scene;
use common::{bumpmap_in, files_in, stderr, stdout};
use std::path::Path;

/// The default scene's ripple on a plane over [0, 1]².
const UNIT_PLANE: [&str; 4] = ["--set", "mesh.min=[0.0, 0.0]", "--set", "mesh.max=[1.0, 1.0]"];

fn repo(path: &str) -> String {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(path).display().to_string()
}

#[test]
fn bake_writes_the_pattern_as_a_16_bit_map_of_the_size_asked_for() {
    let dir = tempfile::tempdir().unwrap();
    let scene = repo("scenes/default.toml");
    let mut args = vec!["bake", &scene, "-o", "maps/normal.png", "--size", "48", "--bits", "16"];
    args.extend(UNIT_PLANE);
    let o = bumpmap_in(dir.path(), &args);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(stdout(&o), "maps/normal.png\n");
    let written = std::fs::read(dir.path().join("maps/normal.png")).unwrap();
    let decoder = png::Decoder::new(std::io::Cursor::new(&written));
    let info = decoder.read_info().unwrap().info().clone();
    assert_eq!(
        (info.width, info.height, info.bit_depth, info.color_type),
        (48, 48, png::BitDepth::Sixteen, png::ColorType::Rgb)
    );
    let overrides: Vec<String> = ["mesh.min=[0.0, 0.0]", "mesh.max=[1.0, 1.0]"].map(String::from).to_vec();
    let s = Scene::load(Path::new(&scene), &overrides).unwrap();
    assert_eq!(written, bake(&s, None, &BakeOptions { size: 48, bits: 16 }).unwrap(), "the library's bytes");
    assert_eq!(files_in(&dir.path().join("maps")), ["normal.png"], "no temporary file left");
}

#[test]
fn bake_reads_the_uv_layout_of_a_mesh_file() {
    // The shipped plane's UVs cover [0, 1]² (its ripple was baked by make_assets).
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(
        dir.path().join("plane.toml"),
        std::fs::read_to_string(repo("scenes/default.toml")).unwrap().replace(
            "shape = \"plane\"\nmin = [-1.0, -1.0]\nmax = [1.0, 1.0]\nsubdivisions = 8",
            &format!("shape = \"gltf\"\npath = {:?}", repo("assets/plane/plane.gltf")),
        ),
    )
    .unwrap();
    let o = bumpmap_in(dir.path(), &["bake", "plane.toml", "-o", "n.png", "--size", "16"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let img = image::open(dir.path().join("n.png")).unwrap();
    assert_eq!((img.width(), img.height(), img.color()), (16, 16, image::ColorType::Rgb8));
}

#[test]
fn bad_input_to_bake_exits_2_names_the_problem_and_writes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let default = repo("scenes/default.toml");
    let map_scene = dir.path().join("map.toml");
    std::fs::write(
        &map_scene,
        std::fs::read_to_string(&default).unwrap().replace(
            "pattern = \"ripple-radial\"\namplitude = 0.012\nperiod = 0.2\ncenter = [0.0, 0.0]",
            &format!("pattern = \"normal-map\"\nimage = {:?}", repo("assets/plane/plane-normal.png")),
        ),
    )
    .unwrap();
    let no_uv = dir.path().join("flat.obj");
    std::fs::write(&no_uv, "v 0 0 0\nv 1 0 0\nv 0 1 0\nvn 0 0 1\nf 1//1 2//1 3//1\n").unwrap();
    let no_uv_scene = dir.path().join("flat.toml");
    std::fs::write(
        &no_uv_scene,
        std::fs::read_to_string(&default).unwrap().replace(
            "shape = \"plane\"\nmin = [-1.0, -1.0]\nmax = [1.0, 1.0]\nsubdivisions = 8",
            "shape = \"obj\"\npath = \"flat.obj\"",
        ),
    )
    .unwrap();
    let map_scene = map_scene.display().to_string();
    let no_uv_scene = no_uv_scene.display().to_string();
    let cases: [(Vec<&str>, &str); 8] = [
        (vec!["bake", &default, "-o", "n.png"], "the built-in plane (mesh.min and mesh.max) has (s, t) from"),
        (vec!["bake", &map_scene, "-o", "n.png"], "bump.pattern = \"normal-map\" is already a map"),
        (vec!["bake", &no_uv_scene, "-o", "n.png"], "has no texture coordinates: there is no UV layout to bake into"),
        (vec!["bake", "missing.toml", "-o", "n.png"], "missing.toml"),
        (
            vec!["bake", &default, "-o", "n.jpg"],
            "-o n.jpg: a normal map is written as PNG; give a file name ending in .png, e.g. -o n.png",
        ),
        (vec!["bake", &default, "-o", "n.png", "--bits", "12"], "12: expected 8 or 16"),
        (vec!["bake", &default, "-o", "n.png", "--size", "0"], "0: expected a whole number of texels in 1..=4096"),
        (vec!["bake", &default, "-o", "n.png", "--size", "5000"], "5000: expected a whole number of texels"),
    ];
    for (args, message) in cases {
        let o = bumpmap_in(dir.path(), &args);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
        assert!(stderr(&o).contains(message), "{args:?}: {}", stderr(&o));
    }
    // Only the inputs this test wrote.
    assert_eq!(files_in(dir.path()), ["flat.obj", "flat.toml", "map.toml"]);
}

#[test]
fn a_user_bakes_a_map_and_measures_it_against_the_procedural_surface() {
    // The shipped plane's mesh with a procedural ripple, baked at two sizes; the
    // baked scenes compared and swept against the procedural one (--truth). The
    // --set overrides apply to the truth too, except bump.* (its own bump).
    let dir = tempfile::tempdir().unwrap();
    let scene = std::fs::read_to_string(repo("scenes/default.toml")).unwrap().replace(
        "shape = \"plane\"\nmin = [-1.0, -1.0]\nmax = [1.0, 1.0]\nsubdivisions = 8",
        &format!("shape = \"gltf\"\npath = {:?}", repo("assets/plane/plane.gltf")),
    );
    let procedural = scene.replace("center = [0.0, 0.0]", "center = [0.5, 0.5]");
    std::fs::write(dir.path().join("procedural.toml"), &procedural).unwrap();
    let baked = procedural.replace(
        "pattern = \"ripple-radial\"\namplitude = 0.012\nperiod = 0.2\ncenter = [0.5, 0.5]",
        "pattern = \"normal-map\"\nimage = \"maps/32.png\"\nwrap = \"clamp\"",
    );
    std::fs::write(dir.path().join("baked.toml"), baked).unwrap();
    for size in ["32", "256"] {
        let out = format!("maps/{size}.png");
        let o = bumpmap_in(dir.path(), &["bake", "procedural.toml", "-o", &out, "--size", size]);
        assert!(o.status.success(), "{}", stderr(&o));
    }
    let small = ["--set", "width=64", "--set", "height=64", "--set", "bump.mipmaps=false"];
    let mut args = vec!["compare", "baked.toml", "--truth", "procedural.toml", "-o", "out", "--ablate"];
    args.extend(small);
    let o = bumpmap_in(dir.path(), &args);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = stdout(&o);
    assert!(text.starts_with("reference: the exact reference of procedural.toml\n"), "{text}");
    assert!(text.contains("truth "), "the attribution has the truth step: {text}");
    let metrics: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.path().join("out/metrics.json")).unwrap()).unwrap();
    let names: Vec<&str> =
        metrics["ablation"]["steps"].as_array().unwrap().iter().map(|s| s["name"].as_str().unwrap()).collect();
    assert_eq!(
        names,
        [
            "surface-local",
            "renormalize",
            "per-fragment-vectors",
            "per-fragment-frame",
            "exact-sampling",
            "truth",
            "no-rounding"
        ]
    );

    let mut args = vec!["sweep", "baked.toml", "--truth", "procedural.toml", "-o", "sweep"];
    args.extend(["--vary", "bump.image=maps/32.png,maps/256.png"]);
    args.extend(small);
    let o = bumpmap_in(dir.path(), &args);
    assert!(o.status.success(), "{}", stderr(&o));
    let csv = std::fs::read_to_string(dir.path().join("sweep/sweep.csv")).unwrap();
    let rows: Vec<Vec<&str>> = csv.lines().map(|l| l.split(',').collect()).collect();
    let column = rows[0].iter().position(|&h| h == "eye_vs_reference.mean_abs").unwrap();
    let error = |row: usize| rows[row][column].parse::<f64>().unwrap();
    assert_eq!(rows[1][0], "maps/32.png");
    assert!(error(1) > 2.0 * error(2), "a finer map is closer to the pattern: {} → {}", error(1), error(2));
}
