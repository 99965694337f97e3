//! Writing images without ever leaving a half-written file.
//!
//! Each PNG is encoded into a temporary file beside its destination and renamed
//! over it, so a reader (or a crashed job) sees either the old file or the new one.

use std::path::{Path, PathBuf};

#[derive(Debug, thiserror::Error)]
#[error("cannot write {path}: {message}")]
pub struct OutputError {
    pub path: PathBuf,
    pub message: String,
}

/// Writes `image` as PNG to `path` atomically, creating missing parent folders.
pub fn write_png(path: &Path, image: &image::RgbaImage) -> Result<(), OutputError> {
    let fail = |message: String| OutputError { path: path.to_path_buf(), message };
    let parent = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    std::fs::create_dir_all(parent).map_err(|e| fail(format!("cannot create folder {}: {e}", parent.display())))?;
    let mut builder = tempfile::Builder::new();
    // A temporary file is private (0600) by default; the result is an ordinary
    // output file, so ask for 0666 and let the umask decide, as for any new file.
    #[cfg(unix)]
    builder.permissions(std::os::unix::fs::PermissionsExt::from_mode(0o666));
    let mut file = builder
        .prefix(".bumpmap-")
        .suffix(".png.tmp")
        .tempfile_in(parent)
        .map_err(|e| fail(format!("cannot create a temporary file in {}: {e}", parent.display())))?;
    {
        let mut writer = std::io::BufWriter::new(file.as_file_mut());
        image.write_to(&mut writer, image::ImageFormat::Png).map_err(|e| fail(format!("PNG encoding: {e}")))?;
        std::io::Write::flush(&mut writer).map_err(|e| fail(e.to_string()))?;
    }
    file.as_file().sync_all().map_err(|e| fail(e.to_string()))?;
    file.persist(path).map_err(|e| fail(e.error.to_string()))?;
    Ok(())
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
}

/// Where `render` writes: `-o` given as a `.png` file is used as is (one frame, one
/// convention); anything else is a folder that receives
/// `<scene stem>-<convention>[-<frame:04>].png`.
pub fn output_path(out: &Path, stem: &str, convention: crate::scene::Convention, frame: Option<u32>) -> PathBuf {
    if is_png_file(out) {
        return out.to_path_buf();
    }
    let name = match frame {
        Some(n) => format!("{stem}-{}-{n:04}.png", convention.name()),
        None => format!("{stem}-{}.png", convention.name()),
    };
    out.join(name)
}

/// Whether `-o` names a single PNG file rather than a folder.
pub fn is_png_file(out: &Path) -> bool {
    out.extension().is_some_and(|e| e.eq_ignore_ascii_case("png")) && !out.is_dir()
}

#[cfg(test)]
mod path_tests {
    use super::*;
    use crate::scene::Convention;

    #[test]
    fn png_path_is_used_as_is_and_folders_get_named_files() {
        assert_eq!(output_path(Path::new("a/b.png"), "s", Convention::Eye, None), PathBuf::from("a/b.png"));
        assert_eq!(
            output_path(Path::new("out"), "default", Convention::Eye, None),
            PathBuf::from("out/default-eye.png")
        );
        assert_eq!(
            output_path(Path::new("out/"), "torus", Convention::SurfaceLocal, Some(7)),
            PathBuf::from("out/torus-surface-local-0007.png")
        );
    }
}
