//! `regress --calibrate`: how much of a difference is the driver, and which
//! tolerance tells it from a real change.
//!
//! A suite's goldens are made on one driver and checked on another as soon as a CI
//! runner is not the laptop. Calibration renders every scene on every driver
//! available ([`render_scene_set`], one renderer per driver) and, per scene
//! ([`calibrate_scene`], pure):
//! - the cross-driver difference of each driver's render from the reference
//!   driver's: mismatched pixels at the scene's threshold, max and mean |Δ|, and
//!   how many of the differing pixels are *coverage* (one driver covers the pixel
//!   and the other does not: the silhouette, where the drivers' edge rules and
//!   sub-pixel grids differ) and how many *precision* (both cover it, and the
//!   shading differs: the drivers' arithmetic);
//! - the tightest tolerance that passes on every driver against the reference
//!   image (the shared golden, or the reference driver's render when there is
//!   none), tried at the scene's threshold and then at lower ones down to 0, which
//!   counts every differing pixel;
//! - whether that tolerance still fails small real changes on every driver: the
//!   light moved by 0.05 (eye x), `ka` raised by 0.01 (the orange-book model has
//!   no `ka`: its colour raised by 0.01), and a local defect of 4×4 pixels (what a
//!   budget of mismatched pixels, which the first two slip under when the
//!   threshold is 0, must not swallow). Of the thresholds whose tightest
//!   tolerance catches all three, the one that catches them by the widest
//!   margin ([`Candidate::margin`]) is proposed; when none does, the drivers that
//!   differ need their own goldens (`NAME.DRIVER.png`), and the scene keeps its
//!   tolerance.
//!
//! The tightest tolerance leaves no room for noise beyond what was measured: a
//! driver update that changes more pixels needs a new calibration (or a bound
//! set between the noise and the change, which the figures show).
//!
//! [`proposed_suite_file`] writes the proposals as a `regress.toml`, with the
//! figures as comments.

use super::golden::read_golden;
use super::suite::{Case, Suite};
use super::tolerance::{MaxMismatched, Tolerance};
use super::RegressError;
use crate::diff::{DiffError, IgnoreMask};
use crate::gpu::{list_devices, DeviceChoice, DeviceInfo};
use crate::render::{RenderError, Renderer, RendererOptions, Variant};
use crate::scene::{Scene, ShadingModel};
use image::RgbaImage;
use std::fmt::Write as _;

/// A small real change a tolerance must still catch.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RealChange {
    /// The light's position (a directional light's direction) moved by +0.05 in eye x.
    LightMoved,
    /// `shading.ka` raised by 0.01; for the orange-book model, which has no `ka`,
    /// every channel of `shading.color` raised by 0.01 (at most 1).
    AmbientRaised,
    /// A local defect: the 4×4 pixels at the image's centre turned black where
    /// they are light and white where they are dark, as a broken triangle or a
    /// seam would. The two scene changes are spread thinly over the image; this
    /// one is what a budget of mismatched pixels must not swallow.
    LocalDefect,
}

impl RealChange {
    /// Every real change, in the order [`Renders::changed`] holds them.
    pub const ALL: [RealChange; 3] = [RealChange::LightMoved, RealChange::AmbientRaised, RealChange::LocalDefect];

    /// Its short name, for tables: `light +0.05`, `ka +0.01`, `4x4 defect`.
    pub fn name(self) -> &'static str {
        match self {
            RealChange::LightMoved => "light +0.05",
            RealChange::AmbientRaised => "ka +0.01",
            RealChange::LocalDefect => "4x4 defect",
        }
    }

    /// `scene` with the change made; `None` for a change made to the image
    /// ([`RealChange::LocalDefect`], see [`local_defect`]).
    pub fn apply(self, scene: &Scene) -> Option<Scene> {
        use crate::scene::Light;
        let mut s = scene.clone();
        match self {
            RealChange::LightMoved => match &mut s.light {
                Light::Point { position } => position.x += 0.05,
                Light::Directional { direction } => direction.x += 0.05,
            },
            RealChange::AmbientRaised => match s.shading.model {
                ShadingModel::Ads => s.shading.ka = (s.shading.ka + 0.01).min(1.0),
                ShadingModel::OrangeBook => s.shading.color = (s.shading.color + 0.01).min(glam::DVec3::ONE),
            },
            RealChange::LocalDefect => return None,
        }
        Some(s)
    }
}

/// `image` with [`RealChange::LocalDefect`]: its centre 4×4 pixels (fewer in a
/// smaller image) black where their mean level is above 127, white elsewhere.
pub fn local_defect(image: &RgbaImage) -> RgbaImage {
    let mut out = image.clone();
    let (w, h) = image.dimensions();
    let (x0, y0) = (w.saturating_sub(4) / 2, h.saturating_sub(4) / 2);
    for y in y0..(y0 + 4).min(h) {
        for x in x0..(x0 + 4).min(w) {
            let p = out.get_pixel_mut(x, y);
            let light = (p[0] as u32 + p[1] as u32 + p[2] as u32) > 3 * 127;
            let v = if light { 0 } else { 255 };
            *p = image::Rgba([v, v, v, p[3]]);
        }
    }
    out
}

