//! `bumpmap regress SUITE`: wires `bumpmap::regress` to the command line: the
//! options, progress (a bar on a terminal, a line per scene otherwise), the report
//! and JUnit files, and the hints printed at the end.
//!
//! Exit codes: 0 every scene passed (or had its golden written by `--update`), 1 a
//! scene failed, has no golden or could not be run (an error of its own, named in
//! the summary, the report and JUnit: every scene still gets its verdict and every
//! output is written), 2 an error of the run itself (bad arguments, outputs that
//! collide or cannot be written, the suite folder or its `regress.toml`
//! unreadable, the rendering stopped: the caller prints it), 130/143 when
//! interrupted after the scene being written (the summary, report and JUnit still
//! written, the scenes without a verdict marked not run).

use super::{interrupt, Outcome};
use anyhow::{Context as _, Result};
use bumpmap::regress::{self, report::HtmlReport, GoldenSource, RunOptions, Status, Suite, UpdateMode};
use bumpmap::render::{Renderer, RendererOptions};
use clap::ValueEnum;
use std::io::IsTerminal as _;
use std::path::PathBuf;

#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
enum UpdateArg {
    /// Write goldens that do not exist yet.
    Missing,
    /// Also rewrite goldens that fail, or whose scene changed since they were made.
    Changed,
    /// Rewrite every golden that would change.
    All,
}

#[derive(clap::Args)]
pub struct RegressArgs {
    /// The suite: a folder of scene files NAME.toml, each with its golden NAME.png beside it, and an optional
    /// regress.toml of tolerances.
    suite: PathBuf,
    /// Write goldens into the suite (atomically); without it nothing is written there, in CI or not.
    #[arg(long, value_enum, value_name = "MODE")]
    update: Option<UpdateArg>,
    /// Folder for the failures' artifacts (NAME-actual.png, NAME-expected.png, NAME-diff.png) and summary.txt.
    #[arg(long, value_name = "DIR", default_value = "regress-out")]
    out: PathBuf,
    /// Write a self-contained HTML report of every scene to DIR/index.html.
    #[arg(long, value_name = "DIR")]
    report: Option<PathBuf>,
    /// Write JUnit XML (one testcase per scene) to FILE.
    #[arg(long, value_name = "FILE")]
    junit: Option<PathBuf>,
    /// Render every scene on every driver available, print the cross-driver table and write a proposed
    /// regress.toml into --out (the suite is left alone).
    #[arg(long, conflicts_with_all = ["update", "report", "junit"])]
    pub(super) calibrate: bool,
    #[command(flatten)]
    pub(super) device: super::DeviceArgs,
}

