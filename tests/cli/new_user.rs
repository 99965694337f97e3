//! The defects a new user hit (issue 15, defects 5 to 16): each test failed before
//! its fix, with the message quoted in its comment.

use crate::common;
use common::{bumpmap_in, files_in, stderr, stdout};
use std::path::Path;

/// A tiny render: 8×8 keeps each run to the device's start-up.
const TINY: [&str; 4] = ["--set", "width=8", "--set", "height=8"];

fn run_in(dir: &Path, args: &[&str]) -> std::process::Output {
    let mut all: Vec<&str> = args.to_vec();
    all.extend(TINY);
    bumpmap_in(dir, &all)
}

/// The one line of an error, after `bumpmap: error: `; fails on exit codes other than 2.
fn error(o: &std::process::Output) -> String {
    assert_eq!(o.status.code(), Some(2), "{}{}", stdout(o), stderr(o));
    let err = stderr(o);
    let line = err.lines().find_map(|l| l.strip_prefix("bumpmap: error: "));
    line.unwrap_or_else(|| panic!("no `bumpmap: error:` line: {err}")).to_string()
}

#[test]
fn defect_5_a_convention_chosen_twice_is_refused_and_a_varied_one_named_once() {
    let dir = tempfile::tempdir().unwrap();
    // Was: "output pattern {scene}-{convention}-{convention}.png gives two images one file name, …".
    let e = error(&run_in(
        dir.path(),
        &["render", "--convention", "eye", "--vary", "convention=eye,surface-local", "-o", "d/"],
    ));
    assert_eq!(e, "--convention and --vary convention both choose the convention; give one of them");
    // Was: default-eye-eye.png and default-surface-local-surface-local.png.
    let o = run_in(dir.path(), &["render", "--vary", "convention=eye,surface-local", "-o", "e/"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(
        files_in(&dir.path().join("e")),
        ["bumpmap-manifest.json", "default-eye.png", "default-surface-local.png"]
    );
}

#[test]
fn defect_6_time_and_a_varied_time_are_refused_as_time_and_a_set_time_are() {
    let dir = tempfile::tempdir().unwrap();
    let ripple = ["--set", "bump.pattern=\"ripple-radial\""];
    let vary = ["render", "--time", "0.3", "--vary", "bump.time=0.1,0.2", "-o", "t/", ripple[0], ripple[1]];
    // Was: exit 0, two frames at times 0.1 and 0.2, --time ignored.
    assert_eq!(
        error(&run_in(dir.path(), &vary)),
        "--time and --vary bump.time both set the animation time; give one of them"
    );
    assert!(!dir.path().join("t").exists());
    let set = ["render", "--time", "0.3", "--set", "bump.time=0.1", "-o", "t.png", ripple[0], ripple[1]];
    assert_eq!(
        error(&run_in(dir.path(), &set)),
        "--time and --set bump.time both set the animation time; give one of them"
    );
}

#[test]
fn defect_7_a_value_given_twice_is_an_error_naming_it() {
    let dir = tempfile::tempdir().unwrap();
    // Was (render): "… their values look alike in a file name; put something between the
    // placeholders"; and sweep computed the point twice, exit 0.
    let want =
        "--vary mesh.subdivisions=2,4,2: mesh.subdivisions=2 is given twice (values 1 and 3); give each value once";
    let render = run_in(dir.path(), &["render", "--vary", "mesh.subdivisions=2,4,2", "-o", "r/"]);
    assert_eq!(error(&render), want);
    let sweep = run_in(dir.path(), &["sweep", "--vary", "mesh.subdivisions=2,4,2", "-o", "s"]);
    assert_eq!(error(&sweep), want);
    assert_eq!(files_in(dir.path()), Vec::<String>::new());
}

#[test]
fn defect_8_a_vary_error_says_its_cause_once() {
    let dir = tempfile::tempdir().unwrap();
    // Was: "--vary mesh.subdivison=2,4: --set mesh.subdivison=2: unknown key … tangents:
    // --set mesh.subdivison=2: unknown key … tangents" (the cause twice).
    let e = error(&run_in(dir.path(), &["sweep", "--vary", "mesh.subdivison=2,4", "-o", "s"]));
    assert_eq!(e.matches("unknown key mesh.subdivison").count(), 1, "{e}");
    assert!(e.starts_with("--vary mesh.subdivison=2,4: ") && e.contains("did you mean mesh.subdivisions?"), "{e}");
    // Was: "--vary: --vary width=3: width is varied twice".
    let e = error(&run_in(dir.path(), &["sweep", "--vary", "width=4,6", "--vary", "width=3", "-o", "s"]));
    assert_eq!(e, "--vary width=3: width is varied twice");
}

#[test]
fn defect_9_output_advice_proposes_what_works() {
    let dir = tempfile::tempdir().unwrap();
    // Was: "… a folder name ending in / (e.g. -o /), or a pattern (e.g. -o '/{frame:04}.png')".
    let e = error(&run_in(dir.path(), &["render", "-o", ""]));
    assert!(e.starts_with("-o is empty: ") && !e.contains("-o /") && !e.contains("'/"), "{e}");
    // Was: "(e.g. -o a.jpg/)" and "(e.g. -o 'a.jpg/{frame:04}.png')".
    let e = error(&run_in(dir.path(), &["render", "-o", "a.jpg"]));
    assert_eq!(e, "-o a.jpg: every image is written as PNG; give a file name ending in .png, e.g. -o a.png");
    // Was: "give a folder, e.g. out/, or a pattern, e.g. 'out/{frame:04}.png'", and that
    // pattern then failed: two images, one name.
    let e = error(&run_in(dir.path(), &["render", "--convention", "both", "-o", "x.png"]));
    assert_eq!(
        e,
        "x.png: 2 images are written (both conventions, frames or a grid); give a folder, e.g. x/, or a pattern, e.g. \
         'x/{scene}-{convention}.png'"
    );
    let o = run_in(dir.path(), &["render", "--convention", "both", "-o", "x/{scene}-{convention}.png"]);
    assert!(o.status.success(), "the advice works: {}", stderr(&o));
    assert_eq!(files_in(&dir.path().join("x")), ["default-eye.png", "default-surface-local.png"]);
}

#[test]
fn defect_10_diff_and_apng_write_png_only_under_png_names() {
    let dir = tempfile::tempdir().unwrap();
    let o = run_in(dir.path(), &["render", "-o", "a.png"]);
    assert!(o.status.success(), "{}", stderr(&o));
    // Was: exit 0 with a PNG named out.jpg.
    let e = error(&bumpmap_in(dir.path(), &["diff", "a.png", "a.png", "-o", "out.jpg"]));
    assert_eq!(e, "-o out.jpg: the diff image is written as PNG; give a file name ending in .png, e.g. -o out.png");
    // Was: exit 0 with an animated PNG named ap2.gif.
    let e = error(&run_in(dir.path(), &["render", "--frames", "2", "-o", "fr/", "--apng", "ap2.gif"]));
    assert_eq!(
        e,
        "--apng ap2.gif: the animation is written as PNG; give a file name ending in .png, e.g. --apng ap2.png"
    );
    assert_eq!(files_in(dir.path()), ["a.png"]);
}

#[test]
fn defect_11_a_job_that_is_a_folder_or_missing_is_named_a_job_file() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::create_dir(dir.path().join("SOMEFOLDER")).unwrap();
    // Was: "SOMEFOLDER: cannot read the scene file: cannot read the job file: Is a directory (os error 21)".
    let e = error(&bumpmap_in(dir.path(), &["job", "SOMEFOLDER"]));
    assert_eq!(e, "SOMEFOLDER: a folder, not a job file; give the .toml file");
    let e = error(&bumpmap_in(dir.path(), &["job", "missing.toml"]));
    assert_eq!(e, "missing.toml: cannot read the job file: No such file or directory (os error 2)");
    let e = error(&bumpmap_in(dir.path(), &["render", "missing.toml", "-o", "m.png"]));
    assert_eq!(e, "missing.toml: cannot read the scene file: No such file or directory (os error 2)");
}

#[test]
fn defect_13_an_interrupted_one_off_render_does_not_speak_of_resuming() {
    let dir = tempfile::tempdir().unwrap();
    // 4096² on lavapipe with validation: about 2 s, far longer than the wait below.
    let child = common::command(&["render", "-o", "big.png", "--set", "width=4096", "--set", "height=4096"])
        .current_dir(dir.path())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(std::time::Duration::from_millis(700));
    std::process::Command::new("kill").args(["-INT", &child.id().to_string()]).status().unwrap();
    let o = child.wait_with_output().unwrap();
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(130), "{err}");
    // Was: "interrupted by SIGINT: 1 of the 1 frames of this run are done, each complete;
    // rerun the command to resume: the frames done are skipped".
    assert!(!err.contains("resume") && !err.contains("frames of this run"), "{err}");
    let written = dir.path().join("big.png").exists();
    let want = if written { "big.png was written, complete" } else { "big.png was not written" };
    // Stopped between steps it says so itself; in the middle of the frame (a hard
    // stop) it says it stopped at once, and the same.
    assert!(err.contains("interrupted by SIGINT: ") && err.contains(want), "{err}");
    assert!(files_in(dir.path()).iter().all(|f| f == "big.png"), "no temporary file: {:?}", files_in(dir.path()));
}

