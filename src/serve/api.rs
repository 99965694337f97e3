//! The requests: the checks every one passes (`security`), the scene it describes,
//! and each endpoint's answer, as `docs/serve.md` specifies them.

use super::cache::Cache;
use super::files::{FileError, Root};
use super::queue::{ClientKey, Clients};
use super::security::{Hosts, Token};
use super::worker::{Exact, Gpu, GpuDone, GpuWork, Started, WorkError};
use super::{page, schema, ServerScene, Stats};
use crate::compare::{self, CompareError, Comparison, DeviceSummary, PairKind, References, Rendered, Timings};
use crate::gpu::DeviceInfo;
use crate::png_io::{self, ColorType, Pixels, Record};
use crate::reference::Reference;
use crate::render::Variant;
use crate::report::heatmap;
use crate::scene::{Convention, Scene, SceneError, SceneIdentity};
use bytes::Bytes;
use http_body_util::{BodyExt as _, Full, Limited};
use hyper::body::Incoming;
use hyper::header::{self, HeaderName, HeaderValue};
use hyper::{Method, Request, Response, StatusCode};
use std::fmt::Write as _;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;
use std::time::Instant;
use tokio::sync::Semaphore;

/// The largest request body: 1 MiB.
pub const MAX_BODY: usize = 1 << 20;

/// How many requests may wait for the GPU or the reference at once.
pub const MAX_WAITING: usize = 64;

pub type Body = Full<Bytes>;

/// Everything a request may use.
pub(crate) struct App {
    pub token: Token,
    pub hosts: Hosts,
    pub root: Root,
    pub scene: ServerScene,
    pub max_pixels: u64,
    pub gpu: Gpu,
    pub exact: Exact,
    pub record: Record,
    pub device: DeviceSummary,
    pub references: Cache<Timed<Reference>>,
    pub comparisons: Cache<Compared>,
    pub clients: Clients,
    pub permits: Arc<Semaphore>,
    pub stats: Arc<Stats>,
    anonymous: AtomicU64,
}

/// A value and how long computing it took.
pub(crate) struct Timed<V> {
    value: V,
    ms: f64,
}

/// A comparison, and whether its reference was known before it.
pub(crate) struct Compared {
    comparison: Comparison,
    reference_cached: bool,
}

