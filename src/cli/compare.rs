//! `bumpmap compare`: both conventions on the GPU and the exact reference, their
//! differences as heatmaps, a sheet, `metrics.json` and a page, all written into a
//! folder at once (a staging folder renamed into place), and the table printed.

use super::{interrupt, Outcome, SceneInput};
use anyhow::{Context as _, Result};
use bumpmap::compare::{self, CompareOptions};
use bumpmap::output::StagedDir;
use bumpmap::render::{Renderer, RendererOptions};
use bumpmap::report::compare::ReferenceParts;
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
    let whole = bumpmap::memory::compare(&scene, args.ablate, truth.is_some());
    // Whole images when they fit the budget; in bands when they do not (what holds
    // whole images, the attribution, a truth and another driver, is refused then).
    let plain = !args.ablate && truth.is_none() && args.across_drivers.is_none();
    if let Err(over) = super::budget().check(&whole) {
        if !plain {
            anyhow::bail!(
                "{over}; or drop --ablate, --truth and --across-drivers, which hold whole images: without them \
                 compare runs in bands, in bounded memory"
            );
        }
        let (banded, band_rows) = bumpmap::memory::compare_banded(&scene, super::budget().bytes);
        super::check_memory(&banded)?;
        return run_banded(&args, options, &scene, &name, band_rows);
    }
    let staged = StagedDir::new(&args.output).with_context(|| format!("-o {}", args.output.display()))?;
    interrupt::set_hint(format!("nothing was written to {}", args.output.display()));
    let options_c = CompareOptions { ablate: args.ablate, truth: truth.as_ref() };
    // The reference's PNG and (s, t) map are made while the GPU renders.
    let (_renderer, mut comparison, parts) = compare::compare_opening(
        || Renderer::new(&options),
        &scene,
        &options_c,
        |references| ReferenceParts::of(&scene, references.against(), references.truth.is_some()),
    )?;
    if let Some(other) = &args.across_drivers {
        let device = bumpmap::render::DeviceChoice::parse(other);
        let mut other = Renderer::new(&RendererOptions { device, ..options.clone() })
            .with_context(|| format!("--across-drivers {other}"))?;
        compare::add_across_drivers(&mut comparison, &mut other)?;
    }
    interrupt::check(|| format!("nothing was written to {}", args.output.display()))?;
    bumpmap::report::compare::write(&comparison, &name, staged.path(), parts)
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

/// `compare` in bands of `band_rows` rows ([`bumpmap::compare::banded`]): the files
/// streamed into the staging folder as the bands come.
fn run_banded(
    args: &CompareArgs,
    options: RendererOptions,
    scene: &bumpmap::scene::Scene,
    name: &str,
    band_rows: u32,
) -> Result<Outcome> {
    let nothing = || format!("nothing was written to {}", args.output.display());
    let staged = StagedDir::new(&args.output).with_context(|| format!("-o {}", args.output.display()))?;
    interrupt::set_hint(nothing());
    let mut renderer = Renderer::new(&options)?;
    let mut writer = bumpmap::report::banded::BandedWriter::create(staged.path(), scene.width, scene.height)
        .with_context(nothing)?;
    // A terminal shows a bar of the rows done, as `reference` does.
    let bar = bumpmap::jobs::progress::bar(scene.height as u64, "rows");
    let hooks = bumpmap::reference::RowHooks { stop: &interrupt::stopping, row_done: &|| bar.inc(1) };
    let compared = compare::banded::compare_banded(&mut renderer, scene, band_rows, &hooks, &mut |band| {
        // A signal during the band's GPU frames stops here, before its files.
        if interrupt::stopping() {
            return Err(compare::CompareError::Output("interrupted".into()));
        }
        writer.band(&band).map_err(|e| compare::CompareError::Output(e.to_string()))
    });
    bar.finish_and_clear();
    interrupt::check(nothing)?;
    let compared = compared?;
    writer.finish(&compared, name).with_context(nothing)?;
    interrupt::check(nothing)?;
    staged.commit()?;
    let summary = bumpmap::report::compare::Summary::of_banded(&compared);
    super::print(&format!(
        "{}(compared in bands of {band_rows} rows: the whole images would not fit the memory budget)\nwrote {}\n",
        bumpmap::report::compare::summary_table(&summary),
        args.output.display()
    ));
    Ok(Outcome::Success)
}
