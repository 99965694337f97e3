//! `bumpmap serve`: a local web server with one long-lived renderer, the page that
//! compares the two conventions live, and the API behind it (`docs/serve.md` is its
//! contract).
//!
//! ```text
//!  connections (hyper, one tokio thread)          render thread          exact thread
//!  checks ─ scene ─ latest-wins ─┬─ JobQueue ───▶ Renderer (warm) ─┐     reference, (s, t)
//!                                └─ JobQueue ─────────────────────────▶  at a lower priority
//!  PNG / metrics on the blocking pool ◀── answers (oneshot) ───────┴──────────┘
//! ```
//!
//! - Every request passes the Host, token and Origin checks (`security`) first; a
//!   body is read only within [`api::MAX_BODY`].
//! - Work is queued per client (`queue`): one job of a client at a time on each
//!   thread, a bounded number waiting overall ([`api::MAX_WAITING`]), and a job
//!   whose requester went away (superseded, disconnected) is skipped.
//! - Results that several requests share (a scene's reference, (s, t) map and
//!   comparison) are computed once and kept for the last few scenes (`cache`).
//! - Files are read only under the root (`files`).
//!
//! Shutdown: [`Server::run`]'s `shutdown` future resolving stops the accept loop,
//! asks every connection to finish the request it is answering, closes the queues
//! (waiting jobs are answered 503), and tears the renderer down on its thread.

mod api;
mod cache;
pub mod files;
pub mod page;
pub mod queue;
pub mod schema;
pub mod security;
mod worker;

pub use api::{MAX_BODY, MAX_WAITING};

use crate::render::{RenderError, RendererOptions};
use crate::scene::{Scene, SceneError};
use api::App;
use files::Root;
use hyper_util::rt::{TokioIo, TokioTimer};
use security::{Hosts, Token};
use std::future::Future;
use std::net::SocketAddr;
use std::path::PathBuf;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;
use std::time::Duration;

/// The default `--max-pixels`: 4096².
pub const DEFAULT_MAX_PIXELS: u64 = 4096 * 4096;

/// The most connections open at once; one more is answered 503 and closed.
pub const MAX_CONNECTIONS: usize = 256;

/// Threads that encode PNGs and measure comparisons.
const BLOCKING_THREADS: usize = 4;

/// How long a client may take to send a request's head.
const HEADER_TIMEOUT: Duration = Duration::from_secs(10);

/// How long shutdown waits for connections to finish what they are answering.
const SHUTDOWN_GRACE: Duration = Duration::from_secs(10);

/// The server's own scene: the text it was read from and the command line's overrides
/// (each request's `set=` come after them).
#[derive(Clone, Debug)]
pub struct ServerScene {
    /// The scene file's text (or the built-in default's).
    pub text: String,
    /// The name messages give it: the path as given, or `built-in default scene`.
    pub origin: String,
    /// The command line's `--set`s.
    pub overrides: Vec<String>,
    /// What compare calls it: the file's stem, or `default`.
    pub name: String,
    /// The file relative to the root, when it is under it.
    pub file: Option<String>,
}

/// How to start a server.
#[derive(Clone, Debug)]
pub struct ServeOptions {
    /// The scene served when a request names none, with its overrides.
    pub scene: ServerScene,
    /// The folder files are read under.
    pub root: PathBuf,
    /// Where to listen; port 0 picks a free one.
    pub bind: SocketAddr,
    /// The largest `width × height` of one request.
    pub max_pixels: u64,
    /// The renderer's device and settings.
    pub renderer: RendererOptions,
}

