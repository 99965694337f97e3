//! The two threads that do the work: the render thread, which owns the one
//! long-lived [`Renderer`] (device, pipelines and frame ring made once, so every
//! frame after the first finds them warm), and the exact thread, which computes
//! references and (s, t) maps at a lower CPU priority, so a render never waits for
//! a reference.
//!
//! Each job carries the sending end of its answer channel. The requester holds the
//! other end; when it goes (its connection closed, or it was superseded), the
//! channel closes, and the job is skipped before it starts.

use super::queue::{ClientKey, JobQueue};
use super::Stats;
use crate::gpu::DeviceInfo;
use crate::reference::{self, Reference, ReferenceError, ReferenceOptions, Tracer};
use crate::render::{RenderError, Renderer, RendererOptions, Variant};
use crate::scene::Scene;
use std::sync::atomic::Ordering;
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::Instant;
use tokio::sync::oneshot;

/// GPU work.
pub enum GpuWork {
    /// One frame, as `bumpmap render` keeps it: packed RGB.
    Frame { scene: Scene, variant: Variant },
    /// Both conventions, RGBA with coverage, as `compare` keeps them.
    Pair { scene: Scene },
}

/// GPU work done.
pub enum GpuDone {
    Frame { width: u32, height: u32, rgb: Vec<u8> },
    Pair { surface_local: image::RgbaImage, eye: image::RgbaImage },
}

/// What a finished job took, in milliseconds.
#[derive(Clone, Copy, Debug, Default)]
pub struct JobTimes {
    /// From being queued to being started.
    pub queue_ms: f64,
    /// The work itself.
    pub work_ms: f64,
}

