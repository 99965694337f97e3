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
//! later (an image size beyond a device's limit) can still name the line. Each key
//! is read through its definition in [`super::schema`] (type, default, range,
//! variant), the one list of scene keys; the reader itself (`super::reader`) is
//! shared with job files and `bumpmap regress`'s tolerance tables.

use std::collections::BTreeMap;

use std::path::Path;

use glam::DVec3;
use toml_edit::{Item, TableLike, Value};

use super::assets::{AssetPath, HeightMap, MeshFile, MeshFormat, NormalMap, Sampling};
use super::reader::{self, dotted, fmt_arr, show, Entry, Reader};
use super::schema::{bump, camera, light, mesh, model, shading, top, Number, Other, Table, SCENE, TOP};
use super::{
    BumpPattern, Camera, Convention, Light, MeshSpec, ModelTransform, Projection, Scene, Shading, ShadingModel,
};
use crate::asset::normal_map::{Channels, Green, NormalEncoding};
use crate::asset::sampler::{Filter, Wrap};
use crate::asset::{Limits, Pick, TangentMode};

/// The built-in default scene, `scenes/default.toml`.
pub const DEFAULT_SCENE_TOML: &str = include_str!("../../scenes/default.toml");

/// Why a scene could not be read, or any other file of the strict TOML reader (a
/// job file, a suite's tolerances). Every message names where (`file:line`, `file`
/// or `--set key=value`), what is wrong and what is allowed.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum SceneError {
    /// The file (a scene, a job file) could not be read ([`super::read_file`]).
    #[error("{path}: {message}")]
    Io {
        /// The file, as given.
        path: String,
        /// What could not be done and the OS error: `cannot read the scene file: …`.
        message: String,
    },
    /// The text is not valid TOML.
    #[error("{origin}:{line}:{column}: TOML syntax error: {message}")]
    Syntax {
        /// The file (or `--set` argument) the text came from.
        origin: String,
        /// 1-based line of the error.
        line: usize,
        /// 1-based column of the error.
        column: usize,
        /// The TOML parser's message.
        message: String,
    },
    /// A key that is unknown, of the wrong type, or out of range. `at` is `file:line`
    /// (or just `file` for a defaulted key) or `--set key=value`; `key` is the dotted
    /// path; `message` is the full explanation, starting with the key.
    #[error("{at}: {message}")]
    Key {
        /// Where the key was set.
        at: String,
        /// The dotted key path (`camera.near`).
        key: String,
        /// The full explanation.
        message: String,
    },
    /// A required key is absent; `message` says what it may be.
    #[error("{origin}: missing key {key}: {message}")]
    Missing {
        /// The file that lacks it.
        origin: String,
        /// The dotted key path.
        key: String,
        /// What the key may be.
        message: String,
    },
    /// A `--set` argument that is not `key=value`.
    #[error("--set {arg}: {message}")]
    Override {
        /// The argument as given.
        arg: String,
        /// What is wrong with it.
        message: String,
    },
}

type Result<T> = std::result::Result<T, SceneError>;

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

/// Parses a scene whose file paths are relative to `base` (whatever `origin` says).
pub(crate) fn parse_scene_relative(text: &str, origin: &str, base: &Path, overrides: &[String]) -> Result<Scene> {
    let doc = reader::document(text, origin)?;
    read_scene(doc.as_table(), text, origin, overrides, &FOREIGN_TABLES, Some(base))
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
    Ok((read_scene(doc.as_table(), text, origin, overrides, extra, None)?, extras))
}

/// Parses a scene held in `root`, a table of a larger document (`text`), such as the
/// `[scene]` table of a job file: lines are those of `text`.
pub(crate) fn parse_scene_table(root: &dyn TableLike, text: &str, origin: &str, overrides: &[String]) -> Result<Scene> {
    read_scene(root, text, origin, overrides, &[], None)
}

/// The names of the sub-tables, `["camera", "model", …]`.
fn sub_tables() -> impl Iterator<Item = &'static str> {
    SCENE.into_iter().map(|t| t.name).filter(|name| !name.is_empty())
}

