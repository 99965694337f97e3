//! Running a job: the shard's frames rendered with several in flight on the device,
//! PNG-encoded and written on worker threads while the next ones render.
//!
//! ```text
//!  render thread                             encode threads (N, lower priority)
//!  ring of frames in flight ──RGB pixels──▶  bounded queue ──▶ PNG, temp + rename
//!        ▲                                                     │
//!        └──────────── buffer pool (2·N buffers) ◀─────────────┘
//! ```
//!
//! Memory is bounded by the ring (frames in flight, on the device) and the pool:
//! the render thread copies each finished frame, as RGB (its alpha is only
//! coverage), into a pool buffer, and blocks while all of them are queued or being
//! encoded, however many frames the job has. Frames land in any order; their names
//! come from the plan, so they are the same whoever renders them. The encode threads
//! run at a lower priority than rendering, which is the critical path (see
//! `yield_to_rendering`). A stop request (a signal) ends the rendering after the
//! frame at hand; the frames already rendered are still encoded and written.

use super::manifest::{self, FrameState, SCENE_HASH_KEY};
use super::plan::Plan;
use super::progress::Progress;
use super::shard::Shard;
use super::JobError;
use crate::output::{self, ColorType, OutputError, PngOptions};
use crate::render::{covered_pixels, RenderError, Renderer, RendererOptions, Variant};
use rayon::prelude::*;
use std::cell::RefCell;
use std::collections::{BTreeSet, HashSet, VecDeque};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc;
use std::sync::{Condvar, Mutex};
use std::time::Instant;

/// How to run a job.
#[derive(Clone, Debug)]
pub struct RunOptions {
    /// The device, validation and frames in flight.
    pub renderer: RendererOptions,
    /// PNG encoding threads (at least 1).
    pub encode_threads: usize,
    pub png: PngOptions,
    pub shard: Shard,
    /// A resumable job: keep the manifest, skip the frames done, remove stale
    /// temporary files. Off for a one-off render, which writes every image over
    /// whatever is there.
    pub resume: bool,
    /// Re-render what changed when the folder holds another job's manifest.
    pub force: bool,
}

/// The pixel buffers between the render thread and the encoders.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct BufferStats {
    /// The most buffers there may be (2 per encode thread).
    pub capacity: usize,
    /// How many were allocated.
    pub allocated: usize,
    /// The most in use at once (queued or being encoded).
    pub peak_in_use: usize,
    /// How often the render thread waited for one: the bound at work.
    pub waits: u64,
}

/// What a run did.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct JobReport {
    /// Images in the whole job.
    pub images: u64,
    pub shard: Option<Shard>,
    /// Images of this shard.
    pub shard_images: u64,
    /// Frames found done and skipped.
    pub present: u64,
    /// Frames found but not done (truncated, corrupt, another scene), rendered again.
    pub redone: u64,
    /// Frames written by this run.
    pub written: u64,
    /// Stale temporary files of this shard's frames, removed.
    pub removed_temporaries: u64,
    /// The previous job's files removed (`--force`).
    pub removed_previous: u64,
    /// The whole run: manifest, checks, device setup, rendering.
    pub seconds: f64,
    /// From the device being ready to the last frame written: what the frame rate
    /// of a long job tends to.
    pub render_seconds: f64,
    /// Stopped early (a signal): only `present + written` frames are done.
    pub stopped: bool,
    pub buffers: BufferStats,
}

impl JobReport {
    /// The final line: frames, time, frames per second.
    pub fn summary(&self) -> String {
        let rate = super::progress::rate(self.written, std::time::Duration::from_secs_f64(self.seconds));
        let mut line = format!("{} frames in {:.2} s, {rate:.0} frames/s", self.written, self.seconds);
        let mut notes = Vec::new();
        if self.present > 0 {
            notes.push(format!("{} already done", self.present));
        }
        if self.redone > 0 {
            notes.push(format!("{} redone", self.redone));
        }
        if let Some(shard) = self.shard.filter(|s| s.count > 1) {
            notes.push(format!("shard {shard}: {} of {} images", self.shard_images, self.images));
        }
        if !notes.is_empty() {
            line.push_str(&format!(" ({})", notes.join(", ")));
        }
        line
    }
}

