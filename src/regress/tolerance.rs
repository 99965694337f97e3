//! Tolerances: how far a render may be from its golden and still pass, read strictly
//! from a scene file's `[regress]` table and from the suite file `regress.toml`.
//!
//! Why these four keys: pixelmatch's threshold and a mismatched-pixel budget are
//! what users of pixelmatch, Playwright and jest-image-snapshot already tune; a
//! bound on the largest absolute level difference catches what pixelmatch lets
//! through by design (a shading drift below its threshold, spread over the whole
//! image); an ignore mask takes out a region that is allowed to change.
//!
//! Where a key may be set, from weakest to strongest: the built-in default, the
//! suite file's `[defaults]`, and then one per-scene place: the scene file's own
//! `[regress]` table or the suite file's `[scenes.NAME]` table. A key set in both
//! per-scene places is an error naming both lines, so that no one has to remember
//! which one wins.
//!
//! Both files are read by the scenes' strict reader (`scene::reader`), so their
//! errors are the scenes' (a [`SceneError`] naming the file, line and dotted key,
//! with the same "did you mean").

use super::RegressError;
use crate::diff::{DiffError, DiffOptions, DiffResult, IgnoreMask, PixelClass};
use crate::scene::reader::{self, did_you_mean, Entry, Reader};
use crate::scene::schema::{always, Integer, Key, NumRange, Number, Other, Table};
use crate::scene::SceneError;
use image::RgbaImage;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use toml_edit::Item;

/// The suite file's name, in the suite folder.
pub const SUITE_FILE: &str = "regress.toml";

/// The keys of a tolerance table, with the built-in defaults.
pub mod keys {
    use super::*;
    /// `threshold`: pixelmatch's colour distance up to which two pixels match, in [0, 1].
    pub const THRESHOLD: Number =
        Number { name: "threshold", default: Some(0.1), range: NumRange::UNIT, note: Some("black vs white is 1") };
    /// `max_mismatched`: pixels allowed beyond the threshold, a count or a percentage.
    pub const MAX_MISMATCHED: Other = Other {
        name: "max_mismatched",
        expects:
            "a count of pixels (an integer, e.g. 12) or a percentage of the compared pixels (a string, e.g. \"0.05%\")",
    };
    /// `max_abs`: the largest 8-bit channel difference allowed where pixels match.
    pub const MAX_ABS: Integer =
        Integer { name: "max_abs", default: Some(2), min: 0, max: 255, note: Some("8-bit levels") };
    /// `ignore_mask`: a PNG whose visible, non-black pixels are left out of every count.
    pub const IGNORE_MASK: Other =
        Other { name: "ignore_mask", expects: "the path of a PNG, relative to the suite folder" };
}

/// What a tolerance table takes: `[regress]` in a scene file, `[defaults]` and
/// `[scenes.NAME]` in the suite file.
pub const TOLERANCE: Table = Table {
    name: "regress",
    variant: None,
    keys: &[
        always(Key::Number(&keys::THRESHOLD)),
        always(Key::Other(&keys::MAX_MISMATCHED)),
        always(Key::Integer(&keys::MAX_ABS)),
        always(Key::Other(&keys::IGNORE_MASK)),
    ],
    ordered: &[],
};

const DEFAULTS: Other = Other { name: "defaults", expects: "a table [defaults] of tolerances" };
const SCENES: Other = Other { name: "scenes", expects: "tables [scenes.NAME], one per scene" };

/// The top level of the suite file.
const SUITE: Table = Table {
    name: "",
    variant: None,
    keys: &[always(Key::Other(&DEFAULTS)), always(Key::Other(&SCENES))],
    ordered: &[],
};

/// The largest number of mismatched pixels a scene may have.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum MaxMismatched {
    /// A number of pixels (`max_mismatched = 12`).
    Count(u64),
    /// A percentage of the compared pixels (`max_mismatched = "0.05%"`), those the
    /// ignore mask leaves.
    Percent(f64),
}

impl MaxMismatched {
    /// The largest count allowed among `compared` pixels: the count, or
    /// ⌊compared × percent / 100⌋.
    pub fn allowed(&self, compared: u64) -> u64 {
        match *self {
            MaxMismatched::Count(n) => n,
            MaxMismatched::Percent(p) => (compared as f64 * p / 100.0).floor() as u64,
        }
    }
}