/// The scene in `root`, leaving out the top-level keys named in `extra`; its file
/// paths are relative to `base`, or else to the folder of the file `origin` names.
fn read_scene(
    root: &dyn TableLike,
    text: &str,
    origin: &str,
    overrides: &[String],
    extra: &[&str],
    base: Option<&Path>,
) -> Result<Scene> {
    let mut tables = collect(root, text, origin, extra)?;
    for arg in overrides {
        apply_override(arg, &mut tables)?;
    }
    let origins = tables.iter().flat_map(|(t, es)| es.iter().map(move |(k, e)| (dotted(t, k), e.at.clone()))).collect();
    let mut reader =
        |table: &'static Table| Reader::new(table.name, table, tables.remove(table.name).unwrap_or_default(), origin);

    let says = format!(
        "the top level takes {} and the tables {} (and [regress], read by bumpmap regress)",
        TOP.names().join(", "),
        sub_tables().map(|t| format!("[{t}]")).collect::<Vec<_>>().join(", ")
    );
    let also = sub_tables().chain(FOREIGN_TABLES).collect();
    let mut top = reader(&TOP).says(says, also);
    let width = top.integer(&top::WIDTH)?;
    let height = top.integer(&top::HEIGHT)?;
    let convention = match top.choice(&top::CONVENTION)? {
        "eye" => Convention::Eye,
        _ => Convention::SurfaceLocal,
    };
    let background = DVec3::from(top.numbers(&top::BACKGROUND)?);
    top.finish()?;
    // Files are named relative to the scene file (for an inline scene, the file
    // that holds it).
    let base = base.unwrap_or_else(|| Path::new(origin).parent().unwrap_or(Path::new("")));

    Ok(Scene {
        width,
        height,
        convention,
        background,
        camera: read_camera(reader(&camera::TABLE))?,
        model: read_model(reader(&model::TABLE))?,
        mesh: read_mesh(reader(&mesh::TABLE), base)?,
        light: read_light(reader(&light::TABLE))?,
        bump: read_bump(reader(&bump::TABLE), base)?,
        shading: read_shading(reader(&shading::TABLE), base)?,
        base: base.to_path_buf(),
        origins,
    })
}

fn read_camera(mut r: Reader) -> Result<Camera> {
    use camera::*;
    let ortho = r.choice(&PROJECTION)? == "orthographic";
    let projection = if ortho {
        let (left, right) = (r.number(&LEFT)?, r.number(&RIGHT)?);
        let (bottom, top) = (r.number(&BOTTOM)?, r.number(&TOP)?);
        Projection::Orthographic { left, right, bottom, top }
    } else {
        Projection::Perspective { fov_y_deg: r.number(&FOV_Y_DEG)? }
    };
    let near = r.number(if ortho { &NEAR_ORTHOGRAPHIC } else { &NEAR_PERSPECTIVE })?;
    let far = r.number(&FAR)?;
    r.finish()?;
    Ok(Camera { projection, near, far })
}

fn read_model(mut r: Reader) -> Result<ModelTransform> {
    use model::*;
    let model = ModelTransform {
        translate: DVec3::from(r.numbers(&TRANSLATE)?),
        rotate_deg: DVec3::from(r.numbers(&ROTATE_DEG)?),
        scale: DVec3::from(r.numbers(&SCALE)?),
    };
    r.finish()?;
    Ok(model)
}

