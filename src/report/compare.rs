//! The files `compare` writes into its folder, and the table it prints.
//!
//! | file | what |
//! |---|---|
//! | `surface-local.png`, `eye.png`, `reference.png` | the three images, RGBA: alpha is each one's coverage |
//! | `heatmap-<pair>.png` | per-pixel largest channel difference on one shared magma scale, with the scale bar |
//! | `compare.png` | one labelled sheet of all of them (and the attribution's bar chart with `--ablate`) |
//! | `ablation-<n>-<name>.png` | with `--ablate`: the GPU images of steps 1 to 3 |
//! | `metrics.json` | the metrics of each pair, the attribution, the scene, its hash, the device |
//! | `index.html` | a page of the images and tables; opens from disk (the images are beside it) |
//!
//! Every heatmap uses one fixed logarithmic scale (see [`heatmap`]), so their
//! colours compare at a glance.

use super::canvas::{Align, Canvas};
use super::heatmap::{self, INK, PAPER};
use super::html::{escape, BODY, IMAGE_CHECK_SCRIPT};
use super::ReportError;
use crate::compare::{Ablation, Comparison, PairKind};
use crate::metrics::PairMetrics;
use crate::scene::{BumpPattern, Light, MeshSpec, Scene, SceneIdentity};
use serde_json::json;
use std::path::{Path, PathBuf};

/// One line on what the scene is: mesh, light, pattern, model.
pub fn scene_summary(scene: &Scene) -> String {
    let mesh = match &scene.mesh {
        MeshSpec::Plane { subdivisions, .. } => format!("plane, {subdivisions}×{subdivisions} quads"),
        MeshSpec::Sphere { segments, .. } => format!("sphere, {}×{} segments", segments[0], segments[1]),
        MeshSpec::Torus { segments, .. } => format!("torus, {}×{} segments", segments[0], segments[1]),
        MeshSpec::File(file) => format!("{} mesh {}", file.format.name(), file.path.written),
    };
    let light = match scene.light {
        Light::Point { position } => format!("point light at ({}, {}, {})", position.x, position.y, position.z),
        Light::Directional { direction } => {
            format!("directional light toward ({}, {}, {})", direction.x, direction.y, direction.z)
        }
    };
    let bump = match &scene.bump {
        BumpPattern::None => "no bumps".to_string(),
        BumpPattern::RipplePlanar { period, .. } | BumpPattern::RippleRadial { period, .. } => {
            format!("{} (period {period})", scene.bump.name())
        }
        BumpPattern::OrangeBook { density, .. } => format!("orange-book bumps (density {density})"),
        BumpPattern::NormalMap(map) => match &map.image {
            Some(image) => format!("normal map {}", image.written),
            None => "the material's normal map".to_string(),
        },
        BumpPattern::HeightMap(map) => format!("height map {}", map.image.written),
    };
    format!("{mesh} · {light} · {bump} · {} shading", scene.shading.model.name())
}

fn pair_json(m: &PairMetrics) -> serde_json::Value {
    let mut v = serde_json::to_value(m).expect("plain data");
    // Also flat, as the CSV names them: over_1_count, over_1_fraction, …
    if let Some(obj) = v.as_object_mut() {
        for o in &m.over {
            obj.insert(format!("over_{}_count", o.levels), json!(o.count));
            obj.insert(format!("over_{}_fraction", o.levels), json!(o.fraction));
        }
    }
    v
}