pub fn run(args: RegressArgs, options: RendererOptions) -> Result<Outcome> {
    let update = args.update.map(|u| match u {
        UpdateArg::Missing => UpdateMode::Missing,
        UpdateArg::Changed => UpdateMode::Changed,
        UpdateArg::All => UpdateMode::All,
    });
    let report_file = args.report.as_ref().map(|dir| dir.join("index.html"));
    regress::check_outside_suite(&args.suite, &args.out, "--out")?;
    if let Some(dir) = &args.report {
        regress::check_outside_suite(&args.suite, dir, "--report")?;
    }
    if let Some(file) = &args.junit {
        regress::check_outside_suite(&args.suite, file, "--junit")?;
    }
    if !args.calibrate {
        check_outputs(&args, report_file.as_deref())?;
    }
    let suite = Suite::load(&args.suite)?;
    for orphan in &suite.orphans {
        log::warn!("{}: not the golden of any scene of the suite, nor a mask", orphan.display());
    }
    if args.calibrate {
        if !suite.broken.is_empty() {
            let errors: Vec<String> = suite.broken.iter().flat_map(|b| b.errors.iter().cloned()).collect();
            anyhow::bail!("{} (calibration renders every scene: fix them first)", errors.join("\n"));
        }
        return calibrate(&suite, &args, &options);
    }
    let mut renderer = Renderer::new(&options)?;
    let total = suite.cases.len() + suite.broken.len();
    println!(
        "bumpmap regress {}: {} on {}",
        suite.root.display(),
        bumpmap::report::count(total, "scene"),
        renderer.device_info().describe()
    );

    let terminal = std::io::stderr().is_terminal();
    let bar = bumpmap::jobs::progress::bar(total as u64, "scenes");
    let mut html = args.report.as_ref().map(|_| HtmlReport::new());
    let mut done = 0;
    let mut written = 0;
    let mut last_progress = String::new();
    let run_options = RunOptions { stop: interrupt::stopping, ..RunOptions::new(update, args.out.clone()) };
    if update.is_none() {
        interrupt::set_hint("no golden was written (no --update)");
    }
    let report = regress::run(&suite, &mut renderer, &run_options, |case, images| -> Result<()> {
        done += 1;
        if matches!(case.status, Status::Written(_)) {
            written += 1;
        }
        if let Some(html) = &mut html {
            html.add(case, images);
        }
        // On a terminal the bar shows progress and only what needs a look is printed.
        if !terminal || case.status != Status::Passed {
            let mark = match case.status {
                Status::Passed => "ok     ",
                Status::Failed => "FAIL   ",
                Status::Missing => "MISSING",
                // The line says "wrote NAME.png (why)".
                Status::Written(_) => "UPDATED",
                Status::Error => "ERROR  ",
                Status::NotRun => "NOT RUN",
            };
            bar.suspend(|| {
                println!("{mark} {}", case.line());
                if !case.artifacts.is_empty() {
                    let names: Vec<String> = case.artifacts.iter().map(|p| p.display().to_string()).collect();
                    println!("        artifacts: {}", names.join(", "));
                }
            });
        }
        bar.set_message(case.name.clone());
        bar.inc(1);
        let scenes = bumpmap::report::count(total, "scene");
        let progress = match update {
            Some(_) => format!(
                "{done} of {scenes} checked, {}; each golden is whole, old or new",
                bumpmap::report::count(written, "golden") + " written"
            ),
            None => format!("{done} of {scenes} checked; no golden was written (no --update)"),
        };
        // What a hard stop in the middle of the next scene says. A signal between
        // scenes stops the run through `stop`: the outputs are still written.
        interrupt::set_hint(progress.clone());
        last_progress = progress;
        Ok(())
    })?;
    bar.finish_and_clear();

    // Every output is attempted, and every one that cannot be written named.
    let mut unwritten = Vec::new();
    match regress::write_summary(&report) {
        Ok(_) => {}
        Err(e) => unwritten.push(e.to_string()),
    }
    if let (Some(html), Some(file)) = (&html, &report_file) {
        match bumpmap::output::write_file(file, html.finish(&report).as_bytes()) {
            Ok(()) => println!("report: {}", file.display()),
            Err(e) => unwritten.push(e.to_string()),
        }
    }
    if let Some(file) = &args.junit {
        let xml = regress::junit::junit_xml(&report).context("writing the JUnit XML")?;
        match bumpmap::output::write_file(file, xml.as_bytes()) {
            Ok(()) => println!("junit: {}", file.display()),
            Err(e) => unwritten.push(e.to_string()),
        }
    }
    println!("{}; artifacts and summary.txt in {}", report.summary(), args.out.display());
    print_hints(&report, &args);
    if !unwritten.is_empty() {
        anyhow::bail!("{}", unwritten.join("\n"));
    }
    if report.interrupted {
        let not_run = bumpmap::report::count(report.count(Status::NotRun), "scene");
        interrupt::check(|| {
            format!(
                "{last_progress}; {not_run} not run, marked so in the summary (and the report and JUnit, if asked for)"
            )
        })?;
    }
    if let Some(why) = &report.stopped {
        anyhow::bail!("the rendering stopped, so the scenes after it have no verdict: {why}");
    }
    Ok(if report.passed() { Outcome::Success } else { Outcome::Differs })
}

/// The run's outputs, checked before anything is read or rendered: no two of
/// them the same file, each folder writable (created if missing); the outputs
/// of an earlier run that this one replaces whole (summary, report, JUnit) are
/// removed, so that none of them can pass for this run's.
fn check_outputs(args: &RegressArgs, report_file: Option<&std::path::Path>) -> Result<()> {
    let summary = args.out.join(regress::SUMMARY_FILE);
    let mut outputs = vec![("--out", summary.clone())];
    outputs.extend(report_file.map(|f| ("--report", f.to_path_buf())));
    outputs.extend(args.junit.clone().map(|f| ("--junit", f)));
    let same = |a: &std::path::Path, b: &std::path::Path| regress::resolve(a) == regress::resolve(b);
    for (i, (what, path)) in outputs.iter().enumerate() {
        for (other, other_path) in &outputs[..i] {
            if same(path, other_path) {
                anyhow::bail!(
                    "{}: {what} would overwrite the {} that {other} writes there: give {what} another path",
                    path.display(),
                    if *other == "--out" {
                        "summary"
                    } else if *other == "--report" {
                        "report page"
                    } else {
                        "JUnit file"
                    },
                );
            }
        }
    }
    for (what, path) in &outputs {
        let dir = path.parent().unwrap_or(std::path::Path::new("."));
        bumpmap::output::check_writable_dir(dir).with_context(|| format!("{what} {}", path.display()))?;
    }
    // After the folders are made: `--junit out` with `--out out` is a folder now.
    if let Some(junit) = args.junit.as_ref().filter(|j| j.is_dir()) {
        anyhow::bail!(
            "{}: --junit is a folder; give a file path, e.g. {}",
            junit.display(),
            junit.join("junit.xml").display()
        );
    }
    for (_, path) in &outputs {
        bumpmap::output::remove_stale(path)?;
    }
    Ok(())
}

