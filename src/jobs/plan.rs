//! A job as a list of images: each index names one grid point, one convention and
//! one frame, in that order (the frames of one sequence are consecutive), and the
//! shards partition the indices.
//!
//! Nothing here holds pixels or a list of the images: an image's scene and file name
//! are computed from its index when needed, so a plan of a million frames costs the
//! grid points' scenes and nothing per frame.

use super::pattern::{file_safe, Destination, NameParts, Pattern};
use super::spec::{Animation, JobSpec, MAX_JOB_IMAGES};
use super::JobError;
use crate::scene::{Convention, Scene, MAX_TIME};
use std::path::{Path, PathBuf};

/// One grid point: its scene and, for each varied key, its value in file names.
#[derive(Clone, Debug)]
struct Point {
    scene: Scene,
    /// `key=value` of each varied key, for messages.
    overrides: Vec<String>,
    /// File-safe values, in axis order.
    values: Vec<String>,
}

/// One image of a job.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Image {
    /// Its position in the job, `0..plan.len()`: grid point, then convention, then frame.
    pub index: u64,
    /// The grid point, in grid order.
    pub point: usize,
    /// The convention it is rendered in.
    pub convention: Convention,
    /// The frame number (from `start`; 0 without an animation).
    pub frame: u64,
}

/// The images of a job and where each one goes.
#[derive(Clone, Debug)]
pub struct Plan {
    stem: String,
    points: Vec<Point>,
    keys: Vec<String>,
    conventions: Option<Vec<Convention>>,
    animation: Option<Animation>,
    folder: PathBuf,
    pattern: Pattern,
    /// The destination is one `.png` file.
    single_file: bool,
    images: u64,
    /// Things worth a warning (every frame the same, …).
    pub warnings: Vec<String>,
    /// The job as given, for the manifest.
    pub description: serde_json::Value,
    /// The shard count of the job file, for a scheduler's array index.
    pub shards: Option<u32>,
}

impl Plan {
    /// Resolves every grid point's scene (each checked: an impossible combination is
    /// reported before anything renders) and checks the sizes, times and pattern.
    pub fn new(spec: &JobSpec) -> Result<Plan, JobError> {
        let keys: Vec<String> = spec.grid.axes.iter().map(|a| a.key.clone()).collect();
        let points = grid_points(spec)?;
        let images = count_images(spec, points.len())?;
        let (folder, pattern, single_file) = destination(spec, &keys, images)?;
        check_pattern_keys(&pattern, &keys)?;
        let warnings = check_animation(spec, &points)?;
        Ok(Plan {
            stem: spec.stem.clone(),
            points,
            keys,
            conventions: spec.conventions.clone(),
            animation: spec.animation,
            folder,
            description: description(spec, &pattern),
            pattern,
            single_file,
            images,
            warnings,
            shards: spec.shards,
        })
    }

    /// How many images.
    pub fn len(&self) -> u64 {
        self.images
    }

    /// Whether it has no image (never: a job has at least one).
    pub fn is_empty(&self) -> bool {
        self.images == 0
    }

    /// The folder the images (and a resumable job's manifest) go into.
    pub fn folder(&self) -> &Path {
        &self.folder
    }

    /// The pattern naming each image in [`Plan::folder`].
    pub fn pattern(&self) -> &Pattern {
        &self.pattern
    }

    /// Whether the destination is one `.png` file (no manifest, written over).
    pub fn is_single_file(&self) -> bool {
        self.single_file
    }

    /// The frames of each sequence, `None` for a job of still images.
    pub fn animation(&self) -> Option<Animation> {
        self.animation
    }

    /// How many grid points (1 without a grid).
    pub fn points(&self) -> usize {
        self.points.len()
    }

    /// Each grid point's scene (one without a grid), before its convention and time.
    pub fn point_scenes(&self) -> impl Iterator<Item = &Scene> {
        self.points.iter().map(|p| &p.scene)
    }

    /// How many conventions each point is rendered in.
    pub fn conventions_per_point(&self) -> usize {
        self.conventions.as_ref().map_or(1, Vec::len)
    }

    fn frames(&self) -> u64 {
        self.animation.map_or(1, |a| a.frames as u64)
    }

    /// Image `index` (`< len()`): point-major, then convention, then frame.
    pub fn image(&self, index: u64) -> Image {
        let frames = self.frames();
        let per_point = self.conventions_per_point() as u64;
        let (sequence, f) = (index / frames, index % frames);
        let (point, c) = ((sequence / per_point) as usize, (sequence % per_point) as usize);
        let convention = match &self.conventions {
            Some(list) => list[c],
            None => self.points[point].scene.convention,
        };
        Image { index, point, convention, frame: self.animation.map_or(0, |a| a.start as u64) + f }
    }