/// Renders the shard's frames of `plan` that are not done; see the module docs.
/// `stop` is asked after each frame; once it says so, the run ends early
/// (`JobReport::stopped`).
pub fn run(
    plan: &Plan,
    options: &RunOptions,
    progress: &mut Progress,
    stop: &(dyn Fn() -> bool + Sync),
) -> Result<JobReport, JobError> {
    let started = Instant::now();
    let shard = options.shard;
    let mut report = JobReport {
        images: plan.len(),
        shard: Some(shard),
        shard_images: shard.len(plan.len()),
        ..JobReport::default()
    };
    let todo: Vec<u64> = if options.resume {
        report.removed_previous = manifest::prepare(plan, options.force)?.removed;
        report.removed_temporaries = remove_stale_temporaries(plan, shard);
        let states: Vec<(u64, FrameState)> = shard
            .indices(plan.len())
            .collect::<Vec<_>>()
            .into_par_iter()
            .map_init(Vec::new, |pixels, i| {
                let image = plan.image(i);
                let scene = plan.scene(&image);
                (i, manifest::frame_state(&plan.path(&image), &scene, &manifest::scene_hash(&scene), pixels))
            })
            .collect();
        let mut todo = Vec::new();
        for (i, state) in states {
            match state {
                FrameState::Done => report.present += 1,
                FrameState::Missing => todo.push(i),
                FrameState::Corrupt(why) => {
                    log::warn!("{}: {why}; rendering it again", plan.path(&plan.image(i)).display());
                    report.redone += 1;
                    todo.push(i);
                }
                FrameState::Stale(why) => {
                    log::info!("{}: {why}; rendering it again", plan.path(&plan.image(i)).display());
                    report.redone += 1;
                    todo.push(i);
                }
            }
        }
        todo
    } else {
        plan.check_names()?;
        shard.indices(plan.len()).collect()
    };
    if todo.is_empty() {
        progress.start(report.shard_images, report.present);
    } else {
        render(plan, options, &todo, progress, stop, &mut report)?;
    }
    progress.finish();
    report.seconds = started.elapsed().as_secs_f64();
    Ok(report)
}

/// Why the render loop ended early.
enum Halt {
    Render(RenderError),
    Output(OutputError),
    Stopped,
}

impl From<RenderError> for Halt {
    fn from(e: RenderError) -> Self {
        Halt::Render(e)
    }
}

/// A finished frame on its way to an encoder, as packed RGB.
struct Task {
    index: u64,
    hash: String,
    width: u32,
    height: u32,
    pixels: Vec<u8>,
}

