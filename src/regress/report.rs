//! The HTML report of a run: one page, every scene (failures first), the golden,
//! the render and pixelmatch's diff image side by side with the numbers.
//!
//! Self-contained: the images are inlined as `data:` URIs, so the page opens from
//! disk or from a downloaded CI artifact with no server and nothing beside it. Rows
//! are built as the run goes (each scene's images are encoded and dropped at once),
//! so a large suite does not hold every image in memory. Small images are shown
//! enlarged with `image-rendering: pixelated`, so a one-pixel change can be seen.
//! The script every page shares ([`crate::report::html::IMAGE_CHECK_SCRIPT`]) marks
//! the page `data-images="loaded N"` (or `"broken K of N"`, with the broken images
//! outlined) once it has loaded, which is also how the tests check it in a headless
//! browser.

use super::{CaseImages, CaseResult, RunReport, Status};
use crate::report::html::{escape, BODY, IMAGE_CHECK_SCRIPT};
use crate::report::viewer::{self, Embedded, Mode, Overlay, PairSlot, Slot};
use image::RgbaImage;
use std::fmt::Write as _;

/// Rows of the report so far, by section.
#[derive(Default)]
pub struct HtmlReport {
    errors: Vec<String>,
    failed: Vec<String>,
    written: Vec<String>,
    passed: Vec<String>,
    not_run: Vec<String>,
}

impl HtmlReport {
    /// A report with no rows yet.
    pub fn new() -> HtmlReport {
        HtmlReport::default()
    }

    /// Adds one scene's row: its images when it was rendered.
    pub fn add(&mut self, case: &CaseResult, images: Option<&CaseImages>) {
        let row = match images {
            Some(images) => row(case, images),
            None => error_row(case),
        };
        match case.status {
            Status::Error => self.errors.push(row),
            Status::NotRun => self.not_run.push(row),
            Status::Failed | Status::Missing => self.failed.push(row),
            Status::Written(_) => self.written.push(row),
            Status::Passed => self.passed.push(row),
        }
    }

    /// The page.
    pub fn finish(&self, report: &RunReport) -> String {
        let mut html = String::with_capacity(1 << 16);
        let title = format!("bumpmap regress {}", report.suite.display());
        let _ = write!(
            html,
            "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n\
             <meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n<title>{}</title>\n\
             <style>{STYLE}</style>\n</head>\n{BODY}\n<header>\n<h1>{}</h1>\n",
            escape(&title),
            escape(&title)
        );
        let _ = writeln!(
            html,
            "<p class=\"meta\">on {} · {} · {:.1} s</p>",
            escape(&report.device.describe()),
            match report.update {
                Some(mode) => format!("--update {}", mode.name()),
                None => "no goldens written (no --update)".into(),
            },
            report.time.as_secs_f64()
        );
        let failed = report.count(Status::Failed);
        let missing = report.count(Status::Missing);
        let errors = report.count(Status::Error);
        let written = self.written.len();
        html += "<p class=\"totals\">";
        let _ = write!(html, "<span class=\"chip\">{} scenes</span>", report.cases.len());
        let _ = write!(html, "<span class=\"chip passed\">{} passed</span>", self.passed.len());
        for (n, class, label) in
            [(errors, "error", "could not run"), (failed, "failed", "failed"), (missing, "missing", "missing golden")]
        {
            if n > 0 {
                let _ = write!(html, "<span class=\"chip {class}\">{n} {label}</span>");
            }
        }
        if written > 0 {
            let _ = write!(html, "<span class=\"chip written\">{written} written</span>");
        }
        if !self.not_run.is_empty() {
            let _ = write!(html, "<span class=\"chip error\">{} not run</span>", self.not_run.len());
        }
        html += "</p>\n</header>\n<main>\n";
        if let Some(why) = &report.stopped {
            let _ = writeln!(html, "<p class=\"stopped\">The rendering stopped: {}</p>", escape(why));
        }
        if report.interrupted {
            let _ = writeln!(
                html,
                "<p class=\"stopped\">The run was interrupted: {} without a verdict, listed last as not run.</p>",
                crate::report::count(self.not_run.len(), "scene")
            );
        }
        for (rows, heading) in [
            (&self.errors, "Could not run"),
            (&self.failed, "Failed or missing"),
            (&self.written, "Written by --update"),
            (&self.passed, "Passed"),
            (&self.not_run, "Not run: the run was interrupted"),
        ] {
            if rows.is_empty() {
                continue;
            }
            let _ = writeln!(html, "<h2>{heading} <span class=\"count\">{}</span></h2>", rows.len());
            for row in rows {
                html += row;
            }
        }
        html += "</main>\n";
        html += &viewer::script_element();
        html += IMAGE_CHECK_SCRIPT;
        html += "</body>\n</html>\n";
        html
    }
}