#[test]
fn defect_14_a_rendered_png_copied_into_a_suite_is_its_scenes_golden() {
    let dir = tempfile::tempdir().unwrap();
    let suite = dir.path().join("suite");
    std::fs::create_dir(&suite).unwrap();
    let scene = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/default.toml")).unwrap();
    std::fs::write(suite.join("small.toml"), scene).unwrap();
    let o = bumpmap_in(dir.path(), &["render", "suite/small.toml", "-o", "small.png"]);
    assert!(o.status.success(), "{}", stderr(&o));
    std::fs::copy(dir.path().join("small.png"), suite.join("small.png")).unwrap();
    // Was: the golden "records no scene" (frames wrote bumpmap-scene-sha256, goldens
    // bumpmap:scene-sha256). Now one key: the render is a passing, current golden.
    let o = bumpmap_in(dir.path(), &["regress", "suite", "--out", "out"]);
    let out = stdout(&o);
    assert!(o.status.success(), "{out}{}", stderr(&o));
    assert!(out.contains("1 scene: 1 passed") || out.contains("1 scenes: 1 passed"), "{out}");
    assert!(!out.contains("records no scene") && !out.contains("earlier version"), "{out}");
}

#[test]
fn defect_16_diff_counts_percent_of_the_compared_pixels_and_reports_the_window_it_used() {
    let dir = tempfile::tempdir().unwrap();
    let (w, h) = (10, 4);
    let a = image::RgbaImage::from_pixel(w, h, image::Rgba([0, 0, 0, 255]));
    let mut b = a.clone();
    // 4 pixels differ, in the left half; the mask ignores the right half (20 pixels).
    for y in 0..4 {
        b.put_pixel(1, y, image::Rgba([255, 255, 255, 255]));
    }
    let mut mask = image::RgbaImage::from_pixel(w, h, image::Rgba([0, 0, 0, 255]));
    for x in 5..10 {
        for y in 0..4 {
            mask.put_pixel(x, y, image::Rgba([255, 255, 255, 255]));
        }
    }
    for (name, img) in [("a.png", &a), ("b.png", &b), ("m.png", &mask)] {
        img.save(dir.path().join(name)).unwrap();
    }
    let o = bumpmap_in(dir.path(), &["diff", "a.png", "b.png", "--ignore-mask", "m.png", "--window", "100"]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    // Was: "4 of 40 pixels mismatched (10.00%)" and "in a 100x100 window".
    assert!(stdout(&o).contains("4 of 20 pixels mismatched (20.00%)"), "{}", stdout(&o));
    assert!(stdout(&o).contains("20 ignored, at most 4 in a 4x4 window"), "{}", stdout(&o));
    let o = bumpmap_in(dir.path(), &["diff", "a.png", "b.png", "--ignore-mask", "m.png", "--window", "100", "--json"]);
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    // Was: "window": 100.
    assert_eq!((v["window"].as_u64(), v["window_max"].as_u64(), v["compared"].as_u64()), (Some(4), Some(4), Some(20)));
}

#[test]
fn defect_15_device_options_belong_to_the_commands_that_use_a_device() {
    let dir = tempfile::tempdir().unwrap();
    // Was: accepted, and did nothing (exit 0 / the diff's own error).
    for args in [&["reference", "--device", "xyz", "-o", "r.png"][..], &["diff", "--validate", "a.png", "b.png"]] {
        let o = bumpmap_in(dir.path(), args);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
        let option = args[1];
        assert!(
            stderr(&o).starts_with(&format!("bumpmap: error: unexpected argument '{option}' found")),
            "{}",
            stderr(&o)
        );
    }
    // Given before the subcommand (the older form), the same.
    let e = error(&bumpmap_in(dir.path(), &["--device", "xyz", "reference", "-o", "r.png"]));
    assert!(e.starts_with("--device applies to the commands that use a device (render, "), "{e}");
    assert!(files_in(dir.path()).is_empty());
    // Under their own heading in the help of the commands that take them, and only there.
    let help = |command: &str| stdout(&bumpmap_in(dir.path(), &[command, "--help"]));
    for command in ["render", "compare", "job", "sweep", "info", "bench", "regress", "serve"] {
        let help = help(command);
        let device = help.split("\nDevice:\n").nth(1).unwrap_or_else(|| panic!("{command}: no Device heading: {help}"));
        assert!(["--device", "--validate", "--gpu-timeout"].iter().all(|o| device.contains(o)), "{command}: {help}");
    }
    for command in ["reference", "bake", "scene", "diff"] {
        assert!(!help(command).contains("--device") && !help(command).contains("Device:"), "{command}");
    }
    assert!(!stdout(&bumpmap_in(dir.path(), &["--help"])).contains("--device"));
}

#[test]
fn defect_15_messages_have_one_prefix_right_plurals_and_name_what_chose_the_device() {
    let dir = tempfile::tempdir().unwrap();
    // Was: "error: unexpected argument '-1' found\n\n  tip: to pass '-1' as a value, use '-- -1'",
    // which would pass -1 as the scene file.
    let o = run_in(dir.path(), &["render", "-o", "q.png", "-1"]);
    assert_eq!(o.status.code(), Some(2));
    let err = stderr(&o);
    assert!(err.starts_with("bumpmap: error: unexpected argument '-1' found"), "{err}");
    assert!(!err.contains("tip: to pass") && !err.contains("'-- -1'"), "{err}");
    assert!(err.lines().all(|l| !l.starts_with("error:")), "one prefix: {err}");
    // Was: "[2026-…Z WARN  bumpmap::cli::reference] the surface covers no pixel …".
    let o = run_in(dir.path(), &["reference", "-o", "r.png", "--set", "model.translate=[0,0,100]"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(
        stderr(&o),
        "bumpmap: warning: the surface covers no pixel of the image: the reference is background only (check camera \
         and model)\n"
    );
    // Was: "1 points; wrote s".
    let o = run_in(dir.path(), &["sweep", "--vary", "mesh.subdivisions=4", "-o", "s"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stdout(&o).ends_with("1 point; wrote s\n"), "{}", stdout(&o));
    // Was: no Vulkan device matches --device "xyz", with no --device given.
    let o = common::command(&["render", "-o", "z.png"]).current_dir(dir.path()).env("BUMPMAP_DEVICE", "xyz").output();
    let e = error(&o.unwrap());
    assert!(e.starts_with("no Vulkan device matches BUMPMAP_DEVICE=\"xyz\"; available: "), "{e}");
    let e = error(&bumpmap_in(dir.path(), &["render", "--device", "xyz", "-o", "z.png"]));
    assert!(e.starts_with("no Vulkan device matches --device \"xyz\"; available: "), "{e}");
}

#[test]
fn defect_15_a_job_file_given_to_render_and_a_scene_given_to_job_hint_at_the_other_command() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::copy(concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/default.toml"), dir.path().join("s.toml")).unwrap();
    std::fs::write(dir.path().join("job.toml"), "scene = \"s.toml\"\nframes = 3\noutput = \"o/\"\n").unwrap();
    // Was: "job.toml:1: unknown key scene; the top level takes width, …" and nothing more.
    let e = error(&bumpmap_in(dir.path(), &["render", "job.toml", "-o", "a.png"]));
    assert!(e.starts_with("job.toml:1: unknown key scene"), "{e}");
    assert!(e.ends_with("; job.toml looks like a job file (it has scene): run it with `bumpmap job job.toml`"), "{e}");
    // Was: "s.toml: missing key scene: a scene file path (relative to the job file) or a [scene] table".
    let e = error(&bumpmap_in(dir.path(), &["job", "s.toml"]));
    assert!(e.contains("s.toml looks like a scene file") && e.contains("`bumpmap render s.toml -o OUT.png`"), "{e}");
    assert_eq!(files_in(dir.path()), ["job.toml", "s.toml"]);
}

#[test]
fn defect_15_regress_says_each_thing_once_and_counts_in_words() {
    let dir = tempfile::tempdir().unwrap();
    let suite = dir.path().join("suite");
    std::fs::create_dir(&suite).unwrap();
    let scene = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/default.toml")).unwrap();
    let scene = scene.replace("width = 512\nheight = 512", "width = 16\nheight = 16");
    std::fs::write(suite.join("one.toml"), scene).unwrap();
    // Was: "--out is inside the suite suite: …".
    let e = error(&bumpmap_in(dir.path(), &["regress", "suite", "--out", "suite/out"]));
    assert!(e.contains("--out is inside the suite folder (suite): "), "{e}");
    // Was: "1 scenes", "hint: 1 golden(s) missing" and "wrote   one: wrote suite/one.png".
    let o = bumpmap_in(dir.path(), &["regress", "suite", "--out", "out"]);
    let out = stdout(&o);
    assert_eq!(o.status.code(), Some(1), "{out}");
    assert!(out.contains(": 1 scene on ") && out.contains("1 scene: 0 passed, 0 failed, 1 missing golden"), "{out}");
    assert!(out.contains("hint: 1 golden missing;") && !out.contains("(s)"), "{out}");
    let o = bumpmap_in(dir.path(), &["regress", "suite", "--out", "out", "--update", "missing"]);
    let out = stdout(&o);
    assert!(o.status.success(), "{out}");
    assert!(out.contains("UPDATED one: wrote ") && !out.contains("wrote   one"), "{out}");
}