impl std::fmt::Display for MaxMismatched {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            MaxMismatched::Count(n) => write!(f, "{n}"),
            MaxMismatched::Percent(p) => write!(f, "\"{p}%\""),
        }
    }
}

/// How far one scene's render may be from its golden: at most `max_mismatched`
/// pixels beyond pixelmatch's `threshold`, and every other compared pixel within
/// `max_abs` levels.
#[derive(Clone, Debug, PartialEq)]
pub struct Tolerance {
    /// pixelmatch's threshold: the largest OKLab HyAB distance at which two pixels
    /// still match, in [0, 1] (black vs white is 1). Default 0.1, pixelmatch's own.
    pub threshold: f64,
    /// The mismatched pixels allowed (beyond the threshold and not excused as
    /// anti-aliasing). Default 0.
    pub max_mismatched: MaxMismatched,
    /// The largest absolute difference, in 8-bit levels of any channel, allowed in
    /// the pixels that pixelmatch counts as matching: it catches a change spread
    /// thinly over the image, which the threshold lets through. Default 2.
    pub max_abs: u8,
    /// A mask PNG (the scene's size): pixels where it is visible and not black are
    /// left out of every count. Default none.
    pub ignore_mask: Option<PathBuf>,
}

impl Default for Tolerance {
    fn default() -> Self {
        Tolerance {
            threshold: keys::THRESHOLD.default.expect("a default threshold"),
            max_mismatched: MaxMismatched::Count(0),
            max_abs: keys::MAX_ABS.default.expect("a default max_abs") as u8,
            ignore_mask: None,
        }
    }
}

/// A comparison's numbers that a tolerance holds.
#[derive(Clone, Debug, PartialEq)]
pub struct Measured {
    /// pixelmatch's result, with its diff image.
    pub diff: DiffResult,
    /// The largest level difference over the pixels counted as matching.
    pub max_abs_matching: u8,
}

/// What a comparison made of one tolerance.
#[derive(Clone, Debug, PartialEq)]
pub struct Verdict {
    /// Mismatched pixels allowed, as a count of the compared pixels.
    pub allowed_mismatched: u64,
    /// Whether `mismatched ≤ allowed_mismatched`.
    pub mismatched_ok: bool,
    /// Whether `max_abs_matching ≤ tolerance.max_abs`.
    pub abs_ok: bool,
}

impl Verdict {
    /// Whether both bounds held.
    pub fn passed(&self) -> bool {
        self.mismatched_ok && self.abs_ok
    }
}

impl Tolerance {
    /// The diff options this tolerance compares with: pixelmatch's defaults but the
    /// threshold, a diff image (for the artifacts and the report) and the pixels'
    /// classes (for [`Measured::max_abs_matching`]).
    pub fn diff_options(&self) -> DiffOptions {
        DiffOptions { threshold: self.threshold, diff_image: true, classify: true, ..DiffOptions::default() }
    }

    /// Compares `actual` with `expected` (same size) as pixelmatch does.
    pub fn compare(
        &self,
        expected: &RgbaImage,
        actual: &RgbaImage,
        mask: Option<&IgnoreMask>,
    ) -> Result<Measured, DiffError> {
        let diff = crate::diff::diff(expected, actual, &self.diff_options(), mask)?;
        let classes = diff.classes.as_deref().expect("asked for");
        let max_abs_matching = max_abs_matching(expected, actual, classes);
        Ok(Measured { diff, max_abs_matching })
    }

    /// Holds a comparison to this tolerance.
    pub fn check(&self, m: &Measured) -> Verdict {
        let allowed_mismatched = self.max_mismatched.allowed(m.diff.compared());
        Verdict {
            allowed_mismatched,
            mismatched_ok: m.diff.mismatched <= allowed_mismatched,
            abs_ok: m.max_abs_matching <= self.max_abs,
        }
    }

