//! What `sweep` writes: `sweep.csv`, a plot of each metric against the first varied
//! key (PNG and SVG), `index.html`, and the per-point lines it prints.
//!
//! Plots: x is the first varied key; with more keys, one line per value of the
//! others (the second key's values in the legend). Each pair has its colour and
//! marker; the lines of one pair get lighter with the second key's value. An axis
//! is logarithmic where its values are all positive and span a factor of 10 or
//! more; keys whose values are not all numbers are placed evenly and labelled
//! with their text.

use super::compare::{summary_parts, STYLE};
use super::html::{escape, BODY, IMAGE_CHECK_SCRIPT};
use super::viewer::script_json;
use super::ReportError;
use crate::compare::banded::BandedComparison;
use crate::compare::sweep::{Sweep, SweepPoint};
use crate::compare::{Comparison, PairKind};
use crate::metrics::PairMetrics;
use plotters::coord::combinators::BindKeyPoints;
use plotters::coord::ranged1d::{AsRangedCoord, Ranged, ValueFormatter};
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::{Path, PathBuf};

/// The metrics of each pair in `sweep.csv`, in column order.
pub const CSV_METRICS: [&str; 14] = [
    "compared",
    "max_abs",
    "mean_abs",
    "rmse",
    "psnr",
    "over_1_count",
    "over_1_fraction",
    "over_2_count",
    "over_2_fraction",
    "over_4_count",
    "over_4_fraction",
    "over_8_count",
    "over_8_fraction",
    "coverage_mismatch",
];

/// The metrics plotted, one file each (`plot-<metric>.png` and `.svg`).
pub const PLOT_METRICS: [&str; 7] =
    ["max_abs", "mean_abs", "rmse", "psnr", "over_1_fraction", "over_8_fraction", "coverage_mismatch"];

/// A metric by its CSV name; `None` for a PSNR of identical images.
pub fn metric(m: &PairMetrics, name: &str) -> Option<f64> {
    let over = |levels: u32, fraction: bool| m.over(levels).map(|o| if fraction { o.fraction } else { o.count as f64 });
    match name {
        "compared" => Some(m.compared as f64),
        "max_abs" => Some(m.max_abs),
        "mean_abs" => Some(m.mean_abs),
        "rmse" => Some(m.rmse),
        "psnr" => m.psnr,
        "coverage_mismatch" => Some(m.coverage_mismatch.total as f64),
        _ => {
            let rest = name.strip_prefix("over_")?;
            let (levels, kind) = rest.split_once('_')?;
            over(levels.parse().ok()?, kind == "fraction")
        }
    }
}

/// The y-axis title of a metric.
fn metric_title(name: &str) -> &'static str {
    match name {
        "max_abs" => "max |difference| (levels)",
        "mean_abs" => "mean |difference| (levels)",
        "rmse" => "RMSE (levels)",
        "psnr" => "PSNR (dB)",
        "over_1_fraction" => "fraction of pixels above 1 level",
        "over_8_fraction" => "fraction of pixels above 8 levels",
        "coverage_mismatch" => "pixels covered in one image only",
        _ => "value",
    }
}

fn csv_number(v: Option<f64>) -> String {
    v.map_or(String::new(), |v| format!("{v}"))
}

/// `sweep.csv`: one row per point, the varied keys first, then `<pair>.<metric>`
/// for every pair and metric, then (with `--ablate`) `ablation.<step>.error` and
/// `ablation.<step>.share`, and last the `device` and its `driver` identity (so
/// the rows of sweeps on two drivers can go in one table). A PSNR of identical
/// images is empty.
pub fn csv(sweep: &Sweep) -> Result<String, ReportError> {
    let fail = |e: csv::Error| ReportError::Encode { what: "sweep.csv".into(), message: e.to_string() };
    let mut w = csv::Writer::from_writer(Vec::new());
    let mut header: Vec<String> = sweep.grid.axes.iter().map(|a| a.key.clone()).collect();
    for kind in PairKind::ALL {
        header.extend(CSV_METRICS.iter().map(|m| format!("{}.{m}", kind.key())));
    }
    let steps: Vec<&'static str> = sweep
        .points
        .first()
        .and_then(|p| p.ablation.as_ref())
        .map_or(vec![], |a| a.steps.iter().map(|e| e.name).collect());
    for name in &steps {
        header.push(format!("ablation.{name}.error"));
        header.push(format!("ablation.{name}.share"));
    }
    header.extend(["device".to_string(), "driver".to_string()]);
    w.write_record(&header).map_err(fail)?;
    for p in &sweep.points {
        let mut row = p.values.clone();
        for kind in PairKind::ALL {
            row.extend(CSV_METRICS.iter().map(|m| csv_number(metric(p.pair(kind), m))));
        }
        if let Some(a) = &p.ablation {
            for e in &a.steps {
                row.push(csv_number(Some(e.error)));
                row.push(csv_number(e.share));
            }
        }
        row.extend([sweep.device.describe(), sweep.device.driver_key.clone()]);
        w.write_record(&row).map_err(fail)?;
    }
    let bytes = w.into_inner().map_err(|e| ReportError::Encode { what: "sweep.csv".into(), message: e.to_string() })?;
    String::from_utf8(bytes).map_err(|e| ReportError::Encode { what: "sweep.csv".into(), message: e.to_string() })
}

/// Whether values (all positive, spanning at least a factor of 10) want a log axis.
pub fn wants_log(values: &[f64]) -> bool {
    let (lo, hi) = values.iter().fold((f64::INFINITY, 0.0f64), |(lo, hi), &v| (lo.min(v), hi.max(v)));
    !values.is_empty() && values.iter().all(|&v| v > 0.0 && v.is_finite()) && hi / lo >= 10.0
}

