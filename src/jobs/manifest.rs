//! How a rerun knows which frames are done, and that they belong to this job.
//!
//! Two records, each written atomically (temporary file + rename):
//! - **Each frame carries its own scene hash**: the PNG's record
//!   ([`crate::png_io::record`]) has `bumpmap:scene-sha256`, the identity of the scene
//!   it shows ([`SceneIdentity`]: the SHA-256 of its resolved scene as TOML, the
//!   convention included), and the device and driver. Since a frame only ever
//!   appears under its name complete, a frame on disk says exactly what it is, and
//!   no later step can lose that record or make it disagree with the file, whatever
//!   kills the process when.
//! - **The manifest**, `bumpmap-manifest.json` in the output folder, is the job's
//!   index: its content hash and every image's file name and scene hash. It is a
//!   function of the job alone, written before any frame (unless the folder holds it
//!   already), so every shard of a job writes the same bytes and shards sharing a
//!   folder cannot corrupt it; nothing updates it while frames land.
//!
//! A frame is done when its file decodes completely (every CRC and the Adler-32
//! checked), has the scene's size, is 8-bit RGB, and records the scene hash the
//! manifest expects. Anything else (missing, truncated, corrupt, another scene) is
//! rendered again. Frames of earlier versions, which wrote the hash as tEXt
//! `bumpmap-scene-sha256`, are recognized as well. A manifest of another job (another content hash) stops the run
//! unless `--force` says to re-render what changed; then the old job's files that
//! the new job does not have are removed first, so the folder never mixes jobs.

use super::plan::Plan;
use super::JobError;
use crate::output;
use crate::png_io::{self, ColorType};
use crate::scene::{Scene, SceneIdentity, Sha256Digest};
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};
use std::collections::{HashMap, HashSet};
use std::path::{Component, Path};

/// The manifest's file name, in the output folder.
pub const MANIFEST_FILE: &str = "bumpmap-manifest.json";
/// The manifest's `format`, which is part of the job hash.
pub const FORMAT: &str = "bumpmap render-job manifest, version 1";

/// The job's content hash: over the format and every image's file name and scene
/// hash, in order. Two jobs that render the same images into the same names have
/// the same hash, however they were written.
pub fn job_hash(plan: &Plan) -> String {
    let mut hasher = Sha256::new();
    hasher.update(FORMAT.as_bytes());
    hasher.update(b"\n");
    for i in 0..plan.len() {
        let image = plan.image(i);
        hasher.update(plan.file_name(&image).as_bytes());
        hasher.update(b"\t");
        hasher.update(SceneIdentity::of(&plan.scene(&image)).hex().as_bytes());
        hasher.update(b"\n");
    }
    Sha256Digest::finish(hasher).hex()
}

/// What a frame's file on disk is.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum FrameState {
    /// Nothing at the frame's path.
    Missing,
    /// Complete, the right size and format, and of the expected scene.
    Done,
    /// Not a complete PNG (truncated, corrupt); why, for the log.
    Corrupt(String),
    /// A complete PNG, but not this job's frame (another scene, size or format);
    /// why, for the log.
    Stale(String),
}

/// Reads the frame at `path` in full and says whether it is the done frame of
/// `scene`, whose identity is `hash` ([`SceneIdentity::hex`]).
pub fn frame_state(path: &Path, scene: &Scene, hash: &str) -> FrameState {
    if std::fs::symlink_metadata(path).is_err() {
        return FrameState::Missing;
    }
    match png_io::read_png(path) {
        Err(e) => FrameState::Corrupt(format!("not a complete PNG ({})", e.message)),
        Ok(f) if f.image.dimensions() != (scene.width, scene.height) => {
            let (w, h) = f.image.dimensions();
            FrameState::Stale(format!("{w}x{h}, not {}x{}", scene.width, scene.height))
        }
        Ok(f) if f.color != ColorType::Rgb || f.bit_depth != 8 => FrameState::Stale("not 8-bit RGB".into()),
        Ok(f) => match f.record.scene_sha256 {
            Some(h) if h == hash => FrameState::Done,
            Some(_) => FrameState::Stale("it shows another scene (its scene hash differs)".into()),
            None => FrameState::Stale(format!("it records no scene hash ({})", png_io::record::KEY_SCENE_HASH)),
        },
    }
}

#[derive(Deserialize)]
struct Header {
    format: String,
    job: String,
}

#[derive(Deserialize)]
struct Full {
    frames: Vec<Record>,
}

#[derive(Deserialize)]
struct Record {
    file: String,
    scene: String,
}

