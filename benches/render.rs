//! `cargo bench`: the same measurement as `bumpmap bench` (each convention against
//! the flat-colour floor, then the throughput with 1 and 2 frames in flight, in one
//! run), at 1024×1024 on the default scene. `BUMPMAP_BENCH_SIZE` and
//! `BUMPMAP_BENCH_FRAMES` change the per-frame size and frame count.

use bumpmap::render::RendererOptions;
use bumpmap::scene::Scene;

fn env_or(name: &str, default: usize) -> usize {
    std::env::var(name).ok().and_then(|v| v.parse().ok()).unwrap_or(default)
}

fn main() {
    // `cargo test --benches` runs this with no `--bench` flag: keep that quick.
    let quick = !std::env::args().any(|a| a == "--bench");
    let size = if quick { 64 } else { env_or("BUMPMAP_BENCH_SIZE", 1024) } as u32;
    let frames = if quick { 1 } else { env_or("BUMPMAP_BENCH_FRAMES", 30) };
    let mut scene = Scene::default_scene();
    (scene.width, scene.height) = (size, size);
    let report = bumpmap::bench::run(&RendererOptions::default(), &scene, frames, &|| false)
        .unwrap_or_else(|e| panic!("{e}"))
        .expect("never stopped");
    print!("{report}");
}
