//! `bumpmap render`: one image, both conventions, or (with `--frames` or `--vary`)
//! a render job, all through the job pipeline (`bumpmap::jobs`).

use super::job::{self, RunArgs};
use super::{ranges, Outcome, SceneInput};
use anyhow::{bail, Result};
use bumpmap::jobs::spec::{MAX_FPS, MAX_JOB_IMAGES, MAX_START_FRAME};
use bumpmap::jobs::{Animation, Destination, JobSpec};
use bumpmap::render::RendererOptions;
use bumpmap::scene::grid::{Axis, Grid};
use bumpmap::scene::schema::NumRange;
use bumpmap::scene::{Convention, Scene, MAX_TIME};
use clap::ValueEnum;

#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
enum ConventionArg {
    SurfaceLocal,
    Eye,
    /// Both conventions, one image each (-o is then a folder).
    Both,
}

#[derive(clap::Args)]
pub struct RenderArgs {
    #[command(flatten)]
    input: SceneInput,
    /// A file ending in .png (one image), a folder (existing, or a name ending in /) that receives
    /// <scene>-<convention>[-<frame>].png, or an output pattern such as 'out/{convention}/{frame:04}.png'.
    #[arg(short, long)]
    output: String,
    /// Override the scene's convention.
    #[arg(long, value_enum)]
    convention: Option<ConventionArg>,
    /// Animation time of the ripple patterns, like --set bump.time=T (giving both is an error).
    #[arg(long, allow_negative_numbers = true, value_parser = ranges::number(NumRange::Magnitude(MAX_TIME)))]
    time: Option<f64>,
    /// Render a grid: every combination of the values of each varied key, e.g.
    /// --vary mesh.subdivisions=2,8,32 (repeatable).
    #[arg(long = "vary", value_name = "KEY=V1,V2,...", allow_hyphen_values = true)]
    vary: Vec<String>,
    /// Render an animation of N frames; frame n is at the scene's time (or --time) + n / fps.
    #[arg(long, value_name = "N", value_parser = ranges::whole(1, MAX_JOB_IMAGES as u32))]
    frames: Option<u32>,
    /// Frames per second of the animation.
    #[arg(long, default_value_t = 24.0, requires = "frames", allow_negative_numbers = true,
          value_parser = ranges::number(NumRange::PositiveUpTo(MAX_FPS)))]
    fps: f64,
    /// The first frame's number (frames start..start+N).
    #[arg(long, value_name = "N", requires = "frames", value_parser = ranges::whole(0, MAX_START_FRAME))]
    start: Option<u32>,
    #[command(flatten)]
    run: RunArgs,
    #[command(flatten)]
    pub(super) device: super::DeviceArgs,
}

pub fn run(args: RenderArgs, options: RendererOptions) -> Result<Outcome> {
    if args.time.is_some()
        && args.input.overrides.iter().any(|o| o.split('=').next().map(str::trim) == Some("bump.time"))
    {
        bail!("--time and --set bump.time both set the animation time; give one of them");
    }
    let axes = args.vary.iter().map(|v| Axis::parse(v, &format!("--vary {v}"))).collect::<Result<Vec<_>, _>>()?;
    let varies = |key: &str| axes.iter().any(|a| a.key == key);
    if args.time.is_some() && varies("bump.time") {
        bail!("--time and --vary bump.time both set the animation time; give one of them");
    }
    if args.convention.is_some() && varies("convention") {
        bail!("--convention and --vary convention both choose the convention; give one of them");
    }
    let destination = Destination::parse(&args.output, "".as_ref(), "-o").map_err(anyhow::Error::msg)?;
    let (mut scene, stem) = args.input.load()?;
    if let Some(t) = args.time {
        set_time(&mut scene, t)?;
    }
    let conventions = match args.convention {
        None => None,
        Some(ConventionArg::SurfaceLocal) => Some(vec![Convention::SurfaceLocal]),
        Some(ConventionArg::Eye) => Some(vec![Convention::Eye]),
        Some(ConventionArg::Both) => Some(Convention::ALL.to_vec()),
    };
    let spec = JobSpec {
        scene,
        stem,
        set: args.input.overrides.clone(),
        grid: Grid::new(axes)?,
        conventions,
        animation: args.frames.map(|frames| Animation { frames, fps: args.fps, start: args.start.unwrap_or(0) }),
        destination,
        shards: None,
        origin: "the command line".into(),
    };
    let resumable = args.frames.is_some() || !args.vary.is_empty();
    job::execute(&spec, &args.run, resumable, options)
}

/// Sets the animation time from `--time`, which only ripples have.
fn set_time(scene: &mut Scene, t: f64) -> Result<()> {
    if scene.bump.time().is_none() {
        bail!("--time {t}: bump.pattern = \"{}\" does not move with time (only the ripples do)", scene.bump.name());
    }
    scene.bump = scene.bump.at_time(t);
    scene.origins.insert("bump.time".into(), format!("--time {t}"));
    Ok(())
}
