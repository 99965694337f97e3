//! Faults as a render server meets them: a full disk (during a job, `regress
//! --update` and `compare`), the output folder removed or made read-only while a
//! job runs, a read-only output from the start, and a failed GPU allocation
//! (injected, `BUMPMAP_INJECT_ALLOCATION_FAILURE`). Each must end with a message
//! naming the file, a nonzero exit and nothing half-written, and the rerun must
//! complete. Full and read-only file systems are small tmpfs mounts made here
//! (the tests run as root, as the quick start does).

use crate::common::{self, files_in, stderr, stdout, whole_pngs, Tmpfs};
use std::path::Path;
use std::process::{Command, Output, Stdio};

fn text(o: &Output) -> String {
    format!("stdout:\n{}\nstderr:\n{}", stdout(o), stderr(o))
}

/// `render` of the default scene, `frames` frames of `size`², at PNG level 0 (so
/// each frame takes about 3·size² bytes), into `out`.
fn job_args(frames: u32, size: u32, out: &Path) -> Vec<String> {
    let mut args: Vec<String> =
        ["render", "--frames", &frames.to_string(), "--png-level", "0"].map(String::from).into();
    for key in ["width", "height"] {
        args.extend(["--set".into(), format!("{key}={size}")]);
    }
    args.extend(["-o".into(), format!("{}/", out.display())]);
    args
}

fn run(args: &[String]) -> Output {
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    common::bumpmap(&args)
}

fn frames_in(dir: &Path) -> usize {
    whole_pngs(dir).len()
}

#[test]
fn a_full_disk_ends_a_job_naming_the_file_and_the_rerun_completes() {
    let dir = tempfile::tempdir().unwrap();
    // 40 frames of 128² at level 0 are ~49 KiB each: 256 KiB holds about 5.
    let fs = Tmpfs::new(&dir.path().join("fs"), "size=256k");
    let out = fs.path.join("out");
    let args = job_args(40, 128, &out);
    let o = run(&args);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    let e = stderr(&o);
    assert!(e.contains(&format!("cannot write {}/default-", out.display())), "names the frame: {e}");
    assert!(e.contains("No space left on device"), "{e}");
    let kept = frames_in(&out);
    assert!((1..40).contains(&kept), "{kept} whole frames kept, none torn\n{e}");

    fs.remount("size=8m");
    let o = run(&args);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    assert!(stdout(&o).contains(&format!("({kept} already done)")), "the rerun resumes\n{}", text(&o));
    assert_eq!(frames_in(&out), 40);
}

/// `n` small scenes (96², a radial ripple each of its own amplitude) in `suite`.
fn write_suite(suite: &Path, n: usize) {
    std::fs::create_dir_all(suite).unwrap();
    for i in 0..n {
        let scene = format!(
            "width = 96\nheight = 96\n[mesh]\nshape = \"plane\"\n[bump]\npattern = \"ripple-radial\"\namplitude = {:?}\n\
             [shading]\nmodel = \"ads\"\n",
            0.01 + 0.002 * i as f64
        );
        std::fs::write(suite.join(format!("s{i}.toml")), scene).unwrap();
    }
}

#[test]
fn a_full_disk_during_regress_update_is_an_error_of_each_golden_not_written_and_the_rerun_completes() {
    let dir = tempfile::tempdir().unwrap();
    // Six scene files take a page each; 40 KiB leaves room for a golden or two
    // (~7 KiB each at zlib's best) and not six.
    let fs = Tmpfs::new(&dir.path().join("fs"), "size=40k");
    let suite = fs.path.join("suite");
    write_suite(&suite, 6);
    let (s, out) = (suite.display().to_string(), dir.path().join("out").display().to_string());
    let update = ["regress", s.as_str(), "--out", out.as_str(), "--update", "missing"];
    let o = common::bumpmap(&update);
    assert_eq!(o.status.code(), Some(1), "scenes whose golden cannot be written are errors\n{}", text(&o));
    let said = stdout(&o);
    let errors: Vec<&str> = said.lines().filter(|l| l.starts_with("ERROR ")).collect();
    assert!(!errors.is_empty() && errors.len() < 6, "{said}");
    for line in &errors {
        assert!(
            line.contains(&format!("cannot write {}/s", suite.display()))
                && line.contains("No space left on device")
                && line.ends_with("(the golden is unchanged)"),
            "{line}"
        );
    }
    // Every golden there is whole; the summary (on another disk) names them all.
    let goldens = whole_pngs(&suite);
    assert_eq!(goldens.len() + errors.len(), 6, "{goldens:?}\n{said}");
    let summary = std::fs::read_to_string(Path::new(&out).join("summary.txt")).unwrap();
    assert_eq!(summary.matches("No space left on device").count(), errors.len(), "{summary}");

    fs.remount("size=4m");
    let o = common::bumpmap(&update);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    assert!(stdout(&o).contains(&format!("{} written", errors.len())), "{}", text(&o));
    assert_eq!(whole_pngs(&suite).len(), 6);
    let o = common::bumpmap(&update[..4]);
    assert_eq!(o.status.code(), Some(0), "and the suite passes: {}", text(&o));
}

