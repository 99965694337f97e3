//! `bumpmap bench`: per-frame times of each convention against the flat floor, and
//! the throughput with 1 and N frames in flight (see `bumpmap::bench`).

use super::{interrupt, ranges, Outcome, SceneInput};
use anyhow::Result;
use bumpmap::jobs::spec::MAX_JOB_IMAGES;
use bumpmap::png_io::PngOptions;
use bumpmap::render::{RendererOptions, DEFAULT_FRAMES_IN_FLIGHT};
use bumpmap::scene::schema::top;

#[derive(clap::Args)]
pub struct BenchArgs {
    #[command(flatten)]
    input: SceneInput,
    /// Image width and height in pixels for the per-frame times (1 to 16384).
    #[arg(long, value_name = "PIXELS", default_value_t = 1024, value_parser = ranges::whole(1, top::WIDTH.max))]
    size: u32,
    /// Timed frames per shader, or with --job the job's frames (1 to 1000000).
    #[arg(long, value_name = "N", default_value_t = 30, value_parser = ranges::whole(1, MAX_JOB_IMAGES as u32))]
    frames: u32,
    /// Frames in flight for the throughput figure (it is also measured with 1).
    #[arg(long, value_name = "N", default_value_t = DEFAULT_FRAMES_IN_FLIGHT, value_parser = ranges::in_flight())]
    in_flight: usize,
    /// Print the report as one JSON object.
    #[arg(long)]
    json: bool,
    /// Instead, time an animation job of --frames frames of --size (render, PNG encode, write) against the
    /// CPU-bound limit of this machine.
    #[arg(long)]
    job: bool,
    /// PNG encoding threads for --job, 1 to 256 (default: one per core).
    #[arg(long, value_name = "N", requires = "job", value_parser = ranges::encode_threads())]
    encode_threads: Option<u16>,
    /// PNG compression for --job.
    #[arg(long, value_name = "0-9", default_value_t = 1, requires = "job", value_parser = ranges::png_level())]
    png_level: u8,
    #[command(flatten)]
    pub(super) device: super::DeviceArgs,
}

pub fn run(args: BenchArgs, options: RendererOptions) -> Result<Outcome> {
    let (mut scene, _) = args.input.load()?;
    (scene.width, scene.height) = (args.size, args.size);
    scene.origins.insert("width".into(), "--size".into());
    scene.origins.insert("height".into(), "--size".into());
    let options = RendererOptions { frames_in_flight: args.in_flight, ..options };
    super::check_memory(&bumpmap::memory::render(&scene, args.in_flight))?;
    if args.job {
        let threads = ranges::encode_threads_or_cores(args.encode_threads);
        let png = PngOptions { level: args.png_level, fsync: false };
        let stopped = || "the benchmark was stopped before it measured anything".to_string();
        let Some(report) = bumpmap::bench::job(&options, &scene, args.frames, threads, png, &interrupt::stopping)?
        else {
            interrupt::check(stopped)?;
            anyhow::bail!("{}", stopped());
        };
        if args.json {
            println!("{}", serde_json::to_string_pretty(&report)?);
        } else {
            print!("{report}");
        }
        return Ok(Outcome::Success);
    }
    let Some(report) = bumpmap::bench::run(&options, &scene, args.frames as usize, &interrupt::stopping)? else {
        interrupt::check(|| "the benchmark was stopped before it printed anything".into())?;
        anyhow::bail!("the benchmark was stopped");
    };
    if args.json {
        println!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        print!("{report}");
    }
    Ok(Outcome::Success)
}