/// Why a server could not start or run.
#[derive(Debug, thiserror::Error)]
pub enum ServeError {
    /// The server's own scene does not parse.
    #[error(transparent)]
    Scene(#[from] SceneError),
    /// The root folder cannot be opened (it must exist).
    #[error("--root {path}: {message}")]
    Root {
        /// The folder as given.
        path: String,
        /// What went wrong, and that the folder must exist.
        message: String,
    },
    /// The address cannot be bound (or its port read back).
    #[error("cannot listen on {addr}: {message}")]
    Bind {
        /// The address asked for.
        addr: SocketAddr,
        /// The system's error.
        message: String,
    },
    /// The request token could not be drawn from the system's random source (its error).
    #[error("no random token: {0}")]
    Token(String),
    /// The renderer could not be started (no device, …).
    #[error(transparent)]
    Render(#[from] RenderError),
    /// The async runtime could not be built, or the listener handed to it (its error).
    #[error("the server's runtime: {0}")]
    Runtime(String),
}

/// What the server counts (`GET /api/stats`).
#[derive(Debug, Default)]
pub struct Stats {
    /// Requests received.
    pub requests: AtomicU64,
    /// GPU jobs done.
    pub rendered: AtomicU64,
    /// References computed.
    pub references: AtomicU64,
    /// Requests answered 409.
    pub superseded: AtomicU64,
    /// Requests answered 503 because the queue was full.
    pub refused_busy: AtomicU64,
    /// Other refusals (403, 404, 413, 422, …).
    pub refused: AtomicU64,
    /// Connections open now.
    pub connections: AtomicU64,
}

/// A server, bound and with its device open, not yet serving.
pub struct Server {
    app: Arc<App>,
    listener: std::net::TcpListener,
    addr: SocketAddr,
}

impl Server {
    /// Checks the scene, binds the address, opens the device and starts the threads.
    pub fn start(options: ServeOptions) -> Result<Server, ServeError> {
        let s = &options.scene;
        let scene = Scene::parse(&s.text, &s.origin, &s.overrides)?;
        for warning in scene.warnings() {
            log::warn!("{warning}");
        }
        let root = Root::new(&options.root).map_err(|e| ServeError::Root {
            path: options.root.display().to_string(),
            message: format!("{e}: files are read under this folder, which must exist"),
        })?;
        let listener = std::net::TcpListener::bind(options.bind)
            .map_err(|e| ServeError::Bind { addr: options.bind, message: e.to_string() })?;
        let addr =
            listener.local_addr().map_err(|e| ServeError::Bind { addr: options.bind, message: e.to_string() })?;
        let token = Token::generate().map_err(|e| ServeError::Token(e.to_string()))?;
        let stats = Arc::new(Stats::default());
        let (gpu, device) = worker::start_gpu(options.renderer.clone(), stats.clone())?;
        let threads = std::thread::available_parallelism().map_or(2, |n| n.get());
        let exact = worker::start_exact(threads, stats.clone());
        let app =
            App::new(token, Hosts::new(addr), root, options.scene, options.max_pixels, (gpu, device), exact, stats);
        Ok(Server { app: Arc::new(app), listener, addr })
    }

    /// The address it listens on.
    pub fn local_addr(&self) -> SocketAddr {
        self.addr
    }

    /// The page's URL, with the token.
    pub fn url(&self) -> String {
        format!("http://{}/?token={}", self.addr, self.app.token.as_str())
    }

    /// The token every request must carry.
    pub fn token(&self) -> &str {
        self.app.token.as_str()
    }

    /// Serves until `shutdown` resolves, then stops as the module notes say.
    pub fn run(self, shutdown: impl Future<Output = ()>) -> Result<(), ServeError> {
        // The blocking pool encodes PNGs and measures comparisons: a few threads
        // are enough for two cores' worth of rendering, and bound the memory.
        let runtime = tokio::runtime::Builder::new_current_thread()
            .enable_io()
            .enable_time()
            .max_blocking_threads(BLOCKING_THREADS)
            // Kept, not ended when idle and started again: each new thread may take
            // a fresh allocator arena.
            .thread_keep_alive(Duration::from_secs(24 * 3600))
            .build()
            .map_err(|e| ServeError::Runtime(e.to_string()))?;
        let served = runtime.block_on(self.serve(shutdown));
        // Connections still open after the grace period end with the runtime.
        drop(runtime);
        served
    }

    async fn serve(self, shutdown: impl Future<Output = ()>) -> Result<(), ServeError> {
        self.listener.set_nonblocking(true).map_err(|e| ServeError::Runtime(e.to_string()))?;
        let listener =
            tokio::net::TcpListener::from_std(self.listener).map_err(|e| ServeError::Runtime(e.to_string()))?;
        let (stop, stopping) = tokio::sync::watch::channel(false);
        let open = Arc::new(tokio::sync::Semaphore::new(MAX_CONNECTIONS));
        let mut shutdown = std::pin::pin!(shutdown);
        loop {
            let (stream, _) = tokio::select! {
                () = &mut shutdown => break,
                accepted = listener.accept() => match accepted {
                    Ok(accepted) => accepted,
                    Err(e) => {
                        // Out of file descriptors and the like: wait, and go on.
                        log::warn!("accepting a connection: {e}");
                        tokio::time::sleep(Duration::from_millis(50)).await;
                        continue;
                    }
                },
            };
            let Ok(permit) = open.clone().try_acquire_owned() else {
                tokio::spawn(refuse_connection(stream));
                continue;
            };
            let (app, mut stopping) = (self.app.clone(), stopping.clone());
            tokio::spawn(async move {
                app.stats.connections.fetch_add(1, Ordering::Relaxed);
                let _ = stream.set_nodelay(true);
                let service = {
                    let app = app.clone();
                    hyper::service::service_fn(move |request| {
                        let app = app.clone();
                        async move { Ok::<_, std::convert::Infallible>(app.handle(request).await) }
                    })
                };
                let mut builder = hyper::server::conn::http1::Builder::new();
                builder.timer(TokioTimer::new()).header_read_timeout(HEADER_TIMEOUT);
                let connection = builder.serve_connection(TokioIo::new(stream), service);
                let mut connection = std::pin::pin!(connection);
                let stop = async {
                    let _ = stopping.wait_for(|&s| s).await;
                };
                let finished = tokio::select! {
                    _ = connection.as_mut() => true,
                    () = stop => false,
                };
                if !finished {
                    connection.as_mut().graceful_shutdown();
                    let _ = connection.await;
                }
                app.stats.connections.fetch_sub(1, Ordering::Relaxed);
                drop(permit);
            });
        }
        drop(listener);
        let _ = stop.send(true);
        // Waiting jobs are answered 503 now; the frame in flight finishes, and the
        // renderer is torn down on its thread (off this one, which answers).
        let app = self.app.clone();
        let stopped = tokio::task::spawn_blocking(move || {
            app.gpu.stop();
            app.exact.stop();
        });
        if let Err(e) = stopped.await {
            log::error!("stopping the render threads: {e}");
        }
        let all = MAX_CONNECTIONS as u32;
        if tokio::time::timeout(SHUTDOWN_GRACE, open.acquire_many(all)).await.is_err() {
            log::warn!("shutting down: connections still open after {SHUTDOWN_GRACE:?} are closed");
        }
        Ok(())
    }
}

/// Answers a connection beyond [`MAX_CONNECTIONS`] with 503 and closes it.
async fn refuse_connection(mut stream: tokio::net::TcpStream) {
    use tokio::io::AsyncWriteExt as _;
    let body = "too many connections; try again\n";
    let head = format!(
        "HTTP/1.1 503 Service Unavailable\r\nRetry-After: 1\r\nConnection: close\r\nContent-Type: text/plain\r\n\
         Content-Length: {}\r\n\r\n{body}",
        body.len()
    );
    let _ = tokio::time::timeout(Duration::from_secs(1), stream.write_all(head.as_bytes())).await;
}
