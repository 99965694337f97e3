//! Running a job: the shard's frames rendered with several in flight on the device,
//! PNG-encoded and written on worker threads while the next ones render.
//!
//! ```text
//!  render thread                             encode threads (N, lower priority)
//!  ring of frames in flight ──RGB pixels──▶  bounded queue ──▶ PNG + record, temp + rename
//!        ▲                                                     │
//!        └────────── free buffers (at most 2·N) ◀──────────────┘
//! ```
//!
//! Memory is bounded by the ring (frames in flight, on the device) and the buffers:
//! the render thread copies each finished frame, as RGB (its alpha is only
//! coverage), into a buffer, making a new one only while fewer than 2·N exist, and
//! otherwise waits for one to come back, however many frames the job has. The
//! queues are channels (crossbeam's, bounded and multi-consumer) and neither side
//! holds the other's ends: if the encoders die, the render thread's next send or
//! wait for a buffer fails and the job ends with an error saying why, instead of
//! waiting forever; if the render thread goes, the encoders' queue closes. Frames
//! land in any order; their names come from the plan, so they are the same whoever
//! renders them. The encode threads run at a lower priority than rendering, which is
//! the critical path (see `yield_to_rendering`). A stop request (a signal) ends the
//! rendering after the frame at hand; the frames already rendered are still
//! encoded and written.

use super::manifest::{self, FrameState};
use super::plan::Plan;
use super::progress::Progress;
use super::shard::Shard;
use super::JobError;
use crate::output::{self, OutputError};
use crate::png_io::{self, ColorType, Pixels, PngOptions, Record};
use crate::render::{covered_pixels, RenderError, Renderer, RendererOptions, Variant};
use crate::scene::SceneIdentity;
use crossbeam_channel::{Receiver, Sender, TryRecvError};
use rayon::prelude::*;
use std::collections::{BTreeSet, HashSet};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

/// How to run a job.
#[derive(Clone, Debug)]
pub struct RunOptions {
    /// The device, validation and frames in flight.
    pub renderer: RendererOptions,
    /// PNG encoding threads (at least 1).
    pub encode_threads: usize,
    /// PNG compression and whether each file is fsynced.
    pub png: PngOptions,
    /// Which part of the job this process renders ([`Shard::WHOLE`]: all of it).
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
    /// The shard this run rendered, when the job was split (`None`: the whole job).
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
    /// How the pixel buffers between rendering and encoding were used.
    pub buffers: BufferStats,
}