/// Why a request is not answered with what it asked for.
#[derive(Debug)]
pub(crate) enum ApiError {
    Forbidden(String),
    NotFound(String),
    Method(&'static str),
    BadRequest(String),
    TooLarge,
    Scene(SceneError),
    Superseded(u64),
    Busy,
    ShuttingDown,
    Internal(String),
}

impl From<WorkError> for ApiError {
    fn from(e: WorkError) -> Self {
        match e {
            WorkError::ShuttingDown => ApiError::ShuttingDown,
            WorkError::Render(crate::render::RenderError::Scene(e)) => ApiError::Scene(e),
            other => ApiError::Internal(other.to_string()),
        }
    }
}

impl From<CompareError> for ApiError {
    fn from(e: CompareError) -> Self {
        match e {
            CompareError::Render(e) => WorkError::Render(e).into(),
            other => ApiError::Internal(other.to_string()),
        }
    }
}

impl From<FileError> for ApiError {
    fn from(e: FileError) -> Self {
        match e {
            FileError::Refused { .. } => ApiError::Forbidden(e.to_string()),
            FileError::NotFound { .. } => ApiError::NotFound(e.to_string()),
        }
    }
}

/// A header value as the text it can carry: percent-encoded.
fn header_text(text: &str) -> HeaderValue {
    HeaderValue::from_str(&urlencoding::encode(text)).expect("percent-encoded text is a header value")
}

impl ApiError {
    fn response(self) -> Response<Body> {
        let text = |status, message: String| plain(status, message);
        match self {
            ApiError::Forbidden(m) => text(StatusCode::FORBIDDEN, m),
            ApiError::NotFound(m) => text(StatusCode::NOT_FOUND, m),
            ApiError::Method(allow) => {
                let mut r =
                    text(StatusCode::METHOD_NOT_ALLOWED, format!("method not allowed: this path takes {allow}"));
                r.headers_mut().insert(header::ALLOW, HeaderValue::from_static(allow));
                r
            }
            ApiError::BadRequest(m) => text(StatusCode::BAD_REQUEST, m),
            ApiError::TooLarge => {
                text(StatusCode::PAYLOAD_TOO_LARGE, format!("the request body is over the limit of {MAX_BODY} bytes"))
            }
            ApiError::Scene(e) => {
                let (key, at) = match &e {
                    SceneError::Key { at, key, .. } => (Some(key.clone()), at.clone()),
                    SceneError::Missing { origin, key, .. } => (Some(key.clone()), origin.clone()),
                    SceneError::Override { arg, .. } => {
                        (arg.split_once('=').map(|(k, _)| k.trim().to_string()), format!("--set {arg}"))
                    }
                    SceneError::Syntax { origin, line, column, .. } => (None, format!("{origin}:{line}:{column}")),
                    SceneError::Io { path, .. } => (None, path.clone()),
                };
                let mut r = text(StatusCode::UNPROCESSABLE_ENTITY, e.to_string());
                if let Some(key) = key {
                    r.headers_mut().insert(HeaderName::from_static("x-bumpmap-key"), header_text(&key));
                }
                r.headers_mut().insert(HeaderName::from_static("x-bumpmap-at"), header_text(&at));
                r
            }
            ApiError::Superseded(seq) => text(StatusCode::CONFLICT, format!("superseded by seq {seq}")),
            ApiError::Busy => {
                let mut r = text(
                    StatusCode::SERVICE_UNAVAILABLE,
                    format!("busy: {MAX_WAITING} requests are waiting already; try again"),
                );
                r.headers_mut().insert(header::RETRY_AFTER, HeaderValue::from_static("1"));
                r
            }
            ApiError::ShuttingDown => text(StatusCode::SERVICE_UNAVAILABLE, "the server is shutting down".into()),
            ApiError::Internal(m) => text(StatusCode::INTERNAL_SERVER_ERROR, m),
        }
    }
}

type Result<T> = std::result::Result<T, ApiError>;

/// A response with the headers every answer has.
fn response(status: StatusCode, content_type: &'static str, body: impl Into<Bytes>) -> Response<Body> {
    let mut r = Response::new(Full::new(body.into()));
    *r.status_mut() = status;
    let h = r.headers_mut();
    h.insert(header::CONTENT_TYPE, HeaderValue::from_static(content_type));
    h.insert(header::CACHE_CONTROL, HeaderValue::from_static("no-store"));
    h.insert(header::X_CONTENT_TYPE_OPTIONS, HeaderValue::from_static("nosniff"));
    h.insert(header::X_FRAME_OPTIONS, HeaderValue::from_static("DENY"));
    r
}

fn plain(status: StatusCode, message: String) -> Response<Body> {
    response(status, "text/plain; charset=utf-8", message + "\n")
}

fn json(value: &serde_json::Value) -> Response<Body> {
    let text = serde_json::to_string_pretty(value).expect("plain data") + "\n";
    response(StatusCode::OK, "application/json", text)
}

/// The query string's parameters, decoded, in order.
struct Query(Vec<(String, String)>);

impl Query {
    fn parse(query: Option<&str>) -> Result<Query> {
        let mut pairs = Vec::new();
        for part in query.unwrap_or("").split('&').filter(|p| !p.is_empty()) {
            let (k, v) = part.split_once('=').unwrap_or((part, ""));
            let decode = |s: &str| {
                urlencoding::decode(&s.replace('+', " "))
                    .map(|d| d.into_owned())
                    .map_err(|_| ApiError::BadRequest(format!("{part}: not UTF-8 once percent-decoded")))
            };
            pairs.push((decode(k)?, decode(v)?));
        }
        Ok(Query(pairs))
    }