/// One driver's renders of one scene (RGBA, the alpha being coverage): the scene,
/// then each [`RealChange`] in order.
#[derive(Clone, Debug)]
pub struct Renders {
    /// The scene as it is.
    pub base: RgbaImage,
    /// The scene with each [`RealChange`], in [`RealChange::ALL`]'s order (the
    /// local defect made to `base`).
    pub changed: [RgbaImage; 3],
}

/// Calibrates `suite` on every driver available: the device `options` chooses is
/// the reference, and the first device of each other driver is compared with it.
pub fn calibrate(suite: &Suite, options: &RendererOptions) -> Result<Calibration, RegressError> {
    let listing = list_devices(&options.device).map_err(RenderError::Gpu)?;
    let reference = listing.chosen.map_err(RenderError::Gpu)?;
    let mut chosen = vec![reference];
    for d in &listing.devices {
        let key = &d.driver_key;
        if !chosen.iter().any(|&i| &listing.devices[i].driver_key == key) {
            chosen.push(d.index);
        }
    }
    let mut drivers = Vec::new();
    let mut renders = Vec::new();
    for index in chosen {
        let mut renderer = Renderer::new(&RendererOptions { device: DeviceChoice::Index(index), ..options.clone() })?;
        drivers.push(renderer.device_info().clone());
        renders.push(render_scene_set(suite, &mut renderer)?);
    }
    let mut scenes = Vec::with_capacity(suite.cases.len());
    for (i, case) in suite.cases.iter().enumerate() {
        let golden = read_golden(&case.golden_path)?;
        let per_driver: Vec<(&DeviceInfo, &Renders)> = drivers.iter().zip(&renders).map(|(d, r)| (d, &r[i])).collect();
        scenes.push(calibrate_scene(case, golden.as_ref().map(|g| &g.image), &per_driver)?);
    }
    Ok(Calibration { drivers, scenes })
}

/// Renders every scene of `suite` and its real changes on `renderer`, in suite
/// order, keeping the ring full.
pub fn render_scene_set(suite: &Suite, renderer: &mut Renderer) -> Result<Vec<Renders>, RenderError> {
    let [light, ambient, _] = RealChange::ALL;
    let scenes: Vec<[Scene; 3]> = suite
        .cases
        .iter()
        .map(|c| [c.scene.clone(), light.apply(&c.scene).expect("a scene"), ambient.apply(&c.scene).expect("a scene")])
        .collect();
    let frames = scenes.iter().flat_map(|three| three.iter().map(|s| (s, Variant::Convention(s.convention), ())));
    let mut images = Vec::with_capacity(scenes.len() * 3);
    renderer.stream(frames, |(), pixels| {
        images.push(pixels.to_image());
        Ok::<_, RenderError>(())
    })?;
    let mut images = images.into_iter();
    let mut out = Vec::with_capacity(scenes.len());
    while let (Some(base), Some(light), Some(ambient)) = (images.next(), images.next(), images.next()) {
        let defect = local_defect(&base);
        out.push(Renders { base, changed: [light, ambient, defect] });
    }
    Ok(out)
}

/// How one driver's render differs from the reference driver's.
#[derive(Clone, Debug, PartialEq)]
pub struct Difference {
    /// The driver's identity.
    pub driver: String,
    /// Pixels beyond the scene's threshold, anti-aliasing excused (pixelmatch's count).
    pub mismatched: u64,
    /// The largest level difference of any colour channel.
    pub max_abs: u8,
    /// The same over the precision pixels alone (the silhouette left out).
    pub max_abs_precision: u8,
    /// The mean level difference per colour channel.
    pub mean_abs: f64,
    /// Pixels whose colour differs at all.
    pub differing: u64,
    /// Of those, pixels that one driver covers and the other does not.
    pub coverage: u64,
    /// Of those, pixels both cover (or neither), shaded differently.
    pub precision: u64,
}

/// What a tolerance made of one render against the reference image.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Held {
    /// Pixels beyond the threshold, anti-aliasing excused (pixelmatch's count).
    pub mismatched: u64,
    /// The largest level difference over the pixels counted as matching.
    pub max_abs_matching: u8,
}

/// Whether a tolerance fails a real change on one driver, with the numbers.
#[derive(Clone, Debug, PartialEq)]
pub struct Catch {
    /// The driver's identity ([`DeviceInfo::driver_key`]): `llvmpipe`, `swiftshader`, …
    pub driver: String,
    /// The change made.
    pub change: RealChange,
    /// What the tolerance's threshold made of the changed render against that
    /// driver's reference image.
    pub held: Held,
    /// Whether the tolerance fails it: `held` is beyond either of its bounds.
    pub caught: bool,
}

/// The tightest tolerance at one threshold that passes every driver, and what it
/// makes of the real changes.
#[derive(Clone, Debug, PartialEq)]
pub struct Candidate {
    /// pixelmatch's threshold ([`Tolerance::threshold`]), in [0, 1].
    pub threshold: f64,
    /// The mismatched pixels it allows, as a count ([`Tolerance::max_mismatched`]).
    pub max_mismatched: u64,
    /// The largest level difference it allows in the matching pixels
    /// ([`Tolerance::max_abs`]).
    pub max_abs: u8,
    /// What it makes of each real change on each driver: driver by driver (the
    /// reference first), each in [`RealChange::ALL`]'s order.
    pub catches: Vec<Catch>,
}

