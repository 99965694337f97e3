//! `bumpmap sweep`: `compare` over a grid of overrides with one renderer; the CSV,
//! plots and page written into a folder at once (a staging folder moved into place).

use super::{interrupt, Outcome, SceneInput};
use anyhow::{Context as _, Result};
use bumpmap::compare::sweep::{self, SweepError};
use bumpmap::compare::CompareOptions;
use bumpmap::output::StagedDir;
use bumpmap::render::{Renderer, RendererOptions};
use bumpmap::report::banded::Pictures;
use bumpmap::scene::grid::{Axis, Grid};
use std::io::IsTerminal as _;
use std::path::PathBuf;

#[derive(clap::Args)]
pub struct SweepArgs {
    #[command(flatten)]
    input: SceneInput,
    /// A key and its values, e.g. --vary mesh.subdivisions=2,4,8 (repeatable: the grid is the product, at most
    /// 10000 points).
    #[arg(long = "vary", value_name = "KEY=V1,V2,…", required = true, allow_hyphen_values = true)]
    vary: Vec<String>,
    /// The folder to write (created, or its files of the same names replaced).
    #[arg(short, long, value_name = "DIR")]
    output: PathBuf,
    /// Also run the error attribution at every point (its errors and shares go into the CSV).
    #[arg(long)]
    ablate: bool,
    #[command(flatten)]
    truth: super::TruthArg,
    #[command(flatten)]
    pub(super) device: super::DeviceArgs,
}

pub fn run(args: SweepArgs, options: RendererOptions) -> Result<Outcome> {
    let (text, origin, name) = match &args.input.scene {
        Some(p) => (
            std::fs::read_to_string(p).with_context(|| format!("cannot read {}", p.display()))?,
            p.display().to_string(),
            p.file_stem().map_or("scene".into(), |s| s.to_string_lossy().into_owned()),
        ),
        None => (bumpmap::scene::DEFAULT_SCENE_TOML.to_string(), "built-in default scene".into(), "default".into()),
    };
    // The base scene's own errors first, then the grid's.
    bumpmap::scene::Scene::parse(&text, &origin, &args.input.overrides)?;
    let truth = args.truth.load(&args.input.overrides)?;
    let axes = args.vary.iter().map(|v| Axis::parse(v, &format!("--vary {v}"))).collect::<Result<Vec<_>, _>>()?;
    let grid = Grid::new(axes)?;
    grid.validate(&text, &origin, None, &args.input.overrides)?;
    // A point whose whole images would not fit the budget is compared in bands
    // (as `compare` is), unless the attribution or a truth needs its whole images.
    let plain = !args.ablate && truth.is_none();
    let band_rows = |scene: &bumpmap::scene::Scene| {
        let whole = bumpmap::memory::compare(scene, args.ablate, truth.is_some());
        (plain && super::budget().check(&whole).is_err())
            .then(|| bumpmap::memory::compare_banded(scene, super::budget().bytes).1)
    };
    let mut heaviest: Option<bumpmap::memory::Estimate> = None;
    for n in 0..grid.len() {
        let scene = grid.scene(&text, &origin, None, &args.input.overrides, n)?;
        let estimate = match band_rows(&scene) {
            Some(_) => bumpmap::memory::compare_banded(&scene, super::budget().bytes).0,
            None => bumpmap::memory::compare(&scene, args.ablate, truth.is_some()),
        };
        if heaviest.as_ref().is_none_or(|h| estimate.bytes() > h.bytes()) {
            heaviest = Some(estimate);
        }
    }
    if let Some(estimate) = &heaviest {
        super::check_memory(estimate)?;
    }
    let staged = StagedDir::new(&args.output).with_context(|| format!("-o {}", args.output.display()))?;
    let mut renderer = Renderer::new(&options)?;

    let terminal = std::io::stderr().is_terminal();
    let bar = bumpmap::jobs::progress::bar(grid.len() as u64, "points");
    let nothing = || format!("nothing was written to {}", args.output.display());
    interrupt::set_hint(nothing());
    // A banded point's pictures, made from its bands as they pass.
    let pictures = std::cell::RefCell::new(None::<Pictures>);
    let mut on_band = |scene: &bumpmap::scene::Scene, band: bumpmap::compare::banded::ComparedBand<'_>| {
        let mut pictures = pictures.borrow_mut();
        if band.first_row == 0 {
            *pictures = Some(Pictures::new(scene.width, scene.height));
        }
        pictures.as_mut().expect("made at the first band").add(&band);
        Ok(())
    };
    let result = sweep::sweep(
        &mut renderer,
        &text,
        &origin,
        &args.input.overrides,
        &grid,
        &CompareOptions { ablate: args.ablate, truth: truth.as_ref() },
        sweep::PointBands { rows: &band_rows, on_band: &mut on_band },
        |point, comparison, len| -> Result<()> {
            let written = match comparison {
                sweep::PointComparison::Whole(c) => {
                    bumpmap::report::sweep::write_point(staged.path(), point.index, c, &name)
                }
                sweep::PointComparison::Banded(b) => {
                    let shown = pictures.take().expect("a banded point's bands made its pictures").finish();
                    bumpmap::report::sweep::write_banded_point(staged.path(), point.index, b, &shown, &name)
                }
            };
            written.with_context(|| format!("point {}: {}", point.index + 1, nothing()))?;
            let line = bumpmap::report::sweep::point_line(len, &grid.axes, point);
            if terminal {
                bar.inc(1);
                bar.set_message(grid.overrides(point.index).join(" "));
            } else {
                eprintln!("{line}");
            }
            interrupt::check(|| format!("after {} of {len} points; {}", point.index + 1, nothing()))
        },
    );
    bar.finish_and_clear();
    let sweep = result.map_err(|e| match e.downcast::<SweepError>() {
        Ok(e) => anyhow::Error::new(e).context(nothing()),
        Err(e) => e,
    })?;
    bumpmap::report::sweep::write(&sweep, &name, staged.path()).with_context(nothing)?;
    interrupt::check(nothing)?;
    staged.commit()?;
    let points = bumpmap::report::count(sweep.points.len(), "point");
    super::print(&format!("{}{points}; wrote {}\n", args.truth.describe(), args.output.display()));
    Ok(Outcome::Success)
}
