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

#[test]
fn sweep_varies_a_normal_map_s_scale_and_the_mesh_file() {
    let (_dir, root) = project();
    let o = bumpmap_in(
        &root,
        &[
            "sweep",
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
            "sweep/",
        ],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let mut csv = csv::Reader::from_path(root.join("sweep/sweep.csv")).unwrap();
    let header = csv.headers().unwrap().clone();
    let column = |name: &str| header.iter().position(|h| h == name).unwrap_or_else(|| panic!("{name} in {header:?}"));
    let rows: Vec<csv::StringRecord> = csv.records().map(Result::unwrap).collect();
    assert_eq!(rows.len(), 6, "3 scales × 2 files");
    let (scale, path) = (column("bump.scale"), column("mesh.path"));
    let metrics: Vec<usize> = header.iter().enumerate().filter(|(_, h)| h.contains("_vs_")).map(|(i, _)| i).collect();
    let mean = |row: &csv::StringRecord, pair: &str| row[column(&format!("{pair}.mean_abs"))].parse::<f64>().unwrap();
    // Measured on lavapipe at 64×64: surface-local 3.688, 4.360, 3.960 levels from
    // the reference at scales 0.5, 1, 2; eye 0.255, 0.262, 0.276 (the map's
    // normals steeper, the 8-bit rounding floor a little further).
    let expected = [("0.5", 3.688, 0.255), ("1", 4.360, 0.262), ("2", 3.960, 0.276)];
    for (pair, (value, surface_local, eye)) in rows.chunks(2).zip(expected) {
        let [gltf, glb] = [&pair[0], &pair[1]];
        assert_eq!((&gltf[scale], &glb[scale]), (value, value));
        assert_eq!((&gltf[path], &glb[path]), ("../assets/plane/plane.gltf", "../assets/plane/plane.glb"));
        // The .gltf and the .glb are one mesh and one map: every metric the same.
        for &m in &metrics {
            assert_eq!(gltf[m], glb[m], "scale {value}: {}", &header[m]);
        }
        assert!((mean(gltf, "surface_local_vs_reference") - surface_local).abs() < 0.05, "{gltf:?}");
        assert!((mean(gltf, "eye_vs_reference") - eye).abs() < 0.01, "{gltf:?}");
    }
}

#[test]
fn more_bad_files_are_exit_2_naming_the_file_and_what_is_wrong() {
    let (_dir, root) = project();
    let scene = "scenes/normal-mapped-plane.toml";
    let plane = |name: &str| format!("scenes/../assets/plane/{name}");
    let write = |name: &str, bytes: &[u8]| std::fs::write(root.join("assets/plane").join(name), bytes).unwrap();
    let obj = |name: &str| ["mesh.shape=obj".to_string(), format!("mesh.path=../assets/plane/{name}")];
    // A format bumpmap does not read, named by the key that asked for it.
    write("model.fbx", b"Kaydara FBX Binary");
    let set = obj("model.fbx");
    let e = render_fails(&root, scene, &[&set[0], &set[1]]);
    assert!(
        e.contains("mesh.path = \"../assets/plane/model.fbx\": a mesh of shape = \"obj\" is a file ending in .obj"),
        "{e}"
    );
    // OBJ: an index out of range, a position that is not a number, a cut last line.
    let uvs = "v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 0 1\n";
    for (name, text, wrong) in [
        (
            "range.obj",
            format!("{uvs}f 1/1 2/2 4/3\n"),
            "line 7, position of face corner \"4/3\": index 4 is out of range (there are 3 vertices)",
        ),
        (
            "nan.obj",
            uvs.replace("v 1 0 0", "v 1 nan 0") + "f 1/1 2/2 3/3\n",
            "line 2: position of vertex 2 is not finite: [1, NaN, 0]",
        ),
        (
            "cut.obj",
            format!("{uvs}f 1/1 2/2 3/"),
            "invalid OBJ: line 7: some face corners have texture coordinates (vt) and others not (face corner \"3/\")",
        ),
    ] {
        write(name, text.as_bytes());
        let set = obj(name);
        let e = render_fails(&root, scene, &[&set[0], &set[1]]);
        assert!(e.contains(&format!("{}: {wrong}", plane(name))), "{e}");
    }
    // glTF: an accessor reading past its buffer view.
    let mut gltf: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(root.join("assets/plane/plane.gltf")).unwrap()).unwrap();
    let normal = gltf["meshes"][0]["primitives"][0]["attributes"]["NORMAL"].as_u64().unwrap() as usize;
    gltf["accessors"][normal]["byteOffset"] = serde_json::json!(12);
    write("oob.gltf", gltf.to_string().as_bytes());
    let e = render_fails(&root, scene, &["mesh.path=../assets/plane/oob.gltf"]);
    assert!(
        e.contains(&format!(
            "{}: out of bounds: accessor {normal} (mesh 0 \"plane\" primitive 0 (node 0 \"plane\") NORMAL) reads bytes 12..312 of bufferView",
            plane("oob.gltf")
        )),
        "{e}"
    );
    // A PNG cut in half.
    let png = std::fs::read(root.join("assets/plane/plane-normal.png")).unwrap();
    write("cut.png", &png[..png.len() / 2]);
    let e = render_fails(&root, scene, &["bump.image=../assets/plane/cut.png"]);
    assert!(e.contains(&format!("{}: invalid PNG: unexpected end of file", plane("cut.png"))), "{e}");
}

