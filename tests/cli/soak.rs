//! Long runs and parallel runs, as a render server has them: a job of many
//! frames in one process with its memory sampled (flat after warm-up, nothing
//! leaked at teardown, by the allocator's report or the validation layer's object
//! tracker), and jobs, regress runs and compares at once on one output tree
//! (every output correct, none torn, no golden touched by a run not asked to
//! update, one complete result from two compares into one folder).
//!
//! The full soak (20,000 frames) is `#[ignore]`d: `scripts/soak` runs it. The
//! 2,000-frame version runs with the suite.

use crate::common::{self, stderr, stdout, whole_pngs};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Child, Output, Stdio};
use std::time::{Duration, Instant};

fn text(o: &Output) -> String {
    format!("stdout:\n{}\nstderr:\n{}", stdout(o), stderr(o))
}

/// The resident set of process `pid` in KiB, from /proc (None once it is gone).
fn rss_kib(pid: u32) -> Option<u64> {
    let status = std::fs::read_to_string(format!("/proc/{pid}/status")).ok()?;
    let line = status.lines().find(|l| l.starts_with("VmRSS:"))?;
    line.split_whitespace().nth(1)?.parse().ok()
}

/// Waits for `child`, sampling its RSS every 20 ms: (seconds since start, frames
/// done by its last progress line, KiB).
fn sample_until_exit(mut child: Child) -> (Vec<(f64, u64, u64)>, Output) {
    let pid = child.id();
    let start = Instant::now();
    let mut samples = Vec::new();
    let err = child.stderr.take().unwrap();
    let done = std::sync::Arc::new(std::sync::atomic::AtomicU64::new(0));
    let reader = {
        let done = done.clone();
        std::thread::spawn(move || {
            let mut all = String::new();
            for line in std::io::BufRead::lines(std::io::BufReader::new(err)) {
                let line = line.unwrap();
                // "frame 300/3000, 895 frames/s, eta 3.0 s"
                if let Some(n) = line.strip_prefix("frame ").and_then(|l| l.split('/').next()?.parse().ok()) {
                    done.store(n, std::sync::atomic::Ordering::SeqCst);
                }
                all += &line;
                all.push('\n');
            }
            all
        })
    };
    let status = loop {
        if let Some(status) = child.try_wait().unwrap() {
            break status;
        }
        if let Some(kib) = rss_kib(pid) {
            samples.push((start.elapsed().as_secs_f64(), done.load(std::sync::atomic::Ordering::SeqCst), kib));
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    let stderr = reader.join().unwrap().into_bytes();
    (samples, Output { status, stdout: Vec::new(), stderr })
}

/// A job of `frames` 64² frames in one process with validation required; asserts
/// that it ends cleanly, reports nothing at teardown, and that its RSS after
/// warm-up (from its first progress line, a tenth of the frames done, to its
/// last, nine tenths) stays within 5% of its smallest value there.
fn soak(frames: u32) {
    let dir = tempfile::tempdir().unwrap();
    let out = format!("{}/", dir.path().join("out").display());
    let n = frames.to_string();
    let child = common::command(&["render", "--frames", &n, "--set", "width=64", "--set", "height=64", "-o", &out])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let (samples, o) = sample_until_exit(child);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(0), "{err}");
    // The layer's object tracker reports objects left at vkDestroyDevice, and the
    // allocator's report memory left, as errors in the log; there are none.
    let reports: Vec<&str> = err.lines().filter(|l| l.contains(" ERROR ") || l.contains(" WARN ")).collect();
    assert!(reports.is_empty(), "messages at run or teardown: {reports:#?}");
    let total = samples.last().expect("sampled").0;
    // From the first progress line (a tenth of the frames) to the last (nine
    // tenths): past the start, before the teardown frees everything.
    let warm = samples.iter().find(|s| s.1 > 0).map_or(total, |s| s.0);
    let last = samples.iter().map(|s| s.1).max().unwrap_or(0);
    let end = samples.iter().find(|s| s.1 == last).map_or(total, |s| s.0);
    let after: Vec<u64> = samples.iter().filter(|s| s.1 > 0 && s.0 <= end).map(|s| s.2).collect();
    assert!(after.len() >= 20, "{} samples after warm-up in {total:.1} s", after.len());
    let (min, max) = (*after.iter().min().unwrap(), *after.iter().max().unwrap());
    let mut sorted = after.clone();
    sorted.sort_unstable();
    let spread = (max - min) as f64 / min as f64;
    let profile: Vec<String> = (0..10).map(|i| format!("{}", after[i * (after.len() - 1) / 9] / 1024)).collect();
    println!(
        "soak: {frames} frames in {total:.1} s, sampled from {warm:.1} s to {end:.1} s; RSS after warm-up ({} samples): min {min} KiB, \
         median {} KiB, max {max} KiB, spread {:.2}%; MiB at tenths of the run: {}",
        after.len(),
        sorted[sorted.len() / 2],
        100.0 * spread,
        profile.join(" ")
    );
    assert!(spread <= 0.05, "RSS not flat after warm-up: {min}..{max} KiB ({:.2}%)", 100.0 * spread);
    assert_eq!(whole_pngs(&dir.path().join("out")).len(), frames as usize);
}

#[test]
fn a_2000_frame_job_keeps_its_memory_flat_and_tears_down_clean() {
    soak(2_000);
}

#[test]
#[ignore = "the 20,000-frame soak: run by scripts/soak"]
fn a_20000_frame_job_keeps_its_memory_flat_and_tears_down_clean() {
    soak(20_000);
}

/// A small scene with a radial ripple of `amplitude`.
fn scene(amplitude: f64) -> String {
    format!(
        "width = 64\nheight = 48\n[mesh]\nshape = \"plane\"\n[bump]\npattern = \"ripple-radial\"\n\
         amplitude = {amplitude:?}\n[shading]\nmodel = \"ads\"\n"
    )
}

fn files(dir: &Path) -> BTreeMap<String, Vec<u8>> {
    let mut out = BTreeMap::new();
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.is_file() {
            out.insert(path.file_name().unwrap().to_string_lossy().into_owned(), std::fs::read(&path).unwrap());
        }
    }
    out
}

