//! A render job as its file (or `render`'s flags) describes it: the base scene, the
//! overrides, the grid, the conventions, the animation and where the images go.
//!
//! A job file is TOML, read as strictly as a scene file and through the same reader
//! (`scene::reader`): an unknown key (with a "did you mean"), a wrong type or a value
//! out of range is an error naming the key and its line. Paths in it (`scene`,
//! `output`) are relative to the job file, so a job folder can move as a whole.

use super::pattern::Destination;
use super::JobError;
use crate::scene::grid::{Axis, Grid};
use crate::scene::reader::{self, Reader};
use crate::scene::schema::{always, Integer, Key, NumRange, Number, Other, Table};
use crate::scene::{Convention, Scene, SceneError};
use std::path::{Path, PathBuf};
use toml_edit::{ImDocument, Item};

/// The most images one job may have (frames × grid points × conventions).
pub const MAX_JOB_IMAGES: u64 = 1_000_000;
/// The highest first frame number (`start`).
pub const MAX_START_FRAME: u32 = 1_000_000_000;
/// The most shards a job may be split into.
pub const MAX_SHARDS: u32 = 1_000_000;
/// The highest frame rate.
pub const MAX_FPS: f64 = 1e4;

/// The keys of a job file.
pub mod keys {
    use super::*;
    /// `scene`: the scene file, relative to the job file, or an inline `[scene]` table.
    pub const SCENE: Other =
        Other { name: "scene", expects: "a scene file path (relative to the job file) or a [scene] table" };
    /// `set`: `--set`-style overrides of the scene.
    pub const SET: Other =
        Other { name: "set", expects: "an array of strings, e.g. set = [\"width=256\", \"bump.amplitude=0.03\"]" };
    /// `vary`: the grid's axes, `KEY=V1,V2,…` each.
    pub const VARY: Other =
        Other { name: "vary", expects: "an array of strings, e.g. vary = [\"mesh.subdivisions=2,8,32\"]" };
    /// `conventions`: each image is rendered in each of them.
    pub const CONVENTIONS: Other = Other {
        name: "conventions",
        expects: "an array of conventions, each one of [\"surface-local\", \"eye\"], none twice",
    };
    /// No default: without it the job is no animation.
    pub const FRAMES: Integer =
        Integer { name: "frames", default: None, min: 1, max: MAX_JOB_IMAGES as u32, note: None };
    /// `fps`: frame n is at the scene's animation time plus n / fps.
    pub const FPS: Number = Number::new("fps", 24.0, NumRange::PositiveUpTo(MAX_FPS));
    /// `start`: the first frame's number.
    pub const START: Integer = Integer::new("start", 0, 0, MAX_START_FRAME);
    /// `output`: a folder, a pattern, or one `.png` file, relative to the job file.
    pub const OUTPUT: Other = Other {
        name: "output",
        expects: "a folder (ending in /), a .png file or a pattern such as \"out/{frame:04}.png\"",
    };
    /// No default: without it the shard count comes from the scheduler.
    pub const SHARDS: Integer = Integer { name: "shards", default: None, min: 1, max: MAX_SHARDS, note: None };
}

/// What a job file takes.
pub const JOB_FILE: Table = Table {
    name: "",
    variant: None,
    keys: &[
        always(Key::Other(&keys::SCENE)),
        always(Key::Other(&keys::SET)),
        always(Key::Other(&keys::VARY)),
        always(Key::Other(&keys::CONVENTIONS)),
        always(Key::Integer(&keys::FRAMES)),
        always(Key::Number(&keys::FPS)),
        always(Key::Integer(&keys::START)),
        always(Key::Other(&keys::OUTPUT)),
        always(Key::Integer(&keys::SHARDS)),
    ],
    ordered: &[],
};

/// An animation: `frames` frames numbered from `start`; frame n is at the scene's
/// animation time plus n / fps.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Animation {
    /// How many frames each sequence has, 1 to `MAX_JOB_IMAGES`.
    pub frames: u32,
    /// Frames per second, in (0, 1e4].
    pub fps: f64,
    /// The first frame's number, 0 to 10⁹.
    pub start: u32,
}