impl Candidate {
    /// Whether it fails every real change on every driver.
    pub fn catches_all(&self) -> bool {
        self.catches.iter().all(|c| c.caught)
    }

    /// How far the real changes clear the bounds, the worst over every change and
    /// driver: each catch's `max(mismatched / (max_mismatched + 1), max_abs_matching
    /// / (max_abs + 1))`, at least 1 for a caught one (a bound of integers is
    /// cleared by one more). The larger, the further a change is from passing.
    pub fn margin(&self) -> f64 {
        self.catches.iter().map(|c| self.clearance(c)).fold(f64::INFINITY, f64::min)
    }

    fn clearance(&self, c: &Catch) -> f64 {
        let by_count = c.held.mismatched as f64 / (self.max_mismatched + 1) as f64;
        let by_abs = c.held.max_abs_matching as f64 / (self.max_abs as f64 + 1.0);
        by_count.max(by_abs)
    }

    /// The catch of `change` least caught: the driver where the change's numbers
    /// come closest to the bounds (a miss if there is one).
    pub fn weakest(&self, change: RealChange) -> Option<&Catch> {
        let clearance = |c: &&Catch| self.clearance(c);
        self.catches.iter().filter(|c| c.change == change).min_by(|a, b| clearance(a).total_cmp(&clearance(b)))
    }
}

/// What calibration proposes for a scene.
#[derive(Clone, Debug, PartialEq)]
pub enum Proposal {
    /// One tolerance for the shared golden, on every driver.
    Shared(Candidate),
    /// No tolerance on the shared golden both passes every driver and catches every
    /// change: these drivers need their own golden, and `tolerance` is held to it
    /// (the scene's own, its bounds lowered just enough to catch every change).
    DriverGoldens {
        /// The identities of the drivers whose render differs from the shared
        /// reference image (each needs its `NAME.DRIVER.png`).
        drivers: Vec<String>,
        /// The tolerance, each driver held to its own reference image.
        tolerance: Candidate,
    },
}

/// What the scene was held to.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum ReferenceImage {
    /// Its shared golden.
    Golden,
    /// The reference driver's render (the shared golden is missing, unreadable or of
    /// another size).
    Render,
}

/// One scene's calibration.
#[derive(Clone, Debug, PartialEq)]
pub struct SceneCalibration {
    /// The scene's name: its file stem.
    pub name: String,
    /// What it was held to: its shared golden or the reference driver's render.
    pub reference: ReferenceImage,
    /// Each other driver's render against the reference driver's.
    pub differences: Vec<Difference>,
    /// The tightest tolerance at each threshold tried, in the order tried.
    pub candidates: Vec<Candidate>,
    /// The tolerance (or driver goldens) calibration proposes.
    pub proposal: Proposal,
}

/// A whole suite's calibration: the drivers (the reference first) and each scene.
#[derive(Clone, Debug)]
pub struct Calibration {
    /// One device of each driver, the reference first.
    pub drivers: Vec<DeviceInfo>,
    /// Each scene's calibration, in suite order.
    pub scenes: Vec<SceneCalibration>,
}

/// The thresholds tried for a scene whose threshold is `own`: it, then each lower
/// one of 0.1, 0.05, 0.02 and 0 (which counts every pixel that differs at all).
pub fn thresholds(own: f64) -> Vec<f64> {
    let mut out = vec![own];
    out.extend([0.1, 0.05, 0.02, 0.0].into_iter().filter(|&t| t < own));
    out
}

fn opaque(image: &RgbaImage) -> RgbaImage {
    let mut image = image.clone();
    image.pixels_mut().for_each(|p| p[3] = 255);
    image
}

/// How `other` differs from `reference` (both RGBA renders with coverage alpha)
/// at `threshold`, with the differing pixels sorted into coverage and precision.
pub fn difference(
    driver: &str,
    reference: &RgbaImage,
    other: &RgbaImage,
    threshold: f64,
    mask: Option<&IgnoreMask>,
) -> Result<Difference, DiffError> {
    let tolerance = Tolerance { threshold, ..Tolerance::default() };
    let measured = tolerance.compare(&opaque(reference), &opaque(other), mask)?;
    let (mut differing, mut coverage) = (0, 0);
    let (mut max_abs, mut max_abs_precision) = (0u8, 0u8);
    let mut sum = 0u64;
    for (x, y, a) in reference.enumerate_pixels() {
        if mask.is_some_and(|m| m.is_ignored(x, y)) {
            continue;
        }
        let b = other.get_pixel(x, y);
        let d = (0..3).map(|c| a[c].abs_diff(b[c])).max().unwrap_or(0);
        sum += (0..3).map(|c| a[c].abs_diff(b[c]) as u64).sum::<u64>();
        max_abs = max_abs.max(d);
        if d > 0 {
            differing += 1;
            if (a[3] == 0) != (b[3] == 0) {
                coverage += 1;
            } else {
                max_abs_precision = max_abs_precision.max(d);
            }
        }
    }
    let compared = measured.diff.compared().max(1);
    Ok(Difference {
        driver: driver.to_owned(),
        mismatched: measured.diff.mismatched,
        max_abs,
        max_abs_precision,
        mean_abs: sum as f64 / (3 * compared) as f64,
        differing,
        coverage,
        precision: differing - coverage,
    })
}