impl JobReport {
    /// The final line: frames, time, frames per second.
    pub fn summary(&self) -> String {
        // The rate the progress lines give: frames over the time since the device was
        // ready; the setup before is said apart.
        let rate = super::progress::rate(self.written, std::time::Duration::from_secs_f64(self.render_seconds));
        let setup = (self.seconds - self.render_seconds).max(0.0);
        let mut line = format!(
            "{} frames in {:.2} s, {} frames/s after {setup:.2} s of setup",
            self.written,
            self.seconds,
            super::progress::rate_text(rate)
        );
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
            .map(|i| {
                let image = plan.image(i);
                let scene = plan.scene(&image);
                (i, manifest::frame_state(&plan.path(&image), &scene, &SceneIdentity::of(&scene).hex()))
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
        // A resumable job's folder holds its manifest from the start: one removed
        // while the job runs must stop it (write_frame would recreate it, without
        // the frames before and the manifest, and the job would end as if whole).
        let resume = options.resume;
        let write = move |plan: &Plan, png: &PngOptions, task: &Task| {
            if resume {
                check_folder(plan, task)?;
            }
            // Removed between the check and the write: the write fails, and the
            // folder's absence is what to say.
            write_frame(plan, png, task).map_err(|e| if resume { check_folder(plan, task).err().unwrap_or(e) } else { e })
        };
        render(plan, options, &todo, progress, stop, &mut report, &write)?;
    }
    progress.finish();
    report.seconds = started.elapsed().as_secs_f64();
    Ok(report)
}

/// Why the render loop ended early.
enum Halt {
    Render(RenderError),
    Output(OutputError),
    /// Every encode thread is gone: nothing takes frames or gives buffers back.
    EncodersGone,
    Stopped,
}

impl From<RenderError> for Halt {
    fn from(e: RenderError) -> Self {
        Halt::Render(e)
    }
}

/// A finished frame on its way to an encoder, as packed RGB with its record.
struct Task {
    index: u64,
    record: Record,
    width: u32,
    height: u32,
    pixels: Vec<u8>,
}

/// How an encode thread writes a frame: [`write_frame`] in every run. The tests
/// pass one that fails or dies, to see the pipeline's error paths.
type WriteFrame = dyn Fn(&Plan, &PngOptions, &Task) -> Result<(), OutputError> + Sync;

/// Errors if the job's folder is gone: writing a frame creates missing folders
/// (patterns have subfolders), so a folder removed while the job runs would come
/// back without the frames and the manifest it held.
fn check_folder(plan: &Plan, task: &Task) -> Result<(), OutputError> {
    let folder = plan.folder();
    if folder.as_os_str().is_empty() || folder.is_dir() {
        return Ok(());
    }
    Err(OutputError {
        path: plan.path(&plan.image(task.index)),
        message: format!(
            "the output folder {} was removed while the job ran; rerun the command to render it again",
            folder.display()
        ),
    })
}

/// A frame's PNG, with its record, written atomically under its plan name.
fn write_frame(plan: &Plan, png: &PngOptions, task: &Task) -> Result<(), OutputError> {
    let path = plan.path(&plan.image(task.index));
    let pixels = Pixels { width: task.width, height: task.height, color: ColorType::Rgb, bytes: &task.pixels };
    png_io::write_png(&path, &pixels, png, &task.record)
}

fn render(
    plan: &Plan,
    options: &RunOptions,
    todo: &[u64],
    progress: &mut Progress,
    stop: &(dyn Fn() -> bool + Sync),
    report: &mut JobReport,
    write: &WriteFrame,
) -> Result<(), JobError> {
    let mut renderer = Renderer::new(&options.renderer)?;
    // The rate counts from here: the device is set up.
    progress.start(report.shard_images, report.present);
    let ready = Instant::now();
    let threads = options.encode_threads.max(1);
    let (mut frames, encoders) = channels(2 * threads);
    // Only when rendering goes on while frames are encoded does it need the priority;
    // a frame or two (a one-off render) is encoded with nothing left to render.
    let yield_cpu = todo.len() > frames.stats.capacity;
    let abort = AtomicBool::new(false);
    let outcome = std::thread::scope(|s| {
        let handles: Vec<_> = (0..threads)
            .map(|_| {
                let (end, abort) = (encoders.clone(), &abort);
                s.spawn(move || {
                    if yield_cpu {
                        yield_to_rendering();
                    }
                    encode(plan, &options.png, write, abort, end)
                })
            })
            .collect();
        drop(encoders);
        let streamed = stream_frames(&mut renderer, plan, todo, &mut frames, report, progress, stop);
        // Frames already rendered are good, also when a later one failed on the
        // device or a signal stopped the run: the encoders finish them. A failed
        // write stops the rest, which would most likely fail the same way.
        if matches!(streamed, Err(Halt::Output(_))) {
            abort.store(true, Ordering::SeqCst);
        }
        let write_error = frames.finish(report, progress);
        // Join every one (a panic left unjoined would end the scope in a panic).
        let panics: Vec<String> = handles.into_iter().filter_map(|h| h.join().err()).map(panic_message).collect();
        let died = panics.into_iter().next();
        outcome(streamed, died, write_error)
    });
    report.render_seconds = ready.elapsed().as_secs_f64();
    report.stopped = outcome?;
    Ok(())
}

/// Renders the frames of `todo` and hands each to the encoders, counting the
/// frames they finish meanwhile. Ends early on the first failed write, when the
/// encoders are gone, or on a stop request.
fn stream_frames(
    renderer: &mut Renderer,
    plan: &Plan,
    todo: &[u64],
    end: &mut RenderEnd,
    report: &mut JobReport,
    progress: &mut Progress,
    stop: &(dyn Fn() -> bool + Sync),
) -> Result<(), Halt> {
    // Each frame goes in with its index and record, and comes back with them.
    let device_record = Record::of_device(renderer.device_info());
    let frames = todo.iter().map(|&i| {
        let image = plan.image(i);
        let scene = plan.scene(&image);
        let record = Record { scene_sha256: Some(SceneIdentity::of(&scene).hex()), ..device_record.clone() };
        (scene, Variant::Convention(image.convention), (i, record))
    });
    let mut first = true;
    renderer.stream(frames, |(index, record), pixels| -> Result<(), Halt> {
        if std::mem::take(&mut first) && covered_pixels(&pixels) == 0 {
            log::warn!(
                "the surface covers no pixel of the image: it renders as background only (check camera and model)"
            );
        }
        let mut buffer = end.buffer().ok_or(Halt::EncodersGone)?;
        buffer.clear();
        for y in 0..pixels.height {
            png_io::push_rgb(pixels.row(y), &mut buffer);
        }
        let task = Task { index, record, width: pixels.width, height: pixels.height, pixels: buffer };
        end.tasks.send(task).map_err(|_| Halt::EncodersGone)?;
        end.land_finished(report, progress).map_err(Halt::Output)?;
        if stop() {
            return Err(Halt::Stopped);
        }
        Ok(())
    })
}

/// What the run comes to: the error that explains it, or whether a stop request
/// ended it early (`Ok(true)`).
fn outcome(
    streamed: Result<(), Halt>,
    died: Option<String>,
    write_error: Option<OutputError>,
) -> Result<bool, JobError> {
    match (streamed, died, write_error) {
        // The device failing explains whatever followed.
        (Err(Halt::Render(e)), _, _) => Err(e.into()),
        // A dead encoder lost the frame it held; what ended the stream was that.
        (_, Some(why), _) => Err(JobError::Encoder(why)),
        // A failed frame outranks a stop request: the error is what the user must see.
        (Err(Halt::Output(e)), None, _) | (_, None, Some(e)) => Err(e.into()),
        (Err(Halt::EncodersGone), None, None) => {
            Err(JobError::Encoder("every encode thread ended before the frames were written".into()))
        }
        (Err(Halt::Stopped), None, None) => Ok(true),
        (Ok(()), None, None) => Ok(false),
    }
}

/// What a thread's panic said.
pub(crate) fn panic_message(payload: Box<dyn std::any::Any + Send>) -> String {
    match payload.downcast::<String>() {
        Ok(text) => *text,
        Err(payload) => payload.downcast_ref::<&str>().map_or("(no message)", |text| text).to_string(),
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

/// The render thread's ends of the channels between it and the encoders: the
/// bounded queue of tasks, the free buffers coming back, and each frame's result.
/// Neither side holds the other's ends, so when the encoders are gone, sending a
/// task or waiting for a buffer is an error instead of a wait forever; when this
/// side is gone, the encoders' queue closes and they stop.
struct RenderEnd {
    tasks: Sender<Task>,
    free: Receiver<Vec<u8>>,
    done: Receiver<Result<(), OutputError>>,
    stats: BufferStats,
}

/// An encode thread's ends of the same channels (each thread has its clone).
#[derive(Clone)]
struct EncoderEnd {
    tasks: Receiver<Task>,
    free: Sender<Vec<u8>>,
    done: Sender<Result<(), OutputError>>,
}

/// The channels for at most `capacity` pixel buffers. No more exist: the render
/// thread makes a new one only while fewer than `capacity` do, so neither bounded
/// queue ever holds more than that.
fn channels(capacity: usize) -> (RenderEnd, EncoderEnd) {
    let (task_tx, task_rx) = crossbeam_channel::bounded(capacity);
    let (free_tx, free_rx) = crossbeam_channel::bounded(capacity);
    let (done_tx, done_rx) = crossbeam_channel::unbounded();
    let stats = BufferStats { capacity, ..BufferStats::default() };
    (
        RenderEnd { tasks: task_tx, free: free_rx, done: done_rx, stats },
        EncoderEnd { tasks: task_rx, free: free_tx, done: done_tx },
    )
}

impl RenderEnd {
    /// A pixel buffer: one given back, a new one while fewer than `capacity` exist,
    /// or else the next one an encoder gives back. `None` once the encoders are gone.
    fn buffer(&mut self) -> Option<Vec<u8>> {
        let stats = &mut self.stats;
        let buffer = match self.free.try_recv() {
            Ok(buffer) => buffer,
            Err(TryRecvError::Empty) if stats.allocated < stats.capacity => {
                stats.allocated += 1;
                Vec::new()
            }
            Err(TryRecvError::Empty) => {
                stats.waits += 1;
                self.free.recv().ok()?
            }
            Err(TryRecvError::Disconnected) => return None,
        };
        stats.peak_in_use = stats.peak_in_use.max(stats.allocated - self.free.len());
        Some(buffer)
    }

    /// Counts the frames the encoders finished so far; the first failed write among
    /// them is the error.
    fn land_finished(&self, report: &mut JobReport, progress: &mut Progress) -> Result<(), OutputError> {
        let mut error = None;
        while let Ok(result) = self.done.try_recv() {
            land(result, report, progress, &mut error);
        }
        error.map_or(Ok(()), Err)
    }

    /// Closes the queue and counts the frames the encoders finish until they have
    /// all stopped; returns the first failed write among them.
    fn finish(self, report: &mut JobReport, progress: &mut Progress) -> Option<OutputError> {
        drop(self.tasks);
        let mut error = None;
        for result in self.done {
            land(result, report, progress, &mut error);
        }
        report.buffers = self.stats;
        error
    }
}

/// An encode thread: writes the frames off the queue until it closes, giving each
/// buffer back. After `abort` (a write failed) it only gives the buffers back.
fn encode(plan: &Plan, png: &PngOptions, write: &WriteFrame, abort: &AtomicBool, end: EncoderEnd) {
    for task in end.tasks.iter() {
        let result = (!abort.load(Ordering::SeqCst)).then(|| write(plan, png, &task));
        // Back first: the render thread may be waiting for it. Nobody to give it to
        // means the render thread is gone; the buffer is dropped.
        let _ = end.free.send(task.pixels);
        if result.is_some_and(|result| end.done.send(result).is_err()) {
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
pub(crate) fn yield_to_rendering() {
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
/// shard writes the manifest at its start, so only one older than a few minutes
/// ([`output::STALE_AFTER`]) is surely nobody's.
fn remove_old_manifest_temporaries(plan: &Plan) -> u64 {
    let folder = if plan.folder().as_os_str().is_empty() { std::path::Path::new(".") } else { plan.folder() };
    let Ok(entries) = std::fs::read_dir(folder) else { return 0 };
    let mut removed = 0;
    for entry in entries.flatten() {
        let name = entry.file_name().to_string_lossy().into_owned();
        let ours = output::temporary_destination(&name).is_some_and(|d| d == manifest::MANIFEST_FILE);
        let old = entry.metadata().is_ok_and(|m| output::left_long_ago(&m));
        if ours && old && std::fs::remove_file(entry.path()).is_ok() {
            log::info!("removed {}, left by an earlier run", entry.path().display());
            removed += 1;
        }
    }
    removed
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::jobs::{Animation, Destination, JobSpec};
    use crate::scene::Scene;
    use std::path::Path;
    use std::time::Duration;

    const FRAMES: u32 = 24;

    fn plan(folder: &Path) -> Plan {
        let sixteen = ["width=16".to_string(), "height=16".to_string()];
        let scene = Scene::parse(crate::scene::DEFAULT_SCENE_TOML, "default", &sixteen).unwrap();
        Plan::new(&JobSpec {
            scene,
            stem: "f".into(),
            set: Vec::new(),
            grid: Default::default(),
            conventions: None,
            animation: Some(Animation { frames: FRAMES, fps: 24.0, start: 0 }),
            destination: Destination::Folder { folder: folder.to_path_buf(), pattern: None },
            shards: None,
            origin: "test".into(),
        })
        .unwrap()
    }

    /// Renders every frame with `threads` encoders writing through `write`, on a
    /// thread of its own: a run that hangs fails the test after a minute instead of
    /// hanging it. Returns the result, the report and the PNGs written.
    fn render_bounded(
        threads: usize,
        write: fn(&Plan, &PngOptions, &Task) -> Result<(), OutputError>,
    ) -> (Result<(), JobError>, JobReport, Vec<String>) {
        let dir = tempfile::tempdir().unwrap();
        let folder = dir.path().to_path_buf();
        let (tx, rx) = std::sync::mpsc::channel();
        std::thread::spawn(move || {
            let plan = plan(&folder);
            let options = RunOptions {
                renderer: RendererOptions::default(),
                encode_threads: threads,
                png: PngOptions::default(),
                shard: Shard::WHOLE,
                resume: false,
                force: false,
            };
            let todo: Vec<u64> = (0..plan.len()).collect();
            let mut report = JobReport::default();
            let result = render(&plan, &options, &todo, &mut Progress::quiet(), &|| false, &mut report, &write);
            let _ = tx.send((result, report));
        });
        let (result, report) = rx.recv_timeout(Duration::from_secs(60)).expect("the job hung");
        let mut files: Vec<String> =
            std::fs::read_dir(dir.path()).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into()).collect();
        files.sort();
        for f in &files {
            assert!(f.ends_with(".png"), "{f}: no temporary file is left");
            image::open(dir.path().join(f)).unwrap_or_else(|e| panic!("{f} is a complete PNG: {e}"));
        }
        (result, report, files)
    }

    /// Writes every frame but the sixth, whose encoder panics.
    fn dies_at_frame_5(plan: &Plan, png: &PngOptions, task: &Task) -> Result<(), OutputError> {
        if task.index == 5 {
            panic!("injected encoder failure at frame 5");
        }
        write_frame(plan, png, task)
    }

    #[test]
    fn an_encoder_that_dies_ends_the_job_with_an_error_saying_so_not_a_hang() {
        // One encoder: once it is dead nothing takes frames or gives buffers back,
        // and the render thread stops with the five frames before it written.
        let (result, report, files) = render_bounded(1, dies_at_frame_5);
        let e = result.unwrap_err();
        assert!(matches!(e, JobError::Encoder(_)), "{e:?}");
        assert_eq!(e.to_string(), "a PNG encode thread died: injected encoder failure at frame 5");
        assert_eq!(report.written, 5);
        assert_eq!(files, (0..5).map(|n| format!("f-surface-local-{n:04}.png")).collect::<Vec<_>>());
        // Two: the other one writes every other frame, and the job still fails,
        // since frame 5 is missing.
        let (result, report, files) = render_bounded(2, dies_at_frame_5);
        assert_eq!(result.unwrap_err().to_string(), "a PNG encode thread died: injected encoder failure at frame 5");
        assert_eq!((report.written, files.len()), (u64::from(FRAMES) - 1, FRAMES as usize - 1));
        assert!(!files.contains(&"f-surface-local-0005.png".to_string()), "{files:?}");
    }

    #[test]
    fn a_failed_write_ends_the_job_with_that_error() {
        fn fails_at_frame_5(plan: &Plan, png: &PngOptions, task: &Task) -> Result<(), OutputError> {
            if task.index == 5 {
                return Err(OutputError { path: "f-5.png".into(), message: "injected: no space left".into() });
            }
            write_frame(plan, png, task)
        }
        let (result, report, files) = render_bounded(1, fails_at_frame_5);
        assert_eq!(result.unwrap_err().to_string(), "cannot write f-5.png: injected: no space left");
        // The frames before it are written, and the job stops early: once the render
        // thread sees the error the encoder drops what is queued, so at most the
        // frames already queued and the one in hand (two buffers' worth, and one)
        // are written after it.
        let written = report.written;
        assert!((5..=8).contains(&written), "{written} written");
        let expected: Vec<String> =
            (0..=written).filter(|&n| n != 5).map(|n| format!("f-surface-local-{n:04}.png")).collect();
        assert_eq!(files, expected);
    }
}
