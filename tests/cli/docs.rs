//! The documents a user reads stay true to the tree: every relative link in the
//! README and in docs/ points at a file that exists, and nothing in the repository
//! (documents, code, shaders, scripts) points at notes outside it.

use std::path::Path;

/// Notes beside the repository that nothing in it may point at; spelled in two
/// halves, so that this file does not match itself.
const OUTSIDE: [&str; 2] = [concat!("../", "shared"), concat!("DESIGN", ".md")];

/// The targets of `[text](target)` links in markdown, without `#fragments`.
fn links(markdown: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut rest = markdown;
    while let Some(i) = rest.find("](") {
        rest = &rest[i + 2..];
        if let Some(end) = rest.find(')') {
            out.push(rest[..end].split('#').next().unwrap_or("").to_string());
            rest = &rest[end..];
        }
    }
    out
}

#[test]
fn relative_links_in_the_readme_and_docs_point_at_files_in_the_repository() {
    let mut files = vec![Path::new("README.md").to_path_buf()];
    for entry in std::fs::read_dir("docs").unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "md") {
            files.push(path);
        }
    }
    let mut checked = 0;
    for file in &files {
        let text = std::fs::read_to_string(file).unwrap();
        for name in OUTSIDE {
            assert!(!text.contains(name), "{} points outside the repository ({name})", file.display());
        }
        for link in links(&text) {
            if link.is_empty() || link.contains("://") || link.starts_with("mailto:") {
                continue;
            }
            let target = file.parent().unwrap().join(&link);
            assert!(target.exists(), "{}: link {link} -> {} does not exist", file.display(), target.display());
            checked += 1;
        }
    }
    assert!(checked >= 3, "checked {checked} links");
}

/// Every text file git tracks under `dir` (recursively), by extension.
fn files_under(dir: &Path, extensions: &[&str], out: &mut Vec<std::path::PathBuf>) {
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.is_dir() {
            files_under(&path, extensions, out);
        } else if path.extension().and_then(|e| e.to_str()).is_some_and(|e| extensions.contains(&e)) {
            out.push(path);
        }
    }
}

#[test]
fn no_code_shader_or_script_points_at_notes_outside_the_repository() {
    let mut files = vec![Path::new("build.rs").to_path_buf(), Path::new("scripts/dev").to_path_buf()];
    for dir in ["src", "tests", "glsl", "benches", "examples", "scripts"] {
        files_under(
            Path::new(dir),
            &["rs", "glsl", "vert", "frag", "sh", "py", "toml", "md", "html", "js", "css"],
            &mut files,
        );
    }
    assert!(files.len() > 50, "read only {} files", files.len());
    for file in &files {
        let text = std::fs::read_to_string(file).unwrap();
        for name in OUTSIDE {
            assert!(!text.contains(name), "{} names {name}, which is not part of the repository", file.display());
        }
    }
}