/// A number for an axis label: few digits, no trailing zeros.
fn tick(v: f64) -> String {
    let a = v.abs();
    let s = if a == 0.0 {
        "0".to_string()
    } else if a >= 1000.0 {
        format!("{v:.0}")
    } else if a >= 10.0 {
        format!("{v:.1}")
    } else if a >= 0.1 {
        format!("{v:.2}")
    } else if a >= 0.001 {
        format!("{v:.4}")
    } else {
        format!("{v:.1e}")
    };
    if s.contains('.') && !s.contains('e') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    }
}

/// One line of a plot: a pair at one value of the other keys.
struct Line {
    pair: PairKind,
    /// Index of its value on the other axes (0 with one axis).
    group: usize,
    /// The other keys' values, `mesh.subdivisions=16`; empty with one key.
    group_label: String,
    /// `(x, y, sweep point)` of each point that has a value.
    points: Vec<(f64, f64, usize)>,
    /// An earlier line with exactly these values, which this one is drawn over
    /// (dashed, with hollow markers, so that both show).
    same_as: Option<usize>,
}

impl Line {
    fn label(&self) -> String {
        if self.group_label.is_empty() {
            self.pair.title().to_string()
        } else {
            format!("{}, {}", self.pair.title(), self.group_label)
        }
    }
}

/// What one plot shows.
struct PlotData {
    title: String,
    x_title: String,
    y_title: String,
    /// x positions of the first key's values, and their labels for a key that is
    /// not numeric.
    categories: Option<Vec<String>>,
    /// The first key's values are all whole numbers.
    x_integer: bool,
    groups: usize,
    lines: Vec<Line>,
}

fn pair_color(kind: PairKind) -> RGBColor {
    match kind {
        PairKind::SurfaceLocalVsReference => RGBColor(214, 72, 38),
        PairKind::EyeVsReference => RGBColor(38, 110, 200),
        PairKind::SurfaceLocalVsEye => RGBColor(90, 150, 60),
    }
}

/// The first key's position of every point, and its labels if not numeric.
fn x_positions(sweep: &Sweep) -> (Vec<f64>, Option<Vec<String>>) {
    let axis = &sweep.grid.axes[0];
    let numeric: Option<Vec<f64>> = axis.values.iter().map(|v| v.trim().parse::<f64>().ok()).collect();
    match numeric {
        Some(xs) if xs.iter().all(|x| x.is_finite()) => (xs, None),
        _ => ((0..axis.values.len()).map(|i| i as f64).collect(), Some(axis.values.clone())),
    }
}

fn plot_data(sweep: &Sweep, name: &str, scene: &str) -> PlotData {
    let (xs, categories) = x_positions(sweep);
    let axes = &sweep.grid.axes;
    let per_value: usize = axes[1..].iter().map(|a| a.values.len()).product();
    let mut lines: Vec<Line> = Vec::new();
    for group in 0..per_value {
        for pair in PairKind::ALL {
            let mut points = Vec::new();
            let mut group_label = String::new();
            for (i, &x) in xs.iter().enumerate() {
                let n = i * per_value + group;
                let Some(p) = sweep.points.get(n) else { continue };
                if i == 0 {
                    let rest: Vec<String> =
                        axes[1..].iter().zip(&p.values[1..]).map(|(a, v)| format!("{}={v}", a.key)).collect();
                    group_label = rest.join(", ");
                }
                if let Some(y) = metric(p.pair(pair), name).filter(|y| y.is_finite()) {
                    points.push((x, y, n));
                }
            }
            let same = |l: &Line| {
                !points.is_empty()
                    && l.points.len() == points.len()
                    && l.points.iter().zip(&points).all(|(a, b)| a.0 == b.0 && a.1 == b.1)
            };
            let same_as = lines.iter().position(same);
            lines.push(Line { pair, group, group_label, points, same_as });
        }
    }
    PlotData {
        title: format!("{} vs {} · {scene}", metric_title(name), axes[0].key),
        x_title: axes[0].key.clone(),
        y_title: metric_title(name).to_string(),
        x_integer: categories.is_none() && xs.iter().all(|x| x.fract() == 0.0),
        categories,
        groups: per_value,
        lines,
    }
}

fn lighter(c: RGBColor, group: usize, groups: usize) -> RGBColor {
    if groups <= 1 {
        return c;
    }
    let t = 0.6 * group as f64 / (groups - 1) as f64;
    let mix = |v: u8| (v as f64 + (255.0 - v as f64) * t).round() as u8;
    RGBColor(mix(c.0), mix(c.1), mix(c.2))
}

/// The labelled values of a logarithmic axis over `[lo, hi]`: 1, 2 and 5 times the
/// powers of ten in it, or every whole multiple when that leaves fewer than three
/// (so an axis spanning one decade has labels on both sides of its power of ten).
pub fn log_ticks(lo: f64, hi: f64) -> Vec<f64> {
    if !(lo > 0.0 && hi >= lo && hi.is_finite()) {
        return Vec::new();
    }
    let ticks = |multiples: &[f64]| -> Vec<f64> {
        let (k0, k1) = (lo.log10().floor() as i32, hi.log10().ceil() as i32);
        let mut out = Vec::new();
        for k in k0..=k1 {
            for m in multiples {
                // Divided, so that 0.3 is 0.3 and not 3 × 0.1 = 0.30000000000000004.
                let v = if k < 0 { m / 10f64.powi(-k) } else { m * 10f64.powi(k) };
                if v >= lo && v <= hi {
                    out.push(v);
                }
            }
        }
        out
    };
    let coarse = ticks(&[1.0, 2.0, 5.0]);
    if coarse.len() >= 3 {
        coarse
    } else {
        ticks(&[1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0])
    }
}

