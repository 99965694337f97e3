//! The command line: global options, the subcommands (one file each), and the one
//! exit-code convention all of them follow:
//!
//! - `0`: success (for `diff` and `regress`: the same / passed; `compare` and
//!   `sweep` measure, so they succeed whatever the differences);
//! - `1`: the images differ / a regression or a missing golden (`diff`, `regress`);
//! - `2`: an error: bad arguments or input, no driver, a failed render. The message
//!   says what and where, and nothing half-written is left behind;
//! - `130` / `143`: interrupted by SIGINT / SIGTERM, within 100 ms of the signal
//!   (see [`interrupt`]), with the temporary files removed and every file written
//!   before complete (`serve` runs until a signal stops it, and exits 0 then: that
//!   is how it ends).

mod advice;
mod bake;
mod bench;
mod compare;
mod completions;
mod diff;
mod info;
mod interrupt;
mod job;
mod man;
mod ranges;
mod reference;
mod regress;
mod render;
mod scene;
mod serve;
mod sweep;

use anyhow::Result;
use bumpmap::gpu::drivers::{self, KnownDriver};
use bumpmap::gpu::fault::{self, Fault};
use bumpmap::gpu::{DeviceChoice, Validation, DEFAULT_WAIT_TIMEOUT};
use bumpmap::memory::Budget;
use bumpmap::render::RendererOptions;
use bumpmap::scene::schema::NumRange;
use bumpmap::scene::Scene;
use clap::parser::ValueSource;
use clap::{ArgMatches, CommandFactory, FromArgMatches as _, Parser, Subcommand};
use std::path::Path;
use std::process::ExitCode;

/// `bumpmap --version`: the crate's version and the commit a release build was made
/// from (`commit unknown` outside a git checkout; a debug build records none: see
/// build.rs).
const VERSION: &str = concat!(env!("CARGO_PKG_VERSION"), " (", env!("BUMPMAP_BUILD"), ")");

#[derive(Parser)]
#[command(
    name = "bumpmap",
    version = VERSION,
    about = "Render procedurally bump-mapped surfaces offscreen with Vulkan, in both TBN conventions",
    after_help = "Exit status: 0 success, 1 images differ / regression (diff, regress), 2 error, \
                  130/143 interrupted by SIGINT/SIGTERM (serve: 0)."
)]
struct Cli {
    #[command(flatten)]
    before: DeviceBefore,
    /// The most memory the command may take, e.g. 4G or 512MiB (default: half the available memory); a command
    /// estimated to need more is refused before it starts, naming the key to lower.
    #[arg(long, global = true, value_name = "SIZE", env = "BUMPMAP_MAX_MEMORY", value_parser = bumpmap::memory::parse_size)]
    max_memory: Option<u64>,
    #[command(subcommand)]
    command: Command,
}

/// The device options of the commands that use a device (`render`, `compare`, `job`,
/// `sweep`, `info`, `bench`, `regress`, `serve`), shown under their own heading.
#[derive(clap::Args)]
#[command(next_help_heading = "Device")]
pub struct DeviceArgs {
    /// Vulkan device: an index or part of a name (see `bumpmap info`); default prefers the CPU (lavapipe).
    #[arg(long, env = "BUMPMAP_DEVICE", allow_hyphen_values = true)]
    device: Option<String>,
    /// Require the validation layer with synchronization validation; any validation error fails the command.
    #[arg(long, env = "BUMPMAP_VALIDATE", value_parser = clap::builder::FalseyValueParser::new())]
    validate: bool,
    /// Seconds to wait for one frame before giving up with an error naming it.
    #[arg(long, value_name = "SECONDS", default_value_t = DEFAULT_WAIT_TIMEOUT.as_secs_f64(),
          value_parser = ranges::number(NumRange::PositiveUpTo(1e9)))]
    gpu_timeout: f64,
}