/// Everything a job renders, resolved: plain data, built from a job file
/// ([`JobSpec::load`]) or from `render`'s flags.
#[derive(Clone, Debug)]
pub struct JobSpec {
    /// The base scene with the job's `set` overrides applied.
    pub scene: Scene,
    /// What `{scene}` is: the scene file's stem (the job file's for an inline scene).
    pub stem: String,
    /// The overrides as given, for the manifest's description.
    pub set: Vec<String>,
    /// The `vary` axes (empty: one point, the scene itself).
    pub grid: Grid,
    /// The conventions to render each image in; `None`: the scene's own.
    pub conventions: Option<Vec<Convention>>,
    /// `frames`, `fps` and `start`; `None`: no animation.
    pub animation: Option<Animation>,
    /// Where the images go: the job file's `output` or `-o`.
    pub destination: Destination,
    /// The shard count for a scheduler's array index (`JOB_COMPLETION_INDEX`).
    pub shards: Option<u32>,
    /// The job file, or the command line, for messages.
    pub origin: String,
}

impl JobSpec {
    /// Reads and parses a job file; `output`, given on the command line, replaces the
    /// file's `output`.
    pub fn load(path: &Path, output: Option<Destination>) -> Result<JobSpec, JobError> {
        let text = crate::scene::read_file(path, "job file")?;
        JobSpec::parse(&text, path, output)
    }

    /// Parses job-file text; `path` names it in messages and is what relative paths
    /// are taken from. `output` replaces the file's `output`.
    pub fn parse(text: &str, path: &Path, output: Option<Destination>) -> Result<JobSpec, JobError> {
        let origin = path.display().to_string();
        let base = path.parent().map_or_else(PathBuf::new, Path::to_path_buf);
        let doc = reader::document(text, &origin)?;
        let says = format!("a job file takes {}", JOB_FILE.names().join(", "));
        let mut r =
            Reader::new("", &JOB_FILE, reader::entries(doc.as_table(), text, &origin), &origin).says(says, vec![]);

        let set = r.strings(&keys::SET, text)?;
        let (scene, stem) = read_scene(&mut r, &doc, text, path, &set)?;
        let vary = r.strings(&keys::VARY, text)?;
        let grid = Grid::new(vary.iter().map(|(v, at)| Axis::parse(v, at)).collect::<Result<Vec<_>, _>>()?)?;
        let conventions = read_conventions(&mut r, &grid)?;
        let animation = read_animation(&mut r)?;
        let destination = read_output(&mut r, &base)?;
        let shards = r.optional_integer(&keys::SHARDS)?;
        r.finish()?;
        let destination = output.or(destination).ok_or_else(|| {
            JobError::Invalid(format!("{origin}: no output: set output (e.g. output = \"frames/\") or give -o"))
        })?;
        let set = set.into_iter().map(|(s, _)| s).collect();
        Ok(JobSpec { scene, stem, set, grid, conventions, animation, destination, shards, origin })
    }
}

/// The job's scene, from a file (relative to the job file) or its `[scene]` table,
/// with the `set` overrides applied, and its stem for `{scene}`.
fn read_scene(
    r: &mut Reader,
    doc: &ImDocument<&str>,
    text: &str,
    path: &Path,
    set: &[(String, String)],
) -> Result<(Scene, String), JobError> {
    let overrides: Vec<String> = set.iter().map(|(s, _)| s.clone()).collect();
    let item = r.require(&keys::SCENE)?;
    if let Some(name) = item.as_str() {
        let file = path.parent().unwrap_or(Path::new("")).join(name);
        let scene_text = std::fs::read_to_string(&file)
            .map_err(|e| r.error(keys::SCENE.name, format!("scene = {name:?}: cannot read {}: {e}", file.display())))?;
        let scene = Scene::parse(&scene_text, &file.display().to_string(), &overrides);
        return Ok((relocate(scene, set)?, stem_of(&file)));
    }
    // The entry's item lost its spans; the document's table keeps them.
    let table =
        doc.get(keys::SCENE.name).and_then(Item::as_table_like).ok_or_else(|| r.expected(&keys::SCENE, &item))?;
    let scene = crate::scene::parse_scene_table(table, text, &path.display().to_string(), &overrides);
    Ok((relocate(scene, set)?, stem_of(path)))
}

