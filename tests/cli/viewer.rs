//! The pages' image viewer in a real browser (headless Chromium through WebDriver,
//! `common::webdriver`), used as a person uses it: the report pages opened from
//! disk (`file://`, no server), the views switched with the buttons and the keys,
//! the divider dragged, the wheel turned, the pointer moved over a pixel. What the
//! page shows is read back from its canvases and held to the PNG files it should
//! show, pixel for pixel; the inspector's numbers to the files' and the exact
//! `(s, t)`. Screenshots go to CARGO_TARGET_TMPDIR.

use crate::common::webdriver::{Browser, Element};
use crate::common::{bumpmap, stderr};
use serde_json::json;
use std::path::{Path, PathBuf};

/// A pane of the viewer as drawn: its canvas's pixels, where image pixel (0, 0)'s
/// corner is on it, and how many canvas pixels an image pixel takes.
pub struct Drawn {
    pub canvas: image::RgbaImage,
    pub ox: i64,
    pub oy: i64,
    pub zoom: f64,
}

/// The pane `css` (a `.bmv-pane`) as drawn now.
pub fn drawn(browser: &Browser, css: &str) -> Drawn {
    browser.settle();
    let canvas = browser.canvas_pixels(&format!("{css} canvas"));
    let t = browser.run(
        "const f = document.querySelector(arguments[0] + ' .bmv-frame').dataset; return [f.ox, f.oy, f.zoom];",
        json!([css]),
    );
    let num = |i: usize| t[i].as_str().unwrap().parse::<f64>().unwrap();
    Drawn { canvas, ox: num(0) as i64, oy: num(1) as i64, zoom: num(2) }
}

impl Drawn {
    /// The image pixel under canvas pixel `(cx, cy)`.
    pub fn pixel_at(&self, cx: u32, cy: u32) -> (i64, i64) {
        (
            ((cx as i64 - self.ox) as f64 / self.zoom).floor() as i64,
            ((cy as i64 - self.oy) as f64 / self.zoom).floor() as i64,
        )
    }

    /// Asserts that every canvas pixel in columns `columns` over the image shows
    /// `expected`'s RGB at the image pixel under it; returns how many it checked.
    pub fn assert_shows(&self, expected: &image::RgbaImage, columns: std::ops::Range<u32>, what: &str) -> usize {
        let mut checked = 0;
        for cy in 0..self.canvas.height() {
            for cx in columns.clone() {
                let (x, y) = self.pixel_at(cx, cy);
                if x < 0 || y < 0 || x >= expected.width() as i64 || y >= expected.height() as i64 {
                    continue;
                }
                let want = expected.get_pixel(x as u32, y as u32).0;
                let got = self.canvas.get_pixel(cx, cy).0;
                assert_eq!(
                    got[..3],
                    want[..3],
                    "{what}: canvas ({cx}, {cy}) shows image ({x}, {y}) as {got:?}, the file has {want:?}"
                );
                assert_eq!(got[3], 255, "{what}: drawn opaque");
                checked += 1;
            }
        }
        checked
    }
}

/// Opens `page` from disk and waits for its viewer to have decoded `images` images.
pub fn open(page: &Path, images: usize) -> Browser {
    let browser = Browser::start(1400, 1000);
    browser.goto(&format!("file://{}", page.canonicalize().unwrap().display()));
    let want = format!("ready {images}");
    let state = browser.wait_for("the viewer", 30.0, "const v = document.querySelector('.bmv'); return v && v.dataset.viewer && v.dataset.viewer !== '' ? v.dataset.viewer : null;");
    assert_eq!(state.as_str().unwrap(), want, "the viewer's state");
    browser
}

pub fn shot(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(name)
}

pub fn png(path: &Path) -> image::RgbaImage {
    image::open(path).unwrap_or_else(|e| panic!("{}: {e}", path.display())).to_rgba8()
}