/// The same options given before the subcommand (`bumpmap --device swiftshader
/// regress …`), the form of earlier versions: hidden, and refused for a command that
/// uses no device. Given on the subcommand too, the subcommand's win.
#[derive(clap::Args)]
struct DeviceBefore {
    #[arg(long = "device", hide = true, allow_hyphen_values = true)]
    device: Option<String>,
    #[arg(long = "validate", hide = true)]
    validate: bool,
    #[arg(long = "gpu-timeout", hide = true, value_name = "SECONDS",
          value_parser = ranges::number(NumRange::PositiveUpTo(1e9)))]
    gpu_timeout: Option<f64>,
}

impl DeviceBefore {
    /// The first of these options given, for the message that refuses it.
    fn given(&self) -> Option<&'static str> {
        [
            ("--device", self.device.is_some()),
            ("--validate", self.validate),
            ("--gpu-timeout", self.gpu_timeout.is_some()),
        ]
        .into_iter()
        .find_map(|(name, given)| given.then_some(name))
    }
}

impl Command {
    /// The device options of a command that uses a device.
    fn device(&self) -> Option<&DeviceArgs> {
        match self {
            Command::Render(a) => Some(&a.device),
            Command::Compare(a) => Some(&a.device),
            Command::Job(a) => Some(&a.device),
            Command::Sweep(a) => Some(&a.device),
            Command::Info(a) => Some(&a.device),
            Command::Bench(a) => Some(&a.device),
            Command::Regress(a) => Some(&a.device),
            Command::Serve(a) => Some(&a.device),
            Command::Reference(_)
            | Command::Bake(_)
            | Command::Scene(_)
            | Command::Diff(_)
            | Command::Completions(_)
            | Command::Man(_) => None,
        }
    }
}

/// `bumpmap info`'s options: the device ones only.
#[derive(clap::Args)]
pub struct InfoArgs {
    #[command(flatten)]
    device: DeviceArgs,
}

#[derive(Subcommand)]
enum Command {
    /// Render a scene (default: the built-in default scene) to PNG; with --frames or --vary, a render job.
    Render(render::RenderArgs),
    /// Compare both conventions with the exact reference: heatmaps, a sheet, metrics.json, index.html.
    Compare(compare::CompareArgs),
    /// Render a scene's exact answer on the CPU (f64, the analytic surface or the mesh's true triangles, no GPU) to an RGBA PNG.
    Reference(reference::ReferenceArgs),
    /// Bake the scene's procedural bump into a tangent-space normal map (PNG) in its mesh's UV layout.
    Bake(bake::BakeArgs),
    /// Run a render job file: an animation and/or a grid, pipelined, resumable, shardable.
    Job(job::JobArgs),
    /// Print a scene with every key resolved (defaults and --set applied), as TOML.
    Scene(scene::SceneArgs),
    /// Run compare over a grid of --vary overrides: sweep.csv, plots of each metric, index.html.
    Sweep(sweep::SweepArgs),
    /// Show the Vulkan devices, drivers and whether validation is available.
    Info(InfoArgs),
    /// Time each convention against a flat-colour floor, and the throughput with frames in flight.
    Bench(bench::BenchArgs),
    /// Compare two PNGs pixel by pixel with pixelmatch 8.0.0's semantics (exit 0 same, 1 different).
    Diff(diff::DiffArgs),
    /// Render a suite of scenes and compare each with its golden PNG (exit 0 all pass, 1 any fails or is missing).
    Regress(regress::RegressArgs),
    /// Serve the live comparison page and its HTTP API on 127.0.0.1 (the URL with its token is the first line).
    Serve(serve::ServeArgs),
    /// Print the shell completion script for bash, zsh or fish (e.g. `bumpmap completions bash > /etc/bash_completion.d/bumpmap`).
    Completions(completions::CompletionsArgs),
    /// Write the manual pages (bumpmap.1 and bumpmap-SUBCOMMAND.1 for each subcommand) into a folder.
    Man(man::ManArgs),
}

/// The whole command-line definition, as completions and manual pages are made from.
fn command() -> clap::Command {
    Cli::command()
}