fn read_mesh(mut r: Reader, base: &Path) -> Result<MeshSpec> {
    use mesh::*;
    let mesh = match r.choice(&SHAPE)? {
        "plane" => {
            MeshSpec::Plane { min: r.numbers(&MIN)?, max: r.numbers(&MAX)?, subdivisions: r.integer(&SUBDIVISIONS)? }
        }
        "sphere" => MeshSpec::Sphere { radius: r.number(&RADIUS)?, segments: r.integers(&SPHERE_SEGMENTS)? },
        "torus" => MeshSpec::Torus {
            major_radius: r.number(&MAJOR_RADIUS)?,
            minor_radius: r.number(&MINOR_RADIUS)?,
            segments: r.integers(&TORUS_SEGMENTS)?,
        },
        shape => {
            let format = if shape == "obj" { MeshFormat::Obj } else { MeshFormat::Gltf };
            let path = mesh_path(&mut r, format, base)?;
            let (scene, node, texcoord) = match format {
                MeshFormat::Gltf => {
                    let (scene, node) = (pick(&mut r, &SCENE)?, pick(&mut r, &NODE)?);
                    if scene.is_some() && node.is_some() {
                        let why = ": give mesh.scene or mesh.node, not both (a node is drawn instead of a scene)";
                        return Err(r.fail(NODE.name, &show_pick(node.as_ref()), why));
                    }
                    (scene, node, r.integer(&TEXCOORD)?)
                }
                MeshFormat::Obj => (None, None, 0),
            };
            let tangents = match r.choice(&TANGENTS)? {
                "mikktspace" => TangentMode::Mikktspace,
                "file" => TangentMode::File,
                _ => TangentMode::Auto,
            };
            MeshSpec::File(MeshFile { format, path, scene, node, texcoord, tangents })
        }
    };
    r.finish()?;
    Ok(mesh)
}

/// `mesh.path`: required, ending as the format's files do, read and hashed.
fn mesh_path(r: &mut Reader, format: MeshFormat, base: &Path) -> Result<AssetPath> {
    let item = r.require(&mesh::PATH)?;
    let written = item.as_str().filter(|s| !s.is_empty()).ok_or_else(|| r.expected(&mesh::PATH, &item))?;
    let ending = Path::new(written).extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase);
    if !ending.as_deref().is_some_and(|e| format.extensions().contains(&e)) {
        let endings: Vec<String> = format.extensions().iter().map(|e| format!(".{e}")).collect();
        let why = format!(
            ": a mesh of shape = {:?} is a file ending in {} (set mesh.shape to the file's format)",
            format.name(),
            endings.join(" or ")
        );
        return Err(r.fail(mesh::PATH.name, &show(&item), &why));
    }
    resolve(r, &mesh::PATH, &item, base)
}

/// A key naming a file, if given: a non-empty string, resolved against `base`.
fn asset(r: &mut Reader, key: &'static Other, base: &Path) -> Result<Option<AssetPath>> {
    let Some(item) = r.item(key) else { return Ok(None) };
    resolve(r, key, &item, base).map(Some)
}

/// Resolves, reads and hashes the file `item` names; an error names the key, its
/// line and what is wrong with the file.
fn resolve(r: &Reader, key: &'static Other, item: &Item, base: &Path) -> Result<AssetPath> {
    let written = item.as_str().filter(|s| !s.is_empty()).ok_or_else(|| r.expected(key, item))?;
    AssetPath::resolve(written, base, &Limits::default()).map_err(|e| r.fail(key.name, &show(item), &format!(": {e}")))
}

/// A glTF scene or node, if given: an index (an integer ≥ 0) or a name (a string).
fn pick(r: &mut Reader, key: &'static Other) -> Result<Option<Pick>> {
    let Some(item) = r.item(key) else { return Ok(None) };
    match (item.as_integer(), item.as_str()) {
        (Some(i), _) if i >= 0 => Ok(Some(Pick::Index(i as usize))),
        (_, Some(name)) => Ok(Some(Pick::Name(name.to_owned()))),
        _ => Err(r.expected(key, &item)),
    }
}

/// A pick as the scene file writes it: `2` or `"Name"`.
pub(crate) fn show_pick(pick: Option<&Pick>) -> String {
    match pick {
        Some(Pick::Index(i)) => i.to_string(),
        Some(Pick::Name(name)) => format!("{name:?}"),
        None => String::new(),
    }
}

fn read_light(mut r: Reader) -> Result<Light> {
    use light::*;
    let directional = r.choice(&KIND)? == "directional";
    let position = DVec3::from(r.numbers(&POSITION)?);
    if directional && position == DVec3::ZERO {
        let why = " is out of range: for a directional light it is the direction toward the light and must be non-zero";
        return Err(r.fail(POSITION.name, &fmt_arr(&position.to_array()), why));
    }
    r.finish()?;
    Ok(if directional { Light::Directional { direction: position } } else { Light::Point { position } })
}

