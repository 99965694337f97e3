//! The one check for every path a request or a scene names: files are read only
//! under the server's root (the scene's folder, or `--root DIR`).
//!
//! A name is refused when it is absolute, has a `..` (or any non-plain) component,
//! or resolves, following every symbolic link on the way, to a place outside the
//! root. The check resolves the real path (`canonicalize`) and compares it with the
//! root's real path, so a link anywhere in the name (a linked folder, a linked
//! file, a chain of links) is judged by where it ends up. Scene keys that name
//! files (meshes, images) go through [`Root::resolve`] as `file=` does.

use std::path::{Component, Path, PathBuf};

/// Why a name was not resolved.
#[derive(Debug, PartialEq, Eq, thiserror::Error)]
pub enum FileError {
    /// The name points outside the root, or is not a plain relative path.
    #[error("{name}: refused: {why}; files are read only under {root}")]
    Refused {
        /// The name as given, relative to the root.
        name: String,
        /// What is wrong with it: `an absolute path`, ``a `..` component``, `a
        /// symbolic link out of the folder`, …
        why: &'static str,
        /// The root's real path.
        root: String,
    },
    /// There is no such file under the root.
    #[error("{name}: no such file under {root}")]
    NotFound {
        /// The name as given, relative to the root.
        name: String,
        /// The root's real path.
        root: String,
    },
}

/// The folder the server reads files under, by its real path.
#[derive(Clone, Debug)]
pub struct Root {
    real: PathBuf,
}

impl Root {
    /// The root at `dir`, which must exist.
    pub fn new(dir: &Path) -> std::io::Result<Root> {
        let real = dir.canonicalize()?;
        if !real.is_dir() {
            return Err(std::io::Error::new(std::io::ErrorKind::NotADirectory, "not a folder"));
        }
        Ok(Root { real })
    }

    /// The root's real path.
    pub fn path(&self) -> &Path {
        &self.real
    }

    /// The real path of the file `name` (relative to the root, `/`-separated), if it
    /// is under the root.
    pub fn resolve(&self, name: &str) -> Result<PathBuf, FileError> {
        let refused = |why| FileError::Refused { name: name.to_string(), why, root: self.real.display().to_string() };
        let path = Path::new(name);
        if name.is_empty() {
            return Err(refused("an empty name"));
        }
        if path.is_absolute() {
            return Err(refused("an absolute path"));
        }
        for component in path.components() {
            match component {
                Component::Normal(_) => {}
                Component::ParentDir => return Err(refused("a `..` component")),
                Component::CurDir => return Err(refused("a `.` component")),
                Component::RootDir | Component::Prefix(_) => return Err(refused("an absolute path")),
            }
        }
        let real = match self.real.join(path).canonicalize() {
            Ok(real) => real,
            Err(_) => {
                // A dangling link, or one that leads outside to nothing, is still refused.
                if self.real.join(path).symlink_metadata().is_ok() {
                    return Err(refused("a symbolic link that leads nowhere under the root"));
                }
                return Err(FileError::NotFound { name: name.to_string(), root: self.real.display().to_string() });
            }
        };
        if !real.starts_with(&self.real) {
            return Err(refused("a symbolic link out of the folder"));
        }
        Ok(real)
    }

    /// The files under the root whose names end in `.extension`, as names
    /// [`resolve`](Self::resolve) accepts, sorted; at most `limit`, looking at most
    /// `depth` folders down. Links out of the root are left out.
    pub fn list(&self, extension: &str, depth: usize, limit: usize) -> Vec<String> {
        let mut out = Vec::new();
        self.walk(&self.real, "", extension, depth, limit, &mut out);
        out.sort();
        out
    }

