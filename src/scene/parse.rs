//! Strict scene-file parsing: TOML text plus `--set key=value` overrides → [`Scene`].
//!
//! Why by hand: a scene file is short, but a mistake in it (a typo'd key, `period = 0`,
//! `radius` under a plane) should be reported as `file:line: what is wrong: what is
//! allowed`, never silently defaulted or reported as a bare serde message. So the
//! text is parsed with [`toml_edit::ImDocument`], which keeps byte spans, the entries
//! are flattened into one map per table with their `file:line` (or `--set …`)
//! origin, overrides replace entries before anything is read, and a small typed
//! reader takes each key with its type, default and allowed range. Every table ends
//! with a check that nothing was left over, so unknown keys and keys belonging to
//! another variant (`shininess` under `model = "orange-book"`) are errors that list
//! what the table, or the chosen variant, takes.
//!
//! The origins of all keys present end up in [`Scene::origins`], so a check made
//! later (an image size beyond a device's limit) can still name the line.

use std::collections::BTreeMap;

use glam::DVec3;
use toml_edit::{ImDocument, Item, Key, Table, Value};

use super::limits::*;
use super::{
    BumpPattern, Camera, Convention, Light, MeshSpec, ModelTransform, Projection, Scene, Shading, ShadingModel,
};

/// The built-in default scene, `scenes/default.toml`.
pub const DEFAULT_SCENE_TOML: &str = include_str!("../../scenes/default.toml");

/// Why a scene could not be read. Every message names where (`file:line`,
/// `file` or `--set key=value`), what is wrong and what is allowed.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum SceneError {
    /// The scene file could not be read.
    #[error("{path}: cannot read the scene file: {message}")]
    Io { path: String, message: String },
    /// The text is not valid TOML.
    #[error("{origin}:{line}:{column}: TOML syntax error: {message}")]
    Syntax { origin: String, line: usize, column: usize, message: String },
    /// A key that is unknown, of the wrong type, or out of range. `at` is `file:line`
    /// (or just `file` for a defaulted key) or `--set key=value`; `key` is the dotted
    /// path; `message` is the full explanation, starting with the key.
    #[error("{at}: {message}")]
    Key { at: String, key: String, message: String },
    /// A required key is absent; `message` says what it may be.
    #[error("{origin}: missing key {key}: {message}")]
    Missing { origin: String, key: String, message: String },
    /// A `--set` argument that is not `key=value`.
    #[error("--set {arg}: {message}")]
    Override { arg: String, message: String },
}

type Result<T> = std::result::Result<T, SceneError>;

const COORD: Num = Num::Magnitude(MAX_COORD);
const SIZE: Num = Num::Between(MIN_SIZE, MAX_COORD);
const PERIOD: Num = Num::Between(MIN_PERIOD, MAX_PERIOD);

/// The tables of a scene and the keys each takes (all variants), "" = top level.
#[rustfmt::skip]
const TABLES: [(&str, &[&str]); 7] = [
    ("", &["width", "height", "convention", "background"]),
    ("camera", &["projection", "left", "right", "bottom", "top", "fov_y_deg", "near", "far"]),
    ("model", &["translate", "rotate_deg", "scale"]),
    ("mesh", &["shape", "min", "max", "subdivisions", "radius", "segments", "major_radius",
               "minor_radius"]),
    ("light", &["kind", "position"]),
    ("bump", &["pattern", "amplitude", "period", "angle_deg", "center", "time", "density", "size"]),
    ("shading", &["model", "color", "renormalize", "specular_color", "ka", "kd", "ks", "shininess",
                  "specular_factor", "specular_exponent"]),
];

const TABLE_NAMES: &str = "camera, model, mesh, light, bump, shading";
const TOP_TAKES: &str =
    "width, height, convention, background and the tables [camera], [model], [mesh], [light], [bump], [shading]";

/// One key's value and where it came from.
struct Entry {
    item: Item,
    /// `file:line` or `--set key=value`.
    at: String,
    /// For ordering leftover-key errors: file entries by line, overrides last.
    line: usize,
}

/// Entries of each table, keyed by table name ("" = top level), then key.
type Tables = BTreeMap<&'static str, BTreeMap<String, Entry>>;