fn read_bump(mut r: Reader, base: &Path) -> Result<BumpPattern> {
    use bump::*;
    let bump = match r.choice(&PATTERN)? {
        "none" => BumpPattern::None,
        "ripple-planar" => BumpPattern::RipplePlanar {
            amplitude: r.number(&AMPLITUDE)?,
            period: r.number(&PERIOD)?,
            angle_deg: r.number(&ANGLE_DEG)?,
            time: r.number(&TIME)?,
        },
        "ripple-radial" => BumpPattern::RippleRadial {
            amplitude: r.number(&AMPLITUDE)?,
            period: r.number(&PERIOD)?,
            center: r.numbers(&CENTER)?,
            time: r.number(&TIME)?,
        },
        "orange-book" => BumpPattern::OrangeBook { density: r.number(&DENSITY)?, size: r.number(&SIZE)? },
        "normal-map" => {
            let image = asset(&mut r, &IMAGE, base)?;
            let encoding = NormalEncoding {
                scale: r.number(&SCALE)?,
                green: if r.choice(&GREEN)? == "down" { Green::Down } else { Green::Up },
                channels: if r.choice(&CHANNELS)? == "xy" { Channels::Xy } else { Channels::Xyz },
            };
            BumpPattern::NormalMap(NormalMap { image, encoding, sampling: sampling(&mut r)? })
        }
        _ => {
            let item = r.require(&IMAGE)?;
            let image = resolve(&r, &IMAGE, &item, base)?;
            let amplitude = r.number(&HEIGHT_AMPLITUDE)?;
            BumpPattern::HeightMap(HeightMap { image, amplitude, sampling: sampling(&mut r)? })
        }
    };
    r.finish()?;
    Ok(bump)
}

/// A map's `filter`, `wrap` and `mipmaps`.
fn sampling(r: &mut Reader) -> Result<Sampling> {
    use bump::*;
    Ok(Sampling {
        filter: if r.choice(&FILTER)? == "nearest" { Filter::Nearest } else { Filter::Linear },
        wrap: if r.choice(&WRAP)? == "clamp" { Wrap::ClampToEdge } else { Wrap::Repeat },
        mipmaps: r.flag(&MIPMAPS)?,
    })
}

fn read_shading(mut r: Reader, base: &Path) -> Result<Shading> {
    use shading::*;
    let ads = r.choice(&MODEL)? == "ads";
    let default = |key: &Number| key.default.expect("a shading coefficient has a default");
    // Every field starts at its default; the chosen model reads (only) its own keys.
    let mut s = Shading {
        model: if ads { ShadingModel::Ads } else { ShadingModel::OrangeBook },
        color: DVec3::from(r.numbers(&COLOR)?),
        renormalize: r.flag(&RENORMALIZE)?,
        color_image: asset(&mut r, &COLOR_IMAGE, base)?,
        specular_color: DVec3::from(<[f64; 3]>::try_from(SPECULAR_COLOR.default).expect("three channels")),
        ka: default(&KA),
        kd: default(&KD),
        ks: default(&KS),
        shininess: default(&SHININESS),
        specular_factor: default(&SPECULAR_FACTOR),
        specular_exponent: default(&SPECULAR_EXPONENT),
    };
    if ads {
        s.specular_color = DVec3::from(r.numbers(&SPECULAR_COLOR)?);
        s.ka = r.number(&KA)?;
        s.kd = r.number(&KD)?;
        s.ks = r.number(&KS)?;
        s.shininess = r.number(&SHININESS)?;
    } else {
        s.specular_factor = r.number(&SPECULAR_FACTOR)?;
        s.specular_exponent = r.number(&SPECULAR_EXPONENT)?;
    }
    r.finish()?;
    Ok(s)
}

