//! The command line as a user meets it: exit codes, files written, error messages.

use crate::common;
use common::{bumpmap, bumpmap_in, command, files_in, stderr, stdout};
use std::path::Path;
use std::process::Command;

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
        [
            "bumpmap-manifest.json",
            "default-surface-local-0000.png",
            "default-surface-local-0001.png",
            "default-surface-local-0002.png"
        ]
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
    assert!(text.contains("(chosen): llvmpipe (LLVM") && text.contains("type: cpu"), "{text}");
}

#[test]
fn info_lists_swiftshader_found_in_chromium_and_lavapipe_stays_the_default() {
    let o = bumpmap(&["info"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = stdout(&o);
    assert!(
        text.contains(
            "drivers: the loader's own, and /usr/lib/chromium/vk_swiftshader_icd.json (added to VK_ADD_DRIVER_FILES)"
        ),
        "{text}"
    );
    assert!(text.contains(": SwiftShader Device (Subzero)\n"), "{text}");
    assert!(
        text.contains("identity swiftshader (--device swiftshader, driver-specific goldens NAME.swiftshader.png)"),
        "{text}"
    );
    assert_eq!(text.matches("(chosen)").count(), 1, "{text}");
    assert!(text.contains("(chosen): llvmpipe (LLVM 15.0.6, 256 bits)\n"), "{text}");
    // By name, each driver is chosen: by its identity, its alias, or part of the device name.
    for (device, chosen) in [
        ("swiftshader", "SwiftShader Device (Subzero)"),
        ("SwiftShader", "SwiftShader Device (Subzero)"),
        ("subzero", "SwiftShader Device (Subzero)"),
        ("llvmpipe", "llvmpipe (LLVM 15.0.6, 256 bits)"),
        ("lavapipe", "llvmpipe (LLVM 15.0.6, 256 bits)"),
    ] {
        let o = bumpmap(&["--device", device, "info"]);
        assert!(o.status.success(), "--device {device}: {}", stderr(&o));
        assert!(stdout(&o).contains(&format!("(chosen): {chosen}\n")), "--device {device}: {}", stdout(&o));
    }
}

#[test]
fn a_known_device_has_the_loader_open_its_drivers_alone_and_every_driver_when_that_finds_nothing() {
    let lvp = "/usr/share/vulkan/icd.d/lvp_icd.x86_64.json";
    let chromium = "/usr/lib/chromium/vk_swiftshader_icd.json";
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("a.png");
    let out = out.to_str().unwrap();
    // RUST_LOG=info: gpu::drivers says what the loader was told, the context which device it uses.
    let render = |device: &[&str], env: &[(&str, &str)]| {
        let mut args = device.to_vec();
        args.extend(["render", "--set", "width=16", "--set", "height=16", "-o", out]);
        let mut c = command(&args);
        c.env("RUST_LOG", "info");
        for (k, v) in env {
            c.env(k, v);
        }
        let o = c.output().unwrap();
        assert!(o.status.success(), "{device:?} {env:?}: {}", stderr(&o));
        stderr(&o)
    };
    let log = render(&[], &[]);
    assert!(log.contains(&format!("VK_DRIVER_FILES = [\"{lvp}\"] (the drivers asked for alone)")), "{log}");
    assert!(log.contains("using device 0 \"llvmpipe (LLVM"), "{log}");
    let log = render(&["--device", "swiftshader"], &[]);
    assert!(log.contains(&format!("VK_DRIVER_FILES = [\"{lvp}\", \"{chromium}\"]")), "{log}");
    assert!(log.contains("\"SwiftShader Device (Subzero)\""), "{log}");
    // An index is into the full enumeration: every driver, SwiftShader added.
    let log = render(&["--device", "1"], &[]);
    assert!(!log.contains("asked for alone") && log.contains(&format!("VK_ADD_DRIVER_FILES += [\"{chromium}\"]")), "{log}");
    // lavapipe filtered out by the loader: nothing from its manifest alone, so every driver.
    let log = render(&[], &[("VK_LOADER_DRIVERS_DISABLE", "*lvp*")]);
    assert!(log.contains("alone; trying every installed driver"), "{log}");
    assert!(log.contains("using device 0 \"SwiftShader Device (Subzero)\""), "{log}");
}

#[test]
fn drivers_the_user_chose_are_left_alone_and_then_swiftshader_is_refused_saying_why() {
    let lvp = "/usr/share/vulkan/icd.d/lvp_icd.x86_64.json";
    let o = command(&["info"]).env("VK_DRIVER_FILES", lvp).output().unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stdout(&o).contains(&format!("drivers: VK_DRIVER_FILES={lvp} (bumpmap adds none)")), "{}", stdout(&o));
    assert!(!stdout(&o).contains("SwiftShader"), "{}", stdout(&o));
    let o = command(&["--device", "swiftshader", "info"]).env("VK_DRIVER_FILES", lvp).output().unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains(&format!(
            "no SwiftShader device (swiftshader): VK_DRIVER_FILES={lvp} chooses the drivers the Vulkan loader uses; \
             available: 0: \"llvmpipe (LLVM 15.0.6, 256 bits)\"; unset VK_DRIVER_FILES"
        )),
        "{}",
        stderr(&o)
    );
    // The user's own extra drivers are kept, SwiftShader's manifest added after them.
    let o = command(&["info"]).env("VK_ADD_DRIVER_FILES", "/nonexistent/extra_icd.json").output().unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stdout(&o).contains("SwiftShader Device (Subzero)"), "{}", stdout(&o));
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
        stderr(&o).contains("no Vulkan device matches --device \"no-such-gpu\"; available: 0: \"SwiftShader Device (Subzero)\", 1: \"llvmpipe"),
        "{}",
        stderr(&o)
    );
}