/// Extra top-level tables of a scene file that belong to another reader (such as
/// `[regress]`), taken whole, with the spans of `text` kept for its messages.
pub type ExtraTables = BTreeMap<String, Item>;

pub(crate) fn parse_scene(text: &str, origin: &str, overrides: &[String]) -> Result<Scene> {
    parse_scene_with_extra(text, origin, overrides, &[]).map(|(scene, _)| scene)
}

/// Parses a scene file whose top level may also hold the tables named in `extra`:
/// those are returned untouched (any value under such a name, for the caller to
/// check), and every other key is read as strictly as ever.
pub(crate) fn parse_scene_with_extra(
    text: &str,
    origin: &str,
    overrides: &[String],
    extra: &[&str],
) -> Result<(Scene, ExtraTables)> {
    let doc = ImDocument::parse(text).map_err(|e| {
        let (line, column) = e.span().map_or((1, 1), |s| line_col(text, s.start));
        let message = e.message().trim().replace('\n', "; ");
        SceneError::Syntax { origin: origin.to_owned(), line, column, message }
    })?;
    let mut extras = ExtraTables::new();
    for name in extra {
        if let Some((key, item)) = doc.as_table().get_key_value(name) {
            extras.insert(key.get().to_owned(), item.clone());
        }
    }
    let mut tables = collect(doc.as_table(), text, origin, extra)?;
    for arg in overrides {
        apply_override(arg, &mut tables)?;
    }
    let origins = tables.iter().flat_map(|(t, es)| es.iter().map(move |(k, e)| (dotted(t, k), e.at.clone()))).collect();
    let mut reader = |table: &'static str| Reader {
        table,
        entries: tables.remove(table).unwrap_or_default(),
        origin,
        asked: Vec::new(),
        variant: None,
        seen: BTreeMap::new(),
    };

    let mut top = reader("");
    let width = top.int("width", 512, 1, 16384)?;
    let height = top.int("height", 512, 1, 16384)?;
    let convention = match top.choice("convention", Some("surface-local"), &["surface-local", "eye"])? {
        "eye" => Convention::Eye,
        _ => Convention::SurfaceLocal,
    };
    let background = DVec3::from(top.nums("background", [0.0; 3], Num::UNIT)?);
    top.finish()?;

    let scene = Scene {
        width,
        height,
        convention,
        background,
        camera: read_camera(reader("camera"))?,
        model: read_model(reader("model"))?,
        mesh: read_mesh(reader("mesh"))?,
        light: read_light(reader("light"))?,
        bump: read_bump(reader("bump"))?,
        shading: read_shading(reader("shading"))?,
        origins,
    };
    Ok((scene, extras))
}

fn read_camera(mut r: Reader) -> Result<Camera> {
    let ortho = r.choice("projection", Some("perspective"), &["orthographic", "perspective"])? == "orthographic";
    let projection = if ortho {
        let (left, right) = (r.num("left", -1.0, COORD)?, r.num("right", 1.0, COORD)?);
        r.less("left", &fmt_f64(left), "right", &fmt_f64(right), left < right)?;
        let (bottom, top) = (r.num("bottom", -1.0, COORD)?, r.num("top", 1.0, COORD)?);
        r.less("bottom", &fmt_f64(bottom), "top", &fmt_f64(top), bottom < top)?;
        Projection::Orthographic { left, right, bottom, top }
    } else {
        Projection::Perspective { fov_y_deg: r.num("fov_y_deg", 45.0, Num::Fov)? }
    };
    let near =
        r.num("near", 0.1, if ortho { Num::Between(0.0, MAX_DEPTH) } else { Num::Between(MIN_NEAR, MAX_DEPTH) })?;
    let far = r.num("far", 100.0, Num::Between(0.0, MAX_DEPTH))?;
    r.less("near", &fmt_f64(near), "far", &fmt_f64(far), near < far)?;
    r.finish()?;
    Ok(Camera { projection, near, far })
}

