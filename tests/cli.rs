//! The command line as a user meets it: exit codes, files written, error messages.

use std::path::Path;
use std::process::{Command, Output};

fn bumpmap(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_bumpmap")).args(args).env("BUMPMAP_VALIDATE", "1").output().expect("run bumpmap")
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn files_in(dir: &Path) -> Vec<String> {
    let mut names: Vec<String> =
        std::fs::read_dir(dir).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
    names.sort();
    names
}

#[test]
fn render_both_conventions_of_the_built_in_scene_into_a_folder() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out/");
    let o = bumpmap(&[
        "render",
        "--convention",
        "both",
        "--set",
        "width=48",
        "--set",
        "height=32",
        "-o",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(files_in(&out), ["default-eye.png", "default-surface-local.png"]);
    let img = image::open(out.join("default-eye.png")).unwrap();
    assert_eq!((img.width(), img.height()), (48, 32));
}

#[test]
fn render_one_png_with_a_convention_override() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("ob.png");
    let o = bumpmap(&["render", "scenes/orange-book-bumps.toml", "--convention", "eye", "-o", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(image::open(&out).unwrap().width(), 100);
}

#[test]
fn animation_writes_numbered_frames() {
    let dir = tempfile::tempdir().unwrap();
    let o = bumpmap(&[
        "render",
        "scenes/default.toml",
        "--frames",
        "3",
        "--fps",
        "12",
        "--set",
        "width=16",
        "--set",
        "height=16",
        "-o",
        dir.path().to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(
        files_in(dir.path()),
        ["default-surface-local-0000.png", "default-surface-local-0001.png", "default-surface-local-0002.png"]
    );
    let a = image::open(dir.path().join("default-surface-local-0000.png")).unwrap();
    let b = image::open(dir.path().join("default-surface-local-0001.png")).unwrap();
    assert_ne!(a, b, "the ripple moves between frames");
}

#[test]
fn a_scene_error_names_key_and_line_and_exits_nonzero() {
    let dir = tempfile::tempdir().unwrap();
    let scene = dir.path().join("bad.toml");
    std::fs::write(
        &scene,
        "[mesh]\nshape = \"plane\"\n[bump]\npattern = \"ripple-planar\"\nperiod = 0\n[shading]\nmodel = \"ads\"\n",
    )
    .unwrap();
    let out = dir.path().join("x.png");
    let o = bumpmap(&["render", scene.to_str().unwrap(), "-o", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    let e = stderr(&o);
    assert!(e.contains("bad.toml:5: bump.period = 0 is out of range: must be in [1e-4, 10000]"), "{e}");
    assert!(!out.exists());
}

#[test]
fn an_unwritable_output_is_an_error_and_leaves_no_file() {
    let dir = tempfile::tempdir().unwrap();
    let blocker = dir.path().join("file");
    std::fs::write(&blocker, b"not a folder").unwrap();
    let out = blocker.join("x.png");
    let o = bumpmap(&["render", "--set", "width=8", "--set", "height=8", "-o", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("cannot write"), "{}", stderr(&o));
    assert_eq!(files_in(dir.path()), ["file"]);
}

#[test]
fn two_images_into_one_png_path_is_refused() {
    let o = bumpmap(&["render", "--convention", "both", "-o", "x.png"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("give a folder"), "{}", stderr(&o));
}

#[test]
fn no_vulkan_driver_names_the_packages_to_install() {
    let o = Command::new(env!("CARGO_BIN_EXE_bumpmap"))
        .args(["render", "-o", "never.png"])
        .env("VK_DRIVER_FILES", "/nonexistent/icd.json")
        .env("VK_ICD_FILENAMES", "/nonexistent/icd.json")
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("apt-get install mesa-vulkan-drivers libvulkan1"), "{}", stderr(&o));
    assert!(!Path::new("never.png").exists());
}

#[test]
fn info_names_the_cpu_device_and_the_validation_layer() {
    let o = bumpmap(&["info"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(text.contains("validation layer VK_LAYER_KHRONOS_validation: installed"), "{text}");
    assert!(text.contains("device 0 (chosen): llvmpipe") && text.contains("type: cpu"), "{text}");
}

#[test]
fn bench_prints_both_conventions_the_floor_and_ratios() {
    let o = bumpmap(&["bench", "--size", "32", "--frames", "2"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = String::from_utf8_lossy(&o.stdout);
    for row in ["surface-local", "eye", "flat (floor)", "1.00x"] {
        assert!(text.contains(row), "{row} missing in:\n{text}");
    }
}

#[test]
fn an_unknown_device_lists_the_available_ones() {
    let o = bumpmap(&["render", "--device", "no-such-gpu", "-o", "never.png"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("no Vulkan device matches --device \"no-such-gpu\"; available: 0: \"llvmpipe"),
        "{}",
        stderr(&o)
    );
}