/// A 4×4 normal map of four colours, as RGB or as a palette PNG.
fn four_colour_map(palette: bool) -> Vec<u8> {
    let colours: [[u8; 3]; 4] = [[128, 128, 255], [200, 128, 230], [128, 60, 230], [90, 170, 240]];
    let index = |x: usize, y: usize| (x / 2 + 2 * (y / 2)) as u8;
    let mut bytes = Vec::new();
    let mut encoder = png::Encoder::new(&mut bytes, 4, 4);
    if palette {
        encoder.set_color(png::ColorType::Indexed);
        encoder.set_palette(colours.concat());
        let data: Vec<u8> = (0..16).map(|i| index(i % 4, i / 4)).collect();
        encoder.write_header().unwrap().write_image_data(&data).unwrap();
    } else {
        encoder.set_color(png::ColorType::Rgb);
        let data: Vec<u8> = (0..16).flat_map(|i| colours[index(i % 4, i / 4) as usize]).collect();
        encoder.write_header().unwrap().write_image_data(&data).unwrap();
    }
    bytes
}

#[test]
fn a_palette_map_renders_as_its_rgb_twin_and_missing_normals_are_generated_with_a_log_line() {
    let (_dir, root) = project();
    std::fs::write(root.join("assets/plane/rgb.png"), four_colour_map(false)).unwrap();
    std::fs::write(root.join("assets/plane/palette.png"), four_colour_map(true)).unwrap();
    let render = |image: &str, out: &str| {
        let o = bumpmap_in(
            &root,
            &[
                "render",
                "scenes/normal-mapped-plane.toml",
                SMALL[0],
                SMALL[1],
                SMALL[2],
                SMALL[3],
                "--set",
                &format!("bump.image=../assets/plane/{image}"),
                "-o",
                out,
            ],
        );
        assert!(o.status.success(), "{image}: {}", stderr(&o));
        std::fs::read(root.join(out)).unwrap()
    };
    // The palette is expanded to the RGB it stands for: the same pixels, byte for byte.
    let (rgb, palette) = (render("rgb.png", "rgb-out.png"), render("palette.png", "palette-out.png"));
    let decode = |png: &[u8]| image::load_from_memory(png).unwrap().to_rgba8().into_raw();
    assert_eq!(decode(&rgb), decode(&palette));
    // An OBJ with texture coordinates and no normals: generated, and said so.
    let quad = "v -1 -1 0\nv 1 -1 0\nv 1 1 0\nv -1 1 0\nvt 0 1\nvt 1 1\nvt 1 0\nvt 0 0\n";
    std::fs::write(root.join("assets/plane/bare.obj"), format!("{quad}f 1/1 2/2 3/3\nf 1/1 3/3 4/4\n")).unwrap();
    std::fs::write(
        root.join("assets/plane/normals.obj"),
        format!("{quad}vn 0 0 1\nf 1/1/1 2/2/1 3/3/1\nf 1/1/1 3/3/1 4/4/1\n"),
    )
    .unwrap();
    let render_obj = |name: &str| {
        let o = common::command(&[
            "render",
            "scenes/normal-mapped-plane.toml",
            SMALL[0],
            SMALL[1],
            SMALL[2],
            SMALL[3],
            "--set",
            "mesh.shape=obj",
            "--set",
            &format!("mesh.path=../assets/plane/{name}.obj"),
            "--set",
            "bump.image=../assets/plane/plane-normal.png",
            "-o",
            &format!("{name}.png"),
        ])
        .current_dir(&root)
        .env("RUST_LOG", "bumpmap::asset=info")
        .output()
        .unwrap();
        assert!(o.status.success(), "{}", stderr(&o));
        (stderr(&o), std::fs::read(root.join(format!("{name}.png"))).unwrap())
    };
    let (log, generated) = render_obj("bare");
    assert!(
        log.contains(
            "scenes/../assets/plane/bare.obj: object \"unnamed_object\" has no normals: generated area- and angle-weighted ones"
        ),
        "{log}"
    );
    // A flat quad's generated normals are the file's (0, 0, 1): the same pixels.
    let (log, given) = render_obj("normals");
    assert!(!log.contains("has no normals"), "{log}");
    assert_eq!(decode(&generated), decode(&given));
}
