//! The `bumpmap` command line: parses arguments and wires the library together.

use anyhow::{bail, Context as _, Result};
use bumpmap::render::{DeviceChoice, Renderer, RendererOptions, Shader};
use bumpmap::scene::{Convention, Scene};
use bumpmap::{bench, gpu, output};
use clap::{Parser, Subcommand, ValueEnum};
use std::path::{Path, PathBuf};

mod cli {
    pub mod diff;
}

#[derive(Parser)]
#[command(
    name = "bumpmap",
    version,
    about = "Render procedurally bump-mapped surfaces offscreen with Vulkan, in both TBN conventions"
)]
struct Cli {
    /// Vulkan device: an index or part of a name (see `bumpmap info`); default prefers the CPU (lavapipe).
    #[arg(long, global = true, env = "BUMPMAP_DEVICE")]
    device: Option<String>,
    /// Require the validation layer with synchronization validation; any validation error fails the command.
    #[arg(long, global = true, env = "BUMPMAP_VALIDATE", value_parser = clap::builder::FalseyValueParser::new())]
    validate: bool,
    #[command(subcommand)]
    command: Command,
}

#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
enum ConventionArg {
    SurfaceLocal,
    Eye,
    /// Both conventions, one image each (-o is then a folder).
    Both,
}

#[derive(Subcommand)]
enum Command {
    /// Render a scene (default: the built-in default scene) to PNG.
    Render {
        /// Scene file (TOML); the built-in default scene when omitted.
        scene: Option<PathBuf>,
        /// Output: a .png file (one image), or a folder that receives <scene>-<convention>[-NNNN].png.
        #[arg(short, long)]
        output: PathBuf,
        /// Override the scene's convention.
        #[arg(long, value_enum)]
        convention: Option<ConventionArg>,
        /// Animation time for the ripple patterns (same as --set bump.time=T).
        #[arg(long)]
        time: Option<f64>,
        /// Override a scene key by its dotted path, e.g. --set bump.amplitude=0.03 (repeatable).
        #[arg(long = "set", value_name = "KEY=VALUE")]
        overrides: Vec<String>,
        /// Render an animation of N frames into the -o folder; frame n is at the scene's time (or --time) + n / fps.
        #[arg(long, value_name = "N")]
        frames: Option<u32>,
        /// Frames per second of the animation.
        #[arg(long, default_value_t = 24.0, requires = "frames")]
        fps: f64,
    },
    /// Show the Vulkan devices, drivers and whether validation is available.
    Info,
    /// Time each convention and a flat-colour floor on the default scene.
    Bench {
        /// Image width and height in pixels.
        #[arg(long, default_value_t = 1024)]
        size: u32,
        /// Timed frames per shader.
        #[arg(long, default_value_t = 30)]
        frames: usize,
        /// Scene to time instead of the built-in default.
        scene: Option<PathBuf>,
    },
    Diff(cli::diff::DiffArgs),
}

fn main() {
    env_logger::Builder::from_env(env_logger::Env::default().default_filter_or("warn")).init();
    let cli = Cli::parse();
    // `diff` has three outcomes: 0 same, 1 different, 2 error.
    if let Command::Diff(args) = &cli.command {
        std::process::exit(match cli::diff::run(args) {
            Ok(false) => 0,
            Ok(true) => 1,
            Err(e) => {
                eprintln!("bumpmap: error: {e:#}");
                2
            }
        });
    }
    if let Err(e) = run(cli) {
        eprintln!("bumpmap: error: {e:#}");
        std::process::exit(1);
    }
}

