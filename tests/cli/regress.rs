//! `bumpmap regress` as a CI job meets it: exit codes, what each update mode writes
//! (and what it leaves byte for byte), the CI variable, interrupted updates, the
//! messages of failures and errors, the artifacts, JUnit XML parsed back, and the
//! HTML report opened in headless Chromium. Renders run on lavapipe with the
//! validation layer required (`BUMPMAP_VALIDATE=1`).

use crate::common;
use bumpmap::png_io::Record;
use bumpmap::regress::calibrate::{local_defect, RealChange};
use bumpmap::regress::golden::{read_golden, write_golden};
use bumpmap::scene::Scene;
use common::{stderr, stdout};
use image::{Rgba, RgbaImage};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};

/// A small scene (48×32): a planar ripple on a plane under a point light.
/// `amplitude` changes the pixels; `far` changes the scene but not the pixels.
fn scene(amplitude: f64, far: f64, regress: &str) -> String {
    sized_scene(48, 32, amplitude, far, regress)
}

fn sized_scene(width: u32, height: u32, amplitude: f64, far: f64, regress: &str) -> String {
    format!(
        "width = {width}\nheight = {height}\nbackground = [0.05, 0.05, 0.07]\n\n[camera]\nfov_y_deg = 45.0\nfar = {far:?}\n\n\
         [model]\ntranslate = [0.0, -0.1, -2.6]\nrotate_deg = [-60.0, 0.0, 15.0]\n\n[mesh]\nshape = \"plane\"\n\
         subdivisions = 6\n\n[light]\nposition = [0.3, 0.3, -2.2]\n\n[bump]\npattern = \"ripple-planar\"\n\
         amplitude = {amplitude:?}\nperiod = 0.15\n\n[shading]\nmodel = \"ads\"\ncolor = [0.35, 0.55, 0.8]\n{regress}"
    )
}

fn plain_scene() -> String {
    scene(0.01, 20.0, "")
}

fn text(o: &Output) -> String {
    format!("stdout:\n{}\nstderr:\n{}", String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr))
}

/// A suite folder `suite/` and an output folder `out/` in one temporary folder.
struct Fixture {
    dir: tempfile::TempDir,
}

impl Fixture {
    fn new(scenes: &[(&str, String)]) -> Fixture {
        let dir = tempfile::tempdir().unwrap();
        std::fs::create_dir(dir.path().join("suite")).unwrap();
        let f = Fixture { dir };
        for (name, text) in scenes {
            f.write_scene(name, text);
        }
        f
    }

    fn suite(&self) -> PathBuf {
        self.dir.path().join("suite")
    }

    fn out(&self) -> PathBuf {
        self.dir.path().join("out")
    }

    fn s(&self) -> String {
        self.suite().display().to_string()
    }

    fn o(&self) -> String {
        self.out().display().to_string()
    }

    fn write_scene(&self, name: &str, text: &str) {
        std::fs::write(self.suite().join(format!("{name}.toml")), text).unwrap();
    }

    fn golden(&self, name: &str) -> PathBuf {
        self.suite().join(format!("{name}.png"))
    }

    /// `regress SUITE --out OUT` and more.
    fn regress(&self, more: &[&str], env: &[(&str, &str)]) -> Output {
        let (s, o) = (self.s(), self.o());
        let mut args = vec!["regress", s.as_str(), "--out", o.as_str()];
        args.extend_from_slice(more);
        common::command(&args).envs(env.iter().copied()).output().expect("run bumpmap")
    }

    /// Every file in the suite with its bytes.
    fn snapshot(&self) -> BTreeMap<String, Vec<u8>> {
        files(&self.suite())
    }
}

fn files(dir: &Path) -> BTreeMap<String, Vec<u8>> {
    let mut out = BTreeMap::new();
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.is_file() {
            out.insert(path.file_name().unwrap().to_string_lossy().into_owned(), std::fs::read(&path).unwrap());
        }
    }
    out
}

fn names(map: &BTreeMap<String, Vec<u8>>) -> Vec<&str> {
    map.keys().map(String::as_str).collect()
}

/// Rewrites a golden with `change` applied to its pixels, keeping its record: a
/// regression as a changed renderer would make it.
fn tamper(path: &Path, change: impl Fn(u32, u32, &mut Rgba<u8>)) {
    let golden = read_golden(path).unwrap().expect("a golden to tamper with");
    let mut image = golden.image;
    for (x, y, p) in image.enumerate_pixels_mut() {
        change(x, y, p);
    }
    write_golden(path, &image, &golden.meta).unwrap();
}

/// A 4×4 block at (10, 10) painted white.
fn paint_block(x: u32, y: u32, p: &mut Rgba<u8>) {
    if (10..14).contains(&x) && (10..14).contains(&y) {
        *p = Rgba([255, 255, 255, 255]);
    }
}

