//! `bumpmap regress`: render a suite of scenes and hold each render to its golden
//! image, for CI jobs that must fail when an image changes beyond a tolerance.
//!
//! What it fixes in the golden-image tools people already use:
//! - a missing golden is a failure, never a silent pass, and nothing is ever written
//!   without `--update` (so a CI run cannot "pass" by recording what it rendered);
//! - a failure explains itself: which bound, by how much, whether the scene changed
//!   since its golden was made (and which keys), whether the golden was made on
//!   another device or driver ([`golden`] records both in the PNG);
//! - goldens per driver ([`update`]'s notes): `NAME.png` is shared, and
//!   `NAME.DRIVER.png` takes precedence on its driver; each result says which
//!   golden it was held to ([`CaseResult::golden_used`]);
//! - the comparison is pixelmatch 8.0.0's, to the pixel ([`crate::diff`]), with a
//!   mismatch budget, a bound on the largest level difference and an ignore mask
//!   ([`tolerance`]);
//! - updates are atomic: each golden is written to a temporary file and renamed, so
//!   an interrupted `--update` leaves every golden old or new, never damaged.
//!
//! The flow: [`Suite::load`] reads and checks everything (scenes, tolerances,
//! masks) before any render; [`run`] reads the goldens (an unreadable one is an
//! error before any render), renders every scene on one [`Renderer`] with the frame
//! ring kept full, compares each frame while the next is drawn, writes what
//! `--update` asks for ([`update::decide`], from the mode and the golden's state)
//! and the failures' artifacts, and hands each result to the caller (the HTML
//! [`report`], progress lines) as typed facts, with [`CaseResult::notes`] their
//! wording; [`junit`] turns the results into JUnit XML.

pub mod calibrate;
pub mod golden;
pub mod junit;
pub mod report;
pub mod suite;
pub mod tolerance;
pub mod update;

pub use golden::Golden;
pub use suite::{Case, Suite};
pub use tolerance::{MaxMismatched, Tolerance};
pub use update::{GoldenSource, UpdateMode, WriteReason};

use crate::gpu::DeviceInfo;
use crate::output::OutputError;
use crate::png_io::Record;
use crate::render::{RenderError, Renderer, Variant};
use crate::scene::SceneError;
use golden::{read_golden, GoldenError};
use image::RgbaImage;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};
use update::{GoldenState, SceneRecord, Target};

