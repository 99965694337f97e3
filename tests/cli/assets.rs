//! Every command on scenes that name files (meshes, maps), and bad files as the
//! command line reports them: exit 2, the file and what is wrong with it named,
//! nothing written.

use crate::common;
use common::{bumpmap_in, files_in, stderr, stdout};
use std::path::{Path, PathBuf};

const SMALL: [&str; 4] = ["--set", "width=64", "--set", "height=64"];

/// The shipped assets copied into a temporary folder: `assets/plane`,
/// `assets/tiles`, and `scenes/normal-mapped-plane.toml` beside them.
fn project() -> (tempfile::TempDir, PathBuf) {
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path().to_path_buf();
    for sub in ["assets/plane", "assets/tiles", "scenes"] {
        std::fs::create_dir_all(root.join(sub)).unwrap();
    }
    for sub in ["assets/plane", "assets/tiles"] {
        for entry in std::fs::read_dir(sub).unwrap() {
            let path = entry.unwrap().path();
            std::fs::copy(&path, root.join(sub).join(path.file_name().unwrap())).unwrap();
        }
    }
    std::fs::copy("scenes/normal-mapped-plane.toml", root.join("scenes/normal-mapped-plane.toml")).unwrap();
    (dir, root)
}

#[test]
fn a_240_frame_job_on_a_glb_loads_the_mesh_and_its_texture_once() {
    let (_dir, root) = project();
    let out = root.join("frames/");
    let o = common::command(&[
        "render",
        "scenes/normal-mapped-plane.toml",
        "--set",
        "mesh.path=../assets/plane/plane.glb",
        "--set",
        "width=32",
        "--set",
        "height=32",
        "--frames",
        "240",
        "-o",
        out.to_str().unwrap(),
    ])
    .current_dir(&root)
    .env("RUST_LOG", "bumpmap::asset=info")
    .output()
    .unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    let names = files_in(&out);
    assert_eq!(names.len(), 241, "240 frames and the manifest");
    assert_eq!(names[0], "bumpmap-manifest.json");
    let log = stderr(&o);
    let loads: Vec<&str> = log.lines().filter(|l| l.contains("loaded ")).collect();
    assert_eq!(loads.len(), 2, "the .glb and its embedded normal map, once each:\n{log}");
    assert!(loads[0].contains("plane.glb (32 triangles)"), "{log}");
    assert!(loads[1].contains("image 0 of ") && loads[1].contains("(128×128)"), "{log}");
    assert!(stdout(&o).starts_with("240 frames in "), "{}", stdout(&o));
}

