//! The documents a user reads stay true to the tree: every relative link and image
//! in the README and in docs/ resolves (anchors included), every shell command and
//! TOML example in them runs, the generated parts (the scene keys, every command's
//! help) equal what generates them, and nothing in the repository (documents, code,
//! shaders, scripts) points at notes outside it.

use std::path::Path;

/// Notes beside the repository that nothing in it may point at; spelled in two
/// halves, so that this file does not match itself.
const OUTSIDE: [&str; 2] = [concat!("../", "shared"), concat!("DESIGN", ".md")];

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

/// `bumpmap ARGS` as a user's shell runs it, without the variables the tests set
/// (`--help` shows an option's variable with its value).
fn help_of(args: &[&str]) -> String {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_bumpmap"))
        .args(args)
        .env_remove("BUMPMAP_DEVICE")
        .env_remove("BUMPMAP_VALIDATE")
        .output()
        .unwrap();
    assert!(out.status.success(), "bumpmap {args:?}: {}", String::from_utf8_lossy(&out.stderr));
    String::from_utf8(out.stdout).unwrap()
}

/// The subcommands `bumpmap -h` lists, in its order (not `help`).
fn subcommands() -> Vec<String> {
    let top = help_of(&["-h"]);
    let list = &top[top.find("Commands:\n").unwrap() + 10..top.find("\nOptions:").unwrap()];
    list.lines().filter_map(|l| l.split_whitespace().next()).filter(|&n| n != "help").map(str::to_string).collect()
}

/// The long options a `-h` text lists (`-o, --output` as `--output`), and its
/// short-to-long pairs.
fn options_in_help(help: &str) -> (std::collections::BTreeSet<String>, Vec<(String, String)>) {
    let mut long = std::collections::BTreeSet::new();
    let mut short = Vec::new();
    for line in help[help.find("Options:").unwrap()..].lines().skip(1) {
        let words: Vec<&str> = line.split_whitespace().collect();
        match words.as_slice() {
            [s, l, ..] if s.len() == 3 && s.starts_with('-') && s.ends_with(',') && l.starts_with("--") => {
                short.push((s[..2].to_string(), l.to_string()));
                long.insert(l.to_string());
            }
            [l, ..] if l.starts_with("--") => {
                long.insert(l.to_string());
            }
            _ => {}
        }
    }
    (long, short)
}

#[test]
fn the_command_reference_synopsis_names_every_option_of_every_command_and_no_other() {
    let page = std::fs::read_to_string("docs/commands.md").unwrap();
    let block = page.split("```").nth(1).unwrap();
    let flag = |text: &str| -> Vec<String> {
        text.split(|c: char| !(c.is_ascii_alphanumeric() || c == '-'))
            .filter(|w| {
                w.starts_with('-') && w.len() > 1 && w.as_bytes()[1].is_ascii_alphabetic() || w.starts_with("--")
            })
            .map(str::to_string)
            .collect()
    };
    // The synopsis, per command; continuation lines belong to the command above them.
    let mut synopsis: std::collections::BTreeMap<String, Vec<String>> = Default::default();
    let (mut job_options, mut current) = (Vec::new(), String::new());
    for line in block.lines() {
        if let Some(rest) = line.strip_prefix("bumpmap ") {
            current = rest.split_whitespace().next().unwrap().to_string();
        } else if line.starts_with("JOB OPTIONS:") {
            current = "JOB OPTIONS".into();
        } else if line.trim().is_empty() || !line.starts_with(' ') {
            continue;
        }
        let body = line.replace("[JOB OPTIONS]", "");
        let flags = flag(body.strip_prefix("JOB OPTIONS:").unwrap_or(&body));
        if current == "JOB OPTIONS" {
            job_options.extend(flags);
        } else {
            let entry = synopsis.entry(current.clone()).or_default();
            entry.extend(flags);
            if line.contains("[JOB OPTIONS]") {
                entry.push("JOB OPTIONS".into());
            }
        }
    }
    // The device options are listed once, apart, as each command's --help groups
    // them; --max-memory is global.
    let device_text = &page[page.find("- Device options").expect("a Device options list")..];
    for option in ["--device", "--validate", "--gpu-timeout"] {
        assert!(device_text.contains(&format!("`{option}")), "docs/commands.md's device options lack {option}");
    }
    let globals = ["--device", "--validate", "--gpu-timeout", "--max-memory"];
    let global_text = &page[page.find("- Global options").expect("a Global options list")..];
    assert!(global_text.contains("`--max-memory"), "docs/commands.md's global options lack --max-memory");
    let commands = subcommands();
    assert_eq!(synopsis.keys().cloned().collect::<std::collections::BTreeSet<_>>(), commands.iter().cloned().collect());
    for command in &commands {
        let (mut wanted, short) = options_in_help(&help_of(&[command, "-h"]));
        wanted.remove("--help");
        for global in globals {
            wanted.remove(global);
        }
        let mut written = std::collections::BTreeSet::new();
        for f in &synopsis[command] {
            if f == "JOB OPTIONS" {
                written.extend(job_options.iter().cloned());
            } else if let Some((_, long)) = short.iter().find(|(s, _)| s == f) {
                written.insert(long.clone());
            } else {
                written.insert(f.clone());
            }
        }
        assert_eq!(
            written, wanted,
            "docs/commands.md's synopsis of `bumpmap {command}` (left) against its --help (right)"
        );
    }
}

