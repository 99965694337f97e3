//! Signals, memory and leftovers, command by command: every command stops soon
//! after the first SIGINT/SIGTERM with 130/143 and leaves nothing; a command that
//! would need more memory than its budget is refused before it starts; a killed
//! `compare`'s staging folder is removed by the next run; long references show
//! progress on a terminal only.

use crate::common::{self, command, files_in, stderr};
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// How long after the signal a command may take to exit. Not a timing test: each
/// run below takes 10 s or more uninterrupted (debug build, validation on), and
/// stops in about 0.1 s (measured: 20 to 300 ms on 2 loaded cores).
const STOPPED_WITHIN: Duration = Duration::from_secs(2);

struct Interrupted {
    code: Option<i32>,
    /// From the signal to the exit.
    after: Duration,
    stderr: String,
}

/// Runs `bumpmap ARGS` in `dir` (with `TMPDIR` there too), waits `delay` (the
/// command is then mid-run), sends each of `signals` (or sleeps, for `sleep S`), and
/// waits for the exit.
fn interrupt(dir: &Path, args: &[&str], delay: Duration, signals: &[&str]) -> Interrupted {
    interrupt_when(dir, args, delay, &|_| true, signals)
}

/// [`interrupt`], once `ready(dir)` too.
fn interrupt_when(
    dir: &Path,
    args: &[&str],
    delay: Duration,
    ready: &dyn Fn(&Path) -> bool,
    signals: &[&str],
) -> Interrupted {
    let mut child =
        command(args).current_dir(dir).env("TMPDIR", dir).stdout(Stdio::null()).stderr(Stdio::piped()).spawn().unwrap();
    std::thread::sleep(delay);
    let waiting = Instant::now();
    while !ready(dir) {
        assert!(waiting.elapsed() < Duration::from_secs(60), "{args:?}: not ready");
        std::thread::sleep(Duration::from_millis(10));
    }
    assert!(child.try_wait().unwrap().is_none(), "{args:?} ended within {delay:?}: too short a run to interrupt");
    let sent = Instant::now();
    for signal in signals {
        match signal.strip_prefix("sleep ") {
            Some(seconds) => std::thread::sleep(Duration::from_secs_f64(seconds.parse().unwrap())),
            None => assert!(Command::new("kill").args([*signal, &child.id().to_string()]).status().unwrap().success()),
        }
    }
    let status = loop {
        if let Some(status) = child.try_wait().unwrap() {
            break status;
        }
        assert!(sent.elapsed() < Duration::from_secs(60), "{args:?} did not stop after {signals:?}");
        std::thread::sleep(Duration::from_millis(5));
    };
    let after = sent.elapsed();
    let mut err = String::new();
    std::io::Read::read_to_string(&mut child.stderr.take().unwrap(), &mut err).unwrap();
    eprintln!("{args:?}: {signals:?} → exit {:?} after {} ms", status.code(), after.as_millis());
    Interrupted { code: status.code(), after, stderr: err }
}

/// Asserts the run stopped soon with the signal's code, and `dir` holds only `inputs`.
fn assert_stopped(dir: &Path, run: &Interrupted, code: i32, inputs: &[&str]) {
    assert_eq!(run.code, Some(code), "{}", run.stderr);
    assert!(run.after < STOPPED_WITHIN, "stopped {} ms after the signal: {}", run.after.as_millis(), run.stderr);
    let name = if code == 130 { "SIGINT" } else { "SIGTERM" };
    assert!(run.stderr.contains(&format!("interrupted by {name}")), "{}", run.stderr);
    assert_eq!(files_in(dir), inputs, "only the inputs are left: {}", run.stderr);
}

/// A sphere so finely tessellated (2048² quads: 4.2 M vertices, 0.6 GB) that
/// building its mesh takes seconds, in one call nothing interrupts.
const DENSE: [&str; 6] = ["--set", "mesh.shape=\"sphere\"", "--set", "mesh.segments=[2048,2048]", "--set", "width=64"];

