//! `bumpmap diff A.png B.png`: the count of mismatched pixels, as pixelmatch 8.0.0
//! gives it, for CI jobs that compare renders with golden images.
//!
//! Exit codes: 0 when nothing mismatched, 1 when something did, 2 on an error (the
//! caller prints `bumpmap: error: {e:#}`); clap's own usage errors exit 2 as well.

use anyhow::{bail, Result};
use bumpmap::diff::{self, DiffError, DiffOptions, DiffResult, IgnoreMask};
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
    #[arg(long, value_name = "T", default_value_t = 0.1, allow_negative_numbers = true)]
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
    #[arg(long, value_name = "N", allow_negative_numbers = true)]
    pub window: Option<u32>,
    /// Diff image: opacity of A in the grey background, in [0, 1].
    #[arg(long, value_name = "A", default_value_t = 0.1, allow_negative_numbers = true)]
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
    if let Err(DiffError::InvalidOption { option, value, rule }) = opts.validate() {
        bail!("--{} {value}: {rule}", option.replace('_', "-"));
    }
    let a = diff::read_png(&args.a)?;
    let b = diff::read_png(&args.b)?;
    let size = |img: &image::RgbaImage| format!("{}x{}", img.width(), img.height());
    if b.dimensions() != a.dimensions() {
        bail!("{}: {} but {} is {}", args.b.display(), size(&b), args.a.display(), size(&a));
    }
    let mask = match &args.ignore_mask {
        Some(path) => {
            let m = diff::read_png(path)?;
            if m.dimensions() != a.dimensions() {
                bail!("{}: {} but {} is {}", path.display(), size(&m), args.a.display(), size(&a));
            }
            Some(IgnoreMask::from_image(&m))
        }
        None => None,
    };
    let result = diff::diff(&a, &b, &opts, mask.as_ref())?;
    if let (Some(path), Some(image)) = (&args.output, &result.diff_image) {
        bumpmap::output::write_png(path, image)?;
    }
    let report = if args.json { json(args, &opts, &result, a.dimensions()) } else { line(args, &result) };
    println!("{report}");
    Ok(result.mismatched > 0)
}

/// The human line, e.g.
/// `a.png vs b.png: 12 of 4096 pixels mismatched (0.29%), 3 anti-aliased excused, max abs 255, mean abs 1.25`.
fn line(args: &DiffArgs, r: &DiffResult) -> String {
    let percent = if r.total == 0 { 0.0 } else { 100.0 * r.mismatched as f64 / r.total as f64 };
    let mut s = format!(
        "{} vs {}: {} of {} pixels mismatched ({percent:.2}%), {} anti-aliased excused, max abs {}, mean abs {:.4}",
        args.a.display(),
        args.b.display(),
        r.mismatched,
        r.total,
        r.anti_aliased,
        r.max_abs,
        r.mean_abs
    );
    if r.ignored > 0 {
        let _ = write!(s, ", {} ignored", r.ignored);
    }
    if let (Some(n), Some(max)) = (args.window, r.window_max) {
        let _ = write!(s, ", at most {max} in a {n}x{n} window");
    }
    s
}

/// One JSON object: the counts, the image size, the files and the options used.
fn json(args: &DiffArgs, opts: &DiffOptions, r: &DiffResult, (width, height): (u32, u32)) -> String {
    let path = |p: Option<&Path>| p.map_or("null".to_string(), |p| json_string(&p.display().to_string()));
    let rgb = |c: [u8; 3]| format!("[{},{},{}]", c[0], c[1], c[2]);
    let opt = |v: Option<String>| v.unwrap_or_else(|| "null".into());
    format!(
        concat!(
            "{{\"a\":{},\"b\":{},\"width\":{},\"height\":{},",
            "\"mismatched\":{},\"total\":{},\"compared\":{},\"ignored\":{},\"anti_aliased\":{},",
            "\"max_abs\":{},\"mean_abs\":{},\"window\":{},\"window_max\":{},\"diff_image\":{},",
            "\"options\":{{\"threshold\":{},\"include_aa\":{},\"checkerboard\":{},\"ignore_mask\":{},",
            "\"alpha\":{},\"aa_color\":{},\"diff_color\":{},\"diff_color_alt\":{},\"diff_mask\":{}}}}}"
        ),
        path(Some(&args.a)),
        path(Some(&args.b)),
        width,
        height,
        r.mismatched,
        r.total,
        r.compared(),
        r.ignored,
        r.anti_aliased,
        r.max_abs,
        r.mean_abs,
        opt(opts.window.map(|n| n.to_string())),
        opt(r.window_max.map(|n| n.to_string())),
        path(args.output.as_deref()),
        opts.threshold,
        opts.include_aa,
        opts.checkerboard,
        path(args.ignore_mask.as_deref()),
        opts.alpha,
        rgb(opts.aa_color),
        rgb(opts.diff_color),
        opt(opts.diff_color_alt.map(rgb)),
        opts.diff_mask,
    )
}

/// `s` as a JSON string literal.
fn json_string(s: &str) -> String {
    let mut out = String::with_capacity(s.len() + 2);
    out.push('"');
    for c in s.chars() {
        match c {
            '"' => out.push_str("\\\""),
            '\\' => out.push_str("\\\\"),
            '\n' => out.push_str("\\n"),
            '\t' => out.push_str("\\t"),
            c if (c as u32) < 0x20 => {
                let _ = write!(out, "\\u{:04x}", c as u32);
            }
            c => out.push(c),
        }
    }
    out.push('"');
    out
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
    fn json_strings_are_escaped() {
        assert_eq!(json_string("a\"b\\c\nd\u{1}"), "\"a\\\"b\\\\c\\nd\\u0001\"");
    }
}
