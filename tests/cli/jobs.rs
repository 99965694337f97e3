//! Render jobs as a user (or a scheduler) runs them: sharded runs that agree byte
//! for byte, reruns that resume after a kill, a changed job refused, signals,
//! progress lines, the animated PNG.

use crate::common;
use std::path::Path;
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

fn text(bytes: &[u8]) -> String {
    String::from_utf8_lossy(bytes).into_owned()
}

fn ok(o: &Output) {
    assert!(o.status.success(), "exit {:?}\nstdout: {}\nstderr: {}", o.status.code(), text(&o.stdout), text(&o.stderr));
}

/// A folder with the default scene as `s.toml` and `job.toml` holding `job`.
fn job_folder(job: &str) -> tempfile::TempDir {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("s.toml"), bumpmap::scene::DEFAULT_SCENE_TOML).unwrap();
    std::fs::write(dir.path().join("job.toml"), job).unwrap();
    dir
}

/// The files below `dir`, as sorted paths relative to it (temporary files included).
fn names(dir: &Path) -> Vec<String> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else {
                out.push(p.strip_prefix(dir).unwrap().to_string_lossy().into_owned());
            }
        }
    }
    out.sort();
    out
}

/// Every file below `dir`, relative path → bytes.
fn tree(dir: &Path) -> std::collections::BTreeMap<String, Vec<u8>> {
    names(dir).into_iter().map(|n| (n.clone(), std::fs::read(dir.join(&n)).unwrap())).collect()
}

/// The two folders hold the same files with the same bytes (naming the first that
/// differs rather than printing the bytes).
fn assert_same_files(a: &Path, b: &Path) {
    let (ta, tb) = (tree(a), tree(b));
    assert_eq!(ta.keys().collect::<Vec<_>>(), tb.keys().collect::<Vec<_>>(), "{} vs {}", a.display(), b.display());
    if let Some(name) = ta.keys().find(|k| ta[*k] != tb[*k]) {
        panic!("{name} differs between {} and {}", a.display(), b.display());
    }
}

fn pngs(dir: &Path) -> Vec<String> {
    names(dir).into_iter().filter(|n| n.ends_with(".png")).collect()
}

fn temporaries(dir: &Path) -> Vec<String> {
    names(dir).into_iter().filter(|n| n.ends_with(".tmp")).collect()
}

/// 2 grid points x 2 conventions x 5 frames = 20 small images.
const GRID_JOB: &str = "scene = \"s.toml\"\nset = [\"width=24\", \"height=20\"]\n\
                        vary = [\"mesh.subdivisions=2,16\"]\nconventions = [\"surface-local\", \"eye\"]\n\
                        frames = 5\nfps = 10\noutput = \"out/{mesh.subdivisions}/{convention}-{frame:03}.png\"\n";

#[test]
fn shards_in_any_order_with_any_frames_in_flight_and_encoders_write_the_bytes_of_one_run() {
    let dir = job_folder(GRID_JOB);
    ok(&common::bumpmap_in(dir.path(), &["job", "job.toml", "--in-flight", "1", "--encode-threads", "1", "-q"]));
    let whole = tree(&dir.path().join("out"));
    assert_eq!(whole.keys().filter(|n| n.ends_with(".png")).count(), 20);
    for (count, flight, threads) in [(3, "3", "2"), (4, "8", "3")] {
        let out = format!("sharded-{count}/{{mesh.subdivisions}}/{{convention}}-{{frame:03}}.png");
        for index in (0..count).rev() {
            let shard = format!("{index}/{count}");
            let o = common::bumpmap_in(
                dir.path(),
                &["job", "job.toml", "-o", &out, "--shard", &shard, "--in-flight", flight, "--encode-threads", threads],
            );
            ok(&o);
            let n = 20usize.div_ceil(count) - usize::from(index >= 20 % count && 20 % count != 0);
            assert!(text(&o.stdout).starts_with(&format!("{n} frames in ")), "{shard}: {}", text(&o.stdout));
            assert!(text(&o.stdout).contains(&format!("shard {shard}: {n} of 20 images")), "{}", text(&o.stdout));
        }
        assert_same_files(&dir.path().join(format!("sharded-{count}")), &dir.path().join("out"));
    }
    // More shards than images: the extra shards have nothing to do, and say so.
    let small = job_folder("scene = \"s.toml\"\nset = [\"width=16\", \"height=16\"]\nframes = 3\noutput = \"out/\"\n");
    ok(&common::bumpmap_in(small.path(), &["job", "job.toml", "-o", "whole/", "-q"]));
    for index in 0..5 {
        let o = common::bumpmap_in(small.path(), &["job", "job.toml", "--shard", &format!("{index}/5")]);
        ok(&o);
        if index >= 3 {
            assert!(
                text(&o.stdout).contains(&format!("shard {index}/5 has no frames: the job has 3 images")),
                "{}",
                text(&o.stdout)
            );
        }
    }
    assert_eq!(names(&small.path().join("out")).len(), 4, "3 frames and the manifest");
    assert_same_files(&small.path().join("out"), &small.path().join("whole"));
}