/// Where a point was drawn on a plot, in the plot image's pixels.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
pub struct Spot {
    /// The sweep point.
    pub point: usize,
    /// The marker's centre column, from the image's left edge.
    pub x: i32,
    /// The marker's centre row, from the image's top edge.
    pub y: i32,
}

/// The height of the plot above its legend.
const CHART_HEIGHT: u32 = 430;
/// The width of a plot (wider when its legend needs it).
const PLOT_WIDTH: u32 = 880;
const LEGEND_FONT: f64 = 14.0;
const LEGEND_ROW: u32 = 22;

/// The legend under a plot: a column per pair, a row per value of the other keys,
/// each cell the line's swatch, `no values` for a line with none, or a note mark
/// for a line with the same values as another.
struct Legend {
    /// x of each pair's column, and of the row labels.
    columns: [i32; 3],
    label_x: i32,
    notes: Vec<String>,
    width: u32,
    height: u32,
}

fn text_width(text: &str) -> u32 {
    ("sans-serif", LEGEND_FONT).into_font().box_size(text).map(|(w, _)| w).unwrap_or(text.len() as u32 * 8)
}

fn legend(data: &PlotData) -> Legend {
    let label_w = data.lines.iter().map(|l| text_width(&l.group_label)).max().unwrap_or(0);
    let label_w = if label_w > 0 { label_w + 24 } else { 0 };
    let column_w = PairKind::ALL.iter().map(|k| text_width(k.title()).max(120) + 28).max().unwrap_or(160);
    let columns = [0, 1, 2].map(|i| (16 + label_w + i * column_w) as i32);
    let notes: Vec<String> = data
        .lines
        .iter()
        .filter_map(|l| {
            let other = &data.lines[l.same_as?];
            Some(format!("{} has the same values as {} (drawn dashed, over it)", l.label(), other.label()))
        })
        .enumerate()
        .map(|(i, n)| format!("{} {n}", note_mark(i)))
        .collect();
    let notes_w = notes.iter().map(|n| text_width(n)).max().unwrap_or(0) + 32;
    Legend {
        columns,
        label_x: 16,
        width: (16 + label_w + 3 * column_w + 16).max(notes_w),
        height: 8 + LEGEND_ROW * (1 + data.groups as u32) + 20 * notes.len() as u32 + 8,
        notes,
    }
}

/// The mark of the `i`-th note: `*1`, `*2`, ….
fn note_mark(i: usize) -> String {
    format!("*{}", i + 1)
}

fn draw_chart<DB, X, Y>(
    root: &DrawingArea<DB, Shift>,
    data: &PlotData,
    x: X,
    y: Y,
    x_log: bool,
    y_log: bool,
) -> Result<Vec<Spot>, ReportError>
where
    DB: DrawingBackend,
    X: AsRangedCoord<Value = f64>,
    Y: AsRangedCoord<Value = f64>,
    X::CoordDescType: Ranged<ValueType = f64> + ValueFormatter<f64>,
    Y::CoordDescType: Ranged<ValueType = f64> + ValueFormatter<f64>,
{
    let err = ReportError::draw;
    root.fill(&WHITE).map_err(err)?;
    let (chart_area, legend_area) = root.split_vertically(CHART_HEIGHT);
    let mut chart = ChartBuilder::on(&chart_area)
        .caption(&data.title, ("sans-serif", 20))
        .margin(16)
        .x_label_area_size(48)
        .y_label_area_size(72)
        .build_cartesian_2d(x, y)
        .map_err(err)?;
    let categories = data.categories.clone();
    let integer = data.x_integer;
    let x_format = move |v: &f64| match &categories {
        Some(labels) => {
            let i = v.round();
            if (v - i).abs() < 1e-6 && i >= 0.0 && (i as usize) < labels.len() {
                labels[i as usize].clone()
            } else {
                String::new()
            }
        }
        // A whole-number key is never labelled between its values.
        None if integer && v.fract().abs() > 1e-9 => String::new(),
        None => tick(*v),
    };
    let x_desc = format!("{}{}", data.x_title, if x_log { " (log scale)" } else { "" });
    let y_desc = format!("{}{}", data.y_title, if y_log { " (log scale)" } else { "" });
    let mut mesh = chart.configure_mesh();
    mesh.x_desc(x_desc)
        .y_desc(y_desc)
        .x_label_formatter(&x_format)
        .y_label_formatter(&|v| tick(*v))
        .label_style(("sans-serif", 14))
        .axis_desc_style(("sans-serif", 16));
    if let Some(labels) = &data.categories {
        mesh.x_labels(labels.len());
    }
    mesh.draw().map_err(err)?;

    let legend = legend(data);
    let cell_y = |group: usize| (8 + LEGEND_ROW * (1 + group as u32) + LEGEND_ROW / 2) as i32;
    for (i, kind) in PairKind::ALL.into_iter().enumerate() {
        let at = (legend.columns[i], 8);
        legend_area.draw(&Text::new(kind.title(), at, ("sans-serif", LEGEND_FONT))).map_err(err)?;
    }
    let mut spots = Vec::new();
    let mut notes = 0;
    for line in &data.lines {
        let color = lighter(pair_color(line.pair), line.group, data.groups);
        let style = ShapeStyle::from(&color).stroke_width(2);
        let column = legend.columns[PairKind::ALL.iter().position(|&k| k == line.pair).expect("a pair")];
        let (cx, cy) = (column, cell_y(line.group));
        if line.pair == PairKind::ALL[0] && !line.group_label.is_empty() {
            let label = Text::new(line.group_label.clone(), (legend.label_x, cy - 8), ("sans-serif", LEGEND_FONT));
            legend_area.draw(&label).map_err(err)?;
        }
        if line.points.is_empty() {
            let none = Text::new("no values", (cx, cy - 8), ("sans-serif", LEGEND_FONT).into_font().color(&color));
            legend_area.draw(&none).map_err(err)?;
            continue;
        }
        let xy: Vec<(f64, f64)> = line.points.iter().map(|p| (p.0, p.1)).collect();
        let hollow = line.same_as.is_some();
        // Categories have no order between them: their points are not joined.
        if data.categories.is_none() {
            if hollow {
                chart.draw_series(DashedLineSeries::new(xy.clone(), 8, 6, style)).map_err(err)?;
            } else {
                chart.draw_series(LineSeries::new(xy.clone(), style)).map_err(err)?;
            }
        }
        let pair = line.pair;
        chart
            .draw_series(xy.iter().map(|&p| EmptyElement::at(p) + marker(pair, (0, 0), color, hollow)))
            .map_err(err)?;
        spots.extend(line.points.iter().map(|&(x, y, point)| {
            let (px, py) = chart.backend_coord(&(x, y));
            Spot { point, x: px, y: py }
        }));
        let swatch = EmptyElement::at((cx, cy))
            + PathElement::new(vec![(0, 0), (26, 0)], style)
            + marker(pair, (13, 0), color, hollow);
        legend_area.draw(&swatch).map_err(err)?;
        if hollow {
            let mark = Text::new(note_mark(notes), (cx + 34, cy - 8), ("sans-serif", LEGEND_FONT));
            legend_area.draw(&mark).map_err(err)?;
            notes += 1;
        }
    }
    for (i, note) in legend.notes.iter().enumerate() {
        let y = (8 + LEGEND_ROW * (1 + data.groups as u32) + 6 + 20 * i as u32) as i32;
        legend_area.draw(&Text::new(note.clone(), (legend.label_x, y), ("sans-serif", 13))).map_err(err)?;
    }
    root.present().map_err(err)?;
    Ok(spots)
}