/// The row of a scene that could not be rendered: what is wrong, and its files.
fn error_row(case: &CaseResult) -> String {
    let mut s = String::new();
    let (status, badge) = if case.status == Status::NotRun { ("not-run", "not run") } else { ("error", "error") };
    let _ = write!(
        s,
        "<article class=\"case error\" id=\"scene-{}\" data-status=\"{status}\">\n<h3><span class=\"badge\">{badge}</span>\
         <span class=\"name\">{}</span></h3>\n<ul class=\"errors\">\n",
        escape(&case.name),
        escape(&case.name)
    );
    if case.status == Status::NotRun {
        let _ = writeln!(s, "<li><code>{}</code></li>", escape(super::NOT_RUN));
    }
    for error in &case.errors {
        let _ = writeln!(s, "<li><code>{}</code></li>", escape(error));
    }
    s += "</ul>\n<div class=\"body\">\n";
    s += &numbers(case);
    s += "</div>\n</article>\n";
    s
}

fn row(case: &CaseResult, images: &CaseImages) -> String {
    let (class, badge) = match case.status {
        Status::Error => ("error", "error"),
        Status::Passed => ("passed", "passed"),
        Status::Failed => ("failed", "failed"),
        Status::Missing => ("missing", "no golden"),
        Status::Written(_) => ("written", "written"),
        Status::NotRun => ("error", "not run"),
    };
    let mut s = String::new();
    let _ = write!(
        s,
        "<article class=\"case {class}\" id=\"scene-{}\" data-status=\"{class}\">\n<h3><span class=\"badge\">{badge}</span>\
         <span class=\"name\">{}</span><span class=\"size\">{}×{}</span></h3>\n<p class=\"line\">{}</p>\n<div class=\"body\">\n",
        escape(&case.name),
        escape(&case.name),
        case.size.0,
        case.size.1,
        escape(case.line().split_once(": ").map_or("", |(_, rest)| rest))
    );
    if case.is_failure() || case.is_error() {
        s += "<div class=\"viewer\">\n";
        viewer::push_element(&mut s, &format!("viewer-{}", escape(&case.name)), &viewer_data(case, images), "");
        s += "</div>\n";
    } else {
        s += "<div class=\"images\">\n";
        let expected_caption =
            if matches!(case.status, Status::Written(_)) { "golden before" } else { "expected (golden)" };
        let no_diff = if images.expected.is_some() { "another size: no diff" } else { "no diff" };
        s += &figure(images.expected.as_ref(), case.size, expected_caption, "no golden");
        s += &figure(Some(&images.actual), case.size, "actual (this render)", "");
        s += &figure(images.diff.as_ref(), case.size, "diff (pixelmatch)", no_diff);
        s += "</div>\n";
    }
    s += &numbers(case);
    s += "</div>\n</article>\n";
    s
}

/// Whether `case` failed on the largest level difference alone: pixelmatch counted
/// no more mismatched pixels than allowed, so its diff image shows nothing.
fn max_abs_alone(case: &CaseResult) -> bool {
    case.comparison
        .as_ref()
        .is_some_and(|c| c.mismatched <= c.allowed_mismatched && c.max_abs_matching > case.tolerance.max_abs)
}