#[test]
fn shards_running_at_once_into_one_folder_write_one_manifest_and_every_frame() {
    let dir = job_folder(GRID_JOB);
    ok(&common::bumpmap_in(
        dir.path(),
        &["job", "job.toml", "-o", "whole/{mesh.subdivisions}/{convention}-{frame:03}.png", "-q"],
    ));
    let children: Vec<Child> = (0..4)
        .map(|i| {
            common::command(&["job", "job.toml", "--shard", &format!("{i}/4"), "-q"])
                .current_dir(dir.path())
                .stdout(Stdio::piped())
                .stderr(Stdio::piped())
                .spawn()
                .unwrap()
        })
        .collect();
    for child in children {
        ok(&child.wait_with_output().unwrap());
    }
    assert_same_files(&dir.path().join("out"), &dir.path().join("whole"));
}

#[test]
fn the_scheduler_index_picks_the_shard_and_a_missing_count_is_an_error() {
    let dir = job_folder(GRID_JOB);
    let o = common::command(&["job", "job.toml"])
        .current_dir(dir.path())
        .env("SLURM_ARRAY_TASK_ID", "7")
        .env("SLURM_ARRAY_TASK_MIN", "6")
        .env("SLURM_ARRAY_TASK_COUNT", "3")
        .output()
        .unwrap();
    ok(&o);
    assert!(text(&o.stdout).contains("shard 1/3: 7 of 20 images"), "{}", text(&o.stdout));
    assert_eq!(pngs(&dir.path().join("out")).len(), 7);
    let o = common::command(&["job", "job.toml"])
        .current_dir(dir.path())
        .env("JOB_COMPLETION_INDEX", "2")
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(
        text(&o.stderr).contains("JOB_COMPLETION_INDEX=2 is set but the shard count is not"),
        "{}",
        text(&o.stderr)
    );
    let o = common::command(&["job", "job.toml"])
        .current_dir(dir.path())
        .env("JOB_COMPLETION_INDEX", "2")
        .env("BUMPMAP_SHARDS", "3")
        .output()
        .unwrap();
    ok(&o);
    assert!(text(&o.stdout).contains("shard 2/3: 6 of 20 images"), "{}", text(&o.stdout));
    // --shard wins over the environment.
    let o = common::command(&["job", "job.toml", "--shard", "0/3"])
        .current_dir(dir.path())
        .env("JOB_COMPLETION_INDEX", "9")
        .output()
        .unwrap();
    ok(&o);
    assert_eq!(pngs(&dir.path().join("out")).len(), 20);
}

const ANIMATION_JOB: &str = "scene = \"s.toml\"\nset = [\"width=20\", \"height=20\"]\nframes = 12\noutput = \"out/\"\n";

fn frame(n: u32) -> String {
    format!("s-surface-local-{n:04}.png")
}

/// Runs `ANIMATION_JOB` again and checks that it found all 12 frames done.
fn rerun_renders_nothing(dir: &Path) {
    let o = common::bumpmap_in(dir, &["job", "job.toml"]);
    ok(&o);
    assert!(
        text(&o.stdout).starts_with("0 frames in ") && text(&o.stdout).contains("(12 already done)"),
        "{}",
        text(&o.stdout)
    );
}

