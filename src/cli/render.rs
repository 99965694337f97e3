//! `bumpmap render`: one image, both conventions, or an animation, as PNG.

use super::{interrupt, load_scene, Outcome};
use anyhow::{bail, Context as _, Result};
use bumpmap::output::{self, OutputTarget, PngOptions};
use bumpmap::render::{covered_pixels, Renderer, RendererOptions, Variant, DEFAULT_FRAMES_IN_FLIGHT};
use bumpmap::scene::{Convention, Scene};
use clap::ValueEnum;
use std::path::PathBuf;

/// The most frames one `render --frames` may have.
pub const MAX_FRAMES: u64 = 10_000_000;

#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
enum ConventionArg {
    SurfaceLocal,
    Eye,
    /// Both conventions, one image each (-o is then a folder).
    Both,
}

#[derive(clap::Args)]
pub struct RenderArgs {
    /// Scene file (TOML); the built-in default scene when omitted.
    scene: Option<PathBuf>,
    /// A file ending in .png (one image), or a folder (existing, or a name ending in /) that receives
    /// <scene>-<convention>[-<frame>].png.
    #[arg(short, long)]
    output: PathBuf,
    /// Override the scene's convention.
    #[arg(long, value_enum)]
    convention: Option<ConventionArg>,
    /// Animation time of the ripple patterns, like --set bump.time=T (giving both is an error).
    #[arg(long, allow_negative_numbers = true)]
    time: Option<f64>,
    /// Override a scene key by its dotted path, e.g. --set bump.amplitude=0.03 (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE", allow_hyphen_values = true)]
    overrides: Vec<String>,
    /// Render an animation of N frames; frame n is at the scene's time (or --time) + n / fps.
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u64).range(1..=MAX_FRAMES))]
    frames: Option<u64>,
    /// Frames per second of the animation.
    #[arg(long, default_value_t = 24.0, requires = "frames", allow_negative_numbers = true)]
    fps: f64,
    /// Frames in flight on the device (1 to 8).
    #[arg(long, value_name = "N", default_value_t = DEFAULT_FRAMES_IN_FLIGHT, value_parser = super::frames_in_flight)]
    in_flight: usize,
}

pub fn run(args: RenderArgs, options: RendererOptions) -> Result<Outcome> {
    if args.time.is_some() && args.overrides.iter().any(|o| o.split('=').next().map(str::trim) == Some("bump.time")) {
        bail!("--time and --set bump.time both set the animation time; give one of them");
    }
    if !(args.fps.is_finite() && args.fps > 0.0) {
        bail!("--fps {}: must be a positive number", args.fps);
    }
    let target = OutputTarget::parse(&args.output).map_err(anyhow::Error::msg)?;
    let (mut scene, stem) = load_scene(args.scene.as_deref(), &args.overrides)?;
    if let Some(t) = args.time {
        set_time(&mut scene, t)?;
    }
    let conventions = match args.convention {
        None => vec![scene.convention],
        Some(ConventionArg::SurfaceLocal) => vec![Convention::SurfaceLocal],
        Some(ConventionArg::Eye) => vec![Convention::Eye],
        Some(ConventionArg::Both) => Convention::ALL.to_vec(),
    };
    let frames = args.frames.unwrap_or(1);
    let images = frames * conventions.len() as u64;
    if matches!(target, OutputTarget::File(_)) && images > 1 {
        bail!(
            "-o {}: {images} images are written (both conventions or --frames above 1); give a folder, e.g. -o out/",
            args.output.display()
        );
    }
    let start = match scene.bump.time() {
        Some(t) => t,
        None if frames > 1 => {
            log::warn!("bump.pattern = \"{}\" does not move with time: every frame is the same", scene.bump.name());
            0.0
        }
        None => 0.0,
    };
    let mut renderer = Renderer::new(&RendererOptions { frames_in_flight: args.in_flight, ..options })?;
    let digits = args.frames.map(output::frame_digits);
    let bar = progress_bar(images);
    let jobs = (0..frames).flat_map(|n| {
        let mut frame = scene.clone();
        if args.frames.is_some() {
            frame.bump = scene.bump.at_time(start + n as f64 / args.fps);
        }
        let frame = std::rc::Rc::new(frame);
        conventions.iter().map(move |&c| (std::rc::Rc::clone(&frame), Variant::Convention(c)))
    });
    let mut written = 0u64;
    let mut rgb = Vec::new();
    let png = PngOptions::default();
    let mut rows = Vec::new();
    renderer.stream(jobs, |index, pixels| -> Result<()> {
        let (n, c) = (index / conventions.len() as u64, conventions[(index % conventions.len() as u64) as usize]);
        if index == 0 && covered_pixels(&pixels) == 0 {
            log::warn!(
                "the surface covers no pixel of the image: it renders as background only (check camera and model)"
            );
        }
        let path = target.image_path(&stem, c.name(), digits.map(|d| (n, d)));
        pixels.copy_into(&mut rows);
        output::rgb_from_rgba(&rows, &mut rgb);
        output::write_png_bytes(&path, pixels.width, pixels.height, image::ExtendedColorType::Rgb8, &rgb, &png)
            .with_context(|| format!("frame {n} ({c})"))?;
        written += 1;
        bar.inc(1);
        if args.frames.is_none() {
            bar.suspend(|| println!("{}", path.display()));
        }
        interrupt::check(|| {
            format!("{written} of {images} images written, each complete; rerun the command to render them all")
        })
    })?;
    bar.finish_and_clear();
    if let (Some(frames), OutputTarget::Folder(dir)) = (args.frames, &target) {
        println!("{frames} frames x {} convention(s) in {}", conventions.len(), dir.display());
    }
    Ok(Outcome::Success)
}

/// Sets the animation time from `--time`, which only ripples have.
fn set_time(scene: &mut Scene, t: f64) -> Result<()> {
    if scene.bump.time().is_none() {
        bail!("--time {t}: bump.pattern = \"{}\" does not move with time (only the ripples do)", scene.bump.name());
    }
    if !(t.is_finite() && t.abs() <= bumpmap::scene::MAX_TIME) {
        bail!("--time {t}: must be a number in [-{0}, {0}]", bumpmap::scene::MAX_TIME);
    }
    scene.bump = scene.bump.at_time(t);
    scene.origins.insert("bump.time".into(), format!("--time {t}"));
    Ok(())
}

fn progress_bar(len: u64) -> indicatif::ProgressBar {
    let bar = indicatif::ProgressBar::new(len);
    bar.set_style(
        indicatif::ProgressStyle::with_template("{bar:40} {pos}/{len} images, {per_sec}, eta {eta}")
            .expect("valid progress template"),
    );
    bar
}
