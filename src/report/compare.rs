//! The files `compare` writes into its folder, and the table it prints.
//!
//! | file | what |
//! |---|---|
//! | `surface-local.png`, `eye.png`, `reference.png` | the three images, RGBA: alpha is each one's coverage |
//! | `heatmap-<pair>.png` | per-pixel largest channel difference on one shared magma scale, with the scale bar |
//! | `compare.png` | one labelled sheet of all of them (and the attribution's bar chart with `--ablate`) |
//! | `ablation-<n>-<name>.png` | with `--ablate`: the GPU images of steps 1 to 3 |
//! | `metrics.json` | the metrics of each pair, the attribution, the scene, its hash, the device |
//! | `index.html` | the viewer (the images embedded), the tables, links to the files; opens from disk |
//!
//! Every heatmap uses one fixed logarithmic scale (see [`heatmap`]), so their
//! colours compare at a glance.

use super::canvas::{Align, Canvas};
use super::heatmap::{self, INK, PAPER};
use super::html::{escape, BODY, IMAGE_CHECK_SCRIPT};
use super::viewer::{self, Embedded, Mode, PairSlot, Slot};
use super::ReportError;
use crate::compare::banded::BandedComparison;
use crate::compare::{Ablation, AcrossDrivers, Comparison, DeviceSummary, PairKind, Timings};
use crate::metrics::PairMetrics;
use crate::scene::{BumpPattern, Light, MeshSpec, Scene, SceneIdentity};
use serde_json::json;
use std::path::{Path, PathBuf};

/// One line on what the scene is: mesh, light, pattern, model.
pub fn scene_summary(scene: &Scene) -> String {
    summary_parts(scene).join(" · ")
}

