//! `cargo bench --bench diff`: the time of [`bumpmap::diff::diff`] alone (no PNG
//! decoding) on 1024×1024 pairs:
//! - `render`: the default scene rendered twice on lavapipe, bump amplitude 0.012 vs
//!   0.013 (43% of the pixels differ, by at most 19 levels; none beyond 0.1), and
//!   `render-image`, the same making the diff image;
//! - `noise`: two independent opaque noise images (every pixel mismatched, so the
//!   anti-aliasing test runs everywhere); `identical`: one of them twice;
//! - `files`, with `BUMPMAP_DIFF_BENCH_A` and `BUMPMAP_DIFF_BENCH_B` set: those two
//!   PNGs, e.g. to time pixelmatch on the very same files.
//!
//! `cargo bench --bench diff -- noise files` times only the pairs of those labels.
//! `BUMPMAP_BENCH_SIZE` changes the size and `BUMPMAP_BENCH_FRAMES` the number of
//! timed runs; `RAYON_NUM_THREADS=1` times one thread. Without `--bench` (as
//! `cargo test --benches` runs it) it is a quick 64×64 smoke run.

use bumpmap::diff::{diff, DiffOptions};
use bumpmap::gpu::Validation;
use bumpmap::render::{Renderer, RendererOptions};
use bumpmap::scene::Scene;
use image::RgbaImage;
use std::time::{Duration, Instant};

fn env_or(name: &str, default: usize) -> usize {
    std::env::var(name).ok().and_then(|v| v.parse().ok()).unwrap_or(default)
}

fn ms(d: Duration) -> f64 {
    d.as_secs_f64() * 1e3
}

fn time(label: &str, a: &RgbaImage, b: &RgbaImage, opts: &DiffOptions, runs: usize) {
    // `cargo bench --bench diff -- noise render` times only those two.
    let filters: Vec<String> = std::env::args().skip(1).filter(|a| !a.starts_with("--")).collect();
    if !filters.is_empty() && !filters.iter().any(|f| f == label) {
        return;
    }
    let mut times = Vec::with_capacity(runs);
    let mut result = None;
    for _ in 0..runs.max(1) {
        let start = Instant::now();
        let r = diff(a, b, opts, None).unwrap_or_else(|e| panic!("{e}"));
        times.push(start.elapsed());
        result = Some(r);
    }
    times.sort();
    let r = result.expect("at least one run");
    println!(
        "{label:<28} {}x{}  {:>8} mismatched  min {:>7.2} ms  median {:>7.2} ms  ({} runs, {} threads)",
        a.width(),
        a.height(),
        r.mismatched,
        ms(times[0]),
        ms(times[times.len() / 2]),
        times.len(),
        rayon::current_num_threads()
    );
}

fn main() {
    let quick = !std::env::args().any(|a| a == "--bench");
    let size = if quick { 64 } else { env_or("BUMPMAP_BENCH_SIZE", 1024) } as u32;
    let runs = if quick { 1 } else { env_or("BUMPMAP_BENCH_FRAMES", 30) };
    let opts = DiffOptions::default();
    let with_image = DiffOptions { diff_image: true, ..DiffOptions::default() };

    let mut renderer = Renderer::new(&RendererOptions { validation: Validation::Off, ..Default::default() })
        .unwrap_or_else(|e| panic!("{e}"));
    let render = |renderer: &mut Renderer, extra: &[&str]| {
        let mut overrides = vec![format!("width={size}"), format!("height={size}")];
        overrides.extend(extra.iter().map(|s| s.to_string()));
        let scene =
            Scene::parse(bumpmap::scene::DEFAULT_SCENE_TOML, "default", &overrides).unwrap_or_else(|e| panic!("{e}"));
        renderer.render(&scene).unwrap_or_else(|e| panic!("{e}"))
    };
    let a = render(&mut renderer, &[]);
    let b = render(&mut renderer, &["bump.amplitude=0.013"]);
    time("render", &a, &b, &opts, runs);
    time("render-image", &a, &b, &with_image, runs);

    let mut rng = fastrand::Rng::with_seed(1);
    let mut noise = || RgbaImage::from_fn(size, size, |_, _| image::Rgba([rng.u8(..), rng.u8(..), rng.u8(..), 255]));
    let (na, nb) = (noise(), noise());
    time("noise", &na, &nb, &opts, runs);
    time("identical", &na, &na.clone(), &opts, runs);

    if let (Ok(pa), Ok(pb)) = (std::env::var("BUMPMAP_DIFF_BENCH_A"), std::env::var("BUMPMAP_DIFF_BENCH_B")) {
        let read = |p: &str| bumpmap::png_io::read_rgba(p.as_ref()).unwrap_or_else(|e| panic!("{e}"));
        let (fa, fb) = (read(&pa), read(&pb));
        time("files", &fa, &fb, &opts, runs);
    }
}
