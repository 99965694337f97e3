//! Golden images and what they remember about how they were made.
//!
//! A golden is an 8-bit RGB PNG, the same pixels `bumpmap render` writes for its
//! scene, with the record every bumpmap PNG has ([`crate::png_io::record`]: the
//! scene's identity, the device and driver, `Software`), and, beyond a frame's, the
//! resolved scene itself. A frame of `bumpmap render` copied into a suite is thus a
//! golden that recognizes its scene.
//!
//! Why: a failure can then say *why* it may have failed: the scene changed since its
//! golden was made (and which keys), or the golden was made on another device or
//! driver. The identity is of the resolved scene, not of the file
//! ([`crate::scene::identity`]), so comments, key order and the `[regress]`
//! tolerances do not count as a change, and a default that changes does. There is no
//! timestamp, so a golden written again from the same pixels on the same device is
//! the same file.

use crate::png_io::{self, Pixels, PngOptions, Record};
use crate::scene::identity::recorded_files;
use image::RgbaImage;
use std::path::{Path, PathBuf};

/// The compression of goldens: zlib's best (they live in repositories).
pub const GOLDEN_PNG_LEVEL: u8 = png_io::MAX_PNG_LEVEL;

/// A golden as read: its pixels (as `bumpmap diff` and pixelmatch see them) and
/// its record.
#[derive(Clone, Debug)]
pub struct Golden {
    /// The pixels, RGBA8.
    pub image: RgbaImage,
    /// What it records: scene identity and text, device, driver.
    pub meta: Record,
}

/// A golden that exists but cannot be read as a PNG.
#[derive(Debug, thiserror::Error)]
#[error("{}: {message}", path.display())]
pub struct GoldenError {
    /// The golden's path.
    pub path: PathBuf,
    /// Why it cannot be read.
    pub message: String,
}

/// Reads a golden: `Ok(None)` when there is no file at `path`.
pub fn read_golden(path: &Path) -> Result<Option<Golden>, GoldenError> {
    let fail = |message: String| GoldenError { path: path.to_path_buf(), message };
    let bytes = match std::fs::read(path) {
        Ok(bytes) => bytes,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
        Err(e) => return Err(fail(format!("cannot read the golden image: {e}"))),
    };
    if bytes.starts_with(b"version https://git-lfs.github.com/spec/") {
        return Err(fail("a Git LFS pointer, not a PNG: fetch the goldens with `git lfs pull`".into()));
    }
    let png = png_io::decode_png(&bytes).map_err(|e| fail(format!("not a readable golden image: {e}")))?;
    Ok(Some(Golden { image: png.image, meta: png.record }))
}

/// Writes a golden atomically: the RGB of `image` (its alpha, the coverage,
/// dropped) with `meta`, so a reader (or an interrupted run) sees the old file or
/// the new one, never a mix.
pub fn write_golden(path: &Path, image: &RgbaImage, meta: &Record) -> Result<(), crate::output::OutputError> {
    let mut rgb = Vec::new();
    png_io::push_rgb(image.as_raw(), &mut rgb);
    let pixels = Pixels { width: image.width(), height: image.height(), color: png_io::ColorType::Rgb, bytes: &rgb };
    png_io::write_png(path, &pixels, &PngOptions { level: GOLDEN_PNG_LEVEL, fsync: false }, meta)
}

/// What changed between the scene a golden was made from and the scene now, as
/// `key old → new` (both the resolved scene as recorded,
/// [`crate::scene::identity::recorded`]: one `key = value` a line under `[table]`
/// headers, then a line per named file with its SHA-256), and `file <path> changed`
/// for a named file whose contents did; at most `limit` of them and a count of
/// the rest.
pub fn scene_changes(old: &str, new: &str, limit: usize) -> Vec<String> {
    let (old_files, new_files) = (recorded_files(old), recorded_files(new));
    let (old, new) = (keys_of(old), keys_of(new));
    let mut changes = Vec::new();

    for (key, value) in &new {
        match old.iter().find(|(k, _)| k == key) {
            Some((_, was)) if was != value => changes.push(format!("{key} {was} → {value}")),
            Some(_) => {}
            None => changes.push(format!("{key} = {value} (new)")),
        }
    }
    for (key, value) in &old {
        if !new.iter().any(|(k, _)| k == key) {
            changes.push(format!("{key} = {value} (gone)"));
        }
    }
    let short = |hex: &str| hex.chars().take(12).collect::<String>();
    for (path, hash) in &new_files {
        match old_files.iter().find(|(p, _)| p == path) {
            Some((_, was)) if was != hash => {
                changes.push(format!("file {path} changed (sha256 {}… → {}…)", short(was), short(hash)))
            }
            Some(_) => {}
            None => changes.push(format!("file {path} (new)")),
        }
    }
    for (path, _) in &old_files {
        if !new_files.iter().any(|(p, _)| p == path) {
            changes.push(format!("file {path} (gone)"));
        }
    }
    if changes.len() > limit {
        let rest = changes.len() - limit;
        changes.truncate(limit);
        changes.push(format!("and {rest} more"));
    }
    changes
}