/// What [`prepare`] did.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Prepared {
    /// The job's content hash.
    pub job: String,
    /// Whether the manifest was written now (absent, or replaced with `--force`).
    pub written: bool,
    /// Files of the folder's previous job that this job does not have, removed
    /// (`--force` only).
    pub removed: u64,
}

/// Makes the output folder's manifest this job's: checks that no two images share
/// a name, then writes the manifest if the folder has none, leaves it if it is this
/// job's, and otherwise refuses, or with `force` removes the previous job's files
/// that this job does not have and replaces it.
pub fn prepare(plan: &Plan, force: bool) -> Result<Prepared, JobError> {
    plan.check_names()?;
    let job = job_hash(plan);
    let path = plan.folder().join(MANIFEST_FILE);
    let mut removed = 0;
    match read_header(&path) {
        Ok(None) => {}
        Ok(Some(h)) if h.format == FORMAT && h.job == job => return Ok(Prepared { job, written: false, removed: 0 }),
        other if !force => return Err(refusal(plan, &path, &job, other)),
        Ok(Some(_)) => removed = remove_previous_files(plan, &path)?,
        Err(e) => log::warn!("{}: {e}; replacing it (--force)", path.display()),
    }
    write(plan, &path, &job)?;
    Ok(Prepared { job, written: true, removed })
}

fn read_header(path: &Path) -> Result<Option<Header>, String> {
    let file = match std::fs::File::open(path) {
        Ok(f) => f,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
        Err(e) => return Err(format!("cannot read it: {e}")),
    };
    serde_json::from_reader(std::io::BufReader::new(file)).map(Some).map_err(|e| format!("not a bumpmap manifest: {e}"))
}

fn read_records(path: &Path) -> Result<Vec<Record>, String> {
    let file = std::fs::File::open(path).map_err(|e| e.to_string())?;
    let full: Full = serde_json::from_reader(std::io::BufReader::new(file)).map_err(|e| e.to_string())?;
    Ok(full.frames)
}

/// The message that refuses a changed job: how many frames would change.
fn refusal(plan: &Plan, path: &Path, job: &str, found: Result<Option<Header>, String>) -> JobError {
    let folder = plan.folder().display().to_string();
    let fix = "render into another folder, or rerun with --force to re-render what changed (the previous job's \
               files that this job does not have are removed)";
    let old = match found {
        Ok(Some(h)) if h.format == FORMAT => h,
        Ok(Some(h)) => {
            return JobError::Manifest(format!(
                "{}: written by another version of bumpmap ({:?}); {fix}",
                path.display(),
                h.format
            ));
        }
        Err(e) => return JobError::Manifest(format!("{}: {e}; {fix}", path.display())),
        Ok(None) => unreachable!("an absent manifest is never refused"),
    };
    let records = read_records(path).unwrap_or_default();
    let mut previous: HashMap<String, String> = records.into_iter().map(|r| (r.file, r.scene)).collect();
    let (mut changed, mut added) = (0u64, 0u64);
    for i in 0..plan.len() {
        let image = plan.image(i);
        match previous.remove(&plan.file_name(&image)) {
            Some(h) if h == SceneIdentity::of(&plan.scene(&image)).hex() => {}
            Some(_) => changed += 1,
            None => added += 1,
        }
    }
    JobError::Manifest(format!(
        "{folder} holds the frames of another job (its {MANIFEST_FILE} has job {}, this job is {}): {changed} \
         frames would change, {added} are new and {} would be removed; {fix}",
        &old.job.get(..12).unwrap_or(&old.job),
        &job[..12],
        previous.len()
    ))
}

/// Removes the files the manifest at `path` lists that `plan` does not have.
fn remove_previous_files(plan: &Plan, path: &Path) -> Result<u64, JobError> {
    let records = read_records(path).map_err(|e| JobError::Manifest(format!("{}: {e}", path.display())))?;
    let current: HashSet<String> = (0..plan.len()).map(|i| plan.file_name(&plan.image(i))).collect();
    let mut removed = 0;
    for record in records {
        let safe = Path::new(&record.file).components().all(|c| matches!(c, Component::Normal(_)));
        if !safe || current.contains(&record.file) {
            continue;
        }
        match std::fs::remove_file(plan.folder().join(&record.file)) {
            Ok(()) => removed += 1,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
            Err(e) => return Err(JobError::Manifest(format!("cannot remove {}: {e}", record.file))),
        }
    }
    Ok(removed)
}

/// The manifest as written: `format`, `job`, `images`, `description`, and `frames`
/// (`file` and `scene` hash of each image), streamed from the plan.
#[derive(Serialize)]
struct ManifestOut<'a> {
    format: &'static str,
    job: &'a str,
    images: u64,
    description: &'a serde_json::Value,
    frames: FramesOut<'a>,
}

