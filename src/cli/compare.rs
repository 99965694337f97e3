//! `bumpmap compare`: both conventions on the GPU and the exact reference, their
//! differences as heatmaps, a sheet, `metrics.json` and a page, all written into a
//! folder at once (a staging folder renamed into place), and the table printed.

use super::{interrupt, Outcome, SceneInput};
use anyhow::{Context as _, Result};
use bumpmap::compare::{self, CompareOptions};
use bumpmap::output::StagedDir;
use bumpmap::render::{Renderer, RendererOptions};
use std::path::PathBuf;

#[derive(clap::Args)]
pub struct CompareArgs {
    #[command(flatten)]
    input: SceneInput,
    /// The folder to write (created, or its files of the same names replaced).
    #[arg(short, long, value_name = "DIR")]
    output: PathBuf,
    /// Also render the error attribution's steps and say how much of the surface-local error each accounts for.
    #[arg(long)]
    ablate: bool,
    /// Also render both conventions on this other device (e.g. swiftshader) and record how far each is from
    /// this device's render: the drivers' own noise floor, beside the conventions' difference.
    #[arg(long, value_name = "DEVICE", allow_hyphen_values = true)]
    pub(super) across_drivers: Option<String>,
    #[command(flatten)]
    truth: super::TruthArg,
    #[command(flatten)]
    pub(super) device: super::DeviceArgs,
}

pub fn run(args: CompareArgs, options: RendererOptions) -> Result<Outcome> {
    let (scene, name) = args.input.load()?;
    let truth = args.truth.load(&args.input.overrides)?;
    super::check_memory(&bumpmap::memory::compare(&scene, args.ablate))?;
    let staged = StagedDir::new(&args.output).with_context(|| format!("-o {}", args.output.display()))?;
    interrupt::set_hint(format!("nothing was written to {}", args.output.display()));
    let options_c = CompareOptions { ablate: args.ablate, truth: truth.as_ref() };
    let (_renderer, mut comparison) = compare::compare_opening(|| Renderer::new(&options), &scene, &options_c)?;
    if let Some(other) = &args.across_drivers {
        let device = bumpmap::render::DeviceChoice::parse(other);
        let mut other = Renderer::new(&RendererOptions { device, ..options.clone() })
            .with_context(|| format!("--across-drivers {other}"))?;
        compare::add_across_drivers(&mut comparison, &mut other)?;
    }
    interrupt::check(|| format!("nothing was written to {}", args.output.display()))?;
    bumpmap::report::compare::write(&comparison, &name, staged.path())
        .with_context(|| format!("nothing was written to {}", args.output.display()))?;
    interrupt::check(|| format!("nothing was written to {}", args.output.display()))?;
    staged.commit()?;
    let against = args.truth.describe();
    super::print(&format!(
        "{against}{}wrote {}\n",
        bumpmap::report::compare::table(&comparison),
        args.output.display()
    ));
    Ok(Outcome::Success)
}
