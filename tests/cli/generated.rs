//! What is generated from the command-line definition: the shell completions, the
//! manual pages and `--version`, used as a shell, `man` and a user use them.

use crate::common::{bumpmap, stderr, stdout};

/// What bash's completion offers after `line` (the words typed so far, the last
/// one being completed), with the script `bumpmap completions bash` prints loaded.
fn bash_completes(script: &std::path::Path, words: &[&str]) -> Vec<String> {
    let quoted: Vec<String> = words.iter().map(|w| format!("'{w}'")).collect();
    let program = format!(
        "source '{}'; COMP_WORDS=({}); COMP_CWORD={}; COMP_LINE='{}'; COMP_POINT=${{#COMP_LINE}}; \
         _bumpmap bumpmap '{}' '{}'; printf '%s\\n' \"${{COMPREPLY[@]}}\"",
        script.display(),
        quoted.join(" "),
        words.len() - 1,
        words.join(" "),
        words[words.len() - 1],
        words[words.len() - 2],
    );
    let out = std::process::Command::new("bash").args(["--norc", "-c", &program]).output().unwrap();
    assert!(out.status.success(), "bash: {}", String::from_utf8_lossy(&out.stderr));
    String::from_utf8(out.stdout).unwrap().lines().map(str::to_string).collect()
}

#[test]
fn bash_completes_the_subcommands_their_options_and_their_choices() {
    let dir = tempfile::tempdir().unwrap();
    let out = bumpmap(&["completions", "bash"]);
    assert!(out.status.success(), "{}", stderr(&out));
    let script = dir.path().join("bumpmap.bash");
    std::fs::write(&script, &out.stdout).unwrap();
    // `bumpmap <TAB>`: every subcommand (14 of them, and help).
    let all = bash_completes(&script, &["bumpmap", ""]);
    for command in ["render", "compare", "reference", "regress", "serve", "completions", "man"] {
        assert!(all.contains(&command.to_string()), "`bumpmap <TAB>` offers {all:?}, not {command}");
    }
    // `bumpmap comp<TAB>`: the two that start so.
    assert_eq!(bash_completes(&script, &["bumpmap", "comp"]), ["compare", "completions"]);
    // An option of one subcommand, and the choices of a value.
    assert!(bash_completes(&script, &["bumpmap", "compare", "--ab"]).contains(&"--ablate".to_string()));
    assert_eq!(bash_completes(&script, &["bumpmap", "regress", "--update", ""]), ["missing", "changed", "all"]);
}

#[test]
fn zsh_and_fish_completions_name_every_subcommand() {
    for shell in ["zsh", "fish"] {
        let out = bumpmap(&["completions", shell]);
        assert!(out.status.success(), "{}", stderr(&out));
        let script = stdout(&out);
        for command in ["render", "compare", "job", "sweep", "diff", "regress", "serve", "man"] {
            assert!(script.contains(command), "the {shell} completions lack {command}");
        }
    }
    let out = bumpmap(&["completions", "tcsh"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(stderr(&out).contains("invalid value 'tcsh'"), "{}", stderr(&out));
}

#[test]
fn man_writes_one_page_per_subcommand_that_man_reads() {
    let dir = tempfile::tempdir().unwrap();
    let pages = dir.path().join("man");
    let out = bumpmap(&["man", "-o", pages.to_str().unwrap()]);
    assert!(out.status.success(), "{}", stderr(&out));
    let mut names = crate::common::files_in(&pages);
    names.sort();
    let commands = [
        "bake",
        "bench",
        "compare",
        "completions",
        "diff",
        "info",
        "job",
        "man",
        "reference",
        "regress",
        "render",
        "scene",
        "serve",
        "sweep",
    ];
    let mut wanted: Vec<String> = commands.iter().map(|c| format!("bumpmap-{c}.1")).collect();
    wanted.push("bumpmap.1".into());
    wanted.sort();
    assert_eq!(names, wanted);
    let compare = std::fs::read_to_string(pages.join("bumpmap-compare.1")).unwrap();
    assert!(compare.contains(".TH bumpmap-compare 1 "), "{compare}");
    // Its options, the global ones included, each with its help text.
    for option in ["ablate", "across\\-drivers", "truth", "device", "gpu\\-timeout"] {
        assert!(compare.contains(&format!("\\-\\-{option}")), "bumpmap-compare.1 lacks --{option}");
    }
    // man-db renders it, where it is installed (`scripts/dev` does not install it).
    if std::process::Command::new("man").arg("--version").output().is_ok_and(|o| o.status.success()) {
        let shown = std::process::Command::new("man")
            .args(["-l", pages.join("bumpmap-compare.1").to_str().unwrap()])
            .env("MANPAGER", "cat")
            .env("MANWIDTH", "80")
            .output()
            .unwrap();
        // Words as man justifies them, joined by one space.
        let text = String::from_utf8_lossy(&shown.stdout).split_whitespace().collect::<Vec<_>>().join(" ");
        assert!(text.contains("bumpmap-compare - Compare both conventions"), "{text}");
        assert!(text.contains("--ablate"), "{text}");
    }
}

#[test]
fn version_names_the_crate_version_and_says_a_debug_build_has_no_commit() {
    // The tests run a debug build, whose build script does not follow HEAD (build.rs
    // says why); scripts/deb-test checks that the release binary names HEAD's commit.
    let out = bumpmap(&["--version"]);
    assert!(out.status.success());
    assert_eq!(stdout(&out), format!("bumpmap {} (debug build, commit not recorded)\n", env!("CARGO_PKG_VERSION")));
}
