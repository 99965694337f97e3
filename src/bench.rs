//! `bumpmap bench`: milliseconds per frame of each convention and of a flat-colour
//! floor (same mesh, transform and size; no frame, bump or lighting), measured in one
//! run on one renderer, so the ratios are comparable even on a noisy machine.
//!
//! A frame is what a user of the renderer gets: uniforms, draw, copy to the readback
//! buffer, fence wait, and the copy into an `RgbaImage`. Each shader gets warm-up
//! frames first (pipeline creation, first-touch of memory), then the shaders are
//! timed in interleaved rounds so drift in machine load spreads over all of them.

use crate::render::{Renderer, Shader};
use crate::scene::{Convention, Scene};
use std::time::{Duration, Instant};

/// One shader's timing.
#[derive(Clone, Debug)]
pub struct BenchRow {
    pub shader: Shader,
    pub frames: usize,
    /// Median milliseconds per frame.
    pub median_ms: f64,
    /// Mean milliseconds per frame.
    pub mean_ms: f64,
}

#[derive(Clone, Debug)]
pub struct BenchReport {
    pub width: u32,
    pub height: u32,
    pub device: String,
    /// Whether the validation layer was loaded while timing.
    pub validation: bool,
    pub rows: Vec<BenchRow>,
}

pub const SHADERS: [Shader; 3] =
    [Shader::Convention(Convention::SurfaceLocal), Shader::Convention(Convention::Eye), Shader::FlatFloor];

/// Times `frames` frames of each shader on `scene`.
pub fn run(renderer: &mut Renderer, scene: &Scene, frames: usize) -> Result<BenchReport, crate::gpu::GpuError> {
    const WARM_UP: usize = 2;
    let frames = frames.max(1);
    for shader in SHADERS {
        for _ in 0..WARM_UP {
            renderer.render_with(scene, shader)?;
        }
    }
    let mut samples: Vec<Vec<Duration>> = vec![Vec::with_capacity(frames); SHADERS.len()];
    for _ in 0..frames {
        for (i, shader) in SHADERS.into_iter().enumerate() {
            let start = Instant::now();
            let image = renderer.render_with(scene, shader)?;
            samples[i].push(start.elapsed());
            std::hint::black_box(image);
        }
    }
    let rows = SHADERS
        .into_iter()
        .zip(samples)
        .map(|(shader, mut s)| {
            s.sort();
            let ms = |d: Duration| d.as_secs_f64() * 1e3;
            let median_ms =
                if s.len() % 2 == 1 { ms(s[s.len() / 2]) } else { (ms(s[s.len() / 2 - 1]) + ms(s[s.len() / 2])) / 2.0 };
            let mean_ms = s.iter().map(|d| ms(*d)).sum::<f64>() / s.len() as f64;
            BenchRow { shader, frames: s.len(), median_ms, mean_ms }
        })
        .collect();
    Ok(BenchReport {
        width: scene.width,
        height: scene.height,
        device: renderer.device_info().name.clone(),
        validation: renderer.validation_active(),
        rows,
    })
}

impl BenchReport {
    fn floor_ms(&self) -> f64 {
        self.rows.iter().find(|r| r.shader == Shader::FlatFloor).map_or(f64::NAN, |r| r.median_ms)
    }
}

impl std::fmt::Display for BenchReport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let validation = if self.validation { "on (timings include its overhead)" } else { "off" };
        writeln!(f, "bench: {}x{} on \"{}\", validation {validation}", self.width, self.height, self.device)?;
        writeln!(f, "{:<14} {:>7} {:>11} {:>9} {:>10}", "shader", "frames", "median ms", "mean ms", "vs floor")?;
        let floor = self.floor_ms();
        for r in &self.rows {
            let name = match r.shader {
                Shader::Convention(c) => c.name(),
                Shader::FlatFloor => "flat (floor)",
            };
            writeln!(
                f,
                "{:<14} {:>7} {:>11.3} {:>9.3} {:>9.2}x",
                name,
                r.frames,
                r.median_ms,
                r.mean_ms,
                r.median_ms / floor
            )?;
        }
        Ok(())
    }
}