    /// Refuses a parameter that `path` does not take (a typo is not ignored).
    fn check(&self, path: &str) -> Result<()> {
        let takes: &[&str] = match path {
            "/render.png" | "/render.rgba" => &["token", "file", "set", "client", "seq", "convention"],
            "/heatmap.png" => &["token", "file", "set", "client", "seq", "pair"],
            "/reference.png" | "/metrics.json" | "/st.bin" => &["token", "file", "set", "client", "seq"],
            "/api/scene" => &["token", "file", "set"],
            _ => &["token"],
        };
        match self.0.iter().find(|(k, _)| !takes.contains(&k.as_str())) {
            Some((k, _)) => {
                Err(ApiError::BadRequest(format!("{k}: {path} takes no such parameter; it takes {}", takes.join(", "))))
            }
            None => Ok(()),
        }
    }

    fn get(&self, key: &str) -> Option<&str> {
        self.0.iter().find(|(k, _)| k == key).map(|(_, v)| v.as_str())
    }

    fn all<'a>(&'a self, key: &'a str) -> impl Iterator<Item = &'a str> {
        self.0.iter().filter(move |(k, _)| k == key).map(|(_, v)| v.as_str())
    }
}

/// The scene a request describes, and what compare would call it.
struct RequestScene {
    scene: Scene,
    name: String,
    file: Option<String>,
    /// Every `--set` applied to the base, in order: the server's own, then the request's.
    sets: Vec<String>,
}

/// `Server-Timing`, entry by entry.
#[derive(Default)]
struct ServerTiming(String);

impl ServerTiming {
    fn add(&mut self, name: &str, ms: f64) -> &mut Self {
        let sep = if self.0.is_empty() { "" } else { ", " };
        let _ = write!(self.0, "{sep}{name};dur={ms:.2}");
        self
    }

    fn cached(&mut self, name: &str) -> &mut Self {
        let sep = if self.0.is_empty() { "" } else { ", " };
        let _ = write!(self.0, "{sep}{name};dur=0;desc=\"cached\"");
        self
    }

    /// `name`'s entry: cached, or the milliseconds it took.
    fn took(&mut self, name: &str, cached: bool, ms: f64) -> &mut Self {
        if cached {
            self.cached(name)
        } else {
            self.add(name, ms)
        }
    }

    fn finish(mut self, start: Instant, mut r: Response<Body>) -> Response<Body> {
        self.add("total", start.elapsed().as_secs_f64() * 1e3);
        r.headers_mut()
            .insert(HeaderName::from_static("server-timing"), HeaderValue::from_str(&self.0).expect("ASCII"));
        r
    }
}

/// The resources that compute something for a scene.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Endpoint {
    Render,
    Raw,
    Reference,
    Metrics,
    Heatmap,
    SurfaceParams,
}