/// The marker of a pair: circle, triangle, square; `hollow` ones a size larger, so
/// a filled one under them shows.
fn marker<DB: DrawingBackend>(
    kind: PairKind,
    at: (i32, i32),
    color: RGBColor,
    hollow: bool,
) -> DynElement<'static, DB, (i32, i32)> {
    let style = if hollow { ShapeStyle::from(&color).stroke_width(2) } else { ShapeStyle::from(&color).filled() };
    let grow = if hollow { 3 } else { 0 };
    match kind {
        PairKind::SurfaceLocalVsReference => Circle::new(at, 4 + grow, style).into_dyn(),
        PairKind::EyeVsReference => TriangleMarker::new(at, 6 + grow, style).into_dyn(),
        PairKind::SurfaceLocalVsEye => {
            Rectangle::new([(at.0 - 4 - grow, at.1 - 4 - grow), (at.0 + 4 + grow, at.1 + 4 + grow)], style).into_dyn()
        }
    }
}

fn draw_plot<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, data: &PlotData) -> Result<Vec<Spot>, ReportError> {
    let xs: Vec<f64> = data.lines.iter().flat_map(|l| l.points.iter().map(|p| p.0)).collect();
    let ys: Vec<f64> = data.lines.iter().flat_map(|l| l.points.iter().map(|p| p.1)).collect();
    let bounds = |v: &[f64]| v.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &x| (lo.min(x), hi.max(x)));
    let (x_lo, x_hi) = if xs.is_empty() { (0.0, 1.0) } else { bounds(&xs) };
    let (y_lo, y_hi) = if ys.is_empty() { (0.0, 1.0) } else { bounds(&ys) };
    let x_log = data.categories.is_none() && wants_log(&xs);
    let y_log = wants_log(&ys);
    let pad = |lo: f64, hi: f64, log: bool| -> (f64, f64) {
        if log {
            (lo / 1.25, hi * 1.25)
        } else if hi > lo {
            let d = 0.06 * (hi - lo);
            (lo - d, hi + d)
        } else {
            (lo - 0.5_f64.max(lo.abs() * 0.1), hi + 0.5_f64.max(hi.abs() * 0.1))
        }
    };
    let (x_lo, x_hi) = if data.categories.is_some() { (x_lo - 0.5, x_hi + 0.5) } else { pad(x_lo, x_hi, x_log) };
    let (y_lo, y_hi) = pad(y_lo, y_hi, y_log);
    // Counts and fractions start at 0.
    let y_lo = if !y_log && ys.iter().all(|&y| y >= 0.0) { y_lo.max(0.0) } else { y_lo };
    // A log x axis is labelled at the values swept (up to 16 of them; its own ticks
    // would be 10, 20, …), a log y axis at 1, 2, 5 × 10ᵏ; a linear whole-number
    // axis only at whole numbers (the formatter).
    let mut keys = xs.clone();
    keys.sort_by(f64::total_cmp);
    keys.dedup();
    if x_log && keys.len() > 16 {
        keys = log_ticks(x_lo, x_hi);
    }
    let y_keys = if y_log { log_ticks(y_lo, y_hi) } else { Vec::new() };
    let log_x = || (x_lo..x_hi).log_scale().with_key_points(keys.clone());
    let log_y = || (y_lo..y_hi).log_scale().with_key_points(y_keys.clone());
    match (x_log, y_log) {
        (false, false) => draw_chart(root, data, x_lo..x_hi, y_lo..y_hi, false, false),
        (true, false) => draw_chart(root, data, log_x(), y_lo..y_hi, true, false),
        (false, true) => draw_chart(root, data, x_lo..x_hi, log_y(), false, true),
        (true, true) => draw_chart(root, data, log_x(), log_y(), true, true),
    }
}