    /// What failed and by how much, e.g. `312 pixels mismatched (0.12%), allowed 0
    /// (threshold 0.1)` and `max |Δ| 14 levels within the threshold, allowed 2`:
    /// the failed parts only.
    pub fn explain(&self, m: &Measured, v: &Verdict) -> Vec<String> {
        let r = &m.diff;
        let mut out = Vec::new();
        if !v.mismatched_ok {
            let allowed = match self.max_mismatched {
                MaxMismatched::Count(n) => n.to_string(),
                MaxMismatched::Percent(p) => format!("{p}% ({} pixels)", v.allowed_mismatched),
            };
            out.push(format!(
                "{} pixels mismatched ({}), allowed {allowed} (threshold {})",
                r.mismatched,
                percent(r.mismatched, r.compared()),
                self.threshold
            ));
        }
        if !v.abs_ok {
            out.push(format!("max |Δ| {} levels within the threshold, allowed {}", m.max_abs_matching, self.max_abs));
        }
        out
    }
}

/// The largest difference of any channel over the pixels pixelmatch counts as
/// matching: those within the threshold (not mismatched, not excused as
/// anti-aliasing, not ignored), as `classes` ([`DiffResult::classes`]) says.
pub fn max_abs_matching(a: &RgbaImage, b: &RgbaImage, classes: &[PixelClass]) -> u8 {
    let mut max = 0u8;
    for ((pa, pb), _) in a.pixels().zip(b.pixels()).zip(classes).filter(|(_, &c)| c == PixelClass::Within) {
        for c in 0..4 {
            max = max.max(pa[c].abs_diff(pb[c]));
        }
    }
    max
}

/// `n / of` as a percentage with two decimals, `0.12%` (and `<0.01%` rather than a
/// misleading `0.00%`).
pub fn percent(n: u64, of: u64) -> String {
    let p = if of == 0 { 0.0 } else { 100.0 * n as f64 / of as f64 };
    if n > 0 && p < 0.005 {
        "<0.01%".into()
    } else {
        format!("{p:.2}%")
    }
}

/// One table of tolerance keys as written, each value with where it was set.
#[derive(Clone, Debug, Default)]
pub(crate) struct Layer {
    threshold: Option<(f64, String)>,
    max_mismatched: Option<(MaxMismatched, String)>,
    max_abs: Option<(u8, String)>,
    /// Relative to the suite folder, as written.
    ignore_mask: Option<(PathBuf, String)>,
}

impl Layer {
    /// The keys it sets.
    pub(crate) fn keys(&self) -> Vec<&'static str> {
        self.places().into_iter().map(|(key, _)| key).collect()
    }

    /// Where each key that is set was set: (key, `file:line`).
    fn places(&self) -> Vec<(&'static str, &str)> {
        let mut out = Vec::new();
        if let Some((_, at)) = &self.threshold {
            out.push(("threshold", at.as_str()));
        }
        if let Some((_, at)) = &self.max_mismatched {
            out.push(("max_mismatched", at.as_str()));
        }
        if let Some((_, at)) = &self.max_abs {
            out.push(("max_abs", at.as_str()));
        }
        if let Some((_, at)) = &self.ignore_mask {
            out.push(("ignore_mask", at.as_str()));
        }
        out
    }

    /// `self` over `base`, key by key.
    fn over(&self, base: &Layer) -> Layer {
        Layer {
            threshold: self.threshold.clone().or_else(|| base.threshold.clone()),
            max_mismatched: self.max_mismatched.clone().or_else(|| base.max_mismatched.clone()),
            max_abs: self.max_abs.clone().or_else(|| base.max_abs.clone()),
            ignore_mask: self.ignore_mask.clone().or_else(|| base.ignore_mask.clone()),
        }
    }

    /// The tolerance these keys make over the built-in defaults, with the mask's path
    /// joined to the suite folder and where it was set.
    fn resolve(&self, suite: &Path) -> (Tolerance, Option<String>) {
        let d = Tolerance::default();
        let tolerance = Tolerance {
            threshold: self.threshold.as_ref().map_or(d.threshold, |(v, _)| *v),
            max_mismatched: self.max_mismatched.as_ref().map_or(d.max_mismatched, |(v, _)| *v),
            max_abs: self.max_abs.as_ref().map_or(d.max_abs, |(v, _)| *v),
            ignore_mask: self.ignore_mask.as_ref().map(|(p, _)| suite.join(p)),
        };
        (tolerance, self.ignore_mask.as_ref().map(|(_, at)| at.clone()))
    }
}