#[test]
fn render_compare_sweep_and_bench_take_a_normal_mapped_mesh() {
    let (_dir, root) = project();
    let o = bumpmap_in(
        &root,
        &["render", "scenes/normal-mapped-plane.toml", SMALL[0], SMALL[1], SMALL[2], SMALL[3], "-o", "a.png"],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(image::open(root.join("a.png")).unwrap().width(), 64);
    // A grid over the map's scale and over mesh files, as a render job.
    let o = bumpmap_in(
        &root,
        &[
            "render",
            "scenes/normal-mapped-plane.toml",
            SMALL[0],
            SMALL[1],
            SMALL[2],
            SMALL[3],
            "--vary",
            "bump.scale=0.5,1,2",
            "--vary",
            "mesh.path=../assets/plane/plane.gltf,../assets/plane/plane.glb",
            "-o",
            "grid/",
        ],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(files_in(&root.join("grid")).len(), 7, "{:?}", files_in(&root.join("grid")));
    let o = bumpmap_in(&root, &["bench", "scenes/normal-mapped-plane.toml", "--size", "64", "--frames", "4", "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let json: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    let eye = json["rows"].as_array().unwrap().iter().find(|r| r["shader"] == "eye").unwrap();
    assert!(eye["median_ms"].as_f64().unwrap() > 0.0, "{json}");
}

/// Runs `render SCENE -o out.png` in `root`; returns its stderr, having checked the
/// exit code 2 and that nothing was written.
fn render_fails(root: &Path, scene: &str, set: &[&str]) -> String {
    let mut args = vec!["render", scene];
    for s in set {
        args.extend(["--set", s]);
    }
    args.extend(["-o", "out/"]);
    std::fs::create_dir_all(root.join("out")).unwrap();
    let o = bumpmap_in(root, &args);
    assert_eq!(o.status.code(), Some(2), "{set:?}: {}", stderr(&o));
    assert!(files_in(&root.join("out")).is_empty(), "{set:?}: wrote {:?}", files_in(&root.join("out")));
    stderr(&o)
}

#[test]
fn bad_mesh_and_image_files_are_exit_2_naming_the_file_with_nothing_written() {
    let (_dir, root) = project();
    let scene = "scenes/normal-mapped-plane.toml";
    let plane = |name: &str| format!("scenes/../assets/plane/{name}");
    // A missing mesh: named by the scene key and its line.
    let e = render_fails(&root, scene, &["mesh.path=../assets/plane/gone.glb"]);
    assert!(e.contains("mesh.path = \"../assets/plane/gone.glb\": "), "{e}");
    assert!(e.contains(&format!("{}: cannot read: ", plane("gone.glb"))), "{e}");
    // A truncated .glb.
    let glb = std::fs::read(root.join("assets/plane/plane.glb")).unwrap();
    std::fs::write(root.join("assets/plane/cut.glb"), &glb[..glb.len() / 2]).unwrap();
    let e = render_fails(&root, scene, &["mesh.path=../assets/plane/cut.glb"]);
    assert!(e.contains(&format!("{}: invalid glTF: GLB: truncated", plane("cut.glb"))), "{e}");
    // A corrupt PNG (a flipped byte in its pixel data: a CRC error).
    let mut png = std::fs::read(root.join("assets/plane/plane-normal.png")).unwrap();
    let at = png.len() - 20;
    png[at] ^= 0xFF;
    std::fs::write(root.join("assets/plane/plane-normal.png"), &png).unwrap();
    let e = render_fails(&root, scene, &[]);
    assert!(e.contains(&format!("{}: invalid PNG: ", plane("plane-normal.png"))), "{e}");
    std::fs::copy("assets/plane/plane-normal.png", root.join("assets/plane/plane-normal.png")).unwrap();
    // A grey image where a normal map needs RGB.
    let mut grey = Vec::new();
    let mut encoder = png::Encoder::new(&mut grey, 4, 4);
    encoder.set_color(png::ColorType::Grayscale);
    encoder.write_header().unwrap().write_image_data(&[128; 16]).unwrap();
    std::fs::write(root.join("assets/plane/grey.png"), &grey).unwrap();
    let e = render_fails(&root, scene, &["bump.image=../assets/plane/grey.png"]);
    assert!(
        e.contains(&format!(
            "{}: wrong kind of image: a normal map needs an RGB or RGBA image; this PNG is grey (8-bit)",
            plane("grey.png")
        )),
        "{e}"
    );
    // Not a PNG at all.
    std::fs::write(root.join("assets/plane/text.png"), b"hello").unwrap();
    let e = render_fails(&root, scene, &["shading.color_image=../assets/plane/text.png"]);
    assert!(e.contains(&format!("{}: invalid PNG: not a PNG file", plane("text.png"))), "{e}");
    // A texture larger than the limit, refused from its header before its pixels.
    let mut huge = Vec::new();
    let mut encoder = png::Encoder::new(&mut huge, 20000, 8);
    encoder.set_color(png::ColorType::Rgb);
    let mut writer = encoder.write_header().unwrap();
    writer.write_image_data(&vec![0u8; 20000 * 8 * 3]).unwrap();
    drop(writer);
    std::fs::write(root.join("assets/plane/huge.png"), &huge).unwrap();
    let e = render_fails(&root, scene, &["bump.image=../assets/plane/huge.png"]);
    assert!(
        e.contains(&format!(
            "{}: the image width is 20000, over the limit max_texture_side = 16384",
            plane("huge.png")
        )),
        "{e}"
    );
    // An OBJ without texture coordinates under a normal map.
    std::fs::write(root.join("assets/plane/bare.obj"), "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n").unwrap();
    let e = render_fails(
        &root,
        scene,
        &["mesh.shape=obj", "mesh.path=../assets/plane/bare.obj", "bump.image=../assets/tiles/tiles-normal.png"],
    );
    assert!(e.contains(&format!("{}: ", plane("bare.obj"))), "{e}");
    assert!(e.contains("has no texture coordinates, which a normal-map needs"), "{e}");
}

#[test]
fn a_regress_suite_of_asset_scenes_reports_an_edited_texture_as_a_scene_change() {
    let (_dir, root) = project();
    let suite = root.join("suite");
    std::fs::create_dir_all(&suite).unwrap();
    let text = std::fs::read_to_string(root.join("scenes/normal-mapped-plane.toml")).unwrap();
    let text = text.replace("width = 512\nheight = 512", "width = 64\nheight = 64");
    std::fs::write(suite.join("plane.toml"), &text).unwrap();
    let regress = |args: &[&str]| {
        let mut all = vec!["regress", "suite", "--out", "out"];
        all.extend(args);
        bumpmap_in(&root, &all)
    };
    let o = regress(&["--update", "missing"]);
    assert_eq!(o.status.code(), Some(0), "{}{}", stdout(&o), stderr(&o));
    let golden = bumpmap::regress::golden::read_golden(&suite.join("plane.png")).unwrap().unwrap();
    let recorded = golden.meta.scene.unwrap();
    assert!(recorded.contains("\n# file ../assets/plane/plane-normal.png sha256 "), "{recorded}");
    let o = regress(&[]);
    assert_eq!(o.status.code(), Some(0), "{}{}", stdout(&o), stderr(&o));
    // Edit one texel of the normal map (a valid PNG still): the keys are the same,
    // the scene is not.
    let png = root.join("assets/plane/plane-normal.png");
    let mut map = image::open(&png).unwrap().to_rgb8();
    map.get_pixel_mut(5, 5).0[0] ^= 0x40;
    map.save(&png).unwrap();
    let o = regress(&[]);
    let out = stdout(&o);
    assert!(
        out.contains(
            "the scene changed since its golden was made: file ../assets/plane/plane-normal.png changed (sha256 "
        ),
        "{out}{}",
        stderr(&o)
    );
    // --update changed rewrites it, recording the new hash; then it is the same scene.
    let o = regress(&["--update", "changed"]);
    assert_eq!(o.status.code(), Some(0), "{}{}", stdout(&o), stderr(&o));
    let o = regress(&[]);
    assert_eq!(o.status.code(), Some(0));
    assert!(!stdout(&o).contains("changed since"), "{}", stdout(&o));
}
