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
use crate::reference::{self, Reference, ReferenceError, ReferenceOptions};
use crate::render::{RenderError, Renderer, RendererOptions, Variant};
use crate::scene::Scene;
use std::sync::atomic::{AtomicBool, Ordering};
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
    /// Frames of `variants` (both in flight at once), as `render` writes them but
    /// unencoded: RGBA with alpha 255, the frames one after the other.
    Raw { scene: Scene, variants: Vec<Variant> },
}

/// GPU work done.
pub enum GpuDone {
    Frame { width: u32, height: u32, rgb: Vec<u8> },
    Pair { surface_local: image::RgbaImage, eye: image::RgbaImage },
    Raw { width: u32, height: u32, rgba: Vec<u8> },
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

/// Set by the worker when it starts a job: from then on its work is done whether
/// or not anyone waits, so a superseded requester may as well take the answer.
pub type Started = Arc<AtomicBool>;

struct Job<W, T> {
    work: W,
    queued: Instant,
    answer: Answer<T>,
    started: Option<Started>,
}

/// A thread that does one kind of work, fed by a [`JobQueue`].
pub struct Worker<W, T> {
    queue: Arc<JobQueue<Job<W, T>>>,
    thread: Mutex<Option<JoinHandle<()>>>,
    name: &'static str,
}

impl<W: Send + 'static, T: Send + 'static> Worker<W, T> {
    /// Starts thread `name`, which runs `body` with the queue: `body` takes jobs
    /// with [`serve_queue`] until the queue is closed.
    fn spawn(name: &'static str, body: impl FnOnce(&JobQueue<Job<W, T>>) + Send + 'static) -> Worker<W, T> {
        let queue: Arc<JobQueue<Job<W, T>>> = Arc::default();
        let thread = {
            let queue = queue.clone();
            std::thread::Builder::new()
                .name(format!("bumpmap-{name}"))
                .spawn(move || body(&queue))
                .unwrap_or_else(|e| panic!("spawn the {name} thread: {e}"))
        };
        Worker { queue, thread: Mutex::new(Some(thread)), name }
    }

    /// Queues `work` for `client` (one job of each client at a time) and waits for
    /// its answer.
    pub async fn run(&self, client: ClientKey, work: W) -> Result<(T, JobTimes), WorkError> {
        self.run_noting(client, work, None).await
    }

    /// [`run`](Self::run), setting `started` when the thread begins the job.
    pub async fn run_noting(
        &self,
        client: ClientKey,
        work: W,
        started: Option<Started>,
    ) -> Result<(T, JobTimes), WorkError> {
        let (answer, done) = oneshot::channel();
        let job = Job { work, queued: Instant::now(), answer, started };
        self.queue.push(client, job).map_err(|_| WorkError::ShuttingDown)?;
        // A dropped sender: the queue was closed before the job ran.
        done.await.unwrap_or(Err(WorkError::ShuttingDown))
    }
}

impl<W, T> Worker<W, T> {
    /// Jobs waiting, in flight, and dropped unstarted (no one waited any more).
    pub fn load(&self) -> (usize, usize, u64) {
        (self.queue.len(), self.queue.in_flight(), self.queue.abandoned())
    }

    /// Drops the waiting jobs (their requesters are answered 503), lets the one in
    /// flight finish, and waits for the thread to end.
    pub fn stop(&self) {
        drop(self.queue.close());
        let thread = self.thread.lock().unwrap_or_else(|e| e.into_inner()).take();
        if let Some(thread) = thread {
            if let Err(panic) = thread.join() {
                log::error!("the {} thread panicked: {}", self.name, crate::jobs::pipeline::panic_message(panic));
            }
        }
    }
}

impl<W, T> Drop for Worker<W, T> {
    fn drop(&mut self) {
        self.stop();
    }
}

/// Takes jobs from `queue` until it is closed, answering each with `work`'s result.
fn serve_queue<W, T>(queue: &JobQueue<Job<W, T>>, mut work: impl FnMut(W) -> Result<T, WorkError>) {
    while let Some(popped) = queue.pop(|job| job.answer.is_closed()) {
        let Job { work: w, queued, answer, started } = popped.job;
        if let Some(started) = started {
            started.store(true, Ordering::Release);
        }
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

/// The render thread.
pub type Gpu = Worker<GpuWork, GpuDone>;

/// Starts the render thread and opens the device on it (fails as [`Renderer::new`]
/// does); the thread keeps the one renderer until it is stopped.
pub fn start_gpu(options: RendererOptions, stats: Arc<Stats>) -> Result<(Gpu, DeviceInfo), RenderError> {
    let (ready, opened) = std::sync::mpsc::channel();
    let gpu = Gpu::spawn("render", move |queue| {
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
        serve_queue(queue, |work| {
            let done = render(&mut renderer, work)?;
            stats.rendered.fetch_add(1, Ordering::Relaxed);
            Ok(done)
        });
        // The renderer is dropped here, on its own thread: device idle, every
        // allocation freed.
    });
    match opened.recv() {
        Ok(Ok(device)) => Ok((gpu, device)),
        Ok(Err(e)) => Err(e),
        Err(_) => panic!("the render thread ended before opening the device"),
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
        GpuWork::Raw { scene, variants } => {
            let (mut width, mut height) = (scene.width, scene.height);
            let mut rgba = Vec::with_capacity(4 * width as usize * height as usize * variants.len());
            renderer.stream(variants.into_iter().map(|v| (&scene, v, ())), |(), pixels| {
                (width, height) = (pixels.width, pixels.height);
                (0..height).for_each(|y| rgba.extend_from_slice(pixels.row(y)));
                Ok::<_, RenderError>(())
            })?;
            // `render` writes RGB: the coverage in alpha is not in its file.
            rgba.iter_mut().skip(3).step_by(4).for_each(|a| *a = 255);
            Ok(GpuDone::Raw { width, height, rgba })
        }
    }
}

/// The exact thread: a scene's reference, one sample a pixel (its (s, t) kept for
/// `/st.bin`).
pub type Exact = Worker<Scene, Reference>;

/// Starts the exact thread, with a pool of `threads` below the render thread's
/// priority for the per-pixel work.
pub fn start_exact(threads: usize, stats: Arc<Stats>) -> Exact {
    Exact::spawn("exact", move |queue| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads.max(1))
            .thread_name(|i| format!("bumpmap-exact-{i}"))
            .start_handler(|_| crate::jobs::pipeline::yield_to_rendering())
            .build()
            .expect("a thread pool");
        serve_queue(queue, |scene: Scene| {
            let done = pool.install(|| reference::render(&scene, &ReferenceOptions::default()))?;
            stats.references.fetch_add(1, Ordering::Relaxed);
            Ok(done)
        });
    })
}