fn read_model(mut r: Reader) -> Result<ModelTransform> {
    let model = ModelTransform {
        translate: DVec3::from(r.nums("translate", [0.0; 3], COORD)?),
        rotate_deg: DVec3::from(r.nums("rotate_deg", [0.0; 3], Num::Magnitude(MAX_ANGLE_DEG))?),
        scale: DVec3::from(r.nums_or_one("scale", [1.0; 3], Num::MagnitudeBetween(MIN_SIZE, MAX_COORD))?),
    };
    r.finish()?;
    Ok(model)
}

fn read_mesh(mut r: Reader) -> Result<MeshSpec> {
    let mesh = match r.choice("shape", None, &["plane", "sphere", "torus"])? {
        "plane" => {
            let (min, max) = (r.nums("min", [-1.0; 2], COORD)?, r.nums("max", [1.0; 2], COORD)?);
            r.less("min", &fmt_arr(&min), "max", &fmt_arr(&max), min[0] < max[0] && min[1] < max[1])?;
            MeshSpec::Plane { min, max, subdivisions: r.int("subdivisions", 32, 1, 2048)? }
        }
        "sphere" => MeshSpec::Sphere {
            radius: r.num("radius", 1.0, SIZE)?,
            segments: r.ints("segments", [64, 32], [("around", 3, 4096), ("pole_to_pole", 2, 4096)])?,
        },
        _ => {
            let major_radius = r.num("major_radius", 1.0, SIZE)?;
            let minor_radius = r.num("minor_radius", 0.25, SIZE)?;
            let ok = minor_radius < major_radius;
            r.less("minor_radius", &fmt_f64(minor_radius), "major_radius", &fmt_f64(major_radius), ok)?;
            let segments = r.ints("segments", [64, 32], [("around", 3, 4096), ("around_tube", 3, 4096)])?;
            MeshSpec::Torus { major_radius, minor_radius, segments }
        }
    };
    r.finish()?;
    Ok(mesh)
}

fn read_light(mut r: Reader) -> Result<Light> {
    let directional = r.choice("kind", Some("point"), &["point", "directional"])? == "directional";
    let position = DVec3::from(r.nums("position", [1.0, 1.0, 2.0], COORD)?);
    if directional && position == DVec3::ZERO {
        let why = " is out of range: for a directional light it is the direction toward the light and must be non-zero";
        return Err(r.fail("position", &fmt_arr(&position.to_array()), why));
    }
    r.finish()?;
    Ok(if directional { Light::Directional { direction: position } } else { Light::Point { position } })
}

fn read_bump(mut r: Reader) -> Result<BumpPattern> {
    let bump = match r.choice("pattern", None, &["none", "ripple-planar", "ripple-radial", "orange-book"])? {
        "none" => BumpPattern::None,
        "ripple-planar" => BumpPattern::RipplePlanar {
            amplitude: r.num("amplitude", 0.01, Num::Magnitude(MAX_AMPLITUDE))?,
            period: r.num("period", 0.1, PERIOD)?,
            angle_deg: r.num("angle_deg", 0.0, Num::Magnitude(MAX_ANGLE_DEG))?,
            time: r.num("time", 0.0, Num::Magnitude(MAX_TIME))?,
        },
        "ripple-radial" => BumpPattern::RippleRadial {
            amplitude: r.num("amplitude", 0.01, Num::Magnitude(MAX_AMPLITUDE))?,
            period: r.num("period", 0.1, PERIOD)?,
            center: r.nums("center", [0.0; 2], COORD)?,
            time: r.num("time", 0.0, Num::Magnitude(MAX_TIME))?,
        },
        _ => BumpPattern::OrangeBook {
            density: r.num("density", 4.0, Num::PositiveUpTo(MAX_DENSITY))?,
            size: r.num("size", 0.15, Num::PositiveUpTo(0.5))?,
        },
    };
    r.finish()?;
    Ok(bump)
}