/// A failure's viewer, with tabs as Playwright's report has them: diff, actual,
/// expected, side by side, slider; and where the pixels changed, amplified, which a
/// failure on `max_abs` alone opens with (pixelmatch's diff is blank there). The
/// pixels the ignore mask leaves out are hatched in every view.
fn viewer_data(case: &CaseResult, images: &CaseImages) -> viewer::Data {
    let mut slots = Vec::new();
    let mut embedded = vec![];
    if let Some(expected) = &images.expected {
        slots.push(Slot::new("expected", "expected (golden)", "expected", true));
        embedded.push(Embedded { id: "expected".into(), png: viewer::rgba_base64(expected) });
    }
    slots.push(Slot::new("actual", "actual (this render)", "actual", true));
    embedded.push(Embedded { id: "actual".into(), png: viewer::rgba_base64(&images.actual) });
    if let Some(diff) = &images.diff {
        slots.push(Slot::new("diff", "diff (pixelmatch)", "diff", true));
        embedded.push(Embedded { id: "diff".into(), png: viewer::rgba_base64(diff) });
    }
    let comparable = images.diff.is_some();
    let mut modes = Vec::new();
    if comparable {
        modes.push(Mode::new("diff", "diff", "single", Some(&["diff"])));
    }
    modes.push(Mode::new("actual", "actual", "single", Some(&["actual"])));
    if images.expected.is_some() {
        modes.push(Mode::new("expected", "expected", "single", Some(&["expected"])));
        modes.push(Mode::new("side", "side by side", "side", None));
        modes.push(Mode::new("slider", "slider", "swipe", None));
    }
    let mut pairs = Vec::new();
    if comparable {
        modes.push(Mode::new("changes", "changed pixels (amplified)", "heatmap", None));
        pairs.push(PairSlot {
            id: "changes".into(),
            label: "where actual and expected differ".into(),
            short: "actual − expected".into(),
            title: "actual vs expected".into(),
            a: "expected".into(),
            b: "actual".into(),
            computed: true,
            note: Some("grey: unchanged; orange → yellow: 1 → 255 levels".into()),
            amplified: true,
        });
    }
    let mut data = viewer::Data::new(slots, pairs, modes);
    data.config.start = Some(
        if max_abs_alone(case) {
            "changes"
        } else if comparable {
            "diff"
        } else {
            "actual"
        }
        .into(),
    );
    if let Some(mask) = &images.ignored {
        let (w, h) = mask.dimensions();
        let hatch = RgbaImage::from_fn(w, h, |x, y| {
            if mask.is_ignored(x, y) {
                image::Rgba([255, 255, 255, 255])
            } else {
                image::Rgba([0, 0, 0, 0])
            }
        });
        embedded.push(Embedded { id: "mask".into(), png: viewer::rgba_base64(&hatch) });
        data.config.overlay = Some(Overlay { id: "mask".into(), label: "ignored by the mask".into() });
    }
    data.images = embedded;
    data
}

/// The size an image of `w`×`h` is shown at, and whether it is enlarged: small
/// images by a whole factor (crisp pixels), large ones at most 360 px wide.
fn shown(w: u32, h: u32) -> (u32, u32, bool) {
    if w <= 180 {
        let k = (256 / w.max(1)).clamp(1, 4);
        (w * k, h * k, true)
    } else {
        let dw = w.min(360);
        (dw, (h as u64 * dw as u64 / w as u64) as u32, false)
    }
}

/// A figure with `image`, or, without one, a placeholder of the scene's shown size
/// saying `none`.
fn figure(image: Option<&RgbaImage>, size: (u32, u32), caption: &str, none: &str) -> String {
    let Some(image) = image else {
        let (dw, dh, _) = shown(size.0, size.1);
        return format!(
            "<figure><div class=\"none\" style=\"width:{dw}px;height:{dh}px\">{}</div><figcaption>{}</figcaption></figure>\n",
            escape(none),
            escape(caption)
        );
    };
    let (dw, dh, enlarged) = shown(image.width(), image.height());
    let class = if enlarged { " class=\"pixelated\"" } else { "" };
    format!(
        "<figure><img{class} src=\"data:image/png;base64,{}\" width=\"{dw}\" height=\"{dh}\" alt=\"{}\">\
         <figcaption>{}</figcaption></figure>\n",
        viewer::rgba_base64(image),
        escape(caption),
        escape(caption)
    )
}

