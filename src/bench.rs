//! `bumpmap bench`: how fast frames come out, measured in one run on one machine so
//! the ratios are comparable even on a noisy one.
//!
//! Two measurements:
//! - **per frame** (latency): milliseconds for one frame of each convention and of
//!   the flat-colour floor (same mesh, transform and size; no frame, bump or
//!   lighting), one frame at a time: uniforms, draw, readback, fence wait, and the
//!   copy of the pixels into host memory the caller owns. Each shader gets warm-up
//!   frames first (pipeline creation, first touch of memory), then the shaders are
//!   timed in interleaved rounds so drift in machine load spreads over all of them;
//!   the median is reported.
//! - **throughput**: frames per second over a run of frames of the scene's own
//!   convention at 512×512 with 1 frame in flight and with the renderer's default
//!   (or `--in-flight`), the same work per frame as above.

use crate::render::{RenderError, Renderer, RendererOptions, Variant};
use crate::scene::Scene;
use serde::Serialize;
use std::time::{Duration, Instant};

/// One shader's per-frame timing.
#[derive(Clone, Debug, Serialize)]
pub struct BenchRow {
    pub shader: String,
    pub frames: usize,
    /// Median milliseconds per frame.
    pub median_ms: f64,
    /// Mean milliseconds per frame.
    pub mean_ms: f64,
    /// Median over the flat floor's median.
    pub vs_floor: f64,
}

/// Frames per second with `frames_in_flight` frames in flight.
#[derive(Clone, Debug, Serialize)]
pub struct ThroughputRow {
    pub frames_in_flight: usize,
    pub frames: usize,
    pub width: u32,
    pub height: u32,
    pub seconds: f64,
    pub frames_per_second: f64,
}

#[derive(Clone, Debug, Serialize)]
pub struct BenchReport {
    pub width: u32,
    pub height: u32,
    pub device: String,
    /// Whether the validation layer was loaded while timing.
    pub validation: bool,
    /// Whether frames were read where they were rendered (no copy).
    pub reads_in_place: bool,
    pub rows: Vec<BenchRow>,
    pub throughput: Vec<ThroughputRow>,
}

/// The shaders timed per frame, in the order of the table.
pub const VARIANTS: [Variant; 3] = [Variant::SURFACE_LOCAL, Variant::EYE, Variant::FlatFloor];
/// Frames and size of the throughput run.
pub const THROUGHPUT_FRAMES: usize = 120;
pub const THROUGHPUT_SIZE: u32 = 512;

const WARM_UP: usize = 2;

/// Times `frames` frames of each shader on `scene` (per frame), then the
/// throughput with 1 and with `options.frames_in_flight` frames in flight.
pub fn run(options: &RendererOptions, scene: &Scene, frames: usize) -> Result<BenchReport, RenderError> {
    let mut renderer = Renderer::new(options)?;
    let mut pixels = Vec::new();
    let mut frame = |renderer: &mut Renderer, variant: Variant| -> Result<Duration, RenderError> {
        let start = Instant::now();
        let ticket = renderer.submit(scene, variant)?;
        renderer.wait(ticket)?.copy_into(&mut pixels);
        Ok(start.elapsed())
    };
    for variant in VARIANTS {
        for _ in 0..WARM_UP {
            frame(&mut renderer, variant)?;
        }
    }
    let mut samples: Vec<Vec<Duration>> = vec![Vec::with_capacity(frames); VARIANTS.len()];
    for _ in 0..frames {
        for (i, variant) in VARIANTS.into_iter().enumerate() {
            samples[i].push(frame(&mut renderer, variant)?);
        }
    }
    let medians: Vec<f64> = samples.iter_mut().map(|s| median_ms(s)).collect();
    let floor = medians[VARIANTS.iter().position(|v| *v == Variant::FlatFloor).expect("the floor is timed")];
    let rows = VARIANTS
        .into_iter()
        .zip(&samples)
        .zip(&medians)
        .map(|((variant, s), &median)| BenchRow {
            shader: variant.name().to_string(),
            frames: s.len(),
            median_ms: median,
            mean_ms: s.iter().map(|d| d.as_secs_f64() * 1e3).sum::<f64>() / s.len() as f64,
            vs_floor: median / floor,
        })
        .collect();
    let report_device = renderer.device_info().name.clone();
    let (validation, reads_in_place) = (renderer.validation_active(), renderer.reads_in_place());
    drop(renderer);

    let mut small = scene.clone();
    (small.width, small.height) = (THROUGHPUT_SIZE, THROUGHPUT_SIZE);
    let mut depths = vec![1, options.frames_in_flight];
    depths.dedup();
    let mut throughput = Vec::new();
    for frames_in_flight in depths {
        let mut renderer = Renderer::new(&RendererOptions { frames_in_flight, ..options.clone() })?;
        throughput.push(time_throughput(&mut renderer, &small, THROUGHPUT_FRAMES, &mut pixels)?);
    }
    Ok(BenchReport {
        width: scene.width,
        height: scene.height,
        device: report_device,
        validation,
        reads_in_place,
        rows,
        throughput,
    })
}

/// Frames per second over `frames` frames streamed with the ring kept full.
fn time_throughput(
    renderer: &mut Renderer,
    scene: &Scene,
    frames: usize,
    pixels: &mut Vec<u8>,
) -> Result<ThroughputRow, RenderError> {
    let variant = Variant::Convention(scene.convention);
    let run = |renderer: &mut Renderer, n: usize, pixels: &mut Vec<u8>| {
        renderer.stream(std::iter::repeat_n((scene, variant), n), |_, p| {
            p.copy_into(pixels);
            Ok::<(), RenderError>(())
        })
    };
    run(renderer, WARM_UP, pixels)?;
    let start = Instant::now();
    run(renderer, frames, pixels)?;
    let seconds = start.elapsed().as_secs_f64();
    Ok(ThroughputRow {
        frames_in_flight: renderer.frames_in_flight(),
        frames,
        width: scene.width,
        height: scene.height,
        seconds,
        frames_per_second: frames as f64 / seconds,
    })
}

fn median_ms(samples: &mut [Duration]) -> f64 {
    samples.sort();
    let ms = |d: Duration| d.as_secs_f64() * 1e3;
    let n = samples.len();
    if n % 2 == 1 {
        ms(samples[n / 2])
    } else {
        (ms(samples[n / 2 - 1]) + ms(samples[n / 2])) / 2.0
    }
}

impl std::fmt::Display for BenchReport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let validation = if self.validation { "on (timings include its overhead)" } else { "off" };
        let readback = if self.reads_in_place { "read in place" } else { "copied to a readback buffer" };
        writeln!(
            f,
            "bench: {}x{} on \"{}\", validation {validation}, frames {readback}",
            self.width, self.height, self.device
        )?;
        writeln!(f, "{:<14} {:>7} {:>11} {:>9} {:>10}", "shader", "frames", "median ms", "mean ms", "vs floor")?;
        for r in &self.rows {
            writeln!(
                f,
                "{:<14} {:>7} {:>11.3} {:>9.3} {:>9.2}x",
                r.shader, r.frames, r.median_ms, r.mean_ms, r.vs_floor
            )?;
        }
        for t in &self.throughput {
            writeln!(
                f,
                "throughput: {} frames of {}x{}, {} in flight: {:.1} frames/s ({:.3} ms/frame)",
                t.frames,
                t.width,
                t.height,
                t.frames_in_flight,
                t.frames_per_second,
                1e3 / t.frames_per_second
            )?;
        }
        Ok(())
    }
}
