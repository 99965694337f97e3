//! Renders a scene's exact CPU reference to a PNG and prints how long each step took.
//!
//! ```text
//! cargo run --release --example reference -- scenes/torus.toml torus-ref.png [SAMPLES [REPEATS]]
//! ```
//!
//! With REPEATS > 1 the render is repeated and the fastest and median times printed.

use anyhow::{Context as _, Result};
use bumpmap::reference::{self, ReferenceOptions};
use bumpmap::scene::Scene;
use std::path::PathBuf;
use std::time::Instant;

fn main() -> Result<()> {
    let start = Instant::now();
    let args: Vec<String> = std::env::args().skip(1).collect();
    let scene_path = PathBuf::from(args.first().context("usage: reference SCENE.toml OUT.png [SAMPLES [REPEATS]]")?);
    let out = PathBuf::from(args.get(1).map_or("reference.png", String::as_str));
    let samples = args.get(2).map_or(Ok(1), |s| s.parse()).context("SAMPLES is a whole number")?;
    let repeats: usize = args.get(3).map_or(Ok(1), |s| s.parse()).context("REPEATS is a whole number")?;

    let scene = Scene::load(&scene_path, &[])?;
    let options = ReferenceOptions { samples };
    let mut times = Vec::new();
    let mut result = None;
    for _ in 0..repeats.max(1) {
        let t = Instant::now();
        result = Some(reference::render(&scene, &options)?);
        times.push(t.elapsed().as_secs_f64() * 1e3);
    }
    let reference = result.context("at least one render")?;
    let t = Instant::now();
    bumpmap::png_io::write_rgba(&out, &reference.image)?;
    let png_ms = t.elapsed().as_secs_f64() * 1e3;

    times.sort_by(f64::total_cmp);
    println!(
        "{}: {}×{}, samples {samples}, {} pixels covered; render min {:.1} ms, median {:.1} ms ({} runs); \
         PNG {png_ms:.1} ms; process so far {:.1} ms",
        scene_path.display(),
        reference.width,
        reference.height,
        reference.covered_count,
        times[0],
        times[times.len() / 2],
        times.len(),
        start.elapsed().as_secs_f64() * 1e3
    );
    Ok(())
}