#[test]
fn a_full_disk_during_compare_leaves_no_folder_and_no_staging_and_the_rerun_completes() {
    let dir = tempfile::tempdir().unwrap();
    let fs = Tmpfs::new(&dir.path().join("fs"), "size=64k");
    let out = fs.path.join("cmp");
    let o_arg = format!("{}/", out.display());
    let args = ["compare", "--set", "width=128", "--set", "height=128", "-o", o_arg.as_str()];
    let o = common::bumpmap(&args);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    let e = stderr(&o);
    assert!(e.contains(&format!("cannot write {}", fs.path.display())), "names the file: {e}");
    assert!(e.contains("No space left on device"), "{e}");
    assert!(files_in(&fs.path).is_empty(), "no result and no staging folder: {:?}", files_in(&fs.path));

    fs.remount("size=16m");
    let o = common::bumpmap(&args);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    assert!(out.join("index.html").is_file() && out.join("metrics.json").is_file());
    whole_pngs(&out);
}

/// Starts a long job into `out` and waits until it has written `frames` frames.
fn start_long_job(out: &Path, frames: usize) -> std::process::Child {
    let args = job_args(3000, 32, out);
    let child = common::command(&args.iter().map(String::as_str).collect::<Vec<_>>())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let start = std::time::Instant::now();
    let count = |out: &Path| {
        std::fs::read_dir(out)
            .map_or(0, |d| d.filter(|e| e.as_ref().unwrap().path().extension() == Some("png".as_ref())).count())
    };
    while count(out) < frames {
        assert!(start.elapsed().as_secs() < 60, "no frames written");
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
    child
}

#[test]
fn the_output_folder_removed_mid_job_stops_it_naming_the_folder_and_the_rerun_completes() {
    // Before, the job recreated the folder and ended with exit 0, the frames before
    // the removal and its manifest gone.
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let child = start_long_job(&out, 3);
    // Gone from its path at once (`rm -rf` races with the frames being written,
    // ~1300 a second here), then removed.
    std::fs::rename(&out, dir.path().join("gone")).unwrap();
    let o = child.wait_with_output().unwrap();
    std::fs::remove_dir_all(dir.path().join("gone")).unwrap();
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let e = stderr(&o);
    assert!(e.contains(&format!("the output folder {}/ was removed while the job ran", out.display())), "{e}");
    assert!(!out.exists() || whole_pngs(&out).len() <= 2, "nothing comes back");

    let o = run(&job_args(3000, 32, &out));
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    assert_eq!(frames_in(&out), 3000);
}

#[test]
fn a_read_only_output_is_an_error_naming_it_from_the_start_or_mid_job_and_the_rerun_completes() {
    let dir = tempfile::tempdir().unwrap();
    // Read-only from the start: a read-only mount, since root ignores permissions.
    let fs = Tmpfs::new(&dir.path().join("fs"), "size=16m,ro");
    let out = fs.path.join("out");
    let args = job_args(300, 32, &out);
    let o = run(&args);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    let e = stderr(&o);
    assert!(e.contains(&out.display().to_string()) && e.contains("Read-only file system"), "{e}");
    fs.remount("rw");
    assert_eq!(run(&args).status.code(), Some(0));
    assert_eq!(frames_in(&out), 300);

    // Turned read-only while a job writes into it.
    let out = fs.path.join("mid");
    let child = start_long_job(&out, 3);
    fs.remount("ro");
    let o = child.wait_with_output().unwrap();
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let e = stderr(&o);
    assert!(e.contains(&format!("cannot write {}/", out.display())) && e.contains("Read-only file system"), "{e}");
    fs.remount("rw");
    let o = run(&job_args(3000, 32, &out));
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    assert_eq!(frames_in(&out), 3000, "whole frames, no temporary left");

    // Permissions, for a user they apply to (nobody): a folder it may not write.
    let locked = dir.path().join("locked");
    std::fs::create_dir(&locked).unwrap();
    let mode = |mode| <std::fs::Permissions as std::os::unix::fs::PermissionsExt>::from_mode(mode);
    std::fs::set_permissions(dir.path(), mode(0o755)).unwrap();
    std::fs::set_permissions(&locked, mode(0o555)).unwrap();
    let png = locked.join("x.png");
    let o = Command::new("setpriv")
        .args(["--reuid=65534", "--regid=65534", "--clear-groups", env!("CARGO_BIN_EXE_bumpmap"), "render"])
        .args(["--set", "width=16", "--set", "height=16", "-o"])
        .arg(&png)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(
        stderr(&o).contains(&format!("cannot write {}", png.display())) && stderr(&o).contains("Permission denied"),
        "{}",
        text(&o)
    );
    assert!(files_in(&locked).is_empty());
}

/// The allocations a command makes, as its debug log numbers them.
fn allocations(args: &[&str], dir: &Path) -> Vec<String> {
    let o = common::command(args).current_dir(dir).env("RUST_LOG", "bumpmap::gpu::context=debug").output().unwrap();
    assert!(o.status.success(), "{}", text(&o));
    stderr(&o).lines().filter_map(|l| l.split_once("gpu::context: allocation ").map(|(_, a)| a.to_owned())).collect()
}

fn with_failed_allocation(args: &[&str], dir: &Path, n: usize) -> Output {
    common::command(args).current_dir(dir).env("BUMPMAP_INJECT_ALLOCATION_FAILURE", n.to_string()).output().unwrap()
}

#[test]
fn a_failed_gpu_allocation_ends_render_job_and_compare_naming_it_with_nothing_half_written() {
    let dir = tempfile::tempdir().unwrap();
    let small = ["--set", "width=32", "--set", "height=32"];

    // A one-off render, failing at the first allocation.
    let args = [&["render"][..], &small, &["-o", "x.png"]].concat();
    let o = with_failed_allocation(&args, dir.path(), 0);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(
        stderr(&o).contains("bumpmap: error: out of device memory in gpu-allocator allocate (uniforms (slot 0))"),
        "{}",
        text(&o)
    );
    assert!(files_in(dir.path()).is_empty());

    // A job, failing mid-way: the second mesh's vertex buffer, allocated when the
    // grid's second value first draws (after its first value's frames).
    let args = [&["render", "--frames", "3", "--vary", "mesh.subdivisions=2,4"][..], &small, &["-o", "job/"]].concat();
    let log = allocations(&args, dir.path());
    let n = log.iter().rposition(|a| a.contains(": mesh vertices")).expect("a mesh buffer");
    assert!(log[..n].iter().any(|a| a.contains("colour target")), "mid-job: after frames were drawn\n{log:#?}");
    std::fs::remove_dir_all(dir.path().join("job")).unwrap();
    let o = with_failed_allocation(&args, dir.path(), n);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(stderr(&o).contains("out of device memory in gpu-allocator allocate (mesh vertices)"), "{}", text(&o));
    // The first value's frames written before the failure (the one in flight with
    // it is dropped: 2 of its 3 on lavapipe), whole.
    let kept = whole_pngs(&dir.path().join("job"));
    assert!((1..=3).contains(&kept.len()) && kept.iter().all(|n| n.starts_with("default-2-")), "{kept:?}");
    let o = common::command(&args).current_dir(dir.path()).output().unwrap();
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    assert!(stdout(&o).contains(&format!("({} already done)", kept.len())), "the rerun resumes\n{}", text(&o));
    assert_eq!(whole_pngs(&dir.path().join("job")).len(), 6);

    // compare, failing at its last allocation.
    let args = [&["compare"][..], &small, &["-o", "cmp/"]].concat();
    let log = allocations(&args, dir.path());
    std::fs::remove_dir_all(dir.path().join("cmp")).unwrap();
    let o = with_failed_allocation(&args, dir.path(), log.len() - 1);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(stderr(&o).contains("out of device memory in gpu-allocator allocate ("), "{}", text(&o));
    let left: Vec<String> = files_in(dir.path()).into_iter().filter(|n| n.contains("cmp")).collect();
    assert!(left.is_empty(), "no result and no staging folder: {left:?}");
    let o = common::command(&args).current_dir(dir.path()).output().unwrap();
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    whole_pngs(&dir.path().join("cmp"));
}
