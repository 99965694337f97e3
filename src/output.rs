//! Writing images without ever leaving a half-written file.
//!
//! Each PNG is encoded into a temporary file beside its destination and renamed
//! over it, so a reader (or a crashed job) sees either the old file or the new one.
//! The temporary files being written are registered, so an interrupt handler can
//! remove them ([`remove_temporaries`]) before the process exits.
//!
//! A command that writes a whole folder (`compare`, `sweep`) writes it into a
//! [`StagedDir`] beside the destination and moves it into place when every file is
//! complete, so an error or an interrupt leaves the destination as it was.
//!
//! Durability: the rename is always atomic; `fsync` of the file before the rename
//! is an option ([`PngOptions::fsync`]), off by default because it costs a disk
//! round trip per file. Without it a power loss right after a write may lose that
//! file's new contents (never the old file's, on filesystems that order the rename
//! after the data, as ext4 does for a rename over an existing file).

use image::ExtendedColorType;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::Mutex;

#[derive(Debug, thiserror::Error)]
#[error("cannot write {path}: {message}")]
pub struct OutputError {
    pub path: PathBuf,
    pub message: String,
}

/// How PNGs are encoded and written.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct PngOptions {
    /// zlib effort: fast by default (renders are large and smooth; see the bench).
    pub compression: image::codecs::png::CompressionType,
    /// `fsync` each file before renaming it into place.
    pub fsync: bool,
}

impl Default for PngOptions {
    fn default() -> Self {
        PngOptions { compression: image::codecs::png::CompressionType::Fast, fsync: false }
    }
}

static TEMPORARIES: Mutex<Vec<PathBuf>> = Mutex::new(Vec::new());
static TEMPORARY_DIRS: Mutex<Vec<PathBuf>> = Mutex::new(Vec::new());

fn temporaries() -> std::sync::MutexGuard<'static, Vec<PathBuf>> {
    TEMPORARIES.lock().unwrap_or_else(|e| e.into_inner())
}

fn temporary_dirs() -> std::sync::MutexGuard<'static, Vec<PathBuf>> {
    TEMPORARY_DIRS.lock().unwrap_or_else(|e| e.into_inner())
}

/// Removes every temporary file being written and every staging folder right now
/// (for an interrupt handler that is about to exit).
pub fn remove_temporaries() {
    for path in temporaries().drain(..) {
        let _ = std::fs::remove_file(path);
    }
    for path in temporary_dirs().drain(..) {
        let _ = std::fs::remove_dir_all(path);
    }
}

/// A folder written whole or not at all.
///
/// Files go into a hidden staging folder beside the destination
/// (`.bumpmap-<name>-XXXX.tmp`); [`commit`](Self::commit) moves them into place: a
/// destination that does not exist yet is the staging folder renamed, one that
/// exists gets each file renamed into it (replacing a file of the same name, leaving
/// other files alone). Dropped without a commit (an error, an interrupt), the
/// staging folder is removed and the destination is as it was.
pub struct StagedDir {
    target: PathBuf,
    staging: Option<tempfile::TempDir>,
    staging_path: PathBuf,
}

impl StagedDir {
    /// Stages a folder for `target`, which must be a folder or not exist.
    pub fn new(target: &Path) -> Result<StagedDir, OutputError> {
        let fail = |message: String| OutputError { path: target.to_path_buf(), message };
        if target.exists() && !target.is_dir() {
            return Err(fail("it exists and is not a folder".into()));
        }
        let name = target
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .ok_or_else(|| fail("the output folder needs a name (not `..` or `/`)".into()))?;
        let parent = match target.parent() {
            Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
            _ => PathBuf::from("."),
        };
        std::fs::create_dir_all(&parent)
            .map_err(|e| fail(format!("cannot create folder {}: {e}", parent.display())))?;
        let staging = tempfile::Builder::new()
            .prefix(&format!(".bumpmap-{name}-"))
            .suffix(".tmp")
            .tempdir_in(&parent)
            .map_err(|e| fail(format!("cannot create a staging folder in {}: {e}", parent.display())))?;
        let staging_path = staging.path().to_path_buf();
        temporary_dirs().push(staging_path.clone());
        Ok(StagedDir { target: target.to_path_buf(), staging: Some(staging), staging_path })
    }

