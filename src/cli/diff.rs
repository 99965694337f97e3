//! `bumpmap diff A.png B.png`: the count of mismatched pixels, as pixelmatch 8.0.0
//! gives it, for CI jobs that compare renders with golden images.
//!
//! Exit codes: 0 when nothing mismatched, 1 when something did, 2 on an error (the
//! caller prints `bumpmap: error: {e:#}`); clap's own usage errors exit 2 as well.

use anyhow::{bail, Result};
use bumpmap::diff::{self, DiffOptions, DiffResult, IgnoreMask};
use bumpmap::scene::schema::NumRange;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// Compare two PNGs pixel by pixel with pixelmatch 8.0.0's semantics; exit 0 if they match, 1 if not, 2 on an error.
#[derive(clap::Args, Debug, Clone)]
pub struct DiffArgs {
    /// The expected image (PNG).
    pub a: PathBuf,
    /// The actual image (PNG), of the same size.
    pub b: PathBuf,
    /// Write the diff image to this PNG (atomically: a temporary file renamed over it).
    #[arg(short, long, value_name = "DIFF.png")]
    pub output: Option<PathBuf>,
    /// Largest OKLab HyAB distance at which pixels still match, in [0, 1] (black vs white is 1).
    #[arg(long, value_name = "T", default_value_t = 0.1, allow_negative_numbers = true,
          value_parser = super::ranges::number(NumRange::UNIT))]
    pub threshold: f64,
    /// Count anti-aliased pixels as mismatches instead of detecting and excusing them.
    #[arg(long)]
    pub include_aa: bool,
    /// Blend semi-transparent pixels over white instead of pixelmatch's checkerboard.
    #[arg(long)]
    pub no_checkerboard: bool,
    /// Skip the pixels where this PNG (same size) is visible and not black: alpha > 0 and any of R, G, B > 0.
    #[arg(long, value_name = "MASK.png")]
    pub ignore_mask: Option<PathBuf>,
    /// Also report the largest mismatched count in any N×N window (N clamped to the image).
    #[arg(long, value_name = "N", allow_negative_numbers = true, value_parser = super::ranges::whole(1, u32::MAX))]
    pub window: Option<u32>,
    /// Diff image: opacity of A in the grey background, in [0, 1].
    #[arg(long, value_name = "A", default_value_t = 0.1, allow_negative_numbers = true,
          value_parser = super::ranges::number(NumRange::UNIT))]
    pub alpha: f64,
    /// Diff image: colour of excused anti-aliased pixels.
    #[arg(long, value_name = "R,G,B", default_value = "255,255,0", value_parser = parse_rgb)]
    pub aa_color: [u8; 3],
    /// Diff image: colour of mismatched pixels.
    #[arg(long, value_name = "R,G,B", default_value = "255,0,0", value_parser = parse_rgb)]
    pub diff_color: [u8; 3],
    /// Diff image: colour of mismatched pixels that are darker in B (default: --diff-color).
    #[arg(long, value_name = "R,G,B", value_parser = parse_rgb)]
    pub diff_color_alt: Option<[u8; 3]>,
    /// Diff image: only the mismatched pixels, over a transparent background.
    #[arg(long)]
    pub diff_mask: bool,
    /// Print one JSON object instead of a line of text.
    #[arg(long)]
    pub json: bool,
}

/// `R,G,B`, each an integer in 0..=255.
fn parse_rgb(s: &str) -> Result<[u8; 3], String> {
    let parts: Vec<&str> = s.split(',').map(str::trim).collect();
    let rgb = match parts[..] {
        [r, g, b] => [r, g, b].map(|c| c.parse::<u8>()),
        _ => return Err("expected R,G,B (three integers in 0..=255, e.g. 255,0,0)".into()),
    };
    match rgb {
        [Ok(r), Ok(g), Ok(b)] => Ok([r, g, b]),
        _ => Err("each of R, G, B must be an integer in 0..=255".into()),
    }
}

