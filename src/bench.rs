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
    /// The variant timed, by its name in the table (`surface-local`, `eye`, `flat (floor)`).
    pub shader: String,
    /// Timed frames (warm-up frames not counted).
    pub frames: usize,
    /// Median milliseconds per frame.
    pub median_ms: f64,
    /// Mean milliseconds per frame.
    pub mean_ms: f64,
    /// Median over the flat floor's median.
    pub vs_floor: f64,
    /// Median process CPU milliseconds per frame (lavapipe's threads included): on a
    /// machine shared with other work, steadier than the wall time.
    pub median_cpu_ms: f64,
}

/// Frames per second with `frames_in_flight` frames in flight.
#[derive(Clone, Debug, Serialize)]
pub struct ThroughputRow {
    /// The renderer's frame slots during the run (1 = one frame at a time).
    pub frames_in_flight: usize,
    /// Frames streamed and timed ([`THROUGHPUT_FRAMES`]).
    pub frames: usize,
    /// Frame width in pixels ([`THROUGHPUT_SIZE`]).
    pub width: u32,
    /// Frame height in pixels ([`THROUGHPUT_SIZE`]).
    pub height: u32,
    /// Wall seconds for the whole stream.
    pub seconds: f64,
    /// `frames / seconds`.
    pub frames_per_second: f64,
}

/// What `bumpmap bench` measured: per-frame rows and throughput rows, with the conditions.
#[derive(Clone, Debug, Serialize)]
pub struct BenchReport {
    /// The scene's width in pixels (the per-frame rows' size).
    pub width: u32,
    /// The scene's height in pixels.
    pub height: u32,
    /// The Vulkan device's name, as the driver reports it.
    pub device: String,
    /// Whether the validation layer was loaded while timing.
    pub validation: bool,
    /// Whether frames were read where they were rendered (no copy).
    pub reads_in_place: bool,
    /// One row per shader of [`VARIANTS`], in that order.
    pub rows: Vec<BenchRow>,
    /// One row at 1 frame in flight, and one at the renderer's depth if that differs.
    pub throughput: Vec<ThroughputRow>,
}

/// The shaders timed per frame, in the order of the table.
pub const VARIANTS: [Variant; 3] = [Variant::SURFACE_LOCAL, Variant::EYE, Variant::FlatFloor];
/// Frames and size of the throughput run.
pub const THROUGHPUT_FRAMES: usize = 120;
/// Width and height of each throughput frame, in pixels.
pub const THROUGHPUT_SIZE: u32 = 512;

const WARM_UP: usize = 2;