/// Writes every missing golden of `f` with `--update missing`.
fn make_goldens(f: &Fixture) {
    let o = f.regress(&["--update", "missing"], &[]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
}

#[test]
fn the_project_suite_passes_through_regress_with_a_junit_testcase_and_a_report_row_per_scene() {
    let dir = tempfile::tempdir().unwrap();
    let (out, junit, report) = (dir.path().join("out"), dir.path().join("junit.xml"), dir.path().join("report"));
    let start = std::time::Instant::now();
    let o = common::bumpmap(&[
        "regress",
        "tests/golden",
        "--out",
        out.to_str().unwrap(),
        "--junit",
        junit.to_str().unwrap(),
        "--report",
        report.to_str().unwrap(),
    ]);
    let took = start.elapsed();
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    let scenes: Vec<String> = std::fs::read_dir("tests/golden")
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml") && !p.ends_with("regress.toml"))
        .map(|p| p.file_stem().unwrap().to_string_lossy().into_owned())
        .collect();
    assert!(scenes.len() >= 12, "{} scenes", scenes.len());
    let xml = std::fs::read_to_string(&junit).unwrap();
    let doc = roxmltree::Document::parse(&xml).expect("well-formed JUnit XML");
    let cases: Vec<&str> =
        doc.descendants().filter(|n| n.has_tag_name("testcase")).map(|n| n.attribute("name").unwrap()).collect();
    assert_eq!(cases.len(), scenes.len());
    for name in &scenes {
        assert!(cases.contains(&name.as_str()), "no testcase for {name}");
    }
    assert_eq!(doc.descendants().filter(|n| n.has_tag_name("failure")).count(), 0);
    let html = std::fs::read_to_string(report.join("index.html")).unwrap();
    assert_eq!(html.matches("<article class=\"case passed\"").count(), scenes.len());
    // Only the summary: no artifact for a suite that passes.
    assert_eq!(names(&files(&out)), ["summary.txt"]);
    eprintln!("tests/golden: {} scenes through regress in {:.2} s", scenes.len(), took.as_secs_f64());
}

#[test]
fn the_project_suite_covers_every_pattern_mesh_model_light_and_convention_and_an_animation_frame() {
    let suite = bumpmap::regress::Suite::load(Path::new("tests/golden")).unwrap();
    let mut seen = std::collections::BTreeSet::new();
    for case in &suite.cases {
        let s = &case.scene;
        let mesh = s.mesh.shape();
        let light = match s.light {
            bumpmap::scene::Light::Point { .. } => "point",
            bumpmap::scene::Light::Directional { .. } => "directional",
        };
        seen.extend([
            format!("convention {}", s.convention.name()),
            format!("pattern {}", s.bump.name()),
            format!("mesh {mesh}"),
            format!("model {}", s.shading.model.name()),
            format!("light {light}"),
        ]);
        if s.bump.time().is_some_and(|t| t != 0.0) {
            seen.insert("a ripple at a nonzero time".into());
        }
        let (w, h) = (s.width, s.height);
        assert!((64..=160).contains(&w) && (64..=160).contains(&h), "{}: {w}x{h} is not small", case.name);
    }
    let want = [
        "convention surface-local",
        "convention eye",
        "pattern none",
        "pattern ripple-planar",
        "pattern ripple-radial",
        "pattern orange-book",
        "mesh plane",
        "mesh sphere",
        "mesh torus",
        "mesh gltf",
        "mesh obj",
        "pattern normal-map",
        "pattern height-map",
        "model ads",
        "model orange-book",
        "light point",
        "light directional",
        "a ripple at a nonzero time",
    ];
    for w in want {
        assert!(seen.contains(w), "the suite lacks {w}; it has {seen:?}");
    }
    assert!(suite.cases.len() >= 12);
    assert!(suite.orphans.is_empty(), "{:?}", suite.orphans);
}

#[test]
fn a_missing_golden_fails_with_exit_1_and_nothing_is_written_whether_ci_is_set_or_not() {
    for ci in [None, Some("true"), Some("false"), Some("0")] {
        let f = Fixture::new(&[("a", plain_scene()), ("b", plain_scene())]);
        let env: Vec<(&str, &str)> = ci.map(|v| ("CI", v)).into_iter().collect();
        let o = f.regress(&[], &env);
        assert_eq!(o.status.code(), Some(1), "CI={ci:?}\n{}", text(&o));
        assert_eq!(names(&f.snapshot()), ["a.toml", "b.toml"], "CI={ci:?}: nothing written into the suite");
        let out = stdout(&o);
        assert!(out.contains(&format!("MISSING a: no golden ({} does not exist)", f.golden("a").display())), "{out}");
        assert!(out.contains("2 scenes: 0 passed, 0 failed, 2 missing golden"), "{out}");
        // The render is kept, encoded as the golden would be.
        assert_eq!(names(&files(&f.out())), ["a-actual.png", "b-actual.png", "summary.txt"]);
        let ci_hint = "CI is set, and goldens are only written with an explicit --update";
        let local_hint = "nothing is written without --update";
        let is_ci = ci == Some("true");
        assert_eq!((out.contains(ci_hint), out.contains(local_hint)), (is_ci, !is_ci), "CI={ci:?}: {out}");
    }
}

#[test]
fn under_ci_an_explicit_update_still_writes_the_goldens() {
    let f = Fixture::new(&[("a", plain_scene())]);
    let o = f.regress(&["--update", "missing"], &[("CI", "true")]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    assert!(stdout(&o).contains(&format!("wrote {} (there was none)", f.golden("a").display())), "{}", text(&o));
    assert!(f.golden("a").exists());
    let again = f.regress(&[], &[("CI", "true")]);
    assert_eq!(again.status.code(), Some(0), "{}", text(&again));
}

/// A suite of five scenes in five states: `pass` (golden up to date), `fail` (golden
/// with a painted block), `missing` (none), `moved` (scene changed, same pixels),
/// `foreign` (a golden made by another tool, with no record: a render saved again
/// by the `image` crate).
fn five_states() -> Fixture {
    let f = Fixture::new(&[("pass", plain_scene()), ("fail", plain_scene()), ("moved", plain_scene())]);
    make_goldens(&f);
    tamper(&f.golden("fail"), paint_block);
    f.write_scene("moved", &scene(0.01, 30.0, ""));
    f.write_scene("foreign", &plain_scene());
    let scene = f.suite().join("foreign.toml");
    let o = common::bumpmap(&["render", scene.to_str().unwrap(), "-o", f.golden("foreign").to_str().unwrap()]);
    assert!(o.status.success(), "{}", text(&o));
    let pixels = image::open(f.golden("foreign")).unwrap().to_rgb8();
    pixels.save(f.golden("foreign")).unwrap();
    assert_eq!(read_golden(&f.golden("foreign")).unwrap().unwrap().meta, Record::default(), "no record");
    f.write_scene("missing", &plain_scene());
    f
}

#[test]
fn update_missing_writes_only_the_missing_golden() {
    let f = five_states();
    let before = f.snapshot();
    let o = f.regress(&["--update", "missing"], &[]);
    assert_eq!(o.status.code(), Some(1), "the failing golden still fails\n{}", text(&o));
    let after = f.snapshot();
    for (name, bytes) in &before {
        assert_eq!(&after[name], bytes, "{name} was not to be written");
    }
    assert_eq!(after.len(), before.len() + 1);
    let written = read_golden(&f.golden("missing")).unwrap().expect("written");
    assert!(written.meta.scene_sha256.is_some() && written.meta.device.is_some(), "{:?}", written.meta);
    let out = stdout(&o);
    assert!(out.contains("FAIL    fail: 16 pixels mismatched"), "{out}");
    assert!(out.contains("5 scenes: 3 passed, 1 failed, 0 missing golden, 1 written"), "{out}");
    // `moved` passes but its golden records the earlier scene (`foreign` records none).
    assert!(out.contains("hint: 1 golden passes but was made from an earlier version of its scene"), "{out}");
}

#[test]
fn update_changed_rewrites_the_failing_changed_and_unrecorded_goldens_and_leaves_the_passing_one() {
    let f = five_states();
    let before = f.snapshot();
    let o = f.regress(&["--update", "changed"], &[]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    let after = f.snapshot();
    assert_eq!(after["pass.png"], before["pass.png"], "a passing golden of an unchanged scene is left alone");
    for name in ["fail.png", "moved.png", "foreign.png"] {
        assert_ne!(after[name], before[name], "{name} is rewritten");
    }
    assert!(after.contains_key("missing.png"));
    let out = stdout(&o);
    for line in [
        "UPDATED fail: wrote",
        "(it failed: 16 pixels mismatched (1.04%), allowed 0 (threshold 0.1))",
        "(its scene changed); the scene changed since its golden was made: camera.far 20.0 → 30.0",
        "(it recorded no scene); the golden records no scene",
        "(there was none)",
        "5 scenes: 1 passed, 0 failed, 0 missing golden, 4 written",
    ] {
        assert!(out.contains(line), "missing {line:?} in\n{out}");
    }
    // Now every golden is up to date: a second run writes nothing.
    let o = f.regress(&["--update", "changed"], &[]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    assert_eq!(f.snapshot(), after);
    assert!(stdout(&o).contains("5 scenes: 5 passed, 0 failed, 0 missing golden, 0 written"), "{}", text(&o));
}

#[test]
fn update_all_rewrites_every_golden_that_would_change_even_an_unreadable_one() {
    let f = five_states();
    // Made on another device: it passes, and `changed` leaves it, but its record would change.
    let golden = read_golden(&f.golden("pass")).unwrap().unwrap();
    let meta = Record { device: Some("Imaginary GPU".into()), ..golden.meta.clone() };
    write_golden(&f.golden("pass"), &golden.image, &meta).unwrap();
    std::fs::write(f.golden("missing"), b"\x89PNG\r\n\x1a\ntruncated").unwrap();

    let o = f.regress(&[], &[]);
    assert_eq!(
        o.status.code(),
        Some(1),
        "an unreadable golden is an error of its scene without --update all\n{}",
        text(&o)
    );
    assert!(stdout(&o).contains("ERROR   missing: could not run: "), "{}", text(&o));

    let o = f.regress(&["--update", "all"], &[]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    let out = stdout(&o);
    assert!(out.contains("5 scenes: 0 passed, 0 failed, 0 missing golden, 5 written"), "{out}");
    assert!(out.contains("UPDATED pass: wrote") && out.contains("(--update all)"), "{out}");
    assert!(out.contains("(it was unreadable)"), "{out}");
    let pass = read_golden(&f.golden("pass")).unwrap().unwrap();
    assert_eq!(pass.image, golden.image, "same pixels, new record");
    assert_eq!(pass.meta, golden.meta);

    // Everything is now as --update all would write it: nothing changes.
    let before = f.snapshot();
    let o = f.regress(&["--update", "all"], &[]);
    assert!(stdout(&o).contains("5 passed, 0 failed, 0 missing golden, 0 written"), "{}", text(&o));
    assert_eq!(f.snapshot(), before);

    // Only --update all replaces an unreadable golden; --update changed leaves it
    // (an error of its scene) and the others, which need nothing.
    std::fs::write(f.golden("missing"), b"\x89PNG\r\n\x1a\ntruncated").unwrap();
    let before = f.snapshot();
    let o = f.regress(&["--update", "changed"], &[]);
    assert_eq!(o.status.code(), Some(1), "and with --update changed\n{}", text(&o));
    assert!(
        stdout(&o).contains("4 passed, 0 failed, 0 missing golden, 0 written, 1 error (could not run)"),
        "{}",
        text(&o)
    );
    assert_eq!(f.snapshot(), before);
}

#[test]
fn a_regression_exits_1_saying_which_bound_failed_by_how_much_with_the_three_artifacts() {
    let f = Fixture::new(&[("ok", plain_scene()), ("bad", plain_scene())]);
    make_goldens(&f);
    let o = f.regress(&[], &[]);
    assert_eq!(o.status.code(), Some(0), "all pass: exit 0\n{}", text(&o));
    assert_eq!(names(&files(&f.out())), ["summary.txt"]);

    tamper(&f.golden("bad"), paint_block);
    let o = f.regress(&[], &[]);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    let out = stdout(&o);
    // A 4x4 block of the 48x32 = 1536 pixels.
    assert!(out.contains("FAIL    bad: 16 pixels mismatched (1.04%), allowed 0 (threshold 0.1)\n"), "{out}");
    assert!(out.contains("ok      ok: passed: 0 pixels mismatched, allowed 0; max |Δ| 0 levels"), "{out}");
    let [actual, expected, diff] = bumpmap::regress::artifact_paths(&f.out(), "bad");
    assert!(
        out.contains(&format!("artifacts: {}, {}, {}", actual.display(), expected.display(), diff.display())),
        "{out}"
    );
    assert_eq!(names(&files(&f.out())), ["bad-actual.png", "bad-diff.png", "bad-expected.png", "summary.txt"]);
    assert_eq!(std::fs::read(&expected).unwrap(), std::fs::read(f.golden("bad")).unwrap(), "the golden as it is");
    let diff_image = image::open(&diff).unwrap().to_rgba8();
    let red = diff_image.pixels().filter(|p| p.0 == [255, 0, 0, 255]).count();
    assert_eq!((diff_image.dimensions(), red), ((48, 32), 16));
    let summary = std::fs::read_to_string(f.out().join("summary.txt")).unwrap();
    assert!(summary.contains("bad: 16 pixels mismatched (1.04%)") && summary.contains("2 scenes: 1 passed, 1 failed"));

    // Accepting the change is copying the actual artifact: it is the golden --update writes.
    std::fs::copy(&actual, f.golden("bad")).unwrap();
    let o = f.regress(&[], &[]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    // Artifacts of the earlier failure do not linger.
    assert_eq!(names(&files(&f.out())), ["summary.txt"]);
}

#[test]
fn max_abs_catches_a_change_below_the_threshold_and_the_budgets_loosen_each_bound() {
    let f = Fixture::new(&[("a", plain_scene())]);
    make_goldens(&f);
    // Every pixel 3 levels darker in red: far below pixelmatch's threshold.
    tamper(&f.golden("a"), |_, _, p| p[0] = if p[0] >= 3 { p[0] - 3 } else { p[0] + 3 });
    let o = f.regress(&[], &[]);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    assert!(stdout(&o).contains("FAIL    a: max |Δ| 3 levels within the threshold, allowed 2\n"), "{}", text(&o));
    f.write_scene("a", &scene(0.01, 20.0, "\n[regress]\nmax_abs = 3\n"));
    assert_eq!(f.regress(&[], &[]).status.code(), Some(0));

    // 16 mismatched pixels: a count or a share of the 1536 pixels allows them.
    make_goldens_again(&f);
    tamper(&f.golden("a"), paint_block);
    for (budget, code) in [("15", 1), ("16", 0), ("\"1%\"", 1), ("\"1.05%\"", 0)] {
        f.write_scene("a", &scene(0.01, 20.0, &format!("\n[regress]\nmax_mismatched = {budget}\n")));
        let o = f.regress(&[], &[]);
        assert_eq!(o.status.code(), Some(code), "max_mismatched = {budget}\n{}", text(&o));
    }
    // ... and so does a mask over the block, given in the suite file.
    f.write_scene("a", &plain_scene());
    let mask = RgbaImage::from_fn(48, 32, |x, y| {
        let inside = (9..15).contains(&x) && (9..15).contains(&y);
        if inside {
            Rgba([255, 255, 255, 255])
        } else {
            Rgba([0, 0, 0, 255])
        }
    });
    std::fs::create_dir(f.suite().join("masks")).unwrap();
    mask.save(f.suite().join("masks/a.png")).unwrap();
    std::fs::write(f.suite().join("regress.toml"), "[scenes.a]\nignore_mask = \"masks/a.png\"\n").unwrap();
    let junit = f.dir.path().join("j.xml");
    let o = f.regress(&["--junit", junit.to_str().unwrap()], &[]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    let xml = std::fs::read_to_string(&junit).unwrap();
    assert!(xml.contains("compared: 0 mismatched of 1500 (allowed 0), 0 anti-aliased excused, 36 ignored"), "{xml}");
}

/// Rewrites every golden of `f` from the renders, whatever they hold.
fn make_goldens_again(f: &Fixture) {
    let o = f.regress(&["--update", "all"], &[]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
}

#[test]
fn a_failure_says_when_the_golden_was_made_on_another_device_or_from_another_scene() {
    let f = Fixture::new(&[("a", plain_scene()), ("b", plain_scene())]);
    make_goldens(&f);
    let golden = read_golden(&f.golden("a")).unwrap().unwrap();
    let meta = Record {
        device: Some("Imaginary GPU 9000".into()),
        driver: Some("imaginary 1.2.3".into()),
        ..golden.meta.clone()
    };
    let mut image = golden.image.clone();
    image.enumerate_pixels_mut().for_each(|(x, y, p)| paint_block(x, y, p));
    write_golden(&f.golden("a"), &image, &meta).unwrap();
    f.write_scene("b", &scene(0.03, 20.0, ""));
    let o = f.regress(&[], &[]);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    let out = stdout(&o);
    let now = golden.meta.device.as_deref().unwrap();
    // Each device and driver named once (the driver's repeat of the device dropped).
    let a = format!(
        "FAIL    a: 16 pixels mismatched (1.04%), allowed 0 (threshold 0.1); the golden was made on \"Imaginary GPU \
         9000 · imaginary 1.2.3\", this render on \"{}\"",
        bumpmap::gpu::device_label(now, golden.meta.driver.as_deref().unwrap())
    );
    assert!(!out.contains("(llvmpipe "), "no nested device string: {out}");
    assert!(out.contains(&a), "want {a}\nin {out}");
    assert!(out.contains("; the scene changed since its golden was made: bump.amplitude 0.01 → 0.03\n"), "{out}");
    assert!(!out.lines().find(|l| l.contains(" b: ")).unwrap().contains("another"), "{out}");

    // On a pass the device is noted too, and the pass stands.
    write_golden(&f.golden("a"), &golden.image, &meta).unwrap();
    f.write_scene("b", &plain_scene());
    let o = f.regress(&[], &[]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    assert!(stdout(&o).contains("ok      a: passed: 0 pixels mismatched, allowed 0; max |Δ| 0 levels within the threshold, allowed 2; the golden was made on \"Imaginary GPU 9000 · imaginary 1.2.3\""), "{}", text(&o));
}

#[test]
fn a_corrupt_golden_or_a_bad_scene_is_an_error_of_its_scene_and_a_bad_suite_file_an_error_of_the_run() {
    let f = Fixture::new(&[("a", plain_scene()), ("ok", plain_scene())]);
    make_goldens(&f);
    std::fs::write(f.golden("a"), b"\x89PNG\r\n\x1a\nnot much more").unwrap();
    let o = f.regress(&[], &[]);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    let want =
        format!("ERROR   a: could not run: {}: not a readable golden image: invalid PNG", f.golden("a").display());
    assert!(stdout(&o).contains(&want), "{}", text(&o));
    assert!(stdout(&o).contains("ok      ok: passed"), "the other scene still gets its verdict\n{}", text(&o));
    let summary = std::fs::read_to_string(f.out().join("summary.txt")).unwrap();
    assert!(
        summary.ends_with("2 scenes: 1 passed, 0 failed, 0 missing golden, 1 error (could not run)\n"),
        "{summary}"
    );

    std::fs::write(f.golden("a"), "version https://git-lfs.github.com/spec/v1\noid sha256:0\nsize 1\n").unwrap();
    let o = f.regress(&[], &[]);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        stdout(&o).contains("a.png: a Git LFS pointer, not a PNG: fetch the goldens with `git lfs pull`"),
        "{}",
        text(&o)
    );
    std::fs::remove_file(f.golden("a")).unwrap();

    // (scene file, suite file, message, exit status): a scene's own problem is its
    // error (1); the suite file's is the run's (2).
    let cases = [
        (plain_scene().replace("period = 0.15", "period = 0"), None, "a.toml:23: bump.period = 0 is out of range", 1),
        (
            scene(0.01, 20.0, "\n[regress]\nthreshhold = 0.2\n"),
            None,
            "a.toml:30: unknown key regress.threshhold (did you mean regress.threshold?)",
            1,
        ),
        (
            plain_scene(),
            Some("[defaults]\nmax_abs = 300\n"),
            "regress.toml:2: defaults.max_abs = 300 is out of range: must be in 0..=255",
            2,
        ),
        (
            plain_scene(),
            Some("[scenes.b]\nmax_abs = 3\n"),
            "regress.toml:1: [scenes.b] names no scene of the suite (no b.toml)",
            2,
        ),
    ];
    for (scene_text, suite_file, want, code) in cases {
        f.write_scene("a", &scene_text);
        match suite_file {
            Some(t) => std::fs::write(f.suite().join("regress.toml"), t).unwrap(),
            None => drop(std::fs::remove_file(f.suite().join("regress.toml"))),
        }
        let o = f.regress(&[], &[]);
        assert_eq!(o.status.code(), Some(code), "{want}\n{}", text(&o));
        let said = if code == 1 { stdout(&o) } else { stderr(&o) };
        assert!(said.contains(want), "want {want}\n{}", text(&o));
        if code == 1 {
            assert!(stdout(&o).contains("ok      ok: passed"), "{}", text(&o));
        }
    }
    std::fs::remove_file(f.suite().join("regress.toml")).unwrap();
    std::fs::remove_file(f.suite().join("a.toml")).unwrap();
    std::fs::remove_file(f.suite().join("ok.toml")).unwrap();
    let o = f.regress(&[], &[]);
    assert_eq!(o.status.code(), Some(2), "an empty suite is not a pass");
    assert!(stderr(&o).contains("no scene files (NAME.toml) in the suite folder"), "{}", text(&o));
}

/// A scene naming a mesh file that is not there.
fn scene_with_missing_asset() -> String {
    plain_scene().replace("shape = \"plane\"\nsubdivisions = 6", "shape = \"obj\"\npath = \"gone.obj\"")
}

#[test]
fn one_run_names_every_broken_scene_in_the_summary_junit_and_report_and_removes_stale_outputs_first() {
    // Before this, the first bad file stopped the run with exit 2, no verdicts and
    // no outputs, and an earlier run's summary.txt stayed in --out.
    let f = Fixture::new(&[("good", plain_scene()), ("corrupt", plain_scene()), ("fails", plain_scene())]);
    make_goldens(&f);
    std::fs::write(f.golden("corrupt"), b"\x89PNG\r\n\x1a\ntruncated").unwrap();
    tamper(&f.golden("fails"), paint_block);
    f.write_scene("badscene", &plain_scene().replace("width = 48", "width = -1"));
    std::fs::write(f.golden("badscene"), b"not a png either").unwrap();
    f.write_scene("badmask", &scene(0.01, 20.0, "\n[regress]\nignore_mask = \"mask.png\"\n"));
    RgbaImage::new(4, 4).save(f.suite().join("mask.png")).unwrap();
    f.write_scene("noasset", &scene_with_missing_asset());
    let (junit, report) = (f.dir.path().join("ci/junit.xml"), f.dir.path().join("report"));
    std::fs::create_dir_all(f.out()).unwrap();
    std::fs::create_dir_all(&report).unwrap();
    std::fs::create_dir_all(junit.parent().unwrap()).unwrap();
    for stale in [f.out().join("summary.txt"), junit.clone(), report.join("index.html")] {
        std::fs::write(stale, "stale, from an earlier run").unwrap();
    }
    let before = f.snapshot();
    let o = f.regress(&["--junit", junit.to_str().unwrap(), "--report", report.to_str().unwrap()], &[]);
    assert_eq!(o.status.code(), Some(1), "scene errors exit 1, as failures do\n{}", text(&o));
    assert_eq!(f.snapshot(), before, "nothing written into the suite");
    let out = stdout(&o);
    let errors = [
        ("badmask", "mask.png: 4x4 but the scene is 48x32".to_owned()),
        ("badscene", "badscene.toml:1: width = -1".to_owned()),
        ("badscene", format!("{}: not a readable golden image", f.golden("badscene").display())),
        ("corrupt", format!("{}: not a readable golden image", f.golden("corrupt").display())),
        ("noasset", "gone.obj: cannot read".to_owned()),
    ];
    for (name, want) in &errors {
        let line = out
            .lines()
            .find(|l| l.starts_with(&format!("ERROR   {name}: could not run: ")))
            .unwrap_or_else(|| panic!("{name}\n{out}"));
        assert!(line.contains(want.as_str()), "{name}: want {want}\n{line}");
    }
    assert!(out.contains("ok      good: passed"), "{out}");
    assert!(out.contains("FAIL    fails: 16 pixels mismatched"), "{out}");
    let totals = "6 scenes: 1 passed, 1 failed, 0 missing golden, 4 errors (could not run)";
    assert!(out.contains(totals), "{out}");

    let summary = std::fs::read_to_string(f.out().join("summary.txt")).unwrap();
    assert!(!summary.contains("stale"), "{summary}");
    let names: Vec<&str> = summary.lines().skip(1).filter_map(|l| l.split_once(':')).map(|(n, _)| n).collect();
    assert_eq!(
        names,
        ["badmask", "badscene", "corrupt", "fails", "good", "noasset", "6 scenes"],
        "name order\n{summary}"
    );
    for (_, want) in &errors {
        assert!(summary.contains(want.as_str()), "{want}\n{summary}");
    }

    let xml = std::fs::read_to_string(&junit).unwrap();
    let doc = roxmltree::Document::parse(&xml).expect("well-formed XML");
    let root = doc.root_element();
    assert_eq!(
        (root.attribute("tests"), root.attribute("failures"), root.attribute("errors")),
        (Some("6"), Some("1"), Some("4"))
    );
    let mut kinds = BTreeMap::new();
    for case in doc.descendants().filter(|n| n.has_tag_name("testcase")) {
        let kind = case.children().find(|n| n.has_tag_name("error") || n.has_tag_name("failure"));
        let kind =
            kind.map_or("passed".to_owned(), |n| format!("{} {}", n.tag_name().name(), n.attribute("type").unwrap()));
        kinds.insert(case.attribute("name").unwrap().to_owned(), kind);
    }
    let want: BTreeMap<String, String> = [
        ("badmask", "error could not run"),
        ("badscene", "error could not run"),
        ("corrupt", "error could not run"),
        ("fails", "failure regression"),
        ("good", "passed"),
        ("noasset", "error could not run"),
    ]
    .into_iter()
    .map(|(a, b)| (a.to_owned(), b.to_owned()))
    .collect();
    assert_eq!(kinds, want);

    let html = std::fs::read_to_string(report.join("index.html")).unwrap();
    assert_eq!(html.matches("data-status=\"error\"").count(), 4, "a row per broken scene");
    assert!(html.contains("<span class=\"chip error\">4 could not run</span>"), "a chip counting them");
    assert!(html.contains("Could not run <span class=\"count\">4</span>"));
    let dom = chromium_dom(&report.join("index.html"));
    assert!(dom.contains("data-images=\"loaded "), "the page loads whole in Chromium");

    // Fixed, the rerun passes and leaves no artifact of the errors behind.
    std::fs::remove_file(f.golden("badscene")).unwrap();
    for name in ["badscene", "badmask", "noasset"] {
        std::fs::remove_file(f.suite().join(format!("{name}.toml"))).unwrap();
    }
    std::fs::remove_file(f.golden("corrupt")).unwrap();
    std::fs::remove_file(f.suite().join("mask.png")).unwrap();
    let o = f.regress(&["--update", "changed"], &[]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    assert_eq!(common::files_in(&f.out()), ["summary.txt"], "the failures' artifacts of the last run are gone");
}

#[test]
fn colliding_or_unwritable_outputs_are_refused_before_anything_is_rendered() {
    let f = Fixture::new(&[("a", plain_scene())]);
    let o = f.regress(&["--junit", f.out().join("summary.txt").to_str().unwrap()], &[]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    let want = format!(
        "{}: --junit would overwrite the summary that --out writes there",
        f.out().join("summary.txt").display()
    );
    assert!(stderr(&o).contains(&want), "{}", text(&o));
    assert!(!stdout(&o).contains("scenes on"), "refused before the device is opened\n{}", text(&o));
    // Another spelling of the same file is the same file.
    let report = f.dir.path().join("report");
    let spelled = format!("{}/../report/./index.html", f.o());
    let o = f.regress(&["--report", report.to_str().unwrap(), "--junit", &spelled], &[]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(stderr(&o).contains("--junit would overwrite the report page that --report writes there"), "{}", text(&o));
    let o = f.regress(&["--junit", f.o().as_str()], &[]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(stderr(&o).contains("--junit is a folder; give a file path"), "{}", text(&o));

    // A read-only file system (root ignores permission bits, so a read-only mount).
    let ro = common::Tmpfs::new(&f.dir.path().join("ro"), "size=1m,ro");
    for option in ["--out", "--report", "--junit"] {
        let path = ro.path.join("x");
        let (s, p) = (f.s(), path.display().to_string());
        let o = if option == "--out" {
            common::bumpmap(&["regress", s.as_str(), "--out", p.as_str()])
        } else {
            f.regress(&[option, p.as_str()], &[])
        };
        assert_eq!(o.status.code(), Some(2), "{option}\n{}", text(&o));
        let e = stderr(&o);
        assert!(
            e.contains(&format!("bumpmap: error: {option} ")) && e.contains("Read-only file system"),
            "{option}\n{e}"
        );
        assert!(!stdout(&o).contains("scenes on"), "{option}: refused before any render\n{}", text(&o));
    }
    // A path through a file.
    std::fs::write(f.dir.path().join("file"), "").unwrap();
    let o = f.regress(&["--report", f.dir.path().join("file/report").to_str().unwrap()], &[]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(stderr(&o).contains("cannot create the folder"), "{}", text(&o));
}

#[test]
fn artifacts_never_go_into_the_suite_and_no_driver_is_an_error() {
    let f = Fixture::new(&[("a", plain_scene())]);
    for (option, path) in [("--out", "out"), ("--report", "report"), ("--junit", "j.xml")] {
        let inside = f.suite().join(path);
        let (s, i) = (f.s(), inside.display().to_string());
        let o = common::bumpmap(&["regress", s.as_str(), option, i.as_str()]);
        assert_eq!(o.status.code(), Some(2), "{option}\n{}", text(&o));
        assert!(stderr(&o).contains(&format!("{i}: {option} is inside the suite")), "{}", text(&o));
    }
    assert_eq!(names(&f.snapshot()), ["a.toml"]);
    let o = Command::new(env!("CARGO_BIN_EXE_bumpmap"))
        .args(["regress", f.s().as_str(), "--out", f.o().as_str()])
        .env("VK_DRIVER_FILES", "/nonexistent/icd.json")
        .env("VK_ICD_FILENAMES", "/nonexistent/icd.json")
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(stderr(&o).contains("mesa-vulkan-drivers"), "{}", text(&o));
}

#[test]
fn a_golden_is_what_render_writes_with_its_record_and_diff_agrees_with_regress() {
    let f = Fixture::new(&[("a", plain_scene())]);
    make_goldens(&f);
    let rendered = f.dir.path().join("render.png");
    let scene_path = f.suite().join("a.toml");
    assert!(common::bumpmap(&["render", scene_path.to_str().unwrap(), "-o", rendered.to_str().unwrap()])
        .status
        .success());
    let golden = read_golden(&f.golden("a")).unwrap().unwrap();
    assert_eq!(golden.image, bumpmap::png_io::read_rgba(&rendered).unwrap(), "the same pixels");
    let scene = bumpmap::scene::Scene::load(&scene_path, &[]).unwrap();
    assert_eq!(golden.meta.scene_sha256, Some(bumpmap::scene::SceneIdentity::of(&scene).hex()));
    assert_eq!(golden.meta.scene, Some(scene.to_toml()));
    assert!(golden.meta.device.as_deref().is_some_and(|d| d.starts_with("llvmpipe")), "{:?}", golden.meta);
    assert!(golden.meta.driver.as_deref().is_some_and(|d| d.contains("Mesa")), "{:?}", golden.meta);
    let o = common::bumpmap(&["diff", f.golden("a").to_str().unwrap(), rendered.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
}

#[test]
fn a_frame_of_render_copied_into_a_suite_is_a_golden_that_records_its_scene() {
    let f = Fixture::new(&[("a", plain_scene())]);
    let scene_path = f.suite().join("a.toml");
    let frame = f.dir.path().join("frame.png");
    let o = common::bumpmap(&["render", scene_path.to_str().unwrap(), "-o", frame.to_str().unwrap()]);
    assert!(o.status.success(), "{}", text(&o));
    std::fs::copy(&frame, f.golden("a")).unwrap();
    let scene = bumpmap::scene::Scene::load(&scene_path, &[]).unwrap();
    let golden = read_golden(&f.golden("a")).unwrap().unwrap();
    assert_eq!(golden.meta.scene_sha256, Some(bumpmap::scene::SceneIdentity::of(&scene).hex()));
    assert!(golden.meta.device.as_deref().is_some_and(|d| d.starts_with("llvmpipe")), "{:?}", golden.meta);

    let o = f.regress(&[], &[]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    let out = stdout(&o);
    assert!(out.contains("ok      a: "), "{out}");
    assert!(!out.contains("records no scene") && !out.contains("scene changed"), "{out}");
    // Recognized: `--update changed` has nothing to rewrite.
    let before = f.snapshot();
    let o = f.regress(&["--update", "changed"], &[]);
    assert!(stdout(&o).contains("1 scene: 1 passed, 0 failed, 0 missing golden, 0 written"), "{}", text(&o));
    assert_eq!(f.snapshot(), before);
}

#[test]
fn junit_parses_back_with_one_testcase_per_scene_and_a_failure_for_each_failed_or_missing_one() {
    let f = Fixture::new(&[("pass", plain_scene()), ("fail", plain_scene())]);
    make_goldens(&f);
    tamper(&f.golden("fail"), paint_block);
    f.write_scene("missing", &plain_scene());
    let junit = f.dir.path().join("ci/junit.xml");
    let o = f.regress(&["--junit", junit.to_str().unwrap()], &[]);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    let xml = std::fs::read_to_string(&junit).unwrap();
    let doc = roxmltree::Document::parse(&xml).expect("well-formed XML");
    let root = doc.root_element();
    assert_eq!(root.tag_name().name(), "testsuites");
    assert_eq!(
        (root.attribute("tests"), root.attribute("failures"), root.attribute("errors")),
        (Some("3"), Some("2"), Some("0"))
    );
    let suite = root.children().find(|n| n.has_tag_name("testsuite")).unwrap();
    let props: BTreeMap<&str, &str> = suite
        .descendants()
        .filter(|n| n.has_tag_name("property"))
        .map(|n| (n.attribute("name").unwrap(), n.attribute("value").unwrap()))
        .collect();
    assert!(props["device"].starts_with("llvmpipe") && props["driver"].contains("Mesa"), "{props:?}");
    let system_out = suite.children().find(|n| n.has_tag_name("system-out")).and_then(|n| n.text()).unwrap();
    assert!(system_out.starts_with("device: llvmpipe"), "{system_out}");
    let cases: Vec<_> = suite.children().filter(|n| n.has_tag_name("testcase")).collect();
    let names: Vec<&str> = cases.iter().map(|c| c.attribute("name").unwrap()).collect();
    assert_eq!(names, ["fail", "missing", "pass"]);
    let failure = |i: usize| cases[i].children().find(|n| n.has_tag_name("failure"));
    let fail = failure(0).expect("fail has a failure");
    assert_eq!(fail.attribute("type"), Some("regression"));
    assert_eq!(fail.attribute("message"), Some("fail: 16 pixels mismatched (1.04%), allowed 0 (threshold 0.1)"));
    assert!(fail.text().unwrap().contains("artifact: ") && fail.text().unwrap().contains("fail-diff.png"));
    let missing = failure(1).expect("missing has a failure");
    assert_eq!(missing.attribute("type"), Some("missing golden"));
    assert!(missing.attribute("message").unwrap().starts_with("missing: no golden ("));
    assert!(failure(2).is_none());
    for case in &cases {
        assert_eq!(case.attribute("classname"), Some("regress.suite"));
        assert!(case.attribute("time").unwrap().parse::<f64>().unwrap() >= 0.0);
        let out = case.children().find(|n| n.has_tag_name("system-out")).and_then(|n| n.text()).unwrap();
        assert!(out.contains("device: llvmpipe"), "{out}");
    }
    // Without a terminal: one plain line per scene.
    let lines = stdout(&o)
        .lines()
        .filter(|l| l.starts_with("ok ") || l.starts_with("FAIL ") || l.starts_with("MISSING "))
        .count();
    assert_eq!(lines, 3, "{}", text(&o));
}

/// The DOM of `page` after its scripts ran, from headless Chromium.
fn chromium_dom(page: &Path) -> String {
    String::from_utf8_lossy(&common::chromium(page, &["--dump-dom"], 10_000).stdout).into_owned()
}

#[test]
fn the_report_opens_in_headless_chromium_with_every_image_loaded_and_a_row_per_scene() {
    let f = Fixture::new(&[("pass", plain_scene()), ("fail", plain_scene())]);
    make_goldens(&f);
    tamper(&f.golden("fail"), paint_block);
    f.write_scene("missing", &plain_scene());
    let report = f.dir.path().join("report");
    let o = f.regress(&["--report", report.to_str().unwrap()], &[]);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    let page = report.join("index.html");
    assert_eq!(names(&files(&report)), ["index.html"], "self-contained: nothing beside the page");
    let html = std::fs::read_to_string(&page).unwrap();
    assert!(!html.contains("src=\"http") && !html.contains("src=\"file"), "no image outside the page");
    let dom = chromium_dom(&page);
    // pass: expected, actual, diff as images; the failures in viewers, with their
    // images embedded (fail: expected, actual, diff; missing: actual only).
    assert!(dom.contains("<body data-images=\"loaded 3\">"), "{}", &dom[..dom.len().min(2000)]);
    assert_eq!(dom.matches("data-viewer=\"ready 3\"").count(), 1, "fail's viewer");
    assert_eq!(dom.matches("data-viewer=\"ready 1\"").count(), 1, "missing's viewer");
    let rows: Vec<&str> = ["failed", "missing", "passed"]
        .into_iter()
        .filter(|status| dom.contains(&format!("data-status=\"{status}\"")))
        .collect();
    assert_eq!(rows, ["failed", "missing", "passed"]);
    assert_eq!(dom.matches("<article class=\"case ").count(), 3);
    for id in ["scene-pass", "scene-fail", "scene-missing"] {
        assert!(dom.contains(&format!("id=\"{id}\"")), "no row {id}");
    }
    // Failures come first.
    assert!(dom.find("id=\"scene-fail\"").unwrap() < dom.find("id=\"scene-pass\"").unwrap());
    // Each row says which golden it was held to.
    let golden =
        format!("<tr><th>golden</th><td colspan=\"2\"><code>{} (shared)</code></td></tr>", f.golden("pass").display());
    assert!(dom.contains(&golden), "{golden} not in the page");
}

#[test]
fn an_interrupted_update_leaves_every_golden_old_or_new_and_never_damaged() {
    use std::os::unix::process::ExitStatusExt as _;
    // Big enough that the update is still going when the first golden is replaced.
    let scenes: Vec<(String, String)> =
        (0..16).map(|i| (format!("s{i:02}"), sized_scene(320, 240, 0.01 + 0.001 * i as f64, 20.0, ""))).collect();
    let scenes: Vec<(&str, String)> = scenes.iter().map(|(n, t)| (n.as_str(), t.clone())).collect();
    let f = Fixture::new(&scenes);
    make_goldens(&f);
    for (name, _) in &scenes {
        tamper(&f.golden(name), paint_block);
    }
    let old = f.snapshot();
    // What a complete `--update changed` makes of them (goldens are deterministic).
    let whole = Fixture::new(&[]);
    for (name, bytes) in &old {
        std::fs::write(whole.suite().join(name), bytes).unwrap();
    }
    let o = whole.regress(&["--update", "changed"], &[]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    let new = whole.snapshot();
    let goldens: Vec<&String> = old.keys().filter(|n| n.ends_with(".png")).collect();
    assert!(goldens.iter().all(|n| old[*n] != new[*n]), "every golden is to be rewritten");

    for signal in ["KILL", "TERM"] {
        for (name, bytes) in &old {
            std::fs::write(f.suite().join(name), bytes).unwrap();
        }
        let mut child = Command::new(env!("CARGO_BIN_EXE_bumpmap"))
            .args(["regress", f.s().as_str(), "--out", f.o().as_str(), "--update", "changed"])
            .env("BUMPMAP_VALIDATE", "1")
            .env_remove("CI")
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        // Interrupt as soon as the first golden has been replaced.
        loop {
            if goldens.iter().any(|n| std::fs::read(f.suite().join(n.as_str())).ok().as_ref() != Some(&old[*n])) {
                break;
            }
            assert!(child.try_wait().unwrap().is_none(), "SIG{signal}: the update ended before any golden changed");
            std::thread::sleep(std::time::Duration::from_millis(1));
        }
        let kill = Command::new("kill").args([format!("-{signal}"), child.id().to_string()]).status().unwrap();
        assert!(kill.success());
        let output = child.wait_with_output().unwrap();
        match signal {
            "KILL" => assert_eq!(output.status.signal(), Some(9)),
            _ => {
                assert_eq!(output.status.code(), Some(143), "{}", text(&output));
                assert!(stderr(&output).contains("interrupted by SIGTERM"), "{}", text(&output));
                assert!(stderr(&output).contains("written; each golden is whole, old or new"), "{}", text(&output));
            }
        }
        let now = f.snapshot();
        let (mut olds, mut news) = (0, 0);
        for name in &goldens {
            let bytes = now.get(name.as_str()).unwrap_or_else(|| panic!("SIG{signal}: {name} is gone"));
            if *bytes == old[*name] {
                olds += 1;
            } else if *bytes == new[*name] {
                news += 1;
            } else {
                panic!("SIG{signal}: {name} is neither the old golden nor the new one");
            }
        }
        assert!(news >= 1 && olds >= 1, "SIG{signal}: interrupted mid-update: {news} new, {olds} old");
        // SIGKILL cannot clean up: at most a temporary file beside the goldens,
        // never a damaged golden. SIGTERM leaves nothing.
        let extra: Vec<&String> = now.keys().filter(|n| !old.contains_key(*n)).collect();
        for name in &extra {
            assert!(
                signal == "KILL" && name.starts_with(".bumpmap-") && name.ends_with(".png.tmp"),
                "SIG{signal}: {name}"
            );
        }
        eprintln!("SIG{signal}: {news} goldens new, {olds} old, {} temporary files", extra.len());
        for name in extra {
            std::fs::remove_file(f.suite().join(name)).unwrap();
        }
    }
}

#[test]
fn the_ci_example_runs_its_regress_command_as_written_and_writes_what_it_uploads() {
    let workflow = std::fs::read_to_string("docs/ci/github-actions.yml").unwrap();
    let line = workflow.lines().map(str::trim).find_map(|l| l.strip_prefix("run: bumpmap ")).expect("a bumpmap step");
    let args: Vec<&str> = line.split_whitespace().collect();
    assert_eq!(args[..2], ["regress", "goldens"], "{line}");
    // A user's project: the suite in goldens/, the command run at the top. The
    // suite's asset scenes name `../../assets/…`: the shipped assets go there.
    let outer = tempfile::tempdir().unwrap();
    for sub in ["plane", "tiles", "mirrored", "torus"] {
        let to = outer.path().join("assets").join(sub);
        std::fs::create_dir_all(&to).unwrap();
        for (name, bytes) in files(&Path::new("assets").join(sub)) {
            std::fs::write(to.join(name), bytes).unwrap();
        }
    }
    let project = &outer.path().join("project");
    std::fs::create_dir_all(project.join("goldens")).unwrap();
    for (name, bytes) in files(Path::new("tests/golden")) {
        std::fs::write(project.join("goldens").join(name), bytes).unwrap();
    }
    let o = Command::new(env!("CARGO_BIN_EXE_bumpmap"))
        .args(&args)
        .current_dir(project)
        .env("BUMPMAP_VALIDATE", "1")
        .env("CI", "true")
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    for uploaded in ["regress-out/junit.xml", "regress-out/report/index.html", "regress-out/summary.txt"] {
        assert!(project.join(uploaded).is_file(), "{uploaded} is not written");
        let step = if uploaded.ends_with(".xml") { "report_paths: project/" } else { "path: project/regress-out/" };
        assert!(workflow.contains(step), "the workflow does not upload {uploaded}");
    }
    assert_eq!(
        names(&files(&project.join("goldens"))).len(),
        files(Path::new("tests/golden")).len(),
        "nothing written into the suite"
    );
}

/// The three artifacts of a failed scene, as RGBA.
fn artifacts(f: &Fixture, name: &str) -> [RgbaImage; 3] {
    ["actual", "expected", "diff"]
        .map(|kind| image::open(f.out().join(format!("{name}-{kind}.png"))).unwrap().to_rgba8())
}

#[test]
fn the_report_shows_each_failure_in_tabs_an_amplified_view_for_max_abs_alone_and_the_masked_pixels() {
    use crate::viewer::{drawn, shot};
    use serde_json::json;
    let f = Fixture::new(&[("block", plain_scene()), ("faint", plain_scene()), ("masked", plain_scene())]);
    make_goldens(&f);
    tamper(&f.golden("block"), paint_block);
    // 3 levels of red in a 10×10 square: below pixelmatch's threshold, above max_abs 2.
    tamper(&f.golden("faint"), |x, y, p| {
        if (20..30).contains(&x) && (5..15).contains(&y) {
            p[0] = if p[0] >= 3 { p[0] - 3 } else { p[0] + 3 };
        }
    });
    tamper(&f.golden("masked"), paint_block);
    let mask = RgbaImage::from_fn(48, 32, |x, y| {
        Rgba(if (30..36).contains(&x) && (20..26).contains(&y) { [255, 255, 255, 255] } else { [0, 0, 0, 255] })
    });
    mask.save(f.suite().join("mask.png")).unwrap();
    f.write_scene("masked", &scene(0.01, 20.0, "\n[regress]\nignore_mask = \"mask.png\"\n"));
    let report = f.dir.path().join("report");
    let o = f.regress(&["--report", report.to_str().unwrap()], &[]);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    assert!(stdout(&o).contains("FAIL    faint: max |Δ| 3 levels within the threshold, allowed 2"), "{}", text(&o));

    let b = crate::common::webdriver::Browser::start(1400, 1000);
    b.goto(&format!("file://{}", report.join("index.html").display()));
    let ready = b.wait_for("three viewers", 30.0, "const v = [...document.querySelectorAll('.bmv')].map(e => e.dataset.viewer); return v.length === 3 && v.every(s => s && s.startsWith('ready')) ? v : null;");
    assert_eq!(
        ready,
        json!(["ready 3", "ready 3", "ready 4"]),
        "block, faint: expected, actual, diff; masked: and its mask"
    );

    // block: opens on pixelmatch's diff; each tab shows its file, pixel for pixel.
    let [actual, expected, diff] = artifacts(&f, "block");
    let mode = |b: &crate::common::webdriver::Browser, v: &str| {
        b.run(&format!("return document.querySelector('#viewer-{v}').dataset.mode;"), json!([]))
    };
    assert_eq!(mode(&b, "block"), "diff");
    let pane = |v: &str, id: &str| format!("#viewer-{v} .bmv-pane[data-image='{id}']");
    let d = drawn(&b, &pane("block", "diff"));
    assert!(d.assert_shows(&diff, 0..d.canvas.width(), "diff tab") >= 48 * 32);
    for (tab, id, file) in [("actual", "actual", &actual), ("expected", "expected", &expected)] {
        b.click(&b.find(&format!("#viewer-block [data-mode='{tab}']")));
        let d = drawn(&b, &pane("block", id));
        assert!(d.assert_shows(file, 0..d.canvas.width(), tab) >= 48 * 32, "{tab}");
    }
    b.click(&b.find("#viewer-block [data-mode='side']"));
    for (id, file) in [("expected", &expected), ("actual", &actual), ("diff", &diff)] {
        let d = drawn(&b, &pane("block", id));
        d.assert_shows(file, 0..d.canvas.width(), &format!("side by side, {id}"));
    }
    b.click(&b.find("#viewer-block [data-mode='slider']"));
    let s = drawn(&b, "#viewer-block .bmv-pane[data-swipe]");
    let split = b
        .run(
            "return Number(document.querySelector('#viewer-block .bmv-pane[data-swipe] .bmv-frame').dataset.split);",
            json!([]),
        )
        .as_u64()
        .unwrap() as u32;
    s.assert_shows(&expected, 0..split, "slider, left");
    s.assert_shows(&actual, split..s.canvas.width(), "slider, right");

    // faint: pixelmatch's diff is blank, so it opens on the changed pixels: the
    // 10×10 square in colour, everything else grey.
    assert_eq!(mode(&b, "faint"), "changes");
    let [actual, expected, _] = artifacts(&f, "faint");
    let d = drawn(&b, "#viewer-faint .bmv-pane[data-heatmap='changes']");
    let (mut coloured, mut grey) = (0, 0);
    for cy in 0..d.canvas.height() {
        for cx in 0..d.canvas.width() {
            let (x, y) = d.pixel_at(cx, cy);
            if !(0..48).contains(&x) || !(0..32).contains(&y) {
                continue;
            }
            let p = d.canvas.get_pixel(cx, cy).0;
            let changed = actual.get_pixel(x as u32, y as u32) != expected.get_pixel(x as u32, y as u32);
            let is_grey = p[0] == p[1] && p[1] == p[2];
            assert_eq!(!is_grey, changed, "({x}, {y}) changed {changed} but drawn {p:?}");
            assert!(!changed || p[0] > 200, "a 3-level change is drawn bright: {p:?}");
            if changed {
                coloured += 1
            } else {
                grey += 1
            }
        }
    }
    assert!(coloured as f64 >= 100.0 * d.zoom * d.zoom && grey > coloured, "{coloured} coloured, {grey} grey");
    b.screenshot(&shot("regress-report-faint.png"));

    // masked: the mask's 6×6 square is hatched over the image; without the hatching the file's pixels.
    let [actual, _, _] = artifacts(&f, "masked");
    b.click(&b.find("#viewer-masked [data-mode='actual']"));
    let d = drawn(&b, &pane("masked", "actual"));
    let (mut hatched, mut clear) = (0, 0);
    for cy in 0..d.canvas.height() {
        for cx in 0..d.canvas.width() {
            let (x, y) = d.pixel_at(cx, cy);
            if !(0..48).contains(&x) || !(0..32).contains(&y) {
                continue;
            }
            let same = d.canvas.get_pixel(cx, cy).0[..3] == actual.get_pixel(x as u32, y as u32).0[..3];
            if (30..36).contains(&x) && (20..26).contains(&y) {
                assert!(!same, "masked ({x}, {y}) is hatched");
                hatched += 1;
            } else {
                assert!(same, "({x}, {y}) is not masked");
                clear += 1;
            }
        }
    }
    assert!(hatched > 0 && clear > hatched);
    b.click(&b.find("#viewer-masked [data-overlay]"));
    let d = drawn(&b, &pane("masked", "actual"));
    d.assert_shows(&actual, 0..d.canvas.width(), "masked, hatching off");
    b.screenshot(&shot("regress-report-masked.png"));
}

/// The cells of a row of a table printed with two spaces or more between columns.
fn cells(row: &str) -> Vec<&str> {
    row.split("  ").map(str::trim).filter(|c| !c.is_empty()).collect()
}

/// `regress` on `device` (a driver's name), with more options.
fn regress_on(f: &Fixture, device: &str, more: &[&str]) -> Output {
    let (s, o) = (f.s(), f.o());
    let mut args = vec!["--device", device, "regress", s.as_str(), "--out", o.as_str()];
    args.extend_from_slice(more);
    common::command(&args).output().expect("run bumpmap")
}

#[test]
fn a_driver_golden_is_written_only_where_the_shared_one_fails_on_that_driver_and_then_takes_precedence() {
    // `ripple` differs between the drivers by 13 levels (beyond max_abs 2); `flat`,
    // an unlit background-only view, is the same on both.
    let flat = "width = 16\nheight = 16\nbackground = [0.2, 0.4, 0.6]\n[model]\ntranslate = [0.0, 0.0, 5.0]\n\
                [mesh]\nshape = \"plane\"\n[bump]\npattern = \"none\"\n[shading]\nmodel = \"ads\"\n";
    let f = Fixture::new(&[("ripple", plain_scene()), ("flat", flat.to_string())]);
    let o = regress_on(&f, "llvmpipe", &["--update", "missing"]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    let shared = f.snapshot();
    assert_eq!(names(&shared), ["flat.png", "flat.toml", "ripple.png", "ripple.toml"]);

    // On SwiftShader the shared golden, made on lavapipe, fails; nothing is written without --update.
    let o = regress_on(&f, "swiftshader", &[]);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    assert!(
        stdout(&o).contains(
            "FAIL    ripple: max |Δ| 13 levels within the threshold, allowed 2; the golden was made on \"llvmpipe"
        ),
        "{}",
        text(&o)
    );
    assert_eq!(f.snapshot(), shared);
    // `--update missing` does not write a driver's own golden (nothing is missing).
    let o = regress_on(&f, "swiftshader", &["--update", "missing"]);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    assert_eq!(f.snapshot(), shared);
    // `--update changed` writes SwiftShader's own golden of the failing scene only;
    // the shared goldens stay byte for byte.
    let o = regress_on(&f, "swiftshader", &["--update", "changed"]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    let own = f.suite().join("ripple.swiftshader.png");
    assert!(
        stdout(&o).contains(&format!(
            "UPDATED ripple: wrote {} (the shared golden, made on another driver, fails on this one: max |Δ| 13 levels",
            own.display()
        )),
        "{}",
        text(&o)
    );
    let after = f.snapshot();
    assert_eq!(names(&after), ["flat.png", "flat.toml", "ripple.png", "ripple.swiftshader.png", "ripple.toml"]);
    for (name, bytes) in &shared {
        assert_eq!(&after[name], bytes, "{name} was not to be written");
    }
    let record = read_golden(&own).unwrap().unwrap().meta;
    assert_eq!(record.device.as_deref(), Some("SwiftShader Device (Subzero)"));
    assert_eq!(record.driver.as_deref(), Some("SwiftShader driver"));

    // From now on each driver passes, SwiftShader held to its own golden, and says so.
    let junit = f.dir.path().join("junit.xml");
    let o = regress_on(&f, "swiftshader", &["--update", "all", "--junit", junit.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    assert_eq!(f.snapshot(), after, "--update all on SwiftShader writes nothing more");
    let out = stdout(&o);
    assert!(out.contains("ok      ripple: passed: 0 pixels mismatched, allowed 0; max |Δ| 0 levels within the threshold, allowed 2; held to this driver's own golden ripple.swiftshader.png\n"), "{out}");
    assert!(out.contains("ok      flat: passed: 0 pixels mismatched"), "{out}");
    let xml = std::fs::read_to_string(&junit).unwrap();
    assert!(xml.contains(&format!("golden: {} (this driver&apos;s own)", own.display())), "{xml}");
    assert!(xml.contains(&format!("golden: {} (shared, made on another driver)", f.golden("flat").display())), "{xml}");
    let o = regress_on(&f, "lavapipe", &["--update", "all", "--junit", junit.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    assert_eq!(f.snapshot(), after, "lavapipe keeps to the shared goldens and leaves SwiftShader's alone");
    let xml = std::fs::read_to_string(&junit).unwrap();
    assert!(xml.contains(&format!("golden: {} (shared)", f.golden("ripple").display())), "{xml}");

    // A real change, made where the shared golden belongs, rewrites it there; on
    // SwiftShader its own golden is then stale, fails, and is rewritten in its place.
    f.write_scene("ripple", &scene(0.02, 20.0, ""));
    let o = regress_on(&f, "llvmpipe", &["--update", "changed"]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    assert!(
        stdout(&o).contains(&format!("UPDATED ripple: wrote {} (it failed:", f.golden("ripple").display())),
        "{}",
        text(&o)
    );
    let o = regress_on(&f, "swiftshader", &[]);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    assert!(stdout(&o).contains("held to this driver's own golden ripple.swiftshader.png; the scene changed since its golden was made: bump.amplitude 0.01 → 0.02"), "{}", text(&o));
    let o = regress_on(&f, "swiftshader", &["--update", "changed"]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    assert!(stdout(&o).contains(&format!("UPDATED ripple: wrote {} (it failed:", own.display())), "{}", text(&o));
    assert_eq!(names(&f.snapshot()), names(&after));
}

#[test]
fn a_shared_golden_made_on_another_driver_is_never_rewritten_from_this_one() {
    // Made on SwiftShader, the shared goldens belong to it. On lavapipe, `flat`
    // (the same on both drivers) passes though its scene changed: it is left for
    // SwiftShader to rewrite, and the hint says so; `ripple` fails: lavapipe's own.
    let flat = "width = 16\nheight = 16\nbackground = [0.2, 0.4, 0.6]\n[model]\ntranslate = [0.0, 0.0, 5.0]\n\
                [mesh]\nshape = \"plane\"\n[bump]\npattern = \"none\"\n[shading]\nmodel = \"ads\"\n";
    let f = Fixture::new(&[("ripple", plain_scene()), ("flat", flat.to_string())]);
    let o = regress_on(&f, "swiftshader", &["--update", "missing"]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    f.write_scene("flat", &flat.replace("[model]", "[camera]\nfar = 30.0\n[model]"));
    let before = f.snapshot();
    let o = regress_on(&f, "llvmpipe", &["--update", "changed"]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    let after = f.snapshot();
    assert_eq!((&after["flat.png"], &after["ripple.png"]), (&before["flat.png"], &before["ripple.png"]));
    assert!(after.contains_key("ripple.llvmpipe.png") && !after.contains_key("flat.llvmpipe.png"), "{}", text(&o));
    assert!(
        stdout(&o).contains(
            "hint: 1 shared golden passes but was made from an earlier version of its scene on \
                             another driver, which it belongs to: rewrite it there (`bumpmap --device DRIVER regress"
        ),
        "{}",
        text(&o)
    );
    let o = regress_on(&f, "swiftshader", &["--update", "changed"]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    assert!(
        stdout(&o).contains(&format!("UPDATED flat: wrote {} (its scene changed)", f.golden("flat").display())),
        "{}",
        text(&o)
    );
}

#[test]
fn calibrate_prints_the_cross_driver_table_and_writes_a_proposed_suite_file_that_regress_reads() {
    // `ripple` differs between the drivers (13 levels within the threshold); `ob`
    // (tests/golden/plane-orange-book-eye) by at most a level; `flat`, the
    // background alone, not at all.
    let flat = "width = 16\nheight = 16\nbackground = [0.2, 0.4, 0.6]\n[model]\ntranslate = [0.0, 0.0, 5.0]\n\
                [mesh]\nshape = \"plane\"\n[bump]\npattern = \"none\"\n[shading]\nmodel = \"ads\"\n";
    let ob = std::fs::read_to_string("tests/golden/plane-orange-book-eye.toml").unwrap();
    let f = Fixture::new(&[("ripple", plain_scene()), ("flat", flat.to_string()), ("ob", ob)]);
    make_goldens(&f);
    let before = f.snapshot();
    let o = f.regress(&["--calibrate"], &[]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    assert_eq!(f.snapshot(), before, "calibration writes nothing into the suite");
    let out = stdout(&o);
    assert!(out.contains(": 3 scenes on llvmpipe: llvmpipe (LLVM 15.0.6, 256 bits) · Mesa 22.3.6 and swiftshader: SwiftShader Device (Subzero) · SwiftShader driver\n"), "{out}");
    let header = out.lines().find(|l| l.starts_with("scene ")).expect("a table");
    for column in [
        "driver",
        "mismatched",
        "max |Δ| (precision)",
        "mean |Δ|",
        "differ (coverage + precision)",
        "proposed tolerance",
        "light +0.05",
        "ka +0.01",
        "4x4 defect",
    ] {
        assert!(header.contains(column), "{column} in {header}");
    }
    let row = |name: &str| {
        out.lines().find(|l| l.starts_with(&format!("{name} "))).unwrap_or_else(|| panic!("{name} in {out}"))
    };
    // Measured: 336 pixels differ, 1 of them on the plane's edge; the shared golden
    // cannot both pass SwiftShader and fail the changes, so SwiftShader needs its own.
    let ripple = row("ripple");
    assert_eq!(cells(ripple)[1..6], ["swiftshader", "0", "43 (13)", "0.277", "336 (1 + 335)"], "{ripple}");
    assert!(ripple.contains("own golden for swiftshader; threshold 0.1, max_mismatched 0, max_abs 2"), "{ripple}");
    assert!(ripple.contains("caught: |Δ| 3 > 2 (llvmpipe)") && ripple.contains("caught: 16 > 0 px"), "{ripple}");
    // A level off in 1133 pixels, none beyond the threshold: the shared golden
    // holds with max_abs 1, and still fails every change.
    let ob_row = row("ob");
    assert_eq!(cells(ob_row)[1..6], ["swiftshader", "0", "1 (1)", "0.048", "1133 (0 + 1133)"], "{ob_row}");
    assert!(ob_row.contains("threshold 0.1, max_mismatched 0, max_abs 1 (margin ×1.5)"), "{ob_row}");
    assert!(!ob_row.contains("MISSED"), "{ob_row}");
    // The background alone does not show a moved light or a raised ka: no tolerance catches them.
    let flat_row = row("flat");
    assert_eq!(
        cells(flat_row)[1..7],
        ["swiftshader", "0", "0 (0)", "0.000", "0 (0 + 0)", "threshold 0.1, max_mismatched 0, max_abs 0 (margin ×0.0)"],
        "{flat_row}"
    );
    assert_eq!(flat_row.matches("MISSED: 0 ≤ 0 px, |Δ| 0 ≤ 0").count(), 2, "{flat_row}");
    let proposed = f.out().join("regress.toml");
    assert!(
        out.contains(&format!("proposed tolerances: {} (the suite's own is unchanged)", proposed.display())),
        "{out}"
    );
    let text_of = std::fs::read_to_string(&proposed).unwrap();
    assert!(
        text_of.contains(&format!(
            "write the own golden of swiftshader (`bumpmap --device swiftshader regress {} --update changed`)",
            f.s()
        )),
        "{text_of}"
    );
    // Adopted as it is, with SwiftShader's own golden written, the suite passes on both drivers.
    std::fs::copy(&proposed, f.suite().join("regress.toml")).unwrap();
    assert_eq!(regress_on(&f, "swiftshader", &["--update", "changed"]).status.code(), Some(0));
    for device in ["llvmpipe", "swiftshader"] {
        let o = regress_on(&f, device, &[]);
        assert_eq!(o.status.code(), Some(0), "{device}: {}", text(&o));
    }
    let suite_files = f.snapshot();
    let own: Vec<&str> = names(&suite_files).into_iter().filter(|n| n.contains(".swiftshader.")).collect();
    assert_eq!(own, ["ripple.swiftshader.png"]);
    // Calibration renders on every driver: it takes no --update, --report or --junit.
    let o = f.regress(&["--calibrate", "--update", "missing"], &[]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(stderr(&o).contains("cannot be used with"), "{}", text(&o));
}

/// The project suite, `tests/golden`, copied under `dir` with `change` made to
/// every scene (each keeps its own `[regress]` table) and, for the local defect,
/// to every golden instead, shared and driver-specific.
fn project_suite_with(dir: &Path, change: RealChange) -> PathBuf {
    // As deep as tests/golden, beside a link to the assets, so that the asset
    // scenes' `../../assets/…` paths resolve.
    let root = dir.join(change.name().replace([' ', '+'], "_"));
    let suite = root.join("tests").join("golden");
    std::fs::create_dir_all(&suite).unwrap();
    std::os::unix::fs::symlink(std::fs::canonicalize("assets").unwrap(), root.join("assets")).unwrap();
    for entry in std::fs::read_dir("tests/golden").unwrap() {
        let path = entry.unwrap().path();
        let target = suite.join(path.file_name().unwrap());
        let name = path.file_name().unwrap().to_string_lossy().into_owned();
        let is_scene = name.ends_with(".toml") && name != "regress.toml";
        match (is_scene, change != RealChange::LocalDefect) {
            (true, true) => {
                let text = std::fs::read_to_string(&path).unwrap();
                let changed = change.apply(&Scene::load(&path, &[]).unwrap()).unwrap();
                let own = text.find("\n[regress]").map_or("", |at| &text[at..]);
                std::fs::write(&target, changed.to_toml() + own).unwrap();
            }
            _ if name.ends_with(".png") && change == RealChange::LocalDefect => {
                let golden = read_golden(&path).unwrap().unwrap();
                write_golden(&target, &local_defect(&golden.image), &golden.meta).unwrap();
            }
            _ if name.ends_with(".png") || name.ends_with(".toml") => {
                std::fs::copy(&path, &target).unwrap();
            }
            _ => {}
        }
    }
    suite
}

#[test]
fn the_project_suite_passes_on_both_drivers_and_its_tolerances_fail_each_real_change_on_both() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let run = |device: &str, suite: &str| {
        common::bumpmap(&["--device", device, "regress", suite, "--out", out.to_str().unwrap()])
    };
    let scenes = bumpmap::regress::Suite::load(Path::new("tests/golden")).unwrap().cases.len();
    // The shipped tolerances pass on both; on SwiftShader 16 scenes are held to its own goldens.
    for (device, own) in [("llvmpipe", 0), ("swiftshader", 16)] {
        let o = run(device, "tests/golden");
        assert_eq!(o.status.code(), Some(0), "{device}: {}", text(&o));
        assert!(stdout(&o).contains(&format!("{scenes} scenes: {scenes} passed, 0 failed")), "{device}: {}", text(&o));
        assert_eq!(stdout(&o).matches("held to this driver's own golden").count(), own, "{device}: {}", text(&o));
    }
    // And they fail every scene, on both drivers, when the light moves by 0.05, ka
    // rises by 0.01, or a 4x4 block of the image is broken.
    for change in RealChange::ALL {
        let suite = project_suite_with(dir.path(), change);
        for device in ["llvmpipe", "swiftshader"] {
            let o = run(device, suite.to_str().unwrap());
            assert_eq!(o.status.code(), Some(1), "{device}, {}: {}", change.name(), text(&o));
            let printed = stdout(&o);
            let passed: Vec<&str> = printed.lines().filter(|l| l.starts_with("ok ")).collect();
            assert!(passed.is_empty(), "{device}, {}: these pass: {passed:#?}", change.name());
            assert!(
                stdout(&o).contains(&format!("{scenes} scenes: 0 passed, {scenes} failed")),
                "{device}, {}: {}",
                change.name(),
                text(&o)
            );
        }
    }
}

#[test]
fn an_interrupted_run_without_update_says_no_golden_was_written() {
    // Before: "every golden written so far is complete", on a run that writes none.
    let scenes: Vec<(String, String)> =
        (0..40).map(|i| (format!("s{i:02}"), sized_scene(256, 256, 0.01 + 0.001 * i as f64, 20.0, ""))).collect();
    let scenes: Vec<(&str, String)> = scenes.iter().map(|(n, t)| (n.as_str(), t.clone())).collect();
    let f = Fixture::new(&scenes);
    let before = f.snapshot();
    let mut child = Command::new(env!("CARGO_BIN_EXE_bumpmap"))
        .args(["regress", f.s().as_str(), "--out", f.o().as_str()])
        .env_remove("CI")
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut lines = std::io::BufRead::lines(std::io::BufReader::new(child.stdout.take().unwrap()));
    // The header, then the first scene's verdict.
    for _ in 0..2 {
        lines.next().expect("a line").unwrap();
    }
    assert!(Command::new("kill").args(["-TERM", &child.id().to_string()]).status().unwrap().success());
    let rest: Vec<String> = lines.map_while(Result::ok).collect();
    let output = child.wait_with_output().unwrap();
    let err = stderr(&output);
    assert_eq!(output.status.code(), Some(143), "{err}\n{rest:?}");
    assert!(
        err.contains("interrupted by SIGTERM: ")
            && err.contains(" of 40 scenes checked; no golden was written (no --update)"),
        "{err}"
    );
    assert!(!err.contains("every golden written"), "{err}");
    assert_eq!(f.snapshot(), before);
}

#[test]
fn a_device_lost_mid_suite_is_an_error_of_the_run_with_every_output_still_written() {
    let scenes: Vec<(String, String)> =
        (0..4).map(|i| (format!("s{i}"), scene(0.01 + 0.002 * i as f64, 20.0, ""))).collect();
    let scenes: Vec<(&str, String)> = scenes.iter().map(|(n, t)| (n.as_str(), t.clone())).collect();
    let f = Fixture::new(&scenes);
    make_goldens(&f);
    let junit = f.dir.path().join("junit.xml");
    let o = f.regress(&["--junit", junit.to_str().unwrap()], &[("BUMPMAP_INJECT_DEVICE_LOST", "1")]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    let e = stderr(&o);
    assert!(e.contains("bumpmap: error: the rendering stopped, so the scenes after it have no verdict: "), "{e}");
    assert!(e.contains("device was lost"), "{e}");
    // Frame 0 checked; frame 1 lost with the one in flight behind it.
    let summary = std::fs::read_to_string(f.out().join("summary.txt")).unwrap();
    assert!(summary.contains("s0: passed"), "{summary}");
    let not_rendered =
        summary.lines().filter(|l| l.contains(": could not run: not rendered: the rendering stopped: ")).count();
    assert_eq!(not_rendered, 3, "{summary}");
    assert!(summary.contains("the rendering stopped: "), "{summary}");
    let xml = std::fs::read_to_string(&junit).unwrap();
    let doc = roxmltree::Document::parse(&xml).expect("well-formed XML");
    assert_eq!(doc.root_element().attribute("errors"), Some("3"), "{xml}");
}
