//! Writing files without ever leaving a half-written one.
//!
//! Each file (a PNG, see [`crate::png_io`]; a manifest, a page) is written into a
//! temporary file beside its destination and renamed
//! over it, so a reader (or a crashed job) sees either the old file or the new one.
//! The temporary files being written are registered, so an interrupt handler can
//! remove them ([`remove_temporaries`]) before the process exits.
//!
//! A command that writes a whole folder (`compare`, `sweep`) writes it into a
//! [`StagedDir`] beside the destination and moves it into place when every file is
//! complete, so an error or an interrupt leaves the destination as it was.
//!
//! Durability: the rename is always atomic; `fsync` of the file before the rename
//! is an option ([`write_atomically`]'s `fsync`, [`crate::png_io::PngOptions::fsync`]), off by default because it costs a disk
//! round trip per file. Without it a power loss right after a write may lose that
//! file's new contents (never the old file's, on filesystems that order the rename
//! after the data, as ext4 does for a rename over an existing file).

use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::Mutex;

/// A file could not be written (or its temporary file renamed into place).
#[derive(Debug, thiserror::Error)]
#[error("cannot write {path}: {message}")]
pub struct OutputError {
    /// The file that was to be written.
    pub path: PathBuf,
    /// What went wrong, the OS error included.
    pub message: String,
}

/// The temporary files and staging folders being written, and whether new ones are
/// refused (the process is about to exit).
struct Temporaries {
    paths: Vec<PathBuf>,
    dirs: Vec<PathBuf>,
    closed: bool,
}

static TEMPORARIES: Mutex<Temporaries> = Mutex::new(Temporaries { paths: Vec::new(), dirs: Vec::new(), closed: false });

fn temporaries() -> std::sync::MutexGuard<'static, Temporaries> {
    TEMPORARIES.lock().unwrap_or_else(|e| e.into_inner())
}

/// Removes every temporary file and staging folder being written right now, and
/// makes any later attempt to create one fail (for an interrupt handler that is
/// about to exit). Files are created and registered under one lock, so none escapes.
pub fn remove_temporaries() {
    let mut t = temporaries();
    t.closed = true;
    for path in t.paths.drain(..) {
        let _ = std::fs::remove_file(path);
    }
    for path in t.dirs.drain(..) {
        let _ = std::fs::remove_dir_all(path);
    }
}

/// The prefix of every temporary file: `.bumpmap-<stem>.<random>.<extension>.tmp`
/// beside `<stem>.<extension>`.
pub const TEMPORARY_PREFIX: &str = ".bumpmap-";

/// The file name that a temporary file (as [`write_atomically`] names them) was
/// being written for, e.g. `a-0001.png` for `.bumpmap-a-0001.x7Gk2q.png.tmp`.
pub fn temporary_destination(name: &str) -> Option<String> {
    let middle = name.strip_prefix(TEMPORARY_PREFIX)?.strip_suffix(".tmp")?;
    let (rest, extension) = middle.rsplit_once('.')?;
    let (stem, random) = rest.rsplit_once('.')?;
    (random.len() == RANDOM_CHARS && !stem.is_empty()).then(|| format!("{stem}.{extension}"))
}

const RANDOM_CHARS: usize = 6;