/// Copies the shipped scene `scenes/NAME.toml` into `dir/scenes/`.
fn scene_in(dir: &Path, name: &str) {
    let scenes = dir.join("scenes");
    std::fs::create_dir_all(&scenes).unwrap();
    let file = format!("{name}.toml");
    std::fs::copy(Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes").join(&file), scenes.join(&file)).unwrap();
}

fn start() -> Duration {
    Duration::from_millis(1500)
}

#[test]
fn reference_stops_at_the_next_row_on_either_signal() {
    for (signal, code) in [("-INT", 130), ("-TERM", 143)] {
        let dir = tempfile::tempdir().unwrap();
        // 256² at 16×16 samples: 9 s in a release build, over a minute in debug.
        let args = ["reference", "--set", "width=256", "--set", "height=256", "--samples", "16", "-o", "x.png"];
        let run = interrupt(dir.path(), &args, start(), &[signal]);
        assert_stopped(dir.path(), &run, code, &[]);
        assert!(run.stderr.contains(" of 256 rows; nothing was written to x.png"), "{}", run.stderr);
    }
}

#[test]
fn a_second_signal_names_both_and_the_first_decides_the_code() {
    let dir = tempfile::tempdir().unwrap();
    let mut args = vec!["render", "--set", "height=64", "-o", "x.png"];
    args.extend(DENSE);
    // SIGTERM, then SIGINT 20 ms later, within the 80 ms before a hard stop. Two
    // signals pending at once are taken in signal-number order (SIGINT first), and
    // on a loaded machine the hard stop may begin before the second is taken: the
    // first one taken decides, and the message names what was taken (the wording
    // itself is the unit test of `cli::interrupt`).
    let run = interrupt(dir.path(), &args, Duration::from_millis(500), &["-TERM", "sleep 0.02", "-INT"]);
    let taken = [
        ("interrupted by SIGTERM, then SIGINT: stopped at once", 143),
        ("interrupted by SIGINT, then SIGTERM: stopped at once", 130),
        ("interrupted by SIGTERM: stopped at once", 143),
    ];
    let Some((_, code)) = taken.iter().find(|(m, _)| run.stderr.contains(m)) else { panic!("{}", run.stderr) };
    assert_stopped(dir.path(), &run, *code, &[]);
}

#[test]
fn a_one_off_render_inside_a_long_step_is_stopped_where_it_is() {
    let dir = tempfile::tempdir().unwrap();
    let mut args = vec!["render", "--set", "height=64", "-o", "x.png"];
    args.extend(DENSE);
    let run = interrupt(dir.path(), &args, start(), &["-INT"]);
    assert_stopped(dir.path(), &run, 130, &[]);
    assert!(run.stderr.contains("stopped at once; the files being written were removed"), "{}", run.stderr);
}

#[test]
fn a_job_stops_on_sigint_with_only_complete_frames() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("s.toml"), bumpmap::scene::DEFAULT_SCENE_TOML).unwrap();
    let job = "scene = \"s.toml\"\nset = [\"width=64\", \"height=64\"]\nframes = 20000\noutput = \"out/\"\n";
    std::fs::write(dir.path().join("job.toml"), job).unwrap();
    let some_frames = |dir: &Path| dir.join("out").is_dir() && files_in(&dir.join("out")).len() > 3;
    let run = interrupt_when(dir.path(), &["job", "job.toml", "-q"], start(), &some_frames, &["-INT"]);
    assert_eq!(run.code, Some(130), "{}", run.stderr);
    assert!(run.after < STOPPED_WITHIN, "{} ms", run.after.as_millis());
    assert!(run.stderr.contains("rerun the command to resume"), "{}", run.stderr);
    let out = dir.path().join("out");
    for f in files_in(&out) {
        assert!(!f.ends_with(".tmp"), "{f} left");
        if f.ends_with(".png") {
            bumpmap::png_io::read_png(&out.join(&f)).unwrap_or_else(|e| panic!("{e}"));
        }
    }
}

#[test]
fn compare_and_sweep_stop_and_write_no_folder() {
    for (signal, code) in [("-INT", 130), ("-TERM", 143)] {
        let dir = tempfile::tempdir().unwrap();
        // A 1024² torus: the reference alone takes over 10 s in debug.
        let args = ["compare", "scenes/torus.toml", "--set", "width=1024", "--set", "height=1024", "-o", "c"];
        scene_in(dir.path(), "torus");
        let run = interrupt(dir.path(), &args, start(), &[signal]);
        assert_stopped(dir.path(), &run, code, &["scenes"]);
        assert!(run.stderr.contains("nothing was written to c"), "{}", run.stderr);
    }
    let dir = tempfile::tempdir().unwrap();
    let values: Vec<String> = (0..40).map(|i| format!("{}", 0.01 + i as f64 * 0.001)).collect();
    let vary = format!("bump.amplitude={}", values.join(","));
    let args = ["sweep", "--vary", &vary, "--set", "width=512", "--set", "height=512", "-o", "sw"];
    let run = interrupt(dir.path(), &args, start(), &["-INT"]);
    assert_stopped(dir.path(), &run, 130, &[]);
}

