//! `scripts/lavapipe-floor`, which the README's cold-start row is measured against:
//! its C program builds, renders its frame on lavapipe (the centre pixel checked by
//! the program itself) and the script prints the three timings.

use std::process::Command;

#[test]
fn the_lavapipe_floor_builds_renders_its_frame_and_times_both_floors_beside_bumpmap() {
    let out = Command::new("scripts/lavapipe-floor")
        .args(["--rounds", "1", "--bumpmap", env!("CARGO_BIN_EXE_bumpmap")])
        .output()
        .unwrap();
    let (stdout, stderr) = (String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
    assert!(out.status.success(), "{stdout}{stderr}");
    for row in ["floor device ", "floor render ", "bumpmap render 256² "] {
        let line = stdout.lines().find(|l| l.starts_with(row)).unwrap_or_else(|| panic!("no {row:?} row:\n{stdout}"));
        let wall: f64 = line.split_whitespace().skip_while(|w| *w != "wall").nth(1).unwrap().parse().unwrap();
        assert!(wall > 0.0 && wall < 60_000.0, "{line}");
    }
    assert!(stdout.starts_with("1 interleaved rounds"), "{stdout}");
}

#[test]
fn the_lavapipe_floor_refuses_no_rounds_and_a_missing_binary_saying_what_to_do() {
    let run = |args: &[&str]| Command::new("scripts/lavapipe-floor").args(args).output().unwrap();
    let zero = run(&["--rounds", "0", "--no-bumpmap"]);
    assert_eq!(zero.status.code(), Some(2), "a usage error");
    assert!(String::from_utf8_lossy(&zero.stderr).ends_with("error: --rounds 0: at least 1\n"));
    let missing = run(&["--rounds", "1", "--bumpmap", "/nonexistent/bumpmap"]);
    assert_eq!(missing.status.code(), Some(2), "a usage error");
    let said = String::from_utf8_lossy(&missing.stderr);
    assert!(
        said.contains("--bumpmap /nonexistent/bumpmap: not built (cargo build --release), or pass --no-bumpmap"),
        "{said}"
    );
}