/// One metric's plot: a PNG image, an SVG document, and where each point was drawn.
/// The legend is under the plot, sized to what it says, so nothing is clipped and
/// no part of the image is left empty.
pub fn plot(sweep: &Sweep, name: &str, scene: &str) -> Result<(image::RgbImage, String, Vec<Spot>), ReportError> {
    super::register_font();
    let data = plot_data(sweep, name, scene);
    let legend = legend(&data);
    let (w, h) = (PLOT_WIDTH.max(legend.width), CHART_HEIGHT + legend.height);
    let mut rgb = vec![255u8; (w * h * 3) as usize];
    let spots = {
        let root = BitMapBackend::with_buffer(&mut rgb, (w, h)).into_drawing_area();
        draw_plot(&root, &data)?
    };
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (w, h)).into_drawing_area();
        draw_plot(&root, &data)?;
    }
    Ok((image::RgbImage::from_raw(w, h, rgb).expect("w × h × 3"), svg, spots))
}

/// The line printed for a finished point when not on a terminal.
pub fn point_line(sweep_len: usize, axes: &[crate::scene::grid::Axis], p: &SweepPoint) -> String {
    let keys: Vec<String> = axes.iter().zip(&p.values).map(|(a, v)| format!("{}={v}", a.key)).collect();
    format!(
        "point {}/{sweep_len} {}: mean_abs surface-local {:.3}, eye {:.3} levels vs reference ({:.0} ms)",
        p.index + 1,
        keys.join(" "),
        p.pair(PairKind::SurfaceLocalVsReference).mean_abs,
        p.pair(PairKind::EyeVsReference).mean_abs,
        p.ms
    )
}

/// What a sweep's scenes are, in one line: each part of [`summary_parts`] that
/// every point shares as it is, and each part that varies as its first and last
/// values (`plane, 2×2 … 64×64 quads`).
pub fn swept_summary(sweep: &Sweep) -> String {
    let parts: Vec<[String; 4]> = sweep.points.iter().map(|p| summary_parts(&p.scene)).collect();
    let Some(first) = parts.first() else { return String::new() };
    (0..4)
        .map(|i| {
            let mut seen: Vec<&String> = Vec::new();
            for p in &parts {
                if !seen.contains(&&p[i]) {
                    seen.push(&p[i]);
                }
            }
            match seen.len() {
                1 => first[i].clone(),
                2 => format!("{} | {}", seen[0], seen[1]),
                n => format!("{} … {} ({n} values)", seen[0], seen[n - 1]),
            }
        })
        .collect::<Vec<_>>()
        .join(" · ")
}

/// The file of point `index`'s images and numbers, beside `index.html`:
/// `points/0003.js` (numbered as `sweep.csv`'s rows, from 0).
pub fn point_file(index: usize) -> String {
    format!("points/{index:04}.js")
}

/// Writes [`point_file`]: a script that hands the viewer the point's comparison
/// (`report::compare::viewer_data`: its images, heatmaps, `(s, t)` and metrics), so
/// that the page, opened from disk, loads one point's images when it is asked for.
pub fn write_point(dir: &Path, index: usize, c: &Comparison, name: &str) -> Result<PathBuf, ReportError> {
    write_point_data(dir, index, &super::compare::viewer_data(c, name))
}

/// [`write_point`] of a point compared in bands: the viewer gets the pictures
/// `shown` ([`super::banded::Pictures`]), not the full images.
pub fn write_banded_point(
    dir: &Path,
    index: usize,
    c: &BandedComparison,
    shown: &[image::RgbImage; 6],
    name: &str,
) -> Result<PathBuf, ReportError> {
    write_point_data(dir, index, &super::banded::viewer_data(c, shown, name))
}

fn write_point_data(dir: &Path, index: usize, data: &super::viewer::Data) -> Result<PathBuf, ReportError> {
    let script = format!("BumpmapViewer.deliver(\"{index}\", {});\n", script_json(data));
    let path = dir.join(point_file(index));
    crate::output::write_file(&path, script.as_bytes())?;
    Ok(path)
}

/// The page's own script: a click on a table row or a plot's point shows that
/// point's images (its [`point_file`], loaded on demand); point 0 first.
const SWEEP_INIT: &str = r#"(function () {
  const root = document.getElementById("viewer");
  let viewer = null, loading = Promise.resolve();
  const show = (n) => {
    loading = loading.then(async () => {
      const data = await BumpmapViewer.fetchScript(root.dataset.pattern.replace("N", String(n).padStart(4, "0")), String(n));
      if (viewer) await BumpmapViewer.load(viewer, data);
      else viewer = await BumpmapViewer.fromData(root, data);
      const table = document.getElementById("point-metrics");
      table.textContent = "";
      table.append(BumpmapViewer.metricsTable(data.metrics, data.config.pairs));
      for (const e of document.querySelectorAll("[data-point]")) e.classList.toggle("shown", e.dataset.point === String(n));
      const row = document.querySelector(`tr[data-point="${n}"]`);
      document.getElementById("point-title").textContent = "Point " + (n + 1) + ": " + row.dataset.keys;
      root.dataset.point = n;
    }).catch((e) => { root.dataset.viewer = "error: " + e.message; });
  };
  for (const e of document.querySelectorAll("[data-point]")) {
    e.addEventListener("click", (ev) => { ev.preventDefault(); show(Number(e.dataset.point)); });
  }
  show(0);
})();"#;

/// The sweep page's own style, after [`STYLE`].
const SWEEP_STYLE: &str =
    ".plots{display:grid;grid-template-columns:repeat(auto-fill,minmax(460px,1fr));gap:14px;max-width:1900px}\
.plot{position:relative;margin:0}.plot img{display:block;width:100%;height:auto}\
.spot{position:absolute;width:16px;height:16px;margin:-8px 0 0 -8px;border-radius:50%;cursor:pointer}\
.spot:hover,.spot.shown{outline:2px solid #e0a000}\
tr[data-point]{cursor:pointer}tr[data-point]:hover td{background:#26262c}tr.shown td{background:#30303a}";

