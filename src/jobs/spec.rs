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
use crate::scene::reader::{self, Num, Reader, Takes};
use crate::scene::{Convention, Scene, SceneError};
use std::path::{Path, PathBuf};

/// The most images one job may have (frames × grid points × conventions).
pub const MAX_JOB_IMAGES: u64 = 1_000_000;
/// The highest first frame number (`start`).
pub const MAX_START_FRAME: u32 = 1_000_000_000;
/// The most shards a job may be split into.
pub const MAX_SHARDS: u32 = 1_000_000;
/// The highest frame rate.
pub const MAX_FPS: f64 = 1e4;

/// The keys of a job file.
pub const JOB_KEYS: [&str; 9] = ["scene", "set", "vary", "conventions", "frames", "fps", "start", "output", "shards"];

/// An animation: `frames` frames numbered from `start`; frame n is at the scene's
/// animation time plus n / fps.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Animation {
    pub frames: u32,
    pub fps: f64,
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
    pub grid: Grid,
    /// The conventions to render each image in; `None`: the scene's own.
    pub conventions: Option<Vec<Convention>>,
    pub animation: Option<Animation>,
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
        let text = std::fs::read_to_string(path).map_err(|e| {
            JobError::File(SceneError::Io {
                path: path.display().to_string(),
                message: format!("cannot read the job file: {e}"),
            })
        })?;
        JobSpec::parse(&text, path, output)
    }

    /// Parses job-file text; `path` names it in messages and is what relative paths
    /// are taken from. `output` replaces the file's `output`.
    pub fn parse(text: &str, path: &Path, output: Option<Destination>) -> Result<JobSpec, JobError> {
        let origin = path.display().to_string();
        let base = path.parent().map_or_else(PathBuf::new, Path::to_path_buf);
        let doc = reader::document(text, &origin)?;
        let takes = Takes { keys: &JOB_KEYS, also: &[], says: format!("a job file takes {}", JOB_KEYS.join(", ")) };
        let mut r = Reader::new("", reader::entries(doc.as_table(), text, &origin), &origin, takes);

        let set = r.strings("set", text, "\"width=256\", \"bump.amplitude=0.03\"")?;
        let overrides: Vec<String> = set.iter().map(|(s, _)| s.clone()).collect();
        let (scene, stem) = match r.get("scene") {
            None => {
                return Err(SceneError::Missing {
                    origin: origin.clone(),
                    key: "scene".into(),
                    message: "a scene file path (relative to the job file) or a [scene] table".into(),
                }
                .into());
            }
            Some(item) if item.is_str() => {
                let file = base.join(item.as_str().expect("a string"));
                let scene_text = std::fs::read_to_string(&file).map_err(|e| {
                    let at = r.at("scene").unwrap_or(&origin).to_string();
                    let message =
                        format!("scene = {:?}: cannot read {}: {e}", item.as_str().unwrap_or(""), file.display());
                    SceneError::Key { at, key: "scene".into(), message }
                })?;
                let scene = Scene::parse(&scene_text, &file.display().to_string(), &overrides);
                (relocate(scene, &set)?, stem_of(&file))
            }
            Some(_) => {
                let table = doc.get("scene").and_then(|i| i.as_table_like());
                let Some(table) = table else {
                    let shown = reader::show(doc.get("scene").expect("present"));
                    let why = ": expected a scene file path (relative to the job file) or a [scene] table";
                    return Err(r.fail("scene", &shown, why).into());
                };
                let scene = crate::scene::parse_scene_table(table, text, &origin, &overrides);
                (relocate(scene, &set)?, stem_of(path))
            }
        };
        let vary = r.strings("vary", text, "\"mesh.subdivisions=2,8,32\"")?;
        let axes = vary.iter().map(|(v, at)| Axis::parse(v, at)).collect::<Result<Vec<_>, _>>()?;
        let grid = Grid::new(axes)?;

        let conventions = match r.get("conventions") {
            None => None,
            Some(item) => {
                let names: Vec<&str> = Convention::ALL.iter().map(|c| c.name()).collect();
                let expected = format!(": expected an array of conventions, each one of {names:?}, none twice");
                let shown = reader::show(&item);
                let list = item
                    .as_array()
                    .filter(|a| !a.is_empty())
                    .ok_or_else(|| r.fail("conventions", &shown, &expected))?;
                let mut out: Vec<Convention> = Vec::new();
                for v in list.iter() {
                    match v.as_str().and_then(Convention::from_name) {
                        Some(c) if !out.contains(&c) => out.push(c),
                        _ => return Err(r.fail("conventions", &shown, &expected).into()),
                    }
                }
                Some(out)
            }
        };
        if conventions.is_some() && grid.axes.iter().any(|a| a.key == "convention") {
            let at = r.at("conventions").unwrap_or(&origin).to_string();
            let message = "conventions and a varied convention both choose the convention; give one of them".into();
            return Err(SceneError::Key { at, key: "conventions".into(), message }.into());
        }

        let frames = r.int("frames", 0, 1, MAX_JOB_IMAGES as u32)?;
        let fps = r.num("fps", 24.0, Num::PositiveUpTo(MAX_FPS))?;
        let start = r.int("start", 0, 0, MAX_START_FRAME)?;
        for key in ["fps", "start"] {
            if frames == 0 && r.at(key).is_some() {
                let at = r.at(key).unwrap_or(&origin).to_string();
                let message = format!("{key} applies to an animation: set frames too");
                return Err(SceneError::Key { at, key: key.into(), message }.into());
            }
        }
        let animation = (frames > 0).then_some(Animation { frames, fps, start });

        let destination = match r.get("output") {
            None => None,
            Some(item) => {
                let shown = reader::show(&item);
                let text = item.as_str().ok_or_else(|| {
                    r.fail(
                        "output",
                        &shown,
                        ": expected a folder (ending in /), a .png file or a pattern such as \"out/{frame:04}.png\"",
                    )
                })?;
                let at = r.at("output").unwrap_or(&origin).to_string();
                Some(Destination::parse(text, &base, "output =").map_err(|message| SceneError::Key {
                    at,
                    key: "output".into(),
                    message,
                })?)
            }
        };
        let shards = match r.int("shards", 0, 1, MAX_SHARDS)? {
            0 => None,
            n => Some(n),
        };
        r.finish()?;
        let destination = output.or(destination).ok_or_else(|| {
            JobError::Invalid(format!("{origin}: no output: set output (e.g. output = \"frames/\") or give -o"))
        })?;
        Ok(JobSpec { scene, stem, set: overrides, grid, conventions, animation, destination, shards, origin })
    }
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