/// Flattens the document into one entry map per table, each entry with its `file:line`.
fn collect(root: &dyn TableLike, text: &str, origin: &str, extra: &[&str]) -> Result<Tables> {
    let mut tables: Tables = SCENE.iter().map(|t| (t.name, BTreeMap::new())).collect();
    for (key, item) in root.iter().filter(|(key, _)| !extra.contains(key)) {
        let entry = || Entry::new(root.get_key_value(key).map(|(k, _)| k), item, text, origin);
        let Some(table) = section(key) else {
            tables.entry(TOP.name).or_default().insert(key.to_owned(), entry());
            continue;
        };
        let Some(entries) = item.as_table_like() else {
            let message = format!("{key} = {}: expected a table [{key}]", show(item));
            return Err(SceneError::Key { at: entry().at, key: key.to_owned(), message });
        };
        tables.entry(table.name).or_default().extend(reader::entries(entries, text, origin));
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
        let hint = reader::did_you_mean(parts[0], "", sub_tables());
        let message =
            format!("unknown key {key}{hint}; the tables are {}", sub_tables().collect::<Vec<_>>().join(", "));
        SceneError::Key { at: at.clone(), key, message }
    };
    let (table, key) = match parts[..] {
        [t] if section(t).is_some() => {
            return Err(bad(format!("{t} is a table: set its keys one at a time, e.g. --set {t}.<key>=<value>")));
        }
        [k] => (&TOP, k),
        [t, k] => (section(t).ok_or_else(unknown)?, k),
        _ => return Err(unknown()),
    };
    let value = value.trim();
    let value = value.parse::<Value>().unwrap_or_else(|_| Value::from(value));
    let entries = tables.entry(table.name).or_default();
    if let Some(chosen) = value.as_str().filter(|_| table.is_variant_key(key)) {
        drop_other_variant_keys(arg, table, entries, chosen);
    }
    entries.insert(key.to_owned(), Entry { item: Item::Value(value), at, line: usize::MAX });
    Ok(())
}

/// An override that switches a variant (`--set camera.projection=orthographic`)
/// drops the file's keys that belong to the variant it replaces, and says so at
/// `info` level; keys given by other overrides stay (and are errors if they do not
/// apply), and so do keys the table does not take at all (errors too). An unknown
/// variant name is left for the reader to report.
fn drop_other_variant_keys(arg: &str, table: &Table, entries: &mut BTreeMap<String, Entry>, chosen: &str) {
    if !table.variant.is_some_and(|v| v.names.contains(&chosen)) {
        return;
    }
    let (all, takes) = (table.names(), table.names_of(Some(chosen)));
    let dropped: Vec<String> = entries
        .iter()
        .filter(|(k, e)| e.line != usize::MAX && all.contains(&k.as_str()) && !takes.contains(&k.as_str()))
        .map(|(k, _)| k.clone())
        .collect();
    for key in &dropped {
        let entry = entries.remove(key).expect("listed");
        log::info!(
            "--set {arg}: dropped {} ({}), which does not apply to {chosen:?}",
            dotted(table.name, key),
            entry.at
        );
    }
}

/// The sub-table called `name`, if there is one.
fn section(name: &str) -> Option<&'static Table> {
    SCENE.into_iter().find(|t| !t.name.is_empty() && t.name == name)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_variant_switch_drops_the_other_variants_keys_but_not_a_typo() {
        let file =
            "[mesh]\nshape = \"plane\"\nsubdivisions = 4\n[bump]\npattern = \"none\"\n[shading]\nmodel = \"ads\"\n";
        let set = |s: &str| vec![s.to_owned()];
        let sphere = parse_scene(file, "x.toml", &set("mesh.shape=sphere")).unwrap();
        assert_eq!(sphere.mesh, MeshSpec::Sphere { radius: 1.0, segments: [64, 32] });
        // A key no variant takes is no key of "the other variant": it stays an error.
        let typo = file.replace("subdivisions", "subdivisons");
        let e = parse_scene(&typo, "x.toml", &set("mesh.shape=sphere")).unwrap_err().to_string();
        assert!(e.starts_with("x.toml:3: unknown key mesh.subdivisons (did you mean mesh.subdivisions?)"), "{e}");
        // The light's two kinds take the same key: switching keeps it.
        let lit = format!("{file}[light]\nposition = [0.0, 0.0, 3.0]\n");
        let light = parse_scene(&lit, "x.toml", &set("light.kind=directional")).unwrap().light;
        assert_eq!(light, Light::Directional { direction: DVec3::new(0.0, 0.0, 3.0) });
    }
}