/// `metrics.json`.
pub fn metrics_json(c: &Comparison, name: &str) -> serde_json::Value {
    let (toml, hash) = (c.scene.to_toml(), SceneIdentity::of(&c.scene).hex());
    let covered = |img: &image::RgbaImage| img.pixels().filter(|p| p[3] != 0).count();
    let mut v = json!({
        "bumpmap": env!("CARGO_PKG_VERSION"),
        "scene": { "name": name, "sha256": hash, "toml": toml, "summary": scene_summary(&c.scene) },
        "width": c.scene.width,
        "height": c.scene.height,
        "device": c.device,
        "reference": { "samples": c.reference.samples, "covered": c.reference.covered_count },
        "coverage": {
            "surface_local": covered(&c.surface_local),
            "eye": covered(&c.eye),
            "reference": c.reference.covered_count,
        },
        "definitions": {
            "levels": "8-bit levels (1 level = 1/255); against the reference, its unquantized f64 levels",
            "compared": "pixels covered in both images of the pair",
            "max_abs": "largest |difference| of any channel of any compared pixel",
            "mean_abs": "mean |difference| over every channel of every compared pixel",
            "rmse": "root mean square difference over the same channels",
            "psnr": "20·log10(255 / rmse) dB; null when rmse = 0",
            "over": "compared pixels whose largest channel |difference| is above 1, 2, 4, 8 levels",
            "coverage_mismatch": "pixels covered in one image of the pair only (first_only: the first named), not in the errors",
        },
        "timings_ms": c.timings,
    });
    let obj = v.as_object_mut().expect("object");
    if let Some(a) = &c.across_drivers {
        let across =
            json!({ "device": a.device, "surface_local": pair_json(&a.surface_local), "eye": pair_json(&a.eye) });
        obj.insert("across_drivers".into(), across);
    }
    for kind in PairKind::ALL {
        obj.insert(kind.key().to_string(), pair_json(c.pairs.metrics(kind)));
    }
    if let Some(a) = &c.ablation {
        obj.insert("ablation".into(), serde_json::to_value(a).expect("plain data"));
    }
    v
}

/// `ablation-<n>-<name>.png`.
pub fn ablation_file(step: crate::render::AblationStep) -> String {
    format!("ablation-{}-{}.png", step.number(), step.name())
}

fn rgb(img: &image::RgbaImage) -> image::RgbImage {
    image::DynamicImage::ImageRgba8(img.clone()).to_rgb8()
}

fn fmt_psnr(m: &PairMetrics) -> String {
    m.psnr.map_or("∞".to_string(), |p| format!("{p:.1} dB"))
}

/// A fraction as a percentage with one decimal (never "-0.0%").
fn pct(f: f64) -> String {
    let p = 100.0 * f;
    format!("{:.1}%", if p.abs() < 0.05 { 0.0 } else { p })
}

/// The lines under a heatmap on the sheet.
fn stat_lines(m: &PairMetrics) -> [String; 4] {
    let over = |t: u32| m.over(t).map_or(0.0, |o| o.fraction);
    [
        format!("max {:.1} · mean {:.2} levels", m.max_abs, m.mean_abs),
        format!("RMSE {:.2} · PSNR {}", m.rmse, fmt_psnr(m)),
        format!("> 1 level: {} · > 8: {}", pct(over(1)), pct(over(8))),
        format!("coverage mismatch: {} px", m.coverage_mismatch.total),
    ]
}

