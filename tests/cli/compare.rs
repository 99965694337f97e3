//! `reference`, `compare` and `sweep` as a user meets them: files written, exit
//! codes, messages naming the argument, nothing half-written, and the HTML pages
//! opened in a real browser (headless Chromium, Debian's `chromium`, which
//! `scripts/dev` installs): every image loaded with a non-zero size, the tables
//! present with their rows, a screenshot taken (kept in CARGO_TARGET_TMPDIR).

use crate::common;
use common::{bumpmap, files_in, stderr, stdout};
use std::path::{Path, PathBuf};
use std::process::Command;

fn scene(name: &str) -> String {
    format!("{}/scenes/{name}", env!("CARGO_MANIFEST_DIR"))
}

/// What the browser made of a page: its DOM after the scripts ran, and a screenshot.
struct Browsed {
    dom: String,
    screenshot: image::RgbaImage,
}

/// Opens `page` from disk in headless Chromium (no server), takes a 1400×1000
/// screenshot into CARGO_TARGET_TMPDIR/`shot` and dumps the DOM.
fn browse(page: &Path, shot: &str) -> Browsed {
    let path = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(shot);
    common::chromium(page, &[&format!("--screenshot={}", path.display()), "--window-size=1400,1000"], 5000);
    let screenshot = image::open(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display())).to_rgba8();
    let o = common::chromium(page, &["--dump-dom"], 5000);
    Browsed { dom: stdout(&o), screenshot }
}

/// The page's own check (its inline script): every image complete with a
/// non-zero natural width.
fn assert_images_loaded(b: &Browsed, count: usize) {
    let want = format!("<body data-images=\"loaded {count}\">");
    assert!(
        b.dom.contains(&want),
        "want {want}: an image did not load, or not {count} of them:\n{}",
        &b.dom[..b.dom.len().min(2000)]
    );
    let (w, h) = b.screenshot.dimensions();
    assert_eq!((w, h), (1400, 1000));
    // Something was drawn: many colours, not a blank page.
    let colours: std::collections::HashSet<[u8; 4]> = b.screenshot.pixels().map(|p| p.0).collect();
    assert!(colours.len() > 500, "{} colours in the screenshot", colours.len());
}

fn count(dom: &str, needle: &str) -> usize {
    dom.matches(needle).count()
}

