//! Draws `docs/scaling.png` from the data `cargo bench --bench scaling` wrote
//! (`target/scaling.csv`, or the file given as the first argument), and prints the
//! table of fitted exponents for docs/benchmarks.md:
//! `cargo run --release --example scaling_plot [CSV] [PNG]`.
//!
//! Each series is fitted with `t = a + b·n^p` (a ≥ 0: a fixed cost such as a
//! process's start-up or a frame's submit and wait; b·n^p the work), by least squares
//! on relative errors for each p on a 0.005 grid, a and b solved exactly for each.
//! The exponent p is what the table reports, beside the one the algorithm should
//! have (1 for every series here: each pixel, sample, triangle, frame or point is
//! the same work).

use plotters::prelude::*;
use std::collections::BTreeMap;

/// The exponent each series should have.
fn expected(series: &str) -> f64 {
    match series {
        "render-pixels" | "render-triangles" | "reference-pixels" | "reference-samples" | "diff-pixels"
        | "job-frames" | "sweep-points" => 1.0,
        other => panic!("unknown series {other}"),
    }
}

/// What one unit of work is, for the table.
fn unit(series: &str) -> &'static str {
    match series {
        "render-pixels" | "reference-pixels" | "diff-pixels" => "pixels",
        "render-triangles" => "triangles",
        "reference-samples" => "samples per pixel",
        "job-frames" => "frames",
        _ => "points",
    }
}

/// The fit `t = a + b·n^p` of `points` (n, t): (a, b, p), least squares on t's
/// relative error.
fn fit(points: &[(f64, f64)]) -> (f64, f64, f64) {
    let mut best = (f64::INFINITY, 0.0, 0.0, 1.0);
    for step in 0..=440 {
        let p = 0.3 + 0.005 * step as f64;
        // Weighted least squares of t = a + b·x, x = n^p, weights 1/t².
        let (mut s1, mut sx, mut sxx, mut st, mut sxt) = (0.0, 0.0, 0.0, 0.0, 0.0);
        for &(n, t) in points {
            let (w, x) = (1.0 / (t * t), n.powf(p));
            (s1, sx, sxx, st, sxt) = (s1 + w, sx + w * x, sxx + w * x * x, st + w * t, sxt + w * x * t);
        }
        let det = s1 * sxx - sx * sx;
        let (mut a, mut b) = ((sxx * st - sx * sxt) / det, (s1 * sxt - sx * st) / det);
        if a < 0.0 || !a.is_finite() {
            (a, b) = (0.0, sxt / sxx);
        }
        let err: f64 = points.iter().map(|&(n, t)| ((a + b * n.powf(p)) / t - 1.0).powi(2)).sum();
        if err < best.0 {
            best = (err, a, b, p);
        }
    }
    (best.1, best.2, best.3)
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let root = env!("CARGO_MANIFEST_DIR");
    let csv = args.first().cloned().unwrap_or_else(|| format!("{root}/target/scaling.csv"));
    let png = args.get(1).cloned().unwrap_or_else(|| format!("{root}/docs/scaling.png"));
    let text = std::fs::read_to_string(&csv).map_err(|e| format!("{csv}: {e} (run `cargo bench --bench scaling` first)"))?;
    let mut series: BTreeMap<String, Vec<(f64, f64)>> = BTreeMap::new();
    for (i, line) in text.lines().enumerate().skip(1) {
        let cols: Vec<&str> = line.split(',').collect();
        let [name, work, seconds] = cols[..] else { return Err(format!("{csv}:{}: expected 3 columns", i + 1).into()) };
        series.entry(name.to_string()).or_default().push((work.parse()?, seconds.parse()?));
    }

    println!("| series | work | time | fixed a | fitted p | expected |");
    println!("|---|---|---|---|---|---|");
    let mut fits = BTreeMap::new();
    for (name, points) in &series {
        let (a, b, p) = fit(points);
        let (first, last) = (points[0], points[points.len() - 1]);
        println!(
            "| {name} | {} to {} {} | {:.3} to {:.1} ms | {:.2} ms | {p:.2} | {:.0} |",
            first.0,
            last.0,
            unit(name),
            first.1 * 1e3,
            last.1 * 1e3,
            a * 1e3,
            expected(name)
        );
        fits.insert(name.clone(), (a, b, p));
    }

    bumpmap::report::register_font();
    let (width, height) = (1000u32, 640u32);
    let mut rgb = vec![0u8; (width * height * 3) as usize];
    draw(&mut rgb, (width, height), &series, &fits)?;
    image::RgbImage::from_raw(width, height, rgb).ok_or("the plot buffer is width × height RGB")?.save(&png)?;
    println!("\nwrote {png}");
    Ok(())
}

type Fits = BTreeMap<String, (f64, f64, f64)>;

/// Draws every series and its fit into `rgb`.
fn draw(
    rgb: &mut [u8],
    size: (u32, u32),
    series: &BTreeMap<String, Vec<(f64, f64)>>,
    fits: &Fits,
) -> Result<(), Box<dyn std::error::Error>> {
    let area = BitMapBackend::with_buffer(rgb, size).into_drawing_area();
    area.fill(&WHITE)?;
    let all: Vec<(f64, f64)> = series.values().flatten().copied().collect();
    let (x_lo, x_hi) = all.iter().fold((f64::MAX, f64::MIN), |(l, h), p| (l.min(p.0), h.max(p.0)));
    let (y_lo, y_hi) = all.iter().fold((f64::MAX, f64::MIN), |(l, h), p| (l.min(p.1), h.max(p.1)));
    let mut chart = ChartBuilder::on(&area)
        .caption("bumpmap: time against work (log-log); dashed: the fit t = a + b·n^p", ("sans-serif", 20))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(60)
        .build_cartesian_2d((x_lo * 0.7..x_hi * 1.4).log_scale(), (y_lo * 0.7..y_hi * 1.4).log_scale())?;
    chart
        .configure_mesh()
        .x_desc("work: pixels, triangles, samples per pixel, frames or points")
        .y_desc("seconds")
        .label_style(("sans-serif", 14))
        .draw()?;
    for (i, (name, points)) in series.iter().enumerate() {
        let color = Palette99::pick(i).to_rgba();
        let (a, b, p) = fits[name];
        chart
            .draw_series(LineSeries::new(points.iter().copied(), color.stroke_width(2)))?
            .label(format!("{name} ({}): p = {p:.2}, expected {:.0}", unit(name), expected(name)))
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2)));
        chart.draw_series(points.iter().map(|&(n, t)| Circle::new((n, t), 3, color.filled())))?;
        let (n0, n1) = (points[0].0, points[points.len() - 1].0);
        let curve: Vec<(f64, f64)> =
            (0..=40).map(|k| n0 * (n1 / n0).powf(k as f64 / 40.0)).map(|n| (n, a + b * n.powf(p))).collect();
        chart.draw_series(DashedLineSeries::new(curve, 4, 4, color.stroke_width(1)))?;
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperLeft)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font(("sans-serif", 14))
        .draw()?;
    area.present()?;
    Ok(())
}