/// The numbers of a scene, as a small table, then its notes and artifacts.
fn numbers(case: &CaseResult) -> String {
    let t = &case.tolerance;
    let mut rows: Vec<(String, String, String, bool)> = Vec::new();
    if let Some(c) = &case.comparison {
        let share = super::tolerance::percent(c.mismatched, c.compared);
        rows.push((
            "mismatched".into(),
            format!("{} of {} ({share})", group(c.mismatched), group(c.compared)),
            format!("≤ {} at threshold {}", group(c.allowed_mismatched), t.threshold),
            c.mismatched > c.allowed_mismatched,
        ));
        rows.push((
            "max |Δ| matching".into(),
            format!("{} levels", c.max_abs_matching),
            format!("≤ {}", t.max_abs),
            c.max_abs_matching > t.max_abs,
        ));
        rows.push(("max |Δ| all".into(), format!("{} levels", c.max_abs), String::new(), false));
        rows.push(("mean |Δ|".into(), format!("{:.3} levels", c.mean_abs), String::new(), false));
        rows.push(("anti-aliased".into(), format!("{} excused", group(c.anti_aliased)), String::new(), false));
        if c.ignored > 0 || t.ignore_mask.is_some() {
            rows.push(("ignored".into(), format!("{} by the mask", group(c.ignored)), String::new(), false));
        }
    }
    let mut s = String::from("<div class=\"numbers\">\n<table>\n");
    for (label, value, allowed, bad) in rows {
        let class = if bad { " class=\"bad\"" } else { "" };
        let _ = writeln!(
            s,
            "<tr><th>{}</th><td{class}>{}</td><td class=\"allowed\">{}</td></tr>",
            escape(&label),
            escape(&value),
            escape(&allowed)
        );
    }
    let _ = writeln!(
        s,
        "<tr><th>scene</th><td colspan=\"2\"><code>{}</code></td></tr>",
        escape(&case.scene_path.display().to_string())
    );
    let _ = writeln!(s, "<tr><th>golden</th><td colspan=\"2\"><code>{}</code></td></tr>", escape(&case.golden_used()));
    if let Some(device) = &case.golden_device {
        let _ = writeln!(s, "<tr><th>golden by</th><td colspan=\"2\">{}</td></tr>", escape(device));
    }
    s += "</table>\n";
    let notes = case.notes();
    if !notes.is_empty() {
        s += "<ul class=\"notes\">\n";
        for note in &notes {
            let _ = writeln!(s, "<li>{}</li>", escape(note));
        }
        s += "</ul>\n";
    }
    if !case.artifacts.is_empty() {
        s += "<p class=\"artifacts\">artifacts: ";
        let names: Vec<String> =
            case.artifacts.iter().map(|p| format!("<code>{}</code>", escape(&p.display().to_string()))).collect();
        s += &names.join(" ");
        s += "</p>\n";
    }
    s += "</div>\n";
    s
}

/// `16384` as `16,384`.
fn group(n: u64) -> String {
    let digits = n.to_string();
    let mut out = String::new();
    for (i, c) in digits.chars().enumerate() {
        if i > 0 && (digits.len() - i).is_multiple_of(3) {
            out.push(',');
        }
        out.push(c);
    }
    out
}