/// `--calibrate`: the cross-driver table, and the proposed suite file in `--out`.
fn calibrate(suite: &Suite, args: &RegressArgs, options: &RendererOptions) -> Result<Outcome> {
    let calibration = regress::calibrate::calibrate(suite, options)?;
    let drivers: Vec<String> =
        calibration.drivers.iter().map(|d| format!("{}: {}", d.driver_key, d.describe())).collect();
    let mut text = format!(
        "bumpmap regress {} --calibrate: {} on {}\n",
        suite.root.display(),
        bumpmap::report::count(suite.cases.len(), "scene"),
        drivers.join(" and ")
    );
    if calibration.drivers.len() < 2 {
        text += "only one driver is available: no cross-driver difference to measure (see `bumpmap info`)\n";
    }
    text += &regress::calibrate::table(&calibration);
    let file = args.out.join(regress::tolerance::SUITE_FILE);
    bumpmap::output::write_file(&file, regress::calibrate::proposed_suite_file(&calibration, suite).as_bytes())?;
    text += &format!("proposed tolerances: {} (the suite's own is unchanged)\n", file.display());
    super::print(&text);
    Ok(Outcome::Success)
}

/// What to do next, when something needs doing.
fn print_hints(report: &regress::RunReport, args: &RegressArgs) {
    use bumpmap::report::count;
    // `1 golden passes but was`, `2 goldens pass but were`.
    let stale_goldens = |n: usize, noun: &str| {
        format!("{} {}", count(n, noun), if n == 1 { "passes but was" } else { "pass but were" })
    };
    let suite = args.suite.display();
    let missing = report.count(Status::Missing);
    if missing > 0 {
        if regress::ci_environment() {
            println!(
                "hint: {} missing. CI is set, and goldens are only written with an explicit --update: \
                 accept a render by committing {}/NAME-actual.png as {suite}/NAME.png (it is the very golden --update \
                 missing writes), or run `bumpmap regress {suite} --update missing` where you develop",
                count(missing, "golden"),
                args.out.display()
            );
        } else {
            println!(
                "hint: {} missing; nothing is written without --update: review the renders in {} and \
                 write them with `bumpmap regress {suite} --update missing`",
                count(missing, "golden"),
                args.out.display()
            );
        }
    }
    if report.count(Status::Failed) > 0 {
        println!(
            "hint: if the changes are intended, `bumpmap regress {suite} --update changed` rewrites the failing goldens"
        );
    }
    let stale = |elsewhere: bool| {
        let stale = |c: &&regress::CaseResult| c.status == Status::Passed && c.scene_changed.is_some();
        let made_elsewhere = |c: &&regress::CaseResult| c.golden_source == GoldenSource::SharedMadeElsewhere;
        report.cases.iter().filter(stale).filter(|c| made_elsewhere(c) == elsewhere).count()
    };
    if stale(false) > 0 {
        println!(
            "hint: {} made from an earlier version of {}; `--update changed` rewrites {}",
            stale_goldens(stale(false), "golden"),
            if stale(false) == 1 { "its scene" } else { "their scenes" },
            if stale(false) == 1 { "it" } else { "them" }
        );
    }
    if stale(true) > 0 {
        println!(
            "hint: {} made from an earlier version of {} on another driver, which {} to: rewrite {} there \
             (`bumpmap --device DRIVER regress {suite} --update changed`)",
            stale_goldens(stale(true), "shared golden"),
            if stale(true) == 1 { "its scene" } else { "their scenes" },
            if stale(true) == 1 { "it belongs" } else { "they belong" },
            if stale(true) == 1 { "it" } else { "them" }
        );
    }
}