fn render(
    plan: &Plan,
    options: &RunOptions,
    todo: &[u64],
    progress: &mut Progress,
    stop: &(dyn Fn() -> bool + Sync),
    report: &mut JobReport,
) -> Result<(), JobError> {
    let mut renderer = Renderer::new(&options.renderer)?;
    // The rate counts from here: the device is set up.
    progress.start(report.shard_images, report.present);
    let ready = Instant::now();
    let threads = options.encode_threads.max(1);
    let pool = Pool::new(2 * threads);
    let abort = AtomicBool::new(false);
    let (work_tx, work_rx) = mpsc::sync_channel::<Task>(pool.capacity);
    let work_rx = Mutex::new(work_rx);
    let (done_tx, done_rx) = mpsc::channel::<Result<(), OutputError>>();
    // Only when rendering goes on while frames are encoded does it need the priority;
    // a frame or two (a one-off render) is encoded with nothing left to render.
    let yield_cpu = todo.len() > pool.capacity;
    let halt = std::thread::scope(|s| {
        for _ in 0..threads {
            let done_tx = done_tx.clone();
            let (pool, abort, work_rx) = (&pool, &abort, &work_rx);
            s.spawn(move || {
                if yield_cpu {
                    yield_to_rendering();
                }
                encode(plan, &options.png, work_rx, pool, abort, &done_tx)
            });
        }
        drop(done_tx);
        let mut first_error = None;
        // (index, scene hash) of the frames submitted, in order: the stream hands
        // them back in the same order.
        let submitted = RefCell::new(VecDeque::new());
        let frames = todo.iter().map(|&i| {
            let image = plan.image(i);
            let scene = plan.scene(&image);
            submitted.borrow_mut().push_back((i, manifest::scene_hash(&scene)));
            (scene, Variant::Convention(image.convention))
        });
        let mut first = true;
        let streamed = renderer.stream(frames, |_, pixels| -> Result<(), Halt> {
            let (index, hash) = submitted.borrow_mut().pop_front().expect("frames come back in order");
            if std::mem::take(&mut first) && covered_pixels(&pixels) == 0 {
                log::warn!(
                    "the surface covers no pixel of the image: it renders as background only (check camera and model)"
                );
            }
            let mut buffer = pool.take();
            buffer.clear();
            for y in 0..pixels.height {
                output::push_rgb(pixels.row(y), &mut buffer);
            }
            let task = Task { index, hash, width: pixels.width, height: pixels.height, pixels: buffer };
            work_tx.send(task).expect("the encoders outlive the stream");
            while let Ok(result) = done_rx.try_recv() {
                land(result, report, progress, &mut first_error);
            }
            if let Some(e) = first_error.take() {
                return Err(Halt::Output(e));
            }
            if stop() {
                return Err(Halt::Stopped);
            }
            Ok(())
        });
        // Frames already rendered are good, also when a later one failed on the
        // device or a signal stopped the run: the encoders finish them. A failed
        // write stops the rest, which would most likely fail the same way.
        if matches!(streamed, Err(Halt::Output(_))) {
            abort.store(true, Ordering::SeqCst);
        }
        drop(work_tx);
        for result in done_rx {
            land(result, report, progress, &mut first_error);
        }
        // A failed frame outranks a stop request: the error is what the user must see.
        match (streamed, first_error) {
            (Err(Halt::Render(e)), _) => Some(Halt::Render(e)),
            (_, Some(e)) => Some(Halt::Output(e)),
            (Err(halt), None) => Some(halt),
            (Ok(()), None) => None,
        }
    });
    report.buffers = pool.stats();
    report.render_seconds = ready.elapsed().as_secs_f64();
    match halt {
        None => Ok(()),
        Some(Halt::Stopped) => {
            report.stopped = true;
            Ok(())
        }
        Some(Halt::Render(e)) => Err(e.into()),
        Some(Halt::Output(e)) => Err(e.into()),
    }
}

/// Counts a frame the encoders finished, or keeps the first error.
fn land(
    result: Result<(), OutputError>,
    report: &mut JobReport,
    progress: &mut Progress,
    error: &mut Option<OutputError>,
) {
    match result {
        Ok(()) => {
            report.written += 1;
            progress.advance();
        }
        Err(e) => {
            error.get_or_insert(e);
        }
    }
}

/// An encode thread: takes finished frames off the queue until it closes.
fn encode(
    plan: &Plan,
    png: &PngOptions,
    work: &Mutex<mpsc::Receiver<Task>>,
    pool: &Pool,
    abort: &AtomicBool,
    done: &mpsc::Sender<Result<(), OutputError>>,
) {
    loop {
        let task = work.lock().unwrap_or_else(|e| e.into_inner()).recv();
        let Ok(task) = task else { return };
        if abort.load(Ordering::SeqCst) {
            pool.give(task.pixels);
            continue;
        }
        let path = plan.path(&plan.image(task.index));
        let text = [(SCENE_HASH_KEY, task.hash.as_str())];
        let result = output::write_png_bytes(&path, task.width, task.height, ColorType::Rgb, &task.pixels, png, &text);
        pool.give(task.pixels);
        if done.send(result).is_err() {
            return;
        }
    }
}

/// How much lower the encode threads' priority is than the rest of the process's.
pub const ENCODER_NICENESS: i32 = 10;

/// Lowers the calling thread's priority by [`ENCODER_NICENESS`] (Linux gives each
/// thread its own nice value).
///
/// Why: rendering is the job's critical path, most of its CPU time, and lavapipe
/// splits each frame over its rasterizer threads, which all wait for the last one.
/// An encoder preempting a rasterizer thread stalls the frame while the queue of
/// frames to encode runs dry, and then a core idles. The encoders have slack (their
/// queue), so they take the cycles rendering leaves. Measured on 2 cores, this takes
/// a 512x512 job from about 75% to about 90% of the CPU-bound limit.
fn yield_to_rendering() {
    #[cfg(target_os = "linux")]
    // SAFETY: getpriority and setpriority take and return plain integers; on Linux,
    // `who = 0` with PRIO_PROCESS is the calling thread. Raising one's own nice
    // value is always allowed; a failure leaves the priority as it was.
    unsafe {
        let nice = libc::getpriority(libc::PRIO_PROCESS, 0);
        libc::setpriority(libc::PRIO_PROCESS, 0, (nice + ENCODER_NICENESS).min(19));
    }
}

