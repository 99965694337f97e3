//! `bumpmap diff` as a CI job meets it: exit 0 when the images match, 1 when they do
//! not, 2 on any error, with a message that names the file or option at fault; the
//! one-line and JSON reports; the diff image written atomically.

use crate::common;
use common::{bumpmap, stderr, stdout};
use std::path::{Path, PathBuf};
use std::process::Output;

fn fixture(pair: &str, file: &str) -> String {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/diff").join(pair).join(file).display().to_string()
}

fn write_png(dir: &Path, name: &str, w: u32, h: u32, px: [u8; 4]) -> PathBuf {
    let path = dir.join(name);
    image::RgbaImage::from_pixel(w, h, image::Rgba(px)).save(&path).unwrap();
    path
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// Exit code 2 and exactly `bumpmap: error: {message}` on stderr, nothing on stdout.
fn assert_error(o: &Output, message: &str) {
    assert_eq!(o.status.code(), Some(2), "stdout {} stderr {}", stdout(o), stderr(o));
    assert_eq!(stderr(o), format!("bumpmap: error: {message}\n"));
    assert_eq!(stdout(o), "");
}

#[test]
fn identical_images_exit_0_with_one_line() {
    let (a, b) = (fixture("identical-noise-25x15", "a.png"), fixture("identical-noise-25x15", "b.png"));
    let o = bumpmap(&["diff", &a, &b]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert_eq!(
        stdout(&o),
        format!("{a} vs {b}: 0 of 375 pixels mismatched (0.00%), 0 anti-aliased excused, max abs 0, mean abs 0.0000\n")
    );
}

#[test]
fn different_images_exit_1_and_json_has_the_counts() {
    // pixelmatch 8.0.0 counts 27 mismatched pixels here (tests/fixtures/diff/expected.tsv).
    let (a, b) = (fixture("aa-shift1-33x17", "a.png"), fixture("aa-shift1-33x17", "b.png"));
    let o = bumpmap(&["diff", &a, &b, "--json", "--window", "4"]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    let json = stdout(&o);
    assert_eq!(json.lines().count(), 1, "{json}");
    for field in [
        "\"mismatched\":27,",
        "\"total\":561,",
        "\"compared\":561,",
        "\"ignored\":0,",
        "\"width\":33,\"height\":17,",
        "\"window\":4,",
        "\"diff_image\":null,",
        "\"threshold\":0.1,",
        "\"include_aa\":false,",
        "\"checkerboard\":true,",
        "\"aa_color\":[255,255,0],",
        "\"diff_color_alt\":null,",
    ] {
        assert!(json.contains(field), "{field} not in {json}");
    }
    assert!(json.contains("\"max_abs\":") && json.contains("\"mean_abs\":") && json.contains("\"window_max\":"));
    // The human line says the same.
    let o = bumpmap(&["diff", &a, &b, "--window", "4"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stdout(&o).contains(": 27 of 561 pixels mismatched (4.81%), "), "{}", stdout(&o));
    assert!(stdout(&o).contains(" in a 4x4 window"), "{}", stdout(&o));
}

#[test]
fn the_diff_image_is_pixelmatchs_and_leaves_no_temporary_file() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("d.png");
    let (a, b) = (fixture("aa-shift1-33x17", "a.png"), fixture("aa-shift1-33x17", "b.png"));
    let o = bumpmap(&["diff", &a, &b, "-o", s(&out)]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    let ours = image::open(&out).unwrap().to_rgba8();
    let theirs = image::open(fixture("aa-shift1-33x17", "pixelmatch-diff.png")).unwrap().to_rgba8();
    assert!(ours == theirs, "diff image differs from pixelmatch's");
    let names: Vec<_> = std::fs::read_dir(dir.path()).unwrap().map(|e| e.unwrap().file_name()).collect();
    assert_eq!(names, [std::ffi::OsString::from("d.png")]);
}

#[test]
fn options_change_the_count() {
    let (a, b) = (fixture("aa-shift1-33x17", "a.png"), fixture("aa-shift1-33x17", "b.png"));
    // From expected.tsv: include_aa counts the excused edges; threshold 1 lets all pass.
    let count = |args: &[&str]| {
        let o = bumpmap(&[&["diff", a.as_str(), b.as_str(), "--json"], args].concat());
        let json = stdout(&o);
        let n = json.split("\"mismatched\":").nth(1).and_then(|r| r.split(',').next()).map(str::to_owned);
        n.unwrap_or_else(|| panic!("no count in {json} {}", stderr(&o)))
    };
    let expected = |spec: &str| {
        let table = std::fs::read_to_string(fixture("", "expected.tsv")).unwrap();
        let line = table.lines().find(|l| l.starts_with(&format!("aa-shift1-33x17\t{spec}\t"))).unwrap().to_owned();
        line.split('\t').nth(2).unwrap().to_owned()
    };
    assert_eq!(count(&["--include-aa"]), expected("include_aa"));
    assert_eq!(count(&["--threshold", "1"]), expected("threshold=1"));
    assert_eq!(count(&["--no-checkerboard"]), expected("checkerboard=false"));
    assert_eq!(count(&["--threshold", "0"]), expected("threshold=0"));
}

#[test]
fn an_ignore_mask_skips_its_pixels() {
    let dir = tempfile::tempdir().unwrap();
    let a = write_png(dir.path(), "a.png", 4, 4, [255, 255, 255, 255]);
    let b = write_png(dir.path(), "b.png", 4, 4, [0, 0, 0, 255]);
    // All 16 differ; a mask that is white everywhere ignores them all.
    let all = write_png(dir.path(), "all.png", 4, 4, [255, 255, 255, 255]);
    let o = bumpmap(&["diff", s(&a), s(&b), "--ignore-mask", s(&all), "--json"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(stdout(&o).contains("\"mismatched\":0,\"total\":16,\"compared\":0,\"ignored\":16,"), "{}", stdout(&o));
    // Opaque black ignores nothing.
    let none = write_png(dir.path(), "none.png", 4, 4, [0, 0, 0, 255]);
    let o = bumpmap(&["diff", s(&a), s(&b), "--ignore-mask", s(&none)]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stdout(&o).contains(": 16 of 16 pixels mismatched"), "{}", stdout(&o));
}

#[test]
fn images_of_different_sizes_are_an_error_naming_both() {
    let dir = tempfile::tempdir().unwrap();
    let a = write_png(dir.path(), "a.png", 32, 32, [0, 0, 0, 255]);
    let b = write_png(dir.path(), "b.png", 64, 64, [0, 0, 0, 255]);
    let o = bumpmap(&["diff", s(&a), s(&b)]);
    assert_error(&o, &format!("{}: 64x64 but {} is 32x32", s(&b), s(&a)));
}

#[test]
fn a_mask_of_another_size_is_an_error_naming_it() {
    let dir = tempfile::tempdir().unwrap();
    let a = write_png(dir.path(), "a.png", 8, 8, [0, 0, 0, 255]);
    let m = write_png(dir.path(), "m.png", 8, 9, [0, 0, 0, 255]);
    let o = bumpmap(&["diff", s(&a), s(&a), "--ignore-mask", s(&m)]);
    assert_error(&o, &format!("{}: 8x9 but {} is 8x8", s(&m), s(&a)));
}

#[test]
fn unreadable_and_non_png_files_are_errors_naming_them() {
    let dir = tempfile::tempdir().unwrap();
    let a = write_png(dir.path(), "a.png", 2, 2, [0, 0, 0, 255]);
    let missing = dir.path().join("missing.png");
    let o = bumpmap(&["diff", s(&a), s(&missing)]);
    assert_error(&o, &format!("{}: cannot read: No such file or directory (os error 2)", s(&missing)));

    let jpeg = dir.path().join("photo.jpg");
    std::fs::write(&jpeg, b"\xff\xd8\xff\xe0\0\x10JFIF").unwrap();
    let o = bumpmap(&["diff", s(&jpeg), s(&a)]);
    assert_error(&o, &format!("{}: not a PNG file", s(&jpeg)));

    let broken = dir.path().join("broken.png");
    let mut bytes = std::fs::read(&a).unwrap();
    bytes.truncate(40);
    std::fs::write(&broken, bytes).unwrap();
    let o = bumpmap(&["diff", s(&a), s(&broken)]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).starts_with(&format!("bumpmap: error: {}: invalid PNG: ", s(&broken))), "{}", stderr(&o));

    // A folder where -o should go: the diff image cannot be written.
    let taken = dir.path().join("taken.png");
    std::fs::create_dir(&taken).unwrap();
    let b = write_png(dir.path(), "b.png", 2, 2, [9, 0, 0, 255]);
    let o = bumpmap(&["diff", s(&a), s(&b), "-o", s(&taken)]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).starts_with(&format!("bumpmap: error: cannot write {}: ", s(&taken))), "{}", stderr(&o));
}

#[test]
fn bad_option_values_are_errors_naming_the_option() {
    let dir = tempfile::tempdir().unwrap();
    let a = write_png(dir.path(), "a.png", 2, 2, [0, 0, 0, 255]);
    let run = |args: &[&str]| bumpmap(&[&["diff", s(&a), s(&a)], args].concat());
    // A value out of range is a usage error while clap parses: exit 2, naming the
    // option, the value and the range.
    let usage_error = |o: &Output, message: &str| {
        assert_eq!(o.status.code(), Some(2), "stdout {} stderr {}", stdout(o), stderr(o));
        assert!(stderr(o).starts_with(&format!("bumpmap: error: {message}\n")), "{}", stderr(o));
        assert_eq!(stdout(o), "");
    };
    usage_error(&run(&["--threshold", "1.5"]), "invalid value '1.5' for '--threshold <T>': 1.5 is not in [0, 1]");
    usage_error(&run(&["--threshold", "-0.1"]), "invalid value '-0.1' for '--threshold <T>': -0.1 is not in [0, 1]");
    usage_error(&run(&["--threshold", "NaN"]), "invalid value 'NaN' for '--threshold <T>': NaN is not in [0, 1]");
    usage_error(
        &run(&["--threshold", "abc"]),
        "invalid value 'abc' for '--threshold <T>': expected a number in [0, 1]",
    );
    usage_error(&run(&["--alpha", "2"]), "invalid value '2' for '--alpha <A>': 2 is not in [0, 1]");
    usage_error(&run(&["--window", "0"]), "invalid value '0' for '--window <N>': 0 is not in 1..=4294967295");
    // Values that do not parse are clap's usage errors too, naming the option.
    for (args, option) in [
        (&["--threshold", "abc"][..], "--threshold <T>"),
        (&["--window", "-3"][..], "--window <N>"),
        (&["--aa-color", "300,0,0"][..], "--aa-color <R,G,B>"),
        (&["--diff-color", "1,2"][..], "--diff-color <R,G,B>"),
        (&["--diff-color-alt", "red"][..], "--diff-color-alt <R,G,B>"),
    ] {
        let o = run(args);
        assert_eq!(o.status.code(), Some(2), "{args:?}");
        assert!(stderr(&o).contains(&format!("for '{option}'")), "{args:?}: {}", stderr(&o));
    }
}

#[test]
fn colours_and_the_mask_mode_reach_the_diff_image() {
    let dir = tempfile::tempdir().unwrap();
    // One black pixel in white: mismatched, and darker in b, so --diff-color-alt.
    let a = write_png(dir.path(), "a.png", 3, 3, [255, 255, 255, 255]);
    let mut b = image::RgbaImage::from_pixel(3, 3, image::Rgba([255, 255, 255, 255]));
    b.put_pixel(1, 1, image::Rgba([0, 0, 0, 255]));
    let bp = dir.path().join("b.png");
    b.save(&bp).unwrap();
    let out = dir.path().join("d.png");
    let o = bumpmap(&["diff", s(&a), s(&bp), "-o", s(&out), "--diff-color", "1,2,3", "--diff-color-alt", "4,5,6"]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    let d = image::open(&out).unwrap().to_rgba8();
    assert_eq!(d.get_pixel(1, 1).0, [4, 5, 6, 255]);
    // White at alpha 0.1 stays white (255 + (255.0000026 − 255) × 0.1, truncated).
    assert_eq!(d.get_pixel(0, 0).0, [255, 255, 255, 255]);
    // Reversed, b is lighter: --diff-color. With --diff-mask the rest is transparent.
    let o = bumpmap(&["diff", s(&bp), s(&a), "-o", s(&out), "--diff-color", "1,2,3", "--diff-mask"]);
    assert_eq!(o.status.code(), Some(1));
    let d = image::open(&out).unwrap().to_rgba8();
    assert_eq!(d.get_pixel(1, 1).0, [1, 2, 3, 255]);
    assert_eq!(d.get_pixel(0, 0).0, [0, 0, 0, 0]);
}