fn run(cli: Cli) -> Result<()> {
    let validation = if cli.validate { gpu::Validation::Required } else { gpu::Validation::IfAvailable };
    let device = cli.device.as_deref().map(DeviceChoice::parse).unwrap_or_default();
    match cli.command {
        Command::Diff(_) => unreachable!("handled in main"),
        Command::Info => info(&device, cli.device.as_deref()),
        Command::Render { scene, output, convention, time, overrides, frames, fps } => {
            let mut overrides = overrides;
            if let Some(t) = time {
                overrides.push(format!("bump.time={t}"));
            }
            let (scene, stem) = load_scene(scene.as_deref(), &overrides)?;
            let conventions = match convention {
                None => vec![scene.convention],
                Some(ConventionArg::SurfaceLocal) => vec![Convention::SurfaceLocal],
                Some(ConventionArg::Eye) => vec![Convention::Eye],
                Some(ConventionArg::Both) => Convention::ALL.to_vec(),
            };
            if output::is_png_file(&output) && (conventions.len() > 1 || frames.is_some()) {
                bail!(
                    "-o {}: several images are written (both conventions or --frames); give a folder, e.g. -o out/",
                    output.display()
                );
            }
            if !(fps.is_finite() && fps > 0.0) {
                bail!("--fps {fps}: must be a positive number");
            }
            let mut renderer = Renderer::new(&RendererOptions { device, validation })?;
            render(&mut renderer, &scene, &stem, &output, &conventions, frames, fps)
        }
        Command::Bench { size, frames, scene } => {
            let (mut scene, _) = load_scene(scene.as_deref(), &[])?;
            if size == 0 {
                bail!("--size 0: must be at least 1");
            }
            (scene.width, scene.height) = (size, size);
            scene.origins.insert("width".into(), "--size".into());
            scene.origins.insert("height".into(), "--size".into());
            let validation = if cli.validate { gpu::Validation::Required } else { gpu::Validation::Off };
            let mut renderer = Renderer::new(&RendererOptions { device, validation })?;
            let report = bench::run(&mut renderer, &scene, frames)?;
            print!("{report}");
            Ok(())
        }
    }
}

/// The scene and the stem its output files are named after.
fn load_scene(path: Option<&Path>, overrides: &[String]) -> Result<(Scene, String)> {
    match path {
        Some(p) => {
            let scene = Scene::load(p, overrides)?;
            let stem = p.file_stem().map_or("scene".into(), |s| s.to_string_lossy().into_owned());
            Ok((scene, stem))
        }
        None => Ok((
            Scene::parse(bumpmap::scene::DEFAULT_SCENE_TOML, "built-in default scene", overrides)?,
            "default".into(),
        )),
    }
}

fn render(
    renderer: &mut Renderer,
    scene: &Scene,
    stem: &str,
    out: &Path,
    conventions: &[Convention],
    frames: Option<u32>,
    fps: f64,
) -> Result<()> {
    let Some(frames) = frames else {
        for &c in conventions {
            let image = renderer.render_with(scene, Shader::Convention(c))?;
            let path = output::output_path(out, stem, c, None);
            output::write_png(&path, &image)?;
            println!("{}", path.display());
        }
        return Ok(());
    };
    let bar = indicatif::ProgressBar::new(frames as u64 * conventions.len() as u64);
    bar.set_style(
        indicatif::ProgressStyle::with_template("{bar:40} {pos}/{len} frames, {per_sec}, eta {eta}")
            .expect("valid progress template"),
    );
    // Frame n is at the scene's time (or --time) plus n / fps.
    let start = scene.bump.time().unwrap_or_else(|| {
        log::warn!("bump.pattern = \"{}\" does not move with time: every frame is the same", scene.bump.name());
        0.0
    });
    let mut frame_scene = scene.clone();
    for n in 0..frames {
        frame_scene.bump = scene.bump.at_time(start + n as f64 / fps);
        for &c in conventions {
            let image = renderer.render_with(&frame_scene, Shader::Convention(c))?;
            let path = output::output_path(out, stem, c, Some(n));
            output::write_png(&path, &image).with_context(|| format!("frame {n}"))?;
            bar.inc(1);
        }
    }
    bar.finish_and_clear();
    println!("{} frames x {} convention(s) in {}", frames, conventions.len(), out.display());
    Ok(())
}

fn info(choice: &DeviceChoice, asked: Option<&str>) -> Result<()> {
    let listing = gpu::Context::list_devices(choice)?;
    println!(
        "validation layer VK_LAYER_KHRONOS_validation: {}",
        if listing.validation_layer { "installed" } else { "not installed (apt-get install vulkan-validationlayers)" }
    );
    if listing.devices.is_empty() {
        println!("no Vulkan devices; install the CPU driver: apt-get install {}", gpu::DRIVER_PACKAGES);
    }
    for d in &listing.devices {
        let mark = if Some(d.index) == listing.chosen { " (chosen)" } else { "" };
        println!("device {}{mark}: {}", d.index, d.name);
        let max = d.max_image_dimension_2d;
        println!("  type: {}, Vulkan {}, max image {max}x{max}", d.device_type, d.api_version);
        println!("  driver: {} {}", d.driver_name, d.driver_info);
    }
    if listing.chosen.is_none() && !listing.devices.is_empty() {
        bail!("no device matches --device {}; use an index or part of a name listed above", asked.unwrap_or(""));
    }
    Ok(())
}
