//! `bumpmap job JOB.toml`, and the run options that `render` shares with it: wires
//! a job spec to `bumpmap::jobs` (plan, shard, pipeline, progress, animated PNG).

use super::{interrupt, ranges, Outcome};
use anyhow::{bail, Result};
use bumpmap::jobs::{self, apng, Destination, JobSpec, Plan, Progress, RunOptions, Shard};
use bumpmap::png_io::PngOptions;
use bumpmap::render::{RendererOptions, DEFAULT_FRAMES_IN_FLIGHT};
use std::path::PathBuf;

#[derive(clap::Args)]
pub struct JobArgs {
    /// The job file (TOML; see docs/jobs.md).
    job: PathBuf,
    /// Where the images go, replacing the job file's output: a folder, a pattern
    /// (e.g. 'out/{convention}-{frame:04}.png') or one .png file.
    #[arg(short, long)]
    output: Option<String>,
    #[command(flatten)]
    run: RunArgs,
    #[command(flatten)]
    pub(super) device: super::DeviceArgs,
}

/// How a job runs; `job` and `render` take the same.
#[derive(clap::Args)]
pub struct RunArgs {
    /// Frames in flight on the device (1 to 8).
    #[arg(long, value_name = "N", default_value_t = DEFAULT_FRAMES_IN_FLIGHT, value_parser = ranges::in_flight())]
    in_flight: usize,
    /// PNG encoding threads, 1 to 256 (default: one per core).
    #[arg(long, value_name = "N", value_parser = ranges::encode_threads())]
    encode_threads: Option<u16>,
    /// PNG compression: 0 none, 1 fastest (default), 2-9 zlib levels, 9 smallest.
    #[arg(long, value_name = "0-9", default_value_t = 1, value_parser = ranges::png_level())]
    png_level: u8,
    /// fsync each frame before renaming it into place (durable across a power loss; slower).
    #[arg(long)]
    fsync: bool,
    /// Also write the sequence as one animated PNG, once every frame is done.
    #[arg(long, value_name = "OUT.png")]
    apng: Option<PathBuf>,
    /// No progress and no final line.
    #[arg(long, short)]
    quiet: bool,
    /// Render only shard I of N (0 <= I < N): the frames whose index is I modulo N.
    /// Default: from SLURM_ARRAY_TASK_ID or JOB_COMPLETION_INDEX, else the whole job.
    #[arg(long, value_name = "I/N", value_parser = Shard::parse)]
    shard: Option<Shard>,
    /// When the output folder holds another job's frames, re-render what changed
    /// (and remove that job's files this one does not have) instead of refusing.
    #[arg(long)]
    force: bool,
}

pub fn run(args: JobArgs, options: RendererOptions) -> Result<Outcome> {
    let output = args.output.as_deref().map(|o| Destination::parse(o, "".as_ref(), "-o")).transpose();
    let spec =
        JobSpec::load(&args.job, output.map_err(anyhow::Error::msg)?).map_err(
            |e| match super::advice::other_command(&args.job, true) {
                Some(hint) => anyhow::anyhow!("{e}; {hint}"),
                None => e.into(),
            },
        )?;
    for warning in spec.scene.warnings() {
        log::warn!("{warning}");
    }
    execute(&spec, &args.run, true, options)
}

/// Runs `spec`: resumable (a job) or a one-off render that writes over what is
/// there and prints each path.
pub fn execute(spec: &JobSpec, args: &RunArgs, resumable: bool, options: RendererOptions) -> Result<Outcome> {
    let plan = Plan::new(spec)?;
    let heaviest = plan
        .point_scenes()
        .map(|scene| bumpmap::memory::render(scene, args.in_flight))
        .max_by_key(bumpmap::memory::Estimate::bytes);
    if let Some(estimate) = heaviest {
        super::check_memory(&estimate)?;
    }
    for warning in &plan.warnings {
        log::warn!("{warning}");
    }
    let resume = resumable && !plan.is_single_file();
    if !resume {
        let job_only = [("--shard", args.shard.is_some()), ("--force", args.force), ("--apng", args.apng.is_some())];
        if let Some((flag, _)) = job_only.iter().find(|(_, given)| *given) {
            bail!("{flag} applies to a render job: --frames or --vary into a folder or a pattern");
        }
    }
    let shard = match args.shard {
        Some(shard) => shard,
        None if resume => {
            match Shard::from_env(&|name| std::env::var(name).ok(), plan.shards).map_err(anyhow::Error::msg)? {
                Some((shard, source)) => {
                    log::info!("shard {shard} from {source}");
                    shard
                }
                None => Shard::WHOLE,
            }
        }
        None => Shard::WHOLE,
    };
    if let Some(out) = &args.apng {
        apng::check(&plan, shard, out)?;
    }
    let threads = ranges::encode_threads_or_cores(args.encode_threads);
    let run = RunOptions {
        renderer: RendererOptions { frames_in_flight: args.in_flight, ..options },
        encode_threads: threads,
        png: PngOptions { level: args.png_level, fsync: args.fsync },
        shard,
        resume,
        force: args.force,
    };
    let mut progress = if resume { Progress::to_stderr(args.quiet) } else { Progress::quiet() };
    if resume {
        interrupt::set_hint("rerun the command to resume: the frames done are skipped");
    } else {
        // A one-off render: what a hard stop in the middle of its image says.
        interrupt::set_hint(match plan.len() {
            1 => format!("{} was not written", plan.path(&plan.image(0)).display()),
            n => format!("of the {n} images, those written are complete; the others were not written"),
        });
    }
    let report = jobs::run(&plan, &run, &mut progress, &interrupt::stopping)?;
    if report.stopped && !resume {
        // A one-off render keeps no manifest: there is nothing to resume.
        interrupt::check(|| match plan.len() {
            1 if report.written == 1 => format!("{} was written, complete", plan.path(&plan.image(0)).display()),
            1 => format!("{} was not written", plan.path(&plan.image(0)).display()),
            n => format!("{} of the {n} images were written, each complete; the others were not", report.written),
        })?;
    }
    if report.stopped {
        interrupt::check(|| {
            format!(
                "{} of the {} frames of this run are done, each complete; rerun the command to resume: the frames \
                 done are skipped",
                report.present + report.written,
                report.shard_images
            )
        })?;
    }
    if !resume {
        for i in 0..plan.len() {
            println!("{}", plan.path(&plan.image(i)).display());
        }
        return Ok(Outcome::Success);
    }
    if let Some(out) = &args.apng {
        apng::write(&plan, out, &run.png)?;
    }
    if !args.quiet {
        println!("{}", report.summary());
        if report.shard_images == 0 {
            println!("shard {shard} has no frames: the job has {} images", report.images);
        }
    }
    Ok(Outcome::Success)
}
