//! `cargo bench --bench scaling`: how the cost of each command grows with its work.
//! Writes `target/scaling.csv` (`series,work,seconds`: the median of the runs of
//! each point), which `cargo run --release --example scaling_plot` fits and draws
//! into `docs/scaling.png`. Series:
//! - `render-pixels`: one frame of the default scene (eye), 256² to 4096² pixels;
//! - `render-triangles`: one 512² frame of a plane of 2 to 8M triangles
//!   (`mesh.subdivisions` 1 to 2048), the mesh already on the device;
//! - `reference-pixels`: the exact reference, 64² to 1024² pixels, one sample;
//! - `reference-samples`: the same at 256², 1² to 16² samples per pixel (the work
//!   is the samples per pixel, N²);
//! - `diff-pixels`: `diff` of two renders (bump amplitude 0.012 vs 0.013), 256² to
//!   4096² pixels, PNG decoding not included;
//! - `job-frames`: a whole `bumpmap render --frames N` process of 64² frames into
//!   a temporary folder, 10 to `BUMPMAP_SCALING_MAX_FRAMES` (default 10⁴: 10⁵
//!   frames of PNGs take minutes on the 2-core development machine);
//! - `sweep-points`: a whole `bumpmap sweep` process of 64² points, 1 to 256.
//!
//! The whole-process series include the start-up (about 50 ms); the plot script
//! fits `t = a + b·n^p` so that it does not bend the exponent. Without `--bench`
//! (as `cargo test --benches` runs it) it is a quick smoke run of the small points.

use bumpmap::diff::{diff, DiffOptions};
use bumpmap::reference::{self, ReferenceOptions};
use bumpmap::render::{Renderer, RendererOptions, Variant};
use bumpmap::scene::{MeshSpec, Scene};
use image::RgbaImage;
use std::io::Write as _;
use std::process::Command;
use std::time::Instant;

/// Median seconds of `runs` calls of `f`.
fn median_seconds(runs: usize, mut f: impl FnMut()) -> f64 {
    let mut t: Vec<f64> = (0..runs.max(1))
        .map(|_| {
            let start = Instant::now();
            f();
            start.elapsed().as_secs_f64()
        })
        .collect();
    t.sort_by(f64::total_cmp);
    t[t.len() / 2]
}

fn sized(size: u32) -> Scene {
    let mut scene = Scene::default_scene();
    (scene.width, scene.height) = (size, size);
    scene
}

fn frame(renderer: &mut Renderer, scene: &Scene) -> RgbaImage {
    let ticket = renderer.submit(scene, Variant::EYE).unwrap_or_else(|e| panic!("{e}"));
    let pixels = renderer.wait(ticket).unwrap_or_else(|e| panic!("{e}"));
    let mut bytes = Vec::new();
    pixels.copy_into(&mut bytes);
    RgbaImage::from_raw(scene.width, scene.height, bytes).expect("a frame is width × height RGBA")
}

/// The scene with its ripple's amplitude set (the default scene has a ripple).
fn with_amplitude(mut scene: Scene, value: f64) -> Scene {
    use bumpmap::scene::BumpPattern;
    match &mut scene.bump {
        BumpPattern::RipplePlanar { amplitude, .. } | BumpPattern::RippleRadial { amplitude, .. } => *amplitude = value,
        other => panic!("the default scene has a ripple, not {}", other.name()),
    }
    scene
}

/// Seconds of a whole `bumpmap` process with these arguments (it must succeed).
fn process(args: &[String]) -> f64 {
    let start = Instant::now();
    let out = Command::new(env!("CARGO_BIN_EXE_bumpmap")).args(args).output().expect("bumpmap runs");
    let seconds = start.elapsed().as_secs_f64();
    assert!(out.status.success(), "bumpmap {args:?}: {}", String::from_utf8_lossy(&out.stderr));
    seconds
}