fn read_shading(mut r: Reader) -> Result<Shading> {
    let ads = r.choice("model", None, &["ads", "orange-book"])? == "ads";
    // Every field starts at its default; the chosen model reads (only) its own keys.
    let mut s = Shading {
        model: if ads { ShadingModel::Ads } else { ShadingModel::OrangeBook },
        color: DVec3::from(r.nums("color", [0.7, 0.6, 0.18], Num::UNIT)?),
        renormalize: r.flag("renormalize", false)?,
        specular_color: DVec3::ONE,
        ka: 0.1,
        kd: 0.7,
        ks: 0.4,
        shininess: 32.0,
        specular_factor: 0.5,
        specular_exponent: 1.0,
    };
    if ads {
        s.specular_color = DVec3::from(r.nums("specular_color", [1.0; 3], Num::UNIT)?);
        s.ka = r.num("ka", s.ka, Num::UNIT)?;
        s.kd = r.num("kd", s.kd, Num::UNIT)?;
        s.ks = r.num("ks", s.ks, Num::UNIT)?;
        s.shininess = r.num("shininess", s.shininess, Num::PositiveUpTo(MAX_EXPONENT))?;
    } else {
        s.specular_factor = r.num("specular_factor", s.specular_factor, Num::Between(0.0, MAX_SPECULAR_FACTOR))?;
        s.specular_exponent = r.num("specular_exponent", s.specular_exponent, Num::PositiveUpTo(MAX_EXPONENT))?;
    }
    r.finish()?;
    Ok(s)
}

/// Flattens the document into one entry map per table, each entry with its `file:line`.
fn collect(root: &Table, text: &str, origin: &str, extra: &[&str]) -> Result<Tables> {
    let mut tables: Tables = TABLES.iter().map(|&(t, _)| (t, BTreeMap::new())).collect();
    let entry = |key: Option<&Key>, item: &Item| {
        let line = key.and_then(Key::span).or_else(|| item.span()).map_or(0, |s| line_col(text, s.start).0);
        let at = if line == 0 { origin.to_owned() } else { format!("{origin}:{line}") };
        Entry { item: item.clone(), at, line }
    };
    for (key, item) in root.iter().filter(|(key, _)| !extra.contains(key)) {
        let Some(name) = section(key) else {
            tables.entry("").or_default().insert(key.to_owned(), entry(root.key(key), item));
            continue;
        };
        let Some(table) = item.as_table_like() else {
            let e = entry(root.key(key), item);
            let message = format!("{key} = {}: expected a table [{key}]", show(item));
            return Err(SceneError::Key { at: e.at, key: key.to_owned(), message });
        };
        let dest = tables.entry(name).or_default();
        for (k, it) in table.iter() {
            dest.insert(k.to_owned(), entry(table.get_key_value(k).map(|(k, _)| k), it));
        }
    }
    Ok(tables)
}

/// Applies one `--set key=value`: the value is TOML, or else taken as a bare string.
fn apply_override(arg: &str, tables: &mut Tables) -> Result<()> {
    let bad = |message: String| SceneError::Override { arg: arg.to_owned(), message };
    let (key, value) = arg
        .split_once('=')
        .ok_or_else(|| bad("expected key=value with a dotted key, e.g. --set bump.amplitude=0.03".into()))?;
    let parts: Vec<&str> = key.trim().split('.').map(str::trim).collect();
    if parts.iter().any(|p| p.is_empty()) {
        return Err(bad(format!("empty key in {:?}; expected key=value, e.g. --set bump.amplitude=0.03", key.trim())));
    }
    let at = format!("--set {arg}");
    let unknown = || {
        let key = parts.join(".");
        let hint = did_you_mean(parts[0], "", TABLES.iter().skip(1).map(|(t, _)| *t));
        let message = format!("unknown key {key}{hint}; the tables are {TABLE_NAMES}");
        SceneError::Key { at: at.clone(), key, message }
    };
    let (table, key) = match parts[..] {
        [t] if section(t).is_some() => {
            return Err(bad(format!("{t} is a table: set its keys one at a time, e.g. --set {t}.<key>=<value>")));
        }
        [k] => ("", k),
        [t, k] => (section(t).ok_or_else(unknown)?, k),
        _ => return Err(unknown()),
    };
    let value = value.trim();
    let value = value.parse::<Value>().unwrap_or_else(|_| Value::from(value));
    let entries = tables.entry(table).or_default();
    if let (Some(chosen), Some(variants)) = (value.as_str(), variants_of(table, key)) {
        drop_other_variant_keys(arg, table, entries, chosen, variants);
    }
    entries.insert(key.to_owned(), Entry { item: Item::Value(value), at, line: usize::MAX });
    Ok(())
}