/// [`scene_summary`]'s parts: the mesh, the light, the pattern, the model.
pub fn summary_parts(scene: &Scene) -> [String; 4] {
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
    [mesh, light, bump, format!("{} shading", scene.shading.model.name())]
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

/// The numbers of a comparison, whole ([`Comparison`]) or banded
/// ([`BandedComparison`]): what `metrics.json`, the sheet's words and the page say.
#[derive(Clone, Copy, Debug)]
pub struct Summary<'a> {
    /// The scene compared.
    pub scene: &'a Scene,
    /// The device that drew the GPU images.
    pub device: &'a DeviceSummary,
    /// The reference's samples per pixel side.
    pub samples: u32,
    /// Pixels covered by the surface-local image, the eye image and the reference.
    pub covered: [usize; 3],
    /// The three pairs' metrics, in [`PairKind::ALL`]'s order.
    pub pairs: [&'a PairMetrics; 3],
    /// Where the time went.
    pub timings: Timings,
    /// The conventions on another driver, if asked for.
    pub across_drivers: Option<&'a AcrossDrivers>,
    /// The error attribution, if asked for.
    pub ablation: Option<&'a Ablation>,
}

impl<'a> Summary<'a> {
    /// A whole comparison's numbers.
    pub fn of(c: &'a Comparison) -> Summary<'a> {
        Summary {
            scene: &c.scene,
            device: &c.device,
            samples: c.reference.samples,
            covered: [covered(&c.surface_local), covered(&c.eye), c.reference.covered_count],
            pairs: PairKind::ALL.map(|k| c.pairs.metrics(k)),
            timings: c.timings,
            across_drivers: c.across_drivers.as_ref(),
            ablation: c.ablation.as_ref(),
        }
    }

    /// A banded comparison's numbers.
    pub fn of_banded(b: &'a BandedComparison) -> Summary<'a> {
        Summary {
            scene: &b.scene,
            device: &b.device,
            samples: b.samples,
            covered: b.covered,
            pairs: PairKind::ALL.map(|k| b.metrics(k)),
            timings: b.timings,
            across_drivers: None,
            ablation: None,
        }
    }

    fn metrics(&self, kind: PairKind) -> &'a PairMetrics {
        self.pairs[PairKind::ALL.iter().position(|&k| k == kind).expect("one of ALL")]
    }
}

/// `metrics.json`.
pub fn metrics_json(c: &Comparison, name: &str) -> serde_json::Value {
    summary_json(&Summary::of(c), name)
}

/// `metrics.json` of `s`.
pub fn summary_json(s: &Summary, name: &str) -> serde_json::Value {
    let (toml, hash) = (s.scene.to_toml(), SceneIdentity::of(s.scene).hex());
    let mut v = json!({
        "bumpmap": env!("CARGO_PKG_VERSION"),
        "scene": { "name": name, "sha256": hash, "toml": toml, "summary": scene_summary(s.scene) },
        "width": s.scene.width,
        "height": s.scene.height,
        "device": s.device,
        "reference": { "samples": s.samples, "covered": s.covered[2] },
        "coverage": {
            "surface_local": s.covered[0],
            "eye": s.covered[1],
            "reference": s.covered[2],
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
        "timings_ms": s.timings,
    });
    let obj = v.as_object_mut().expect("object");
    if let Some(a) = s.across_drivers {
        let across =
            json!({ "device": a.device, "surface_local": pair_json(&a.surface_local), "eye": pair_json(&a.eye) });
        obj.insert("across_drivers".into(), across);
    }
    for kind in PairKind::ALL {
        obj.insert(kind.key().to_string(), pair_json(s.metrics(kind)));
    }
    if let Some(a) = s.ablation {
        obj.insert("ablation".into(), serde_json::to_value(a).expect("plain data"));
    }
    v
}

/// `ablation-<n>-<name>.png`.
pub fn ablation_file(step: crate::render::AblationStep) -> String {
    format!("ablation-{}-{}.png", step.number(), step.name())
}

/// `img` without its alpha (the coverage), made in one pass.
fn rgb(img: &image::RgbaImage) -> image::RgbImage {
    let bytes = img.as_raw().chunks_exact(4).flat_map(|p| [p[0], p[1], p[2]]).collect();
    image::RgbImage::from_raw(img.width(), img.height(), bytes).expect("width × height × 3 bytes")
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

/// A box on a sheet, in pixels.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Rect {
    /// The left column.
    pub x: u32,
    /// The top row.
    pub y: u32,
    /// The width.
    pub w: u32,
    /// The height.
    pub h: u32,
}

impl Rect {
    /// Whether the two boxes share a pixel.
    pub fn overlaps(&self, o: &Rect) -> bool {
        self.x < o.x + o.w && o.x < self.x + self.w && self.y < o.y + o.h && o.y < self.y + self.h
    }

    /// The row below the box.
    pub fn bottom(&self) -> u32 {
        self.y + self.h
    }
}

/// Where the heatmaps' scale goes on a sheet.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ScalePlace {
    /// Upright beside the heatmaps, exactly as tall as they are.
    Beside(Rect),
    /// Lying down under their numbers: the heatmaps are shorter than the upright bar.
    Under(Rect),
}

/// The words on a sheet, measured by the layout.
#[derive(Clone, Debug)]
pub struct SheetText {
    /// The title, the scene line and the device line.
    pub header: [String; 3],
    /// The titles over the images: surface-local, eye, reference.
    pub image_titles: [String; 3],
    /// `covers N px` under each image.
    pub covers: [String; 3],
    /// The titles over the heatmaps, in [`PairKind::ALL`]'s order
    /// (`|surface-local − reference|`, …).
    pub heatmap_titles: [String; 3],
    /// The numbers under each heatmap.
    pub stats: [[String; 4]; 3],
    /// The attribution chart's title, its note, and per step its name, its
    /// description and its numbers.
    pub chart: Option<(String, String, Vec<[String; 3]>)>,
}

/// One text of a sheet: what, where (its top-left corner and measured size), how big.
#[derive(Clone, Debug, PartialEq)]
pub struct Placed {
    /// The words.
    pub text: String,
    /// Where they go: the top-left corner, the measured width and the line height.
    pub rect: Rect,
    /// The font size, in pixels.
    pub size: f64,
    /// Drawn in the dimmer ink (secondary lines).
    pub dim: bool,
}

impl Placed {
    fn dim(self) -> Placed {
        Placed { dim: true, ..self }
    }
}

/// A step of the attribution chart: its name and description, where its bar's zero
/// line is, how long a share of 100% is, and where its numbers go.
#[derive(Clone, Debug, PartialEq)]
pub struct ChartRow {
    /// The step's number and name.
    pub name: Placed,
    /// What the step does, under its name (dim).
    pub description: Placed,
    /// The column of the bar's zero line: positive shares grow right of it,
    /// negative ones left.
    pub zero: u32,
    /// The bar's top row.
    pub bar_y: u32,
    /// The length, in pixels, of a share of 100%.
    pub full: u32,
    /// The share, error and change, right of the bars.
    pub numbers: Placed,
}

/// What goes where on `compare.png`, from the image size and the words alone, so
/// that it can be checked at any size without drawing: every column is as wide as
/// its widest word or its image, whichever is wider; the scale stands beside the
/// heatmaps when they are at least as tall as it, and lies under them otherwise.
#[derive(Clone, Debug, PartialEq)]
pub struct SheetLayout {
    /// The sheet's width, in pixels.
    pub width: u32,
    /// The sheet's height, in pixels.
    pub height: u32,
    /// The size every image and heatmap is shown at ([`heatmap::display_size`]).
    pub shown: (u32, u32),
    /// The three images, then the three heatmaps.
    pub images: [Rect; 6],
    /// Every text but the scale's and the chart's rows.
    pub texts: Vec<Placed>,
    /// Where the heatmaps' scale goes: beside them or under their numbers.
    pub scale: ScalePlace,
    /// The attribution chart's rows, one per step; empty without an attribution.
    pub chart: Vec<ChartRow>,
}

const MARGIN: u32 = 24;
const GAP: u32 = 20;
const TITLE_SIZE: f64 = 18.0;
const STAT_SIZE: f64 = 14.0;
const SMALL_SIZE: f64 = 13.0;

impl SheetLayout {
    /// Lays out a sheet of images of `width × height` with `text`, measuring each
    /// text with `measure(text, size)` (its width in pixels).
    pub fn new(width: u32, height: u32, text: &SheetText, measure: impl Fn(&str, f64) -> u32) -> SheetLayout {
        let (tw, th) = heatmap::display_size(width, height);
        let line = |size: f64| (size * 1.3).ceil() as u32;
        let place = |text: &str, x: u32, y: u32, size: f64| Placed {
            text: text.to_string(),
            rect: Rect { x, y, w: measure(text, size), h: line(size) },
            size,
            dim: false,
        };
        let widest = |texts: &[&String], size: f64| texts.iter().map(|t| measure(t, size)).max().unwrap_or(0);
        let column_w = [
            tw,
            widest(&text.image_titles.iter().chain(&text.heatmap_titles).collect::<Vec<_>>(), TITLE_SIZE),
            widest(&text.stats.iter().flatten().collect::<Vec<_>>(), STAT_SIZE),
            widest(&text.covers.iter().collect::<Vec<_>>(), SMALL_SIZE),
        ]
        .into_iter()
        .max()
        .unwrap_or(tw);
        let column = |i: u32| MARGIN + i * (column_w + GAP);

        let mut texts = vec![
            place(&text.header[0], MARGIN, 14, 28.0),
            place(&text.header[1], MARGIN, 52, 16.0),
            place(&text.header[2], MARGIN, 76, STAT_SIZE).dim(),
        ];
        let title_h = line(TITLE_SIZE) + 4;
        let row1_y = 104;
        let image_y = row1_y + title_h;
        let row2_y = image_y + th + 5 + line(SMALL_SIZE) + GAP;
        let heatmap_y = row2_y + title_h;
        let mut images = [Rect { x: 0, y: 0, w: tw, h: th }; 6];
        for i in 0..3 {
            let x = column(i as u32);
            texts.push(place(&text.image_titles[i], x, row1_y, TITLE_SIZE));
            images[i] = Rect { x, y: image_y, w: tw, h: th };
            texts.push(place(&text.covers[i], x, image_y + th + 5, SMALL_SIZE).dim());
            texts.push(place(&text.heatmap_titles[i], x, row2_y, TITLE_SIZE));
            images[3 + i] = Rect { x, y: heatmap_y, w: tw, h: th };
            for (j, stat) in text.stats[i].iter().enumerate() {
                texts.push(place(stat, x, heatmap_y + th + 6 + (line(STAT_SIZE) + 1) * j as u32, STAT_SIZE));
            }
        }
        let stats_bottom = heatmap_y + th + 6 + (line(STAT_SIZE) + 1) * 4;
        let columns_right = column(2) + column_w;
        let (scale, bottom, mut width) = if th >= heatmap::SCALE_MIN_HEIGHT {
            let r = Rect { x: columns_right + GAP, y: heatmap_y, w: heatmap::SCALE_WIDTH, h: th };
            (ScalePlace::Beside(r), stats_bottom, r.x + r.w + MARGIN)
        } else {
            let w = heatmap::SCALE_ACROSS_MIN_WIDTH.max(columns_right - MARGIN);
            let r = Rect { x: MARGIN, y: stats_bottom + 10, w, h: heatmap::SCALE_ACROSS_HEIGHT };
            (ScalePlace::Under(r), r.bottom(), columns_right + MARGIN)
        };

        // The attribution: a label column, the bars, the numbers at the right.
        let mut chart = Vec::new();
        let mut height = bottom + MARGIN;
        if let Some((title, note, steps)) = &text.chart {
            let chart_y = bottom + GAP;
            texts.push(place(title, MARGIN, chart_y, TITLE_SIZE));
            texts.push(place(note, MARGIN, chart_y + 24, SMALL_SIZE).dim());
            let label_w = steps
                .iter()
                .map(|[name, description, _]| measure(name, 15.0).max(16 + measure(description, 12.0)))
                .max()
                .unwrap_or(0)
                + GAP;
            let numbers_w = steps.iter().map(|[_, _, numbers]| measure(numbers, 15.0)).max().unwrap_or(0);
            let bar_w = 300;
            width = width
                .max(MARGIN + label_w + bar_w + 12 + numbers_w + MARGIN)
                .max(texts.iter().map(|t| t.rect.x + t.rect.w + MARGIN).max().unwrap_or(0));
            let bar_x = MARGIN + label_w;
            let zero = bar_x + bar_w / 5; // room for negative shares on the left
            for (i, [name, description, numbers]) in steps.iter().enumerate() {
                let row_y = chart_y + 52 + ABLATION_ROW * i as u32;
                chart.push(ChartRow {
                    name: place(name, MARGIN, row_y, 15.0),
                    description: place(description, MARGIN + 16, row_y + line(15.0), 12.0).dim(),
                    zero,
                    bar_y: row_y + 2,
                    full: bar_w - bar_w / 5,
                    numbers: place(numbers, bar_x + bar_w + 12, row_y + 2, 15.0),
                });
            }
            height = chart_y + 52 + ABLATION_ROW * steps.len() as u32 + MARGIN;
        }
        let width = width.max(texts.iter().map(|t| t.rect.x + t.rect.w + MARGIN).max().unwrap_or(0));
        SheetLayout { width, height, shown: (tw, th), images, texts, scale, chart }
    }
}

/// The words of `c`'s sheet.
fn sheet_text(c: &Summary, name: &str) -> SheetText {
    let covers = c.covered.map(|n| format!("covers {n} px"));
    let chart = c.ablation.map(|a| {
        let steps = a
            .steps
            .iter()
            .map(|e| {
                let numbers = match (e.share, e.change) {
                    (Some(share), Some(change)) => format!("{}  · error {:.3} · change {:.3}", pct(share), e.error, change),
                    _ => format!("error {:.3}", e.error),
                };
                [format!("{} {}", e.step, e.name), e.description.to_string(), numbers]
            })
            .collect();
        (
            format!(
                "Error attribution: mean |surface-local − reference| = {:.3} levels over {} px, steps switched on cumulatively",
                a.total(),
                a.compared
            ),
            "share = error removed by the step / surface-local error (the shares sum to 100%); error = mean |step − reference|; \
             change = mean |step − previous step|"
                .to_string(),
            steps,
        )
    });
    SheetText {
        header: [
            format!("bumpmap compare · {name}"),
            format!("{}×{} · {}", c.scene.width, c.scene.height, scene_summary(c.scene)),
            format!("GPU: {} · reference: exact, CPU f64, one ray per pixel centre", c.device.describe()),
        ],
        image_titles: IMAGE_TITLES.map(String::from),
        covers,
        heatmap_titles: PairKind::ALL.map(|k| heatmap_title(k).to_string()),
        stats: PairKind::ALL.map(|k| stat_lines(c.metrics(k))),
        chart,
    }
}

/// The three images' titles, in the order surface-local, eye, reference.
const IMAGE_TITLES: [&str; 3] =
    ["surface-local (Orange Book)", "eye (per-fragment normal)", "exact reference (CPU, f64)"];

fn heatmap_title(kind: PairKind) -> &'static str {
    match kind {
        PairKind::SurfaceLocalVsReference => "|surface-local − reference|",
        PairKind::EyeVsReference => "|eye − reference|",
        PairKind::SurfaceLocalVsEye => "|surface-local − eye|",
    }
}

/// `compare.png`: the three images, the three heatmaps with their numbers and the
/// shared scale, the scene and the device; with an attribution, its bar chart.
/// Laid out by [`SheetLayout`].
pub fn sheet(c: &Comparison, name: &str) -> Result<image::RgbImage, ReportError> {
    sheet_with(c, name, &color_maps(c))
}

/// Each pair's difference map in colour ([`heatmap::map_image`]), in
/// [`PairKind::ALL`] order: what the heatmap files, the sheet and the page show.
fn color_maps(c: &Comparison) -> [image::RgbImage; 3] {
    PairKind::ALL.map(|k| heatmap::map_image(&c.pairs.get(k).map))
}

/// [`sheet`] with the pairs' coloured maps made already.
fn sheet_with(c: &Comparison, name: &str, maps: &[image::RgbImage; 3]) -> Result<image::RgbImage, ReportError> {
    Ok(with_maps(sheet_base(c, name)?, c, maps))
}

/// `base` finished with the pairs' coloured `maps`, fitted to the size they are shown.
fn with_maps(base: SheetBase, c: &Comparison, maps: &[image::RgbImage; 3]) -> image::RgbImage {
    let shown = heatmap::display_size(c.scene.width, c.scene.height);
    let [m0, m1, m2] = maps.each_ref().map(|map| heatmap::fit(map, shown, false));
    base.finish([&m0, &m1, &m2])
}

/// The sheet of `c` but for the pairs' coloured maps: all that needs only the images
/// and the numbers, so it is drawn while the maps are coloured.
fn sheet_base(c: &Comparison, name: &str) -> Result<SheetBase, ReportError> {
    let shown = heatmap::display_size(c.scene.width, c.scene.height);
    let images = [&c.surface_local, &c.eye, &c.reference.image].map(rgb);
    let [a, b, r] = images.each_ref().map(|img| heatmap::fit(img, shown, true));
    SheetBase::new(&Summary::of(c), name, [&a, &b, &r])
}

/// The sheet of `c` with its six pictures already at the size they are shown
/// ([`heatmap::display_size`]): the three images, then the three maps.
pub(super) fn draw_sheet(
    c: &Summary,
    name: &str,
    shown: &[image::RgbImage; 6],
) -> Result<image::RgbImage, ReportError> {
    let [a, b, r, m0, m1, m2] = shown.each_ref();
    Ok(SheetBase::new(c, name, [a, b, r])?.finish([m0, m1, m2]))
}

/// A sheet drawn but for its three maps ([`SheetBase::finish`] puts them in: they go
/// where nothing else is drawn, so the order does not change a pixel).
pub(super) struct SheetBase {
    canvas: Canvas,
    /// Where the three maps go.
    maps_at: [Rect; 3],
}

impl SheetBase {
    /// The sheet's texts, its three `images` (at their shown size), the maps' scale
    /// and the attribution's chart.
    pub(super) fn new(c: &Summary, name: &str, images: [&image::RgbImage; 3]) -> Result<SheetBase, ReportError> {
        let text = sheet_text(c, name);
        let probe = Canvas::new(1, 1, PAPER);
        let layout = SheetLayout::new(c.scene.width, c.scene.height, &text, |t, size| probe.text_width(t, size));
        let mut canvas = Canvas::new(layout.width, layout.height, PAPER);
        let write = |canvas: &mut Canvas, t: &Placed| {
            canvas.text(&t.text, t.rect.x as i32, t.rect.y as i32, t.size, if t.dim { DIM } else { INK }, Align::Left)
        };
        for t in &layout.texts {
            write(&mut canvas, t)?;
        }
        for (img, r) in images.iter().zip(&layout.images[..3]) {
            canvas.blit(img, r.x, r.y);
        }
        match layout.scale {
            ScalePlace::Beside(r) => heatmap::draw_scale(&mut canvas, r.x, r.y, r.h)?,
            ScalePlace::Under(r) => heatmap::draw_scale_across(&mut canvas, r.x, r.y, r.w)?,
        }
        if let Some(a) = c.ablation {
            for (row, e) in layout.chart.iter().zip(&a.steps) {
                write(&mut canvas, &row.name)?;
                write(&mut canvas, &row.description)?;
                canvas.fill(row.zero, row.bar_y - 2, 1, 20, INK); // the zero line, beside the bar
                if let Some(share) = e.share {
                    let len = ((share.abs().min(1.0) * row.full as f64).round() as u32).max(1);
                    if share >= 0.0 {
                        canvas.fill(row.zero, row.bar_y, len, 16, [241, 96, 93]);
                    } else {
                        canvas.fill(row.zero.saturating_sub(len), row.bar_y, len, 16, [90, 140, 230]);
                    }
                }
                write(&mut canvas, &row.numbers)?;
            }
        }
        let maps_at = [layout.images[3], layout.images[4], layout.images[5]];
        Ok(SheetBase { canvas, maps_at })
    }

    /// The sheet with the three `maps` (at their shown size) in.
    pub(super) fn finish(mut self, maps: [&image::RgbImage; 3]) -> image::RgbImage {
        for (map, r) in maps.iter().zip(&self.maps_at) {
            self.canvas.blit(map, r.x, r.y);
        }
        self.canvas.into_image()
    }
}

fn covered(img: &image::RgbaImage) -> usize {
    img.pixels().filter(|p| p[3] != 0).count()
}

/// The secondary lines' ink.
const DIM: [u8; 3] = [170, 170, 180];

/// The height of one step of the attribution chart.
const ABLATION_ROW: u32 = 40;

/// The dark pages' style sheet (`compare`'s and `sweep`'s).
pub const STYLE: &str = "body{background:#18181c;color:#e6e6e6;font-family:sans-serif;margin:24px}\
h1{font-size:24px;margin:0 0 4px}h2{font-size:18px;margin:28px 0 8px}.dim{color:#aaa}\
a{color:#8cb4ff}a:visited{color:#c3a6ff}\
table{border-collapse:collapse;font-size:14px}td,th{border:1px solid #444;padding:4px 8px;text-align:right}\
th:first-child,td:first-child{text-align:left}.bar{display:inline-block;height:14px;background:#f1605d}\
.bar.neg{background:#5a8ce6}.broken img{outline:3px solid #f1605d}pre{background:#222;padding:8px;font-size:12px;overflow:auto}\
button{font:inherit;color:#e6e6e6;background:#2a2a31;border:1px solid #555;border-radius:4px;cursor:pointer}\
ul.files{columns:2;font-size:14px}";

/// The id of step `k`'s image in the viewer: 0 is surface-local, 1 to 3 the GPU
/// steps, 4 the reference (rounded, as its PNG); 5 has none.
fn step_image(k: usize) -> Option<String> {
    match k {
        0 => Some("surface-local".into()),
        1..=3 => Some(format!("ablation-{k}")),
        4 => Some("reference".into()),
        _ => None,
    }
}

/// The attribution as an HTML table with bars (`id="ablation"`); each step with an
/// image has a button that swipes between it and the step before.
pub fn ablation_html(a: &Ablation) -> String {
    let mut html = format!(
        "<p>Metric: {} against the reference over the {} pixels every step covers, steps switched on {}ly. \
         Share = (previous error − error) / surface-local error; the shares sum to {}. \
         Change = mean |image − previous image| (the step alone; the changes sum to {:.3} ≥ {:.3}).</p>\n\
         <table id=\"ablation\"><tr><th>step</th><th>switched on</th><th>error</th><th>max_abs</th><th>change</th>\
         <th>share</th><th></th><th>images</th></tr>\n",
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
        let view = match (e.step.checked_sub(1).and_then(step_image), step_image(e.step)) {
            (Some(before), Some(this)) => format!(
                "<button type=\"button\" data-view-a=\"{before}\" data-view-b=\"{this}\">swipe from step {}</button>",
                e.step - 1
            ),
            _ => String::new(),
        };
        html += &format!(
            "<tr data-step=\"{}\"><td>{} {}</td><td style=\"text-align:left\">{}</td><td>{:.3}</td><td>{:.2}</td><td>{}</td><td>{}</td><td style=\"text-align:left\">{bar}</td><td>{view}</td></tr>\n",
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

/// What `index.html`'s viewer shows: the three images (and the attribution's
/// steps), bumpmap's three heatmaps at the render's own size, each pixel's exact
/// `(s, t)`, and `metrics.json` for the table.
pub fn viewer_data(c: &Comparison, name: &str) -> viewer::Data {
    let ReferenceParts { png, st } = ReferenceParts::of_comparison(c);
    let pngs = image_pngs(&images(c), png);
    let maps = color_maps(c).map(|map| encode_rgb(&map, 1));
    viewer_data_with(c, &pngs, &maps, st, metrics_json(c, name))
}

/// The images a comparison writes and shows, with their files' names, in order:
/// the surface-local, eye and reference images, then the attribution's steps.
fn images(c: &Comparison) -> Vec<(String, &image::RgbaImage)> {
    let mut images = vec![
        ("surface-local.png".to_string(), &c.surface_local),
        ("eye.png".to_string(), &c.eye),
        ("reference.png".to_string(), &c.reference.image),
    ];
    if let Some(a) = &c.ablation {
        images.extend(a.images.iter().map(|(step, img)| (ablation_file(*step), img)));
    }
    images
}

/// An RGBA image as its file holds it ([`crate::png_io::write_rgba`]'s encoding),
/// which is also what the page embeds ([`viewer::png_base64`]).
fn encode_rgba(img: &image::RgbaImage) -> Vec<u8> {
    encode(&crate::png_io::Pixels::rgba(img), crate::png_io::PngOptions::default().level)
}

/// An RGB image as a PNG at compression `level`, no record.
fn encode_rgb(img: &image::RgbImage, level: u8) -> Vec<u8> {
    encode(&crate::png_io::Pixels::rgb(img), level)
}

fn encode(pixels: &crate::png_io::Pixels<'_>, level: u8) -> Vec<u8> {
    let mut bytes = Vec::new();
    // The sheet's level 3 on every core: it is the last piece to finish.
    crate::png_io::encode_png_parallel(&mut bytes, pixels, level, &Default::default())
        .expect("encoding an image into memory");
    bytes
}

/// [`viewer_data`] from the images' PNGs (in [`images`] order), the coloured maps'
/// PNGs (in [`PairKind::ALL`] order), the `(s, t)` map and [`metrics_json`], made
/// already.
fn viewer_data_with(
    c: &Comparison,
    pngs: &[Vec<u8>],
    maps: &[Vec<u8>; 3],
    st: Option<viewer::EmbeddedSt>,
    metrics: serde_json::Value,
) -> viewer::Data {
    let (slots, pairs, modes) = viewer_config(&Summary::of(c));
    let mut ids = vec!["surface-local".to_string(), "eye".into(), "reference".into()];
    if let Some(a) = &c.ablation {
        ids.extend(a.images.iter().map(|(step, _)| format!("ablation-{}", step.number())));
    }
    let mut data = viewer::Data::new(slots, pairs, modes);
    data.images = ids.into_iter().zip(pngs).map(|(id, png)| Embedded { id, png: viewer::base64(png) }).collect();
    data.heatmaps = PairKind::ALL
        .iter()
        .zip(maps)
        .map(|(k, png)| Embedded { id: k.key().into(), png: viewer::base64(png) })
        .collect();
    data.st = st;
    data.metrics = Some(metrics);
    data
}

/// The viewer's images (the three, and the attribution's steps), pairs and modes.
pub(super) fn viewer_config(c: &Summary) -> (Vec<Slot>, Vec<PairSlot>, Vec<Mode>) {
    let mut slots = vec![
        Slot::new("surface-local", IMAGE_TITLES[0], "surface-local", true),
        Slot::new("eye", IMAGE_TITLES[1], "eye", true),
        Slot::new("reference", IMAGE_TITLES[2], "reference", true),
    ];
    let mut modes = Mode::comparison();
    if let Some(a) = c.ablation {
        let mut steps = vec!["surface-local".to_string()];
        for (step, _) in &a.images {
            let id = format!("ablation-{}", step.number());
            slots.push(Slot::new(
                &id,
                &format!("step {} {}", step.number(), step.name()),
                &format!("step {}", step.number()),
                false,
            ));
            steps.push(id);
        }
        steps.push("reference".into());
        let steps: Vec<&str> = steps.iter().map(String::as_str).collect();
        modes.push(Mode::new("steps", "attribution steps", "side", Some(&steps)));
    }
    let pairs = PairKind::ALL
        .map(|k| {
            let m = c.metrics(k);
            PairSlot::compare(k, Some(format!("max {:.1} · mean {:.2}", m.max_abs, m.mean_abs)))
        })
        .to_vec();
    (slots, pairs, modes)
}

/// The page's own script: the metrics table, and the attribution's buttons.
const COMPARE_INIT: &str = r#"  document.getElementById("metrics-table").append(BumpmapViewer.metricsTable(data.metrics, data.config.pairs));
  started.then((viewer) => {
    for (const b of document.querySelectorAll("[data-view-a]")) {
      b.addEventListener("click", () => {
        viewer.update({ mode: "swipe", a: b.dataset.viewA, b: b.dataset.viewB });
        document.getElementById("viewer").scrollIntoView();
      });
    }
  });"#;

/// `index.html`: the viewer (side by side, swipe, blink, the heatmaps at the
/// render's own size, zoom, the pixel inspector), the metrics, the attribution,
/// the files beside it and the scene. It opens from disk: the viewer's images are
/// in the page.
pub fn html(c: &Comparison, name: &str) -> String {
    page(&Summary::of(c), name, &viewer_data(c, name), None)
}

/// The page of `c` with the viewer of `data`, and `note` (HTML) under the title.
pub(super) fn page(c: &Summary, name: &str, data: &viewer::Data, note: Option<&str>) -> String {
    let (toml, hash) = (c.scene.to_toml(), SceneIdentity::of(c.scene).hex());
    // One string, the viewer's data written straight into it (megabytes of images),
    // not a body copied into a page.
    let mut page = format!(
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>bumpmap compare · {}</title>\
         <style>{STYLE}</style></head>\n{BODY}\n",
        escape(name)
    );
    page += &format!(
        "<h1>bumpmap compare · {}</h1>\n<p>{}×{} · {}</p>\n<p class=\"dim\">GPU: {} · scene sha256 {hash}</p>\n",
        escape(name),
        c.scene.width,
        c.scene.height,
        escape(&scene_summary(c.scene)),
        escape(&c.device.describe()),
    );
    if let Some(note) = note {
        page += &format!("<p class=\"note\">{note}</p>\n");
    }
    viewer::push_element(&mut page, "viewer", data, COMPARE_INIT);
    page += &viewer::script_element();
    page += "<h2>Metrics (8-bit levels)</h2>\n<div id=\"metrics-table\"></div>\n";
    page += "<p class=\"dim\">mean_abs, rmse over every channel of the pixels covered in both; &gt; N: pixels whose \
             largest channel difference is above N levels; coverage mismatch (first only + second only) is not \
             part of the errors. The heatmaps compare with the reference's unrounded levels; the inspector's |Δ| \
             is between the two 8-bit images.</p>\n";
    if let Some(a) = c.ablation {
        page += "<h2>Error attribution</h2>\n";
        page += &ablation_html(a);
    }
    page += "<h2>Files</h2>\n<ul class=\"files\">\n";
    let mut files: Vec<String> = ["surface-local.png", "eye.png", "reference.png"].map(String::from).to_vec();
    files.extend(PairKind::ALL.map(|k| k.heatmap_file().to_string()));
    if let Some(a) = c.ablation {
        files.extend(a.images.iter().map(|(step, _)| ablation_file(*step)));
    }
    files.extend(["compare.png".to_string(), "metrics.json".to_string()]);
    for f in files {
        let what = if f == "compare.png" { " (the sheet)" } else { "" };
        page += &format!("<li><a href=\"{f}\">{f}</a>{what}</li>\n");
    }
    page += "</ul>\n";
    page += &format!("<h2>Scene</h2>\n<pre>{}</pre>\n", escape(&toml));
    page + IMAGE_CHECK_SCRIPT + "</body></html>\n"
}

/// The metric table for the terminal.
pub fn table(c: &Comparison) -> String {
    summary_table(&Summary::of(c))
}

/// The metric table of `c` for the terminal.
pub fn summary_table(c: &Summary) -> String {
    let mut out = format!(
        "{:<28} {:>9} {:>8} {:>9} {:>8} {:>9} {:>7} {:>7} {:>7} {:>7} {:>9}\n",
        "pair", "compared", "max_abs", "mean_abs", "rmse", "psnr", ">1", ">2", ">4", ">8", "coverage"
    );
    let mut rows: Vec<(String, &PairMetrics)> = PairKind::ALL.map(|k| (k.key().to_owned(), c.metrics(k))).to_vec();
    if let Some(a) = c.across_drivers {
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
    if let Some(a) = c.ablation {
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

/// The parts of [`write()`]'s files that the exact reference alone makes: its PNG and
/// the page's `(s, t)` map. Made apart so that a caller can make them while the GPU
/// still renders (`compare` does, on the core the finished reference leaves idle:
/// 20 to 27 ms of the default scene's report).
#[derive(Clone, Debug)]
pub struct ReferenceParts {
    /// `reference.png`'s bytes, which the page embeds too.
    png: Vec<u8>,
    /// The page's `(s, t)` map, when the scene has one.
    st: Option<viewer::EmbeddedSt>,
}

impl ReferenceParts {
    /// The parts for a comparison of `scene` measured against `reference` (a truth's
    /// when `truth`, which the page's `(s, t)` are not taken from: a truth is another
    /// scene's surface).
    pub fn of(scene: &Scene, reference: &crate::reference::Reference, truth: bool) -> ReferenceParts {
        let embed = |st: &[[f32; 2]]| viewer::embed_st(scene.width, scene.height, st);
        let st = match (truth, &reference.st) {
            (false, Some(st)) => Some(embed(st)),
            _ => crate::reference::surface_params(scene).ok().map(|st| embed(&st)),
        };
        ReferenceParts { png: encode_rgba(&reference.image), st }
    }

    /// The parts of `c`.
    pub fn of_comparison(c: &Comparison) -> ReferenceParts {
        ReferenceParts::of(&c.scene, &c.reference, c.truth.is_some())
    }
}

/// The PNGs of [`images`], in order, the reference's (third) made already.
fn image_pngs(images: &[(String, &image::RgbaImage)], reference_png: Vec<u8>) -> Vec<Vec<u8>> {
    let mut pngs: Vec<_> =
        images.iter().enumerate().filter(|(i, _)| *i != 2).map(|(_, (_, img))| encode_rgba(img)).collect();
    pngs.insert(2, reference_png);
    pngs
}

/// Writes every file of a comparison into `dir` (a staging folder: see
/// [`crate::output::StagedDir`]); returns their paths. `parts` are
/// [`ReferenceParts::of`] `c`'s scene and reference.
///
/// Each piece is made once and the independent ones in parallel: an image's PNG is
/// its file's bytes and the page's embedded copy, each pair's coloured map serves
/// its heatmap file, the sheet and the page, and the sheet (the longest piece: a
/// zlib level-3 PNG of about 1800×1340) is drawn and encoded while the rest is made.
pub fn write(c: &Comparison, name: &str, dir: &Path, parts: ReferenceParts) -> Result<Vec<PathBuf>, ReportError> {
    let ReferenceParts { png: reference_png, st } = parts;
    let images = images(c);
    // The sheet's texts and images are drawn while the maps are coloured.
    let (base, maps) = rayon::join(|| sheet_base(c, name), || color_maps(c));
    // The sheet is the file people keep (docs/): zlib level 3, its rows unfiltered
    // and compressed in strips on both cores (png_io::encode_png_parallel), makes
    // the default scene's 673 KB where the fast setting (1) the other images use
    // makes 1443 KB (the png crate's level 3 with adaptive filters, on one core, had
    // made 751 KB).
    // Each file is written as soon as it is made: the rest while the sheet is encoded.
    let write = |file: &str, bytes: &[u8]| -> Result<PathBuf, ReportError> {
        let path = dir.join(file);
        crate::output::write_file(&path, bytes)?;
        Ok(path)
    };
    let (sheet, rest) = rayon::join(
        || base.and_then(|base| write("compare.png", &encode_rgb(&with_maps(base, c, &maps), 3))),
        || -> Result<_, ReportError> {
            let (pngs, (map_pngs, heatmaps)) = rayon::join(
                || image_pngs(&images, reference_png),
                || {
                    let map_pngs = [0, 1, 2].map(|i| encode_rgb(&maps[i], 1));
                    let heatmaps = maps.iter().map(|m| heatmap::framed(m).map(|h| encode_rgb(&h, 1)));
                    (map_pngs, heatmaps.collect::<Result<Vec<_>, _>>())
                },
            );
            let heatmaps = heatmaps?;
            let mut written = Vec::with_capacity(images.len() + 6);
            for ((file, _), png) in images.iter().zip(&pngs) {
                written.push(write(file, png)?);
            }
            for (kind, png) in PairKind::ALL.iter().zip(&heatmaps) {
                written.push(write(kind.heatmap_file(), png)?);
            }
            // metrics.json, which the page embeds too.
            let metrics = metrics_json(c, name);
            let json = serde_json::to_string_pretty(&metrics)
                .map_err(|e| ReportError::Encode { what: "metrics.json".into(), message: e.to_string() })?;
            let page = page(&Summary::of(c), name, &viewer_data_with(c, &pngs, &map_pngs, st, metrics), None);
            let json = write("metrics.json", (json + "\n").as_bytes())?;
            let page = write("index.html", page.as_bytes())?;
            Ok((written, [json, page]))
        },
    );
    let (sheet, (mut written, [json, page])) = (sheet?, rest?);
    written.extend([sheet, json, page]);
    Ok(written)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The widest words a sheet can have: the largest numbers, a long scene line,
    /// the device string, and the six steps of an attribution.
    fn widest_text(ablation: bool) -> SheetText {
        let stats = [
            "max 255.0 · mean 127.50 levels",
            "RMSE 127.50 · PSNR 6.0 dB",
            "> 1 level: 100.0% · > 8: 100.0%",
            "coverage mismatch: 16777216 px",
        ];
        SheetText {
            header: [
                "bumpmap compare · a-scene-with-a-long-name".into(),
                "4096×4096 · torus, 4096×4096 segments · point light at (-10000, -10000, -10000) · ripple-planar (period 0.0001) · orange-book shading".into(),
                "GPU: llvmpipe (LLVM 15.0.6, 256 bits) · Mesa 22.3.6 · reference: exact, CPU f64, one ray per pixel centre".into(),
            ],
            image_titles: IMAGE_TITLES.map(String::from),
            covers: ["covers 16777216 px".into(), "covers 16777216 px".into(), "covers 16777216 px".into()],
            heatmap_titles: PairKind::ALL.map(|k| heatmap_title(k).to_string()),
            stats: [stats.map(String::from), stats.map(String::from), stats.map(String::from)],
            chart: ablation.then(|| {
                let steps = (0..6)
                    .map(|k| {
                        [
                            format!("{k} per-fragment-vectors"),
                            "L and E per fragment from the interpolated position, converted with the interpolated frame".into(),
                            "-100.0%  · error 127.500 · change 127.500".into(),
                        ]
                    })
                    .collect();
                ("Error attribution: mean |surface-local − reference| = 127.500 levels over 16777216 px, steps switched on cumulatively".into(),
                 "share = error removed by the step / surface-local error (the shares sum to 100%); error = mean |step − reference|; change = mean |step − previous step|".into(),
                 steps)
            }),
        }
    }

    #[test]
    fn the_sheet_layout_never_overprints_and_keeps_the_scale_within_its_row_at_any_size() {
        let probe = Canvas::new(1, 1, PAPER);
        let measure = |t: &str, size: f64| probe.text_width(t, size);
        for (w, h, shown, beside) in [
            (32, 512, (32, 512), true),
            (1024, 64, (512, 32), false),
            (128, 128, (256, 256), true),
            (4096, 4096, (512, 512), true),
        ] {
            for ablation in [false, true] {
                let text = widest_text(ablation);
                let l = SheetLayout::new(w, h, &text, measure);
                let at = format!("{w}×{h}, ablation {ablation}");
                assert_eq!(l.shown, shown, "{at}");
                let mut boxes: Vec<(String, Rect)> = l.texts.iter().map(|t| (t.text.clone(), t.rect)).collect();
                for (i, r) in l.images.iter().enumerate() {
                    assert_eq!((r.w, r.h), shown, "{at}: image {i}");
                    boxes.push((format!("image {i}"), *r));
                }
                for row in &l.chart {
                    boxes.extend([&row.name, &row.description, &row.numbers].map(|t| (t.text.clone(), t.rect)));
                    let bars = Rect { x: row.zero - row.full / 4, y: row.bar_y, w: row.full + row.full / 4, h: 16 };
                    boxes.push(("bar".into(), bars));
                }
                assert_eq!(l.chart.len(), if ablation { 6 } else { 0 });
                let scale = match l.scale {
                    ScalePlace::Beside(r) => {
                        assert!(beside, "{at}: the scale should lie under the heatmaps");
                        // As tall as the heatmaps, level with them: never taller than the row.
                        assert_eq!((r.y, r.h), (l.images[3].y, shown.1), "{at}");
                        r
                    }
                    ScalePlace::Under(r) => {
                        assert!(!beside, "{at}: the scale should stand beside the heatmaps");
                        assert!(r.y > l.images[3].bottom() && r.h == heatmap::SCALE_ACROSS_HEIGHT, "{at}");
                        r
                    }
                };
                boxes.push(("scale".into(), scale));
                for (i, (a, ra)) in boxes.iter().enumerate() {
                    assert!(
                        ra.x + ra.w <= l.width && ra.bottom() <= l.height,
                        "{at}: {a} {ra:?} leaves the {}×{} sheet",
                        l.width,
                        l.height
                    );
                    for (b, rb) in &boxes[i + 1..] {
                        assert!(!ra.overlaps(rb), "{at}: {a} {ra:?} overprints {b} {rb:?}");
                    }
                }
            }
        }
    }

    #[test]
    fn the_page_shows_the_compared_scenes_s_t_never_a_truths() {
        // Against a truth (here the plane moved), the reference is the truth's: its
        // (s, t) are of another surface, so the page's map is the compared scene's own,
        // traced again, and a reference of the compared scene keeps that same map.
        use crate::compare::{DeviceSummary, References, Rendered, Timings};
        let parse = |sets: &[&str]| {
            let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
            crate::scene::Scene::parse(crate::scene::DEFAULT_SCENE_TOML, "default", &sets).unwrap()
        };
        let scene = parse(&["width=40", "height=30"]);
        let truth = parse(&["width=40", "height=30", "model.translate=[0.3, 0.1, -3.2]"]);
        let exact = |s: &crate::scene::Scene| crate::reference::render(s, &Default::default()).unwrap();
        let bits = |st: &[[f32; 2]]| viewer::st_bytes(st);
        let decoded = |e: viewer::EmbeddedSt| viewer::embedded_st_bytes(&e);
        let own = crate::reference::surface_params(&scene).unwrap();
        let truths = exact(&truth).st.unwrap();
        assert_ne!(bits(&own), bits(&truths), "the moved plane has other (s, t)");
        let black = image::RgbaImage::new(40, 30);
        let device = DeviceSummary {
            name: "test".into(),
            device_type: "cpu".into(),
            driver: "none".into(),
            driver_info: String::new(),
            driver_key: "none".into(),
            api_version: "1.3".into(),
            describe: "test".into(),
        };
        let measure = |references| {
            let rendered = Rendered { surface_local: black.clone(), eye: black.clone(), steps: None };
            crate::compare::measure(&scene, rendered, references, device.clone(), Timings::default()).unwrap()
        };
        let against_truth = measure(References { own: None, truth: Some((truth.clone(), exact(&truth))) });
        assert!(against_truth.reference.st.is_some(), "the guard, not a missing map, is what is tested");
        assert_eq!(decoded(ReferenceParts::of_comparison(&against_truth).st.unwrap()), bits(&own));
        let against_own = measure(References { own: Some(exact(&scene)), truth: None });
        assert_eq!(decoded(ReferenceParts::of_comparison(&against_own).st.unwrap()), bits(&own));
    }
}
