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

/// Checks that the block of `page` between `<!-- generated: NAME -->` and
/// `<!-- end generated -->` is `content`; with `BUMPMAP_UPDATE_DOCS=1` rewrites it
/// instead (atomically), so a change of the definitions is one command away.
fn generated_block(page: &str, name: &str, content: &str) {
    let text = std::fs::read_to_string(page).unwrap();
    let start_marker = format!("<!-- generated: {name} -->\n");
    let end_marker = "<!-- end generated -->";
    let start =
        text.find(&start_marker).unwrap_or_else(|| panic!("{page} has no `{start_marker}`")) + start_marker.len();
    let end = start + text[start..].find(end_marker).unwrap_or_else(|| panic!("{page}: `{name}` block has no end"));
    if text[start..end] == *content {
        return;
    }
    if std::env::var_os("BUMPMAP_UPDATE_DOCS").is_some_and(|v| v == "1") {
        let updated = format!("{}{content}{}", &text[..start], &text[end..]);
        let temp = format!("{page}.tmp");
        std::fs::write(&temp, updated).unwrap();
        std::fs::rename(&temp, page).unwrap();
        return;
    }
    let (now, want): (Vec<&str>, Vec<&str>) = (text[start..end].lines().collect(), content.lines().collect());
    let first = (0..now.len().max(want.len())).find(|&i| now.get(i) != want.get(i)).unwrap();
    panic!(
        "{page}: the `{name}` block differs from what generates it, first at its line {}:\n  page: {:?}\n  want: {:?}\n\
         rerun with BUMPMAP_UPDATE_DOCS=1 to rewrite it",
        first + 1,
        now.get(first),
        want.get(first)
    );
}

#[test]
fn the_scene_page_lists_every_key_the_scene_parser_accepts_with_its_default_and_range() {
    use bumpmap::scene::schema::SCENE;
    let content = bumpmap::scene::schema::markdown(&SCENE);
    let page = std::fs::read_to_string("docs/scenes.md").unwrap();
    // The table written by hand, which says what each key means, names every key
    // too: the words inside backticks in its first column (`camera.left/right/…`).
    let by_hand = &page[..page.find("## Every key").unwrap()];
    let mut words = std::collections::HashSet::new();
    for row in by_hand.lines().filter(|l| l.starts_with("| ")) {
        let first = row.split('|').nth(1).unwrap();
        for (i, span) in first.split('`').enumerate() {
            if i % 2 == 1 {
                words.extend(span.split(|c: char| !(c.is_ascii_alphanumeric() || c == '_')).map(str::to_string));
            }
        }
    }
    let mut missing = Vec::new();
    for table in SCENE {
        for name in table.names() {
            if !words.contains(name) {
                missing.push(format!("{}.{name}", table.name));
            }
        }
    }
    assert!(missing.is_empty(), "docs/scenes.md's key table does not say what these mean: {missing:?}");
    generated_block("docs/scenes.md", "scene keys", &content);
}