#[test]
fn a_banded_compare_stops_at_the_next_row_and_writes_no_folder() {
    // 8192² under 1 GB: in bands of 128 rows, minutes in debug. Measured: 117 to 139 ms
    // from the signal to the exit (once 2.3 s, a hard stop inside a band's files while
    // the other signal tests loaded the 2 cores).
    let dir = tempfile::tempdir().unwrap();
    let args = ["--max-memory", "1G", "compare", "--set", "width=8192", "--set", "height=8192", "-o", "c"];
    let run = interrupt(dir.path(), &args, start(), &["-INT"]);
    assert_stopped(dir.path(), &run, 130, &[]);
    assert!(run.stderr.contains("nothing was written to c"), "{}", run.stderr);
}

#[test]
fn bake_diff_and_regress_stop_on_sigint() {
    let dir = tempfile::tempdir().unwrap();
    scene_in(dir.path(), "torus");
    // The torus's map at 4096²: 18 s in debug.
    let run =
        interrupt(dir.path(), &["bake", "scenes/torus.toml", "--size", "4096", "-o", "n.png"], start(), &["-INT"]);
    assert_stopped(dir.path(), &run, 130, &["scenes"]);

    // Two 4096² images that differ everywhere: pixelmatch checks every pixel for anti-aliasing.
    let dir = tempfile::tempdir().unwrap();
    for (name, c) in [("a.png", [255, 0, 0, 255]), ("b.png", [0, 0, 255, 255])] {
        let image = image::RgbaImage::from_pixel(4096, 4096, image::Rgba(c));
        bumpmap::png_io::write_rgba(&dir.path().join(name), &image).unwrap();
    }
    let run = interrupt(dir.path(), &["diff", "a.png", "b.png", "-o", "d.png"], start(), &["-INT"]);
    assert_stopped(dir.path(), &run, 130, &["a.png", "b.png"]);

    let dir = tempfile::tempdir().unwrap();
    let suite = dir.path().join("suite");
    std::fs::create_dir(&suite).unwrap();
    let sphere = std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/sphere.toml")).unwrap();
    std::fs::write(suite.join("dense.toml"), sphere.replace("segments = [32, 16]", "segments = [2048, 2048]")).unwrap();
    let run = interrupt(dir.path(), &["regress", "suite", "--out", "o"], start(), &["-INT"]);
    assert_eq!(run.code, Some(130), "{}", run.stderr);
    assert!(run.after < STOPPED_WITHIN, "{} ms", run.after.as_millis());
    assert_eq!(files_in(&suite), ["dense.toml"], "{}", run.stderr);
}