fn spawn(args: &[String]) -> Child {
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    common::command(&args).stdout(Stdio::piped()).stderr(Stdio::piped()).spawn().unwrap()
}

fn strings(args: &[&str]) -> Vec<String> {
    args.iter().map(|s| s.to_string()).collect()
}

#[test]
fn four_job_shards_and_two_regress_runs_at_once_on_one_tree_each_write_only_their_own_whole_outputs() {
    let dir = tempfile::tempdir().unwrap();
    let tree = dir.path().join("tree");
    // Suite a: every golden there, one made to fail; checked without --update.
    // Suite b: no goldens; --update missing writes them.
    let (a, b) = (tree.join("suite-a"), tree.join("suite-b"));
    for (suite, base) in [(&a, 0.01), (&b, 0.02)] {
        std::fs::create_dir_all(suite).unwrap();
        for i in 0..6 {
            std::fs::write(suite.join(format!("s{i}.toml")), scene(base + 0.001 * i as f64)).unwrap();
        }
    }
    let (sa, sb) = (a.display().to_string(), b.display().to_string());
    let o =
        common::bumpmap(&["regress", &sa, "--out", dir.path().join("made").to_str().unwrap(), "--update", "missing"]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    let golden = bumpmap::regress::golden::read_golden(&a.join("s3.png")).unwrap().unwrap();
    let mut changed = golden.image.clone();
    changed.pixels_mut().take(64 * 8).for_each(|p| p.0 = [255, 255, 255, 255]);
    bumpmap::regress::golden::write_golden(&a.join("s3.png"), &changed, &golden.meta).unwrap();
    let suite_a = files(&a);

    // What each run writes when it runs alone.
    let frames = tree.join("frames");
    let job = |out: &Path, shard: Option<usize>| {
        let mut args = strings(&["render", "--frames", "200", "--set", "width=48", "--set", "height=48"]);
        args.extend(["-o".into(), format!("{}/", out.display())]);
        if let Some(i) = shard {
            args.extend(["--shard".into(), format!("{i}/4")]);
        }
        args
    };
    let alone = dir.path().join("alone");
    let o = common::command(&job(&alone, None).iter().map(String::as_str).collect::<Vec<_>>()).output().unwrap();
    assert!(o.status.success(), "{}", text(&o));
    let b_alone = dir.path().join("b-alone");
    copy_dir(&b, &b_alone);
    let o = common::bumpmap(&[
        "regress",
        b_alone.to_str().unwrap(),
        "--out",
        dir.path().join("rb-alone").to_str().unwrap(),
        "--update",
        "missing",
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));

    // Everything at once.
    let mut children: Vec<(String, Child)> =
        (0..4).map(|i| (format!("shard {i}/4"), spawn(&job(&frames, Some(i))))).collect();
    let (ra, rb) = (tree.join("ra").display().to_string(), tree.join("rb").display().to_string());
    children.push(("regress a".into(), spawn(&strings(&["regress", &sa, "--out", &ra]))));
    children.push(("regress b".into(), spawn(&strings(&["regress", &sb, "--out", &rb, "--update", "missing"]))));
    let outputs: BTreeMap<String, Output> =
        children.into_iter().map(|(name, child)| (name, child.wait_with_output().unwrap())).collect();
    for (name, o) in &outputs {
        let want = if name == "regress a" { 1 } else { 0 };
        assert_eq!(o.status.code(), Some(want), "{name}\n{}", text(o));
    }
    assert!(stdout(&outputs["regress a"]).contains("6 scenes: 5 passed, 1 failed, 0 missing golden"));

    // The shards together wrote the job as one process writes it, byte for byte.
    let (together, single) = (files(&frames), files(&alone));
    let pngs = |m: &BTreeMap<String, Vec<u8>>| {
        m.iter().filter(|(n, _)| n.ends_with(".png")).map(|(n, b)| (n.clone(), b.clone())).collect::<BTreeMap<_, _>>()
    };
    assert_eq!(pngs(&together).len(), 200);
    assert!(pngs(&together) == pngs(&single), "every frame as a single run writes it");
    whole_pngs(&frames);
    // Suite a, checked without --update, is untouched; b got exactly its goldens.
    assert!(files(&a) == suite_a, "a run without --update wrote into its suite");
    assert!(files(&b) == files(&b_alone), "suite b's goldens are those --update missing writes alone");
    assert_eq!(common::files_in(&tree.join("ra")), ["s3-actual.png", "s3-diff.png", "s3-expected.png", "summary.txt"]);
    whole_pngs(&tree);
}

fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for (name, bytes) in files(from) {
        std::fs::write(to.join(name), bytes).unwrap();
    }
}