    /// The scene of an image: its point's, in its convention, at its frame's time.
    pub fn scene(&self, image: &Image) -> Scene {
        let mut scene = self.points[image.point].scene.clone();
        scene.convention = image.convention;
        if let (Some(a), Some(t0)) = (self.animation, scene.bump.time()) {
            scene.bump = scene.bump.at_time(t0 + image.frame as f64 / a.fps);
        }
        scene
    }

    /// The image's name, relative to the folder.
    pub fn file_name(&self, image: &Image) -> String {
        let point = &self.points[image.point];
        let values: Vec<(&str, &str)> =
            self.keys.iter().map(String::as_str).zip(point.values.iter().map(String::as_str)).collect();
        self.pattern.render(&NameParts {
            scene: &self.stem,
            convention: image.convention.name(),
            frame: image.frame,
            values: &values,
        })
    }

    /// Where the image is written.
    pub fn path(&self, image: &Image) -> PathBuf {
        self.folder.join(self.file_name(image))
    }

    /// The image in words, for messages: `frame 12 (eye, mesh.subdivisions=8)`.
    pub fn describe(&self, image: &Image) -> String {
        let mut what = vec![image.convention.name().to_string()];
        what.extend(self.points[image.point].overrides.iter().cloned());
        match self.animation {
            Some(_) => format!("frame {} ({})", image.frame, what.join(", ")),
            None => format!("the image ({})", what.join(", ")),
        }
    }

    /// Checks that no two images share a file name, over the whole job (a hash of
    /// each name, sorted: 16 bytes an image while it runs).
    pub fn check_names(&self) -> Result<(), JobError> {
        use std::hash::{Hash, Hasher};
        let mut hashes: Vec<(u64, u64)> = (0..self.images)
            .map(|i| {
                let mut h = std::collections::hash_map::DefaultHasher::new();
                self.file_name(&self.image(i)).hash(&mut h);
                (h.finish(), i)
            })
            .collect();
        hashes.sort_unstable();
        for pair in hashes.windows(2) {
            let (a, b) = (self.image(pair[0].1), self.image(pair[1].1));
            if pair[0].0 != pair[1].0 || self.file_name(&a) != self.file_name(&b) {
                continue;
            }
            let mut missing = Vec::new();
            if a.frame != b.frame && !self.pattern.has_frame() {
                missing.push("{frame:04}".to_string());
            }
            if a.convention != b.convention && !self.pattern.has_convention() {
                missing.push("{convention}".to_string());
            }
            let (pa, pb) = (&self.points[a.point], &self.points[b.point]);
            for (k, key) in self.keys.iter().enumerate() {
                if pa.overrides[k] != pb.overrides[k] && !self.pattern.keys().any(|p| p == key) {
                    missing.push(format!("{{{key}}}"));
                }
            }
            let fix = if missing.is_empty() {
                "their values look alike in a file name; put something between the placeholders".to_string()
            } else {
                format!("add {} to it", missing.join(" and "))
            };
            return Err(JobError::Invalid(format!(
                "output pattern {} gives two images one file name, {}: {} and {}; {fix}",
                self.pattern.as_str(),
                self.file_name(&a),
                self.describe(&a),
                self.describe(&b)
            )));
        }
        Ok(())
    }
}

/// Every grid point's scene, each checked (one point, the job's scene, without a grid).
fn grid_points(spec: &JobSpec) -> Result<Vec<Point>, JobError> {
    // Each image's scene is a clone of its point's: keep only the origins that a
    // later check (the image size against a device's limit) needs.
    let lean = |mut scene: Scene| {
        scene.origins.retain(|k, _| k == "width" || k == "height");
        scene
    };
    if spec.grid.is_empty() {
        return Ok(vec![Point { scene: lean(spec.scene.clone()), overrides: Vec::new(), values: Vec::new() }]);
    }
    let base = spec.scene.to_toml();
    let origin = format!("{} (the resolved scene)", spec.origin);
    // Read again where the scene came from: its file paths are relative to it.
    let folder = Some(spec.scene.base.as_path());
    spec.grid.validate(&base, &origin, folder, &[])?;
    (0..spec.grid.len())
        .map(|n| {
            let overrides = spec.grid.overrides(n);
            let scene = spec
                .grid
                .scene(&base, &origin, folder, &[], n)
                .map_err(|e| JobError::Invalid(format!("grid point {} ({}): {e}", n, overrides.join(", "))))?;
            let coords = spec.grid.coordinates(n);
            let values = coords.iter().zip(&spec.grid.axes).map(|(&i, a)| file_safe(&a.values[i])).collect();
            Ok(Point { scene: lean(scene), overrides, values })
        })
        .collect()
}