/// For each value of a variant key, the other keys of its table that it takes.
type VariantKeys = &'static [(&'static str, &'static [&'static str])];

/// Each table's variant key and, for each of its values, the other keys it takes.
#[rustfmt::skip]
const VARIANTS: [(&str, &str, VariantKeys); 4] = [
    ("camera", "projection", &[("perspective", &["fov_y_deg", "near", "far"]),
                               ("orthographic", &["left", "right", "bottom", "top", "near", "far"])]),
    ("mesh", "shape", &[("plane", &["min", "max", "subdivisions"]), ("sphere", &["radius", "segments"]),
                        ("torus", &["major_radius", "minor_radius", "segments"])]),
    ("bump", "pattern", &[("none", &[]), ("ripple-planar", &["amplitude", "period", "angle_deg", "time"]),
                          ("ripple-radial", &["amplitude", "period", "center", "time"]),
                          ("orange-book", &["density", "size"])]),
    ("shading", "model", &[("ads", &["color", "renormalize", "specular_color", "ka", "kd", "ks", "shininess"]),
                           ("orange-book", &["color", "renormalize", "specular_factor", "specular_exponent"])]),
];

fn variants_of(table: &str, key: &str) -> Option<VariantKeys> {
    VARIANTS.iter().find(|(t, k, _)| *t == table && *k == key).map(|(_, _, v)| *v)
}

/// An override that switches a variant (`--set camera.projection=orthographic`)
/// drops the file's keys that belong to the variant it replaces, and says so at
/// `info` level; keys given by other overrides stay (and are errors if they do not
/// apply). An unknown variant name is left for the reader to report.
fn drop_other_variant_keys(
    arg: &str,
    table: &str,
    entries: &mut BTreeMap<String, Entry>,
    chosen: &str,
    variants: &[(&str, &[&str])],
) {
    let Some((_, takes)) = variants.iter().find(|(name, _)| *name == chosen) else { return };
    let dropped: Vec<String> = entries
        .iter()
        .filter(|(k, e)| e.line != usize::MAX && !takes.contains(&k.as_str()) && !is_variant_key(table, k))
        .map(|(k, _)| k.clone())
        .collect();
    for key in &dropped {
        let entry = entries.remove(key).expect("listed");
        log::info!("--set {arg}: dropped {} ({}), which does not apply to {chosen:?}", dotted(table, key), entry.at);
    }
}

fn is_variant_key(table: &str, key: &str) -> bool {
    VARIANTS.iter().any(|(t, k, _)| *t == table && *k == key)
}

/// " (did you mean <prefix>X?)" for the candidate closest to a mistyped `word`, if one
/// is close (Jaro-Winkler similarity at least 0.8).
pub(crate) fn did_you_mean<'a>(word: &str, prefix: &str, candidates: impl IntoIterator<Item = &'a str>) -> String {
    let best = candidates
        .into_iter()
        .map(|c| (strsim::jaro_winkler(word, c), c))
        .filter(|(score, _)| *score >= 0.8)
        .max_by(|a, b| a.0.total_cmp(&b.0));
    best.map_or_else(String::new, |(_, c)| format!(" (did you mean {prefix}{c}?)"))
}

/// The allowed range of a number, with its wording for messages.
///
/// Every range is bounded so that the value, and what the shaders compute from it,
/// stays representable and precise in f32 (a finite f64 like `1e300` is not).
#[derive(Clone, Copy)]
enum Num {
    /// `|v| ≤ max`.
    Magnitude(f64),
    /// `0 < v ≤ max`.
    PositiveUpTo(f64),
    /// `lo ≤ v ≤ hi`.
    Between(f64, f64),
    /// `lo ≤ |v| ≤ hi` (so non-zero).
    MagnitudeBetween(f64, f64),
    /// `0 < v < 180`.
    Fov,
}

impl Num {
    const UNIT: Num = Num::Between(0.0, 1.0);

    fn ok(self, v: f64) -> bool {
        match self {
            Num::Magnitude(max) => v.abs() <= max,
            Num::PositiveUpTo(max) => v > 0.0 && v <= max,
            Num::Between(lo, hi) => (lo..=hi).contains(&v),
            Num::MagnitudeBetween(lo, hi) => (lo..=hi).contains(&v.abs()),
            Num::Fov => v > 0.0 && v < 180.0,
        }
    }

