//! Golden images and what they remember about how they were made.
//!
//! A golden is an 8-bit RGB PNG, the same pixels `bumpmap render` writes for its
//! scene, with text chunks (before the image data) that record:
//!
//! | keyword | value |
//! |---|---|
//! | `bumpmap:scene-sha256` | sha256 (hex) of the resolved scene, [`Scene::to_toml`] |
//! | `bumpmap:device` | the Vulkan device's name, e.g. `llvmpipe (LLVM 15.0.6, 256 bits)` |
//! | `bumpmap:driver` | the driver's name and version, e.g. `llvmpipe Mesa 22.3.6 (LLVM 15.0.6)` |
//! | `bumpmap:scene` | the resolved scene itself (zTXt, compressed) |
//! | `Software` | `bumpmap <version>` |
//!
//! Why: a failure can then say *why* it may have failed: the scene changed since its
//! golden was made (and which keys), or the golden was made on another device or
//! driver. The hash is of the resolved scene, not of the file, so comments,
//! key order and the `[regress]` tolerances do not count as a change, and a default
//! that changes does. There is no timestamp, so a golden written again from the
//! same pixels on the same device is the same file.

use crate::gpu::DeviceInfo;
use crate::scene::Scene;
use image::RgbaImage;
use sha2::{Digest, Sha256};
use std::path::{Path, PathBuf};

/// The text-chunk keywords of a golden's record (see the module notes).
pub const KEY_SCENE_HASH: &str = "bumpmap:scene-sha256";
/// The Vulkan device's name.
pub const KEY_DEVICE: &str = "bumpmap:device";
/// The driver's name and version.
pub const KEY_DRIVER: &str = "bumpmap:driver";
/// The resolved scene (zTXt).
pub const KEY_SCENE: &str = "bumpmap:scene";
/// PNG's registered keyword for the program that wrote the file.
pub const KEY_SOFTWARE: &str = "Software";

/// What a golden records about how it was made; `None` for what it does not say (a
/// golden made by another tool records nothing).
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct GoldenMeta {
    /// sha256 (hex) of the resolved scene's TOML.
    pub scene_sha256: Option<String>,
    /// The Vulkan device's name.
    pub device: Option<String>,
    /// The driver's name and version ([`driver_of`]).
    pub driver: Option<String>,
    /// The resolved scene's TOML.
    pub scene: Option<String>,
    /// `bumpmap <version>`.
    pub software: Option<String>,
}

impl GoldenMeta {
    /// The record of `scene` rendered on `device` by this bumpmap.
    pub fn new(scene: &Scene, device: &DeviceInfo) -> GoldenMeta {
        let toml = scene.to_toml();
        GoldenMeta {
            scene_sha256: Some(sha256_hex(&toml)),
            device: Some(device.name.clone()),
            driver: Some(driver_of(device)),
            scene: Some(toml),
            software: Some(format!("bumpmap {}", env!("CARGO_PKG_VERSION"))),
        }
    }
}

/// The driver as goldens record it: name and version string.
pub fn driver_of(device: &DeviceInfo) -> String {
    format!("{} {}", device.driver_name, device.driver_info).trim().to_owned()
}

/// sha256 (hex) of the resolved scene: the scene's content hash.
pub fn scene_hash(scene: &Scene) -> String {
    sha256_hex(&scene.to_toml())
}

fn sha256_hex(text: &str) -> String {
    Sha256::digest(text.as_bytes()).iter().map(|b| format!("{b:02x}")).collect()
}

/// A golden as read: its pixels (as `bumpmap diff` and pixelmatch see them) and
/// its record.
#[derive(Clone, Debug)]
pub struct Golden {
    pub image: RgbaImage,
    pub meta: GoldenMeta,
}

/// A golden that exists but cannot be read as a PNG.
#[derive(Debug, thiserror::Error)]
#[error("{}: {message}", path.display())]
pub struct GoldenError {
    pub path: PathBuf,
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
    let image = crate::diff::read_png(path).map_err(|e| fail(format!("not a readable golden image: {}", e.message)))?;
    let meta = read_meta(&bytes).map_err(|e| fail(format!("not a readable golden image: invalid PNG: {e}")))?;
    Ok(Some(Golden { image, meta }))
}

/// The text chunks of a PNG, anywhere in the file.
fn read_meta(bytes: &[u8]) -> Result<GoldenMeta, png::DecodingError> {
    let mut reader = png::Decoder::new(std::io::Cursor::new(bytes)).read_info()?;
    reader.finish()?;
    let info = reader.info();
    let mut texts: Vec<(String, String)> =
        info.uncompressed_latin1_text.iter().map(|c| (c.keyword.clone(), c.text.clone())).collect();
    for chunk in &info.compressed_latin1_text {
        let mut chunk = chunk.clone();
        chunk.decompress_text()?;
        texts.push((chunk.keyword.clone(), chunk.get_text()?));
    }
    for chunk in &info.utf8_text {
        let mut chunk = chunk.clone();
        chunk.decompress_text()?;
        texts.push((chunk.keyword.clone(), chunk.get_text()?));
    }
    let get = |key: &str| texts.iter().find(|(k, _)| k == key).map(|(_, v)| v.clone());
    Ok(GoldenMeta {
        scene_sha256: get(KEY_SCENE_HASH),
        device: get(KEY_DEVICE),
        driver: get(KEY_DRIVER),
        scene: get(KEY_SCENE),
        software: get(KEY_SOFTWARE),
    })
}