/// Why a suite could not be run (exit status 2): each names the file, and where it
/// applies the key and line.
#[derive(Debug, thiserror::Error)]
pub enum RegressError {
    /// A scene file, the suite file or a tolerance table that does not parse: bad
    /// TOML, a key unknown, of the wrong type or out of range, a tolerance set in
    /// two places, a mask that cannot be used. Each names the file and line.
    #[error(transparent)]
    Scene(#[from] SceneError),
    /// The suite folder, or a path given for the run's output.
    #[error("{}: {message}", path.display())]
    Suite {
        /// The folder or file.
        path: PathBuf,
        /// What is wrong with it.
        message: String,
    },
    /// A golden that exists but is not a readable PNG.
    #[error(transparent)]
    Golden(#[from] GoldenError),
    /// A scene could not be rendered.
    #[error("rendering the suite: {0}")]
    Render(#[from] RenderError),
    /// An artifact, report or golden could not be written.
    #[error(transparent)]
    Output(#[from] OutputError),
    /// A render and its golden could not be compared (a mask of another size).
    #[error(transparent)]
    Diff(#[from] crate::diff::DiffError),
}

/// Whether the `CI` environment variable says this is a CI run: set, non-empty,
/// and not `false` or `0`.
pub fn ci_environment() -> bool {
    is_ci(std::env::var("CI").ok().as_deref())
}

fn is_ci(value: Option<&str>) -> bool {
    value.map(str::trim).is_some_and(|v| !v.is_empty() && v != "0" && !v.eq_ignore_ascii_case("false"))
}

/// How to run a suite.
#[derive(Clone, Debug)]
pub struct RunOptions {
    /// What to write into the suite; `None` writes nothing there.
    pub update: Option<UpdateMode>,
    /// Where the failures' artifacts and `summary.txt` go; never inside the suite.
    pub out_dir: PathBuf,
    /// Asked after each scene's verdict: true once the run should stop (an
    /// interrupt). The scenes without a verdict are then [`Status::NotRun`] and the
    /// report is [`RunReport::interrupted`].
    pub stop: fn() -> bool,
}

impl RunOptions {
    /// `update` into `out_dir`, never stopping early.
    pub fn new(update: Option<UpdateMode>, out_dir: PathBuf) -> RunOptions {
        RunOptions { update, out_dir, stop: || false }
    }
}

/// What became of one scene.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Status {
    /// Within its tolerance.
    Passed,
    /// Beyond its tolerance, or of another size than its golden.
    Failed,
    /// No golden: a failure.
    Missing,
    /// `--update` wrote its golden, for this reason.
    Written(WriteReason),
    /// The scene could not be run, or its outcome not recorded: its scene file,
    /// tolerance, mask, asset or golden cannot be used, or an artifact or golden
    /// could not be written ([`CaseResult::errors`] says which, naming the file).
    Error,
    /// The run was interrupted before the scene got its verdict (JUnit `<skipped>`).
    NotRun,
}

/// The numbers of one comparison with the golden.
#[derive(Clone, Debug, PartialEq)]
pub struct Comparison {
    /// Pixels beyond the threshold, anti-aliasing excused (pixelmatch's count).
    pub mismatched: u64,
    /// Pixels compared: all but those the mask ignores.
    pub compared: u64,
    /// Pixels the ignore mask left out.
    pub ignored: u64,
    /// Pixels beyond the threshold excused as anti-aliasing.
    pub anti_aliased: u64,
    /// The largest level difference over all compared pixels.
    pub max_abs: u8,
    /// The largest level difference over the pixels counted as matching (what
    /// [`Tolerance::max_abs`] bounds).
    pub max_abs_matching: u8,
    /// The mean level difference per channel over the compared pixels.
    pub mean_abs: f64,
    /// The mismatch budget as a count of the compared pixels.
    pub allowed_mismatched: u64,
}

/// The outcome of one scene.
#[derive(Clone, Debug)]
pub struct CaseResult {
    /// The scene's name: its file stem.
    pub name: String,
    /// The scene file.
    pub scene_path: PathBuf,
    /// The golden the render was held to (or written to): this driver's own if
    /// there is one, else the shared one.
    pub golden_path: PathBuf,
    /// Whose golden that is.
    pub golden_source: GoldenSource,
    /// Passed, failed, missing or written.
    pub status: Status,
    /// The render's width and height.
    pub size: (u32, u32),
    /// The comparison with the golden as it was before this run; `None` when there
    /// was none, or it could not be compared (another size, unreadable).
    pub comparison: Option<Comparison>,
    /// The bounds the scene was held to.
    pub tolerance: Tolerance,
    /// Each bound the render broke, with the numbers; empty when it passed.
    pub failures: Vec<String>,
    /// Why the scene could not be run or recorded (its status is then
    /// [`Status::Error`]), each naming the file.
    pub errors: Vec<String>,
    /// The golden records another scene than this one: the scene changed since it
    /// was made.
    pub scene_changed: Option<SceneChange>,
    /// The golden records no scene (it was not written by bumpmap).
    pub records_no_scene: bool,
    /// The device and driver the golden records, if any.
    pub golden_device: Option<String>,
    /// The golden records another device or driver than this render's.
    pub device_changed: Option<DeviceChange>,
    /// The artifacts written for a failure: actual, expected, diff.
    pub artifacts: Vec<PathBuf>,
    /// Time spent on this scene (its share of the render, the compare, the writes).
    pub time: Duration,
}

/// How the scene a golden records differs from the scene now.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct SceneChange {
    /// The keys that differ, with their old and new values (`camera.far 20.0 →
    /// 30.0`), the first few and how many more; empty when the golden does not
    /// record its scene's text.
    pub keys: Vec<String>,
}

/// The device and driver a golden was made on, and this render's.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct DeviceChange {
    /// `"device · driver"` ([`crate::gpu::device_label`]).
    pub golden: String,
    /// `"device" (driver)` of this run's render.
    pub render: String,
}

impl CaseResult {
    /// A result that has passed until the comparison says otherwise.
    fn new(case: &Case, size: (u32, u32)) -> CaseResult {
        CaseResult {
            status: Status::Passed,
            size,
            ..CaseResult::error(&case.name, &case.scene_path, &case.golden_path, case.tolerance.clone(), Vec::new())
        }
    }

    /// The result of a scene that could not be run at all, for `errors`.
    fn error(name: &str, scene_path: &Path, golden_path: &Path, tolerance: Tolerance, errors: Vec<String>) -> Self {
        CaseResult {
            name: name.to_owned(),
            scene_path: scene_path.to_path_buf(),
            golden_path: golden_path.to_path_buf(),
            golden_source: GoldenSource::SharedMadeHere,
            status: Status::Error,
            size: (0, 0),
            comparison: None,
            tolerance,
            failures: Vec::new(),
            errors,
            scene_changed: None,
            records_no_scene: false,
            golden_device: None,
            device_changed: None,
            artifacts: Vec::new(),
            time: Duration::ZERO,
        }
    }

    /// Marks the scene an error, for `message`.
    fn fail_with(&mut self, message: String) {
        self.status = Status::Error;
        self.errors.push(message);
    }

    /// What may explain a failure, or should be known on a pass, in words: the
    /// golden records no scene, the scene changed since its golden was made (and
    /// how), another device made it.
    pub fn notes(&self) -> Vec<String> {
        let mut notes = Vec::new();
        if self.golden_source == GoldenSource::Driver {
            let file = self.golden_path.file_name().unwrap_or_default().to_string_lossy();
            notes.push(format!("held to this driver's own golden {file}"));
        }
        if self.records_no_scene {
            notes.push("the golden records no scene (it was not written by bumpmap)".to_owned());
        }
        if let Some(change) = &self.scene_changed {
            let what = if change.keys.is_empty() { String::new() } else { format!(": {}", change.keys.join(", ")) };
            notes.push(format!("the scene changed since its golden was made{what}"));
        }
        if let Some(DeviceChange { golden, render }) = &self.device_changed {
            notes.push(format!("the golden was made on {golden}, this render on {render}"));
        }
        notes
    }

    /// Which golden the render was held to: `tests/golden/torus.swiftshader.png
    /// (this driver's own)`, `tests/golden/torus.png (shared)`.
    pub fn golden_used(&self) -> String {
        format!("{} ({})", self.golden_path.display(), self.golden_source.says())
    }

    /// Whether it failed, or has no golden (exit status 1).
    pub fn is_failure(&self) -> bool {
        matches!(self.status, Status::Failed | Status::Missing)
    }

    /// Whether it could not be run or recorded (exit status 1 too: see
    /// [`RunReport::passed`]).
    pub fn is_error(&self) -> bool {
        self.status == Status::Error
    }

    /// One line saying what happened, e.g. `torus: 312 pixels mismatched (0.12%),
    /// allowed 0 (threshold 0.1); max |Δ| 14 levels, allowed 2`.
    pub fn line(&self) -> String {
        let mut parts: Vec<String> = match self.status {
            Status::Passed => vec![match &self.comparison {
                Some(c) => format!(
                    "passed: {} pixels mismatched, allowed {}; max |Δ| {} levels within the threshold, allowed {}",
                    c.mismatched, c.allowed_mismatched, c.max_abs_matching, self.tolerance.max_abs
                ),
                None => "passed".into(),
            }],
            Status::Failed => self.failures.clone(),
            Status::Error => {
                let mut parts = vec![format!("could not run: {}", self.errors.join("; "))];
                parts.extend(self.failures.iter().cloned());
                parts
            }
            Status::Missing => vec![format!("no golden ({} does not exist)", self.golden_path.display())],
            Status::NotRun => vec![NOT_RUN.to_string()],
            Status::Written(reason) => {
                let why = match reason {
                    WriteReason::Failed | WriteReason::FailsOnThisDriver => {
                        format!("{}: {}", reason.says(), self.failures.join("; "))
                    }
                    other => other.says().to_owned(),
                };
                vec![format!("wrote {} ({why})", self.golden_path.display())]
            }
        };
        parts.extend(self.notes());
        format!("{}: {}", self.name, parts.join("; "))
    }
}

/// The images of one scene, for the report: the render, the golden as it was, and
/// pixelmatch's diff image.
#[derive(Clone, Debug)]
pub struct CaseImages {
    /// The render, opaque (as its golden stores it).
    pub actual: RgbaImage,
    /// The golden before this run, if there was a readable one.
    pub expected: Option<RgbaImage>,
    /// pixelmatch's diff image, when the two could be compared.
    pub diff: Option<RgbaImage>,
    /// The pixels the scene's ignore mask leaves out, if it has one.
    pub ignored: Option<crate::diff::IgnoreMask>,
}

/// A whole run.
#[derive(Clone, Debug)]
pub struct RunReport {
    /// The suite folder.
    pub suite: PathBuf,
    /// The device the suite was rendered on.
    pub device: DeviceInfo,
    /// The `--update` mode, if any.
    pub update: Option<UpdateMode>,
    /// Where failure artifacts and reports went (`--out`).
    pub out_dir: PathBuf,
    /// One result per scene, broken ones included, in name order.
    pub cases: Vec<CaseResult>,
    /// The whole run.
    pub time: Duration,
    /// What stopped the rendering before every scene was rendered (a lost
    /// device): the scenes not rendered are errors saying so, and the run is an
    /// error (exit status 2) once its outputs are written.
    pub stopped: Option<String>,
    /// Whether [`RunOptions::stop`] stopped the run: the scenes without a verdict
    /// are [`Status::NotRun`].
    pub interrupted: bool,
}

impl RunReport {
    /// Whether every scene passed or had its golden written (exit status 0): no
    /// scene failed, lacks its golden or is an error. A scene that is an error
    /// exits 1 as a failure does: the run itself worked and gave every scene its
    /// verdict; exit status 2 is for a run that could not (bad arguments, the
    /// suite unreadable, rendering stopped).
    pub fn passed(&self) -> bool {
        !self.cases.iter().any(|c| c.is_failure() || c.is_error())
    }

    /// How many scenes ended with a status like `status` (any reason for `Written`).
    pub fn count(&self, status: Status) -> usize {
        let same = |s: Status| match (s, status) {
            (Status::Written(_), Status::Written(_)) => true,
            (a, b) => a == b,
        };
        self.cases.iter().filter(|c| same(c.status)).count()
    }

    /// `14 scenes: 12 passed, 1 failed, 1 missing golden, 0 written`.
    pub fn summary(&self) -> String {
        let mut s = format!(
            "{}: {} passed, {} failed, {} missing golden",
            crate::report::count(self.cases.len(), "scene"),
            self.count(Status::Passed),
            self.count(Status::Failed),
            self.count(Status::Missing)
        );
        if self.update.is_some() {
            s += &format!(", {} written", self.count(Status::Written(WriteReason::All)));
        }
        match self.count(Status::Error) {
            0 => {}
            1 => s += ", 1 error (could not run)",
            n => s += &format!(", {n} errors (could not run)"),
        }
        if self.interrupted {
            s += &format!(", {} not run (interrupted)", self.count(Status::NotRun));
        }
        s
    }
}

/// Errors if `path` (which may not exist yet) lies inside the suite folder: the
/// suite holds scenes and goldens only. `what` names the option, e.g. `--out`.
pub fn check_outside_suite(suite: &Path, path: &Path, what: &str) -> Result<(), RegressError> {
    let suite_abs = suite.canonicalize().map_err(|e| RegressError::Suite {
        path: suite.to_path_buf(),
        message: format!("cannot read the suite folder: {e}"),
    })?;
    if resolve(path).starts_with(&suite_abs) {
        return Err(RegressError::Suite {
            path: path.to_path_buf(),
            message: format!(
                "{what} is inside the suite folder ({}): nothing but scenes and goldens goes there; give a path \
                 outside it",
                suite.display()
            ),
        });
    }
    Ok(())
}

/// `path` made absolute, through its longest existing ancestor's canonical path
/// (so two spellings of one file, existing or not, resolve alike).
pub fn resolve(path: &Path) -> PathBuf {
    let abs = std::env::current_dir().map(|d| d.join(path)).unwrap_or_else(|_| path.to_path_buf());
    let mut out = PathBuf::new();
    // Component by component, each existing prefix canonical (its links followed),
    // so that a `..` after a link goes where the kernel would take it.
    for component in abs.components() {
        match component {
            std::path::Component::CurDir => {}
            std::path::Component::ParentDir => {
                out.pop();
            }
            other => {
                out.push(other);
                if let Ok(canonical) = out.canonicalize() {
                    out = canonical;
                }
            }
        }
    }
    out
}

/// The artifact paths of a scene: actual, expected, diff.
pub fn artifact_paths(out_dir: &Path, name: &str) -> [PathBuf; 3] {
    ["actual", "expected", "diff"].map(|kind| out_dir.join(format!("{name}-{kind}.png")))
}

/// The golden of a case before the run.
enum Prior {
    Missing,
    Present(Golden),
    /// Only with `--update all`, which replaces it whatever it holds.
    Unreadable(String),
}

/// The golden a case is held to on this run's driver, before the run.
struct InEffect {
    prior: Prior,
    source: GoldenSource,
    /// Its file: this driver's own golden, or the shared one (which may not exist).
    path: PathBuf,
}

/// This driver's own golden of `case` if there is one, else the shared one; an
/// unreadable one is an error (of this scene), but with `--update all`, which
/// replaces it.
fn golden_in_effect(case: &Case, device: &DeviceInfo, update: Option<UpdateMode>) -> Result<InEffect, RegressError> {
    let read = |path: &Path| match read_golden(path) {
        Ok(golden) => Ok(golden.map(Prior::Present)),
        Err(e) if update == Some(UpdateMode::All) => Ok(Some(Prior::Unreadable(e.message))),
        Err(e) => Err(RegressError::Golden(e)),
    };
    let own = case.driver_golden_path(&device.driver_key);
    if let Some(prior) = read(&own)? {
        return Ok(InEffect { prior, source: GoldenSource::Driver, path: own });
    }
    let prior = read(&case.golden_path)?.unwrap_or(Prior::Missing);
    let source = match &prior {
        Prior::Present(golden) if !golden.meta.made_by_driver_of(device) => GoldenSource::SharedMadeElsewhere,
        _ => GoldenSource::SharedMadeHere,
    };
    Ok(InEffect { prior, source, path: case.golden_path.clone() })
}

/// What [`CaseResult::line`] says of a scene the run did not get to.
pub const NOT_RUN: &str = "not run: the run was interrupted before this scene's verdict";

/// Stops a stream: an error of the rendering, the caller's, or [`RunOptions::stop`].
enum Stop<E> {
    Render(RenderError),
    Caller(E),
    Interrupted,
}

impl<E> From<RenderError> for Stop<E> {
    fn from(e: RenderError) -> Self {
        Stop::Render(e)
    }
}

/// Runs `suite` on `renderer`: see the module notes. Every scene gets a verdict:
/// one that cannot be run (broken in [`Suite::broken`], an asset or golden that
/// cannot be used, an artifact or golden that cannot be written) is a
/// [`Status::Error`] naming each problem, and the others run on. `each` receives
/// every scene's result as soon as it is known (the errors found before any
/// render first, then the rest in suite order), with its images when it was
/// rendered; an error from it stops the run (what was written stays written, each
/// file whole). The returned report lists every scene in name order; write it
/// with [`write_summary`].
pub fn run<E: From<RegressError>>(
    suite: &Suite,
    renderer: &mut Renderer,
    options: &RunOptions,
    mut each: impl FnMut(&CaseResult, Option<&CaseImages>) -> Result<(), E>,
) -> Result<RunReport, E> {
    let start = Instant::now();
    check_outside_suite(&suite.root, &options.out_dir, "--out")?;
    remove_old_artifacts(suite, &options.out_dir)?;
    let device = renderer.device_info().clone();
    let mut results = Vec::with_capacity(suite.cases.len() + suite.broken.len());
    for broken in &suite.broken {
        let mut errors = broken.errors.clone();
        // Every problem in one run: its golden too.
        if let Err(e) = read_golden(&broken.golden_path) {
            errors.push(e.to_string());
        }
        let result =
            CaseResult::error(&broken.name, &broken.scene_path, &broken.golden_path, suite.defaults.clone(), errors);
        each(&result, None)?;
        results.push(result);
    }
    // Each scene that can run, with its golden; the others are errors now.
    let mut runnable = Vec::with_capacity(suite.cases.len());
    for case in &suite.cases {
        let mut errors = Vec::new();
        if let Err(e) = renderer.check(&case.scene, Variant::Convention(case.scene.convention)) {
            errors.push(e.to_string());
        }
        let golden = golden_in_effect(case, &device, options.update).map_err(|e| errors.push(e.to_string())).ok();
        match golden {
            Some(golden) if errors.is_empty() => runnable.push((case, golden)),
            _ => {
                let result =
                    CaseResult::error(&case.name, &case.scene_path, &case.golden_path, case.tolerance.clone(), errors);
                each(&result, None)?;
                results.push(result);
            }
        }
    }
    let mut rendered = vec![false; runnable.len()];
    let mut last = Instant::now();
    // Each frame carries its case and the case's golden, and comes back with them.
    let frames = runnable
        .iter()
        .enumerate()
        .map(|(i, (c, golden))| (&c.scene, Variant::Convention(c.scene.convention), (i, *c, golden)));
    let streamed = renderer.stream(frames, |(i, case, golden), pixels| -> Result<(), Stop<E>> {
        let mut actual = pixels.to_image();
        // The golden is RGB (the alpha the GPU writes is the coverage): compare opaque.
        actual.pixels_mut().for_each(|p| p[3] = 255);
        let (mut result, images) = check(case, golden, actual, &device, options);
        result.time = last.elapsed();
        last = Instant::now();
        rendered[i] = true;
        each(&result, Some(&images)).map_err(Stop::Caller)?;
        results.push(result);
        if (options.stop)() {
            return Err(Stop::Interrupted);
        }
        Ok(())
    });
    let (stopped, interrupted) = match streamed {
        Ok(()) => (None, false),
        Err(Stop::Caller(e)) => return Err(e),
        Err(Stop::Render(e)) => (Some(e.to_string()), false),
        Err(Stop::Interrupted) => (None, true),
    };
    if interrupted {
        for ((case, _), _) in runnable.iter().zip(&rendered).filter(|(_, done)| !**done) {
            let mut result =
                CaseResult::error(&case.name, &case.scene_path, &case.golden_path, case.tolerance.clone(), Vec::new());
            result.status = Status::NotRun;
            each(&result, None)?;
            results.push(result);
        }
    }
    if let Some(why) = &stopped {
        for ((case, _), _) in runnable.iter().zip(&rendered).filter(|(_, done)| !**done) {
            let message = format!("not rendered: the rendering stopped: {why}");
            let result = CaseResult::error(
                &case.name,
                &case.scene_path,
                &case.golden_path,
                case.tolerance.clone(),
                vec![message],
            );
            each(&result, None)?;
            results.push(result);
        }
    }
    results.sort_by(|a, b| a.name.cmp(&b.name));
    Ok(RunReport {
        suite: suite.root.clone(),
        device,
        update: options.update,
        out_dir: options.out_dir.clone(),
        cases: results,
        time: start.elapsed(),
        stopped,
        interrupted,
    })
}

/// Artifacts of an earlier run would pass for this run's: remove those of this
/// suite's scenes (and nothing else) and its summary before writing any.
fn remove_old_artifacts(suite: &Suite, out_dir: &Path) -> Result<(), RegressError> {
    let names = suite.cases.iter().map(|c| &c.name).chain(suite.broken.iter().map(|b| &b.name));
    let stale = names.flat_map(|name| artifact_paths(out_dir, name)).chain([out_dir.join(SUMMARY_FILE)]);
    for path in stale {
        crate::output::remove_stale(&path).map_err(RegressError::Output)?;
    }
    Ok(())
}

/// `OUT/summary.txt`: the device, one line per scene, the totals.
pub const SUMMARY_FILE: &str = "summary.txt";

/// Writes `OUT/summary.txt` (atomically): the device, one line per scene, the
/// totals, and what stopped the rendering if something did.
pub fn write_summary(report: &RunReport) -> Result<PathBuf, OutputError> {
    let mut text = format!("bumpmap regress {} on {}\n", report.suite.display(), report.device.describe());
    for case in &report.cases {
        text += &case.line();
        text.push('\n');
    }
    text += &report.summary();
    text.push('\n');
    if let Some(why) = &report.stopped {
        text += &format!("the rendering stopped: {why}\n");
    }
    let path = report.out_dir.join(SUMMARY_FILE);
    crate::output::write_file(&path, text.as_bytes())?;
    Ok(path)
}

/// Compares one render with its golden, writes what `--update` asks for and the
/// artifacts of a failure. What cannot be done makes the scene an error naming it.
fn check(
    case: &Case,
    golden: &InEffect,
    actual: RgbaImage,
    device: &DeviceInfo,
    options: &RunOptions,
) -> (CaseResult, CaseImages) {
    let now = Record::of_scene(&case.scene, device);
    let mut result = CaseResult::new(case, actual.dimensions());
    result.golden_path = golden.path.clone();
    result.golden_source = golden.source;
    let mut images = CaseImages { actual, expected: None, diff: None, ignored: case.mask.clone() };
    let state = match compare(case, &golden.prior, &now, &mut result, &mut images) {
        Ok(state) => state,
        Err(e) => {
            result.fail_with(e.to_string());
            return (result, images);
        }
    };
    if let Some((reason, target)) = update::decide(options.update, state, golden.source) {
        let (path, source) = match target {
            Target::Shared => (case.golden_path.clone(), GoldenSource::SharedMadeHere),
            Target::Driver => (case.driver_golden_path(&device.driver_key), GoldenSource::Driver),
        };
        match golden::write_golden(&path, &images.actual, &now) {
            Ok(()) => {
                (result.golden_path, result.golden_source) = (path, source);
                result.status = Status::Written(reason);
            }
            Err(e) => result.fail_with(format!("{e} (the golden is unchanged)")),
        }
    } else if result.is_failure() {
        let (written, error) = write_artifacts(case, golden, &images, &now, &options.out_dir);
        result.artifacts = written;
        if let Some(e) = error {
            result.fail_with(e.to_string());
        }
    }
    (result, images)
}

/// Holds the render to the golden as it was: fills in the result's status,
/// failures, numbers and what the record says, and the images; returns the
/// golden's state for the update decision.
fn compare(
    case: &Case,
    prior: &Prior,
    now: &Record,
    result: &mut CaseResult,
    images: &mut CaseImages,
) -> Result<GoldenState, RegressError> {
    let golden = match prior {
        Prior::Missing => {
            result.status = Status::Missing;
            return Ok(GoldenState::Missing);
        }
        Prior::Unreadable(message) => {
            result.status = Status::Failed;
            result.failures.push(format!("the golden was unreadable: {message}"));
            return Ok(GoldenState::Unreadable);
        }
        Prior::Present(golden) => golden,
    };
    let record = describe_record(&golden.meta, now, result);
    images.expected = Some(golden.image.clone());
    if golden.image.dimensions() != images.actual.dimensions() {
        let ((w, h), (gw, gh)) = (images.actual.dimensions(), golden.image.dimensions());
        result.status = Status::Failed;
        result.failures.push(format!("the render is {w}x{h} but the golden is {gw}x{gh}"));
        return Ok(GoldenState::Present { passed: false, record, identical: false });
    }
    let t = &case.tolerance;
    let measured = t.compare(&golden.image, &images.actual, case.mask.as_ref())?;
    let verdict = t.check(&measured);
    result.failures = t.explain(&measured, &verdict);
    let r = measured.diff;
    result.comparison = Some(Comparison {
        mismatched: r.mismatched,
        compared: r.compared(),
        ignored: r.ignored,
        anti_aliased: r.anti_aliased,
        max_abs: r.max_abs,
        max_abs_matching: measured.max_abs_matching,
        mean_abs: r.mean_abs,
        allowed_mismatched: verdict.allowed_mismatched,
    });
    if !verdict.passed() {
        result.status = Status::Failed;
    }
    images.diff = r.diff_image;
    let identical = golden.image == images.actual && golden.meta == *now;
    Ok(GoldenState::Present { passed: verdict.passed(), record, identical })
}

/// The artifacts of a failure: the render as the golden `--update` would write,
/// the golden as it is, and the diff image; those written, and the error that
/// stopped the rest.
fn write_artifacts(
    case: &Case,
    golden: &InEffect,
    images: &CaseImages,
    now: &Record,
    out_dir: &Path,
) -> (Vec<PathBuf>, Option<OutputError>) {
    let [actual, expected, diff] = artifact_paths(out_dir, &case.name);
    let mut written = Vec::new();
    let result: Result<(), OutputError> = (|| {
        // Exactly the golden `--update` would write: accepting it is copying it.
        golden::write_golden(&actual, &images.actual, now)?;
        written.push(actual);
        if let Prior::Present(_) = golden.prior {
            let bytes = std::fs::read(&golden.path)
                .map_err(|e| OutputError { path: golden.path.clone(), message: format!("cannot read: {e}") })?;
            crate::output::write_file(&expected, &bytes)?;
            written.push(expected);
        }
        if let Some(image) = &images.diff {
            crate::png_io::write_rgba(&diff, image)?;
            written.push(diff);
        }
        Ok(())
    })();
    (written, result.err())
}

/// Records what the golden's record says against the scene and device now.
fn describe_record(then: &Record, now: &Record, result: &mut CaseResult) -> SceneRecord {
    let describe = |m: &Record| match (&m.device, &m.driver) {
        (Some(device), Some(driver)) => Some(format!("\"{}\"", crate::gpu::device_label(device, driver))),
        (Some(device), None) => Some(format!("\"{device}\"")),
        _ => None,
    };
    result.golden_device = describe(then);
    let Some(hash) = &then.scene_sha256 else {
        result.records_no_scene = true;
        return SceneRecord::NoScene;
    };
    if (then.device.as_ref(), then.driver.as_ref()) != (now.device.as_ref(), now.driver.as_ref()) {
        if let (Some(golden), Some(render)) = (describe(then), describe(now)) {
            result.device_changed = Some(DeviceChange { golden, render });
        }
    }
    if Some(hash) == now.scene_sha256.as_ref() {
        return SceneRecord::SameScene;
    }
    let keys = match (&then.scene, &now.scene) {
        (Some(old), Some(new)) => golden::scene_changes(old, new, 4),
        _ => Vec::new(),
    };
    result.scene_changed = Some(SceneChange { keys });
    SceneRecord::SceneChanged
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ci_is_set_unless_empty_false_or_zero() {
        for (value, ci) in [
            (None, false),
            (Some(""), false),
            (Some("false"), false),
            (Some("FALSE"), false),
            (Some("0"), false),
            (Some("true"), true),
            (Some("1"), true),
            (Some("yes"), true),
        ] {
            assert_eq!(is_ci(value), ci, "CI={value:?}");
        }
    }

    #[test]
    fn a_path_inside_the_suite_is_refused_even_before_it_exists() {
        let dir = tempfile::tempdir().unwrap();
        let suite = dir.path().join("suite");
        std::fs::create_dir(&suite).unwrap();
        let e = check_outside_suite(&suite, &suite.join("out/deeper"), "--out").unwrap_err().to_string();
        assert!(e.contains("out/deeper: --out is inside the suite"), "{e}");
        assert!(check_outside_suite(&suite, &suite.join("../suite/x"), "--out").is_err());
        assert!(check_outside_suite(&suite, &dir.path().join("regress-out"), "--out").is_ok());
        assert!(
            check_outside_suite(&suite, &dir.path().join("suite-out"), "--out").is_ok(),
            "a sibling with a common prefix"
        );
    }
}