#[test]
fn the_command_reference_ends_with_the_help_of_every_command() {
    let mut content = format!("### `bumpmap`\n\n```text\n{}```\n", help_of(&["-h"]));
    for command in subcommands() {
        content += &format!("\n### `bumpmap {command}`\n\n```text\n{}```\n", help_of(&[&command, "-h"]));
    }
    generated_block("docs/commands.md", "command help", &content);
}

/// The markdown files a user reads: the README, the changelog and every page of the guide.
fn documents() -> Vec<std::path::PathBuf> {
    let mut files = vec![Path::new("README.md").to_path_buf(), Path::new("CHANGELOG.md").to_path_buf()];
    let mut pages: Vec<_> = std::fs::read_dir("docs")
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "md"))
        .collect();
    pages.sort();
    files.extend(pages);
    files
}

/// GitHub's anchor of a heading: lower case, spaces as `-`, punctuation dropped.
fn anchor(heading: &str) -> String {
    heading
        .trim()
        .to_lowercase()
        .chars()
        .filter(|c| c.is_alphanumeric() || *c == '-' || *c == '_' || *c == ' ')
        .map(|c| if c == ' ' { '-' } else { c })
        .collect()
}

/// The anchors of a markdown file's headings (outside code blocks).
fn anchors(markdown: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut fenced = false;
    for line in markdown.lines() {
        if line.starts_with("```") {
            fenced = !fenced;
        } else if !fenced && line.starts_with('#') {
            out.push(anchor(line.trim_start_matches('#')));
        }
    }
    out
}

#[test]
fn every_link_and_image_in_the_docs_resolves_to_a_file_and_each_anchor_to_a_heading() {
    let mut checked = 0;
    for file in documents() {
        let text = std::fs::read_to_string(&file).unwrap();
        for name in OUTSIDE {
            assert!(!text.contains(name), "{} points outside the repository ({name})", file.display());
        }
        let mut rest = text.as_str();
        while let Some(i) = rest.find("](") {
            rest = &rest[i + 2..];
            let Some(end) = rest.find(')') else { break };
            let link = &rest[..end];
            rest = &rest[end..];
            if link.contains("://") || link.starts_with("mailto:") {
                continue;
            }
            let (path, fragment) = link.split_once('#').unwrap_or((link, ""));
            let target = if path.is_empty() { file.clone() } else { file.parent().unwrap().join(path) };
            assert!(target.exists(), "{}: {link} -> {} does not exist", file.display(), target.display());
            if !fragment.is_empty() && target.extension().is_some_and(|e| e == "md") {
                let headings = anchors(&std::fs::read_to_string(&target).unwrap());
                assert!(
                    headings.iter().any(|h| h == fragment),
                    "{}: {link}: no heading #{fragment} in {}",
                    file.display(),
                    target.display()
                );
            }
            checked += 1;
        }
    }
    // 60 links and images in the README and docs/ as of this test.
    assert!(checked >= 50, "checked {checked} links");
}

/// A fenced block of a document: its language, the line its first line is on, its text.
fn fenced_blocks(markdown: &str) -> Vec<(String, usize, String)> {
    let mut out = Vec::new();
    let mut open: Option<(String, usize, String)> = None;
    for (i, line) in markdown.lines().enumerate() {
        match (&mut open, line.strip_prefix("```")) {
            (None, Some(lang)) => open = Some((lang.trim().to_string(), i + 2, String::new())),
            (Some(_), Some(_)) => out.push(open.take().unwrap()),
            (Some((_, _, body)), None) => {
                body.push_str(line);
                body.push('\n');
            }
            (None, None) => {}
        }
    }
    out
}