impl App {
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        token: Token,
        hosts: Hosts,
        root: Root,
        scene: ServerScene,
        max_pixels: u64,
        (gpu, device): (Gpu, DeviceInfo),
        exact: Exact,
        stats: Arc<Stats>,
    ) -> App {
        let record = Record::of_device(&device);
        let device = DeviceSummary::from_info(&device);
        // The last four scenes' results, in the pixels of one scene of the largest
        // size allowed (or of four at 512²): a 4096² comparison alone holds 1.5 GB.
        let pixels = max_pixels.max(4 * 512 * 512);
        App {
            token,
            hosts,
            root,
            scene,
            max_pixels,
            gpu,
            exact,
            record,
            device,
            references: Cache::new(4, pixels),
            comparisons: Cache::new(4, pixels),
            clients: Clients::default(),
            permits: Arc::new(Semaphore::new(MAX_WAITING)),
            stats,
            anonymous: AtomicU64::new(0),
        }
    }

    /// The answer to `request`, whatever it is.
    pub async fn handle(self: Arc<Self>, request: Request<Incoming>) -> Response<Body> {
        let start = Instant::now();
        self.stats.requests.fetch_add(1, Ordering::Relaxed);
        match self.respond(request, start).await {
            Ok(r) => r,
            Err(e) => {
                match e {
                    ApiError::Superseded(_) => &self.stats.superseded,
                    ApiError::Busy => &self.stats.refused_busy,
                    _ => &self.stats.refused,
                }
                .fetch_add(1, Ordering::Relaxed);
                e.response()
            }
        }
    }

    fn check_token(&self, request: &Request<Incoming>, query: &Query) -> Result<()> {
        let bearer = request
            .headers()
            .get(header::AUTHORIZATION)
            .and_then(|v| v.to_str().ok())
            .and_then(|v| v.strip_prefix("Bearer "))
            .map(str::trim);
        let cookie = request
            .headers()
            .get_all(header::COOKIE)
            .iter()
            .filter_map(|v| v.to_str().ok())
            .flat_map(|v| v.split(';'))
            .filter_map(|c| c.trim().split_once('='))
            .find(|(name, _)| *name == self.cookie_name())
            .map(|(_, value)| value);
        let given = query.get("token").or(bearer).or(cookie);
        match given {
            Some(token) if self.token.matches(token) => Ok(()),
            _ => Err(ApiError::Forbidden(
                "the token is missing or wrong: open the URL that bumpmap serve printed (…/?token=…)".into(),
            )),
        }
    }

    /// The cookie the page's token is kept in; ports share cookies, so it names its own.
    fn cookie_name(&self) -> String {
        format!("bumpmap-token-{}", self.hosts.port())
    }

    async fn respond(&self, request: Request<Incoming>, start: Instant) -> Result<Response<Body>> {
        let host = match request.uri().authority() {
            Some(authority) => Some(authority.as_str()),
            None => request.headers().get(header::HOST).and_then(|v| v.to_str().ok()),
        };
        match host {
            Some(host) if self.hosts.accepts(host) => {}
            Some(host) => {
                return Err(ApiError::Forbidden(format!(
                    "Host {host:?} is not this server's address: refused (a page that reaches this server under \
                     another name is not allowed to; use the URL that bumpmap serve printed)"
                )))
            }
            None => return Err(ApiError::Forbidden("a request without a Host header: refused".into())),
        }
        let query = Query::parse(request.uri().query())?;
        self.check_token(&request, &query)?;
        if let Some(origin) = request.headers().get(header::ORIGIN) {
            let origin = origin.to_str().unwrap_or("(not text)");
            if !self.hosts.accepts_origin(origin) {
                return Err(ApiError::Forbidden(format!(
                    "Origin {origin:?} is not this server's page: refused (there is no cross-origin access)"
                )));
            }
        }
        let method = request.method().clone();
        let path = request.uri().path().to_string();
        query.check(&path)?;
        let endpoint = match path.as_str() {
            "/render.png" => Some(Endpoint::Render),
            "/render.rgba" => Some(Endpoint::Raw),
            "/reference.png" => Some(Endpoint::Reference),
            "/metrics.json" => Some(Endpoint::Metrics),
            "/heatmap.png" => Some(Endpoint::Heatmap),
            "/st.bin" => Some(Endpoint::SurfaceParams),
            _ => None,
        };
        let takes_post = endpoint.is_some() || path == "/api/scene";
        let body = match method {
            Method::GET | Method::HEAD => None,
            Method::POST if takes_post => Some(read_body(request).await?),
            _ => return Err(ApiError::Method(if takes_post { "GET, POST" } else { "GET" })),
        };
        if let Some(endpoint) = endpoint {
            return self.work(endpoint, &query, body, start).await;
        }
        match path.as_str() {
            "/" => Ok(self.page(&query)),
            "/api/scene" => Ok(json(&self.scene_json(&self.scene_of(&query, body)?))),
            _ if body.is_some() => Err(ApiError::Method("GET")),
            "/api/schema" => Ok(json(&schema::json())),
            "/api/scenes" => Ok(json(&serde_json::json!({ "files": self.root.list("toml", 4, 1000) }))),
            "/api/heatmap-scale" => Ok(json(&serde_json::to_value(heatmap::scale()).expect("a plain struct"))),
            "/api/stats" => Ok(json(&self.stats_json())),
            p => match p.strip_prefix("/page/").and_then(page::asset) {
                Some(asset) => Ok(response(StatusCode::OK, asset.content_type, asset.bytes)),
                None => Err(ApiError::NotFound(format!("{p}: no such page or endpoint (see docs/serve.md)"))),
            },
        }
    }

    /// The page, with the token kept in a cookie the browser sends back to this
    /// server only (`SameSite=Strict`), so the page's images carry it too.
    fn page(&self, query: &Query) -> Response<Body> {
        let mut r = response(StatusCode::OK, "text/html; charset=utf-8", page::INDEX.bytes);
        let h = r.headers_mut();
        h.insert(
            header::CONTENT_SECURITY_POLICY,
            HeaderValue::from_static(
                "default-src 'self'; img-src 'self' blob: data:; style-src 'self' 'unsafe-inline'; \
                 script-src 'self' 'unsafe-inline'; connect-src 'self'; frame-ancestors 'none'",
            ),
        );
        if query.get("token").is_some() {
            let cookie = format!("{}={}; Path=/; HttpOnly; SameSite=Strict", self.cookie_name(), self.token.as_str());
            h.insert(header::SET_COOKIE, HeaderValue::from_str(&cookie).expect("hex"));
        }
        r
    }

    /// The scene of a request: see `docs/serve.md`, *The scene of a request*.
    fn scene_of(&self, query: &Query, body: Option<String>) -> Result<RequestScene> {
        let sets = query.all("set").map(str::to_string);
        let server = &self.scene;
        let (scene, name, file, overrides) = if let Some(text) = body {
            let overrides: Vec<String> = sets.collect();
            (Scene::parse(&text, "the request body", &overrides), "request".to_string(), None, overrides)
        } else if let Some(file) = query.get("file") {
            let path = self.root.resolve(file)?;
            let text = std::fs::read_to_string(&path)
                .map_err(|e| ApiError::NotFound(format!("{file}: cannot read the scene file: {e}")))?;
            let overrides: Vec<String> = sets.collect();
            (Scene::parse(&text, file, &overrides), stem(file), Some(file.to_string()), overrides)
        } else {
            let overrides: Vec<String> = server.overrides.iter().cloned().chain(sets).collect();
            let scene = Scene::parse(&server.text, &server.origin, &overrides);
            (scene, server.name.clone(), server.file.clone(), overrides)
        };
        let scene = scene.map_err(ApiError::Scene)?;
        let pixels = u64::from(scene.width) * u64::from(scene.height);
        if pixels > self.max_pixels {
            return Err(ApiError::Scene(SceneError::Key {
                at: scene.origin_of("width").or(scene.origin_of("height")).unwrap_or(&name).to_string(),
                key: "width".into(),
                message: format!(
                    "width × height = {} × {} = {pixels} pixels is beyond the server's budget: must be at most {} \
                     (bumpmap serve --max-pixels)",
                    scene.width, scene.height, self.max_pixels
                ),
            }));
        }
        Ok(RequestScene { scene, name, file, sets: overrides })
    }

    fn scene_json(&self, r: &RequestScene) -> serde_json::Value {
        serde_json::json!({
            "name": r.name,
            "file": r.file,
            "folder": self.root.path().display().to_string(),
            "toml": r.scene.to_toml(),
            "sha256": SceneIdentity::of(&r.scene).hex(),
            "summary": crate::report::compare::scene_summary(&r.scene),
            "warnings": r.scene.warnings().iter().map(ToString::to_string).collect::<Vec<_>>(),
            "max_pixels": self.max_pixels,
            "sets": r.sets,
        })
    }

    fn stats_json(&self) -> serde_json::Value {
        let s = &self.stats;
        let n = |a: &AtomicU64| a.load(Ordering::Relaxed);
        let ((gpu_queued, gpu_busy, gpu_dropped), (exact_queued, exact_busy, exact_dropped)) =
            (self.gpu.load(), self.exact.load());
        serde_json::json!({
            "requests": n(&s.requests),
            "rendered": n(&s.rendered),
            "references": n(&s.references),
            "superseded": n(&s.superseded),
            "cancelled": gpu_dropped + exact_dropped,
            "refused_busy": n(&s.refused_busy),
            "refused": n(&s.refused),
            "queued": gpu_queued + exact_queued,
            "in_flight": gpu_busy + exact_busy,
            "connections": n(&s.connections),
        })
    }

    /// A request that computes something: admitted within the bound, as its
    /// client's latest, and dropped when superseded.
    async fn work(
        &self,
        endpoint: Endpoint,
        query: &Query,
        body: Option<String>,
        start: Instant,
    ) -> Result<Response<Body>> {
        let scene = self.scene_of(query, body)?;
        let _permit = self.permits.clone().try_acquire_owned().map_err(|_| ApiError::Busy)?;
        let (client, subscription) = match query.get("client") {
            Some(id) => {
                let valid = (1..=64).contains(&id.len())
                    && id.bytes().all(|b| b.is_ascii_alphanumeric() || b == b'-' || b == b'_');
                if !valid {
                    return Err(ApiError::BadRequest(format!("client={id}: expected 1 to 64 of A-Z a-z 0-9 - _")));
                }
                let seq = match query.get("seq") {
                    Some(s) => s.parse::<u64>().map_err(|_| {
                        ApiError::BadRequest(format!("seq={s}: expected a whole number (increasing per change)"))
                    })?,
                    None => 0,
                };
                let subscription = self.clients.admit(id, seq).map_err(ApiError::Superseded)?;
                (ClientKey::Named(id.to_string()), Some(subscription))
            }
            None => (ClientKey::Anonymous(self.anonymous.fetch_add(1, Ordering::Relaxed)), None),
        };
        // A render the GPU thread has begun is answered even when superseded (its cost
        // is spent; the page shows the newest pair it has); one still queued is dropped.
        let started = Started::default();
        let answer = self.compute(endpoint, query, scene, client, &started, start);
        match subscription {
            Some(mut subscription) => {
                let mut answer = std::pin::pin!(answer);
                tokio::select! {
                    answer = &mut answer => answer,
                    latest = subscription.superseded() => {
                        if started.load(Ordering::Acquire) {
                            answer.await
                        } else {
                            Err(ApiError::Superseded(latest))
                        }
                    }
                }
            }
            None => answer.await,
        }
    }

    async fn compute(
        &self,
        endpoint: Endpoint,
        query: &Query,
        request: RequestScene,
        client: ClientKey,
        started: &Started,
        start: Instant,
    ) -> Result<Response<Body>> {
        let mut timing = ServerTiming::default();
        let RequestScene { mut scene, name, .. } = request;
        let r = match endpoint {
            Endpoint::Render => {
                if let Some(c) = query.get("convention") {
                    scene.convention = Convention::from_name(c).ok_or_else(|| {
                        ApiError::BadRequest(format!("convention={c}: expected surface-local or eye"))
                    })?;
                }
                let work = GpuWork::Frame { scene: scene.clone(), variant: Variant::Convention(scene.convention) };
                let (done, times) = self.gpu.run_noting(client, work, Some(started.clone())).await?;
                let GpuDone::Frame { width, height, rgb } = done else { unreachable!("a frame job") };
                timing.add("queue", times.queue_ms).add("render", times.work_ms);
                let record = Record { scene_sha256: Some(SceneIdentity::of(&scene).hex()), ..self.record.clone() };
                let encode = Instant::now();
                let png = encode_png(width, height, ColorType::Rgb, rgb, record).await?;
                timing.add("encode", encode.elapsed().as_secs_f64() * 1e3);
                response(StatusCode::OK, "image/png", png)
            }
            Endpoint::Raw => {
                let conventions = match query.get("convention") {
                    None => vec![scene.convention],
                    Some("both") => Convention::ALL.to_vec(),
                    Some(c) => vec![Convention::from_name(c).ok_or_else(|| {
                        ApiError::BadRequest(format!("convention={c}: expected surface-local, eye or both"))
                    })?],
                };
                let names = conventions.iter().map(|c| c.name()).collect::<Vec<_>>().join(", ");
                let variants = conventions.into_iter().map(Variant::Convention).collect();
                let work = GpuWork::Raw { scene, variants };
                let (done, times) = self.gpu.run_noting(client, work, Some(started.clone())).await?;
                let GpuDone::Raw { width, height, rgba } = done else { unreachable!("a raw job") };
                timing.add("queue", times.queue_ms).add("render", times.work_ms);
                let mut r = response(StatusCode::OK, "application/octet-stream", rgba);
                let h = r.headers_mut();
                h.insert(HeaderName::from_static("x-width"), width.into());
                h.insert(HeaderName::from_static("x-height"), height.into());
                h.insert(HeaderName::from_static("x-images"), HeaderValue::from_str(&names).expect("ASCII names"));
                r
            }
            Endpoint::Reference => {
                let (reference, cached) = self.reference(client, &scene).await?;
                timing.took("reference", cached, reference.ms);
                let image = reference.value.image.clone();
                let encode = Instant::now();
                let png =
                    encode_png(image.width(), image.height(), ColorType::Rgba, image.into_raw(), Record::default())
                        .await?;
                timing.add("encode", encode.elapsed().as_secs_f64() * 1e3);
                response(StatusCode::OK, "image/png", png)
            }
            Endpoint::Metrics | Endpoint::Heatmap => {
                let pair = match (endpoint, query.get("pair")) {
                    (Endpoint::Heatmap, Some(p)) => {
                        Some(PairKind::ALL.into_iter().find(|k| k.key().replace('_', "-") == p).ok_or_else(|| {
                            ApiError::BadRequest(format!(
                                "pair={p}: expected surface-local-vs-reference, eye-vs-reference or \
                                 surface-local-vs-eye"
                            ))
                        })?)
                    }
                    (Endpoint::Heatmap, None) => Some(PairKind::SurfaceLocalVsReference),
                    _ => None,
                };
                let (compared, cached) = self.comparison(client, &scene).await?;
                let comparison = &compared.comparison;
                if cached {
                    timing.cached("compare");
                } else {
                    let t = &comparison.timings;
                    timing.add("render", t.gpu_ms);
                    timing.took("reference", compared.reference_cached, t.reference_ms);
                    timing.add("metrics", t.metrics_ms);
                }
                match pair {
                    None => {
                        let metrics = crate::report::compare::metrics_json(comparison, &name);
                        json(&metrics)
                    }
                    Some(kind) => {
                        let image = heatmap::map_image(&comparison.pairs.get(kind).map);
                        let png = encode_png(
                            image.width(),
                            image.height(),
                            ColorType::Rgb,
                            image.into_raw(),
                            Record::default(),
                        )
                        .await?;
                        response(StatusCode::OK, "image/png", png)
                    }
                }
            }
            Endpoint::SurfaceParams => {
                // The reference keeps each pixel centre's (s, t) from its own trace: one
                // trace for /reference.png, /metrics.json, the heatmaps and this, which a
                // page asks for together.
                let (reference, cached) = self.reference(client, &scene).await?;
                timing.took("reference", cached, reference.ms);
                let st = reference.value.st.as_deref().expect("a reference of one sample a pixel keeps its (s, t)");
                let bytes = crate::report::viewer::st_bytes(st);
                let mut r = response(StatusCode::OK, "application/octet-stream", bytes);
                r.headers_mut().insert(HeaderName::from_static("x-width"), scene.width.into());
                r.headers_mut().insert(HeaderName::from_static("x-height"), scene.height.into());
                r
            }
        };
        Ok(timing.finish(start, r))
    }

    /// The exact reference of `scene`, computed on the exact thread unless known.
    async fn reference(&self, client: ClientKey, scene: &Scene) -> Result<(Arc<Timed<Reference>>, bool)> {
        let pixels = u64::from(scene.width) * u64::from(scene.height);
        self.references
            .get(exact_key(scene), pixels, || async {
                let (value, times) = self.exact.run(client, scene.clone()).await?;
                Ok(Timed { value, ms: times.work_ms })
            })
            .await
    }

    /// `scene` compared as `bumpmap compare` compares it: both conventions on the
    /// GPU and the reference at the same time, then the metrics.
    async fn comparison(&self, client: ClientKey, scene: &Scene) -> Result<(Arc<Compared>, bool)> {
        let pixels = u64::from(scene.width) * u64::from(scene.height);
        let key = SceneIdentity::of(scene).digest();
        self.comparisons
            .get(key, pixels, || async {
                let (pair, reference) = tokio::join!(
                    self.gpu.run(client.clone(), GpuWork::Pair { scene: scene.clone() }),
                    self.reference(client.clone(), scene)
                );
                let (GpuDone::Pair { surface_local, eye }, times) = pair? else { unreachable!("a pair job") };
                let (reference, reference_cached) = reference?;
                let rendered = Rendered { surface_local, eye, steps: None };
                let reference_ms = if reference_cached { 0.0 } else { reference.ms };
                let timings = Timings { gpu_ms: times.work_ms, reference_ms, metrics_ms: 0.0 };
                // The comparison's copy of the reference without the (s, t): /st.bin
                // reads the references' cache.
                let exact = Reference { st: None, ..reference.value.clone() };
                let (scene, device) = (scene.clone(), self.device.clone());
                let measured = tokio::task::spawn_blocking(move || {
                    compare::measure(&scene, rendered, References { own: Some(exact), truth: None }, device, timings)
                })
                .await
                .map_err(|e| ApiError::Internal(format!("measuring the comparison: {e}")))?;
                Ok(Compared { comparison: measured?, reference_cached })
            })
            .await
    }
}