/// What a successful command found.
pub enum Outcome {
    /// Exit 0.
    Success,
    /// Exit 1: the images differ, or a regression was found.
    Differs,
}

pub fn main() -> ExitCode {
    env_logger::Builder::from_env(env_logger::Env::default().default_filter_or("warn")).format(log_line).init();
    interrupt::install();
    let matches = match Cli::command().try_get_matches() {
        Ok(matches) => matches,
        Err(e) => return usage_error(e),
    };
    let cli = match Cli::from_arg_matches(&matches) {
        Ok(cli) => cli,
        Err(e) => return usage_error(e),
    };
    let from_variable = device_from_variable(&matches);
    let named_before = matches.value_source("device") == Some(ValueSource::CommandLine);
    advice::device_named_by(if from_variable && !named_before { "BUMPMAP_DEVICE" } else { "--device" });
    let result = run(cli, from_variable);
    interrupt::ending();
    match result {
        Ok(Outcome::Success) => ExitCode::SUCCESS,
        Ok(Outcome::Differs) => ExitCode::from(1),
        Err(e) => {
            let message = advice::describe(&e);
            if let Some(signal) = interrupt::signal() {
                eprintln!("bumpmap: {message}");
                return ExitCode::from(128 + signal as u8);
            }
            eprintln!("bumpmap: error: {message}");
            ExitCode::from(2)
        }
    }
}

/// A log record as the program's other messages read: `bumpmap: warning: …`.
fn log_line(out: &mut env_logger::fmt::Formatter, record: &log::Record<'_>) -> std::io::Result<()> {
    use std::io::Write as _;
    match record.level() {
        log::Level::Error => writeln!(out, "bumpmap: error: {}", record.args()),
        log::Level::Warn => writeln!(out, "bumpmap: warning: {}", record.args()),
        level => writeln!(out, "bumpmap: {}: {}: {}", level.as_str().to_lowercase(), record.target(), record.args()),
    }
}

/// A usage error from clap, with the one prefix of every error (`bumpmap: error:`)
/// and without clap's tip to pass a value after `--`: that would make `-1` the scene
/// file. Help and version print as clap prints them.
fn usage_error(e: clap::Error) -> ExitCode {
    use clap::error::ErrorKind;
    if matches!(
        e.kind(),
        ErrorKind::DisplayHelp | ErrorKind::DisplayVersion | ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand
    ) {
        let _ = e.print();
        return ExitCode::from(e.exit_code() as u8);
    }
    eprint!("{}", usage_text(&e.to_string()));
    ExitCode::from(2)
}

/// clap's rendering of a usage error, worded as the program's errors are.
fn usage_text(clap_text: &str) -> String {
    let text = clap_text.strip_prefix("error: ").unwrap_or(clap_text);
    let mut out = String::from("bumpmap: error: ");
    let mut lines = text.lines().peekable();
    while let Some(line) = lines.next() {
        if line.trim_start().starts_with("tip: to pass '") {
            // The blank line that followed the tip goes with it.
            if lines.peek().is_some_and(|l| l.trim().is_empty()) {
                lines.next();
            }
            continue;
        }
        out.push_str(line);
        out.push('\n');
    }
    out
}

/// Whether the subcommand's `--device` is `BUMPMAP_DEVICE`'s (not given on it).
fn device_from_variable(matches: &ArgMatches) -> bool {
    let on_subcommand = matches
        .subcommand()
        .filter(|(_, sub)| sub.ids().any(|id| id == "device"))
        .and_then(|(_, sub)| sub.value_source("device"));
    on_subcommand == Some(ValueSource::EnvVariable)
}