#[test]
fn a_rerun_skips_done_frames_redoes_damaged_ones_and_removes_only_its_own_stale_temporaries() {
    let dir = job_folder(ANIMATION_JOB);
    ok(&common::bumpmap_in(dir.path(), &["job", "job.toml", "-q"]));
    let out = dir.path().join("out");
    let clean = tree(&out);
    // What a killed run and a bad disk leave behind: a truncated frame, a missing one,
    // a flipped bit, and temporary files of a frame of this shard and of the other's.
    let bytes = &clean[&frame(2)];
    std::fs::write(out.join(frame(2)), &bytes[..bytes.len() / 2]).unwrap();
    std::fs::remove_file(out.join(frame(4))).unwrap();
    let mut flipped = clean[&frame(6)].clone();
    let at = flipped.len() - 20;
    flipped[at] ^= 1;
    std::fs::write(out.join(frame(6)), flipped).unwrap();
    std::fs::write(out.join(".bumpmap-s-surface-local-0008.Ab12Cd.png.tmp"), b"half a frame").unwrap();
    std::fs::write(out.join(".bumpmap-s-surface-local-0009.Xy34Zw.png.tmp"), b"another shard's").unwrap();
    // A manifest's temporary file: an hour old is stale; a fresh one may be a shard's
    // being written right now.
    let old = out.join(".bumpmap-bumpmap-manifest.Qw12Er.json.tmp");
    std::fs::write(&old, b"{").unwrap();
    let hour_ago = std::time::SystemTime::now() - Duration::from_secs(3600);
    std::fs::File::options().write(true).open(&old).unwrap().set_modified(hour_ago).unwrap();
    std::fs::write(out.join(".bumpmap-bumpmap-manifest.Ty56Ui.json.tmp"), b"{").unwrap();

    let o = common::bumpmap_in(dir.path(), &["job", "job.toml", "--shard", "0/2"]);
    ok(&o);
    assert!(
        text(&o.stdout).starts_with("3 frames in ")
            && text(&o.stdout).contains("(3 already done, 2 redone, shard 0/2: 6 of 12 images)"),
        "{}",
        text(&o.stdout)
    );
    assert!(text(&o.stderr).contains("s-surface-local-0002.png: not a complete PNG"), "{}", text(&o.stderr));
    assert_eq!(
        temporaries(&out),
        [".bumpmap-bumpmap-manifest.Ty56Ui.json.tmp", ".bumpmap-s-surface-local-0009.Xy34Zw.png.tmp"]
    );
    for t in temporaries(&out) {
        std::fs::remove_file(out.join(t)).unwrap();
    }
    assert_eq!(tree(&out), clean);
    // Done is done: a third run renders nothing.
    rerun_renders_nothing(dir.path());
}

/// `path`'s pixels written again as a frame of the previous version wrote them: an
/// 8-bit RGB PNG whose only text chunk is tEXt `bumpmap-scene-sha256`.
fn rewrite_as_previous_version(path: &Path) {
    let png = bumpmap::png_io::read_png(path).unwrap();
    let hash = png.record.scene_sha256.expect("a frame records its scene");
    let rgb = image::DynamicImage::ImageRgba8(png.image).to_rgb8();
    let mut bytes = Vec::new();
    let mut encoder = png::Encoder::new(&mut bytes, rgb.width(), rgb.height());
    encoder.set_color(png::ColorType::Rgb);
    encoder.add_text_chunk("bumpmap-scene-sha256".into(), hash).unwrap();
    let mut writer = encoder.write_header().unwrap();
    writer.write_image_data(rgb.as_raw()).unwrap();
    writer.finish().unwrap();
    std::fs::write(path, bytes).unwrap();
}

#[test]
fn a_rerun_recognizes_the_frames_the_previous_version_wrote() {
    let dir = job_folder(ANIMATION_JOB);
    ok(&common::bumpmap_in(dir.path(), &["job", "job.toml", "-q"]));
    let out = dir.path().join("out");
    for n in 0..12 {
        rewrite_as_previous_version(&out.join(frame(n)));
    }
    let old = tree(&out);
    rerun_renders_nothing(dir.path());
    assert_eq!(tree(&out), old, "nothing rendered again");
}