#[test]
fn two_compares_into_one_folder_at_once_leave_one_complete_result() {
    let dir = tempfile::tempdir().unwrap();
    let variant = |amplitude: &str, out: &PathBuf| {
        let o = format!("{}/", out.display());
        strings(&[
            "compare",
            "--set",
            "width=64",
            "--set",
            "height=64",
            "--set",
            &format!("bump.amplitude={amplitude}"),
            "-o",
            &o,
        ])
    };
    // Each alone, for its files.
    let (one, two) = (dir.path().join("one"), dir.path().join("two"));
    for (amplitude, out) in [("0.01", &one), ("0.03", &two)] {
        let o =
            common::command(&variant(amplitude, out).iter().map(String::as_str).collect::<Vec<_>>()).output().unwrap();
        assert!(o.status.success(), "{}", text(&o));
    }
    let pngs = |dir: &Path| files(dir).into_iter().filter(|(n, _)| n.ends_with(".png")).collect::<BTreeMap<_, _>>();
    let (one, two) = (pngs(&one), pngs(&two));
    assert!(one != two);

    let same = dir.path().join("same");
    for round in 0..3 {
        let _ = std::fs::remove_dir_all(&same);
        let children = [spawn(&variant("0.01", &same)), spawn(&variant("0.03", &same))];
        let outputs: Vec<Output> = children.into_iter().map(|c| c.wait_with_output().unwrap()).collect();
        for o in &outputs {
            assert_eq!(o.status.code(), Some(0), "round {round}\n{}", text(o));
        }
        // One of the two whole, not a mix, and no staging folder left.
        let got = pngs(&same);
        assert!(got == one || got == two, "round {round}: a mix of the two compares: {:?}", got.keys());
        let metrics = std::fs::read_to_string(same.join("metrics.json")).unwrap();
        let amplitude = if got == one { "amplitude = 0.01\\n" } else { "amplitude = 0.03\\n" };
        assert!(metrics.contains(amplitude), "round {round}: metrics.json of the other compare");
        assert!(same.join("index.html").is_file());
        let staging: Vec<String> = common::files_in(dir.path()).into_iter().filter(|n| n.ends_with(".tmp")).collect();
        assert!(staging.is_empty(), "{staging:?}");
    }
}