/// The suite file, `SUITE/regress.toml`: `[defaults]` and `[scenes.NAME]` tables.
#[derive(Debug, Default)]
pub(crate) struct SuiteFile {
    defaults: Layer,
    /// Per scene: its keys and where its table starts.
    scenes: BTreeMap<String, (Layer, String)>,
}

impl SuiteFile {
    /// Reads `path`, if it exists (a suite without one is valid).
    pub(crate) fn load(path: &Path) -> Result<SuiteFile, RegressError> {
        let text = match std::fs::read_to_string(path) {
            Ok(text) => text,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(SuiteFile::default()),
            Err(e) => {
                return Err(RegressError::Suite { path: path.to_path_buf(), message: format!("cannot read: {e}") })
            }
        };
        SuiteFile::parse(&text, &path.display().to_string())
    }

    pub(crate) fn parse(text: &str, origin: &str) -> Result<SuiteFile, RegressError> {
        let doc = reader::document(text, origin)?;
        let says = format!("{SUITE_FILE} takes the tables [defaults] and [scenes.NAME]");
        let mut r = Reader::new("", &SUITE, reader::entries(doc.as_table(), text, origin), origin).says(says, vec![]);
        let mut file = SuiteFile::default();
        if let Some(item) = r.item(&DEFAULTS) {
            let at = r.at(DEFAULTS.name).unwrap_or(origin).to_owned();
            file.defaults = read_layer(Entry { item, at, line: 0 }, text, origin, "defaults")?;
        }
        if let Some(item) = r.item(&SCENES) {
            let table = item.as_table_like().ok_or_else(|| r.expected(&SCENES, &item))?;
            for (name, entry) in reader::entries(table, text, origin) {
                let at = entry.at.clone();
                file.scenes.insert(name.clone(), (read_layer(entry, text, origin, &format!("scenes.{name}"))?, at));
            }
        }
        r.finish()?;
        Ok(file)
    }

    /// Errors on a `[scenes.NAME]` that names no scene of the suite (a typo, or a
    /// scene that was renamed), listing the scenes.
    pub(crate) fn check_names<'a>(&self, names: impl IntoIterator<Item = &'a str> + Clone) -> Result<(), RegressError> {
        for (name, (_, at)) in &self.scenes {
            if !names.clone().into_iter().any(|n| n == name) {
                let hint = did_you_mean(name, "scenes.", names.clone());
                let list: Vec<&str> = names.clone().into_iter().collect();
                return Err(SceneError::Key {
                    at: at.clone(),
                    key: format!("scenes.{name}"),
                    message: format!(
                        "[scenes.{name}] names no scene of the suite (no {name}.toml){hint}; the scenes are {}",
                        list.join(", ")
                    ),
                }
                .into());
            }
        }
        Ok(())
    }

    /// The tolerance `[defaults]` makes over the built-in defaults: what a scene
    /// with no table of its own is held to.
    pub(crate) fn defaults(&self, suite: &Path) -> Tolerance {
        self.defaults.resolve(suite).0
    }

    /// The tolerance of scene `name`, whose own `[regress]` table (if any) is
    /// `own`, and where its mask was set.
    pub(crate) fn tolerance(
        &self,
        name: &str,
        own: &Layer,
        suite: &Path,
    ) -> Result<(Tolerance, Option<String>), RegressError> {
        let listed = self.scenes.get(name).map(|(l, _)| l.clone()).unwrap_or_default();
        for (key, here) in own.places() {
            if let Some((_, there)) = listed.places().into_iter().find(|(k, _)| *k == key) {
                return Err(SceneError::Key {
                    at: here.to_owned(),
                    key: format!("regress.{key}"),
                    message: format!("regress.{key} is also set at {there} (scenes.{name}.{key}); set it in one place"),
                }
                .into());
            }
        }
        Ok(own.over(&listed).over(&self.defaults).resolve(suite))
    }
}

/// Reads a scene file's `[regress]` item (as the scene parser handed it over).
pub(crate) fn read_scene_table(item: &Item, text: &str, origin: &str) -> Result<Layer, RegressError> {
    read_layer(Entry::new(None, item, text, origin), text, origin, "regress")
}