    /// Where to write the files.
    pub fn path(&self) -> &Path {
        self.staging.as_ref().expect("live until commit").path()
    }

    /// The destination.
    pub fn target(&self) -> &Path {
        &self.target
    }

    /// Moves the staged files into the destination; returns their final paths, sorted.
    pub fn commit(mut self) -> Result<Vec<PathBuf>, OutputError> {
        let staging = self.staging.take().expect("committed once");
        let fail = |path: &Path, message: String| OutputError { path: path.to_path_buf(), message };
        let mut names: Vec<std::ffi::OsString> = std::fs::read_dir(staging.path())
            .and_then(|entries| entries.map(|e| e.map(|e| e.file_name())).collect())
            .map_err(|e| fail(staging.path(), e.to_string()))?;
        names.sort();
        let moved = if self.target.is_dir() {
            for name in &names {
                let to = self.target.join(name);
                std::fs::rename(staging.path().join(name), &to).map_err(|e| fail(&to, e.to_string()))?;
            }
            Ok(())
        } else {
            let path = staging.keep();
            std::fs::rename(&path, &self.target).map_err(|e| {
                let _ = std::fs::remove_dir_all(&path);
                fail(&self.target, e.to_string())
            })
        };
        self.unregister();
        moved?;
        Ok(names.iter().map(|n| self.target.join(n)).collect())
    }

    fn unregister(&self) {
        temporary_dirs().retain(|p| p != &self.staging_path);
    }
}

impl Drop for StagedDir {
    fn drop(&mut self) {
        if let Some(staging) = self.staging.take() {
            drop(staging); // removes the folder
            self.unregister();
        }
    }
}

/// Writes `image` as an RGBA PNG to `path` atomically, creating missing parent folders.
pub fn write_png(path: &Path, image: &image::RgbaImage) -> Result<(), OutputError> {
    let (w, h) = image.dimensions();
    write_png_bytes(path, w, h, ExtendedColorType::Rgba8, image.as_raw(), &PngOptions::default())
}

/// Writes packed 8-bit pixels (`Rgb8` or `Rgba8` rows) as a PNG to `path` atomically.
pub fn write_png_bytes(
    path: &Path,
    width: u32,
    height: u32,
    color: ExtendedColorType,
    bytes: &[u8],
    options: &PngOptions,
) -> Result<(), OutputError> {
    write_atomically(path, options.fsync, |writer| {
        let encoder = image::codecs::png::PngEncoder::new_with_quality(
            writer,
            options.compression,
            image::codecs::png::FilterType::Adaptive,
        );
        image::ImageEncoder::write_image(encoder, bytes, width, height, color).map_err(|e| format!("PNG encoding: {e}"))
    })
}

/// Writes `bytes` to `path` atomically (a temporary file beside it, renamed over it).
pub fn write_file(path: &Path, bytes: &[u8]) -> Result<(), OutputError> {
    write_atomically(path, false, |writer| writer.write_all(bytes).map_err(|e| e.to_string()))
}