/// What a tolerance at `threshold` makes of `image` against `reference`.
fn held(
    threshold: f64,
    reference: &RgbaImage,
    image: &RgbaImage,
    mask: Option<&IgnoreMask>,
) -> Result<Held, DiffError> {
    let measured = Tolerance { threshold, ..Tolerance::default() }.compare(reference, &opaque(image), mask)?;
    Ok(Held { mismatched: measured.diff.mismatched, max_abs_matching: measured.max_abs_matching })
}

/// Calibrates one scene from each driver's renders (the reference driver first)
/// and its shared golden, if there is a readable one of the scene's size.
pub fn calibrate_scene(
    case: &Case,
    golden: Option<&RgbaImage>,
    renders: &[(&DeviceInfo, &Renders)],
) -> Result<SceneCalibration, DiffError> {
    let mask = case.mask.as_ref();
    let base = &renders.first().expect("at least one driver").1.base;
    let fits = golden.filter(|g| g.dimensions() == base.dimensions());
    let (reference, kind) = match fits {
        Some(g) => (opaque(g), ReferenceImage::Golden),
        None => (opaque(base), ReferenceImage::Render),
    };
    let mut differences = Vec::new();
    for (device, r) in &renders[1..] {
        differences.push(difference(&device.driver_key, base, &r.base, case.tolerance.threshold, mask)?);
    }
    let shared: Vec<&RgbaImage> = renders.iter().map(|_| &reference).collect();
    let mut candidates = Vec::new();
    for threshold in thresholds(case.tolerance.threshold) {
        let mut tightest = Held { mismatched: 0, max_abs_matching: 0 };
        for (_, r) in renders {
            let h = held(threshold, &reference, &r.base, mask)?;
            tightest.mismatched = tightest.mismatched.max(h.mismatched);
            tightest.max_abs_matching = tightest.max_abs_matching.max(h.max_abs_matching);
        }
        candidates.push(candidate(threshold, tightest, &shared, renders, mask)?);
    }
    // The widest margin; among equals, the first tried (the scene's own threshold).
    let best = candidates.iter().filter(|c| c.catches_all()).fold(None::<&Candidate>, |best, c| match best {
        Some(b) if b.margin() >= c.margin() => Some(b),
        _ => Some(c),
    });
    let differ = renders.iter().any(|(_, r)| opaque(&r.base) != reference);
    let proposal = match best {
        Some(c) => Proposal::Shared(c.clone()),
        // Every driver renders the reference: a change no tolerance catches does not
        // show in this scene at all (the table says MISSED).
        None if !differ => Proposal::Shared(candidates[0].clone()),
        None => {
            // Each driver that differs is held to its own render; the others to the shared golden.
            let own: Vec<RgbaImage> = renders.iter().map(|(_, r)| opaque(&r.base)).collect();
            let references: Vec<&RgbaImage> =
                own.iter().map(|o| if *o == reference { &reference } else { o }).collect();
            let drivers = renders
                .iter()
                .zip(&own)
                .filter(|(_, o)| **o != reference)
                .map(|((d, _), _)| d.driver_key.clone())
                .collect();
            // The scene's own tolerance, tightened just enough to catch every change.
            let t = &case.tolerance;
            let allowed = t.max_mismatched.allowed(base.width() as u64 * base.height() as u64);
            let mut bounds = Held { mismatched: allowed, max_abs_matching: t.max_abs };
            let tolerance = loop {
                let c = candidate(t.threshold, bounds, &references, renders, mask)?;
                if c.catches_all() || bounds == (Held { mismatched: 0, max_abs_matching: 0 }) {
                    break c;
                }
                for missed in c.catches.iter().filter(|c| !c.caught) {
                    let h = missed.held;
                    if h.max_abs_matching > 0 {
                        bounds.max_abs_matching = bounds.max_abs_matching.min(h.max_abs_matching - 1);
                    } else if h.mismatched > 0 {
                        bounds.mismatched = bounds.mismatched.min(h.mismatched - 1);
                    } else {
                        bounds = Held { mismatched: 0, max_abs_matching: 0 };
                    }
                }
            };
            Proposal::DriverGoldens { drivers, tolerance }
        }
    };
    Ok(SceneCalibration { name: case.name.clone(), reference: kind, differences, candidates, proposal })
}

/// The tolerance at `threshold` with `bounds`, and what it makes of each driver's
/// real changes against that driver's reference image.
fn candidate(
    threshold: f64,
    bounds: Held,
    references: &[&RgbaImage],
    renders: &[(&DeviceInfo, &Renders)],
    mask: Option<&IgnoreMask>,
) -> Result<Candidate, DiffError> {
    let mut catches = Vec::new();
    for ((device, r), reference) in renders.iter().zip(references) {
        for (change, image) in RealChange::ALL.into_iter().zip(&r.changed) {
            let h = held(threshold, reference, image, mask)?;
            let caught = h.mismatched > bounds.mismatched || h.max_abs_matching > bounds.max_abs_matching;
            catches.push(Catch { driver: device.driver_key.clone(), change, held: h, caught });
        }
    }
    Ok(Candidate { threshold, max_mismatched: bounds.mismatched, max_abs: bounds.max_abs_matching, catches })
}