/// Reads one tolerance table, `path` being its dotted name in messages
/// (`regress`, `defaults`, `scenes.torus`).
fn read_layer(entry: Entry, text: &str, origin: &str, path: &str) -> Result<Layer, RegressError> {
    let table = entry.item.as_table_like().ok_or_else(|| SceneError::Key {
        at: entry.at.clone(),
        key: path.to_owned(),
        message: format!(
            "{path} = {}: expected a table [{path}] of {}",
            reader::show(&entry.item),
            TOLERANCE.names().join(", ")
        ),
    })?;
    let mut r = Reader::new(path, &TOLERANCE, reader::entries(table, text, origin), origin);
    let at = |r: &Reader, key: &str| r.at(key).unwrap_or(origin).to_owned();
    let threshold = r.optional_number(&keys::THRESHOLD)?.map(|v| (v, at(&r, keys::THRESHOLD.name)));
    let max_mismatched = match r.item(&keys::MAX_MISMATCHED) {
        None => None,
        Some(item) => Some((max_mismatched(&r, &item)?, at(&r, keys::MAX_MISMATCHED.name))),
    };
    let max_abs = r.optional_integer(&keys::MAX_ABS)?.map(|n| (n as u8, at(&r, keys::MAX_ABS.name)));
    let ignore_mask = match r.item(&keys::IGNORE_MASK) {
        None => None,
        Some(item) => {
            let s = item.as_str().filter(|s| !s.trim().is_empty());
            let s = s.ok_or_else(|| r.expected(&keys::IGNORE_MASK, &item))?;
            Some((PathBuf::from(s), at(&r, keys::IGNORE_MASK.name)))
        }
    };
    r.finish()?;
    Ok(Layer { threshold, max_mismatched, max_abs, ignore_mask })
}