#[test]
fn reference_writes_an_rgba_png_whose_alpha_is_the_coverage() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("ref.png");
    let o = bumpmap(&[
        "reference",
        &scene("sphere.toml"),
        "--set",
        "width=48",
        "--set",
        "height=48",
        "--samples",
        "3",
        "-o",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let img = image::open(&out).unwrap();
    assert_eq!(img.color(), image::ColorType::Rgba8, "RGBA: alpha carries the coverage");
    let img = img.to_rgba8();
    assert_eq!(img.get_pixel(24, 24).0[3], 255, "the sphere covers the centre");
    assert_eq!(img.get_pixel(0, 0).0[3], 0, "and not the corner");
    // 3×3 samples: pixels on the silhouette are partly covered (k/9).
    let partial = img.pixels().filter(|p| p[3] > 0 && p[3] < 255).count();
    assert!(partial > 20, "{partial} partly covered pixels");
    assert_eq!(files_in(dir.path()), ["ref.png"], "no temporary file left");
}

#[test]
fn reference_samples_out_of_range_name_the_argument_and_write_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("ref.png");
    for bad in ["0", "17", "two"] {
        let o = bumpmap(&["reference", "--samples", bad, "-o", out.to_str().unwrap()]);
        assert_eq!(o.status.code(), Some(2), "--samples {bad}");
        let e = stderr(&o);
        assert!(e.contains("--samples") && e.contains("1..=16"), "--samples {bad}: {e}");
    }
    let o = bumpmap(&["reference", "-o", dir.path().join("ref.jpg").to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("ending in .png"), "{}", stderr(&o));
    assert!(files_in(dir.path()).is_empty());
}

#[test]
fn compare_writes_every_file_and_its_page_opens_in_a_browser() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("cmp");
    let o = bumpmap(&[
        "compare",
        "--ablate",
        "--set",
        "width=96",
        "--set",
        "height=96",
        "--set",
        "mesh.subdivisions=2",
        "-o",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(
        files_in(&out),
        [
            "ablation-1-renormalize.png",
            "ablation-2-per-fragment-vectors.png",
            "ablation-3-exact-frame.png",
            "compare.png",
            "eye.png",
            "heatmap-eye-vs-reference.png",
            "heatmap-surface-local-vs-eye.png",
            "heatmap-surface-local-vs-reference.png",
            "index.html",
            "metrics.json",
            "reference.png",
            "surface-local.png",
        ]
    );
    assert_eq!(files_in(dir.path()), ["cmp"], "no staging folder left beside it");
    // The terminal table: a row per pair and the attribution.
    let table = stdout(&o);
    for row in ["surface_local_vs_reference", "eye_vs_reference", "surface_local_vs_eye", "per-fragment-vectors"] {
        assert!(table.contains(row), "{row} missing from:\n{table}");
    }
    // metrics.json: each pair with every metric, the scene, its hash, the device.
    let json: serde_json::Value = serde_json::from_slice(&std::fs::read(out.join("metrics.json")).unwrap()).unwrap();
    for pair in ["surface_local_vs_reference", "eye_vs_reference", "surface_local_vs_eye"] {
        let m = &json[pair];
        for key in ["max_abs", "mean_abs", "rmse", "compared", "over_1_fraction", "over_8_count"] {
            assert!(m[key].is_number(), "{pair}.{key}: {}", m[key]);
        }
        assert!(m["psnr"].is_number() || m["psnr"].is_null());
        assert_eq!(m["over"].as_array().unwrap().len(), 4, "over 1, 2, 4 and 8 levels");
        assert!(m["coverage_mismatch"]["total"].is_number());
    }
    // A coarse plane under a near light: surface-local is far off, eye exact.
    assert!(json["surface_local_vs_reference"]["mean_abs"].as_f64().unwrap() > 3.0);
    assert!(json["eye_vs_reference"]["max_abs"].as_f64().unwrap() <= 0.501);
    let toml = json["scene"]["toml"].as_str().unwrap();
    assert!(toml.contains("subdivisions = 2") && toml.contains("width = 96"), "{toml}");
    assert_eq!(json["scene"]["sha256"].as_str().unwrap().len(), 64);
    assert_eq!(json["scene"]["name"], "default");
    assert!(json["device"]["name"].as_str().unwrap().contains("llvmpipe"), "{}", json["device"]);
    assert!(json["device"]["driver"].is_string());
    let steps = json["ablation"]["steps"].as_array().unwrap();
    assert_eq!(steps.len(), 6);
    let shares: f64 = steps.iter().filter_map(|s| s["share"].as_f64()).sum();
    assert!((shares - 1.0).abs() < 1e-9, "shares sum to {shares}");
    assert!(steps.iter().all(|s| s["name"].is_string() && s["error"].is_number()));
    // The images: RGBA with coverage, the heatmaps and the sheet RGB.
    let eye = image::open(out.join("eye.png")).unwrap();
    assert_eq!((eye.width(), eye.height(), eye.color()), (96, 96, image::ColorType::Rgba8));
    let sheet = image::open(out.join("compare.png")).unwrap();
    assert!(sheet.width() > 3 * 256 && sheet.height() > 2 * 256, "{}×{}", sheet.width(), sheet.height());
    // The page, in a browser: its viewer decoded the 3 images, the attribution's 3
    // step images and the 3 heatmaps it carries (tests/cli/viewer.rs uses it); the
    // sheet is a link, not repeated on the page.
    let page = browse(&out.join("index.html"), "compare-index.png");
    assert_images_loaded(&page, 0);
    assert!(page.dom.contains("data-viewer=\"ready 9\""), "{}", &page.dom[..page.dom.len().min(3000)]);
    assert!(page.dom.contains("<a href=\"compare.png\">"), "the sheet is linked");
    assert!(page.dom.contains("id=\"metrics\""));
    for pair in ["surface_local_vs_reference", "eye_vs_reference", "surface_local_vs_eye"] {
        assert_eq!(count(&page.dom, &format!("data-pair=\"{pair}\"")), 1, "{pair} row");
    }
    assert!(page.dom.contains("id=\"ablation\""));
    assert_eq!(count(&page.dom, "data-step=\""), 6, "one attribution row per step");
}

#[test]
fn compare_measures_against_the_hand_computed_answer_on_the_orange_book_plane() {
    // reference.png is the exact answer rounded: the known pixels of
    // tests/gpu/render.rs (hand-computed from the Orange Book formulas) within
    // 0.5 level.
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("ob");
    let o = bumpmap(&["compare", &scene("orange-book-bumps.toml"), "-o", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let reference = image::open(out.join("reference.png")).unwrap().to_rgba8();
    for ((col, row), expected) in [
        ((0, 99), [248.797, 227.976, 140.529]),
        ((12, 87), [219.357, 198.536, 111.089]),
        ((17, 87), [158.232, 139.858, 62.684]),
        ((12, 92), [255.0, 232.576, 138.253]),
    ] {
        let p = reference.get_pixel(col, row).0;
        for ch in 0..3 {
            assert!(
                (p[ch] as f64 - expected[ch]).abs() <= 0.5,
                "({col},{row}) channel {ch}: {} vs {}",
                p[ch],
                expected[ch]
            );
        }
    }
}

#[test]
fn compare_into_an_existing_folder_replaces_its_files_and_keeps_the_others() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("cmp");
    std::fs::create_dir(&out).unwrap();
    std::fs::write(out.join("notes.txt"), b"mine").unwrap();
    std::fs::write(out.join("metrics.json"), b"old").unwrap();
    let o = bumpmap(&["compare", "--set", "width=24", "--set", "height=24", "-o", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(std::fs::read(out.join("notes.txt")).unwrap(), b"mine");
    assert_ne!(std::fs::read(out.join("metrics.json")).unwrap(), b"old");
    assert_eq!(files_in(dir.path()), ["cmp"]);
    // A file where the folder should be is an error naming it.
    let file = dir.path().join("file");
    std::fs::write(&file, b"x").unwrap();
    let o = bumpmap(&["compare", "-o", file.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("not a folder"), "{}", stderr(&o));
}

#[test]
fn sweep_writes_the_csv_plots_and_a_page_that_opens_in_a_browser() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("sw");
    let o = bumpmap(&[
        "sweep",
        "--vary",
        "mesh.subdivisions=2,4,8",
        "--vary",
        "bump.period=0.1,0.2",
        "--ablate",
        "--set",
        "width=64",
        "--set",
        "height=64",
        "-o",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    // Not a terminal: one plain line per point on stderr.
    assert_eq!(stderr(&o).lines().filter(|l| l.starts_with("point ")).count(), 6, "{}", stderr(&o));
    let mut expected = vec!["index.html".to_string(), "points".to_string(), "sweep.csv".to_string()];
    for m in ["coverage_mismatch", "max_abs", "mean_abs", "over_1_fraction", "over_8_fraction", "psnr", "rmse"] {
        expected.push(format!("plot-{m}.png"));
        expected.push(format!("plot-{m}.svg"));
    }
    expected.sort();
    assert_eq!(files_in(&out), expected);
    // Each point's images and numbers, for the page's viewer.
    assert_eq!(files_in(&out.join("points")), ["0000.js", "0001.js", "0002.js", "0003.js", "0004.js", "0005.js"]);
    let csv = std::fs::read_to_string(out.join("sweep.csv")).unwrap();
    let mut rows = csv.lines();
    let header: Vec<&str> = rows.next().unwrap().split(',').collect();
    assert_eq!(header[..2], ["mesh.subdivisions", "bump.period"]);
    // 3 pairs × 14 metrics, then the attribution's 6 steps × error and share, then the device and driver.
    assert_eq!(header.len(), 2 + 3 * 14 + 6 * 2 + 2);
    assert_eq!(
        header[header.len() - 4..],
        ["ablation.no-rounding.error", "ablation.no-rounding.share", "device", "driver"]
    );
    let column = |name: &str| header.iter().position(|h| *h == name).unwrap_or_else(|| panic!("no column {name}"));
    let (local, eye) = (column("surface_local_vs_reference.mean_abs"), column("eye_vs_reference.mean_abs"));
    column("surface_local_vs_eye.over_8_fraction");
    // The device's name holds commas: read the rows as CSV.
    let rows: Vec<Vec<String>> = csv::Reader::from_reader(csv.as_bytes())
        .records()
        .map(|r| r.unwrap().iter().map(str::to_owned).collect())
        .collect();
    assert_eq!(rows.len(), 6);
    for row in &rows {
        assert_eq!(row.len(), header.len());
        assert_eq!(row[header.len() - 2..], ["llvmpipe (LLVM 15.0.6, 256 bits) · Mesa 22.3.6", "llvmpipe"]);
        let shares: f64 = header
            .iter()
            .zip(row)
            .filter(|(h, v)| h.ends_with(".share") && !v.is_empty())
            .map(|(_, v)| v.parse::<f64>().unwrap())
            .sum();
        assert!((shares - 1.0).abs() < 1e-9, "the shares of a point sum to {shares}");
    }
    let at = |r: usize, c: usize| rows[r][c].as_str();
    assert_eq!((at(0, 0), at(0, 1), at(5, 0), at(5, 1)), ("2", "0.1", "8", "0.2"), "row-major order");
    // Finer meshes bring surface-local toward the exact answer; eye is exact on a
    // plane at every subdivision (the rounding floor, ~0.25).
    for period in 0..2 {
        let means: Vec<f64> = (0..3).map(|i| rows[2 * i + period][local].parse().unwrap()).collect();
        assert!(means[0] > means[1] && means[1] > means[2], "surface-local mean_abs {means:?}");
        for i in 0..3 {
            let e: f64 = rows[2 * i + period][eye].parse().unwrap();
            assert!(e < 0.3, "eye mean_abs {e}");
        }
    }
    let svg = std::fs::read_to_string(out.join("plot-mean_abs.svg")).unwrap();
    assert!(svg.starts_with("<svg") && svg.contains("mesh.subdivisions"), "the SVG is labelled");
    let page = browse(&out.join("index.html"), "sweep-index.png");
    assert_images_loaded(&page, 7);
    assert!(page.dom.contains("id=\"sweep\""));
    assert_eq!(count(&page.dom, "<tr data-point=\""), 6, "one row per point");
}

#[test]
fn bad_vary_arguments_name_the_argument_exit_2_and_write_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("sw");
    let cases: [(&[&str], &str); 6] = [
        (&["--vary", "mesh.subdivisons=2,4"], "--vary mesh.subdivisons=2,4: --set mesh.subdivisons=2: unknown key mesh.subdivisons (did you mean mesh.subdivisions?)"),
        (&["--vary", "mesh.subdivisions=2,0"], "--vary mesh.subdivisions=2,0: --set mesh.subdivisions=0: mesh.subdivisions = 0 is out of range"),
        (&["--vary", "mesh.subdivisions="], "--vary mesh.subdivisions=: no values for mesh.subdivisions"),
        (&["--vary", "mesh.subdivisions=2,,4"], "--vary mesh.subdivisions=2,,4: value 2 of mesh.subdivisions is empty"),
        (&["--vary", "width=1,2", "--vary", "width=3"], "--vary width=3: width is varied twice"),
        (&["--vary", "bump.period"], "--vary bump.period: expected KEY=V1,V2,…"),
    ];
    for (args, message) in cases {
        let mut all = vec!["sweep"];
        all.extend_from_slice(args);
        all.extend(["-o", out.to_str().unwrap()]);
        let o = bumpmap(&all);
        assert_eq!(o.status.code(), Some(2), "{args:?}");
        assert!(stderr(&o).contains(message), "{args:?}:\n{}\nshould contain\n{message}", stderr(&o));
        assert!(files_in(dir.path()).is_empty(), "{args:?} left {:?}", files_in(dir.path()));
    }
    // 101 × 100 points: above the 10 000 allowed.
    let many = |key: &str, n: usize| format!("{key}={}", (1..=n).map(|i| i.to_string()).collect::<Vec<_>>().join(","));
    let o =
        bumpmap(&["sweep", "--vary", &many("width", 101), "--vary", &many("height", 100), "-o", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("error: the grid has 10100 points, more than the 10000 allowed"), "{}", stderr(&o));
    let o = bumpmap(&["sweep", "-o", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2), "--vary is required");
    assert!(stderr(&o).contains("--vary"), "{}", stderr(&o));
    assert!(files_in(dir.path()).is_empty());
}

#[test]
fn an_interrupted_sweep_leaves_no_folder_and_no_staging_folder() {
    let dir = tempfile::tempdir().unwrap();
    let values: Vec<String> = (1..=400).map(|i| i.to_string()).collect();
    let mut child = Command::new(env!("CARGO_BIN_EXE_bumpmap"))
        .args(["sweep", "--vary", &format!("mesh.subdivisions={}", values.join(",")), "--set", "width=64"])
        .args(["--set", "height=64", "-o", "sw"])
        .current_dir(dir.path())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    // Wait for three points to finish (one plain line each on stderr), then SIGTERM.
    let mut err = std::io::BufReader::new(child.stderr.take().unwrap());
    let mut lines = Vec::new();
    while lines.iter().filter(|l: &&String| l.starts_with("point ")).count() < 3 {
        let mut line = String::new();
        assert!(std::io::BufRead::read_line(&mut err, &mut line).unwrap() > 0, "sweep ended early: {lines:?}");
        lines.push(line);
    }
    Command::new("kill").args(["-TERM", &child.id().to_string()]).status().unwrap();
    let mut rest = String::new();
    std::io::Read::read_to_string(&mut err, &mut rest).unwrap();
    let status = child.wait().unwrap();
    assert_eq!(status.code(), Some(143), "{rest}");
    assert!(rest.contains("interrupted by SIGTERM") && rest.contains("nothing was written to sw"), "{rest}");
    assert!(files_in(dir.path()).is_empty(), "left {:?}", files_in(dir.path()));
}

#[test]
fn compare_runs_on_either_driver_records_it_and_measures_the_drivers_own_difference() {
    // The default scene at 512×512. Measured: between the drivers, surface-local is
    // at most 1 level and eye 2 levels apart (mean 0.036 and 0.041), and 2 pixels of
    // the plane's edge are covered by lavapipe only; between the conventions,
    // 107 levels (mean 1.311): thirty times the drivers' noise floor.
    let dir = tempfile::tempdir().unwrap();
    let metrics = |out: &Path| -> serde_json::Value {
        serde_json::from_str(&std::fs::read_to_string(out.join("metrics.json")).unwrap()).unwrap()
    };
    let on_swiftshader = dir.path().join("swiftshader");
    let o = bumpmap(&["--device", "swiftshader", "compare", "-o", on_swiftshader.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let m = metrics(&on_swiftshader);
    assert_eq!(m["device"]["driver_key"], "swiftshader");
    assert_eq!(m["device"]["describe"], "SwiftShader Device (Subzero) · SwiftShader driver");
    assert!(m.get("across_drivers").is_none(), "only when asked for");

    let both = dir.path().join("both");
    let o = bumpmap(&["compare", "--across-drivers", "swiftshader", "-o", both.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let m = metrics(&both);
    assert_eq!(m["device"]["driver_key"], "llvmpipe");
    let a = &m["across_drivers"];
    assert_eq!(a["device"]["driver_key"], "swiftshader");
    let number = |v: &serde_json::Value| v.as_f64().unwrap();
    assert_eq!((number(&a["surface_local"]["max_abs"]), number(&a["eye"]["max_abs"])), (1.0, 2.0), "{a}");
    assert!(number(&a["surface_local"]["mean_abs"]) < 0.05 && number(&a["eye"]["mean_abs"]) < 0.05, "{a}");
    assert_eq!(
        (a["eye"]["coverage_mismatch"]["first_only"].as_u64(), a["eye"]["coverage_mismatch"]["total"].as_u64()),
        (Some(2), Some(2))
    );
    let conventions = number(&m["surface_local_vs_eye"]["mean_abs"]);
    assert!(conventions > 25.0 * number(&a["eye"]["mean_abs"]), "the conventions' {conventions} against the drivers'");
    // Both printed beside the conventions' pairs.
    let table = stdout(&o);
    for row in ["surface_local_vs_eye ", "surface_local vs swiftshader ", "eye vs swiftshader "] {
        assert!(table.lines().any(|l| l.starts_with(row)), "{row} in\n{table}");
    }
    let o = bumpmap(&["compare", "--across-drivers", "no-such-gpu", "-o", dir.path().join("x").to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("--across-drivers no-such-gpu: no Vulkan device matches --device \"no-such-gpu\""),
        "{}",
        stderr(&o)
    );
    assert!(!dir.path().join("x").exists(), "nothing written");
}

#[test]
fn over_the_budget_compare_runs_in_bands_and_writes_the_whole_runs_pixels_and_numbers() {
    // The 512² sphere: whole images need 42 MB (160 B a pixel); under --max-memory
    // 10M the bands get what the sheet's pictures (4.7 MB) leave: 89 rows of 512
    // pixels at 108 B, 6 bands. On SwiftShader a band's pixels are the whole frame's
    // byte for byte, so every file holds the same pixels and metrics.json the same
    // numbers (on lavapipe a few pixels in 10⁴ are 1 level off: tests/gpu).
    let dir = tempfile::tempdir().unwrap();
    let out = |name: &str| dir.path().join(name).to_str().unwrap().to_string();
    let run = |extra: &[&str], name: &str| {
        let o = out(name);
        let mut args = vec!["--device", "swiftshader"];
        args.extend_from_slice(extra);
        args.extend(["compare", "scenes/sphere.toml", "-o", o.as_str()]);
        let output = bumpmap(&args);
        assert!(output.status.success(), "{}", stderr(&output));
        stdout(&output)
    };
    let banded = run(&["--max-memory", "10M"], "banded");
    assert!(
        banded.contains("(compared in bands of 89 rows: the whole images would not fit the memory budget)"),
        "{banded}"
    );
    let whole = run(&[], "whole");
    assert!(!whole.contains("compared in bands"), "{whole}");
    let table = |s: &str| s.lines().take(4).collect::<Vec<_>>().join("\n");
    assert_eq!(table(&banded), table(&whole));
    assert_eq!(files_in(&dir.path().join("banded")), files_in(&dir.path().join("whole")));
    for file in [
        "surface-local.png",
        "eye.png",
        "reference.png",
        "heatmap-surface-local-vs-reference.png",
        "heatmap-eye-vs-reference.png",
        "heatmap-surface-local-vs-eye.png",
        "compare.png",
    ] {
        let read = |name: &str| bumpmap::png_io::read_rgba(&dir.path().join(name).join(file)).unwrap();
        let (b, w) = (read("banded"), read("whole"));
        assert_eq!(b.dimensions(), w.dimensions(), "{file}");
        assert!(b.as_raw() == w.as_raw(), "{file}: the banded run's pixels differ");
    }
    let json = |name: &str| {
        let text = std::fs::read_to_string(dir.path().join(name).join("metrics.json")).unwrap();
        let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
        v.as_object_mut().unwrap().remove("timings_ms");
        v
    };
    assert_eq!(json("banded"), json("whole"));
    let page = std::fs::read_to_string(dir.path().join("banded/index.html")).unwrap();
    assert!(page.contains("Compared in bands of 89 rows (the full images would not fit the memory budget)"));
    assert!(page.contains("<a href=\"surface-local.png\">surface-local.png</a>"), "the full images are linked");
}

#[test]
fn a_sweep_over_the_budget_compares_its_points_in_bands_with_the_same_numbers() {
    // The sphere 128 and 256 wide, 256 high: whole, 5.2 and 10.5 MB (160 B a pixel) and the mesh,
    // both over --max-memory 5M, so both points run in bands. On SwiftShader the
    // bands' pixels are the whole frames', so sweep.csv is the whole run's, byte for
    // byte; the points' viewer files embed the sheet's pictures, no (s, t).
    let dir = tempfile::tempdir().unwrap();
    let run = |extra: &[&str], name: &str| {
        let out = dir.path().join(name);
        let mut args = vec!["--device", "swiftshader"];
        args.extend_from_slice(extra);
        args.extend(["sweep", "scenes/sphere.toml", "--vary", "width=128,256", "--set", "height=256", "-o"]);
        args.push(out.to_str().unwrap());
        let o = bumpmap(&args);
        assert!(o.status.success(), "{}", stderr(&o));
        out
    };
    let (banded, whole) = (run(&["--max-memory", "5M"], "banded"), run(&[], "whole"));
    let csv = |dir: &Path| std::fs::read_to_string(dir.join("sweep.csv")).unwrap();
    assert_eq!(csv(&banded), csv(&whole));
    assert_eq!(files_in(&banded.join("points")), ["0000.js", "0001.js"]);
    let point = |dir: &Path| std::fs::read_to_string(dir.join("points/0001.js")).unwrap();
    assert!(point(&whole).contains("\"st\":{"), "the whole run's point has its (s, t)");
    assert!(point(&banded).contains("\"st\":null"), "the banded point has none");
}