/// Runs the command; `device_from_variable`: its `--device` is `BUMPMAP_DEVICE`'s,
/// which a `--device` before the subcommand overrides.
fn run(cli: Cli, device_from_variable: bool) -> Result<Outcome> {
    inject_faults()?;
    let budget = match cli.max_memory {
        Some(bytes) => Budget { bytes, origin: format!("--max-memory {}", bumpmap::memory::human(bytes)) },
        None => Budget::half_available(),
    };
    let _ = BUDGET.set(budget);
    let options = match cli.command.device() {
        Some(device) => RendererOptions {
            // The command line's, before the subcommand or on it, then the variable's.
            device: match (device.device.as_deref(), cli.before.device.as_deref()) {
                (Some(from_variable), before) if device_from_variable => before.or(Some(from_variable)),
                (on_subcommand, before) => on_subcommand.or(before),
            }
            .map(DeviceChoice::parse)
            .unwrap_or_default(),
            validation: if cli.before.validate || device.validate { Validation::Required } else { Validation::Off },
            wait_timeout: std::time::Duration::from_secs_f64(cli.before.gpu_timeout.unwrap_or(device.gpu_timeout)),
            ..RendererOptions::default()
        },
        None => match cli.before.given() {
            Some(option) => anyhow::bail!(
                "{option} applies to the commands that use a device (render, compare, job, sweep, info, bench, \
                 regress, serve)"
            ),
            None => RendererOptions::default(),
        },
    };
    if let Some(drivers) = drivers_needed(&cli.command, &options.device) {
        drivers::open_only(&drivers);
    }
    match cli.command {
        Command::Render(args) => render::run(args, options),
        Command::Compare(args) => compare::run(args, options),
        Command::Reference(args) => reference::run(args),
        Command::Bake(args) => bake::run(args),
        Command::Job(args) => job::run(args, options),
        Command::Scene(args) => scene::run(args),
        Command::Sweep(args) => sweep::run(args, options),
        Command::Info(_) => info::run(&options),
        Command::Bench(args) => bench::run(args, options),
        Command::Diff(args) => Ok(if diff::run(&args)? { Outcome::Differs } else { Outcome::Success }),
        Command::Regress(args) => regress::run(args, options),
        Command::Serve(args) => serve::run(args, options),
        Command::Completions(args) => completions::run(args),
        Command::Man(args) => man::run(args),
    }
}

/// The memory budget of this run (`--max-memory`), set once before the command runs.
static BUDGET: std::sync::OnceLock<Budget> = std::sync::OnceLock::new();

/// Refuses a command whose `estimate` is over the memory budget (see `bumpmap::memory`).
fn check_memory(estimate: &bumpmap::memory::Estimate) -> Result<()> {
    budget().check(estimate)?;
    Ok(())
}

/// The memory budget: `--max-memory`, or half the available memory.
fn budget() -> &'static Budget {
    BUDGET.get_or_init(Budget::half_available)
}

/// The known drivers `command` can open its devices on, when it needs no other:
/// the loader then opens these alone (a faster start, see `gpu::drivers`). lavapipe,
/// the default, and any driver `--device` (or `compare --across-drivers`) names by
/// its key; `None` (every installed driver) for `info` and `regress --calibrate`,
/// which show or use every device, and for a device named by index or name fragment,
/// which may be any driver's.
fn drivers_needed(command: &Command, device: &DeviceChoice) -> Option<Vec<&'static KnownDriver>> {
    let mut wanted = vec![&drivers::LAVAPIPE];
    let mut add = |choice: &DeviceChoice| match choice {
        DeviceChoice::PreferLavapipe => true,
        DeviceChoice::Driver(driver) => {
            if !wanted.contains(driver) {
                wanted.push(driver);
            }
            true
        }
        DeviceChoice::Index(_) | DeviceChoice::Name(_) => false,
    };
    let known = match command {
        Command::Info(_) => false,
        Command::Regress(args) if args.calibrate => false,
        Command::Compare(args) => {
            add(device) && args.across_drivers.as_deref().is_none_or(|other| add(&DeviceChoice::parse(other)))
        }
        _ => add(device),
    };
    known.then_some(wanted)
}