/// The plan's images as the manifest's `frames` array, serialized one at a time.
struct FramesOut<'a>(&'a Plan);

impl Serialize for FramesOut<'_> {
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        #[derive(Serialize)]
        struct Frame {
            file: String,
            scene: String,
        }
        let plan = self.0;
        serializer.collect_seq((0..plan.len()).map(|i| {
            let image = plan.image(i);
            Frame { file: plan.file_name(&image), scene: SceneIdentity::of(&plan.scene(&image)).hex() }
        }))
    }
}

/// Writes the manifest (atomically), streaming the image list.
fn write(plan: &Plan, path: &Path, job: &str) -> Result<(), JobError> {
    let manifest = ManifestOut {
        format: FORMAT,
        job,
        images: plan.len(),
        description: &plan.description,
        frames: FramesOut(plan),
    };
    output::write_atomically(path, false, |out| {
        serde_json::to_writer_pretty(&mut *out, &manifest).map_err(|e| e.to_string())?;
        out.write_all(b"\n").map_err(|e| e.to_string())
    })?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A 4×2 RGB frame with `text` chunks as another version wrote them.
    fn frame_with(path: &Path, text: &[(&str, &str, &str)]) {
        std::fs::write(path, crate::png_io::record::tests::png_with(4, 2, text)).unwrap();
    }

    #[test]
    fn the_manifest_lists_every_frame_with_its_scene_identity() {
        use crate::jobs::{Animation, Destination, JobSpec};
        let dir = tempfile::tempdir().unwrap();
        let mut scene = Scene::default_scene();
        (scene.width, scene.height) = (8, 8);
        let spec = JobSpec {
            scene,
            stem: "m".into(),
            set: Vec::new(),
            grid: crate::scene::grid::Grid::default(),
            conventions: None,
            animation: Some(Animation { frames: 3, fps: 24.0, start: 0 }),
            destination: Destination::Folder { folder: dir.path().to_path_buf(), pattern: None },
            shards: None,
            origin: "test".into(),
        };
        let plan = Plan::new(&spec).unwrap();
        let prepared = prepare(&plan, false).unwrap();
        assert!(prepared.written);
        let text = std::fs::read_to_string(dir.path().join(MANIFEST_FILE)).unwrap();
        let v: serde_json::Value = serde_json::from_str(&text).unwrap();
        let keys: Vec<&str> = v.as_object().unwrap().keys().map(String::as_str).collect();
        assert_eq!(keys, ["description", "format", "frames", "images", "job"]);
        assert_eq!((v["format"].as_str(), v["job"].as_str()), (Some(FORMAT), Some(prepared.job.as_str())));
        assert_eq!((v["images"].as_u64(), &v["description"]), (Some(3), &plan.description));
        let frames = v["frames"].as_array().unwrap();
        assert_eq!(frames.len(), 3);
        for (i, frame) in frames.iter().enumerate() {
            let image = plan.image(i as u64);
            assert_eq!(frame["file"], plan.file_name(&image));
            assert_eq!(frame["scene"], SceneIdentity::of(&plan.scene(&image)).hex());
            assert_eq!(frame.as_object().unwrap().len(), 2);
        }
        // Read back as a rerun reads it: this job's, so nothing is written again.
        assert!(!prepare(&plan, false).unwrap().written);
    }

    #[test]
    fn a_frame_is_done_under_either_spelling_of_its_scene_hash() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("f.png");
        let mut scene = Scene::default_scene();
        (scene.width, scene.height) = (4, 2);
        let hash = SceneIdentity::of(&scene).hex();
        assert_eq!(frame_state(&path, &scene, &hash), FrameState::Missing);
        for (key, kind) in [("bumpmap-scene-sha256", "tEXt"), ("bumpmap:scene-sha256", "iTXt")] {
            frame_with(&path, &[(key, &hash, kind)]);
            assert_eq!(frame_state(&path, &scene, &hash), FrameState::Done, "{key}");
            frame_with(&path, &[(key, &"0".repeat(64), kind)]);
            assert_eq!(
                frame_state(&path, &scene, &hash),
                FrameState::Stale("it shows another scene (its scene hash differs)".into()),
                "{key}"
            );
        }
        frame_with(&path, &[("Comment", &hash, "tEXt")]);
        assert_eq!(
            frame_state(&path, &scene, &hash),
            FrameState::Stale("it records no scene hash (bumpmap:scene-sha256)".into())
        );
    }
}