/// The inspector's fields now: x, y, each image's RGB, each pair's |Δ|, (s, t).
fn inspector(browser: &Browser) -> serde_json::Value {
    browser.run(
        "const box = document.querySelector('[data-inspector]');
         const rgb = {}, delta = {};
         for (const r of box.querySelectorAll('tr[data-image]')) rgb[r.dataset.image] = r.dataset.rgb || null;
         for (const r of box.querySelectorAll('tr[data-pair]')) delta[r.dataset.pair] = r.dataset.delta || null;
         const st = box.querySelector('tr[data-field=st] td');
         return {x: box.dataset.x, y: box.dataset.y, rgb, delta, st: st ? st.textContent : null};",
        json!([]),
    )
}

fn button(browser: &Browser, css: &str) -> Element {
    browser.find(css)
}

#[test]
fn the_compare_page_from_disk_shows_the_files_pixels_and_swipes_blinks_zooms_pans_and_inspects() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("cmp");
    let o = bumpmap(&[
        "compare",
        "--ablate",
        "--set",
        "width=96",
        "--set",
        "height=80",
        "--set",
        "mesh.subdivisions=2",
        "--set",
        "background=[0.1,0.2,0.3]",
        "-o",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    // 3 images, the 3 steps of the attribution, the 3 heatmaps.
    let b = open(&out.join("index.html"), 9);
    let [local, eye, reference] = ["surface-local.png", "eye.png", "reference.png"].map(|f| png(&out.join(f)));

    // Side by side, at the largest whole zoom that fits: every pixel as the files have it,
    // the background included (the scene's, not the page's: alpha is coverage only).
    for (id, file) in [("surface-local", &local), ("eye", &eye), ("reference", &reference)] {
        let d = drawn(&b, &format!(".bmv-pane[data-image='{id}']"));
        assert!(d.zoom >= 2.0 && d.zoom.fract() == 0.0, "{id}: zoom {}", d.zoom);
        let n = d.assert_shows(file, 0..d.canvas.width(), id);
        assert!(n as f64 >= 0.95 * 96.0 * 80.0 * d.zoom * d.zoom, "{id}: {n} canvas pixels checked");
    }
    // The corner is uncovered (alpha 0): it shows the scene's background, (0.1, 0.2, 0.3) · 255.
    let corner = local.get_pixel(0, 0).0;
    assert_eq!(corner[3], 0);
    assert!([25.5, 51.0, 76.5].iter().zip(corner).all(|(w, g)| (w - g as f64).abs() <= 1.0), "{corner:?}");
    b.screenshot(&shot("viewer-compare-side.png"));

    // 1:1, then the inspector over a pixel of the surface.
    b.click(&button(&b, "[data-zoom='1']"));
    let pane = b.find(".bmv-pane[data-image='eye'] canvas");
    let d = drawn(&b, ".bmv-pane[data-image='eye']");
    assert_eq!(d.zoom, 1.0);
    d.assert_shows(&eye, 0..d.canvas.width(), "eye at 1:1");
    // The pixel under the pointer is the one the inspector shows (the canvas is
    // 1:1 with CSS pixels here: one device pixel each).
    let (px, py) = b.hover(&pane, (d.ox + 61) as f64 + 0.5, (d.oy + 47) as f64 + 0.5);
    let (x, y) = d.pixel_at(px as u32, py as u32);
    assert!((60..=62).contains(&x) && (46..=48).contains(&y), "the pointer went to ({px}, {py}): pixel ({x}, {y})");
    let i = b.wait_for("the inspector", 5.0, "return document.querySelector('[data-inspector]').dataset.x || null;");
    assert_eq!(i.as_str().unwrap(), x.to_string());
    let i = inspector(&b);
    assert_eq!(i["y"], y.to_string());
    assert_inspector_values(&i, (x, y), [&local, &eye, &reference]);
    // (s, t): the reference tracer's, at that pixel centre.
    let json: serde_json::Value = serde_json::from_slice(&std::fs::read(out.join("metrics.json")).unwrap()).unwrap();
    let scene = bumpmap::scene::Scene::parse(json["scene"]["toml"].as_str().unwrap(), "metrics.json", &[]).unwrap();
    let st = bumpmap::reference::surface_params(&scene).unwrap()[(y * 96 + x) as usize];
    assert_eq!(i["st"], format!("({:.4}, {:.4})", st[0], st[1]));

    // The wheel zooms in about the pointer: the pixel under it stays under it.
    b.wheel(&pane, (d.ox + x) as f64 + 0.5, (d.oy + y) as f64 + 0.5, -100);
    b.wait_for("zoom 2", 5.0, "return document.querySelector('.bmv').dataset.zoom === '2';");
    let z = drawn(&b, ".bmv-pane[data-image='eye']");
    assert_eq!(z.pixel_at((d.ox + x) as u32, (d.oy + y) as u32), (x, y), "zoomed about the pointer");
    z.assert_shows(&eye, 0..z.canvas.width(), "eye at 2:1");
    // Every pane zoomed with it.
    assert_eq!(drawn(&b, ".bmv-pane[data-image='reference']").zoom, 2.0);

    // A drag pans every pane by as much.
    b.drag(&pane, (20.0, 20.0), (-30.0, 12.0), 5);
    let panned = drawn(&b, ".bmv-pane[data-image='surface-local']");
    assert_eq!((panned.ox - z.ox, panned.oy - z.oy), (-30, 12), "pan");
    panned.assert_shows(&local, 0..panned.canvas.width(), "surface-local panned");

    // Swipe: surface-local left of the divider, eye right of it; dragging the divider moves the split.
    b.click(&button(&b, "[data-mode='swipe']"));
    b.click(&button(&b, "[data-zoom='fit']"));
    let handle = b.find("[data-handle]");
    let split = |b: &Browser| {
        b.run("return Number(document.querySelector('.bmv-pane[data-swipe] .bmv-frame').dataset.split);", json!([]))
            .as_i64()
            .unwrap()
    };
    let before = split(&b);
    let frame = b.rect(&b.find(".bmv-pane[data-swipe] .bmv-frame"));
    assert!((before as f64 - frame.2 / 2.0).abs() <= 2.0, "the divider starts half way: {before} of {}", frame.2);
    b.drag(&handle, (11.0, 22.0), (-90.0, 0.0), 6);
    let after = split(&b);
    assert!((after - (before - 90)).abs() <= 1, "the divider moved with the drag: {before} → {after}");
    // The divider line (inside the frame's 1-pixel border) is drawn at the split, the handle on it.
    let line_x = b.rect(&b.find("[data-divider]")).0 - frame.0 - 1.0;
    assert!((line_x - after as f64).abs() <= 1.0, "the divider is at the split: {line_x} vs {after}");
    let handle = b.rect(&handle);
    assert!(
        handle.0 < frame.0 + 1.0 + after as f64 && handle.0 + handle.2 > frame.0 + 1.0 + after as f64,
        "the handle straddles it"
    );
    b.hover(&b.find("h1"), 5.0, 5.0); // the pixel marker goes with the pointer
    let s = drawn(&b, ".bmv-pane[data-swipe]");
    let (left, right) = (
        s.assert_shows(&local, 0..after as u32, "swipe left"),
        s.assert_shows(&eye, after as u32..s.canvas.width(), "swipe right"),
    );
    assert!(left > 1000 && right > 1000, "{left} and {right} pixels checked each side");
    b.screenshot(&shot("viewer-compare-swipe.png"));

    // Blink: keys 1, 2, 3.
    for (key, id) in [("2", "eye"), ("3", "reference"), ("1", "surface-local")] {
        b.press(key);
        let shown = b.wait_for(&format!("key {key}"), 5.0, "const p = document.querySelector('.bmv-pane[data-image]'); return document.querySelector('.bmv').dataset.mode === 'blink' && p ? p.dataset.image : null;");
        assert_eq!(shown.as_str().unwrap(), id, "key {key}");
    }

    // The heatmaps: bumpmap's own, at the render's own size (the file's map, pixel for pixel), the scale beside them.
    b.click(&button(&b, "[data-mode='heatmap']"));
    for kind in ["surface-local-vs-reference", "eye-vs-reference", "surface-local-vs-eye"] {
        let file = png(&out.join(format!("heatmap-{kind}.png")));
        let map = image::imageops::crop_imm(&file, 0, 0, 96, 80).to_image();
        let d = drawn(&b, &format!(".bmv-pane[data-heatmap='{}']", kind.replace('-', "_")));
        assert!(d.zoom >= 1.0, "never shrunk");
        d.assert_shows(&map, 0..d.canvas.width(), kind);
    }
    assert!(
        b.run("return document.querySelector('[data-scale]').offsetHeight > 200;", json!([])).as_bool().unwrap(),
        "the colour bar shows, apart from the images"
    );
    b.screenshot(&shot("viewer-compare-heatmaps.png"));

    // The attribution's buttons swipe between a step and the one before.
    b.click(&b.find("[data-view-a='ablation-1'][data-view-b='ablation-2']"));
    let sel = b.run("return [document.querySelector('.bmv').dataset.mode, document.querySelector('[data-swipe=a]').value, document.querySelector('[data-swipe=b]').value];", json!([]));
    assert_eq!(sel, json!(["swipe", "ablation-1", "ablation-2"]));
    let s = drawn(&b, ".bmv-pane[data-swipe]");
    s.assert_shows(
        &png(&out.join("ablation-2-per-fragment-vectors.png")),
        s.canvas.width() - 40..s.canvas.width(),
        "step 2",
    );

    // The metrics table has the numbers of metrics.json.
    let row = b.run("return [...document.querySelectorAll('#metrics tr[data-pair=surface_local_vs_reference] td')].map(t => t.textContent);", json!([]));
    assert_eq!(row[2], format!("{:.2}", json["surface_local_vs_reference"]["max_abs"].as_f64().unwrap()));
    assert_eq!(row[3], format!("{:.3}", json["surface_local_vs_reference"]["mean_abs"].as_f64().unwrap()));
}

/// `bumpmap render` of the default scene with `sets` (each `KEY=VALUE`) in `convention`, as RGBA.
fn render(dir: &Path, sets: &[String], convention: &str) -> image::RgbaImage {
    let out = dir.join(format!("render-{}-{convention}.png", sets.join("_").replace(['/', '[', ']', ','], "-")));
    let mut args =
        vec!["render".to_string(), "--convention".into(), convention.into(), "-o".into(), out.display().to_string()];
    for s in sets {
        args.extend(["--set".to_string(), s.clone()]);
    }
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    let o = bumpmap(&args);
    assert!(o.status.success(), "{}", stderr(&o));
    png(&out)
}

#[test]
fn the_sweep_page_from_disk_shows_the_images_of_the_point_clicked_in_the_table_or_a_plot() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("sw");
    let size = ["width=72".to_string(), "height=64".to_string()];
    let mut args: Vec<String> =
        ["sweep", "--vary", "mesh.subdivisions=2,8", "--vary", "bump.period=0.1,0.25"].map(String::from).to_vec();
    for s in &size {
        args.extend(["--set".to_string(), s.clone()]);
    }
    args.extend(["-o".to_string(), out.display().to_string()]);
    let o = bumpmap(&args.iter().map(String::as_str).collect::<Vec<_>>());
    assert!(o.status.success(), "{}", stderr(&o));
    // Point 0 is shown at first: 3 images and 3 heatmaps.
    let b = open(&out.join("index.html"), 6);
    let point = |b: &Browser, n: usize| {
        b.wait_for(
            &format!("point {n}"),
            20.0,
            &format!("return document.getElementById('viewer').dataset.point === '{n}';"),
        );
    };
    point(&b, 0);
    let check = |b: &Browser, sets: &[&str], what: &str| {
        let mut all: Vec<String> = size.to_vec();
        all.extend(sets.iter().map(|s| s.to_string()));
        for (id, convention) in [("surface-local", "surface-local"), ("eye", "eye")] {
            let want = render(dir.path(), &all, convention);
            let d = drawn(b, &format!(".bmv-pane[data-image='{id}']"));
            let n = d.assert_shows(&want, 0..d.canvas.width(), &format!("{what}, {id}"));
            assert!(n >= 72 * 64, "{what}: {n} pixels checked");
        }
    };
    check(&b, &["mesh.subdivisions=2", "bump.period=0.1"], "point 0");
    // A row of the table: point 3 (mesh.subdivisions=8, bump.period=0.25).
    b.click(&b.find("#sweep tr[data-point='3']"));
    point(&b, 3);
    check(&b, &["mesh.subdivisions=8", "bump.period=0.25"], "point 3, from the table");
    let title = b.run("return document.getElementById('point-title').textContent;", json!([]));
    assert_eq!(title, "Point 4: mesh.subdivisions=8 bump.period=0.25");
    assert_eq!(b.run("return document.querySelectorAll('#sweep tr.shown').length;", json!([])), 1);
    // A point of a plot: point 1 (mesh.subdivisions=2, bump.period=0.25) on the mean_abs plot.
    let spot = b.find("[data-plot='mean_abs'] .spot[data-point='1']");
    b.run("arguments[0].scrollIntoView({block: 'center'});", json!([spot.0]));
    let r = b.rect(&spot);
    b.click_at(&spot, r.2 / 2.0, r.3 / 2.0);
    point(&b, 1);
    check(&b, &["mesh.subdivisions=2", "bump.period=0.25"], "point 1, from the plot");
    // The spot sits on the plot.
    let img = b.rect(&b.find("[data-plot='mean_abs'] img"));
    assert!(
        r.0 > img.0 && r.0 + r.2 < img.0 + img.2 && r.1 > img.1 && r.1 + r.3 < img.1 + img.3,
        "the spot is on the plot"
    );
    b.screenshot(&shot("viewer-sweep.png"));
    // The plots fit the window two abreast.
    assert!(img.2 < 700.0, "a plot is {} px wide in a 1400 px window", img.2);
}