/// `index.html`: the swept scene, the viewer of one point's images (a click on a
/// plot's point or a table row picks it), the plots (each point of each a link),
/// a table of the points (`id="sweep"`, one `data-point` row each) and links to
/// the CSV and the SVGs. `spots[i]` is where [`plot`] drew each point of
/// [`PLOT_METRICS`]`[i]`, in an image of `sizes[i]`.
pub fn html(sweep: &Sweep, scene: &str, plots: &[(Vec<Spot>, (u32, u32))]) -> String {
    let keys: Vec<&str> = sweep.grid.axes.iter().map(|a| a.key.as_str()).collect();
    let values: Vec<String> = sweep.grid.axes.iter().map(|a| format!("{} = {}", a.key, a.values.join(", "))).collect();
    let mut body = format!(
        "<h1>bumpmap sweep · {}</h1>\n<p>{} points: {} · {}×{}</p>\n<p>{}</p>\n<p class=\"dim\">GPU: {} · \
         <a href=\"sweep.csv\">sweep.csv</a></p>\n",
        escape(scene),
        sweep.points.len(),
        escape(&values.join(" × ")),
        sweep.width,
        sweep.height,
        escape(&swept_summary(sweep)),
        escape(&sweep.device.describe())
    );
    body += &format!(
        "<h2 id=\"point-title\">Point 1</h2>\n<div id=\"viewer\" data-pattern=\"{}\"></div>\n<div id=\"point-metrics\"></div>\n",
        point_file(0).replace("0000", "N")
    );
    body += "<h2>Plots</h2>\n<p class=\"dim\">Click a point to see its images.</p>\n<div class=\"plots\">\n";
    for (name, (spots, (w, h))) in PLOT_METRICS.iter().zip(plots) {
        body += &format!("<figure class=\"plot\" data-plot=\"{name}\"><img src=\"plot-{name}.png\" alt=\"{name}\">");
        for s in spots {
            body += &format!(
                "<a class=\"spot\" href=\"#\" data-point=\"{}\" style=\"left:{:.3}%;top:{:.3}%\" title=\"point {}\"></a>",
                s.point,
                100.0 * s.x as f64 / *w as f64,
                100.0 * s.y as f64 / *h as f64,
                s.point + 1
            );
        }
        body += &format!("<figcaption><a href=\"plot-{name}.svg\">plot-{name}.svg</a></figcaption></figure>\n");
    }
    body += "</div>\n<h2>Points (8-bit levels)</h2>\n<table id=\"sweep\"><tr>";
    for k in &keys {
        body += &format!("<th>{}</th>", escape(k));
    }
    for kind in PairKind::ALL {
        for m in ["mean_abs", "max_abs"] {
            body += &format!("<th>{}<br>{m}</th>", escape(kind.title()));
        }
    }
    body += "</tr>\n";
    for p in &sweep.points {
        let point_keys: Vec<String> = keys.iter().zip(&p.values).map(|(k, v)| format!("{k}={v}")).collect();
        body += &format!("<tr data-point=\"{}\" data-keys=\"{}\">", p.index, escape(&point_keys.join(" ")));
        for v in &p.values {
            body += &format!("<td>{}</td>", escape(v));
        }
        for kind in PairKind::ALL {
            let m = p.pair(kind);
            body += &format!("<td>{:.3}</td><td>{:.2}</td>", m.mean_abs, m.max_abs);
        }
        body += "</tr>\n";
    }
    body += "</table>\n";
    format!(
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>bumpmap sweep · {}</title>\
         <style>{STYLE}{SWEEP_STYLE}</style></head>\n{BODY}\n{body}<script>{}</script>\n<script>{SWEEP_INIT}</script>\n\
         {IMAGE_CHECK_SCRIPT}</body></html>\n",
        escape(scene),
        super::viewer::SCRIPT
    )
}