#[test]
fn an_interrupted_regress_writes_its_summary_junit_and_report_with_the_rest_not_run() {
    // 120 small scenes (48² each, a few ms apiece): the signal comes after the first
    // verdicts are written, between scenes, where the run stops by itself.
    let dir = tempfile::tempdir().unwrap();
    let suite = dir.path().join("suite");
    std::fs::create_dir(&suite).unwrap();
    let sphere = std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/sphere.toml")).unwrap();
    let small = sphere.replace("width = 512", "width = 48").replace("height = 512", "height = 48");
    for i in 0..120 {
        std::fs::write(suite.join(format!("s{i:03}.toml")), &small).unwrap();
    }
    let args = ["regress", "suite", "--out", "o", "--junit", "j/junit.xml", "--report", "r"];
    let started = |dir: &Path| dir.join("o/s002-actual.png").exists();
    let run = interrupt_when(dir.path(), &args, Duration::ZERO, &started, &["-INT"]);
    assert_eq!(run.code, Some(130), "{}", run.stderr);
    assert!(run.stderr.contains("interrupted by SIGINT: "), "{}", run.stderr);
    let summary = std::fs::read_to_string(dir.path().join("o/summary.txt")).expect("the summary is written");
    let not_run = summary
        .lines()
        .filter(|l| l.ends_with(": not run: the run was interrupted before this scene's verdict"))
        .count();
    let missing = summary.lines().filter(|l| l.contains(": no golden (")).count();
    assert!(
        missing >= 3 && not_run > 0 && missing + not_run == 120,
        "{missing} missing, {not_run} not run:\n{summary}"
    );
    assert!(summary.contains(&format!("{missing} missing golden, {not_run} not run (interrupted)")), "{summary}");
    assert!(run.stderr.contains(&format!("{not_run} scenes not run")), "{}", run.stderr);
    let junit = std::fs::read_to_string(dir.path().join("j/junit.xml")).expect("the JUnit file is written");
    assert_eq!(junit.matches("<skipped ").count(), not_run, "{junit}");
    let skipped = "<skipped message=\"s119: not run: the run was interrupted before this scene&apos;s verdict\" \
                   type=\"interrupted\"/>";
    assert!(junit.contains(skipped), "{junit}");
    assert_eq!(junit.matches("<failure ").count(), missing, "{junit}");
    let page = std::fs::read_to_string(dir.path().join("r/index.html")).expect("the report is written");
    assert_eq!(page.matches("data-status=\"not-run\"").count(), not_run);
    assert!(page.contains(&format!("The run was interrupted: {not_run} scenes without a verdict")), "the page says so");
    assert_eq!(files_in(&suite).len(), 120, "no golden written");
}

#[test]
fn bench_and_bench_job_stop_on_sigint_and_leave_no_scratch_folder() {
    for args in [
        &["bench", "--size", "64", "--frames", "1000000"][..],
        &["bench", "--job", "--size", "64", "--frames", "1000000"][..],
    ] {
        let dir = tempfile::tempdir().unwrap();
        let run = interrupt(dir.path(), args, start(), &["-INT"]);
        // TMPDIR is `dir`: the job benchmark's scratch folder is gone too.
        assert_stopped(dir.path(), &run, 130, &[]);
    }
}

#[test]
fn serve_still_ends_with_0_on_sigint() {
    let dir = tempfile::tempdir().unwrap();
    let run = interrupt(dir.path(), &["serve", "--port", "0"], start(), &["-INT"]);
    assert_eq!(run.code, Some(0), "{}", run.stderr);
}

