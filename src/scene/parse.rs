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
//! later (an image size beyond a device's limit) can still name the line. The reader
//! itself (`super::reader`) is shared with render-job files.

use std::collections::BTreeMap;

use glam::DVec3;
use toml_edit::{Item, TableLike, Value};

use super::limits::*;
use super::reader::{self, dotted, fmt_arr, fmt_f64, show, Entry, Num, Reader, Takes};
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
const TABLE_LIST: [&str; 6] = ["camera", "model", "mesh", "light", "bump", "shading"];
/// What else the top level takes, for "did you mean": the tables, and the foreign one.
const TOP_ALSO: [&str; 7] = ["camera", "model", "mesh", "light", "bump", "shading", "regress"];
const TOP_TAKES: &str = "width, height, convention, background and the tables [camera], [model], [mesh], [light], \
                         [bump], [shading] (and [regress], read by bumpmap regress)";

/// Entries of each table, keyed by table name ("" = top level), then key.
type Tables = BTreeMap<&'static str, BTreeMap<String, Entry>>;

/// Extra top-level tables of a scene file that belong to another reader (such as
/// `[regress]`), taken whole, with the spans of `text` kept for its messages.
pub type ExtraTables = BTreeMap<String, Item>;

/// Top-level tables that belong to other readers: a scene file of a regression suite
/// may carry its `[regress]` tolerances, which every command that renders the scene
/// accepts and `bumpmap regress` reads.
const FOREIGN_TABLES: [&str; 1] = ["regress"];

pub(crate) fn parse_scene(text: &str, origin: &str, overrides: &[String]) -> Result<Scene> {
    parse_scene_with_extra(text, origin, overrides, &FOREIGN_TABLES).map(|(scene, _)| scene)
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
    let doc = reader::document(text, origin)?;
    let mut extras = ExtraTables::new();
    for name in extra {
        if let Some((key, item)) = doc.as_table().get_key_value(name) {
            extras.insert(key.get().to_owned(), item.clone());
        }
    }
    Ok((read_scene(doc.as_table(), text, origin, overrides, extra)?, extras))
}

/// Parses a scene held in `root`, a table of a larger document (`text`), such as the
/// `[scene]` table of a job file: lines are those of `text`.
pub(crate) fn parse_scene_table(root: &dyn TableLike, text: &str, origin: &str, overrides: &[String]) -> Result<Scene> {
    read_scene(root, text, origin, overrides, &[])
}

/// The scene in `root`, leaving out the top-level keys named in `extra`.
fn read_scene(root: &dyn TableLike, text: &str, origin: &str, overrides: &[String], extra: &[&str]) -> Result<Scene> {
    let mut tables = collect(root, text, origin, extra)?;
    for arg in overrides {
        apply_override(arg, &mut tables)?;
    }
    let origins = tables.iter().flat_map(|(t, es)| es.iter().map(move |(k, e)| (dotted(t, k), e.at.clone()))).collect();
    let mut reader = |table: &'static str| {
        let (_, keys) = TABLES.iter().find(|(t, _)| *t == table).expect("a scene table");
        let takes = if table.is_empty() {
            Takes { keys, also: &TOP_ALSO, says: format!("the top level takes {TOP_TAKES}") }
        } else {
            Takes { keys, also: &[], says: format!("[{table}] takes {}", keys.join(", ")) }
        };
        Reader::new(table, tables.remove(table).unwrap_or_default(), origin, takes)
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

    Ok(Scene {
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
    })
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
fn collect(root: &dyn TableLike, text: &str, origin: &str, extra: &[&str]) -> Result<Tables> {
    let mut tables: Tables = TABLES.iter().map(|&(t, _)| (t, BTreeMap::new())).collect();
    for (key, item) in root.iter().filter(|(key, _)| !extra.contains(key)) {
        let entry = || Entry::new(root.get_key_value(key).map(|(k, _)| k), item, text, origin);
        let Some(name) = section(key) else {
            tables.entry("").or_default().insert(key.to_owned(), entry());
            continue;
        };
        let Some(table) = item.as_table_like() else {
            let message = format!("{key} = {}: expected a table [{key}]", show(item));
            return Err(SceneError::Key { at: entry().at, key: key.to_owned(), message });
        };
        tables.entry(name).or_default().extend(reader::entries(table, text, origin));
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
        let hint = reader::did_you_mean(parts[0], "", TABLE_LIST);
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

/// The sub-table called `name`, if there is one.
fn section(name: &str) -> Option<&'static str> {
    TABLE_LIST.into_iter().find(|&t| t == name)
}
