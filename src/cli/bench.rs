//! `bumpmap bench`: per-frame times of each convention against the flat floor, and
//! the throughput with 1 and N frames in flight (see `bumpmap::bench`).

use super::{load_scene, Outcome};
use anyhow::{bail, Result};
use bumpmap::render::{RendererOptions, DEFAULT_FRAMES_IN_FLIGHT};
use std::path::PathBuf;

#[derive(clap::Args)]
pub struct BenchArgs {
    /// Scene to time instead of the built-in default.
    scene: Option<PathBuf>,
    /// Image width and height in pixels for the per-frame times.
    #[arg(long, default_value_t = 1024)]
    size: u32,
    /// Timed frames per shader (at least 1).
    #[arg(long, default_value_t = 30)]
    frames: usize,
    /// Override a scene key by its dotted path (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE", allow_hyphen_values = true)]
    overrides: Vec<String>,
    /// Frames in flight for the throughput figure (it is also measured with 1).
    #[arg(long, value_name = "N", default_value_t = DEFAULT_FRAMES_IN_FLIGHT, value_parser = super::frames_in_flight)]
    in_flight: usize,
    /// Print the report as one JSON object.
    #[arg(long)]
    json: bool,
}

pub fn run(args: BenchArgs, options: RendererOptions) -> Result<Outcome> {
    if args.size == 0 || args.size > 16384 {
        bail!("--size {}: must be in 1..=16384", args.size);
    }
    if args.frames == 0 {
        bail!("--frames 0: must be at least 1");
    }
    let (mut scene, _) = load_scene(args.scene.as_deref(), &args.overrides)?;
    (scene.width, scene.height) = (args.size, args.size);
    scene.origins.insert("width".into(), "--size".into());
    scene.origins.insert("height".into(), "--size".into());
    let report =
        bumpmap::bench::run(&RendererOptions { frames_in_flight: args.in_flight, ..options }, &scene, args.frames)?;
    if args.json {
        println!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        print!("{report}");
    }
    Ok(Outcome::Success)
}