/// `compare.png`: the three images, the three heatmaps with their numbers and the
/// shared scale, the scene and the device; with an attribution, its bar chart.
pub fn sheet(c: &Comparison, name: &str) -> Result<image::RgbImage, ReportError> {
    let (tw, th) = heatmap::display_size(c.scene.width, c.scene.height);
    let (margin, gap, header) = (24u32, 20u32, 104u32);
    let title_h = 28u32;
    let stats_h = 4 * 18 + 8;
    let chart_h = if let Some(a) = &c.ablation { 60 + ABLATION_ROW * a.steps.len() as u32 } else { 0 };
    let width = 2 * margin + 3 * tw + 3 * gap + heatmap::SCALE_WIDTH;
    let row1_y = header;
    let row2_y = row1_y + title_h + th + 26 + gap;
    let chart_y = row2_y + title_h + th.max(heatmap::SCALE_MIN_HEIGHT) + stats_h + gap;
    let height = chart_y + chart_h + margin;
    let mut canvas = Canvas::new(width, height, PAPER);

    canvas.text(&format!("bumpmap compare · {name}"), margin as i32, 14, 28.0, INK, Align::Left)?;
    canvas.text(
        &format!("{}×{} · {}", c.scene.width, c.scene.height, scene_summary(&c.scene)),
        margin as i32,
        52,
        16.0,
        INK,
        Align::Left,
    )?;
    canvas.text(
        &format!("GPU: {} · reference: exact, CPU f64, one ray per pixel centre", c.device.describe()),
        margin as i32,
        76,
        14.0,
        [170, 170, 180],
        Align::Left,
    )?;

    let column = |i: u32| margin + i * (tw + gap);
    let images: [(&str, image::RgbImage, usize); 3] = [
        ("surface-local (Orange Book)", rgb(&c.surface_local), covered(&c.surface_local)),
        ("eye (per-fragment normal)", rgb(&c.eye), covered(&c.eye)),
        ("exact reference (CPU, f64)", rgb(&c.reference.image), c.reference.covered_count),
    ];
    for (i, (title, img, cov)) in images.iter().enumerate() {
        let x = column(i as u32);
        canvas.text(title, x as i32, row1_y as i32, 18.0, INK, Align::Left)?;
        canvas.blit(&heatmap::fit(img, (tw, th), true), x, row1_y + title_h);
        canvas.text(
            &format!("covers {cov} px"),
            x as i32,
            (row1_y + title_h + th + 5) as i32,
            13.0,
            [170, 170, 180],
            Align::Left,
        )?;
    }

    for (i, kind) in PairKind::ALL.into_iter().enumerate() {
        let x = column(i as u32);
        let pair = c.pairs.get(kind);
        let title = match kind {
            PairKind::SurfaceLocalVsReference => "|surface-local − reference|",
            PairKind::EyeVsReference => "|eye − reference|",
            PairKind::SurfaceLocalVsEye => "|surface-local − eye|",
        };
        canvas.text(title, x as i32, row2_y as i32, 18.0, INK, Align::Left)?;
        canvas.blit(&heatmap::fit(&heatmap::map_image(&pair.map), (tw, th), false), x, row2_y + title_h);
        for (j, line) in stat_lines(&pair.metrics).iter().enumerate() {
            let y = row2_y + title_h + th + 6 + 18 * j as u32;
            canvas.text(line, x as i32, y as i32, 14.0, INK, Align::Left)?;
        }
    }
    heatmap::draw_scale(&mut canvas, column(3), row2_y + title_h, th)?;

    if let Some(a) = &c.ablation {
        draw_ablation(&mut canvas, a, margin, chart_y, width - 2 * margin)?;
    }
    Ok(canvas.into_image())
}

fn covered(img: &image::RgbaImage) -> usize {
    img.pixels().filter(|p| p[3] != 0).count()
}

/// The height of one step of the attribution chart.
const ABLATION_ROW: u32 = 40;

/// The attribution as horizontal bars of each step's share.
fn draw_ablation(canvas: &mut Canvas, a: &Ablation, x: u32, y: u32, width: u32) -> Result<(), ReportError> {
    canvas.text(
        &format!(
            "Error attribution: mean |surface-local − reference| = {:.3} levels over {} px, steps switched on cumulatively",
            a.total(),
            a.compared
        ),
        x as i32,
        y as i32,
        18.0,
        INK,
        Align::Left,
    )?;
    canvas.text(
        "share = error removed by the step / surface-local error (the shares sum to 100%); error = mean |step − reference|; \
         change = mean |step − previous step|",
        x as i32,
        y as i32 + 24,
        13.0,
        [170, 170, 180],
        Align::Left,
    )?;
    // Each step: its name, the bar and the numbers on one line, what it switches
    // on in small print below.
    let label_w = 240u32;
    let bar_x = x + label_w;
    let bar_w = width.saturating_sub(label_w + 310);
    let zero = bar_x + bar_w / 5; // room for negative shares on the left
    let scale = (bar_w - bar_w / 5) as f64;
    for (i, e) in a.steps.iter().enumerate() {
        let row_y = y + 52 + ABLATION_ROW * i as u32;
        canvas.text(&format!("{} {}", e.step, e.name), x as i32, row_y as i32, 15.0, INK, Align::Left)?;
        canvas.text(e.description, x as i32 + 16, row_y as i32 + 19, 12.0, [170, 170, 180], Align::Left)?;
        canvas.fill(zero, row_y, 1, 20, INK); // the zero line, beside the bar
        if let Some(share) = e.share {
            let len = (share.abs().min(1.0) * scale).round() as u32;
            let color = if share >= 0.0 { [241, 96, 93] } else { [90, 140, 230] };
            if share >= 0.0 {
                canvas.fill(zero, row_y + 2, len.max(1), 16, color);
            } else {
                canvas.fill(zero.saturating_sub(len), row_y + 2, len.max(1), 16, color);
            }
        }
        let text = match (e.share, e.change) {
            (Some(share), Some(change)) => format!("{}  · error {:.3} · change {:.3}", pct(share), e.error, change),
            _ => format!("error {:.3}", e.error),
        };
        canvas.text(&text, (bar_x + bar_w + 12) as i32, row_y as i32 + 2, 15.0, INK, Align::Left)?;
    }
    Ok(())
}