/// What the pixel inspector `shown` (its dataset, as read back) must say at pixel
/// `(x, y)` of the three PNGs `[surface-local, eye, reference]`: each RGB, and the
/// largest channel |Δ| of two pairs.
pub(crate) fn assert_inspector_values(shown: &serde_json::Value, (x, y): (i64, i64), images: [&image::RgbaImage; 3]) {
    let at = |img: &image::RgbaImage| img.get_pixel(x as u32, y as u32).0;
    let rgb = |img: &image::RgbaImage| {
        let p = at(img);
        format!("{},{},{}", p[0], p[1], p[2])
    };
    let [local, eye, reference] = images;
    assert_eq!(shown["rgb"]["surface-local"], rgb(local));
    assert_eq!(shown["rgb"]["eye"], rgb(eye));
    assert_eq!(shown["rgb"]["reference"], rgb(reference));
    let delta = |a: &image::RgbaImage, b: &image::RgbaImage| {
        let (p, q) = (at(a), at(b));
        (0..3).map(|c| (p[c] as i32 - q[c] as i32).abs()).max().unwrap().to_string()
    };
    assert_eq!(shown["delta"]["surface_local_vs_eye"], delta(local, eye));
    assert_eq!(shown["delta"]["eye_vs_reference"], delta(eye, reference));
}