/// Shell lines of the docs that this test does not run, and what does.
const RUN_ELSEWHERE: [(&str, &str); 5] = [
    ("cargo install --path .", "scripts/deb-test, the install test of a fresh machine (docs/testing.md)"),
    ("scripts/dev test", ".ci/run runs it: the whole suite, this test included"),
    (
        "scripts/conventions",
        "a maintainer's script that regenerates docs/conventions/ (tests/gpu/compare.rs asserts its effects)",
    ),
    ("array=$(sbatch", "needs a Slurm cluster; tests/cli/slurm.rs submits the array script of docs/cluster.md"),
    ("sbatch --dependency", "needs a Slurm cluster; tests/cli/slurm.rs runs the same job"),
];

/// A folder for one page's examples, with the repository's scenes, assets and tests
/// beside them (links), and `bin/bumpmap`, the binary under test, alone on a PATH.
fn example_folder() -> tempfile::TempDir {
    let dir = tempfile::tempdir().unwrap();
    let repo = std::env::current_dir().unwrap();
    for name in ["scenes", "assets", "tests"] {
        std::os::unix::fs::symlink(repo.join(name), dir.path().join(name)).unwrap();
    }
    std::fs::create_dir(dir.path().join("bin")).unwrap();
    std::os::unix::fs::symlink(env!("CARGO_BIN_EXE_bumpmap"), dir.path().join("bin/bumpmap")).unwrap();
    dir
}

/// `line` run by bash in `dir`, which is also its HOME, where `bumpmap` is the
/// binary under test.
fn shell(dir: &Path, line: &str) -> std::process::Command {
    let mut command = std::process::Command::new("/bin/bash");
    let path = format!("{}:/usr/bin:/bin", dir.join("bin").display());
    command.args(["--norc", "-c", line]).current_dir(dir).env("PATH", path).env("HOME", dir);
    for v in [
        "CI",
        "BUMPMAP_DEVICE",
        "SLURM_ARRAY_TASK_ID",
        "SLURM_ARRAY_TASK_COUNT",
        "JOB_COMPLETION_INDEX",
        "BUMPMAP_SHARDS",
    ] {
        command.env_remove(v);
    }
    command
}

/// Runs a `serve` example: its first line is the page's URL, the page answers 200,
/// and SIGTERM ends it with exit 0. `--port 0` is added, so that it cannot collide
/// with another server of the test run.
fn run_serve_example(dir: &Path, line: &str, at: &str) {
    use std::io::{BufRead, Read, Write};
    // Nothing but bumpmap on the PATH: `serve --open` finds no browser, and says so.
    let mut child = shell(dir, &format!("exec {line} --port 0"))
        .env("PATH", dir.join("bin"))
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let mut url = String::new();
    std::io::BufReader::new(child.stdout.take().unwrap()).read_line(&mut url).unwrap();
    let url = url.trim().to_string();
    let host_and_path = url.strip_prefix("http://").unwrap_or_else(|| panic!("{at}: first line {url:?}"));
    let (host, path) = host_and_path.split_once('/').unwrap();
    let mut stream = std::net::TcpStream::connect(host).unwrap();
    write!(stream, "GET /{path} HTTP/1.1\r\nHost: {host}\r\nConnection: close\r\n\r\n").unwrap();
    let mut answer = String::new();
    stream.read_to_string(&mut answer).unwrap();
    assert!(answer.starts_with("HTTP/1.1 200"), "{at}: {}", answer.lines().next().unwrap_or(""));
    assert!(answer.contains("<title>bumpmap serve</title>"), "{at}: not the page");
    unsafe { libc::kill(child.id() as i32, libc::SIGTERM) };
    let out = child.wait_with_output().unwrap();
    assert_eq!(out.status.code(), Some(0), "{at}: {}", String::from_utf8_lossy(&out.stderr));
}

