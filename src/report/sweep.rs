//! What `sweep` writes: `sweep.csv`, a plot of each metric against the first varied
//! key (PNG and SVG), `index.html`, and the per-point lines it prints.
//!
//! Plots: x is the first varied key; with more keys, one line per value of the
//! others (the second key's values in the legend). Each pair has its colour and
//! marker; the lines of one pair get lighter with the second key's value. An axis
//! is logarithmic where its values are all positive and span a factor of 10 or
//! more; keys whose values are not all numbers are placed evenly and labelled
//! with their text.

use super::compare::STYLE;
use super::html::{escape, BODY, IMAGE_CHECK_SCRIPT};
use super::ReportError;
use crate::compare::sweep::{Sweep, SweepPoint};
use crate::compare::PairKind;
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

/// One line of a plot.
struct Line {
    pair: PairKind,
    /// Index of its value on the other axes (0 with one axis).
    group: usize,
    label: String,
    points: Vec<(f64, f64)>,
}

/// What one plot shows.
struct PlotData {
    title: String,
    x_title: String,
    y_title: String,
    /// x positions of the first key's values, and their labels for a key that is
    /// not numeric.
    categories: Option<Vec<String>>,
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
    let mut lines = Vec::new();
    for group in 0..per_value {
        for pair in PairKind::ALL {
            let mut points = Vec::new();
            let mut label = String::new();
            for (i, &x) in xs.iter().enumerate() {
                let n = i * per_value + group;
                let Some(p) = sweep.points.get(n) else { continue };
                if label.is_empty() {
                    let rest: Vec<String> =
                        axes[1..].iter().zip(&p.values[1..]).map(|(a, v)| format!("{}={v}", a.key)).collect();
                    label = if rest.is_empty() {
                        pair.title().to_string()
                    } else {
                        format!("{}, {}", pair.title(), rest.join(", "))
                    };
                }
                if let Some(y) = metric(p.pair(pair), name).filter(|y| y.is_finite()) {
                    points.push((x, y));
                }
            }
            lines.push(Line { pair, group, label, points });
        }
    }
    PlotData {
        title: format!("{} vs {} · {scene}", metric_title(name), axes[0].key),
        x_title: axes[0].key.clone(),
        y_title: metric_title(name).to_string(),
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

fn draw_chart<DB, X, Y>(
    root: &DrawingArea<DB, Shift>,
    data: &PlotData,
    x: X,
    y: Y,
    x_log: bool,
    y_log: bool,
) -> Result<(), ReportError>
where
    DB: DrawingBackend,
    X: AsRangedCoord<Value = f64>,
    Y: AsRangedCoord<Value = f64>,
    X::CoordDescType: Ranged<ValueType = f64> + ValueFormatter<f64>,
    Y::CoordDescType: Ranged<ValueType = f64> + ValueFormatter<f64>,
{
    let err = ReportError::draw;
    root.fill(&WHITE).map_err(err)?;
    // The legend has its own column on the right, so it never hides a line.
    let (plot_area, legend_area) = root.split_horizontally(root.dim_in_pixel().0.saturating_sub(LEGEND_WIDTH));
    let mut chart = ChartBuilder::on(&plot_area)
        .caption(&data.title, ("sans-serif", 20))
        .margin(16)
        .x_label_area_size(48)
        .y_label_area_size(72)
        .build_cartesian_2d(x, y)
        .map_err(err)?;
    let categories = data.categories.clone();
    let x_format = move |v: &f64| match &categories {
        Some(labels) => {
            let i = v.round();
            if (v - i).abs() < 1e-6 && i >= 0.0 && (i as usize) < labels.len() {
                labels[i as usize].clone()
            } else {
                String::new()
            }
        }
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
    let mut legend_y = 60;
    for line in &data.lines {
        if line.points.is_empty() {
            continue;
        }
        let color = lighter(pair_color(line.pair), line.group, data.groups);
        let style = ShapeStyle::from(&color).stroke_width(2);
        chart.draw_series(LineSeries::new(line.points.clone(), style)).map_err(err)?;
        let pair = line.pair;
        chart
            .draw_series(line.points.iter().map(|&p| EmptyElement::at(p) + marker(pair, (0, 0), color)))
            .map_err(err)?;
        legend_area
            .draw(
                &(EmptyElement::at((8, legend_y))
                    + PathElement::new(vec![(0, 0), (26, 0)], style)
                    + marker(pair, (13, 0), color)
                    + Text::new(line.label.clone(), (34, -8), ("sans-serif", 14))),
            )
            .map_err(err)?;
        legend_y += 24;
    }
    root.present().map_err(err)
}

/// The marker of a pair: circle, triangle, square.
fn marker<DB: DrawingBackend>(kind: PairKind, at: (i32, i32), color: RGBColor) -> DynElement<'static, DB, (i32, i32)> {
    let style = ShapeStyle::from(&color).filled();
    match kind {
        PairKind::SurfaceLocalVsReference => Circle::new(at, 4, style).into_dyn(),
        PairKind::EyeVsReference => TriangleMarker::new(at, 6, style).into_dyn(),
        PairKind::SurfaceLocalVsEye => Rectangle::new([(at.0 - 4, at.1 - 4), (at.0 + 4, at.1 + 4)], style).into_dyn(),
    }
}

fn draw_plot<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, data: &PlotData) -> Result<(), ReportError> {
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
    // A log x axis is labelled at the values swept (its own ticks would be 10, 20, …).
    let mut keys = xs.clone();
    keys.sort_by(f64::total_cmp);
    keys.dedup();
    let log_x = || (x_lo..x_hi).log_scale().with_key_points(keys.clone());
    match (x_log, y_log) {
        (false, false) => draw_chart(root, data, x_lo..x_hi, y_lo..y_hi, false, false),
        (true, false) => draw_chart(root, data, log_x(), y_lo..y_hi, true, false),
        (false, true) => draw_chart(root, data, x_lo..x_hi, (y_lo..y_hi).log_scale(), false, true),
        (true, true) => draw_chart(root, data, log_x(), (y_lo..y_hi).log_scale(), true, true),
    }
}

/// The plot size, in pixels.
pub const PLOT_SIZE: (u32, u32) = (1100, 560);
/// The legend's column, at the right of the plot.
const LEGEND_WIDTH: u32 = 330;

/// One metric's plot as a PNG image and an SVG document.
pub fn plot(sweep: &Sweep, name: &str, scene: &str) -> Result<(image::RgbImage, String), ReportError> {
    super::register_font();
    let data = plot_data(sweep, name, scene);
    let (w, h) = PLOT_SIZE;
    let mut rgb = vec![255u8; (w * h * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut rgb, (w, h)).into_drawing_area();
        draw_plot(&root, &data)?;
    }
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (w, h)).into_drawing_area();
        draw_plot(&root, &data)?;
    }
    Ok((image::RgbImage::from_raw(w, h, rgb).expect("w × h × 3"), svg))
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