/// The pages' style sheet.
pub const STYLE: &str = "body{background:#18181c;color:#e6e6e6;font-family:sans-serif;margin:24px}\
h1{font-size:24px;margin:0 0 4px}h2{font-size:18px;margin:28px 0 8px}.dim{color:#aaa}\
.grid{display:grid;grid-template-columns:repeat(3,minmax(0,1fr));gap:16px;max-width:1800px}\
figure{margin:0}figcaption{font-size:14px;margin:4px 0}.grid img{display:block;width:100%;height:auto;image-rendering:pixelated}\
table{border-collapse:collapse;font-size:14px}td,th{border:1px solid #444;padding:4px 8px;text-align:right}\
th:first-child,td:first-child{text-align:left}.bar{display:inline-block;height:14px;background:#f1605d}\
.bar.neg{background:#5a8ce6}.broken img{outline:3px solid #f1605d}pre{background:#222;padding:8px;font-size:12px;overflow:auto}";

fn metric_row(kind: PairKind, m: &PairMetrics) -> String {
    let over: String = m.over.iter().map(|o| format!("<td>{} ({})</td>", o.count, pct(o.fraction))).collect();
    format!(
        "<tr data-pair=\"{}\"><td>{}</td><td>{}</td><td>{:.2}</td><td>{:.3}</td><td>{:.3}</td><td>{}</td>{over}<td>{} ({} + {})</td></tr>\n",
        kind.key(),
        kind.title(),
        m.compared,
        m.max_abs,
        m.mean_abs,
        m.rmse,
        fmt_psnr(m),
        m.coverage_mismatch.total,
        m.coverage_mismatch.first_only,
        m.coverage_mismatch.second_only,
    )
}

/// The metric table as HTML (`id="metrics"`, one `data-pair` row per pair).
pub fn metric_table_html(c: &Comparison) -> String {
    let mut html = String::from(
        "<table id=\"metrics\"><tr><th>pair</th><th>compared px</th><th>max_abs</th><th>mean_abs</th><th>rmse</th>\
         <th>psnr</th><th>&gt; 1</th><th>&gt; 2</th><th>&gt; 4</th><th>&gt; 8</th><th>coverage mismatch</th></tr>\n",
    );
    for kind in PairKind::ALL {
        html += &metric_row(kind, c.pairs.metrics(kind));
    }
    html + "</table>\n"
}