/// Writes a page's TOML example where its first line (`# NAME…`) says it goes, and
/// checks it as what it is: a scene (`bumpmap scene` reads it), a job file (one
/// shard of it runs) or a regression suite's tolerances (the suite, its scenes
/// copied from scenes/, is made with `--update missing`, which reads them strictly).
fn place_toml_example(dir: &Path, body: &str, at: &str) {
    let first = body.lines().next().unwrap_or("");
    let name = first
        .strip_prefix("# ")
        .and_then(|rest| rest.split([':', ',', ' ']).next())
        .filter(|n| n.ends_with(".toml"))
        .unwrap_or_else(|| panic!("{at}: a TOML example starts with `# FILE.toml` saying where it goes"));
    let path = dir.join(name);
    std::fs::create_dir_all(path.parent().unwrap()).unwrap();
    let run = |line: &str| {
        let out = shell(dir, line).output().unwrap();
        assert!(out.status.success(), "{at}: `{line}`: {}", String::from_utf8_lossy(&out.stderr));
    };
    if first.contains("after the scene's own tables") {
        // A [regress] table at the end of a suite's copy of a shipped scene.
        let stem = path.file_stem().unwrap().to_str().unwrap();
        let scene = std::fs::read_to_string(format!("scenes/{stem}.toml")).unwrap();
        std::fs::write(&path, format!("{scene}\n{body}")).unwrap();
    } else {
        std::fs::write(&path, body).unwrap();
    }
    let suite = path.parent().unwrap();
    if body.contains("[defaults]") || body.contains("[scenes.") || body.contains("[regress]") {
        // Each [scenes.NAME] a shipped scene, each ignore mask a black image of its size.
        for line in body.lines() {
            if let Some(scene) = line.strip_prefix("[scenes.").and_then(|r| r.strip_suffix(']')) {
                std::fs::copy(format!("scenes/{scene}.toml"), suite.join(format!("{scene}.toml"))).unwrap();
                if let Some(mask) = body.split("ignore_mask = \"").nth(1).and_then(|r| r.split('"').next()) {
                    let s = bumpmap::scene::Scene::load(&suite.join(format!("{scene}.toml")), &[]).unwrap();
                    let mask_path = suite.join(mask);
                    std::fs::create_dir_all(mask_path.parent().unwrap()).unwrap();
                    image::RgbImage::new(s.width, s.height).save(&mask_path).unwrap();
                }
            }
        }
        let folder = suite.strip_prefix(dir).unwrap().display().to_string();
        run(&format!("bumpmap regress {folder} --update missing --out regress-setup"));
    } else if body.contains("output =") || body.contains("frames =") {
        run(&format!("bumpmap job {name} --shard 0/40 --quiet"));
    } else if body.contains("[mesh]") {
        run(&format!("bumpmap scene {name}"));
    } else {
        panic!("{at}: a TOML example that is neither a scene, a job file nor tolerances");
    }
}

#[test]
fn every_shell_command_and_toml_example_in_the_docs_runs() {
    let mut ran = Vec::new();
    for file in documents() {
        let text = std::fs::read_to_string(&file).unwrap();
        let blocks = fenced_blocks(&text);
        if !blocks.iter().any(|(lang, _, _)| ["sh", "bash", "console", "toml"].contains(&lang.as_str())) {
            continue;
        }
        let dir = example_folder();
        // TOML first: a page's commands may use the files its examples write.
        for (lang, line, body) in &blocks {
            if lang == "toml" {
                let at = format!("{}:{line}", file.display());
                place_toml_example(dir.path(), body, &at);
                ran.push(at);
            }
        }
        for (lang, first_line, body) in &blocks {
            if lang == "bash" && body.starts_with("#!") {
                assert_eq!(file, Path::new("docs/cluster.md"), "a script in {}: run it in a test", file.display());
                continue; // tests/cli/slurm.rs runs docs/cluster.md's script on a real Slurm.
            }
            if !["sh", "bash", "console"].contains(&lang.as_str()) {
                continue;
            }
            for (i, line) in body.lines().enumerate() {
                let at = format!("{}:{}", file.display(), first_line + i);
                let line = line.split(" # ").next().unwrap().trim();
                if line.is_empty() || line.starts_with('#') {
                    continue;
                }
                if RUN_ELSEWHERE.iter().any(|(prefix, _)| line.starts_with(prefix)) {
                    continue;
                }
                let line = match line.strip_prefix("cargo run --release -- ") {
                    Some(args) => format!("bumpmap {args}"),
                    None if line == "scripts/dev render" => {
                        // What scripts/dev runs for it, with the files the README names.
                        let script = std::fs::read_to_string("scripts/dev").unwrap();
                        assert!(script.contains("cargo run --release --locked -- render --convention both -o out/"));
                        "bumpmap render --convention both -o out/ && test -s out/default-surface-local.png && test -s out/default-eye.png".to_string()
                    }
                    None => line.to_string(),
                };
                assert!(
                    line.starts_with("bumpmap ") || line.starts_with("mkdir "),
                    "{at}: `{line}` is neither run here nor listed in RUN_ELSEWHERE"
                );
                if line.starts_with("bumpmap serve") {
                    run_serve_example(dir.path(), &line, &at);
                } else {
                    let out = shell(dir.path(), &line).output().unwrap();
                    assert!(
                        out.status.success(),
                        "{at}: `{line}` exited {:?}: {}",
                        out.status.code(),
                        String::from_utf8_lossy(&out.stderr)
                    );
                }
                ran.push(at);
            }
        }
    }
    // The README's 4 commands and its quick start's render, 1 in concepts.md, 3 in
    // install.md, 1 in regress.md, 4 TOML examples: 14 as of this test.
    assert!(ran.len() >= 14, "ran only {ran:?}");
}