const STYLE: &str = r#"
:root { --pass: #1a7f37; --fail: #cf222e; --error: #8250df; --missing: #bc4c00; --written: #0969da; --bg: #f6f8fa;
        --text: #1f2328; --muted: #59636e; --line: #d1d9e0; }
* { box-sizing: border-box; }
body { margin: 0; background: var(--bg); color: var(--text);
       font: 14px/1.45 system-ui, -apple-system, "Segoe UI", Roboto, "Helvetica Neue", Arial, sans-serif; }
header { background: #fff; border-bottom: 1px solid var(--line); padding: 18px 32px 14px; }
h1 { font-size: 20px; margin: 0 0 2px; font-weight: 600; }
.meta { color: var(--muted); margin: 0; }
.totals { display: flex; gap: 8px; flex-wrap: wrap; margin: 12px 0 0; }
.chip { border: 1px solid var(--line); border-radius: 999px; padding: 1px 10px; font-weight: 600; font-size: 13px;
        background: #fff; }
.chip.passed { color: var(--pass); border-color: var(--pass); }
.chip.failed { color: #fff; background: var(--fail); border-color: var(--fail); }
.chip.error { color: #fff; background: var(--error); border-color: var(--error); }
.chip.missing { color: #fff; background: var(--missing); border-color: var(--missing); }
.chip.written { color: var(--written); border-color: var(--written); }
main { padding: 8px 32px 32px; max-width: 1500px; }
h2 { font-size: 15px; margin: 22px 0 10px; font-weight: 600; }
h2 .count { color: var(--muted); font-weight: normal; }
.case { background: #fff; border: 1px solid var(--line); border-left: 5px solid var(--pass); border-radius: 8px;
        padding: 14px 18px 16px; margin-bottom: 14px; }
.case.failed { border-left-color: var(--fail); }
.case.missing { border-left-color: var(--missing); }
.case.error { border-left-color: var(--error); }
.errors { margin: 6px 0 0; padding-left: 18px; color: var(--error); }
.stopped { color: var(--error); font-weight: 600; }
.case.written { border-left-color: var(--written); }
.case h3 { margin: 0; font-size: 15px; display: flex; align-items: center; gap: 10px; }
.case h3 .size { color: var(--muted); font-weight: normal; font-size: 13px; }
.badge { text-transform: uppercase; font-size: 10.5px; letter-spacing: .05em; padding: 2px 7px; border-radius: 4px;
         color: #fff; background: var(--pass); }
.failed .badge { background: var(--fail); }
.missing .badge { background: var(--missing); }
.error .badge { background: var(--error); }
.written .badge { background: var(--written); }
.line { margin: 6px 0 0; font: 12.5px/1.5 ui-monospace, SFMono-Regular, Menlo, Consolas, monospace; }
.passed .line { color: var(--muted); }
.body { display: flex; gap: 28px; margin-top: 12px; flex-wrap: wrap; align-items: flex-start; }
.images { display: flex; gap: 14px; flex-wrap: wrap; }
figure { margin: 0; }
figcaption { color: var(--muted); font-size: 12px; margin-top: 4px; text-align: center; }
img { display: block; max-width: 100%; height: auto; border: 1px solid var(--line);
      background: repeating-conic-gradient(#e8e8e8 0 25%, #fff 0 50%) 0 0 / 16px 16px; }
img.pixelated { image-rendering: pixelated; }
.broken img { outline: 3px solid var(--fail); }
.none { display: flex; align-items: center; justify-content: center; border: 1px dashed var(--line);
        color: var(--muted); font-size: 13px; background: #fafbfc; }
.numbers { min-width: 300px; flex: 1; }
.viewer { flex: 1 1 100%; min-width: 0; }
table { border-collapse: collapse; font-size: 13px; }
th, td { padding: 2px 14px 2px 0; text-align: left; vertical-align: top; }
th { color: var(--muted); font-weight: normal; white-space: nowrap; }
td { white-space: nowrap; }
td[colspan] { white-space: normal; }
td.bad { color: var(--fail); font-weight: 600; }
td.allowed { color: var(--muted); }
code { font: 12px ui-monospace, SFMono-Regular, Menlo, Consolas, monospace; }
.notes { margin: 8px 0 0; padding-left: 18px; color: #7d4e00; font-size: 13px; }
.artifacts { margin: 8px 0 0; color: var(--muted); font-size: 12.5px; }
body[data-images^="broken"] header::after { content: "Some images did not load."; color: var(--fail);
        display: block; margin-top: 8px; font-weight: 600; }
"#;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn counts_are_grouped() {
        assert_eq!(
            [group(0), group(999), group(1000), group(16384), group(1234567)],
            ["0", "999", "1,000", "16,384", "1,234,567"]
        );
    }
}