/// The attribution as an HTML table with bars (`id="ablation"`).
pub fn ablation_html(a: &Ablation) -> String {
    let mut html = format!(
        "<p>Metric: {} against the reference over the {} pixels every step covers, steps switched on {}ly. \
         Share = (previous error − error) / surface-local error; the shares sum to {}. \
         Change = mean |image − previous image| (the step alone; the changes sum to {:.3} ≥ {:.3}).</p>\n\
         <table id=\"ablation\"><tr><th>step</th><th>switched on</th><th>error</th><th>max_abs</th><th>change</th>\
         <th>share</th><th></th></tr>\n",
        a.metric,
        a.compared,
        a.order,
        a.share_sum.map_or("—".to_string(), pct),
        a.change_sum,
        a.total()
    );
    for e in &a.steps {
        let bar = e.share.map_or(String::new(), |s| {
            let class = if s < 0.0 { "bar neg" } else { "bar" };
            format!("<span class=\"{class}\" style=\"width:{:.0}px\"></span>", (s.abs().min(1.0) * 300.0).max(1.0))
        });
        html += &format!(
            "<tr data-step=\"{}\"><td>{} {}</td><td style=\"text-align:left\">{}</td><td>{:.3}</td><td>{:.2}</td><td>{}</td><td>{}</td><td style=\"text-align:left\">{bar}</td></tr>\n",
            e.step,
            e.step,
            escape(e.name),
            escape(e.description),
            e.error,
            e.max_abs,
            e.change.map_or("—".to_string(), |v| format!("{v:.3}")),
            e.share.map_or("—".to_string(), pct),
        );
    }
    html + "</table>\n"
}

/// `index.html`.
pub fn html(c: &Comparison, name: &str) -> String {
    let (toml, hash) = (c.scene.to_toml(), SceneIdentity::of(&c.scene).hex());
    let mut body = format!(
        "<h1>bumpmap compare · {}</h1>\n<p>{}×{} · {}</p>\n<p class=\"dim\">GPU: {} · scene sha256 {hash}</p>\n",
        escape(name),
        c.scene.width,
        c.scene.height,
        escape(&scene_summary(&c.scene)),
        escape(&c.device.describe()),
    );
    body += "<div class=\"grid\">\n";
    for (file, caption) in [
        ("surface-local.png", "surface-local (Orange Book)"),
        ("eye.png", "eye (per-fragment normal)"),
        ("reference.png", "exact reference (CPU, f64)"),
    ] {
        body += &format!("<figure><figcaption>{caption}</figcaption><img src=\"{file}\" alt=\"{caption}\"></figure>\n");
    }
    for kind in PairKind::ALL {
        let m = c.pairs.metrics(kind);
        body += &format!(
            "<figure><figcaption>|{}| · max {:.1} · mean {:.2}</figcaption><img src=\"{}\" alt=\"{} heatmap\"></figure>\n",
            escape(kind.title()).replace(" vs ", " − "),
            m.max_abs,
            m.mean_abs,
            kind.heatmap_file(),
            kind.title()
        );
    }
    body += "</div>\n<h2>Metrics (8-bit levels)</h2>\n";
    body += &metric_table_html(c);
    body += "<p class=\"dim\">mean_abs, rmse over every channel of the pixels covered in both; &gt; N: pixels whose \
             largest channel difference is above N levels; coverage mismatch (first only + second only) is not \
             part of the errors.</p>\n";
    if let Some(a) = &c.ablation {
        body += "<h2>Error attribution</h2>\n";
        body += &ablation_html(a);
    }
    body += "<h2>Sheet</h2>\n<img src=\"compare.png\" alt=\"compare sheet\" style=\"max-width:100%\">\n";
    body += &format!("<h2>Scene</h2>\n<pre>{}</pre>\n", escape(&toml));
    format!(
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>bumpmap compare · {}</title>\
         <style>{STYLE}</style></head>\n{BODY}\n{body}{IMAGE_CHECK_SCRIPT}</body></html>\n",
        escape(name)
    )
}