/// Writes `path` atomically: `write` fills a temporary file beside it (registered
/// for [`remove_temporaries`]), which is flushed, optionally `fsync`ed, and renamed
/// over `path`. Missing parent folders are created. On any error the temporary
/// file is removed and `path` is untouched.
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
    let name = Path::new(path.file_name().ok_or_else(|| fail("not a file name".into()))?);
    let stem = name.file_stem().unwrap_or_default().to_string_lossy();
    let extension = name.extension().map_or(String::new(), |e| format!(".{}", e.to_string_lossy()));
    let prefix = format!("{TEMPORARY_PREFIX}{stem}.");
    let suffix = format!("{extension}.tmp");
    let mut builder = tempfile::Builder::new();
    // A temporary file is private (0600) by default; the result is an ordinary
    // output file, so ask for 0666 and let the umask decide, as for any new file.
    #[cfg(unix)]
    builder.permissions(std::os::unix::fs::PermissionsExt::from_mode(0o666));
    let mut file = {
        let mut registry = temporaries();
        if registry.closed {
            return Err(fail("the process is exiting".into()));
        }
        let file = builder
            .prefix(&prefix)
            .suffix(&suffix)
            .rand_bytes(RANDOM_CHARS)
            .tempfile_in(parent)
            .map_err(|e| fail(format!("cannot create a temporary file in {}: {e}", parent.display())))?;
        registry.paths.push(file.path().to_path_buf());
        file
    };
    let temp = file.path().to_path_buf();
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
    temporaries().paths.retain(|p| p != &temp);
    persisted
}

/// Removes `path`, an output of an earlier run that this run would replace, so
/// that it cannot pass for this run's; nothing there is fine.
pub fn remove_stale(path: &Path) -> Result<(), OutputError> {
    match std::fs::remove_file(path) {
        Ok(()) => Ok(()),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(()),
        Err(e) => Err(OutputError {
            path: path.to_path_buf(),
            message: format!("cannot remove the output of an earlier run: {e}"),
        }),
    }
}

/// Checks, before any work, that files can be written into `dir`: creates it
/// (and its parents) if missing, and a temporary file in it, removed at once. A
/// read-only folder or file system, a file in the way or no permission is an
/// error naming `dir`.
pub fn check_writable_dir(dir: &Path) -> Result<(), OutputError> {
    let dir = if dir.as_os_str().is_empty() { Path::new(".") } else { dir };
    let fail = |message: String| OutputError { path: dir.to_path_buf(), message };
    std::fs::create_dir_all(dir).map_err(|e| fail(format!("cannot create the folder: {e}")))?;
    tempfile::Builder::new()
        .prefix(&format!("{TEMPORARY_PREFIX}probe."))
        .suffix(".tmp")
        .rand_bytes(RANDOM_CHARS)
        .tempfile_in(dir)
        .map(drop)
        .map_err(|e| fail(format!("cannot write into the folder: {e}")))
}

/// Writes `bytes` to `path` atomically (a temporary file beside it, renamed over it).
pub fn write_file(path: &Path, bytes: &[u8]) -> Result<(), OutputError> {
    write_atomically(path, false, |writer| writer.write_all(bytes).map_err(|e| e.to_string()))
}

/// How old a temporary file must be for a later run to take it for a leftover of a
/// killed one, where nothing else says whose it is (a job's manifest, a staging
/// folder without its process id).
pub const STALE_AFTER: std::time::Duration = std::time::Duration::from_secs(600);

/// Whether the file of `metadata` was last changed more than [`STALE_AFTER`] ago.
pub fn left_long_ago(metadata: &std::fs::Metadata) -> bool {
    metadata.modified().is_ok_and(|t| t.elapsed().is_ok_and(|age| age > STALE_AFTER))
}

/// Whether process `pid` is alive (it exists, whoever owns it).
pub fn process_alive(pid: u32) -> bool {
    let Ok(pid) = libc::pid_t::try_from(pid) else { return false };
    if pid <= 0 {
        return false;
    }
    // SAFETY: signal 0 sends nothing; it only checks that the process exists.
    let found = unsafe { libc::kill(pid, 0) } == 0;
    found || std::io::Error::last_os_error().raw_os_error() == Some(libc::EPERM)
}