    /// Completes "must be …".
    fn rule(self) -> String {
        match self {
            Num::Magnitude(max) => format!("in [-{}, {}]", bound(max), bound(max)),
            Num::PositiveUpTo(max) => format!("in (0, {}]", bound(max)),
            Num::Between(lo, hi) => format!("in [{}, {}]", bound(lo), bound(hi)),
            Num::MagnitudeBetween(lo, hi) => format!("non-zero, with magnitude in [{}, {}]", bound(lo), bound(hi)),
            Num::Fov => "in (0, 180)".into(),
        }
    }

    /// Completes "expected …".
    fn noun(self) -> String {
        format!("a number {}", self.rule())
    }
}

/// Takes typed keys out of one table's entries, then rejects whatever is left.
struct Reader<'o> {
    /// Table name, "" for the top level.
    table: &'static str,
    entries: BTreeMap<String, Entry>,
    /// The file name, for keys that were not given.
    origin: &'o str,
    /// Keys asked for so far: what this table, in its chosen variant, takes.
    asked: Vec<&'static str>,
    /// The variant chosen, e.g. `shape = "plane"`, for misplaced-key messages.
    variant: Option<String>,
    /// Where each key taken so far was set.
    seen: BTreeMap<&'static str, String>,
}

impl Reader<'_> {
    fn path(&self, key: &str) -> String {
        dotted(self.table, key)
    }

    /// `<at>: <table.key> = <shown>[ (the default)]<rest>`.
    fn fail(&self, key: &str, shown: &str, rest: &str) -> SceneError {
        let (at, default) = match self.seen.get(key) {
            Some(at) => (at.clone(), ""),
            None => (self.origin.to_owned(), " (the default)"),
        };
        SceneError::Key { at, key: self.path(key), message: format!("{} = {shown}{default}{rest}", self.path(key)) }
    }

    /// Removes `key` from the entries, recording that the table takes it.
    fn get(&mut self, key: &'static str) -> Option<Item> {
        self.asked.push(key);
        let entry = self.entries.remove(key)?;
        self.seen.insert(key, entry.at);
        Some(entry.item)
    }

    fn num(&mut self, key: &'static str, default: f64, n: Num) -> Result<f64> {
        let Some(item) = self.get(key) else { return Ok(default) };
        let shown = show(&item);
        match number(&item) {
            None => Err(self.fail(key, &shown, &format!(": expected {}", n.noun()))),
            Some(v) if !v.is_finite() => {
                Err(self.fail(key, &shown, &format!(" is not a finite number: expected {}", n.noun())))
            }
            Some(v) if !n.ok(v) => Err(self.fail(key, &shown, &format!(" is out of range: must be {}", n.rule()))),
            Some(v) => Ok(v),
        }
    }

    fn nums<const N: usize>(&mut self, key: &'static str, default: [f64; N], n: Num) -> Result<[f64; N]> {
        let Some(item) = self.get(key) else { return Ok(default) };
        let shown = show(&item);
        let expected = format!(": expected an array of {N} numbers, each {}", n.rule());
        let array = item.as_array().ok_or_else(|| self.fail(key, &shown, &expected))?;
        if array.len() != N {
            return Err(self.fail(key, &shown, &format!("{expected}; it has {}", array.len())));
        }
        let mut out = [0.0; N];
        for (o, v) in out.iter_mut().zip(array.iter()) {
            *o = v
                .as_float()
                .or_else(|| v.as_integer().map(|i| i as f64))
                .ok_or_else(|| self.fail(key, &shown, &expected))?;
        }
        if out.iter().any(|v| !v.is_finite()) {
            return Err(self.fail(key, &shown, &format!(" has a non-finite component{expected}")));
        }
        if !out.iter().all(|&v| n.ok(v)) {
            return Err(self.fail(key, &shown, &format!(" is out of range: each component must be {}", n.rule())));
        }
        Ok(out)
    }

    /// An array of `N` numbers, or one number for all `N` (`scale = 2`).
    fn nums_or_one<const N: usize>(&mut self, key: &'static str, default: [f64; N], n: Num) -> Result<[f64; N]> {
        let Some(entry) = self.entries.get(key) else { return self.nums(key, default, n) };
        if number(&entry.item).is_none() {
            return self.nums(key, default, n);
        }
        Ok([self.num(key, default[0], n)?; N])
    }

    fn int(&mut self, key: &'static str, default: u32, lo: u32, hi: u32) -> Result<u32> {
        let Some(item) = self.get(key) else { return Ok(default) };
        let shown = show(&item);
        let v = item
            .as_integer()
            .ok_or_else(|| self.fail(key, &shown, &format!(": expected an integer in {lo}..={hi}")))?;
        match u32::try_from(v) {
            Ok(v) if (lo..=hi).contains(&v) => Ok(v),
            _ => Err(self.fail(key, &shown, &format!(" is out of range: must be in {lo}..={hi}"))),
        }
    }

    /// An array of integers, each element with its name and range.
    fn ints<const N: usize>(
        &mut self,
        key: &'static str,
        default: [u32; N],
        ranges: [(&str, u32, u32); N],
    ) -> Result<[u32; N]> {
        let Some(item) = self.get(key) else { return Ok(default) };
        let shown = show(&item);
        let parts: Vec<String> = ranges.iter().map(|(name, lo, hi)| format!("{name} in {lo}..={hi}")).collect();
        let expected = format!(": expected an array of {N} integers [{}]", parts.join(", "));
        let array = item.as_array().filter(|a| a.len() == N).ok_or_else(|| self.fail(key, &shown, &expected))?;
        let mut out = default;
        for ((o, v), (name, lo, hi)) in out.iter_mut().zip(array.iter()).zip(ranges) {
            let v = v.as_integer().ok_or_else(|| self.fail(key, &shown, &expected))?;
            *o = u32::try_from(v)
                .ok()
                .filter(|v| (lo..=hi).contains(v))
                .ok_or_else(|| self.fail(key, &shown, &format!(" is out of range: {name} must be in {lo}..={hi}")))?;
        }
        Ok(out)
    }

    /// One of `names`; `default: None` makes the key required. Also records the
    /// variant chosen, for messages about keys of another variant.
    fn choice(
        &mut self,
        key: &'static str,
        default: Option<&'static str>,
        names: &[&'static str],
    ) -> Result<&'static str> {
        let list = names.iter().map(|n| format!("{n:?}")).collect::<Vec<_>>().join(", ");
        let Some(item) = self.get(key) else {
            let name = default.ok_or_else(|| SceneError::Missing {
                origin: self.origin.to_owned(),
                key: self.path(key),
                message: format!("one of {list}"),
            })?;
            self.variant = Some(format!("{key} = {name:?} (the default)"));
            return Ok(name);
        };
        let name = item.as_str().and_then(|s| names.iter().copied().find(|n| *n == s));
        let name = name.ok_or_else(|| self.fail(key, &show(&item), &format!(": expected one of {list}")))?;
        self.variant = Some(format!("{key} = {name:?}"));
        Ok(name)
    }

    fn flag(&mut self, key: &'static str, default: bool) -> Result<bool> {
        let Some(item) = self.get(key) else { return Ok(default) };
        item.as_bool().ok_or_else(|| self.fail(key, &show(&item), ": expected true or false"))
    }

    /// Requires `lo < hi` (shown as given); blames `hi` unless only `lo` was set.
    fn less(&self, lo_key: &str, lo: &str, hi_key: &str, hi: &str, ok: bool) -> Result<()> {
        if ok {
            return Ok(());
        }
        let default = |k: &str| if self.seen.contains_key(k) { "" } else { " (the default)" };
        let each = if lo.starts_with('[') { " in each component" } else { "" };
        // Blame an override before a line of the file: that is what the user just typed.
        let overridden = |k: &str| self.seen.get(k).is_some_and(|at| at.starts_with("--set "));
        let blame_hi = if overridden(hi_key) != overridden(lo_key) {
            overridden(hi_key)
        } else {
            self.seen.contains_key(hi_key) || !self.seen.contains_key(lo_key)
        };
        Err(if blame_hi {
            let rest =
                format!(" is out of range: must be greater than {} = {lo}{}{each}", self.path(lo_key), default(lo_key));
            self.fail(hi_key, hi, &rest)
        } else {
            let rest =
                format!(" is out of range: must be less than {} = {hi}{}{each}", self.path(hi_key), default(hi_key));
            self.fail(lo_key, lo, &rest)
        })
    }

    /// Errors on the first key (in file order, then overrides) that was not taken.
    fn finish(self) -> Result<()> {
        let Some((key, entry)) = self.entries.iter().min_by_key(|(_, e)| e.line) else {
            return Ok(());
        };
        let all = TABLES.iter().find(|(t, _)| *t == self.table).map_or(&[][..], |(_, keys)| keys);
        let path = self.path(key);
        let message = match &self.variant {
            Some(variant) if all.contains(&key.as_str()) => {
                format!("{path} does not apply when {variant}; [{}] then takes {}", self.table, self.asked.join(", "))
            }
            _ if self.table.is_empty() => {
                let hint = did_you_mean(key, "", all.iter().copied().chain(TABLES.iter().skip(1).map(|(t, _)| *t)));
                format!("unknown key {path}{hint}; the top level takes {TOP_TAKES}")
            }
            _ => {
                let hint = did_you_mean(key, &format!("{}.", self.table), all.iter().copied());
                format!("unknown key {path}{hint}; [{}] takes {}", self.table, all.join(", "))
            }
        };
        Err(SceneError::Key { at: entry.at.clone(), key: path, message })
    }
}