/// The metric table for the terminal.
pub fn table(c: &Comparison) -> String {
    let mut out = format!(
        "{:<28} {:>9} {:>8} {:>9} {:>8} {:>9} {:>7} {:>7} {:>7} {:>7} {:>9}\n",
        "pair", "compared", "max_abs", "mean_abs", "rmse", "psnr", ">1", ">2", ">4", ">8", "coverage"
    );
    let mut rows: Vec<(String, &PairMetrics)> =
        PairKind::ALL.map(|k| (k.key().to_owned(), c.pairs.metrics(k))).to_vec();
    if let Some(a) = &c.across_drivers {
        rows.push((format!("surface_local vs {}", a.device.driver_key), &a.surface_local));
        rows.push((format!("eye vs {}", a.device.driver_key), &a.eye));
    }
    for (name, m) in rows {
        let over = |t: u32| pct(m.over(t).map_or(0.0, |o| o.fraction));
        out += &format!(
            "{:<28} {:>9} {:>8.2} {:>9.3} {:>8.3} {:>9} {:>7} {:>7} {:>7} {:>7} {:>9}\n",
            name,
            m.compared,
            m.max_abs,
            m.mean_abs,
            m.rmse,
            fmt_psnr(m),
            over(1),
            over(2),
            over(4),
            over(8),
            m.coverage_mismatch.total
        );
    }
    out += "(8-bit levels over the pixels covered in both; >N: pixels above N levels; coverage: pixels covered in one only)\n";
    if let Some(a) = &c.ablation {
        out += &ablation_table(a);
    }
    out
}

/// The attribution for the terminal, with a bar per share.
pub fn ablation_table(a: &Ablation) -> String {
    let mut out = format!(
        "\nerror attribution: {} vs reference over {} px, cumulative; shares sum to {}\n{:<4} {:<22} {:>8} {:>8} {:>8}  {}\n",
        a.metric,
        a.compared,
        a.share_sum.map_or("—".to_string(), pct),
        "step",
        "name",
        "error",
        "change",
        "share",
        ""
    );
    for e in &a.steps {
        let bar = e.share.map_or(String::new(), |s| {
            let n = (s.abs().min(1.0) * 40.0).round() as usize;
            (if s < 0.0 { "-" } else { "█" }).repeat(n)
        });
        out += &format!(
            "{:<4} {:<22} {:>8.3} {:>8} {:>8}  {bar}\n",
            e.step,
            e.name,
            e.error,
            e.change.map_or("—".to_string(), |v| format!("{v:.3}")),
            e.share.map_or("—".to_string(), pct),
        );
    }
    out
}

/// Writes every file of a comparison into `dir` (a staging folder: see
/// [`crate::output::StagedDir`]); returns their paths.
pub fn write(c: &Comparison, name: &str, dir: &Path) -> Result<Vec<PathBuf>, ReportError> {
    let mut written = Vec::new();
    let mut png = |file: &str, img: &image::RgbaImage| -> Result<(), ReportError> {
        let path = dir.join(file);
        crate::png_io::write_rgba(&path, img)?;
        written.push(path);
        Ok(())
    };
    png("surface-local.png", &c.surface_local)?;
    png("eye.png", &c.eye)?;
    png("reference.png", &c.reference.image)?;
    if let Some(a) = &c.ablation {
        for (step, img) in &a.images {
            png(&ablation_file(*step), img)?;
        }
    }
    // The sheet is the file people keep (docs/): zlib's default level (6) makes it
    // about half the size of the fast setting (1) the other images use.
    let rgb_png = |file: &str, img: &image::RgbImage, level: u8| -> Result<PathBuf, ReportError> {
        let path = dir.join(file);
        let options = crate::png_io::PngOptions { level, ..Default::default() };
        crate::png_io::write_png(&path, &crate::png_io::Pixels::rgb(img), &options, &Default::default())?;
        Ok(path)
    };
    for kind in PairKind::ALL {
        written.push(rgb_png(kind.heatmap_file(), &heatmap::heatmap(&c.pairs.get(kind).map)?, 1)?);
    }
    written.push(rgb_png("compare.png", &sheet(c, name)?, 6)?);
    let json = serde_json::to_string_pretty(&metrics_json(c, name))
        .map_err(|e| ReportError::Encode { what: "metrics.json".into(), message: e.to_string() })?;
    let path = dir.join("metrics.json");
    crate::output::write_file(&path, (json + "\n").as_bytes())?;
    written.push(path);
    let path = dir.join("index.html");
    crate::output::write_file(&path, html(c, name).as_bytes())?;
    written.push(path);
    Ok(written)
}