impl DiffArgs {
    /// The library options these arguments ask for.
    pub fn options(&self) -> DiffOptions {
        DiffOptions {
            threshold: self.threshold,
            include_aa: self.include_aa,
            checkerboard: !self.no_checkerboard,
            window: self.window,
            diff_image: self.output.is_some(),
            classify: false,
            alpha: self.alpha,
            aa_color: self.aa_color,
            diff_color: self.diff_color,
            diff_color_alt: self.diff_color_alt,
            diff_mask: self.diff_mask,
        }
    }
}

/// Runs `bumpmap diff`: Ok(true) when pixels mismatched (exit 1), Ok(false) when none
/// did (exit 0), Err for an error (exit 2).
pub fn run(args: &DiffArgs) -> Result<bool> {
    let opts = args.options();
    if let Some(out) = &args.output {
        bumpmap::png_io::check_png_name(out, "-o", "the diff image").map_err(anyhow::Error::msg)?;
    }
    // A file that is no PNG is named by the read below, as it always was.
    if let Ok([width, height]) = bumpmap::png_io::dimensions(&args.a) {
        super::check_memory(&bumpmap::memory::diff(width, height))?;
    }
    let a = bumpmap::png_io::read_rgba(&args.a)?;
    let b = bumpmap::png_io::read_rgba(&args.b)?;
    let size = |img: &image::RgbaImage| format!("{}x{}", img.width(), img.height());
    if b.dimensions() != a.dimensions() {
        bail!("{}: {} but {} is {}", args.b.display(), size(&b), args.a.display(), size(&a));
    }
    let mask = match &args.ignore_mask {
        Some(path) => {
            let m = bumpmap::png_io::read_rgba(path)?;
            if m.dimensions() != a.dimensions() {
                bail!("{}: {} but {} is {}", path.display(), size(&m), args.a.display(), size(&a));
            }
            Some(IgnoreMask::from_image(&m))
        }
        None => None,
    };
    let result = diff::diff(&a, &b, &opts, mask.as_ref())?;
    if let (Some(path), Some(image)) = (&args.output, &result.diff_image) {
        bumpmap::png_io::write_rgba(path, image)?;
    }
    let report =
        if args.json { json(args, &opts, &result, a.dimensions()) } else { line(args, &result, a.dimensions()) };
    println!("{report}");
    Ok(result.mismatched > 0)
}

/// The human line, e.g.
/// `a.png vs b.png: 12 of 4096 pixels mismatched (0.29%), 3 anti-aliased excused, max abs 255, mean abs 1.25`.
fn line(args: &DiffArgs, r: &DiffResult, dimensions: (u32, u32)) -> String {
    // Of the pixels compared: those the mask ignores are in neither count.
    let compared = r.compared();
    let percent = if compared == 0 { 0.0 } else { 100.0 * r.mismatched as f64 / compared as f64 };
    let mut s = format!(
        "{} vs {}: {} of {} pixels mismatched ({percent:.2}%), {} anti-aliased excused, max abs {}, mean abs {:.4}",
        args.a.display(),
        args.b.display(),
        r.mismatched,
        compared,
        r.anti_aliased,
        r.max_abs,
        r.mean_abs
    );
    if r.ignored > 0 {
        let _ = write!(s, ", {} ignored", r.ignored);
    }
    if let (Some(n), Some(max)) = (window(args, dimensions), r.window_max) {
        let _ = write!(s, ", at most {max} in a {n}x{n} window");
    }
    s
}

/// The window measured: `--window N` clamped to the image, as pixelmatch does.
fn window(args: &DiffArgs, (width, height): (u32, u32)) -> Option<u32> {
    args.window.map(|n| n.min(width).min(height).max(1))
}

/// One JSON object: the counts, the image size, the files and the options used.
#[derive(serde::Serialize)]
struct JsonReport {
    a: String,
    b: String,
    width: u32,
    height: u32,
    mismatched: u64,
    total: u64,
    compared: u64,
    ignored: u64,
    anti_aliased: u64,
    max_abs: u8,
    mean_abs: f64,
    window: Option<u32>,
    window_max: Option<u64>,
    diff_image: Option<String>,
    options: JsonOptions,
}