/// The cross-driver table: a row per scene and other driver with the difference,
/// then the tightest tolerance that passes on every driver and, for each real
/// change, whether it is caught (the weakest catch's numbers).
pub fn table(calibration: &Calibration) -> String {
    let mut rows = vec![[
        "scene".to_string(),
        "driver".into(),
        "mismatched".into(),
        "max |Δ| (precision)".into(),
        "mean |Δ|".into(),
        "differ (coverage + precision)".into(),
        "proposed tolerance".into(),
        RealChange::ALL[0].name().into(),
        RealChange::ALL[1].name().into(),
        RealChange::ALL[2].name().into(),
    ]];
    for scene in &calibration.scenes {
        let (proposal, catches) = match &scene.proposal {
            Proposal::Shared(c) => (
                format!(
                    "threshold {}, max_mismatched {}, max_abs {} (margin ×{:.1})",
                    c.threshold,
                    c.max_mismatched,
                    c.max_abs,
                    c.margin()
                ),
                RealChange::ALL.map(|change| c.weakest(change).map_or(String::new(), |w| describe_catch(c, w))),
            ),
            Proposal::DriverGoldens { drivers, tolerance: c } => (
                format!(
                    "own golden for {}; threshold {}, max_mismatched {}, max_abs {} (margin ×{:.1})",
                    drivers.join(", "),
                    c.threshold,
                    c.max_mismatched,
                    c.max_abs,
                    c.margin()
                ),
                RealChange::ALL.map(|change| c.weakest(change).map_or(String::new(), |w| describe_catch(c, w))),
            ),
        };
        let mut first = true;
        let none = [Difference {
            driver: "(one driver)".into(),
            mismatched: 0,
            max_abs: 0,
            max_abs_precision: 0,
            mean_abs: 0.0,
            differing: 0,
            coverage: 0,
            precision: 0,
        }];
        let differences = if scene.differences.is_empty() { &none[..] } else { &scene.differences[..] };
        for d in differences {
            let [a, b, c] = if first { catches.clone() } else { Default::default() };
            rows.push([
                if first { scene.name.clone() } else { String::new() },
                d.driver.clone(),
                d.mismatched.to_string(),
                format!("{} ({})", d.max_abs, d.max_abs_precision),
                format!("{:.3}", d.mean_abs),
                format!("{} ({} + {})", d.differing, d.coverage, d.precision),
                if first { proposal.clone() } else { String::new() },
                a,
                b,
                c,
            ]);
            first = false;
        }
    }
    let widths: Vec<usize> =
        (0..rows[0].len()).map(|i| rows.iter().map(|r| r[i].chars().count()).max().unwrap()).collect();
    let mut out = String::new();
    for row in &rows {
        let cells: Vec<String> = row.iter().zip(&widths).map(|(c, w)| format!("{c:<w$}")).collect();
        out += cells.join("  ").trim_end();
        out.push('\n');
    }
    out
}

/// `max_mismatched 0, max_abs 1: light +0.05 caught: |Δ| 16 > 1 (llvmpipe); …`:
/// the bounds, and each change's weakest catch.
fn describe_candidate(c: &Candidate) -> String {
    let catches: Vec<String> = RealChange::ALL
        .into_iter()
        .filter_map(|change| c.weakest(change).map(|w| format!("{} {}", change.name(), describe_catch(c, w))))
        .collect();
    format!("max_mismatched {}, max_abs {}: {}", c.max_mismatched, c.max_abs, catches.join("; "))
}

/// `caught: 5012 > 1043 px (swiftshader)`, `caught: |Δ| 5 > 1 (llvmpipe)` (the
/// bound it clears further), or `MISSED: 0 ≤ 1 px, |Δ| 3 ≤ 3 (llvmpipe)`.
fn describe_catch(candidate: &Candidate, c: &Catch) -> String {
    let (m, a) = (c.held.mismatched, c.held.max_abs_matching);
    let by_count = m as f64 / (candidate.max_mismatched + 1) as f64;
    let by_abs = a as f64 / (candidate.max_abs as f64 + 1.0);
    let why = if !c.caught {
        format!("MISSED: {m} ≤ {} px, |Δ| {a} ≤ {}", candidate.max_mismatched, candidate.max_abs)
    } else if by_count >= by_abs {
        format!("caught: {m} > {} px", candidate.max_mismatched)
    } else {
        format!("caught: |Δ| {a} > {}", candidate.max_abs)
    };
    format!("{why} ({})", c.driver)
}