/// Removes the temporary files that an earlier run left for this shard's frames
/// (`.bumpmap-<name>.<random>.png.tmp`), and an old one of the manifest. Other
/// shards' temporary files are theirs: they may be writing them right now.
fn remove_stale_temporaries(plan: &Plan, shard: Shard) -> u64 {
    let folders: BTreeSet<PathBuf> = shard
        .indices(plan.len())
        .map(|i| plan.path(&plan.image(i)).parent().map(PathBuf::from).unwrap_or_default())
        .collect();
    let mut stale = Vec::new();
    for folder in &folders {
        let Ok(entries) =
            std::fs::read_dir(if folder.as_os_str().is_empty() { std::path::Path::new(".") } else { folder })
        else {
            continue;
        };
        for entry in entries.flatten() {
            let name = entry.file_name().to_string_lossy().into_owned();
            if let Some(dest) =
                output::temporary_destination(&name).filter(|d| d.to_ascii_lowercase().ends_with(".png"))
            {
                stale.push((folder.join(dest), folder.join(&name)));
            }
        }
    }
    let mut removed = remove_old_manifest_temporaries(plan);
    if stale.is_empty() {
        return removed;
    }
    let mine: HashSet<PathBuf> = shard.indices(plan.len()).map(|i| plan.path(&plan.image(i))).collect();
    for (dest, temp) in stale {
        if mine.contains(&dest) && std::fs::remove_file(&temp).is_ok() {
            log::info!("removed {}, left by an earlier run", temp.display());
            removed += 1;
        }
    }
    removed
}

/// A kill while the manifest was being written leaves its temporary file. Every
/// shard writes the manifest at its start, so only one older than a few minutes is
/// surely nobody's.
fn remove_old_manifest_temporaries(plan: &Plan) -> u64 {
    const OLD: std::time::Duration = std::time::Duration::from_secs(600);
    let folder = if plan.folder().as_os_str().is_empty() { std::path::Path::new(".") } else { plan.folder() };
    let Ok(entries) = std::fs::read_dir(folder) else { return 0 };
    let mut removed = 0;
    for entry in entries.flatten() {
        let name = entry.file_name().to_string_lossy().into_owned();
        let ours = output::temporary_destination(&name).is_some_and(|d| d == manifest::MANIFEST_FILE);
        let old = entry.metadata().and_then(|m| m.modified()).is_ok_and(|t| t.elapsed().is_ok_and(|age| age > OLD));
        if ours && old && std::fs::remove_file(entry.path()).is_ok() {
            log::info!("removed {}, left by an earlier run", entry.path().display());
            removed += 1;
        }
    }
    removed
}

/// The bounded supply of pixel buffers.
struct Pool {
    capacity: usize,
    state: Mutex<PoolState>,
    returned: Condvar,
}

#[derive(Default)]
struct PoolState {
    free: Vec<Vec<u8>>,
    stats: BufferStats,
    in_use: usize,
}

impl Pool {
    fn new(capacity: usize) -> Pool {
        let stats = BufferStats { capacity, ..BufferStats::default() };
        Pool { capacity, state: Mutex::new(PoolState { stats, ..PoolState::default() }), returned: Condvar::new() }
    }

    /// A buffer, waiting while all `capacity` of them are in use.
    fn take(&self) -> Vec<u8> {
        let mut state = self.state.lock().unwrap_or_else(|e| e.into_inner());
        if state.in_use == self.capacity {
            state.stats.waits += 1;
            while state.in_use == self.capacity {
                state = self.returned.wait(state).unwrap_or_else(|e| e.into_inner());
            }
        }
        state.in_use += 1;
        state.stats.peak_in_use = state.stats.peak_in_use.max(state.in_use);
        state.free.pop().unwrap_or_else(|| {
            state.stats.allocated += 1;
            Vec::new()
        })
    }

    fn give(&self, buffer: Vec<u8>) {
        let mut state = self.state.lock().unwrap_or_else(|e| e.into_inner());
        state.free.push(buffer);
        state.in_use -= 1;
        self.returned.notify_one();
    }

    fn stats(&self) -> BufferStats {
        self.state.lock().unwrap_or_else(|e| e.into_inner()).stats
    }
}