/// Encodes a golden: the RGB of `image` (its alpha, the coverage, dropped) as an
/// 8-bit PNG with the best zlib compression (goldens live in repositories) and
/// `meta` in text chunks before the image data.
pub fn encode_golden(image: &RgbaImage, meta: &GoldenMeta) -> Result<Vec<u8>, String> {
    let mut rgb = Vec::new();
    crate::output::push_rgb(image.as_raw(), &mut rgb);
    let mut out = Vec::new();
    let mut encoder = png::Encoder::new(&mut out, image.width(), image.height());
    encoder.set_color(png::ColorType::Rgb);
    encoder.set_depth(png::BitDepth::Eight);
    encoder.set_compression(png::Compression::High);
    let text = |e: png::EncodingError| format!("PNG encoding: {e}");
    let plain = [
        (KEY_SOFTWARE, &meta.software),
        (KEY_SCENE_HASH, &meta.scene_sha256),
        (KEY_DEVICE, &meta.device),
        (KEY_DRIVER, &meta.driver),
    ];
    for (key, value) in plain {
        if let Some(value) = value {
            encoder.add_itxt_chunk(key.into(), value.clone()).map_err(text)?;
        }
    }
    if let Some(scene) = &meta.scene {
        encoder.add_ztxt_chunk(KEY_SCENE.into(), scene.clone()).map_err(text)?;
    }
    let mut writer = encoder.write_header().map_err(text)?;
    writer.write_image_data(&rgb).map_err(text)?;
    writer.finish().map_err(text)?;
    Ok(out)
}

/// Writes a golden atomically: a reader (or an interrupted run) sees the old file
/// or the new one, never a mix.
pub fn write_golden(path: &Path, image: &RgbaImage, meta: &GoldenMeta) -> Result<(), crate::output::OutputError> {
    let bytes = encode_golden(image, meta)
        .map_err(|message| crate::output::OutputError { path: path.to_path_buf(), message })?;
    crate::output::write_file(path, &bytes)
}

/// What changed between the scene a golden was made from and the scene now, as
/// `key old → new` (both the resolved TOML `Scene::to_toml` writes: one
/// `key = value` a line under `[table]` headers), at most `limit` of them and a
/// count of the rest.
pub fn scene_changes(old: &str, new: &str, limit: usize) -> Vec<String> {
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

    fn device() -> DeviceInfo {
        DeviceInfo {
            index: 0,
            name: "llvmpipe (LLVM 15.0.6, 256 bits)".into(),
            device_type: "cpu".into(),
            driver_name: "llvmpipe".into(),
            driver_info: "Mesa 22.3.6 (LLVM 15.0.6)".into(),
            api_version: "1.3.230".into(),
            max_image_dimension_2d: 16384,
        }
    }

    #[test]
    fn a_golden_round_trips_its_pixels_and_its_record() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("g.png");
        let scene = Scene::default_scene();
        let meta = GoldenMeta::new(&scene, &device());
        let mut image = RgbaImage::from_pixel(5, 3, image::Rgba([10, 20, 30, 0]));
        image.put_pixel(1, 1, image::Rgba([200, 100, 50, 255]));
        write_golden(&path, &image, &meta).unwrap();
        let back = read_golden(&path).unwrap().expect("written");
        assert_eq!(back.meta, meta);
        // RGB on disk: the coverage alpha is dropped, every pixel opaque.
        assert_eq!(*back.image.get_pixel(0, 0), image::Rgba([10, 20, 30, 255]));
        assert_eq!(*back.image.get_pixel(1, 1), image::Rgba([200, 100, 50, 255]));
        assert_eq!(meta.scene_sha256.as_deref().map(str::len), Some(64));
        assert_eq!(meta.scene_sha256, Some(scene_hash(&scene)));
        assert_eq!(meta.driver.as_deref(), Some("llvmpipe Mesa 22.3.6 (LLVM 15.0.6)"));
        // The same pixels and record make the same bytes (no timestamp).
        assert_eq!(encode_golden(&image, &meta).unwrap(), std::fs::read(&path).unwrap());
    }

    #[test]
    fn the_hash_is_of_the_resolved_scene_not_of_its_text() {
        let plain = Scene::parse(
            "[mesh]\nshape = \"plane\"\n[bump]\npattern = \"none\"\n[shading]\nmodel = \"ads\"\n",
            "a",
            &[],
        )
        .unwrap();
        let commented = Scene::parse(
            "# a comment\n[shading]\nmodel = \"ads\"\nka = 0.1\n[bump]\npattern = \"none\"\n[mesh]\nshape = \"plane\"\n",
            "b",
            &[],
        )
        .unwrap();
        assert_eq!(scene_hash(&plain), scene_hash(&commented), "comments, order and explicit defaults");
        let changed = Scene::parse(
            "[mesh]\nshape = \"plane\"\n[bump]\npattern = \"none\"\n[shading]\nmodel = \"ads\"\n",
            "c",
            &["shading.ka=0.2".into()],
        )
        .unwrap();
        assert_ne!(scene_hash(&plain), scene_hash(&changed));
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