/// The reference does not depend on the convention: one key for both.
fn exact_key(scene: &Scene) -> crate::scene::Sha256Digest {
    let mut scene = scene.clone();
    scene.convention = Convention::SurfaceLocal;
    SceneIdentity::of(&scene).digest()
}

/// The file name's stem, as compare names a scene after its file.
fn stem(file: &str) -> String {
    std::path::Path::new(file).file_stem().map_or("scene".into(), |s| s.to_string_lossy().into_owned())
}

/// A PNG as `png_io` writes it to a file, at the default compression level, encoded
/// on the blocking pool.
async fn encode_png(width: u32, height: u32, color: ColorType, bytes: Vec<u8>, record: Record) -> Result<Vec<u8>> {
    tokio::task::spawn_blocking(move || {
        let mut out = Vec::new();
        let pixels = Pixels { width, height, color, bytes: &bytes };
        png_io::encode_png(&mut out, &pixels, png_io::PngOptions::default().level, &record).map(|()| out)
    })
    .await
    .map_err(|e| ApiError::Internal(format!("encoding the PNG: {e}")))?
    .map_err(ApiError::Internal)
}

/// The body of a `POST`, at most [`MAX_BODY`] bytes of UTF-8.
async fn read_body(request: Request<Incoming>) -> Result<String> {
    let declared = request.headers().get(header::CONTENT_LENGTH).and_then(|v| v.to_str().ok()?.parse::<u64>().ok());
    if declared.is_some_and(|n| n > MAX_BODY as u64) {
        return Err(ApiError::TooLarge);
    }
    let bytes = Limited::new(request.into_body(), MAX_BODY).collect().await.map_err(|e| {
        if e.downcast_ref::<http_body_util::LengthLimitError>().is_some() {
            ApiError::TooLarge
        } else {
            ApiError::BadRequest(format!("reading the request body: {e}"))
        }
    })?;
    String::from_utf8(bytes.to_bytes().to_vec())
        .map_err(|e| ApiError::BadRequest(format!("the request body is not UTF-8 text: {e}")))
}