/// Points × conventions × frames, at most [`MAX_JOB_IMAGES`].
fn count_images(spec: &JobSpec, points: usize) -> Result<u64, JobError> {
    let conventions_per_point = spec.conventions.as_ref().map_or(1, Vec::len) as u64;
    let frames = spec.animation.map_or(1, |a| a.frames as u64);
    let images = points as u64 * conventions_per_point * frames;
    if images > MAX_JOB_IMAGES {
        return Err(JobError::Invalid(format!(
            "the job has {images} images ({points} grid points x {conventions_per_point} conventions x {frames} \
             frames), more than the {MAX_JOB_IMAGES} allowed; split it into several jobs"
        )));
    }
    Ok(images)
}

/// The folder, the pattern (the default for the varied keys and frames if none was
/// given) and whether the destination is one file, which takes one image only.
fn destination(spec: &JobSpec, keys: &[String], images: u64) -> Result<(PathBuf, Pattern, bool), JobError> {
    match &spec.destination {
        Destination::Folder { folder, pattern } => {
            let last = spec.animation.map(|a| a.start as u64 + a.frames as u64 - 1);
            let keys: Vec<&str> = keys.iter().map(String::as_str).collect();
            let pattern = pattern.clone().unwrap_or_else(|| Pattern::default_for(&keys, last));
            Ok((folder.clone(), pattern, false))
        }
        Destination::File(path) => {
            if images > 1 {
                // The folder the file's name proposes, and in it the default names, which
                // tell every image apart.
                let folder = format!("{}/", path.with_extension("").display());
                let last = spec.animation.map(|a| a.start as u64 + a.frames as u64 - 1);
                let keys: Vec<&str> = keys.iter().map(String::as_str).collect();
                let pattern = Pattern::default_for(&keys, last);
                return Err(JobError::Invalid(format!(
                    "{}: {images} images are written (both conventions, frames or a grid); give a folder, e.g. \
                     {folder}, or a pattern, e.g. '{folder}{}'",
                    path.display(),
                    pattern.as_str()
                )));
            }
            let name = path.file_name().map_or("image.png".into(), |n| n.to_string_lossy().into_owned());
            let folder = path.parent().map_or_else(PathBuf::new, Path::to_path_buf);
            Ok((folder, Pattern::literal(&name), true))
        }
    }
}

/// Every key placeholder of the pattern names a varied key.
fn check_pattern_keys(pattern: &Pattern, keys: &[String]) -> Result<(), JobError> {
    let Some(key) = pattern.keys().find(|key| !keys.iter().any(|k| k == key)) else { return Ok(()) };
    let hint = crate::scene::reader::did_you_mean(key, "", keys.iter().map(String::as_str));
    let varied = if keys.is_empty() {
        "this job varies no key".to_string()
    } else {
        format!("the varied keys are {}", keys.join(", "))
    };
    Err(JobError::Invalid(format!(
        "output pattern {}: {{{key}}} is not a varied key{hint}; {varied}",
        pattern.as_str()
    )))
}

/// An animation's first and last frames stay within the animation time's range;
/// warns about patterns that do not move (every frame the same).
fn check_animation(spec: &JobSpec, points: &[Point]) -> Result<Vec<String>, JobError> {
    let mut warnings = Vec::new();
    let Some(a) = spec.animation else { return Ok(warnings) };
    for p in points {
        let Some(t0) = p.scene.bump.time() else {
            let name = p.scene.bump.name();
            let w = format!("bump.pattern = \"{name}\" does not move with time: every frame is the same");
            if !warnings.contains(&w) {
                warnings.push(w);
            }
            continue;
        };
        for n in [a.start as u64, a.start as u64 + a.frames as u64 - 1] {
            let t = t0 + n as f64 / a.fps;
            if !t.is_finite() || t.abs() > MAX_TIME {
                return Err(JobError::Invalid(format!(
                    "frame {n} is at animation time {t}, beyond [-{MAX_TIME}, {MAX_TIME}]: \
                     use fewer frames, a lower start or a higher fps"
                )));
            }
        }
    }
    Ok(warnings)
}

/// The job as given, for the manifest.
fn description(spec: &JobSpec, pattern: &Pattern) -> serde_json::Value {
    serde_json::json!({
        "scene": spec.stem,
        "set": spec.set,
        "vary": spec.grid.axes.iter().map(|a| format!("{}={}", a.key, a.values.join(","))).collect::<Vec<_>>(),
        "conventions": spec.conventions.as_ref().map(|cs| cs.iter().map(|c| c.name()).collect::<Vec<_>>()),
        "frames": spec.animation.map(|a| a.frames),
        "fps": spec.animation.map(|a| a.fps),
        "start": spec.animation.map(|a| a.start),
        "output": pattern.as_str(),
    })
}