fn no_temporaries_in(dir: &Path) {
    let tmp: Vec<String> = files_in(dir).into_iter().filter(|n| n.ends_with(".tmp")).collect();
    assert!(tmp.is_empty(), "temporary files left: {tmp:?}");
}

const SMALL: [&str; 4] = ["--set", "width=16", "--set", "height=16"];

#[test]
fn dash_o_that_is_neither_a_png_file_nor_a_folder_is_an_error() {
    let dir = tempfile::tempdir().unwrap();
    for (bad, says) in [
        ("a.jpg", "every image is written as PNG; give a file name ending in .png, e.g. -o a.png"),
        ("out", "not a .png file name, a folder or a pattern"),
        ("picture.PNG.old", "every image is written as PNG; give a file name ending in .png, e.g. -o picture.PNG.png"),
    ] {
        let o = bumpmap_in(dir.path(), &["render", "-o", bad]);
        assert_eq!(o.status.code(), Some(2), "{bad}");
        assert!(stderr(&o).contains(&format!("-o {bad}: {says}")), "{}", stderr(&o));
    }
    assert!(files_in(dir.path()).is_empty(), "nothing was created: {:?}", files_in(dir.path()));
    // An existing folder without a trailing slash is a folder.
    std::fs::create_dir(dir.path().join("existing")).unwrap();
    let o = bumpmap_in(dir.path(), &["render", SMALL[0], SMALL[1], SMALL[2], SMALL[3], "-o", "existing"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(files_in(&dir.path().join("existing")), ["default-surface-local.png"]);
}

#[test]
fn images_are_written_as_rgb_since_alpha_is_only_coverage() {
    let dir = tempfile::tempdir().unwrap();
    let o = bumpmap_in(dir.path(), &["render", SMALL[0], SMALL[1], SMALL[2], SMALL[3], "-o", "x.png"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(image::open(dir.path().join("x.png")).unwrap().color(), image::ColorType::Rgb8);
}

#[test]
fn negative_option_values_are_values_not_flags() {
    let dir = tempfile::tempdir().unwrap();
    let o =
        bumpmap_in(dir.path(), &["render", "--time", "-0.25", SMALL[0], SMALL[1], SMALL[2], SMALL[3], "-o", "t.png"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let o = bumpmap_in(dir.path(), &["render", "--device", "-1", "-o", "d.png"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("no Vulkan device matches --device \"-1\""), "{}", stderr(&o));
    assert_eq!(files_in(dir.path()), ["t.png"]);
}

#[test]
fn every_error_exits_2_and_usage_errors_too() {
    let dir = tempfile::tempdir().unwrap();
    for args in [
        &["render", "--no-such-flag", "-o", "x.png"][..],
        &["render"][..],
        &["render", "--frames", "0", "-o", "out/"][..],
        &["bench", "--frames", "0"][..],
        &["render", "--in-flight", "9", "-o", "x.png"][..],
        &["render", "--set", "bump.period=1e-300", "-o", "x.png"][..],
        &["--gpu-timeout", "0", "info"][..],
    ] {
        let o = bumpmap_in(dir.path(), args);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
    }
    assert!(files_in(dir.path()).is_empty(), "{:?}", files_in(dir.path()));
    let o = bumpmap_in(dir.path(), &["render", "--set", "bump.period=1e-300", "-o", "x.png"]);
    assert!(
        stderr(&o).contains("--set bump.period=1e-300: bump.period = 1e-300 is out of range: must be in [1e-4, 10000]"),
        "{}",
        stderr(&o)
    );
    let o = bumpmap_in(dir.path(), &["bench", "--frames", "0"]);
    assert!(stderr(&o).contains("invalid value '0' for '--frames <N>': 0 is not in 1..=1000000"), "{}", stderr(&o));
}

#[test]
fn numeric_flags_are_refused_while_parsing_with_their_range() {
    let dir = tempfile::tempdir().unwrap();
    // The same flag has the same range in every subcommand that takes it.
    for (args, message) in [
        (&["render", "-o", "x.png", "--encode-threads", "0"][..], "'--encode-threads <N>': 0 is not in 1..=256"),
        (&["job", "job.toml", "--encode-threads", "257"][..], "'--encode-threads <N>': 257 is not in 1..=256"),
        (&["bench", "--job", "--encode-threads", "0"][..], "'--encode-threads <N>': 0 is not in 1..=256"),
        (&["render", "-o", "x.png", "--in-flight", "0"][..], "'--in-flight <N>': 0 is not in 1..=8"),
        (&["job", "job.toml", "--in-flight", "9"][..], "'--in-flight <N>': 9 is not in 1..=8"),
        (&["bench", "--in-flight", "nine"][..], "'--in-flight <N>': expected a whole number in 1..=8"),
        (&["bench", "--job", "--png-level", "10"][..], "'--png-level <0-9>': 10 is not in 0..=9"),
        (&["bench", "--size", "16385"][..], "'--size <PIXELS>': 16385 is not in 1..=16384"),
        (&["render", "-o", "out/", "--frames", "2", "--fps", "0"][..], "'--fps <FPS>': 0 is not in (0, 10000]"),
        (&["render", "-o", "x.png", "--time", "2e9"][..], "'--time <TIME>': 2e9 is not in [-1e9, 1e9]"),
        (&["--gpu-timeout", "0", "info"][..], "'--gpu-timeout <SECONDS>': 0 is not in (0, 1e9]"),
    ] {
        let o = bumpmap_in(dir.path(), args);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
        assert!(stderr(&o).starts_with("bumpmap: error: invalid value '"), "{args:?}: {}", stderr(&o));
        assert!(stderr(&o).contains(message), "{args:?}: {}", stderr(&o));
    }
    assert!(files_in(dir.path()).is_empty(), "{:?}", files_in(dir.path()));
}

#[test]
fn one_frame_may_go_to_one_png_file() {
    let dir = tempfile::tempdir().unwrap();
    let o =
        bumpmap_in(dir.path(), &["render", "--frames", "1", SMALL[0], SMALL[1], SMALL[2], SMALL[3], "-o", "one.png"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(files_in(dir.path()), ["one.png"]);
    let o = bumpmap_in(dir.path(), &["render", "--frames", "2", "-o", "two.png"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("two.png: 2 images are written") && stderr(&o).contains("give a folder"),
        "{}",
        stderr(&o)
    );
}

#[test]
fn time_given_twice_is_an_error_and_time_needs_a_moving_pattern() {
    let dir = tempfile::tempdir().unwrap();
    let o = bumpmap_in(dir.path(), &["render", "--time", "0.5", "--set", "bump.time=0.25", "-o", "x.png"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("--time and --set bump.time both set the animation time"), "{}", stderr(&o));
    let o = bumpmap_in(
        dir.path(),
        &["render", concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/sphere.toml"), "--time", "0.5", "-o", "x.png"],
    );
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("--time 0.5: bump.pattern = \"orange-book\" does not move with time"),
        "{}",
        stderr(&o)
    );
    let help = bumpmap_in(dir.path(), &["render", "--help"]);
    assert!(String::from_utf8_lossy(&help.stdout).contains("giving both is an error"));
}

#[test]
fn an_override_may_switch_the_projection_of_a_perspective_scene() {
    let dir = tempfile::tempdir().unwrap();
    let o = bumpmap_in(
        dir.path(),
        &["render", "--set", "camera.projection=orthographic", SMALL[0], SMALL[1], SMALL[2], SMALL[3], "-o", "o.png"],
    );
    assert!(o.status.success(), "{}", stderr(&o));
}

#[test]
fn a_scene_that_covers_no_pixel_renders_with_a_warning() {
    let dir = tempfile::tempdir().unwrap();
    let o = bumpmap_in(
        dir.path(),
        &["render", "--set", "model.translate=[0,0,10]", SMALL[0], SMALL[1], SMALL[2], SMALL[3], "-o", "e.png"],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains("the surface covers no pixel of the image"), "{}", stderr(&o));
}

#[test]
fn validate_info_fails_without_the_layer_so_ci_can_pre_check() {
    let o = Command::new(env!("CARGO_BIN_EXE_bumpmap"))
        .args(["--validate", "info"])
        .env("VK_LAYER_PATH", "/nonexistent")
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("VK_LAYER_KHRONOS_validation is not installed"), "{}", stderr(&o));
    assert!(bumpmap(&["info"]).status.success());
}

#[test]
fn an_unknown_device_has_one_wording_everywhere() {
    let info = bumpmap(&["--device", "nvidia", "info"]);
    let render = bumpmap(&["--device", "nvidia", "render", "-o", "never.png"]);
    let bench = bumpmap(&["--device", "nvidia", "bench", "--size", "8", "--frames", "1"]);
    let wording =
        "no Vulkan device matches --device \"nvidia\"; available: 0: \"SwiftShader Device (Subzero)\", 1: \"llvmpipe";
    for o in [&info, &render, &bench] {
        assert_eq!(o.status.code(), Some(2));
        assert!(stderr(o).contains(wording), "{}", stderr(o));
    }
}

#[test]
fn scene_prints_the_resolved_scene_as_toml_that_parses_back() {
    let o = bumpmap(&["scene", "scenes/torus.toml", "--set", "mesh.shape=sphere", "--set", "model.scale=2"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(text.contains("shape = \"sphere\"\nradius = 1.0\nsegments = [48, 24]"), "{text}");
    assert!(text.contains("scale = [2.0, 2.0, 2.0]"), "{text}");
    let back = bumpmap::scene::Scene::parse(&text, "printed", &[]).unwrap();
    assert_eq!(back.to_toml(), text);
}

#[test]
fn bench_takes_overrides_and_prints_json() {
    let o = bumpmap(&["bench", "--size", "16", "--frames", "1", "--set", "mesh.subdivisions=2", "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let report: serde_json::Value = serde_json::from_slice(&o.stdout).expect("one JSON object");
    assert_eq!(report["rows"].as_array().unwrap().len(), 3);
    let throughput = report["throughput"].as_array().unwrap();
    let in_flight: Vec<u64> = throughput.iter().map(|t| t["frames_in_flight"].as_u64().unwrap()).collect();
    assert_eq!(in_flight, [1, 2]);
    assert_eq!(throughput[0]["frames"], 120);
    assert!(throughput.iter().all(|t| t["frames_per_second"].as_f64().unwrap() > 0.0));
}

#[test]
fn bench_job_reports_the_job_rate_against_the_cpu_bound_limit_it_measured() {
    let o = bumpmap(&["bench", "--job", "--size", "16", "--frames", "6", "--encode-threads", "2", "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let r: serde_json::Value = serde_json::from_slice(&o.stdout).expect("one JSON object");
    let f = |key: &str| r[key].as_f64().unwrap_or_else(|| panic!("{key} in {r}"));
    assert_eq!((f("frames"), f("width"), f("height"), f("encode_threads")), (6.0, 16.0, 16.0, 2.0));
    // More than a PNG's signature, IHDR and IEND alone (8 + 25 + 12 bytes).
    assert!(f("png_bytes") > 45.0, "{r}");
    for key in ["render_wall_ms", "render_cpu_ms", "encode_wall_ms", "encode_cpu_ms", "job_fps", "job_seconds"] {
        assert!(f(key) > 0.0, "{key} in {r}");
    }
    let limit = f("cores") * 1e3 / (f("render_cpu_ms") + f("encode_cpu_ms"));
    assert!((f("limit_fps") - limit).abs() <= 1e-9 * limit, "{r}");
    assert!((f("of_limit") - f("job_fps") / f("limit_fps")).abs() <= 1e-12, "{r}");
}

#[test]
fn a_lost_device_ends_the_command_naming_the_frame_and_leaves_complete_files() {
    let dir = tempfile::tempdir().unwrap();
    let o = Command::new(env!("CARGO_BIN_EXE_bumpmap"))
        .args(["render", "--frames", "4", SMALL[0], SMALL[1], SMALL[2], SMALL[3], "-o", "out/"])
        .current_dir(dir.path())
        .env("BUMPMAP_INJECT_DEVICE_LOST", "2")
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("device was lost in vkWaitForFences while frame 2 (surface-local)"), "{}", stderr(&o));
    let out = dir.path().join("out");
    assert_eq!(
        files_in(&out),
        ["bumpmap-manifest.json", "default-surface-local-0000.png", "default-surface-local-0001.png"]
    );
    for f in files_in(&out).iter().filter(|f| f.ends_with(".png")) {
        image::open(out.join(f)).expect("complete PNG");
    }
}

#[test]
fn a_frame_past_the_gpu_timeout_is_an_error_naming_it() {
    // Frame 0 hangs (an injected fault: its fence is never signalled), so the wait
    // runs into --gpu-timeout however fast the device is.
    let dir = tempfile::tempdir().unwrap();
    let o = Command::new(env!("CARGO_BIN_EXE_bumpmap"))
        .args(["--gpu-timeout", "1e-9", "render", concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/torus.toml")])
        .args([SMALL[0], SMALL[1], SMALL[2], SMALL[3], "-o", "t.png"])
        .current_dir(dir.path())
        .env("BUMPMAP_INJECT_HANG", "0")
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("frame 0 (surface-local) did not finish within 1ns; the device may be hung or overloaded (raise --gpu-timeout)"),
        "{}",
        stderr(&o)
    );
    assert!(files_in(dir.path()).is_empty());
}

/// Spawns a long animation, waits until `frames` PNGs exist, sends `signals`.
fn interrupt_an_animation(signals: &[&str]) -> (tempfile::TempDir, std::process::ExitStatus, String) {
    let dir = tempfile::tempdir().unwrap();
    let mut child = Command::new(env!("CARGO_BIN_EXE_bumpmap"))
        .args(["render", "--frames", "10000", "--set", "width=256", "--set", "height=256", "-o", "out/"])
        .current_dir(dir.path())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let out = dir.path().join("out");
    let start = std::time::Instant::now();
    while !(out.exists() && files_in(&out).iter().filter(|n| n.ends_with(".png")).count() >= 3) {
        assert!(start.elapsed().as_secs() < 60, "no frames written");
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    for signal in signals {
        Command::new("kill").args([*signal, &child.id().to_string()]).status().unwrap();
    }
    let start = std::time::Instant::now();
    let status = loop {
        if let Some(status) = child.try_wait().unwrap() {
            break status;
        }
        assert!(start.elapsed().as_secs() < 30, "bumpmap did not stop after {signals:?}");
        std::thread::sleep(std::time::Duration::from_millis(20));
    };
    let mut err = String::new();
    std::io::Read::read_to_string(&mut child.stderr.take().unwrap(), &mut err).unwrap();
    (dir, status, err)
}

#[test]
fn sigterm_finishes_the_file_being_written_and_leaves_no_temporary_file() {
    let (dir, status, err) = interrupt_an_animation(&["-TERM"]);
    assert_eq!(status.code(), Some(143), "{err}");
    assert!(err.contains("interrupted by SIGTERM") && err.contains("rerun the command"), "{err}");
    let out = dir.path().join("out");
    no_temporaries_in(&out);
    for f in files_in(&out).iter().filter(|f| f.ends_with(".png")) {
        image::open(out.join(f)).unwrap_or_else(|e| panic!("{f}: {e}"));
    }
}

#[test]
fn a_second_signal_stops_at_once_and_still_leaves_no_temporary_file() {
    let (dir, status, err) = interrupt_an_animation(&["-INT", "-INT"]);
    assert_eq!(status.code(), Some(130), "{err}");
    no_temporaries_in(&dir.path().join("out"));
}

#[test]
fn a_suite_scene_with_its_regress_table_renders_like_any_scene() {
    // The [regress] table holds `bumpmap regress` tolerances; render leaves it alone.
    let dir = tempfile::tempdir().unwrap();
    let scene = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/golden/sphere-ripple-planar-directional.toml");
    assert!(std::fs::read_to_string(scene).unwrap().contains("[regress]"));
    let o = bumpmap_in(dir.path(), &["render", scene, "-o", "s.png"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let golden = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/golden/sphere-ripple-planar-directional.png");
    assert_eq!(image::open(dir.path().join("s.png")).unwrap().to_rgb8(), image::open(golden).unwrap().to_rgb8());
}
