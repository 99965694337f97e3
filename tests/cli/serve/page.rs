//! The page of `bumpmap serve` in a real browser (headless Chromium through
//! WebDriver), used as a person uses it: opened from the printed URL with its
//! token, a slider clicked, a value typed, the TOML edited, the divider dragged,
//! the pointer over a pixel, the URL reloaded. What it draws is read back from the
//! canvas and held to `bumpmap render` of the same scene, pixel for pixel.
//! Screenshots go to CARGO_TARGET_TMPDIR.

use super::Served;
use crate::common::webdriver::Browser;
use crate::common::{bumpmap, stderr};
use crate::viewer::{drawn, png, shot};
use serde_json::json;
use std::path::Path;

/// The page's scene overrides now (`set=` of its requests, `--set` of its command line).
fn sets(b: &Browser) -> Vec<String> {
    let v = b.run("return window.bumpmapPage.setsOf();", json!([]));
    v.as_array().unwrap().iter().map(|s| s.as_str().unwrap().to_string()).collect()
}

/// Waits until the pair on screen is of the page's latest change and its reference has arrived.
fn wait_settled(b: &Browser, what: &str) {
    b.wait_for(
        what,
        60.0,
        "const p = window.bumpmapPage, v = document.querySelector('#viewer');
         return p && p.seq > 0 && p.shownPair === p.seq && v.dataset.reference === 'ready'
           && Number(v.dataset.referenceSeq) === p.seq;",
    );
}