/// Why a job has no answer.
#[derive(Debug, thiserror::Error)]
pub enum WorkError {
    #[error(transparent)]
    Render(#[from] RenderError),
    #[error(transparent)]
    Reference(#[from] ReferenceError),
    /// The server is stopping: the job was dropped before it ran.
    #[error("the server is shutting down")]
    ShuttingDown,
}

type Answer<T> = oneshot::Sender<Result<(T, JobTimes), WorkError>>;

struct Job<W, T> {
    work: W,
    queued: Instant,
    answer: Answer<T>,
}

/// Runs `work` in `queue`'s next free slot and waits for its answer.
async fn run<W, T>(queue: &JobQueue<Job<W, T>>, client: ClientKey, work: W) -> Result<(T, JobTimes), WorkError> {
    let (answer, done) = oneshot::channel();
    queue.push(client, Job { work, queued: Instant::now(), answer }).map_err(|_| WorkError::ShuttingDown)?;
    // A dropped sender: the queue was closed before the job ran.
    done.await.unwrap_or(Err(WorkError::ShuttingDown))
}

/// Takes jobs from `queue` until it is closed, answering each with `work`'s result.
fn serve_queue<W, T>(queue: &JobQueue<Job<W, T>>, mut work: impl FnMut(W) -> Result<T, WorkError>) {
    while let Some(popped) = queue.pop(|job| job.answer.is_closed()) {
        let Job { work: w, queued, answer } = popped.job;
        let start = Instant::now();
        let result = work(w);
        let times = JobTimes { queue_ms: ms(start - queued), work_ms: ms(start.elapsed()) };
        queue.finish(&popped.client);
        let _ = answer.send(result.map(|t| (t, times)));
    }
}

fn ms(d: std::time::Duration) -> f64 {
    d.as_secs_f64() * 1e3
}

/// The render thread and its queue.
pub struct Gpu {
    queue: Arc<JobQueue<Job<GpuWork, GpuDone>>>,
    thread: Mutex<Option<JoinHandle<()>>>,
    device: DeviceInfo,
}

impl Gpu {
    /// Starts the render thread and opens the device on it; fails as
    /// [`Renderer::new`] does.
    pub fn start(options: RendererOptions, stats: Arc<Stats>) -> Result<Gpu, RenderError> {
        let queue: Arc<JobQueue<Job<GpuWork, GpuDone>>> = Arc::default();
        let (ready, opened) = std::sync::mpsc::channel();
        let thread = {
            let queue = queue.clone();
            std::thread::Builder::new()
                .name("bumpmap-render".into())
                .spawn(move || {
                    let mut renderer = match Renderer::new(&options) {
                        Ok(renderer) => {
                            let _ = ready.send(Ok(renderer.device_info().clone()));
                            renderer
                        }
                        Err(e) => {
                            let _ = ready.send(Err(e));
                            return;
                        }
                    };
                    serve_queue(&queue, |work| {
                        let done = render(&mut renderer, work)?;
                        stats.rendered.fetch_add(1, Ordering::Relaxed);
                        Ok(done)
                    });
                    // The renderer is dropped here, on its own thread: device idle,
                    // every allocation freed.
                })
                .expect("spawn the render thread")
        };
        match opened.recv() {
            Ok(Ok(device)) => Ok(Gpu { queue, thread: Mutex::new(Some(thread)), device }),
            Ok(Err(e)) => {
                let _ = thread.join();
                Err(e)
            }
            Err(_) => {
                let panic = thread.join().err().map(crate::jobs::pipeline::panic_message).unwrap_or_default();
                panic!("the render thread ended before opening the device: {panic}")
            }
        }
    }

    /// The device frames are drawn on.
    pub fn device(&self) -> &DeviceInfo {
        &self.device
    }

    /// Renders `work` for `client` (one job of each client at a time).
    pub async fn run(&self, client: ClientKey, work: GpuWork) -> Result<(GpuDone, JobTimes), WorkError> {
        run(&self.queue, client, work).await
    }

    /// Jobs waiting, in flight, and dropped unstarted (no one waited any more).
    pub fn load(&self) -> (usize, usize, u64) {
        (self.queue.len(), self.queue.in_flight(), self.queue.abandoned())
    }

    /// Drops the waiting jobs, lets the one in flight finish, and waits for the
    /// renderer to be torn down.
    pub fn stop(&self) {
        drop(self.queue.close());
        let thread = self.thread.lock().unwrap_or_else(|e| e.into_inner()).take();
        if let Some(thread) = thread {
            if let Err(panic) = thread.join() {
                log::error!("the render thread panicked: {}", crate::jobs::pipeline::panic_message(panic));
            }
        }
    }
}

impl Drop for Gpu {
    fn drop(&mut self) {
        self.stop();
    }
}

fn render(renderer: &mut Renderer, work: GpuWork) -> Result<GpuDone, WorkError> {
    match work {
        GpuWork::Frame { scene, variant } => {
            let ticket = renderer.submit(&scene, variant)?;
            let pixels = renderer.wait(ticket)?;
            let mut rgb = Vec::with_capacity(pixels.width as usize * pixels.height as usize * 3);
            for y in 0..pixels.height {
                crate::png_io::push_rgb(pixels.row(y), &mut rgb);
            }
            Ok(GpuDone::Frame { width: pixels.width, height: pixels.height, rgb })
        }
        GpuWork::Pair { scene } => {
            let mut images = Vec::with_capacity(2);
            let frames = [Variant::SURFACE_LOCAL, Variant::EYE].map(|v| (&scene, v, ()));
            renderer.stream(frames, |(), pixels| {
                images.push(pixels.to_image());
                Ok::<_, RenderError>(())
            })?;
            let eye = images.pop().expect("two frames");
            let surface_local = images.pop().expect("two frames");
            Ok(GpuDone::Pair { surface_local, eye })
        }
    }
}

/// Work for the exact thread.
pub enum ExactWork {
    Reference(Scene),
    SurfaceParams(Scene),
}

/// Exact work done.
pub enum ExactDone {
    Reference(Reference),
    /// `width × height` pairs `(s, t)`, row 0 first; NaN where the pixel centre misses.
    SurfaceParams(Vec<[f32; 2]>),
}

/// The exact thread and its queue.
pub struct Exact {
    queue: Arc<JobQueue<Job<ExactWork, ExactDone>>>,
    thread: Mutex<Option<JoinHandle<()>>>,
}

impl Exact {
    /// Starts the exact thread, with a pool of `threads` below the render thread's
    /// priority for the per-pixel work.
    pub fn start(threads: usize, stats: Arc<Stats>) -> Exact {
        let queue: Arc<JobQueue<Job<ExactWork, ExactDone>>> = Arc::default();
        let thread = {
            let queue = queue.clone();
            std::thread::Builder::new()
                .name("bumpmap-exact".into())
                .spawn(move || {
                    let pool = rayon::ThreadPoolBuilder::new()
                        .num_threads(threads.max(1))
                        .thread_name(|i| format!("bumpmap-exact-{i}"))
                        .start_handler(|_| crate::jobs::pipeline::yield_to_rendering())
                        .build()
                        .expect("a thread pool");
                    serve_queue(&queue, |work| {
                        let done = pool.install(|| exact(work))?;
                        if matches!(done, ExactDone::Reference(_)) {
                            stats.references.fetch_add(1, Ordering::Relaxed);
                        }
                        Ok(done)
                    });
                })
                .expect("spawn the exact thread")
        };
        Exact { queue, thread: Mutex::new(Some(thread)) }
    }

    /// Computes `work` (requests of one client one at a time, as on the GPU).
    pub async fn run(&self, client: ClientKey, work: ExactWork) -> Result<(ExactDone, JobTimes), WorkError> {
        run(&self.queue, client, work).await
    }

    /// Jobs waiting, in flight, and dropped unstarted (no one waited any more).
    pub fn load(&self) -> (usize, usize, u64) {
        (self.queue.len(), self.queue.in_flight(), self.queue.abandoned())
    }

    /// Drops the waiting jobs and waits for the one in flight.
    pub fn stop(&self) {
        drop(self.queue.close());
        let thread = self.thread.lock().unwrap_or_else(|e| e.into_inner()).take();
        if let Some(thread) = thread {
            if let Err(panic) = thread.join() {
                log::error!("the exact thread panicked: {}", crate::jobs::pipeline::panic_message(panic));
            }
        }
    }
}

impl Drop for Exact {
    fn drop(&mut self) {
        self.stop();
    }
}

fn exact(work: ExactWork) -> Result<ExactDone, WorkError> {
    use rayon::prelude::*;
    match work {
        ExactWork::Reference(scene) => {
            Ok(ExactDone::Reference(reference::render(&scene, &ReferenceOptions::default())?))
        }
        ExactWork::SurfaceParams(scene) => {
            let tracer = Tracer::new(&scene)?;
            let width = scene.width as usize;
            let mut st = vec![[f32::NAN; 2]; width * scene.height as usize];
            st.par_chunks_mut(width.max(1)).enumerate().for_each(|(row, line)| {
                for (col, out) in line.iter_mut().enumerate() {
                    if let Some(hit) = tracer.hit(&tracer.camera().pixel_ray(col as u32, row as u32)) {
                        *out = [hit.st.x as f32, hit.st.y as f32];
                    }
                }
            });
            Ok(ExactDone::SurfaceParams(st))
        }
    }
}