/// Writes `path` atomically: `write` fills a temporary file beside it (registered
/// for [`remove_temporaries`]), which is flushed, optionally `fsync`ed, and renamed
/// over `path`. Missing parent folders are created. On any error (from `write` too)
/// the temporary file is removed and `path` is untouched.
pub fn write_atomically(
    path: &Path,
    fsync: bool,
    write: impl FnOnce(&mut dyn Write) -> Result<(), String>,
) -> Result<(), OutputError> {
    let fail = |message: String| OutputError { path: path.to_path_buf(), message };
    let parent = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    std::fs::create_dir_all(parent).map_err(|e| fail(format!("cannot create folder {}: {e}", parent.display())))?;
    let suffix = match path.extension() {
        Some(e) => format!(".{}.tmp", e.to_string_lossy()),
        None => ".tmp".to_owned(),
    };
    let mut builder = tempfile::Builder::new();
    // A temporary file is private (0600) by default; the result is an ordinary
    // output file, so ask for 0666 and let the umask decide, as for any new file.
    #[cfg(unix)]
    builder.permissions(std::os::unix::fs::PermissionsExt::from_mode(0o666));
    let mut file = builder
        .prefix(".bumpmap-")
        .suffix(&suffix)
        .tempfile_in(parent)
        .map_err(|e| fail(format!("cannot create a temporary file in {}: {e}", parent.display())))?;
    let temp = file.path().to_path_buf();
    temporaries().push(temp.clone());
    let result = (|| {
        {
            let mut writer = std::io::BufWriter::with_capacity(1 << 16, file.as_file_mut());
            write(&mut writer).map_err(fail)?;
            writer.flush().map_err(|e| fail(e.to_string()))?;
        }
        if fsync {
            file.as_file().sync_all().map_err(|e| fail(e.to_string()))?;
        }
        Ok(())
    })();
    let persisted = result.and_then(|()| file.persist(path).map(drop).map_err(|e| fail(e.error.to_string())));
    temporaries().retain(|p| p != &temp);
    persisted
}

/// Where `render` writes.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum OutputTarget {
    /// One `.png` file.
    File(PathBuf),
    /// A folder that receives `<scene>-<convention>[-<frame>].png`.
    Folder(PathBuf),
}

impl OutputTarget {
    /// `-o`: a name ending in `.png` is a file; an existing folder or a name ending in
    /// `/` is a folder; anything else (`a.jpg`, `out`) is an error that says so.
    pub fn parse(out: &Path) -> Result<OutputTarget, String> {
        let text = out.as_os_str().to_string_lossy();
        if out.is_dir() || text.ends_with('/') || text.ends_with(std::path::MAIN_SEPARATOR) {
            return Ok(OutputTarget::Folder(out.to_path_buf()));
        }
        if out.extension().is_some_and(|e| e.eq_ignore_ascii_case("png")) {
            return Ok(OutputTarget::File(out.to_path_buf()));
        }
        Err(format!(
            "-o {text}: not a .png file name and not a folder; give a file ending in .png, an existing folder, \
             or a folder name ending in / (e.g. -o {text}/)"
        ))
    }

    /// The path of one image: the file itself, or `<stem>-<convention>[-<frame>].png`
    /// in the folder, the frame number padded to `frame_digits`.
    pub fn image_path(&self, stem: &str, convention: &str, frame: Option<(u64, usize)>) -> PathBuf {
        match self {
            OutputTarget::File(path) => path.clone(),
            OutputTarget::Folder(dir) => match frame {
                Some((n, digits)) => dir.join(format!("{stem}-{convention}-{n:0digits$}.png")),
                None => dir.join(format!("{stem}-{convention}.png")),
            },
        }
    }
}

/// The width frame numbers are padded to: 4 digits, or the width of the last frame
/// number when that is wider, so that the names of any animation sort in order.
pub fn frame_digits(frames: u64) -> usize {
    let last = frames.saturating_sub(1);
    (last.checked_ilog10().unwrap_or(0) as usize + 1).max(4)
}