/// `index.html`: the plots, a table of the points (`id="sweep"`, one `data-point`
/// row each) and links to the CSV and the SVGs.
pub fn html(sweep: &Sweep, scene: &str, summary: &str) -> String {
    let keys: Vec<&str> = sweep.grid.axes.iter().map(|a| a.key.as_str()).collect();
    let mut body = format!(
        "<h1>bumpmap sweep · {}</h1>\n<p>{} points over {} · {}×{} · {}</p>\n<p class=\"dim\">GPU: {} · \
         <a href=\"sweep.csv\">sweep.csv</a></p>\n<h2>Plots</h2>\n",
        escape(scene),
        sweep.points.len(),
        escape(&keys.join(" × ")),
        sweep.width,
        sweep.height,
        escape(summary),
        escape(&sweep.device.describe())
    );
    for name in PLOT_METRICS {
        body += &format!(
            "<figure><img src=\"plot-{name}.png\" alt=\"{name}\" style=\"width:100%;max-width:1100px\"><figcaption>\
             <a href=\"plot-{name}.svg\">plot-{name}.svg</a></figcaption></figure>\n"
        );
    }
    body += "<h2>Points (8-bit levels)</h2>\n<table id=\"sweep\"><tr>";
    for k in &keys {
        body += &format!("<th>{}</th>", escape(k));
    }
    for kind in PairKind::ALL {
        body += &format!("<th>{} mean_abs</th><th>max_abs</th>", escape(kind.title()));
    }
    body += "</tr>\n";
    for p in &sweep.points {
        body += &format!("<tr data-point=\"{}\">", p.index);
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
         <style>{STYLE}</style></head>\n{BODY}\n{body}{IMAGE_CHECK_SCRIPT}</body></html>\n",
        escape(scene)
    )
}

/// Writes `sweep.csv`, the plots and `index.html` into `dir` (a staging folder).
pub fn write(sweep: &Sweep, scene: &str, summary: &str, dir: &Path) -> Result<Vec<PathBuf>, ReportError> {
    let mut written = Vec::new();
    let path = dir.join("sweep.csv");
    crate::output::write_file(&path, csv(sweep)?.as_bytes())?;
    written.push(path);
    for name in PLOT_METRICS {
        let (png, svg) = plot(sweep, name, scene)?;
        let path = dir.join(format!("plot-{name}.png"));
        crate::png_io::write_png(&path, &crate::png_io::Pixels::rgb(&png), &Default::default(), &Default::default())?;
        written.push(path);
        let path = dir.join(format!("plot-{name}.svg"));
        crate::output::write_file(&path, svg.as_bytes())?;
        written.push(path);
    }
    let path = dir.join("index.html");
    crate::output::write_file(&path, html(sweep, scene, summary).as_bytes())?;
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

    #[test]
    fn ticks_are_short() {
        assert_eq!([tick(0.0), tick(2.0), tick(0.25), tick(12.5), tick(1500.0)], ["0", "2", "0.25", "12.5", "1500"]);
        assert_eq!([tick(0.0125), tick(0.00002)], ["0.0125", "2.0e-5"]);
    }
}
