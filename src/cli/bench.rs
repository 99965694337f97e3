//! `bumpmap bench`: per-frame times of each convention against the flat floor, and
//! the throughput with 1 and N frames in flight (see `bumpmap::bench`).

use super::{Outcome, SceneInput};
use anyhow::{bail, Result};
use bumpmap::png_io::PngOptions;
use bumpmap::render::{RendererOptions, DEFAULT_FRAMES_IN_FLIGHT};

#[derive(clap::Args)]
pub struct BenchArgs {
    #[command(flatten)]
    input: SceneInput,
    /// Image width and height in pixels for the per-frame times.
    #[arg(long, default_value_t = 1024)]
    size: u32,
    /// Timed frames per shader (at least 1).
    #[arg(long, default_value_t = 30)]
    frames: usize,
    /// Frames in flight for the throughput figure (it is also measured with 1).
    #[arg(long, value_name = "N", default_value_t = DEFAULT_FRAMES_IN_FLIGHT, value_parser = super::frames_in_flight)]
    in_flight: usize,
    /// Print the report as one JSON object.
    #[arg(long)]
    json: bool,
    /// Instead, time an animation job of --frames frames of --size (render, PNG encode, write) against the
    /// CPU-bound limit of this machine.
    #[arg(long)]
    job: bool,
    /// PNG encoding threads for --job (default: one per core).
    #[arg(long, value_name = "N", requires = "job")]
    encode_threads: Option<usize>,
    /// PNG compression for --job.
    #[arg(long, value_name = "0-9", default_value_t = 1, requires = "job",
          value_parser = clap::value_parser!(u8).range(0..=bumpmap::png_io::MAX_PNG_LEVEL as i64))]
    png_level: u8,
}

pub fn run(args: BenchArgs, options: RendererOptions) -> Result<Outcome> {
    if args.size == 0 || args.size > 16384 {
        bail!("--size {}: must be in 1..=16384", args.size);
    }
    if args.frames == 0 {
        bail!("--frames 0: must be at least 1");
    }
    let (mut scene, _) = args.input.load()?;
    (scene.width, scene.height) = (args.size, args.size);
    scene.origins.insert("width".into(), "--size".into());
    scene.origins.insert("height".into(), "--size".into());
    let options = RendererOptions { frames_in_flight: args.in_flight, ..options };
    if args.job {
        let threads =
            args.encode_threads.unwrap_or_else(|| std::thread::available_parallelism().map_or(2, |n| n.get()));
        let png = PngOptions { level: args.png_level, fsync: false };
        let frames = u32::try_from(args.frames).unwrap_or(u32::MAX);
        let report = bumpmap::bench::job(&options, &scene, frames, threads.max(1), png)?;
        if args.json {
            println!("{}", serde_json::to_string_pretty(&report)?);
        } else {
            print!("{report}");
        }
        return Ok(Outcome::Success);
    }
    let report = bumpmap::bench::run(&options, &scene, args.frames)?;
    if args.json {
        println!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        print!("{report}");
    }
    Ok(Outcome::Success)
}