/// The sub-table called `name`, if there is one.
fn section(name: &str) -> Option<&'static str> {
    TABLES.iter().skip(1).map(|&(t, _)| t).find(|&t| t == name)
}

fn dotted(table: &str, key: &str) -> String {
    if table.is_empty() {
        key.to_owned()
    } else {
        format!("{table}.{key}")
    }
}

fn number(item: &Item) -> Option<f64> {
    item.as_float().or_else(|| item.as_integer().map(|i| i as f64))
}

/// 1-based line and column (in characters) of a byte offset.
pub(crate) fn line_col(text: &str, offset: usize) -> (usize, usize) {
    let before = &text.as_bytes()[..offset.min(text.len())];
    let line_start = before.iter().rposition(|&b| b == b'\n').map_or(0, |i| i + 1);
    let line = before.iter().filter(|&&b| b == b'\n').count() + 1;
    let column = before[line_start..].iter().filter(|&&b| b & 0xC0 != 0x80).count() + 1;
    (line, column)
}

/// A value as TOML would write it (without the source's formatting).
pub(crate) fn show(item: &Item) -> String {
    match item {
        Item::Value(v) => show_value(v),
        Item::Table(_) => "a table".into(),
        Item::ArrayOfTables(_) => "an array of tables".into(),
        Item::None => "nothing".into(),
    }
}

