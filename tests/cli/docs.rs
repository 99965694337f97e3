//! The documents a user reads stay true to the tree: every relative link in the
//! README and in docs/ points at a file that exists, and nothing points outside the
//! repository.

use std::path::Path;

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
        assert!(
            !text.contains("../shared") && !text.contains("DESIGN.md"),
            "{} points outside the repository",
            file.display()
        );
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
