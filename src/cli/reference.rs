//! `bumpmap reference`: the exact CPU rendering of a scene, as an RGBA PNG whose
//! alpha is the coverage. No Vulkan device is opened.

use super::{ranges, Outcome, SceneInput};
use anyhow::Result;
use bumpmap::reference::{self, ReferenceOptions, MAX_SAMPLES};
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
}

pub fn run(args: ReferenceArgs) -> Result<Outcome> {
    bumpmap::png_io::check_png_name(&args.output, "-o", "the reference").map_err(anyhow::Error::msg)?;
    let (scene, _) = args.input.load()?;
    let reference = reference::render(&scene, &ReferenceOptions { samples: args.samples })?;
    if reference.covered_count == 0 {
        log::warn!(
            "the surface covers no pixel of the image: the reference is background only (check camera and model)"
        );
    }
    bumpmap::png_io::write_rgba(&args.output, &reference.image)?;
    super::print(&format!("{}\n", args.output.display()));
    Ok(Outcome::Success)
}