/// Times `frames` frames of each shader on `scene` (per frame), then the
/// throughput with 1 and with `options.frames_in_flight` frames in flight. `stop`
/// is asked before each frame; once it says so, the run ends with `None`.
pub fn run(
    options: &RendererOptions,
    scene: &Scene,
    frames: usize,
    stop: &dyn Fn() -> bool,
) -> Result<Option<BenchReport>, RenderError> {
    let mut renderer = Renderer::new(options)?;
    let mut pixels = Vec::new();
    let mut frame = |renderer: &mut Renderer, variant: Variant| -> Result<(Duration, Duration), RenderError> {
        let (start, cpu) = (Instant::now(), cpu_time(true));
        let ticket = renderer.submit(scene, variant)?;
        renderer.wait(ticket)?.copy_into(&mut pixels);
        Ok((start.elapsed(), cpu_time(true).saturating_sub(cpu)))
    };
    for variant in VARIANTS {
        for _ in 0..WARM_UP {
            if stop() {
                return Ok(None);
            }
            frame(&mut renderer, variant)?;
        }
    }
    let mut samples: Vec<Vec<Duration>> = vec![Vec::with_capacity(frames); VARIANTS.len()];
    let mut cpu: Vec<Vec<Duration>> = vec![Vec::with_capacity(frames); VARIANTS.len()];
    for _ in 0..frames {
        for (i, variant) in VARIANTS.into_iter().enumerate() {
            if stop() {
                return Ok(None);
            }
            let (wall, used) = frame(&mut renderer, variant)?;
            samples[i].push(wall);
            cpu[i].push(used);
        }
    }
    let medians: Vec<f64> = samples.iter_mut().map(|s| median_ms(s)).collect();
    let cpu_medians: Vec<f64> = cpu.iter_mut().map(|s| median_ms(s)).collect();
    let floor = medians[VARIANTS.iter().position(|v| *v == Variant::FlatFloor).expect("the floor is timed")];
    let rows = VARIANTS
        .into_iter()
        .zip(&samples)
        .zip(&medians)
        .zip(&cpu_medians)
        .map(|(((variant, s), &median), &median_cpu_ms)| BenchRow {
            shader: variant.name().to_string(),
            frames: s.len(),
            median_ms: median,
            mean_ms: s.iter().map(|d| d.as_secs_f64() * 1e3).sum::<f64>() / s.len() as f64,
            vs_floor: median / floor,
            median_cpu_ms,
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
        throughput.push(time_throughput(&mut renderer, &small, THROUGHPUT_FRAMES, &mut pixels, stop)?);
        if stop() {
            return Ok(None);
        }
    }
    Ok(Some(BenchReport {
        width: scene.width,
        height: scene.height,
        device: report_device,
        validation,
        reads_in_place,
        rows,
        throughput,
    }))
}

/// Frames per second over `frames` frames streamed with the ring kept full.
fn time_throughput(
    renderer: &mut Renderer,
    scene: &Scene,
    frames: usize,
    pixels: &mut Vec<u8>,
    stop: &dyn Fn() -> bool,
) -> Result<ThroughputRow, RenderError> {
    let variant = Variant::Convention(scene.convention);
    let run = |renderer: &mut Renderer, n: usize, pixels: &mut Vec<u8>| {
        renderer.stream(std::iter::repeat_n((scene, variant, ()), n).take_while(|_| !stop()), |(), p| {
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
        let head = ["shader", "frames", "median ms", "mean ms", "vs floor", "CPU ms"];
        writeln!(f, "{:<14} {:>7} {:>11} {:>9} {:>10} {:>8}", head[0], head[1], head[2], head[3], head[4], head[5])?;
        for r in &self.rows {
            writeln!(
                f,
                "{:<14} {:>7} {:>11.3} {:>9.3} {:>9.2}x {:>8.3}",
                r.shader, r.frames, r.median_ms, r.mean_ms, r.vs_floor, r.median_cpu_ms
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

/// The job benchmark (`bumpmap bench --job`): an animation job's frame rate next
/// to the CPU-bound limit of this machine, measured in one run.
///
/// The limit: each frame costs the CPU time of rendering and reading it back
/// (measured one frame at a time, lavapipe's threads included) plus the time of
/// encoding and writing its PNG on one thread; with every core busy, frames cannot
/// come faster than `cores / (render + encode)`. The job's rate is taken from the
/// device being ready to the last frame written, as a long job's rate tends to; its
/// whole wall time (manifest, device setup) is reported too. Each of the three is
/// measured in [`JOB_ROUNDS`] interleaved rounds and the quietest round counts, since
/// the machine may be shared.
#[derive(Clone, Debug, Serialize)]
pub struct JobBench {
    /// Frames the job rendered and wrote.
    pub frames: u64,
    /// Frame width in pixels.
    pub width: u32,
    /// Frame height in pixels.
    pub height: u32,
    /// The Vulkan device's name.
    pub device: String,
    /// CPU cores available to the process (the limit's numerator).
    pub cores: usize,
    /// PNG encoder threads the job ran.
    pub encode_threads: usize,
    /// Frames in flight on the device.
    pub frames_in_flight: usize,
    /// PNG compression level, 0..=9 (see [`crate::png_io::PngOptions::level`]).
    pub png_level: u8,
    /// Render + readback, one frame at a time: wall ms per frame.
    pub render_wall_ms: f64,
    /// Render + readback, one frame at a time: process CPU ms per frame (lavapipe's
    /// threads included).
    pub render_cpu_ms: f64,
    /// RGBA → RGB, PNG encode and atomic write, one thread: wall ms per frame.
    pub encode_wall_ms: f64,
    /// The same on one thread: that thread's CPU ms per frame.
    pub encode_cpu_ms: f64,
    /// Bytes per PNG.
    pub png_bytes: u64,
    /// `cores / (render_cpu + encode_cpu)`.
    pub limit_fps: f64,
    /// The job's frames per second, from the device being ready to the last frame written.
    pub job_fps: f64,
    /// The job's whole run, setup included.
    pub job_seconds: f64,
    /// `job_fps / limit_fps`.
    pub of_limit: f64,
}

/// Rounds of the job benchmark.
pub const JOB_ROUNDS: usize = 3;

/// Process (`all_threads`) or this thread's CPU time.
fn cpu_time(all_threads: bool) -> Duration {
    // SAFETY: getrusage only writes the struct it is given.
    let usage = unsafe {
        let mut usage: libc::rusage = std::mem::zeroed();
        libc::getrusage(if all_threads { libc::RUSAGE_SELF } else { libc::RUSAGE_THREAD }, &mut usage);
        usage
    };
    let tv = |t: libc::timeval| Duration::new(t.tv_sec as u64, t.tv_usec as u32 * 1000);
    tv(usage.ru_utime) + tv(usage.ru_stime)
}

/// Wall and CPU time spent on some work.
#[derive(Clone, Copy, Debug)]
struct Spent {
    wall: Duration,
    cpu: Duration,
}

impl Spent {
    const ZERO: Spent = Spent { wall: Duration::ZERO, cpu: Duration::ZERO };
    /// What no measurement is quieter than.
    const UNMEASURED: Spent = Spent { wall: Duration::MAX, cpu: Duration::MAX };

    /// The quieter of two rounds, figure by figure.
    fn quieter(self, other: Spent) -> Spent {
        Spent { wall: self.wall.min(other.wall), cpu: self.cpu.min(other.cpu) }
    }

    /// Milliseconds per frame, wall and CPU.
    fn per_frame_ms(self, frames: u32) -> (f64, f64) {
        let ms = |d: Duration| d.as_secs_f64() * 1e3 / frames as f64;
        (ms(self.wall), ms(self.cpu))
    }
}

/// Runs the job benchmark on `frames` frames of `scene`'s animation, writing into
/// a temporary folder (registered, so an interrupt removes it: see
/// [`crate::output::ScratchDir`]). `stop` is asked before each frame; once it says
/// so, the run ends with `None`.
pub fn job(
    options: &RendererOptions,
    scene: &Scene,
    frames: u32,
    encode_threads: usize,
    png: crate::png_io::PngOptions,
    stop: &(dyn Fn() -> bool + Sync),
) -> Result<Option<JobBench>, crate::jobs::JobError> {
    use crate::jobs::{Plan, RunOptions, Shard};
    let dir = crate::output::ScratchDir::new("bumpmap-bench-")?;
    let spec = animation_job(scene, frames, dir.path().join("job"));
    let plan = Plan::new(&spec)?;
    let scenes = |n: u64| (0..n).take_while(|_| !stop()).map(|i| plan.scene(&plan.image(i % plan.len())));
    let variant = Variant::Convention(scene.convention);
    let mut renderer = Renderer::new(&RendererOptions { frames_in_flight: 1, ..options.clone() })?;
    let device = renderer.device_info().name.clone();
    // A few frames' pixels, for the encoder to encode over and over.
    const KEPT: u64 = 8;
    let mut kept: Vec<Vec<u8>> = Vec::new();
    renderer.stream(scenes(KEPT).map(|s| (s, variant, ())), |(), p| {
        kept.push(Vec::new());
        p.copy_into(kept.last_mut().expect("just pushed"));
        Ok::<(), RenderError>(())
    })?;
    let run =
        RunOptions { renderer: options.clone(), encode_threads, png, shard: Shard::WHOLE, resume: true, force: false };
    // What a job's frame records.
    let record = crate::png_io::Record {
        scene_sha256: Some(crate::scene::SceneIdentity::of(scene).hex()),
        ..crate::png_io::Record::of_device(renderer.device_info())
    };
    // The quietest of each: the machine may be shared.
    let (mut render, mut encode) = (Spent::UNMEASURED, Spent::UNMEASURED);
    let (mut job_fps, mut job_seconds, mut png_bytes) = (0f64, 0f64, 0);
    let mut pixels = Vec::new();
    for round in 0..JOB_ROUNDS {
        render = render.quieter(time_rendering(&mut renderer, scenes(u64::from(frames)), variant, &mut pixels)?);
        let encoded = time_encoding(&kept, scene, &record, frames, &png, &dir.path().join("encode.png"), stop)?;
        (encode, png_bytes) = (encode.quieter(encoded.0), encoded.1);
        if stop() {
            return Ok(None);
        }
        let (fps, seconds) = time_job(&spec, &run, dir.path().join(format!("job-{round}")), stop)?;
        if fps > job_fps {
            (job_fps, job_seconds) = (fps, seconds);
        }
        if stop() {
            return Ok(None);
        }
    }
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let ((render_wall_ms, render_cpu_ms), (encode_wall_ms, encode_cpu_ms)) =
        (render.per_frame_ms(frames), encode.per_frame_ms(frames));
    let limit_fps = cores as f64 * 1e3 / (render_cpu_ms + encode_cpu_ms);
    Ok(Some(JobBench {
        frames: u64::from(frames),
        width: scene.width,
        height: scene.height,
        device,
        cores,
        encode_threads,
        frames_in_flight: options.frames_in_flight,
        png_level: png.level,
        render_wall_ms,
        render_cpu_ms,
        encode_wall_ms,
        encode_cpu_ms,
        png_bytes,
        limit_fps,
        job_fps,
        job_seconds,
        of_limit: job_fps / limit_fps,
    }))
}

/// `frames` frames of `scene`'s animation, into `folder`.
fn animation_job(scene: &Scene, frames: u32, folder: std::path::PathBuf) -> crate::jobs::JobSpec {
    use crate::jobs::{Animation, Destination, JobSpec};
    JobSpec {
        scene: scene.clone(),
        stem: "bench".into(),
        set: Vec::new(),
        grid: crate::scene::grid::Grid::default(),
        conventions: None,
        animation: Some(Animation { frames, fps: 24.0, start: 0 }),
        destination: Destination::Folder { folder, pattern: None },
        shards: None,
        origin: "bench".into(),
    }
}

/// Render + readback of `scenes` into `pixels`, one frame at a time (the renderer
/// has one slot): wall and process CPU time, lavapipe's threads included.
fn time_rendering(
    renderer: &mut Renderer,
    scenes: impl Iterator<Item = Scene>,
    variant: Variant,
    pixels: &mut Vec<u8>,
) -> Result<Spent, RenderError> {
    let (wall, cpu) = (Instant::now(), cpu_time(true));
    renderer.stream(scenes.map(|s| (s, variant, ())), |(), p| {
        p.copy_into(pixels);
        Ok::<(), RenderError>(())
    })?;
    Ok(Spent { wall: wall.elapsed(), cpu: cpu_time(true) - cpu })
}

/// RGBA → RGB, PNG encode and write to `path` of `frames` frames (the `kept`
/// pixels in turn), on this thread: wall and this thread's CPU time, and the size
/// of the PNG.
fn time_encoding(
    kept: &[Vec<u8>],
    scene: &Scene,
    record: &crate::png_io::Record,
    frames: u32,
    png: &crate::png_io::PngOptions,
    path: &std::path::Path,
    stop: &dyn Fn() -> bool,
) -> Result<(Spent, u64), crate::output::OutputError> {
    let mut buffer = Vec::new();
    let mut spent = Spent::ZERO;
    for i in (0..frames as usize).take_while(|_| !stop()) {
        let (w, c) = (Instant::now(), cpu_time(false));
        buffer.clear();
        crate::png_io::push_rgb(&kept[i % kept.len()], &mut buffer);
        let (width, height, color) = (scene.width, scene.height, crate::png_io::ColorType::Rgb);
        let pixels = crate::png_io::Pixels { width, height, color, bytes: &buffer };
        crate::png_io::write_png(path, &pixels, png, record)?;
        spent = Spent { wall: spent.wall + w.elapsed(), cpu: spent.cpu + (cpu_time(false) - c) };
    }
    Ok((spent, std::fs::metadata(path).map_or(0, |m| m.len())))
}

/// The job into `folder`, fresh: its frame rate from the device being ready to the
/// last frame written, and its whole run's seconds.
fn time_job(
    spec: &crate::jobs::JobSpec,
    run: &crate::jobs::RunOptions,
    folder: std::path::PathBuf,
    stop: &(dyn Fn() -> bool + Sync),
) -> Result<(f64, f64), crate::jobs::JobError> {
    use crate::jobs::{Destination, Plan, Progress};
    let mut spec = spec.clone();
    spec.destination = Destination::Folder { folder, pattern: None };
    let report = crate::jobs::run(&Plan::new(&spec)?, run, &mut Progress::quiet(), stop)?;
    Ok((report.written as f64 / report.render_seconds, report.seconds))
}

impl std::fmt::Display for JobBench {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        writeln!(
            f,
            "job bench: {} frames of {}x{} on \"{}\", {} cores, {} encode threads, {} in flight, PNG level {} \
             (each figure the quietest of {JOB_ROUNDS} rounds)",
            self.frames,
            self.width,
            self.height,
            self.device,
            self.cores,
            self.encode_threads,
            self.frames_in_flight,
            self.png_level
        )?;
        writeln!(
            f,
            "render + readback, one frame at a time: {:.3} ms/frame wall, {:.3} ms CPU/frame (lavapipe's threads included)",
            self.render_wall_ms, self.render_cpu_ms
        )?;
        writeln!(
            f,
            "PNG encode + write, one thread:         {:.3} ms/frame wall, {:.3} ms CPU/frame, {} bytes/frame",
            self.encode_wall_ms, self.encode_cpu_ms, self.png_bytes
        )?;
        writeln!(
            f,
            "CPU-bound limit: {} cores / ({:.3} + {:.3}) ms = {:.1} frames/s",
            self.cores, self.render_cpu_ms, self.encode_cpu_ms, self.limit_fps
        )?;
        writeln!(
            f,
            "job: {:.1} frames/s = {:.0}% of the limit ({:.2} s for the whole run, setup included)",
            self.job_fps,
            100.0 * self.of_limit,
            self.job_seconds
        )
    }
}