/// The RGB bytes of packed RGBA pixels (the alpha dropped).
pub fn rgb_from_rgba(rgba: &[u8], rgb: &mut Vec<u8>) {
    rgb.clear();
    rgb.reserve(rgba.len() / 4 * 3);
    for p in rgba.chunks_exact(4) {
        rgb.extend_from_slice(&p[..3]);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn writes_a_readable_png_and_leaves_no_temporary_file() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("sub/a.png");
        let img = image::RgbaImage::from_pixel(3, 2, image::Rgba([10, 20, 30, 255]));
        write_png(&path, &img).unwrap();
        let back = image::open(&path).unwrap().to_rgba8();
        assert_eq!(back, img);
        let names: Vec<_> =
            std::fs::read_dir(path.parent().unwrap()).unwrap().map(|e| e.unwrap().file_name()).collect();
        assert_eq!(names, vec![std::ffi::OsString::from("a.png")]);
        assert!(temporaries().is_empty());
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            // Same mode as a file made the ordinary way under the same umask.
            let plain = dir.path().join("plain");
            std::fs::write(&plain, b"").unwrap();
            let mode = |p: &Path| std::fs::metadata(p).unwrap().permissions().mode() & 0o777;
            assert_eq!(mode(&path), mode(&plain), "output mode {:o}", mode(&path));
        }
    }

    #[test]
    fn rgb_output_drops_alpha_and_round_trips() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("rgb.png");
        let rgba = [1, 2, 3, 0, 4, 5, 6, 255];
        let mut rgb = Vec::new();
        rgb_from_rgba(&rgba, &mut rgb);
        assert_eq!(rgb, [1, 2, 3, 4, 5, 6]);
        write_png_bytes(&path, 2, 1, ExtendedColorType::Rgb8, &rgb, &PngOptions { fsync: true, ..Default::default() })
            .unwrap();
        let back = image::open(&path).unwrap();
        assert_eq!(back.color(), image::ColorType::Rgb8);
        assert_eq!(back.to_rgb8().into_raw(), rgb);
    }

    #[test]
    fn unwritable_destination_is_an_error_and_the_old_file_survives() {
        let dir = tempfile::tempdir().unwrap();
        // A folder where the file should go: rename over it fails.
        let path = dir.path().join("taken.png");
        std::fs::create_dir(&path).unwrap();
        std::fs::write(path.join("keep"), b"old").unwrap();
        let img = image::RgbaImage::new(1, 1);
        let err = write_png(&path, &img).unwrap_err();
        assert!(err.to_string().contains("taken.png"), "{err}");
        assert_eq!(std::fs::read(path.join("keep")).unwrap(), b"old");
        let leftovers: Vec<_> = std::fs::read_dir(dir.path())
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .filter(|n| n.ends_with(".tmp"))
            .collect();
        assert!(leftovers.is_empty(), "temporary files left: {leftovers:?}");
    }

    fn names(dir: &Path) -> Vec<String> {
        let mut n: Vec<String> =
            std::fs::read_dir(dir).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
        n.sort();
        n
    }

    #[test]
    fn a_staged_folder_appears_whole_on_commit_and_not_at_all_without() {
        let dir = tempfile::tempdir().unwrap();
        let target = dir.path().join("out");
        // Dropped without a commit: nothing is left, not even the staging folder.
        let staged = StagedDir::new(&target).unwrap();
        write_file(&staged.path().join("a.txt"), b"half").unwrap();
        assert_eq!(names(dir.path()).len(), 1, "only the staging folder: {:?}", names(dir.path()));
        drop(staged);
        assert!(names(dir.path()).is_empty(), "{:?}", names(dir.path()));
        assert!(temporary_dirs().is_empty());
        // Committed to a new folder: the staging folder becomes it.
        let staged = StagedDir::new(&target).unwrap();
        write_file(&staged.path().join("a.txt"), b"one").unwrap();
        write_png(&staged.path().join("b.png"), &image::RgbaImage::new(1, 1)).unwrap();
        assert_eq!(staged.commit().unwrap(), [target.join("a.txt"), target.join("b.png")]);
        assert_eq!(names(dir.path()), ["out"]);
        assert_eq!(names(&target), ["a.txt", "b.png"]);
        // Committed into an existing folder: its files are replaced, others kept.
        std::fs::write(target.join("keep.txt"), b"mine").unwrap();
        let staged = StagedDir::new(&target).unwrap();
        write_file(&staged.path().join("a.txt"), b"two").unwrap();
        staged.commit().unwrap();
        assert_eq!(names(&target), ["a.txt", "b.png", "keep.txt"]);
        assert_eq!(std::fs::read(target.join("a.txt")).unwrap(), b"two");
        assert_eq!(names(dir.path()), ["out"]);
        assert!(temporary_dirs().is_empty());
        // A file in the way is an error naming it.
        let e = StagedDir::new(&target.join("a.txt")).err().unwrap().to_string();
        assert!(e.contains("a.txt") && e.contains("not a folder"), "{e}");
    }

    #[test]
    fn a_writer_that_fails_halfway_leaves_the_old_file_byte_identical() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("golden.png");
        let old = b"the old golden, complete".to_vec();
        write_file(&path, &old).unwrap();
        // The new contents are half written when the writer fails, as a full disk
        // or an encoder error would.
        let err = write_atomically(&path, false, |w| {
            w.write_all(b"the new gol").map_err(|e| e.to_string())?;
            w.flush().map_err(|e| e.to_string())?;
            Err("simulated failure after 11 bytes".into())
        })
        .unwrap_err();
        assert!(err.to_string().contains("golden.png: simulated failure after 11 bytes"), "{err}");
        assert_eq!(std::fs::read(&path).unwrap(), old);
        let names: Vec<_> = std::fs::read_dir(dir.path()).unwrap().map(|e| e.unwrap().file_name()).collect();
        assert_eq!(names, vec![std::ffi::OsString::from("golden.png")], "no temporary file is left");
        assert!(temporaries().is_empty());
    }

    #[test]
    fn dash_o_is_a_png_file_or_a_folder_and_nothing_else() {
        let dir = tempfile::tempdir().unwrap();
        let existing = dir.path().to_path_buf();
        assert_eq!(OutputTarget::parse(Path::new("a/b.png")), Ok(OutputTarget::File("a/b.png".into())));
        assert_eq!(OutputTarget::parse(Path::new("A.PNG")), Ok(OutputTarget::File("A.PNG".into())));
        assert_eq!(OutputTarget::parse(Path::new("out/")), Ok(OutputTarget::Folder("out/".into())));
        assert_eq!(OutputTarget::parse(&existing), Ok(OutputTarget::Folder(existing.clone())));
        for bad in ["a.jpg", "out", "frames.png.bak"] {
            let e = OutputTarget::parse(Path::new(bad)).unwrap_err();
            assert!(e.contains(&format!("-o {bad}: not a .png file name and not a folder")), "{e}");
        }
    }

    #[test]
    fn folder_names_carry_stem_convention_and_a_padded_frame() {
        let out = OutputTarget::Folder("out/".into());
        assert_eq!(out.image_path("default", "eye", None), PathBuf::from("out/default-eye.png"));
        assert_eq!(
            out.image_path("torus", "surface-local", Some((7, 4))),
            PathBuf::from("out/torus-surface-local-0007.png")
        );
        assert_eq!(OutputTarget::File("x.png".into()).image_path("s", "eye", Some((0, 4))), PathBuf::from("x.png"));
    }

    #[test]
    fn frame_numbers_are_as_wide_as_the_last_one_and_at_least_four_digits() {
        assert_eq!([frame_digits(1), frame_digits(10), frame_digits(10_000)], [4, 4, 4]);
        assert_eq!([frame_digits(10_001), frame_digits(100_000), frame_digits(100_001)], [5, 5, 6]);
        // Names of a 10 001-frame animation sort in frame order.
        let d = frame_digits(10_001);
        let (a, b) = (format!("{:0d$}", 9_999), format!("{:0d$}", 10_000));
        assert!(a < b, "{a} < {b}");
    }
}