fn main() {
    let full = std::env::args().any(|a| a == "--bench");
    let cut = |points: Vec<u64>| if full { points } else { points.into_iter().take(2).collect() };
    let max_frames: u64 = std::env::var("BUMPMAP_SCALING_MAX_FRAMES").ok().and_then(|v| v.parse().ok()).unwrap_or(10_000);
    let mut rows: Vec<(&str, u64, f64)> = Vec::new();
    let mut record = |series: &'static str, work: u64, seconds: f64| {
        println!("{series:18} {work:>10} {:>10.3} ms", seconds * 1e3);
        rows.push((series, work, seconds));
    };

    let mut renderer = Renderer::new(&RendererOptions::default()).unwrap_or_else(|e| panic!("{e}"));
    for size in cut(vec![256, 512, 1024, 2048, 4096]) {
        let scene = sized(size as u32);
        // The targets of this size (one per frame in flight), first touch of their memory.
        for _ in 0..renderer.frames_in_flight() {
            frame(&mut renderer, &scene);
        }
        record("render-pixels", size * size, median_seconds(5, || drop(frame(&mut renderer, &scene))));
    }
    for subdivisions in cut(vec![1, 8, 64, 256, 1024, 2048]) {
        let mut scene = sized(512);
        scene.mesh = MeshSpec::Plane { min: [-1.0, -1.0], max: [1.0, 1.0], subdivisions: subdivisions as u32 };
        frame(&mut renderer, &scene); // builds and uploads the mesh
        let triangles = 2 * subdivisions * subdivisions;
        record("render-triangles", triangles, median_seconds(3, || drop(frame(&mut renderer, &scene))));
    }
    for size in cut(vec![64, 128, 256, 512, 1024]) {
        let scene = sized(size as u32);
        let options = ReferenceOptions::default();
        let runs = if size >= 1024 { 1 } else { 3 };
        record("reference-pixels", size * size, median_seconds(runs, || drop(reference::render(&scene, &options))));
    }
    for samples in cut(vec![1, 2, 4, 8, 16]) {
        let scene = sized(256);
        let options = ReferenceOptions { samples: samples as u32 };
        let seconds = median_seconds(if samples >= 8 { 1 } else { 3 }, || drop(reference::render(&scene, &options)));
        record("reference-samples", samples * samples, seconds);
    }
    for size in cut(vec![256, 512, 1024, 2048, 4096]) {
        let (a, b) = (with_amplitude(sized(size as u32), 0.012), with_amplitude(sized(size as u32), 0.013));
        let (a, b) = (frame(&mut renderer, &a), frame(&mut renderer, &b));
        let options = DiffOptions::default();
        record("diff-pixels", size * size, median_seconds(3, || drop(diff(&a, &b, &options, None))));
    }
    drop(renderer);

    let scene = format!("{}/scenes/default.toml", env!("CARGO_MANIFEST_DIR"));
    let small = ["--set", "width=64", "--set", "height=64"].map(String::from);
    for frames in cut(vec![10, 100, 1_000, 10_000, 100_000]).into_iter().filter(|&f| f <= max_frames) {
        let seconds = median_seconds(if frames >= 1000 { 1 } else { 3 }, || {
            // A fresh folder each run: a job skips the frames a folder already has.
            let dir = tempfile::tempdir().expect("a temporary folder");
            let mut args = vec!["render".to_string(), scene.clone()];
            args.extend(small.iter().cloned());
            let out = format!("{}/{{frame:06}}.png", dir.path().display());
            args.extend(["--frames".into(), frames.to_string(), "-o".into(), out]);
            process(&args);
        });
        record("job-frames", frames, seconds);
    }
    for points in cut(vec![1, 4, 16, 64, 256]) {
        let values: Vec<String> = (0..points).map(|i| format!("{:.5}", 0.01 + 0.02 * i as f64 / points as f64)).collect();
        let seconds = median_seconds(if points >= 64 { 1 } else { 3 }, || {
            let dir = tempfile::tempdir().expect("a temporary folder");
            let mut args = vec!["sweep".to_string(), scene.clone()];
            args.extend(small.iter().cloned());
            let vary = format!("bump.amplitude={}", values.join(","));
            args.extend(["--vary".into(), vary, "-o".into(), dir.path().join("sweep").display().to_string()]);
            process(&args);
        });
        record("sweep-points", points, seconds);
    }

    if full {
        let path = format!("{}/target/scaling.csv", env!("CARGO_MANIFEST_DIR"));
        let mut file = std::fs::File::create(&path).expect("target/scaling.csv can be written");
        writeln!(file, "series,work,seconds").expect("write");
        for (series, work, seconds) in rows {
            writeln!(file, "{series},{work},{seconds:.6}").expect("write");
        }
        println!("wrote {path}");
    }
}