/// A folder written whole or not at all.
///
/// Files go into a hidden staging folder beside the destination
/// (`.bumpmap-<name>-p<pid>-XXXXXX.tmp`, with the process id of its writer);
/// [`commit`](Self::commit) moves them into place: a
/// destination that does not exist yet is the staging folder renamed, one that
/// exists gets each file renamed into it (replacing a file of the same name, leaving
/// other files alone). Dropped without a commit (an error, an interrupt), the
/// staging folder is removed and the destination is as it was. A killed process
/// cannot remove its own: the next [`StagedDir::new`] for the same destination
/// removes those whose process is gone ([`StagedDir::remove_stale`]).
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
        StagedDir::remove_stale(&parent, &name);
        let staging = tempfile::Builder::new()
            .prefix(&format!("{TEMPORARY_PREFIX}{name}-p{}-", std::process::id()))
            .suffix(".tmp")
            .rand_bytes(RANDOM_CHARS)
            .tempdir_in(&parent)
            .map_err(|e| fail(format!("cannot create a staging folder in {}: {e}", parent.display())))?;
        let staging_path = staging.path().to_path_buf();
        temporaries().dirs.push(staging_path.clone());
        Ok(StagedDir { target: target.to_path_buf(), staging: Some(staging), staging_path })
    }

    /// Removes the staging folders for `parent/name` that killed runs left: those
    /// whose process is gone, and those of unknown process (named without it)
    /// changed more than [`STALE_AFTER`] ago. A live process's folder is its own.
    /// Returns the folders removed.
    pub fn remove_stale(parent: &Path, name: &str) -> Vec<PathBuf> {
        let prefix = format!("{TEMPORARY_PREFIX}{name}-");
        let Ok(entries) = std::fs::read_dir(parent) else { return Vec::new() };
        let mut removed = Vec::new();
        for entry in entries.flatten() {
            let file_name = entry.file_name().to_string_lossy().into_owned();
            let Some(middle) = file_name.strip_prefix(&prefix).and_then(|m| m.strip_suffix(".tmp")) else { continue };
            let owner = middle.strip_prefix('p').and_then(|m| m.split_once('-')).and_then(|(pid, random)| {
                (random.len() == RANDOM_CHARS && !random.contains('-')).then(|| pid.parse::<u32>().ok()).flatten()
            });
            let is_dir = entry.file_type().is_ok_and(|t| t.is_dir());
            let stale = match owner {
                Some(pid) => !process_alive(pid),
                None => middle.len() == RANDOM_CHARS && entry.metadata().is_ok_and(|m| left_long_ago(&m)),
            };
            if is_dir && stale && std::fs::remove_dir_all(entry.path()).is_ok() {
                log::info!("removed {}, left by an earlier run", entry.path().display());
                removed.push(entry.path());
            }
        }
        removed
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
        // Held while the files move, so an interrupt handler's [`remove_temporaries`]
        // waits for the folder to be whole in its place rather than half moved.
        let mut registry = temporaries();
        if registry.closed {
            return Err(fail(&self.target, "the process is exiting".into()));
        }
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
        registry.dirs.retain(|p| p != &self.staging_path);
        drop(registry);
        moved?;
        Ok(names.iter().map(|n| self.target.join(n)).collect())
    }

    fn unregister(&self) {
        temporaries().dirs.retain(|p| p != &self.staging_path);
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

/// A private folder under the system's temporary folder (`/tmp/<prefix>XXXXXX`),
/// registered as the files being written are, so an interrupt removes it too;
/// removed when dropped.
pub struct ScratchDir {
    dir: tempfile::TempDir,
}

impl ScratchDir {
    /// A new folder named `<prefix>XXXXXX` in the temporary folder.
    pub fn new(prefix: &str) -> Result<ScratchDir, OutputError> {
        let mut registry = temporaries();
        let fail = |message: String| OutputError { path: std::env::temp_dir(), message };
        if registry.closed {
            return Err(fail("the process is exiting".into()));
        }
        let dir = tempfile::Builder::new().prefix(prefix).tempdir().map_err(|e| fail(e.to_string()))?;
        registry.dirs.push(dir.path().to_path_buf());
        Ok(ScratchDir { dir })
    }

    /// The folder.
    pub fn path(&self) -> &Path {
        self.dir.path()
    }
}

impl Drop for ScratchDir {
    fn drop(&mut self) {
        let path = self.dir.path().to_path_buf();
        temporaries().dirs.retain(|p| p != &path);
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
        crate::png_io::write_rgba(&path, &img).unwrap();
        let back = image::open(&path).unwrap().to_rgba8();
        assert_eq!(back, img);
        let names: Vec<_> =
            std::fs::read_dir(path.parent().unwrap()).unwrap().map(|e| e.unwrap().file_name()).collect();
        assert_eq!(names, vec![std::ffi::OsString::from("a.png")]);
        assert!(!temporaries().paths.iter().any(|p| p.starts_with(dir.path())), "still registered");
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
    fn temporary_names_say_which_file_they_were_for() {
        assert_eq!(temporary_destination(".bumpmap-a-0001.x7Gk2q.png.tmp").as_deref(), Some("a-0001.png"));
        assert_eq!(temporary_destination(".bumpmap-m.v.x7Gk2q.json.tmp").as_deref(), Some("m.v.json"));
        for not in [".bumpmap-.x7Gk2q.png.tmp", ".bumpmap-a.x7G.png.tmp", "a.png.tmp", ".bumpmap-a.png"] {
            assert_eq!(temporary_destination(not), None, "{not}");
        }
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("frame-0007.png");
        let seen = std::cell::RefCell::new(Vec::new());
        write_atomically(&path, false, |w| {
            for e in std::fs::read_dir(dir.path()).unwrap() {
                seen.borrow_mut().push(e.unwrap().file_name().to_string_lossy().into_owned());
            }
            w.write_all(b"x").map_err(|e| e.to_string())
        })
        .unwrap();
        let seen = seen.into_inner();
        assert_eq!(seen.len(), 1);
        assert!(seen[0].starts_with(".bumpmap-frame-0007.") && seen[0].ends_with(".png.tmp"), "{seen:?}");
        assert_eq!(temporary_destination(&seen[0]).as_deref(), Some("frame-0007.png"));
    }

    #[test]
    fn unwritable_destination_is_an_error_and_the_old_file_survives() {
        let dir = tempfile::tempdir().unwrap();
        // A folder where the file should go: rename over it fails.
        let path = dir.path().join("taken.png");
        std::fs::create_dir(&path).unwrap();
        std::fs::write(path.join("keep"), b"old").unwrap();
        let img = image::RgbaImage::new(1, 1);
        let err = crate::png_io::write_rgba(&path, &img).unwrap_err();
        assert!(err.to_string().contains("taken.png"), "{err}");
        assert_eq!(std::fs::read(path.join("keep")).unwrap(), b"old");
        let leftovers: Vec<_> = std::fs::read_dir(dir.path())
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .filter(|n| n.ends_with(".tmp"))
            .collect();
        assert!(leftovers.is_empty(), "temporary files left: {leftovers:?}");
    }

    /// Whether a staging folder in `dir` is registered (other tests' folders are
    /// elsewhere and may be registered right now).
    fn registered_dirs_in(dir: &Path) -> bool {
        temporaries().dirs.iter().any(|p| p.starts_with(dir))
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
        assert!(!registered_dirs_in(dir.path()), "still registered");
        // Committed to a new folder: the staging folder becomes it.
        let staged = StagedDir::new(&target).unwrap();
        write_file(&staged.path().join("a.txt"), b"one").unwrap();
        crate::png_io::write_rgba(&staged.path().join("b.png"), &image::RgbaImage::new(1, 1)).unwrap();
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
        assert!(!registered_dirs_in(dir.path()), "still registered");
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
        // Only this test's folder: other tests may be writing elsewhere right now.
        assert!(!temporaries().paths.iter().any(|p| p.starts_with(dir.path())), "still registered");
    }
}