/// Spawns a long job with stderr captured, and waits until `frames` PNGs exist.
fn spawn_until(dir: &Path, args: &[&str], frames: usize) -> Child {
    let mut child =
        common::command(args).current_dir(dir).stdout(Stdio::piped()).stderr(Stdio::piped()).spawn().unwrap();
    let out = dir.join("out");
    let start = Instant::now();
    while !(out.exists() && pngs(&out).len() >= frames) {
        if let Some(status) = child.try_wait().unwrap() {
            panic!("bumpmap ended ({status}) before {frames} frames were written");
        }
        assert!(start.elapsed() < Duration::from_secs(60), "no frames written");
        std::thread::sleep(Duration::from_millis(5));
    }
    child
}

fn wait(child: &mut Child) -> (std::process::ExitStatus, String) {
    let start = Instant::now();
    let status = loop {
        if let Some(status) = child.try_wait().unwrap() {
            break status;
        }
        assert!(start.elapsed() < Duration::from_secs(30), "bumpmap did not stop");
        std::thread::sleep(Duration::from_millis(10));
    };
    let mut err = String::new();
    std::io::Read::read_to_string(&mut child.stderr.take().unwrap(), &mut err).unwrap();
    (status, err)
}

const LONG_JOB: &str = "scene = \"s.toml\"\nset = [\"width=48\", \"height=48\"]\nframes = 400\noutput = \"out/\"\n";

#[test]
fn sigkill_at_any_moment_leaves_only_complete_frames_and_a_rerun_completes_the_job() {
    let dir = job_folder(LONG_JOB);
    let mut child = spawn_until(dir.path(), &["job", "job.toml", "-q"], 10);
    child.kill().unwrap(); // SIGKILL
    let (status, _) = wait(&mut child);
    assert_eq!(status.code(), None, "killed by a signal");
    let out = dir.path().join("out");
    let survived = pngs(&out);
    for f in &survived {
        image::open(out.join(f)).unwrap_or_else(|e| panic!("{f} is not complete after SIGKILL: {e}"));
    }
    let o = common::bumpmap_in(dir.path(), &["job", "job.toml"]);
    ok(&o);
    let want = format!("{} frames in ", 400 - survived.len());
    assert!(text(&o.stdout).starts_with(&want), "{want}…: {}", text(&o.stdout));
    assert!(
        text(&o.stdout).contains(&format!("({} already done)", survived.len())),
        "nothing redone: {}",
        text(&o.stdout)
    );
    assert!(temporaries(&out).is_empty(), "{:?}", temporaries(&out));
    assert_eq!(pngs(&out).len(), 400);
    // The same bytes as an uninterrupted run.
    ok(&common::bumpmap_in(dir.path(), &["job", "job.toml", "-o", "clean/", "-q"]));
    assert_same_files(&out, &dir.path().join("clean"));
}

#[test]
fn sigterm_finishes_the_frames_being_encoded_exits_143_and_says_how_to_resume() {
    let dir = job_folder(LONG_JOB);
    let mut child = spawn_until(dir.path(), &["job", "job.toml", "-q"], 5);
    Command::new("kill").args(["-TERM", &child.id().to_string()]).status().unwrap();
    let (status, err) = wait(&mut child);
    assert_eq!(status.code(), Some(143), "{err}");
    assert!(err.contains("interrupted by SIGTERM: ") && err.contains("rerun the command to resume"), "{err}");
    let out = dir.path().join("out");
    assert!(temporaries(&out).is_empty(), "{:?}", temporaries(&out));
    let done = pngs(&out);
    assert!(done.len() < 400, "stopped early");
    assert!(err.contains(&format!("{} of the 400 frames of this run are done", done.len())), "{err}");
    for f in &done {
        image::open(out.join(f)).unwrap_or_else(|e| panic!("{f}: {e}"));
    }
    let o = common::bumpmap_in(dir.path(), &["job", "job.toml"]);
    ok(&o);
    assert!(text(&o.stdout).contains(&format!("({} already done)", done.len())), "{}", text(&o.stdout));
    assert_eq!(pngs(&out).len(), 400);
}

