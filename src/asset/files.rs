//! Reading asset files with their size bounded first, and their content hashes.

use super::error::{AssetError, ErrorKind, Limits};
use sha2::{Digest, Sha256};
use std::io::Read;
use std::path::Path;

/// The whole file at `path`, refused before reading if it is larger than
/// `limits.max_file_bytes` (and cut off there if it grows while being read).
pub fn read_limited(path: &Path, limits: &Limits) -> Result<Vec<u8>, AssetError> {
    let fail = |kind| AssetError::new(path, kind);
    let unreadable = |e: std::io::Error| fail(ErrorKind::Unreadable(e.to_string()));
    let file = std::fs::File::open(path).map_err(unreadable)?;
    let metadata = file.metadata().map_err(unreadable)?;
    if metadata.is_dir() {
        return Err(fail(ErrorKind::Unreadable("it is a folder".into())));
    }
    Limits::check("the file size in bytes", "max_file_bytes", limits.max_file_bytes, metadata.len()).map_err(fail)?;
    let mut bytes = Vec::with_capacity(metadata.len() as usize);
    file.take(limits.max_file_bytes + 1).read_to_end(&mut bytes).map_err(unreadable)?;
    Limits::check("the file size in bytes", "max_file_bytes", limits.max_file_bytes, bytes.len() as u64)
        .map_err(fail)?;
    Ok(bytes)
}

/// The SHA-256 of the file at `path`, as 64 lowercase hex digits: an asset's part of
/// a scene's identity (editing a texture changes it). Reads in 64 KiB pieces, so any
/// size can be hashed.
pub fn file_sha256(path: &Path) -> Result<String, AssetError> {
    let unreadable = |e: std::io::Error| AssetError::new(path, ErrorKind::Unreadable(e.to_string()));
    let mut file = std::fs::File::open(path).map_err(unreadable)?;
    if file.metadata().map_err(unreadable)?.is_dir() {
        return Err(AssetError::new(path, ErrorKind::Unreadable("it is a folder".into())));
    }
    let mut hasher = Sha256::new();
    let mut buf = vec![0u8; 1 << 16];
    loop {
        let n = file.read(&mut buf).map_err(unreadable)?;
        if n == 0 {
            break;
        }
        hasher.update(&buf[..n]);
    }
    Ok(format!("{:x}", hasher.finalize()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_hash_of_abc_is_the_fips_180_example() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("abc.txt");
        std::fs::write(&path, b"abc").unwrap();
        // FIPS 180-2, appendix B.1.
        assert_eq!(file_sha256(&path).unwrap(), "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
        let e = file_sha256(&dir.path().join("gone.png")).unwrap_err().to_string();
        assert!(e.contains("gone.png: cannot read: "), "{e}");
        assert!(file_sha256(dir.path()).unwrap_err().to_string().ends_with(": cannot read: it is a folder"));
    }

    #[test]
    fn a_file_over_the_limit_is_refused_by_name_before_it_is_read() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("big.bin");
        std::fs::write(&path, vec![7u8; 1001]).unwrap();
        let limits = Limits { max_file_bytes: 1000, ..Limits::default() };
        let e = read_limited(&path, &limits).unwrap_err();
        assert_eq!(
            e.to_string(),
            format!("{}: the file size in bytes is 1001, over the limit max_file_bytes = 1000", path.display())
        );
        let limits = Limits { max_file_bytes: 1001, ..Limits::default() };
        assert_eq!(read_limited(&path, &limits).unwrap().len(), 1001);
    }
}