/// The proposed `regress.toml`: the suite's `[defaults]`, then a `[scenes.NAME]`
/// table for each scene whose proposal is not the defaults, with the figures in
/// comments. Keys the scene file's own `[regress]` table sets are written as
/// comments to move there (the suite file may not set them too).
pub fn proposed_suite_file(calibration: &Calibration, suite: &Suite) -> String {
    let d = &suite.defaults;
    let drivers: Vec<String> = calibration.drivers.iter().map(DeviceInfo::describe).collect();
    let mut s = format!(
        "# Proposed by `bumpmap regress {} --calibrate`, on {}.\n# For each scene the tightest tolerance that passes \
         on every driver and still fails each real change on\n# every driver ({}). Review it, then replace the \
         suite's regress.toml.\n[defaults]\nthreshold = {}\nmax_mismatched = {}\nmax_abs = {}\n",
        suite.root.display(),
        drivers.join(" and "),
        RealChange::ALL.map(RealChange::name).join(", "),
        d.threshold,
        d.max_mismatched,
        d.max_abs
    );
    for (scene, case) in calibration.scenes.iter().zip(&suite.cases) {
        let mut lines: Vec<(&'static str, String)> = Vec::new();
        let mut notes = Vec::new();
        for diff in &scene.differences {
            notes.push(format!(
                "{} vs {}: {} mismatched at threshold {}, max |Δ| {} ({} in precision pixels), mean |Δ| {:.3}; {} \
                 pixels differ ({} coverage, {} precision)",
                diff.driver,
                calibration.drivers[0].driver_key,
                diff.mismatched,
                case.tolerance.threshold,
                diff.max_abs,
                diff.max_abs_precision,
                diff.mean_abs,
                diff.differing,
                diff.coverage,
                diff.precision
            ));
        }
        for other in &scene.candidates {
            let proposed = matches!(&scene.proposal, Proposal::Shared(c) if c == other);
            notes.push(format!(
                "tightest at threshold {}: {}{}",
                other.threshold,
                describe_candidate(other),
                if proposed { "  <- proposed" } else { "" }
            ));
        }
        let chosen = match &scene.proposal {
            Proposal::Shared(c) => c,
            Proposal::DriverGoldens { drivers, tolerance } => {
                let commands: Vec<String> = drivers
                    .iter()
                    .map(|d| format!("`bumpmap --device {d} regress {} --update changed`", suite.root.display()))
                    .collect();
                notes.push(format!(
                    "no tolerance on the shared golden passes every driver and catches every change: write the own \
                     golden of {} ({}), held to: {}  <- proposed",
                    drivers.join(", "),
                    commands.join(", "),
                    describe_candidate(tolerance)
                ));
                tolerance
            }
        };
        if chosen.threshold != d.threshold {
            lines.push(("threshold", chosen.threshold.to_string()));
        }
        if MaxMismatched::Count(chosen.max_mismatched) != d.max_mismatched {
            lines.push(("max_mismatched", chosen.max_mismatched.to_string()));
        }
        if chosen.max_abs != d.max_abs {
            lines.push(("max_abs", chosen.max_abs.to_string()));
        }
        if let Some(mask) = &case.tolerance.ignore_mask {
            let relative = mask.strip_prefix(&suite.root).unwrap_or(mask);
            lines.push(("ignore_mask", format!("\"{}\"", relative.display())));
        }
        let (own, listed): (Vec<_>, Vec<_>) = lines.into_iter().partition(|(k, _)| case.own_tolerance_keys.contains(k));
        if listed.is_empty() && own.is_empty() && notes.is_empty() {
            continue;
        }
        let _ = write!(s, "\n[scenes.{}]\n", scene.name);
        for note in notes {
            let _ = writeln!(s, "# {note}");
        }
        for (key, value) in own {
            let _ =
                writeln!(s, "# {key} = {value}   (set in {}.toml's own [regress] table: change it there)", scene.name);
        }
        for (key, value) in listed {
            let _ = writeln!(s, "{key} = {value}");
        }
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use image::Rgba;

    const SCENE: &str = "width = 8\nheight = 6\n[mesh]\nshape = \"plane\"\n[light]\nposition = [1.0, 1.0, 2.0]\n\
                         [bump]\npattern = \"none\"\n[shading]\nmodel = \"ads\"\n";

    fn device(key: &str) -> DeviceInfo {
        DeviceInfo { driver_key: key.into(), ..crate::png_io::record::tests::device() }
    }

    /// A suite of one scene `a` (8×6) with `regress` in its own table.
    fn suite(regress: &str) -> (tempfile::TempDir, Suite) {
        let dir = tempfile::tempdir().unwrap();
        std::fs::write(dir.path().join("a.toml"), format!("{SCENE}{regress}")).unwrap();
        let suite = Suite::load(dir.path()).unwrap();
        (dir, suite)
    }

    /// An 8×6 render: covered (alpha 255) but for column 0, every colour `level`.
    fn render(level: u8) -> RgbaImage {
        RgbaImage::from_fn(8, 6, |x, _| if x == 0 { Rgba([0, 0, 0, 0]) } else { Rgba([level, level, level, 255]) })
    }

    fn with(mut image: RgbaImage, changes: &[(u32, u32, [u8; 4])]) -> RgbaImage {
        for &(x, y, p) in changes {
            image.put_pixel(x, y, Rgba(p));
        }
        image
    }

    /// Renders whose light change brightens every covered pixel by `light` levels
    /// and whose ka change by `ambient`.
    fn renders(base: RgbaImage, light: u8, ambient: u8) -> Renders {
        let brighter = |by: u8| {
            let mut image = base.clone();
            image.pixels_mut().filter(|p| p[3] > 0).for_each(|p| (0..3).for_each(|c| p[c] = p[c].saturating_add(by)));
            image
        };
        let defect = local_defect(&base);
        Renders { changed: [brighter(light), brighter(ambient), defect], base }
    }

    #[test]
    fn the_real_changes_move_the_light_raise_ka_or_the_colour_and_deface_the_centre() {
        let s = Scene::parse(SCENE, "a", &[]).unwrap();
        let moved = RealChange::LightMoved.apply(&s).unwrap();
        assert_eq!(moved.light, crate::scene::Light::Point { position: glam::DVec3::new(1.05, 1.0, 2.0) });
        assert_eq!(RealChange::AmbientRaised.apply(&s).unwrap().shading.ka, s.shading.ka + 0.01);
        let ob = Scene::parse(&SCENE.replace("\"ads\"", "\"orange-book\""), "a", &[]).unwrap();
        let raised = RealChange::AmbientRaised.apply(&ob).unwrap();
        assert_eq!(raised.shading.color, ob.shading.color + 0.01, "orange-book has no ka: its colour");
        assert!(RealChange::LocalDefect.apply(&s).is_none(), "a change of the image, not of the scene");
        let image = render(200);
        let defect = local_defect(&image);
        let changed: Vec<(u32, u32)> = image
            .enumerate_pixels()
            .filter(|(x, y, p)| defect.get_pixel(*x, *y) != *p)
            .map(|(x, y, _)| (x, y))
            .collect();
        assert_eq!(changed.len(), 16);
        assert!(changed.iter().all(|&(x, y)| (2..6).contains(&x) && (1..5).contains(&y)), "{changed:?}");
        assert_eq!(defect.get_pixel(3, 2).0, [0, 0, 0, 255], "a light pixel turns black, its coverage kept");
        assert_eq!(local_defect(&render(20)).get_pixel(3, 2).0, [255, 255, 255, 255]);
        assert_eq!(local_defect(&RgbaImage::new(2, 1)).get_pixel(1, 0).0, [255, 255, 255, 0], "a tiny image");
    }

    #[test]
    fn differing_pixels_are_coverage_where_one_driver_covers_and_the_other_not_and_precision_elsewhere() {
        let a = render(100);
        // Two pixels one level off, one 90 levels off (beyond the threshold), and one
        // edge pixel covered by b only.
        let b = with(
            a.clone(),
            &[
                (1, 1, [101, 100, 100, 255]),
                (2, 1, [100, 99, 100, 255]),
                (5, 5, [190, 190, 190, 255]),
                (0, 3, [60, 60, 60, 255]),
            ],
        );
        let d = difference("b", &a, &b, 0.1, None).unwrap();
        assert_eq!((d.differing, d.coverage, d.precision), (4, 1, 3));
        // pixelmatch excuses the edge pixel as anti-aliasing; the 90 levels are beyond the threshold.
        assert_eq!((d.mismatched, d.max_abs, d.max_abs_precision), (1, 90, 90));
        assert!((d.mean_abs - (1.0 + 1.0 + 270.0 + 180.0) / (3.0 * 48.0)).abs() < 1e-12, "{}", d.mean_abs);
        let masked = IgnoreMask::from_fn(8, 6, |x, y| (x, y) == (0, 3));
        let d = difference("b", &a, &b, 0.1, Some(&masked)).unwrap();
        assert_eq!((d.differing, d.coverage), (3, 0), "a masked pixel is not counted");
        let edge = with(a.clone(), &[(0, 3, [60, 60, 60, 255]), (1, 1, [101, 100, 100, 255])]);
        let d = difference("b", &a, &edge, 0.1, None).unwrap();
        assert_eq!((d.max_abs, d.max_abs_precision), (60, 1), "the silhouette's 60 levels are coverage");
    }

    #[test]
    fn the_tightest_tolerance_passes_every_driver_and_the_widest_margin_that_catches_every_change_is_proposed() {
        let (_dir, suite) = suite("");
        let case = &suite.cases[0];
        let (l, s) = (device("llvmpipe"), device("swiftshader"));
        let golden = render(100);
        // SwiftShader: 20 pixels a level off (within the threshold) and one 60 off.
        let mut off: Vec<(u32, u32, [u8; 4])> = (0..20).map(|i| (1 + i % 7, i / 7, [101, 100, 100, 255])).collect();
        off.push((7, 5, [160, 160, 160, 255]));
        let theirs = with(golden.clone(), &off);
        let (lr, sr) = (renders(golden.clone(), 9, 2), renders(theirs, 9, 2));
        let c = calibrate_scene(case, Some(&golden), &[(&l, &lr), (&s, &sr)]).unwrap();
        assert_eq!(c.reference, ReferenceImage::Golden);
        assert_eq!(c.differences.len(), 1);
        assert_eq!((c.differences[0].differing, c.differences[0].coverage, c.differences[0].mismatched), (21, 0, 1));
        let thresholds: Vec<f64> = c.candidates.iter().map(|c| c.threshold).collect();
        assert_eq!(thresholds, [0.1, 0.05, 0.02, 0.0]);
        // At 0.1: one pixel beyond it, a level within it: (1, 1). The light (9 levels)
        // and ka (2 levels) clear max_abs 1, the defect (16 pixels) clears 1 pixel.
        let at = &c.candidates[0];
        assert_eq!((at.max_mismatched, at.max_abs), (1, 1));
        assert!(at.catches_all(), "{:?}", at.catches);
        assert_eq!(at.margin(), 1.0, "ka's 2 levels against max_abs 1: 2 / (1 + 1)");
        // At 0: every differing pixel counts (21), and the defect's 16 slip under it.
        let zero = &c.candidates[3];
        assert_eq!(zero.max_mismatched, 21);
        assert!(!zero.catches_all());
        let missed = zero.weakest(RealChange::LocalDefect).unwrap();
        assert!(!missed.caught && missed.held.mismatched == 16, "{missed:?}");
        let Proposal::Shared(p) = &c.proposal else { panic!("{:?}", c.proposal) };
        assert_eq!(p.threshold, 0.1);
        assert!(table(&Calibration { drivers: vec![l.clone(), s.clone()], scenes: vec![c.clone()] }).contains(
            "threshold 0.1, max_mismatched 1, max_abs 1 (margin ×1.0)  caught: |Δ| 9 > 1 (llvmpipe)  caught: |Δ| 2 > 1 (llvmpipe)  caught: 16 > 1 px (llvmpipe)"
        ));
    }

    #[test]
    fn where_no_shared_tolerance_catches_every_change_the_differing_driver_gets_its_own_golden() {
        let (_dir, suite) = suite("");
        let case = &suite.cases[0];
        let (l, s) = (device("llvmpipe"), device("swiftshader"));
        let golden = render(100);
        // SwiftShader 3 levels off everywhere, more than ka's 2 levels: no shared
        // tolerance both passes it and fails ka. Against its own render, max_abs 2
        // would let ka through: lowered to 1.
        let (lr, sr) = (renders(golden.clone(), 9, 2), renders(render(103), 9, 2));
        let c = calibrate_scene(case, Some(&golden), &[(&l, &lr), (&s, &sr)]).unwrap();
        let Proposal::DriverGoldens { drivers, tolerance } = &c.proposal else { panic!("{:?}", c.proposal) };
        assert_eq!(drivers, &["swiftshader"]);
        assert_eq!((tolerance.threshold, tolerance.max_mismatched, tolerance.max_abs), (0.1, 0, 1));
        assert!(tolerance.catches_all(), "{:?}", tolerance.catches);
        // No golden: the reference driver's render is the reference.
        let c = calibrate_scene(case, None, &[(&l, &lr), (&s, &sr)]).unwrap();
        assert_eq!(c.reference, ReferenceImage::Render);
        assert!(matches!(c.proposal, Proposal::DriverGoldens { .. }));
    }

    #[test]
    fn the_proposed_suite_file_reads_back_as_the_proposal_and_leaves_a_scenes_own_keys_to_it() {
        // One pixel a level off on SwiftShader; the changes brighten all 42 covered
        // pixels, so counting every differing pixel (threshold 0, 1 allowed) clears
        // them widest (42 / 2) and is proposed.
        let (l, s) = (device("llvmpipe"), device("swiftshader"));
        let golden = render(100);
        let theirs = with(golden.clone(), &[(3, 3, [101, 100, 100, 255])]);
        let own_table = "[regress]\nmax_abs = 2\n";
        for own in ["", own_table] {
            let (dir, suite) = suite(own);
            let per_driver = [(&l, &renders(golden.clone(), 9, 2)), (&s, &renders(theirs.clone(), 9, 2))];
            let c = calibrate_scene(&suite.cases[0], Some(&golden), &per_driver).unwrap();
            let text =
                proposed_suite_file(&Calibration { drivers: vec![l.clone(), s.clone()], scenes: vec![c] }, &suite);
            let listed = if own.is_empty() {
                "threshold = 0\nmax_mismatched = 1\nmax_abs = 0\n"
            } else {
                "# max_abs = 0   (set in a.toml's own [regress] table: change it there)\nthreshold = 0\nmax_mismatched = 1\n"
            };
            assert!(text.contains("\n[scenes.a]\n") && text.ends_with(listed), "{text}");
            let says = "# swiftshader vs llvmpipe: 0 mismatched at threshold 0.1, max |Δ| 1 (1 in precision pixels), \
                        mean |Δ| 0.007; 1 pixels differ (0 coverage, 1 precision)\n";
            assert!(text.contains(says), "{text}");
            assert!(text.contains("# tightest at threshold 0.1: max_mismatched 0, max_abs 1: light +0.05 caught: |Δ| 9 > 1 (llvmpipe); ka +0.01 caught: |Δ| 2 > 1 (llvmpipe); 4x4 defect caught: 16 > 0 px (llvmpipe)\n"), "{text}");
            // The strict reader takes it, and it makes the proposal (the scene's own key kept).
            std::fs::write(dir.path().join("regress.toml"), &text).unwrap();
            let back = Suite::load(dir.path()).unwrap();
            assert_eq!(back.defaults, Tolerance::default());
            let t = &back.cases[0].tolerance;
            let max_abs = if own.is_empty() { 0 } else { 2 };
            assert_eq!((t.threshold, t.max_mismatched, t.max_abs), (0.0, MaxMismatched::Count(1), max_abs), "{text}");
        }
    }
}