/// Test support: the command's tests drive it into the paths of a failing device.
/// `BUMPMAP_INJECT_DEVICE_LOST=N` loses the device at frame N, or
/// `BUMPMAP_INJECT_HANG=N` hangs frame N, or `BUMPMAP_INJECT_ALLOCATION_FAILURE=N`
/// fails memory allocation N (see `bumpmap::gpu::fault`), of the first device the
/// command opens.
fn inject_faults() -> Result<()> {
    let frame = |name: &str| match std::env::var(name) {
        Ok(value) => {
            value.trim().parse().map(Some).map_err(|_| anyhow::anyhow!("{name}={value}: expected a 0-based number"))
        }
        Err(_) => Ok(None),
    };
    if let Some(frame) = frame("BUMPMAP_INJECT_DEVICE_LOST")? {
        fault::inject(Fault::DeviceLost { frame });
    }
    if let Some(frame) = frame("BUMPMAP_INJECT_HANG")? {
        fault::inject(Fault::Hang { frame });
    }
    if let Some(allocation) = frame("BUMPMAP_INJECT_ALLOCATION_FAILURE")? {
        fault::inject(Fault::AllocationFails { allocation });
    }
    Ok(())
}

/// Prints `text` on stdout. A reader that closed the pipe early (`bumpmap compare …
/// | head`) is not an error: the files are written either way.
fn print(text: &str) {
    use std::io::Write as _;
    let mut out = std::io::stdout().lock();
    if let Err(e) = out.write_all(text.as_bytes()).and_then(|()| out.flush()) {
        if e.kind() != std::io::ErrorKind::BrokenPipe {
            log::warn!("cannot print to stdout: {e}");
        }
    }
}

/// `--truth SCENE`: what `compare` and `sweep` measure against instead of each
/// scene's own exact reference.
#[derive(clap::Args)]
pub struct TruthArg {
    /// Measure against this scene's exact reference (same size), e.g. the procedural surface a normal map was
    /// baked from; the --set overrides apply to it too, except those of bump.* (it has its own bump).
    #[arg(long, value_name = "SCENE")]
    pub truth: Option<std::path::PathBuf>,
}

impl TruthArg {
    /// The truth scene, read with the `overrides` that are not of its `[bump]`.
    pub fn load(&self, overrides: &[String]) -> Result<Option<Scene>> {
        let shared: Vec<String> = overrides.iter().filter(|o| !o.trim_start().starts_with("bump.")).cloned().collect();
        self.truth.as_deref().map(|path| Ok(load_scene(Some(path), &shared)?.0)).transpose()
    }

    /// The line that says what was measured against, if not each scene's own reference.
    pub fn describe(&self) -> String {
        self.truth.as_ref().map_or(String::new(), |p| format!("reference: the exact reference of {}\n", p.display()))
    }
}
/// The scene a subcommand works on: a scene file (or the built-in default) and the
/// `--set` overrides applied to it.
#[derive(clap::Args)]
pub struct SceneInput {
    /// Scene file (TOML); the built-in default scene when omitted.
    pub scene: Option<std::path::PathBuf>,
    /// Override a scene key by its dotted path, e.g. --set bump.amplitude=0.03 (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE", allow_hyphen_values = true)]
    pub overrides: Vec<String>,
}

impl SceneInput {
    /// The scene, and the stem its output files are named after.
    pub fn load(&self) -> Result<(Scene, String)> {
        load_scene(self.scene.as_deref(), &self.overrides)
    }
}

/// A scene from `path` (or the built-in default) with overrides, and the stem its
/// output files are named after.
fn load_scene(path: Option<&Path>, overrides: &[String]) -> Result<(Scene, String)> {
    let (scene, stem) = match path {
        Some(p) => {
            let scene = Scene::load(p, overrides).map_err(|e| match advice::other_command(p, false) {
                Some(hint) => anyhow::anyhow!("{e}; {hint}"),
                None => e.into(),
            })?;
            (scene, p.file_stem().map_or("scene".into(), |s| s.to_string_lossy().into_owned()))
        }
        None => {
            (Scene::parse(bumpmap::scene::DEFAULT_SCENE_TOML, "built-in default scene", overrides)?, "default".into())
        }
    };
    for warning in scene.warnings() {
        log::warn!("{warning}");
    }
    Ok((scene, stem))
}