/// `bumpmap render` of the server's scene with `sets`, in `convention`.
fn render(dir: &Path, sets: &[String], convention: &str) -> image::RgbaImage {
    let out = dir.join(format!("render-{convention}-{}.png", sets.len()));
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

fn text(b: &Browser, css: &str) -> String {
    b.run("const e = document.querySelector(arguments[0]); return e ? e.textContent : null;", json!([css]))
        .as_str()
        .unwrap_or_default()
        .to_string()
}

#[test]
fn the_serve_page_renders_what_render_writes_and_syncs_controls_editor_url_errors_swipe_and_inspector() {
    let dir = tempfile::tempdir().unwrap();
    let server_sets = ["width=120", "height=90"];
    let served = Served::start(&["--set", server_sets[0], "--set", server_sets[1]]);
    let b = Browser::start(1800, 1100);
    b.goto(&format!("http://{}/?token={}", served.addr, served.token));
    wait_settled(&b, "the first pair and its reference");
    assert_eq!(sets(&b), Vec::<String>::new(), "the server's scene");
    assert_eq!(text(&b, "#command"), "bumpmap compare --set width=120 --set height=90 -o compare-out/");

    // Controls come from the schema: the chosen variants' keys only.
    let shown = b.run(
        "return [...document.querySelectorAll('fieldset[data-table=bump] .ctl:not([hidden])')].map(e => e.dataset.key);",
        json!([]),
    );
    assert_eq!(shown, json!(["bump.pattern", "bump.amplitude", "bump.period", "bump.center", "bump.time"]));

    // A click on the light's z slider moves the light; the new pair comes.
    let before = b.run("return window.bumpmapPage.shownPair;", json!([])).as_i64().unwrap();
    let slider = b.find(".ctl[data-key='light.position'] .part:nth-of-type(3) input[type=range]");
    let r = b.rect(&slider);
    b.click_at(&slider, r.2 * 0.7, r.3 / 2.0);
    wait_settled(&b, "the pair after the slider");
    assert!(b.run("return window.bumpmapPage.shownPair;", json!([])).as_i64().unwrap() > before);
    let moved = sets(&b);
    assert_eq!(moved.len(), 1, "{moved:?}");
    // The click put the thumb at 70% of the slider's span, −2.9 ± 4·2.9: z = 2.2.
    assert_eq!(moved, ["light.position=[0.2, 0.3, 2.2]"]);
    // The editor follows the control.
    let z = moved[0].trim_start_matches("light.position=").to_string();
    let toml = b.run("return document.querySelector('#toml').value;", json!([])).as_str().unwrap().to_string();
    assert!(toml.contains(&format!("position = {z}")), "{toml}");
    // So does the command line.
    assert_eq!(
        text(&b, "#command"),
        format!("bumpmap compare --set width=120 --set height=90 --set 'light.position={z}' -o compare-out/")
    );

    // What the page draws is what `bumpmap render` writes for the same scene, pixel for pixel.
    let all: Vec<String> = server_sets.iter().map(|s| s.to_string()).chain(moved.clone()).collect();
    let [local, eye] = ["surface-local", "eye"].map(|c| render(dir.path(), &all, c));
    b.click(&b.find("[data-zoom='1']"));
    for (id, file) in [("surface-local", &local), ("eye", &eye)] {
        let d = drawn(&b, &format!(".bmv-pane[data-image='{id}']"));
        assert_eq!(d.zoom, 1.0);
        let n = d.assert_shows(file, 0..d.canvas.width(), id);
        assert!(n >= 120 * 90 * 9 / 10, "{id}: {n} pixels checked");
    }
    // And the PNG the page links to is that file, byte for byte.
    let link = b.run("return document.querySelector('[data-link=\"eye.png\"]').getAttribute('href');", json!([]));
    let served_png = served.get(link.as_str().unwrap());
    assert_eq!(served_png.status, 200);
    assert_eq!(image::load_from_memory(&served_png.body).unwrap().to_rgba8(), eye, "the linked eye.png");
    let reference = {
        let r = served.get(&format!("/reference.png?{}", all_query(&moved)));
        image::load_from_memory(&r.body).unwrap().to_rgba8()
    };
    let d = drawn(&b, ".bmv-pane[data-image='reference']");
    d.assert_shows(&reference, 0..d.canvas.width(), "reference");
    b.screenshot(&shot("serve-page-side.png"));

    // The inspector: the pixel's RGB in each image, |Δ| of each pair and (s, t) of the API's st.bin.
    let pane = b.find(".bmv-pane[data-image='eye'] canvas");
    let d = drawn(&b, ".bmv-pane[data-image='eye']");
    let (px, py) = b.hover(&pane, (d.ox + 60) as f64 + 0.5, (d.oy + 50) as f64 + 0.5);
    let (x, y) = d.pixel_at(px as u32, py as u32);
    b.wait_for("the inspector", 5.0, "return document.querySelector('[data-inspector]').dataset.x || null;");
    let i = b.run(
        "const box = document.querySelector('[data-inspector]'); const rgb = {}, delta = {};
         for (const r of box.querySelectorAll('tr[data-image]')) rgb[r.dataset.image] = r.dataset.rgb || null;
         for (const r of box.querySelectorAll('tr[data-pair]')) delta[r.dataset.pair] = r.dataset.delta || null;
         const st = box.querySelector('tr[data-field=st] td');
         return {x: box.dataset.x, y: box.dataset.y, rgb, delta, st: st ? st.textContent : null};",
        json!([]),
    );
    assert_eq!((i["x"].clone(), i["y"].clone()), (json!(x.to_string()), json!(y.to_string())));
    crate::viewer::assert_inspector_values(&i, (x, y), [&local, &eye, &reference]);
    let st = served.get(&format!("/st.bin?{}", all_query(&moved)));
    let f = |k: usize| f32::from_le_bytes(st.body[4 * k..4 * k + 4].try_into().unwrap());
    let at = 2 * (y as usize * 120 + x as usize);
    assert_eq!(i["st"], format!("({:.4}, {:.4})", f(at), f(at + 1)));

    // Swipe: the divider follows a drag.
    b.click(&b.find("[data-mode='swipe']"));
    b.click(&b.find("[data-zoom='fit']"));
    let split = |b: &Browser| {
        b.run("return Number(document.querySelector('.bmv-pane[data-swipe] .bmv-frame').dataset.split);", json!([]))
            .as_i64()
            .unwrap()
    };
    let start = split(&b);
    b.drag(&b.find("[data-handle]"), (11.0, 22.0), (-120.0, 0.0), 6);
    let after = split(&b);
    assert!((after - (start - 120)).abs() <= 1, "the divider moved with the drag: {start} → {after}");
    b.hover(&b.find("header h1"), 5.0, 5.0); // the pixel marker goes with the pointer
    let s = drawn(&b, ".bmv-pane[data-swipe]");
    s.assert_shows(&local, 0..after as u32, "swipe left");
    s.assert_shows(&eye, after as u32..s.canvas.width(), "swipe right");

    // The URL keeps the scene and the view: a reload restores both.
    b.wait_for(
        "the URL",
        5.0,
        "return location.hash.includes('view=swipe') && location.hash.includes('set=light.position');",
    );
    let url = b.url();
    let swipe_at = b.run("return window.location.hash;", json!([]));
    b.goto("about:blank");
    b.goto(&url);
    wait_settled(&b, "the page again");
    assert_eq!(sets(&b), moved, "the scene restored from {url}");
    assert_eq!(b.run("return document.querySelector('.bmv').dataset.mode;", json!([])), json!("swipe"));
    assert!((split(&b) - after).abs() <= 1, "the divider restored: {} vs {after} ({swipe_at})", split(&b));
    let toml = b.run("return document.querySelector('#toml').value;", json!([])).as_str().unwrap().to_string();
    assert!(toml.contains(&format!("position = {z}")), "{toml}");

    // An invalid value: the parser's message beside its control and under the editor; the last images stay.
    b.click(&b.find("[data-mode='side']"));
    let shown_before = b.run("return window.bumpmapPage.shownPair;", json!([]));
    let period = b.find(".ctl[data-key='bump.period'] input[type=text]");
    b.type_into(&period, "0");
    let message = b.wait_for(
        "the period's message",
        20.0,
        "const m = document.querySelector('[data-error-for=\"bump.period\"]'); return m && m.textContent || null;",
    );
    assert_eq!(message, json!("--set bump.period=0.0: bump.period = 0.0 is out of range: must be in [1e-4, 10000]"));
    assert_eq!(text(&b, "#toml-error"), message.as_str().unwrap());
    assert_eq!(b.run("return window.bumpmapPage.shownPair;", json!([])), shown_before, "the last good pair stays");
    let d = drawn(&b, ".bmv-pane[data-image='eye']");
    d.assert_shows(&eye, 0..d.canvas.width(), "eye after the refusal");
    b.screenshot(&shot("serve-page-invalid.png"));

    // The editor: a value typed in the TOML moves its control, and a bad line shows where it is.
    let fixed = toml.replace("period = 0.2\n", "period = 0.35\n");
    assert_ne!(fixed, toml);
    b.type_into(&b.find("#toml"), &fixed);
    b.wait_for("the edited TOML", 20.0, "return window.bumpmapPage.setsOf().includes('bump.period=0.35');");
    wait_settled(&b, "the pair of the edited TOML");
    assert_eq!(text(&b, "[data-error-for='bump.period']"), "");
    let box_value =
        b.run("return document.querySelector(\".ctl[data-key='bump.period'] input[type=text]\").value;", json!([]));
    assert_eq!(box_value, json!("0.35"));
    assert_eq!(sets(&b), vec![moved[0].clone(), "bump.period=0.35".to_string()]);

    // Play animates the ripple's time, pair after pair; pause brings the reference of where it stopped.
    let shown = b.run("return window.bumpmapPage.shownPair;", json!([])).as_i64().unwrap();
    b.click(&b.find("#play"));
    b.wait_for(
        "three frames",
        30.0,
        &format!(
            "return window.bumpmapPage.shownPair >= {} && window.bumpmapPage.values()['bump.time'] > 0;",
            shown + 3
        ),
    );
    b.click(&b.find("#play"));
    wait_settled(&b, "the paused scene");
    let paused = sets(&b);
    assert!(paused.len() == 3 && paused[2].starts_with("bump.time="), "{paused:?}");
    let time: f64 = paused[2].trim_start_matches("bump.time=").parse().unwrap();
    assert!(time > 0.0 && time < 30.0, "{time}");
    assert_eq!(text(&b, "[data-link='eye.png']"), "eye.png");

    b.type_into(&b.find("#toml"), &fixed.replace("[shading]", "[shading\n"));
    let message =
        b.wait_for("the editor's message", 20.0, "return document.querySelector('#toml-error').textContent || null;");
    assert!(message.as_str().unwrap().contains("the request body:"), "{message}");
}

fn urlencode(s: &str) -> String {
    s.bytes()
        .map(|c| match c {
            b'A'..=b'Z' | b'a'..=b'z' | b'0'..=b'9' | b'-' | b'.' | b'_' => (c as char).to_string(),
            _ => format!("%{c:02X}"),
        })
        .collect()
}

fn all_query(sets: &[String]) -> String {
    sets.iter().map(|s| format!("set={}", urlencode(s))).collect::<Vec<_>>().join("&")
}

/// The words of a shell line as `showCommand` quotes them: plain words, or `'…'` with `'\''` inside.
fn shell_words(line: &str) -> Vec<String> {
    let (mut words, mut word, mut quoted, mut any) = (Vec::new(), String::new(), false, false);
    let mut chars = line.chars();
    while let Some(c) = chars.next() {
        match c {
            '\'' => (quoted, any) = (!quoted, true),
            '\\' if !quoted => (word, any) = (word + &chars.next().map(String::from).unwrap_or_default(), true),
            ' ' if !quoted => {
                if any {
                    words.push(std::mem::take(&mut word));
                }
                any = false;
            }
            c => (word, any) = (word + &c.to_string(), true),
        }
    }
    if any {
        words.push(word);
    }
    words
}

#[test]
fn download_scene_toml_is_the_scene_shown_and_copy_gives_its_compare_line() {
    let served = Served::start(&["--set", "width=64", "--set", "height=48"]);
    let b = Browser::start(1800, 1100);
    b.goto(&format!("http://{}/?token={}", served.addr, served.token));
    wait_settled(&b, "the first pair and its reference");
    // Two changes: a value typed, and a vector that needs quoting on the command line.
    b.type_into(&b.find(".ctl[data-key='bump.period'] input[type=text]"), "0.35");
    b.wait_for("the typed period", 20.0, "return window.bumpmapPage.setsOf().includes('bump.period=0.35');");
    b.type_into(&b.find(".ctl[data-key='light.position'] .part:nth-of-type(1) input[type=text]"), "-0.5");
    b.wait_for(
        "the light",
        20.0,
        "return window.bumpmapPage.setsOf().some(s => s.startsWith('light.position=[-0.5'));",
    );
    wait_settled(&b, "the pair of both changes");
    let page_sets = sets(&b);
    assert_eq!(page_sets, ["light.position=[-0.5, 0.3, -2.9]", "bump.period=0.35"]);

    // What the buttons hand over is caught where it leaves the page: the Blob the download link is made
    // of (the browser's own download is not made), and the text given to the clipboard.
    b.run(
        "window.caught = {};
         const create = URL.createObjectURL;
         URL.createObjectURL = (blob) => { blob.text().then((t) => { window.caught.downloaded = t; }); return create(blob); };
         HTMLAnchorElement.prototype.click = function () { window.caught.name = this.download; };
         navigator.clipboard.writeText = (t) => { window.caught.copied = t; return Promise.resolve(); };",
        json!([]),
    );
    b.click(&b.find("#download"));
    let downloaded =
        b.wait_for("the download", 20.0, "return window.caught.downloaded || null;").as_str().unwrap().to_string();
    assert_eq!(b.run("return window.caught.name;", json!([])), json!("scene.toml"));
    b.click(&b.find("#copy"));
    let copied = b.wait_for("the copy", 5.0, "return window.caught.copied || null;").as_str().unwrap().to_string();
    assert_eq!(
        copied,
        "bumpmap compare --set width=64 --set height=48 --set 'light.position=[-0.5, 0.3, -2.9]' \
         --set bump.period=0.35 -o compare-out/"
    );
    assert_eq!(copied, text(&b, "#command"), "the line shown is the line copied");

    // The downloaded file parses to the scene on screen: the server's, with the page's two changes.
    let scene = bumpmap::scene::Scene::parse(&downloaded, "scene.toml", &[]).unwrap();
    assert_eq!((scene.width, scene.height), (64, 48));
    let shown = served.get(&format!("/api/scene?{}", all_query(&page_sets))).json();
    assert_eq!(json!(bumpmap::scene::SceneIdentity::of(&scene).hex()), shown["sha256"], "{downloaded}");
    assert_eq!(downloaded, shown["toml"].as_str().unwrap());
    // And the copied line's scene is that file: `bumpmap scene` of its arguments prints it.
    let words = shell_words(&copied);
    assert_eq!(&words[..2], ["bumpmap", "compare"]);
    let mut args = vec!["scene"];
    args.extend(words[2..words.len() - 2].iter().map(String::as_str));
    assert_eq!(&words[words.len() - 2..], ["-o", "compare-out/"]);
    let o = bumpmap(&args);
    assert!(o.status.success(), "{args:?}: {}", stderr(&o));
    assert_eq!(String::from_utf8(o.stdout).unwrap(), downloaded, "bumpmap {args:?}");
}
