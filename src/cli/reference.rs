//! `bumpmap reference`: the exact CPU rendering of a scene, as an RGBA PNG whose
//! alpha is the coverage. No Vulkan device is opened.
//!
//! The rows are rendered band by band ([`reference::render_bands`]) and streamed into
//! the PNG encoder, so memory stays bounded at any size; each row checks for an
//! interrupt, and a terminal shows a bar of the rows done (`jobs::progress`).

use super::{interrupt, ranges, Outcome, SceneInput};
use anyhow::{bail, Result};
use bumpmap::asset::cache::AssetCache;
use bumpmap::asset::Limits;
use bumpmap::png_io::{self, ColorType, PngOptions, Record};
use bumpmap::reference::{self, ReferenceError, ReferenceOptions, RowHooks, MAX_SAMPLES};
use std::path::PathBuf;

#[derive(clap::Args)]
pub struct ReferenceArgs {
    #[command(flatten)]
    input: SceneInput,
    /// The PNG to write (RGBA: RGB the exact colour, 8-bit; alpha the coverage).
    #[arg(short, long)]
    output: PathBuf,
    /// N×N stratified sub-pixel positions per pixel, box-filtered (1 = the pixel centre, as the rasterizer samples).
    #[arg(long, value_name = "N", default_value_t = 1, value_parser = ranges::whole(1, MAX_SAMPLES))]
    samples: u32,
    /// No progress bar (there is none either when stderr is not a terminal).
    #[arg(long, short)]
    quiet: bool,
}

pub fn run(args: ReferenceArgs) -> Result<Outcome> {
    bumpmap::png_io::check_png_name(&args.output, "-o", "the reference").map_err(anyhow::Error::msg)?;
    let (scene, _) = args.input.load()?;
    super::check_memory(&bumpmap::memory::reference(&scene))?;
    let options = ReferenceOptions { samples: args.samples };
    // The files the scene names are read before the PNG is opened: a bad one leaves nothing.
    let assets = AssetCache::new(Limits::default()).assets(&scene)?;
    let bar = if args.quiet {
        indicatif::ProgressBar::hidden()
    } else {
        bumpmap::jobs::progress::bar(scene.height as u64, "rows")
    };
    let hooks = RowHooks { stop: &interrupt::stopping, row_done: &|| bar.inc(1) };
    let mut failure = None;
    let mut covered = 0usize;
    // The rows, band by band, into `out`.
    let mut rows = |out: &mut dyn std::io::Write| {
        let result = reference::render_bands(&scene, &assets, &options, &hooks, &mut |band| {
            covered += band.coverage.iter().filter(|&&c| c > 0.0).count();
            out.write_all(&band.rgba()).map_err(|e| {
                ReferenceError::Output(bumpmap::output::OutputError {
                    path: args.output.clone(),
                    message: e.to_string(),
                })
            })
        });
        result.map_err(|e| {
            let message = e.to_string();
            failure = Some(e);
            message
        })
    };
    let size = [scene.width, scene.height];
    let (png, record) = (PngOptions::default(), Record::default());
    let written = if scene.width as usize * scene.height as usize <= reference::BAND_PIXELS {
        // One band: encoded whole, the same bytes as the reference `serve` sends;
        // larger, streamed: the same pixels.
        let mut bytes = Vec::new();
        match rows(&mut bytes) {
            Ok(()) => {
                let pixels = png_io::Pixels { width: size[0], height: size[1], color: ColorType::Rgba, bytes: &bytes };
                png_io::write_png(&args.output, &pixels, &png, &record)
            }
            Err(_) => Ok(()),
        }
    } else {
        png_io::write_png_rows(&args.output, size, ColorType::Rgba, &png, &record, rows)
    };
    bar.finish_and_clear();
    match failure {
        Some(ReferenceError::Stopped { rows, height }) => {
            interrupt::check(|| {
                format!("after {rows} of {height} rows; nothing was written to {}", args.output.display())
            })?;
            bail!("stopped after {rows} of {height} rows");
        }
        Some(ReferenceError::Output(e)) => return Err(e.into()),
        Some(e) => return Err(e.into()),
        None => written?,
    }
    if covered == 0 {
        log::warn!(
            "the surface covers no pixel of the image: the reference is background only (check camera and model)"
        );
    }
    super::print(&format!("{}\n", args.output.display()));
    Ok(Outcome::Success)
}