fn show_value(v: &Value) -> String {
    match v {
        Value::String(s) => format!("{:?}", s.value()),
        Value::Integer(i) => i.value().to_string(),
        // As written (`512.0` stays a float in "expected an integer" messages).
        Value::Float(f) if f.value().is_finite() => format!("{:?}", f.value()),
        Value::Float(f) => fmt_f64(*f.value()),
        Value::Boolean(b) => b.value().to_string(),
        Value::Datetime(d) => d.value().to_string(),
        Value::Array(a) => format!("[{}]", a.iter().map(show_value).collect::<Vec<_>>().join(", ")),
        Value::InlineTable(_) => "an inline table".into(),
    }
}

/// A range bound as people write it: `1e6`, `1e-4`, `0.5`, `100`.
fn bound(v: f64) -> String {
    if v != 0.0 && !(1e-3..1e5).contains(&v.abs()) {
        format!("{v:e}")
    } else {
        fmt_f64(v)
    }
}

fn fmt_f64(v: f64) -> String {
    match v {
        v if v.is_nan() => "nan".into(),
        v if v.is_infinite() => if v > 0.0 { "inf" } else { "-inf" }.into(),
        v => v.to_string(),
    }
}

fn fmt_arr(v: &[f64]) -> String {
    format!("[{}]", v.iter().map(|&x| fmt_f64(x)).collect::<Vec<_>>().join(", "))
}