#[test]
fn over_the_memory_budget_a_command_is_refused_naming_the_estimate_and_the_key() {
    let dir = tempfile::tempdir().unwrap();
    let big = ["--set", "width=8192", "--set", "height=8192"];
    // The attribution holds whole images (a plain compare this size runs in bands).
    let o =
        common::bumpmap_in(dir.path(), &[&["compare", "--ablate", "--max-memory", "1G", "-o", "c"][..], &big].concat());
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let e = stderr(&o);
    // 8192² × (160 + 3 × 44 + 3 × 25) B a pixel (measured at 4096²).
    assert!(e.contains("comparing a 8192×8192 scene needs about 24.6 GB"), "{e}");
    assert!(e.contains("; or drop --ablate, --truth and --across-drivers, which hold whole images"), "{e}");
    assert!(e.contains("over the memory budget of 1.0 GB (--max-memory 1.0 GB): lower width/height"), "{e}");
    let mut dense = vec!["render", "--max-memory", "300M", "-o", "s.png", "--set", "height=64"];
    dense.extend(DENSE);
    let o = common::bumpmap_in(dir.path(), &dense);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    // 2049² vertices of 48 B and 2048² quads of 24 B of indices, twice: 604.4 MB, and the frames.
    assert!(stderr(&o).contains("needs about 604.5 MB"), "{}", stderr(&o));
    assert!(stderr(&o).contains("lower mesh.segments"), "{}", stderr(&o));
    let o = common::bumpmap_in(dir.path(), &["bench", "--size", "16384", "--max-memory", "2GiB"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("lower --size"), "{}", stderr(&o));
    let o = common::bumpmap_in(dir.path(), &["render", "--max-memory", "lots", "-o", "x.png"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("expected a size such as 4G"), "{}", stderr(&o));
    assert!(files_in(dir.path()).is_empty(), "{:?}", files_in(dir.path()));
}

#[test]
fn a_killed_compare_leaves_a_staging_folder_that_the_next_run_removes_and_a_live_ones_is_kept() {
    let dir = tempfile::tempdir().unwrap();
    let mut child = command(&["compare", "--set", "width=1024", "--set", "height=1024", "-o", "c"])
        .current_dir(dir.path())
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let staging = |dir: &Path| -> Vec<String> {
        files_in(dir).into_iter().filter(|n| n.starts_with(".bumpmap-c-") && n.ends_with(".tmp")).collect()
    };
    let started = Instant::now();
    while staging(dir.path()).is_empty() {
        assert!(started.elapsed() < Duration::from_secs(60), "no staging folder");
        std::thread::sleep(Duration::from_millis(10));
    }
    child.kill().unwrap(); // SIGKILL: nothing can clean up
    child.wait().unwrap();
    let killed = staging(dir.path());
    assert_eq!(killed.len(), 1, "{killed:?}");
    assert!(killed[0].starts_with(&format!(".bumpmap-c-p{}-", child.id())), "{killed:?}");
    // One of a live process (this test's), and one of another destination.
    let live = format!(".bumpmap-c-p{}-abcdef.tmp", std::process::id());
    std::fs::create_dir(dir.path().join(&live)).unwrap();
    let other = ".bumpmap-d-p999999999-abcdef.tmp";
    std::fs::create_dir(dir.path().join(other)).unwrap();
    let o = common::bumpmap_in(dir.path(), &["compare", "--set", "width=32", "--set", "height=32", "-o", "c"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(staging(dir.path()), [live], "the killed run's folder is gone, the live one's kept");
    assert!(dir.path().join(other).is_dir(), "another destination's folders are not this run's business");
    assert!(dir.path().join("c/metrics.json").is_file());
}

#[test]
fn the_reference_shows_progress_on_a_terminal_only_and_not_with_quiet() {
    let dir = tempfile::tempdir().unwrap();
    let args = ["reference", "--set", "width=64", "--set", "height=48", "--samples", "4", "-o", "x.png"];
    let o = common::bumpmap_in(dir.path(), &args);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(stderr(&o), "", "no progress where stderr is not a terminal");
    // On a terminal (script(1) gives it one): a bar of rows; none with --quiet.
    let on_terminal = |extra: &str| {
        let line = format!("{} {} {extra}", env!("CARGO_BIN_EXE_bumpmap"), args.join(" "));
        let o = Command::new("script")
            .args(["-qec", &line, "/dev/null"])
            .current_dir(dir.path())
            .env("COLUMNS", "120")
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stdout));
        String::from_utf8_lossy(&o.stdout).into_owned()
    };
    let shown = on_terminal("");
    assert!(shown.contains("/48 rows"), "{shown:?}");
    let quiet = on_terminal("--quiet");
    assert!(!quiet.contains("rows"), "{quiet:?}");
}

#[test]
fn the_streamed_reference_png_holds_the_library_references_pixels() {
    let dir = tempfile::tempdir().unwrap();
    // One band, encoded whole; and 1030×1020 (1.05 M pixels): two bands of 1018 and 2
    // rows, streamed.
    let cases = [
        (&["width=67", "height=45"][..], 1),
        (&["width=40", "height=31"][..], 3),
        (&["width=1030", "height=1020"][..], 1),
    ];
    for (overrides, samples) in cases {
        let mut args =
            vec!["reference".to_string(), "-o".into(), "r.png".into(), "--samples".into(), samples.to_string()];
        for o in overrides {
            args.extend(["--set".to_string(), o.to_string()]);
        }
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        let o = common::bumpmap_in(dir.path(), &args);
        assert!(o.status.success(), "{}", stderr(&o));
        let overrides: Vec<String> = overrides.iter().map(|s| s.to_string()).collect();
        let scene = bumpmap::scene::Scene::parse(bumpmap::scene::DEFAULT_SCENE_TOML, "default", &overrides).unwrap();
        let exact = bumpmap::reference::render(&scene, &bumpmap::reference::ReferenceOptions { samples }).unwrap();
        let png = bumpmap::png_io::read_png(&dir.path().join("r.png")).unwrap();
        assert_eq!(png.image, exact.image, "{overrides:?}");
        assert!(exact.covered_count > 0);
    }
}