/// `(table.key, value)` pairs of a resolved scene's TOML, in order.
fn keys_of(toml: &str) -> Vec<(String, String)> {
    let mut table = String::new();
    let mut out = Vec::new();
    for line in toml.lines().map(str::trim) {
        if let Some(name) = line.strip_prefix('[').and_then(|l| l.strip_suffix(']')) {
            table = name.trim().to_owned();
        } else if let Some((key, value)) = line.split_once(" = ") {
            let key = if table.is_empty() { key.trim().to_owned() } else { format!("{table}.{}", key.trim()) };
            out.push((key, value.trim().to_owned()));
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::Scene;

    #[test]
    fn a_golden_round_trips_its_pixels_and_its_record() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("g.png");
        let scene = Scene::default_scene();
        let meta = Record::of_scene(&scene, &crate::png_io::record::tests::device());
        let mut image = RgbaImage::from_pixel(5, 3, image::Rgba([10, 20, 30, 0]));
        image.put_pixel(1, 1, image::Rgba([200, 100, 50, 255]));
        write_golden(&path, &image, &meta).unwrap();
        let back = read_golden(&path).unwrap().expect("written");
        assert_eq!(back.meta, meta);
        // RGB on disk: the coverage alpha is dropped, every pixel opaque.
        assert_eq!(*back.image.get_pixel(0, 0), image::Rgba([10, 20, 30, 255]));
        assert_eq!(*back.image.get_pixel(1, 1), image::Rgba([200, 100, 50, 255]));
        assert_eq!(meta.scene_sha256.as_deref().map(str::len), Some(64));
        assert_eq!(meta.driver.as_deref(), Some("llvmpipe Mesa 22.3.6 (LLVM 15.0.6)"));
        // The same pixels and record make the same bytes (no timestamp).
        let again = dir.path().join("again.png");
        write_golden(&again, &image, &meta).unwrap();
        assert_eq!(std::fs::read(&again).unwrap(), std::fs::read(&path).unwrap());
    }

    #[test]
    fn missing_is_none_and_unreadable_files_are_errors_naming_them() {
        let dir = tempfile::tempdir().unwrap();
        assert!(read_golden(&dir.path().join("none.png")).unwrap().is_none());
        let junk = dir.path().join("junk.png");
        std::fs::write(&junk, b"\x89PNG\r\n\x1a\nnot really").unwrap();
        let e = read_golden(&junk).unwrap_err().to_string();
        assert!(e.starts_with(&format!("{}: not a readable golden image", junk.display())), "{e}");
        let lfs = dir.path().join("lfs.png");
        std::fs::write(&lfs, "version https://git-lfs.github.com/spec/v1\noid sha256:abc\nsize 12\n").unwrap();
        let e = read_golden(&lfs).unwrap_err().to_string();
        assert!(e.ends_with("lfs.png: a Git LFS pointer, not a PNG: fetch the goldens with `git lfs pull`"), "{e}");
    }

    #[test]
    fn scene_changes_name_a_named_file_whose_contents_changed() {
        let text = "[mesh]\nshape = \"gltf\"\npath = \"a.glb\"\n";
        let old = format!("{text}# file a.glb sha256 {}\n# file b.png sha256 {}\n", "1".repeat(64), "2".repeat(64));
        let new = format!("{text}# file a.glb sha256 {}\n# file c.png sha256 {}\n", "3".repeat(64), "2".repeat(64));
        assert_eq!(
            scene_changes(&old, &new, 4),
            ["file a.glb changed (sha256 111111111111… → 333333333333…)", "file c.png (new)", "file b.png (gone)"]
        );
        assert!(scene_changes(&old, &old, 4).is_empty());
    }

    #[test]
    fn scene_changes_list_keys_with_old_and_new_values() {
        let a = Scene::default_scene();
        let mut b = a.clone();
        b.width = 64;
        b.bump = b.bump.at_time(0.25);
        let changes = scene_changes(&a.to_toml(), &b.to_toml(), 4);
        assert_eq!(changes, ["width 512 → 64", "bump.time 0.0 → 0.25"]);
        let c = Scene::parse(&a.to_toml(), "c", &["mesh.shape=sphere".into()]).unwrap();
        let changes = scene_changes(&a.to_toml(), &c.to_toml(), 2);
        assert_eq!(changes[0], "mesh.shape \"plane\" → \"sphere\"");
        assert_eq!(changes.len(), 3, "{changes:?}");
        assert!(changes[2].starts_with("and ") && changes[2].ends_with(" more"), "{changes:?}");
    }
}