#[test]
fn a_changed_job_is_refused_and_force_re_renders_only_what_changed() {
    let job = "scene = \"s.toml\"\nset = [\"width=16\", \"height=16\"]\nvary = [\"mesh.subdivisions=2,4\"]\nframes = 3\noutput = \"out/\"\n";
    let dir = job_folder(job);
    ok(&common::bumpmap_in(dir.path(), &["job", "job.toml", "-q"]));
    let out = dir.path().join("out");
    let before = tree(&out);
    assert_eq!(before.len(), 7, "{:?}", before.keys());

    std::fs::write(dir.path().join("job.toml"), job.replace("2,4", "2,8")).unwrap();
    let o = common::bumpmap_in(dir.path(), &["job", "job.toml"]);
    assert_eq!(o.status.code(), Some(2));
    let e = text(&o.stderr);
    assert!(e.contains("out/ holds the frames of another job (its bumpmap-manifest.json has job "), "{e}");
    assert!(e.contains("0 frames would change, 3 are new and 3 would be removed; render into another folder, or rerun with --force"), "{e}");
    assert_eq!(tree(&out), before, "a refused run changes nothing");

    let o = common::bumpmap_in(dir.path(), &["job", "job.toml", "--force"]);
    ok(&o);
    assert!(
        text(&o.stdout).starts_with("3 frames in ") && text(&o.stdout).contains("(3 already done)"),
        "{}",
        text(&o.stdout)
    );
    let after = tree(&out);
    let names: Vec<&String> = after.keys().collect();
    assert_eq!(
        names,
        [
            "bumpmap-manifest.json",
            "s-2-surface-local-0000.png",
            "s-2-surface-local-0001.png",
            "s-2-surface-local-0002.png",
            "s-8-surface-local-0000.png",
            "s-8-surface-local-0001.png",
            "s-8-surface-local-0002.png"
        ]
    );
    for n in 0..3 {
        let name = format!("s-2-surface-local-{n:04}.png");
        assert_eq!(after[&name], before[&name], "{name} was kept as it was");
    }
    // A change to every frame: all of them would change.
    std::fs::write(dir.path().join("job.toml"), job.replace("2,4", "2,8").replace("height=16", "height=17")).unwrap();
    let o = common::bumpmap_in(dir.path(), &["job", "job.toml"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(text(&o.stderr).contains("6 frames would change, 0 are new and 0 would be removed"), "{}", text(&o.stderr));
    let o = common::bumpmap_in(dir.path(), &["job", "job.toml", "--force"]);
    ok(&o);
    assert!(text(&o.stdout).contains("(6 redone)"), "{}", text(&o.stdout));
}

#[test]
fn progress_is_plain_lines_in_a_log_and_quiet_prints_nothing() {
    let dir = job_folder("scene = \"s.toml\"\nset = [\"width=16\", \"height=16\"]\nframes = 40\noutput = \"out/\"\n");
    let o = common::bumpmap_in(dir.path(), &["job", "job.toml"]);
    ok(&o);
    let lines: Vec<String> = text(&o.stderr).lines().map(str::to_owned).collect();
    let counts: Vec<u64> = lines
        .iter()
        .map(|l| {
            let rest = l.strip_prefix("frame ").unwrap_or_else(|| panic!("not a progress line: {l}"));
            let (count, rest) = rest.split_once("/40, ").unwrap();
            let (rate, eta) = rest.split_once(" frames/s, eta ").unwrap();
            assert!(rate.parse::<f64>().unwrap() > 0.0, "{l}");
            assert!(eta.ends_with(" s") && eta.trim_end_matches(" s").parse::<f64>().is_ok(), "{l}");
            count.parse().unwrap()
        })
        .collect();
    assert_eq!(counts, [4, 8, 12, 16, 20, 24, 28, 32, 36]);
    let last = text(&o.stdout);
    let (frames, rest) = last.trim_end().split_once(" frames in ").unwrap();
    let (seconds, rate) = rest.split_once(" s, ").unwrap();
    assert_eq!(frames, "40");
    assert!(seconds.parse::<f64>().unwrap() > 0.0, "{last}");
    // The rate is the progress lines' (frames since the device was ready), the setup
    // before it said apart: `40 frames in 0.52 s, 295 frames/s after 0.39 s of setup`.
    let (rate, setup) = rate.trim_end_matches(" s of setup").split_once(" frames/s after ").unwrap();
    assert!(rate.parse::<f64>().unwrap() > 0.0 && setup.parse::<f64>().unwrap() >= 0.0, "{last}");
    let last_line_rate: f64 =
        lines.last().unwrap().split(", ").nth(1).unwrap().trim_end_matches(" frames/s").parse().unwrap();
    assert!(rate.parse::<f64>().unwrap() > last_line_rate * 0.6, "{last} vs {:?}", lines.last());

    let o = common::bumpmap_in(dir.path(), &["job", "job.toml", "-o", "again/", "--quiet"]);
    ok(&o);
    assert_eq!((text(&o.stdout), text(&o.stderr)), (String::new(), String::new()));
    assert_eq!(pngs(&dir.path().join("again")).len(), 40);
}

#[test]
fn render_frames_is_a_job_too_and_an_animated_png_holds_the_sequence() {
    let dir = tempfile::tempdir().unwrap();
    let args = [
        "render",
        "--frames",
        "6",
        "--start",
        "10",
        "--fps",
        "12",
        "--set",
        "width=20",
        "--set",
        "height=12",
        "-o",
        "seq/f-{frame:03}.png",
        "--apng",
        "seq.png",
        "--png-level",
        "6",
    ];
    let o = common::bumpmap_in(dir.path(), &args);
    ok(&o);
    let names = pngs(&dir.path().join("seq"));
    assert_eq!(names, (10..16).map(|n| format!("f-{n:03}.png")).collect::<Vec<_>>());
    let decoder = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(dir.path().join("seq.png")).unwrap()));
    let mut reader = decoder.read_info().unwrap();
    let control = reader.info().animation_control.expect("an animated PNG");
    assert_eq!((control.num_frames, control.num_plays), (6, 0));
    let mut buffer = vec![0; reader.output_buffer_size().unwrap()];
    for name in &names {
        let info = reader.next_frame(&mut buffer).unwrap();
        let fc = reader.info().frame_control.unwrap();
        assert_eq!((fc.delay_num, fc.delay_den), (1, 12));
        let frame = image::open(dir.path().join("seq").join(name)).unwrap().to_rgb8();
        assert_eq!(&buffer[..info.buffer_size()], frame.as_raw().as_slice(), "{name}");
    }
    // Rerun: everything done; the animated PNG is written again from the frames.
    let o = common::bumpmap_in(dir.path(), &args);
    ok(&o);
    assert!(text(&o.stdout).contains("(6 already done)"), "{}", text(&o.stdout));
    let o = common::bumpmap_in(
        dir.path(),
        &["render", "--frames", "2", "--convention", "both", "-o", "two/", "--apng", "x.png"],
    );
    assert_eq!(o.status.code(), Some(2));
    assert!(text(&o.stderr).contains("--apng x.png: an animated PNG holds one sequence"), "{}", text(&o.stderr));
}

#[test]
fn a_one_off_render_writes_over_its_file_and_takes_no_job_flags() {
    let dir = tempfile::tempdir().unwrap();
    for _ in 0..2 {
        let o = common::bumpmap_in(dir.path(), &["render", "--set", "width=8", "--set", "height=8", "-o", "out/"]);
        ok(&o);
        assert_eq!(text(&o.stdout), "out/default-surface-local.png\n");
    }
    assert_eq!(tree(&dir.path().join("out")).len(), 1, "no manifest for a one-off render");
    let o = common::bumpmap_in(dir.path(), &["render", "--shard", "0/2", "-o", "out/"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(text(&o.stderr).contains("--shard applies to a render job"), "{}", text(&o.stderr));
}
