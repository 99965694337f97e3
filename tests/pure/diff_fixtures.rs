//! `bumpmap::diff` against pixelmatch 8.0.0 itself: the counts, window maxima and diff
//! images that the real tool (node 20, pngjs 7) gave for the pairs and option sets in
//! `tests/fixtures/diff/` (see its README), and the pixels pngjs decodes from PNGs of
//! every colour type. Every expectation must hold exactly.

use bumpmap::diff::{diff, DiffOptions, IgnoreMask};
use bumpmap::png_io::read_rgba;
use std::path::{Path, PathBuf};

fn fixtures() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/diff")
}

/// 64-bit FNV-1a, the hash the fixture generator recorded for each diff image.
fn fnv1a64(bytes: &[u8]) -> String {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for &b in bytes {
        h ^= b as u64;
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    format!("{h:016x}")
}

fn rgb(v: &str) -> [u8; 3] {
    let c: Vec<u8> = v.split(',').map(|c| c.parse().expect("a colour byte")).collect();
    [c[0], c[1], c[2]]
}

/// The options column: `default`, or space-separated `key` / `key=value` named after
/// the [`DiffOptions`] fields (`ignore_mask`: use the pair's mask.png).
fn options(spec: &str) -> (DiffOptions, bool) {
    let mut o = DiffOptions { diff_image: true, ..DiffOptions::default() };
    let mut mask = false;
    for token in spec.split(' ') {
        let (key, value) = token.split_once('=').unwrap_or((token, ""));
        match key {
            "default" => {}
            "threshold" => o.threshold = value.parse().unwrap(),
            "include_aa" => o.include_aa = true,
            "checkerboard" => o.checkerboard = value == "true",
            "alpha" => o.alpha = value.parse().unwrap(),
            "aa_color" => o.aa_color = rgb(value),
            "diff_color" => o.diff_color = rgb(value),
            "diff_color_alt" => o.diff_color_alt = Some(rgb(value)),
            "diff_mask" => o.diff_mask = true,
            "window" => o.window = Some(value.parse().unwrap()),
            "ignore_mask" => mask = true,
            _ => panic!("unknown option {token} in expected.tsv"),
        }
    }
    (o, mask)
}

#[test]
fn counts_windows_and_diff_images_equal_pixelmatch_8() {
    let dir = fixtures();
    let table = std::fs::read_to_string(dir.join("expected.tsv")).unwrap();
    let mut checked = 0;
    let mut failures = Vec::new();
    for line in table.lines().filter(|l| !l.starts_with('#') && !l.is_empty()) {
        let cols: Vec<&str> = line.split('\t').collect();
        let [pair, spec, count, window, hash] = cols[..] else { panic!("bad line: {line}") };
        let a = read_rgba(&dir.join(pair).join("a.png")).unwrap();
        let b = read_rgba(&dir.join(pair).join("b.png")).unwrap();
        let (opts, use_mask) = options(spec);
        let mask = use_mask.then(|| IgnoreMask::from_image(&read_rgba(&dir.join(pair).join("mask.png")).unwrap()));
        let r = diff(&a, &b, &opts, mask.as_ref()).unwrap();
        let got = (
            r.mismatched.to_string(),
            r.window_max.map_or("-".to_string(), |w| w.to_string()),
            fnv1a64(r.diff_image.as_ref().unwrap().as_raw()),
        );
        if got != (count.to_string(), window.to_string(), hash.to_string()) {
            failures.push(format!("{pair} [{spec}]: got {got:?}, pixelmatch {count} / {window} / {hash}"));
        }
        checked += 1;
    }
    assert!(checked >= 600, "only {checked} expectations read");
    assert!(failures.is_empty(), "{} of {checked} differ from pixelmatch:\n{}", failures.len(), failures.join("\n"));
}

#[test]
fn diff_images_as_pixelmatch_drew_them() {
    // A few of pixelmatch's diff images kept as PNGs, to look at and to compare whole.
    let dir = fixtures();
    for (pair, file, opts) in [
        ("aa-shift1-33x17", "pixelmatch-diff.png", DiffOptions::default()),
        ("render-torus-conventions", "pixelmatch-diff.png", DiffOptions::default()),
        ("alpha-shapes-0-28", "pixelmatch-diff-mask.png", DiffOptions { diff_mask: true, ..DiffOptions::default() }),
    ] {
        let a = read_rgba(&dir.join(pair).join("a.png")).unwrap();
        let b = read_rgba(&dir.join(pair).join("b.png")).unwrap();
        let r = diff(&a, &b, &DiffOptions { diff_image: true, ..opts }, None).unwrap();
        let expected = read_rgba(&dir.join(pair).join(file)).unwrap();
        assert!(r.diff_image.as_ref() == Some(&expected), "{pair}/{file}");
    }
}

#[test]
fn every_png_colour_type_decodes_as_pngjs_decodes_it() {
    let dir = fixtures().join("formats");
    let table = std::fs::read_to_string(dir.join("expected.tsv")).unwrap();
    let mut n = 0;
    for line in table.lines().filter(|l| !l.starts_with('#') && !l.is_empty()) {
        let cols: Vec<&str> = line.split('\t').collect();
        let [file, width, height, hash] = cols[..] else { panic!("bad line: {line}") };
        let img = read_rgba(&dir.join(file)).unwrap();
        assert_eq!(img.dimensions(), (width.parse().unwrap(), height.parse().unwrap()), "{file}");
        assert_eq!(fnv1a64(img.as_raw()), hash, "{file}: pixels differ from pngjs'");
        n += 1;
    }
    // grey 1/2/4/8/16 bit, grey+alpha 8/16, RGB 8/16, RGBA 16, palettes, colour keys
    assert_eq!(n, 14);
}