/// Writes `sweep.csv`, the plots and `index.html` into `dir` (a staging folder;
/// the points' files are written as they finish, by [`write_point`]).
pub fn write(sweep: &Sweep, scene: &str, dir: &Path) -> Result<Vec<PathBuf>, ReportError> {
    let mut written = Vec::new();
    let path = dir.join("sweep.csv");
    crate::output::write_file(&path, csv(sweep)?.as_bytes())?;
    written.push(path);
    let mut plots = Vec::new();
    for name in PLOT_METRICS {
        let (png, svg, spots) = plot(sweep, name, scene)?;
        plots.push((spots, png.dimensions()));
        let path = dir.join(format!("plot-{name}.png"));
        crate::png_io::write_png(&path, &crate::png_io::Pixels::rgb(&png), &Default::default(), &Default::default())?;
        written.push(path);
        let path = dir.join(format!("plot-{name}.svg"));
        crate::output::write_file(&path, svg.as_bytes())?;
        written.push(path);
    }
    let path = dir.join("index.html");
    crate::output::write_file(&path, html(sweep, scene, &plots).as_bytes())?;
    written.push(path);
    Ok(written)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::metrics::{compare, LevelImage};

    fn metrics(a: f64, b: f64) -> PairMetrics {
        let image = |v: f64| LevelImage { width: 2, height: 1, levels: vec![[v; 3], [0.0; 3]], covered: vec![true; 2] };
        compare(&image(a), &image(b)).unwrap().metrics
    }

    #[test]
    fn every_csv_metric_has_a_value_and_a_psnr_of_identical_images_is_empty() {
        let m = metrics(12.0, 2.0);
        for name in CSV_METRICS {
            assert!(metric(&m, name).is_some(), "{name}");
        }
        // One of two pixels is 10 levels off in every channel.
        assert_eq!(metric(&m, "max_abs"), Some(10.0));
        assert_eq!(metric(&m, "mean_abs"), Some(5.0));
        assert_eq!(metric(&m, "over_8_count"), Some(1.0));
        assert_eq!(metric(&m, "over_8_fraction"), Some(0.5));
        assert_eq!(metric(&m, "compared"), Some(2.0));
        assert_eq!(metric(&m, "coverage_mismatch"), Some(0.0));
        assert_eq!(metric(&m, "nonsense"), None);
        assert_eq!(metric(&metrics(3.0, 3.0), "psnr"), None);
        assert_eq!(csv_number(None), "");
        assert_eq!(csv_number(Some(0.25)), "0.25");
    }

    #[test]
    fn an_axis_is_logarithmic_when_its_positive_values_span_a_decade() {
        assert!(wants_log(&[2.0, 4.0, 8.0, 16.0, 32.0]));
        assert!(!wants_log(&[2.0, 4.0, 8.0]), "a factor of 4");
        assert!(!wants_log(&[0.0, 1.0, 100.0]), "zero has no logarithm");
        assert!(!wants_log(&[]));
        assert!(wants_log(&[0.25, 8.3]));
    }

    /// A sweep over `keys` (each `KEY=V1,V2,…`) whose point `n` has the metrics
    /// `each(n)` for its three pairs.
    fn fake_sweep(keys: &[&str], each: impl Fn(usize) -> [PairMetrics; 3]) -> Sweep {
        let axes = keys.iter().map(|k| crate::scene::grid::Axis::parse(k, "test").unwrap()).collect();
        let grid = crate::scene::grid::Grid::new(axes).unwrap();
        let points = (0..grid.len())
            .map(|n| SweepPoint {
                index: n,
                values: grid.coordinates(n).iter().zip(&grid.axes).map(|(&i, a)| a.values[i].clone()).collect(),
                scene: crate::scene::Scene::parse(crate::scene::DEFAULT_SCENE_TOML, "default", &grid.overrides(n))
                    .unwrap(),
                metrics: each(n).to_vec(),
                ablation: None,
                ms: 1.0,
            })
            .collect();
        let device = crate::compare::DeviceSummary {
            name: "test".into(),
            device_type: "cpu".into(),
            driver: "d".into(),
            driver_info: "1".into(),
            driver_key: "d".into(),
            api_version: "1.3".into(),
            describe: "test · d 1".into(),
        };
        Sweep { grid, points, device, width: 2, height: 1 }
    }

    /// The texts of an SVG: (text-anchor, x, y, text).
    fn svg_texts(svg: &str) -> Vec<(String, f64, f64, String)> {
        let attr = |tag: &str, name: &str| -> String {
            let tag = format!(" {tag}");
            let at = tag.find(&format!(" {name}=\"")).map(|i| i + name.len() + 3);
            at.map(|i| tag[i..].split('"').next().unwrap_or("").to_string()).unwrap_or_default()
        };
        svg.split("<text ")
            .skip(1)
            .map(|t| {
                let (tag, rest) = t.split_once('>').unwrap();
                let text = rest.split("</text>").next().unwrap().trim().to_string();
                (
                    attr(tag, "text-anchor"),
                    attr(tag, "x").parse().unwrap_or(f64::NAN),
                    attr(tag, "y").parse().unwrap_or(f64::NAN),
                    text,
                )
            })
            .collect()
    }

    /// The y-axis labels (right-aligned) and x-axis labels (centred, under the plot) of a plot.
    fn axis_labels(svg: &str) -> (Vec<String>, Vec<String>) {
        let texts = svg_texts(svg);
        let y = texts.iter().filter(|t| t.0 == "end").map(|t| t.3.clone()).collect();
        let x = texts
            .iter()
            .filter(|t| t.0 == "middle" && t.2 > 300.0 && t.2 < CHART_HEIGHT as f64 - 30.0 && !t.3.is_empty())
            .map(|t| t.3.clone())
            .collect();
        (y, x)
    }

    #[test]
    fn a_whole_number_key_is_labelled_at_whole_numbers_only() {
        let sweep = fake_sweep(&["mesh.subdivisions=1,2,3,4,5"], |n| {
            [metrics(10.0 - n as f64, 0.0), metrics(0.3, 0.0), metrics(9.0 - n as f64, 0.0)]
        });
        let (_, svg, spots) = plot(&sweep, "mean_abs", "test").unwrap();
        let (_, x) = axis_labels(&svg);
        assert!(x.len() >= 5, "{x:?}");
        for label in &x {
            assert!(label.parse::<u32>().is_ok(), "x label {label:?} of {x:?}: a whole-number key has no fractions");
        }
        for want in ["1", "3", "5"] {
            assert!(x.iter().any(|l| l == want), "{want} in {x:?}");
        }
        assert_eq!(spots.len(), 15, "every point of the three lines has a spot");
    }

    #[test]
    fn a_log_axis_spanning_one_decade_is_labelled_below_its_power_of_ten_too() {
        assert_eq!(log_ticks(0.16, 3.75), [0.2, 0.5, 1.0, 2.0]);
        assert_eq!(log_ticks(0.2, 1.5), [0.2, 0.5, 1.0]);
        assert_eq!(log_ticks(0.2, 0.9), [0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9]);
        assert_eq!(log_ticks(4.0, 80.0), [5.0, 10.0, 20.0, 50.0]);
        assert!(log_ticks(0.0, 3.0).is_empty(), "no logarithm of 0");
        // mean_abs from 0.25 to 3: one decade, across 1.
        let sweep = fake_sweep(&["mesh.subdivisions=2,4,8"], |n| {
            let v = [3.0, 1.0, 0.25][n];
            [metrics(v, 0.0), metrics(v * 0.9, 0.0), metrics(v * 0.8, 0.0)]
        });
        let (_, svg, _) = plot(&sweep, "mean_abs", "test").unwrap();
        let (y, _) = axis_labels(&svg);
        let values: Vec<f64> = y.iter().map(|l| l.parse().unwrap()).collect();
        assert!(values.iter().any(|&v| v < 1.0) && values.iter().any(|&v| v >= 1.0), "y labels {y:?}");
    }

    #[test]
    fn the_legend_lists_every_line_names_the_empty_and_the_identical_and_fits_the_image() {
        // Point 0 of eye vs reference has images alike (PSNR null) at every point: a
        // line with no values; surface-local vs eye equals surface-local vs reference.
        let sweep = fake_sweep(&["mesh.subdivisions=2,4,8", "light.position=[0,0,1],[0,0,2]"], |n| {
            let v = 1.0 + n as f64;
            [metrics(v, 0.0), metrics(5.0, 5.0), metrics(v, 0.0)]
        });
        let (png, svg, _) = plot(&sweep, "psnr", "test").unwrap();
        let texts = svg_texts(&svg);
        let all: Vec<&str> = texts.iter().map(|t| t.3.as_str()).collect();
        assert_eq!(all.iter().filter(|t| **t == "no values").count(), 2, "eye vs reference at both lights: {all:?}");
        let notes: Vec<&&str> = all.iter().filter(|t| t.contains("has the same values as")).collect();
        assert_eq!(notes.len(), 2, "{notes:?}");
        assert!(notes[0].starts_with("*1 surface-local vs eye, light.position=[0,0,1] has the same values as surface-local vs reference, light.position=[0,0,1]"), "{notes:?}");
        for label in ["light.position=[0,0,1]", "light.position=[0,0,2]"] {
            assert!(all.contains(&label), "the legend names {label}: {all:?}");
        }
        // No text runs past the right edge.
        for (anchor, x, _, text) in &texts {
            if anchor == "start" || anchor.is_empty() {
                let right = *x + text_width(text) as f64;
                assert!(right <= png.width() as f64, "{text:?} ends at {right}, past {}", png.width());
            }
        }
        // No third of the image, across or down, is left empty.
        let (w, h) = png.dimensions();
        for cx in 0..3 {
            for cy in 0..3 {
                let ink = (cx * w / 3..(cx + 1) * w / 3)
                    .flat_map(|x| (cy * h / 3..(cy + 1) * h / 3).map(move |y| (x, y)))
                    .filter(|&(x, y)| png.get_pixel(x, y).0 != [255, 255, 255])
                    .count();
                assert!(ink > 50, "cell ({cx}, {cy}) of the {w}×{h} plot has {ink} pixels of ink");
            }
        }
    }

    #[test]
    fn points_of_a_key_that_is_not_a_number_are_not_joined() {
        let sweep = fake_sweep(&["light.position=[0,0,1],[0,1,1],[1,1,1]"], |n| {
            let v = 1.0 + n as f64;
            [metrics(v, 0.0), metrics(v / 2.0, 0.0), metrics(v / 3.0, 0.0)]
        });
        let (_, svg, spots) = plot(&sweep, "mean_abs", "test").unwrap();
        let joined = svg.split("<polyline").skip(1).filter(|p| {
            let points = p.split("points=\"").nth(1).unwrap_or("").split('"').next().unwrap_or("");
            points.split_whitespace().count() >= 3
        });
        assert_eq!(joined.count(), 0, "no line through three or more points");
        assert_eq!(spots.len(), 9);
        // The numbers do join theirs.
        let sweep =
            fake_sweep(&["mesh.subdivisions=1,2,3"], |_| [metrics(1.0, 0.0), metrics(2.0, 0.0), metrics(3.0, 0.0)]);
        let (_, svg, _) = plot(&sweep, "mean_abs", "test").unwrap();
        assert!(svg.split("<polyline").skip(1).any(|p| p
            .split("points=\"")
            .nth(1)
            .unwrap()
            .split('"')
            .next()
            .unwrap()
            .split_whitespace()
            .count()
            == 3));
    }

    #[test]
    fn the_page_says_what_was_swept_and_every_column_names_its_pair() {
        let sweep = fake_sweep(&["mesh.subdivisions=2,4,8", "bump.period=0.1,0.2"], |_| {
            [metrics(1.0, 0.0), metrics(2.0, 0.0), metrics(3.0, 0.0)]
        });
        // The default scene is a plane of 8×8 quads, a radial ripple of period 0.2: both varied here.
        assert_eq!(
            swept_summary(&sweep),
            "plane, 2×2 quads … plane, 8×8 quads (3 values) · point light at (0.2, 0.3, -2.9) · \
             ripple-radial (period 0.1) | ripple-radial (period 0.2) · ads shading"
        );
        let html = html(&sweep, "test", &[]);
        assert!(html.contains("6 points: mesh.subdivisions = 2, 4, 8 × bump.period = 0.1, 0.2"), "{html}");
        let header = html.split("<table id=\"sweep\"><tr>").nth(1).unwrap().split("</tr>").next().unwrap();
        let cells: Vec<&str> = header.split("<th>").skip(1).map(|c| c.trim_end_matches("</th>")).collect();
        assert_eq!(cells[..2], ["mesh.subdivisions", "bump.period"]);
        assert_eq!(cells.len(), 2 + 6);
        for (cell, kind) in cells[2..].iter().zip(PairKind::ALL.iter().flat_map(|k| [k, k])) {
            assert!(cell.starts_with(kind.title()), "{cell:?} names {}", kind.title());
        }
        assert_eq!(point_file(3), "points/0003.js");
    }

    #[test]
    fn ticks_are_short() {
        assert_eq!([tick(0.0), tick(2.0), tick(0.25), tick(12.5), tick(1500.0)], ["0", "2", "0.25", "12.5", "1500"]);
        assert_eq!([tick(0.0125), tick(0.00002)], ["0.0125", "2.0e-5"]);
    }
}