    fn walk(&self, dir: &Path, prefix: &str, extension: &str, depth: usize, limit: usize, out: &mut Vec<String>) {
        let Ok(entries) = std::fs::read_dir(dir) else { return };
        let mut entries: Vec<_> = entries.filter_map(Result::ok).collect();
        entries.sort_by_key(|e| e.file_name());
        for entry in entries {
            if out.len() >= limit {
                return;
            }
            let Some(file) = entry.file_name().to_str().map(str::to_owned) else { continue };
            if file.starts_with('.') {
                continue;
            }
            let name = format!("{prefix}{file}");
            let Ok(real) = self.resolve(&name) else { continue };
            if real.is_dir() {
                if depth > 0 {
                    self.walk(&real, &format!("{name}/"), extension, depth - 1, limit, out);
                }
            } else if Path::new(&file).extension().is_some_and(|e| e == extension) {
                out.push(name);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::os::unix::fs::symlink;

    /// `outside/secret.toml` beside `root/` with `root/a.toml`, `root/sub/b.toml`,
    /// and links: one to a file inside, one to the outside file, one to the outside
    /// folder, a chain that ends outside, and a dangling one.
    fn tree() -> (tempfile::TempDir, Root) {
        let dir = tempfile::tempdir().unwrap();
        let (root, outside) = (dir.path().join("root"), dir.path().join("outside"));
        std::fs::create_dir_all(root.join("sub")).unwrap();
        std::fs::create_dir_all(&outside).unwrap();
        std::fs::write(root.join("a.toml"), "width = 1\n").unwrap();
        std::fs::write(root.join("sub/b.toml"), "width = 2\n").unwrap();
        std::fs::write(outside.join("secret.toml"), "secret\n").unwrap();
        symlink(root.join("a.toml"), root.join("inside-link.toml")).unwrap();
        symlink(outside.join("secret.toml"), root.join("out-link.toml")).unwrap();
        symlink(&outside, root.join("out-dir")).unwrap();
        symlink(root.join("out-link.toml"), root.join("sub/chain.toml")).unwrap();
        symlink(dir.path().join("nothing"), root.join("dangling.toml")).unwrap();
        let root = Root::new(&root).unwrap();
        (dir, root)
    }

    fn why(result: Result<PathBuf, FileError>) -> &'static str {
        match result {
            Err(FileError::Refused { why, .. }) => why,
            other => panic!("expected a refusal, got {other:?}"),
        }
    }

    #[test]
    fn files_under_the_root_resolve_to_their_real_paths() {
        let (_dir, root) = tree();
        assert_eq!(root.resolve("a.toml").unwrap(), root.path().join("a.toml"));
        assert_eq!(root.resolve("sub/b.toml").unwrap(), root.path().join("sub/b.toml"));
        assert_eq!(root.resolve("inside-link.toml").unwrap(), root.path().join("a.toml"), "a link within is fine");
        assert!(matches!(root.resolve("missing.toml"), Err(FileError::NotFound { .. })));
    }

    #[test]
    fn absolute_paths_dot_dot_and_links_out_of_the_folder_are_refused() {
        let (dir, root) = tree();
        let secret = dir.path().join("outside/secret.toml");
        assert_eq!(why(root.resolve(secret.to_str().unwrap())), "an absolute path");
        assert_eq!(why(root.resolve("/etc/passwd")), "an absolute path");
        assert_eq!(why(root.resolve("../outside/secret.toml")), "a `..` component");
        assert_eq!(why(root.resolve("sub/../a.toml")), "a `..` component", "even when it stays inside");
        assert_eq!(why(root.resolve("sub/../../outside/secret.toml")), "a `..` component");
        assert_eq!(why(root.resolve("./a.toml")), "a `.` component");
        assert_eq!(why(root.resolve("")), "an empty name");
        assert_eq!(why(root.resolve("out-link.toml")), "a symbolic link out of the folder");
        assert_eq!(why(root.resolve("out-dir/secret.toml")), "a symbolic link out of the folder");
        assert_eq!(why(root.resolve("sub/chain.toml")), "a symbolic link out of the folder");
        assert_eq!(why(root.resolve("dangling.toml")), "a symbolic link that leads nowhere under the root");
        let message = root.resolve("../outside/secret.toml").unwrap_err().to_string();
        assert!(message.starts_with("../outside/secret.toml: refused: a `..` component; files are read only under /"));
    }

    #[test]
    fn the_listing_names_only_what_resolve_accepts() {
        let (_dir, root) = tree();
        assert_eq!(root.list("toml", 4, 100), ["a.toml", "inside-link.toml", "sub/b.toml"]);
        assert_eq!(root.list("toml", 0, 100), ["a.toml", "inside-link.toml"], "depth 0: the root only");
        assert_eq!(root.list("toml", 4, 1), ["a.toml"]);
    }
}