/// `max_mismatched`: a count (an integer) or a percentage (a string ending in `%`).
fn max_mismatched(r: &Reader, item: &Item) -> Result<MaxMismatched, SceneError> {
    let key = keys::MAX_MISMATCHED.name;
    let fail = |rest: &str| r.fail(key, &reader::show(item), rest);
    if let Some(n) = item.as_integer() {
        return u64::try_from(n)
            .map(MaxMismatched::Count)
            .map_err(|_| fail(" is out of range: a count must be at least 0"));
    }
    let p = item.as_str().and_then(|s| s.trim().strip_suffix('%')).and_then(|n| n.trim().parse::<f64>().ok());
    let p = p.ok_or_else(|| r.expected(&keys::MAX_MISMATCHED, item))?;
    if !(0.0..=100.0).contains(&p) {
        return Err(fail(" is out of range: a percentage must be in [0, 100]"));
    }
    Ok(MaxMismatched::Percent(p))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn suite(text: &str) -> Result<SuiteFile, String> {
        SuiteFile::parse(text, "s/regress.toml").map_err(|e| e.to_string())
    }

    fn scene_layer(text: &str) -> Result<Layer, String> {
        let doc = toml_edit::ImDocument::parse(text).unwrap();
        read_scene_table(doc.as_table().get("regress").unwrap(), text, "s/a.toml").map_err(|e| e.to_string())
    }

    #[test]
    fn a_suite_without_a_suite_file_has_the_documented_defaults() {
        let t = SuiteFile::default().tolerance("a", &Layer::default(), Path::new("s")).unwrap().0;
        assert_eq!(
            t,
            Tolerance { threshold: 0.1, max_mismatched: MaxMismatched::Count(0), max_abs: 2, ignore_mask: None }
        );
    }

    #[test]
    fn per_scene_keys_override_the_suite_defaults_key_by_key() {
        let file = suite(
            "[defaults]\nthreshold = 0.05\nmax_abs = 3\n\n[scenes.b]\nmax_mismatched = \"0.5%\"\nignore_mask = \"m/b.png\"\n",
        )
        .unwrap();
        let own = scene_layer("[regress]\nmax_abs = 9\n").unwrap();
        let (a, _) = file.tolerance("a", &own, Path::new("s")).unwrap();
        assert_eq!((a.threshold, a.max_abs, a.max_mismatched), (0.05, 9, MaxMismatched::Count(0)));
        let (b, mask_at) = file.tolerance("b", &Layer::default(), Path::new("s")).unwrap();
        assert_eq!((b.threshold, b.max_abs, b.max_mismatched), (0.05, 3, MaxMismatched::Percent(0.5)));
        assert_eq!(b.ignore_mask, Some(PathBuf::from("s/m/b.png")));
        assert_eq!(mask_at.as_deref(), Some("s/regress.toml:7"));
    }

    #[test]
    fn a_key_set_in_the_scene_and_in_the_suite_file_is_an_error_naming_both_lines() {
        let file = suite("[scenes.a]\nthreshold = 0.2\n").unwrap();
        let own = scene_layer("width = 8\n\n[regress]\nthreshold = 0.3\n").unwrap();
        let e = file.tolerance("a", &own, Path::new("s")).unwrap_err().to_string();
        assert_eq!(
            e,
            "s/a.toml:4: regress.threshold is also set at s/regress.toml:2 (scenes.a.threshold); set it in one place"
        );
    }

    #[test]
    fn bad_values_name_file_line_key_and_the_allowed_range() {
        let cases = [
            (
                "[defaults]\nthreshold = 2\n",
                "s/regress.toml:2: defaults.threshold = 2 is out of range: must be in [0, 1]",
            ),
            (
                "[defaults]\nmax_abs = 256\n",
                "s/regress.toml:2: defaults.max_abs = 256 is out of range: must be in 0..=255",
            ),
            (
                "\n[scenes.t]\nmax_mismatched = 0.5\n",
                "s/regress.toml:3: scenes.t.max_mismatched = 0.5: expected a count",
            ),
            ("[defaults]\nmax_mismatched = \"150%\"\n", "a percentage must be in [0, 100]"),
            ("[defaults]\nmax_mismatched = -1\n", "s/regress.toml:2: defaults.max_mismatched = -1 is out of range"),
            ("[defaults]\nignore_mask = 3\n", "s/regress.toml:2: defaults.ignore_mask = 3: expected the path of a PNG"),
            (
                "[defaults]\ntreshold = 0.1\n",
                "s/regress.toml:2: unknown key defaults.treshold (did you mean defaults.threshold?); [defaults] takes \
                 threshold, max_mismatched, max_abs, ignore_mask",
            ),
            ("[default]\n", "s/regress.toml:1: unknown key default (did you mean defaults?)"),
            ("scenes = 3\n", "s/regress.toml:1: scenes = 3: expected tables [scenes.NAME]"),
            ("[defaults\n", "s/regress.toml:1:10: TOML syntax error"),
        ];
        for (text, expected) in cases {
            let e = suite(text).unwrap_err();
            assert!(e.contains(expected), "{text:?}:\n  got {e}\n  want {expected}");
        }
        let e = scene_layer("[regress]\nmax_abs = \"2\"\n").unwrap_err();
        assert_eq!(e, "s/a.toml:2: regress.max_abs = \"2\": expected an integer in 0..=255 (8-bit levels)");
        let e = scene_layer("regress = 1\n").unwrap_err();
        assert!(e.starts_with("s/a.toml:1: regress = 1: expected a table [regress]"), "{e}");
    }

    #[test]
    fn tolerance_errors_are_the_scene_readers_key_errors_with_the_dotted_key_and_line() {
        let key_error = |e: RegressError| match e {
            RegressError::Scene(SceneError::Key { at, key, .. }) => (at, key),
            other => panic!("{other:?}"),
        };
        let e = SuiteFile::parse("[defaults]\n\n[scenes.t]\nmax_abs = 300\n", "s/regress.toml").unwrap_err();
        assert_eq!(key_error(e), ("s/regress.toml:4".into(), "scenes.t.max_abs".into()));
        let e = SuiteFile::parse("[defautls]\n", "s/regress.toml").unwrap_err();
        assert_eq!(key_error(e), ("s/regress.toml:1".into(), "defautls".into()));
        let doc = toml_edit::ImDocument::parse("[regress]\nthreshold = nan\n").unwrap();
        let e = read_scene_table(doc.get("regress").unwrap(), "[regress]\nthreshold = nan\n", "a.toml").unwrap_err();
        assert_eq!(
            e.to_string(),
            "a.toml:2: regress.threshold = nan is not a finite number: expected a number in [0, 1] (black vs white is 1)"
        );
    }

    #[test]
    fn a_scenes_table_naming_no_scene_is_an_error_with_a_hint() {
        let file = suite("[defaults]\n\n[scenes.tours]\nmax_abs = 1\n").unwrap();
        let e = file.check_names(["torus", "plane"]).unwrap_err().to_string();
        assert_eq!(
            e,
            "s/regress.toml:3: [scenes.tours] names no scene of the suite (no tours.toml) (did you mean \
             scenes.torus?); the scenes are torus, plane"
        );
    }

    #[test]
    fn the_mismatch_budget_is_a_count_or_a_floored_share_of_the_compared_pixels() {
        assert_eq!(MaxMismatched::Count(7).allowed(100), 7);
        assert_eq!(MaxMismatched::Percent(0.05).allowed(16_384), 8, "0.05% of 16384 = 8.19");
        assert_eq!(MaxMismatched::Percent(100.0).allowed(9_216), 9_216);
        assert_eq!(MaxMismatched::Percent(0.0).allowed(9_216), 0);
    }

    fn measured(mismatched: u64, max_abs_matching: u8) -> Measured {
        let diff = DiffResult {
            mismatched,
            total: 256_000,
            ignored: 0,
            anti_aliased: 4,
            max_abs: 200,
            mean_abs: 0.5,
            window_max: None,
            diff_image: None,
            classes: None,
        };
        Measured { diff, max_abs_matching }
    }

    #[test]
    fn a_failed_check_says_which_bound_and_by_how_much() {
        let t = Tolerance::default();
        let m = measured(312, 14);
        let v = t.check(&m);
        assert_eq!(v, Verdict { allowed_mismatched: 0, mismatched_ok: false, abs_ok: false });
        assert_eq!(
            t.explain(&m, &v),
            [
                "312 pixels mismatched (0.12%), allowed 0 (threshold 0.1)",
                "max |Δ| 14 levels within the threshold, allowed 2"
            ]
        );
        let loose = Tolerance { max_mismatched: MaxMismatched::Percent(0.1), max_abs: 14, ..Tolerance::default() };
        let v = loose.check(&m);
        assert_eq!((v.allowed_mismatched, v.mismatched_ok, v.abs_ok), (256, false, true), "both bounds are inclusive");
        assert_eq!(loose.explain(&m, &v), ["312 pixels mismatched (0.12%), allowed 0.1% (256 pixels) (threshold 0.1)"]);
        let enough = Tolerance { max_mismatched: MaxMismatched::Count(312), max_abs: 14, ..Tolerance::default() };
        assert!(enough.check(&m).passed());
        assert_eq!(percent(1, 1_000_000), "<0.01%");
    }

    #[test]
    fn max_abs_holds_the_matching_pixels_and_the_budget_the_mismatched_ones() {
        // 8x1: pixel 0 differs by 3 levels (below the threshold), pixel 5 by 200 (a
        // mismatch), pixel 7 by 9 levels but masked.
        let a = RgbaImage::from_pixel(8, 1, image::Rgba([100, 100, 100, 255]));
        let mut b = a.clone();
        b.put_pixel(0, 0, image::Rgba([103, 100, 100, 255]));
        b.put_pixel(5, 0, image::Rgba([255, 255, 255, 255]));
        b.put_pixel(7, 0, image::Rgba([109, 100, 100, 255]));
        let mask = IgnoreMask::from_fn(8, 1, |x, _| x == 7);
        let t = Tolerance { max_mismatched: MaxMismatched::Count(1), ..Tolerance::default() };
        let m = t.compare(&a, &b, Some(&mask)).unwrap();
        assert_eq!((m.diff.mismatched, m.diff.max_abs, m.max_abs_matching), (1, 155, 3));
        let v = t.check(&m);
        assert!(v.mismatched_ok && !v.abs_ok, "{v:?}");
        assert!(Tolerance { max_abs: 3, ..t.clone() }.check(&m).passed());
        assert_eq!(t.compare(&a, &a, None).unwrap().max_abs_matching, 0);
    }
}