/// `conventions`: each of the conventions once, unless the grid varies the convention.
fn read_conventions(r: &mut Reader, grid: &Grid) -> Result<Option<Vec<Convention>>, JobError> {
    let Some(item) = r.item(&keys::CONVENTIONS) else { return Ok(None) };
    let list = item.as_array().filter(|a| !a.is_empty()).ok_or_else(|| r.expected(&keys::CONVENTIONS, &item))?;
    let mut out: Vec<Convention> = Vec::new();
    for v in list.iter() {
        match v.as_str().and_then(Convention::from_name) {
            Some(c) if !out.contains(&c) => out.push(c),
            _ => return Err(r.expected(&keys::CONVENTIONS, &item).into()),
        }
    }
    if grid.axes.iter().any(|a| a.key == "convention") {
        let message = "conventions and a varied convention both choose the convention; give one of them".into();
        return Err(r.error(keys::CONVENTIONS.name, message).into());
    }
    Ok(Some(out))
}

/// `frames`, `fps` and `start`: an animation, if `frames` is set.
fn read_animation(r: &mut Reader) -> Result<Option<Animation>, JobError> {
    let frames = r.optional_integer(&keys::FRAMES)?;
    let fps = r.number(&keys::FPS)?;
    let start = r.integer(&keys::START)?;
    if frames.is_none() {
        if let Some(key) = [keys::FPS.name, keys::START.name].into_iter().find(|k| r.at(k).is_some()) {
            return Err(r.error(key, format!("{key} applies to an animation: set frames too")).into());
        }
    }
    Ok(frames.map(|frames| Animation { frames, fps, start }))
}

/// `output`, relative to the job file.
fn read_output(r: &mut Reader, base: &Path) -> Result<Option<Destination>, JobError> {
    let Some(item) = r.item(&keys::OUTPUT) else { return Ok(None) };
    let text = item.as_str().ok_or_else(|| r.expected(&keys::OUTPUT, &item))?;
    let destination =
        Destination::parse(text, base, "output =").map_err(|message| r.error(keys::OUTPUT.name, message))?;
    Ok(Some(destination))
}

fn stem_of(path: &Path) -> String {
    path.file_stem().map_or("scene".into(), |s| s.to_string_lossy().into_owned())
}

/// A scene error caused by one of the job file's `set` entries names that entry's line.
fn relocate(result: Result<Scene, SceneError>, set: &[(String, String)]) -> Result<Scene, SceneError> {
    result.map_err(|e| {
        let arg = match &e {
            SceneError::Override { arg, .. } => Some(arg.clone()),
            SceneError::Key { at, .. } => at.strip_prefix("--set ").map(str::to_owned),
            _ => None,
        };
        match arg.and_then(|arg| set.iter().find(|(s, _)| *s == arg)) {
            Some((arg, at)) => {
                let message = match &e {
                    SceneError::Override { message, .. } | SceneError::Key { message, .. } => message.clone(),
                    _ => e.to_string(),
                };
                SceneError::Key { at: at.clone(), key: "set".into(), message: format!("set {arg:?}: {message}") }
            }
            None => e,
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_conventions_key_names_every_convention() {
        let names: Vec<&str> = Convention::ALL.iter().map(|c| c.name()).collect();
        assert!(keys::CONVENTIONS.expects.contains(&format!("{names:?}")), "{}", keys::CONVENTIONS.expects);
    }

    #[test]
    fn a_job_file_error_is_the_scene_readers_key_error_with_its_line() {
        let scene =
            "scene = { mesh = { shape = \"plane\" }, bump = { pattern = \"none\" }, shading = { model = \"ads\" } }";
        let e = JobSpec::parse(&format!("{scene}\noutput = \"o/\"\nshards = 0\n"), Path::new("j/job.toml"), None);
        match e {
            Err(JobError::File(SceneError::Key { at, key, message })) => {
                assert_eq!((at.as_str(), key.as_str()), ("j/job.toml:3", "shards"));
                assert_eq!(message, "shards = 0 is out of range: must be in 1..=1000000");
            }
            other => panic!("{other:?}"),
        }
    }
}