/// The options of [`JsonReport`].
#[derive(serde::Serialize)]
struct JsonOptions {
    threshold: f64,
    include_aa: bool,
    checkerboard: bool,
    ignore_mask: Option<String>,
    alpha: f64,
    aa_color: [u8; 3],
    diff_color: [u8; 3],
    diff_color_alt: Option<[u8; 3]>,
    diff_mask: bool,
}

/// The `--json` line.
fn json(args: &DiffArgs, opts: &DiffOptions, r: &DiffResult, (width, height): (u32, u32)) -> String {
    let path = |p: &Path| p.display().to_string();
    let report = JsonReport {
        a: path(&args.a),
        b: path(&args.b),
        width,
        height,
        mismatched: r.mismatched,
        total: r.total,
        compared: r.compared(),
        ignored: r.ignored,
        anti_aliased: r.anti_aliased,
        max_abs: r.max_abs,
        mean_abs: r.mean_abs,
        // The window measured: N clamped to the image, as pixelmatch does.
        window: window(args, (width, height)),
        window_max: r.window_max,
        diff_image: args.output.as_deref().map(path),
        options: JsonOptions {
            threshold: opts.threshold,
            include_aa: opts.include_aa,
            checkerboard: opts.checkerboard,
            ignore_mask: args.ignore_mask.as_deref().map(path),
            alpha: opts.alpha,
            aa_color: opts.aa_color,
            diff_color: opts.diff_color,
            diff_color_alt: opts.diff_color_alt,
            diff_mask: opts.diff_mask,
        },
    };
    serde_json::to_string(&report).expect("plain data serializes")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn colours_are_three_bytes() {
        assert_eq!(parse_rgb("255,0,12"), Ok([255, 0, 12]));
        assert_eq!(parse_rgb(" 1, 2 ,3"), Ok([1, 2, 3]));
        assert!(parse_rgb("256,0,0").unwrap_err().contains("0..=255"));
        assert!(parse_rgb("1,2").unwrap_err().contains("R,G,B"));
        assert!(parse_rgb("red").is_err());
    }

    #[test]
    fn the_json_line_parses_back_with_every_path_as_written() {
        #[derive(clap::Parser)]
        struct Command {
            #[command(flatten)]
            diff: DiffArgs,
        }
        let argv = ["diff", "a \"quoted\".png", "b\\new\nline.png", "-o", "d.png", "--window", "3"];
        let args = <Command as clap::Parser>::parse_from(argv).diff;
        let opts = args.options();
        let result = DiffResult {
            mismatched: 2,
            total: 12,
            ignored: 1,
            anti_aliased: 3,
            max_abs: 200,
            mean_abs: 1.25,
            window_max: Some(2),
            diff_image: None,
            classes: None,
        };
        let line = json(&args, &opts, &result, (4, 3));
        assert_eq!(line.lines().count(), 1, "{line}");
        let v: serde_json::Value = serde_json::from_str(&line).unwrap();
        assert_eq!(v["a"], "a \"quoted\".png");
        assert_eq!(v["b"], "b\\new\nline.png");
        assert_eq!(v["diff_image"], "d.png");
        assert_eq!((v["width"].as_u64(), v["height"].as_u64()), (Some(4), Some(3)));
        assert_eq!(
            (v["mismatched"].as_u64(), v["compared"].as_u64(), v["window"].as_u64()),
            (Some(2), Some(11), Some(3))
        );
        assert_eq!((v["mean_abs"].as_f64(), v["window_max"].as_u64()), (Some(1.25), Some(2)));
        assert_eq!(v["options"]["ignore_mask"], serde_json::Value::Null);
        assert_eq!(v["options"]["aa_color"], serde_json::json!([255, 255, 0]));
    }
}
