//! `bumpmap serve` over real HTTP: the binary started as a user starts it, its URL
//! read from the first line of stdout, and raw requests sent to it (`client`), so a
//! test can send what a browser never would: a foreign Host, a lying body, no token.

mod client;
mod page;

use crate::common;
use client::{Reply, Request};
use std::io::{BufRead as _, Read as _};
use std::net::SocketAddr;
use std::process::{Child, ExitStatus, Stdio};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

/// A running `bumpmap serve`, stopped (killed) when dropped.
struct Served {
    child: Child,
    addr: SocketAddr,
    token: String,
    stderr: Arc<Mutex<String>>,
    drain: Option<std::thread::JoinHandle<()>>,
}

impl Served {
    /// `bumpmap serve --port 0 ARGS` in `dir`, once it printed its URL.
    fn start_in(dir: &std::path::Path, args: &[&str]) -> Served {
        let mut all = vec!["serve", "--port", "0"];
        all.extend(args);
        let mut child = common::command(&all)
            .current_dir(dir)
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .expect("start bumpmap serve");
        let stderr = Arc::new(Mutex::new(String::new()));
        let drain = {
            let (mut pipe, stderr) = (child.stderr.take().unwrap(), stderr.clone());
            std::thread::spawn(move || {
                let mut chunk = [0u8; 4096];
                while let Ok(n) = pipe.read(&mut chunk) {
                    if n == 0 {
                        break;
                    }
                    stderr.lock().unwrap().push_str(&String::from_utf8_lossy(&chunk[..n]));
                }
            })
        };
        let mut first = String::new();
        std::io::BufReader::new(child.stdout.take().unwrap()).read_line(&mut first).unwrap();
        let url = first.trim_end();
        let rest = url.strip_prefix("http://").unwrap_or_else(|| {
            let _ = child.wait();
            panic!("the first line is not the URL: {first:?}; stderr: {}", stderr.lock().unwrap())
        });
        let (addr, token) = rest.split_once("/?token=").expect("…/?token=…");
        let served = Served {
            child,
            addr: addr.parse().expect("an address"),
            token: token.to_string(),
            stderr,
            drain: Some(drain),
        };
        assert_eq!(served.addr.ip().to_string(), "127.0.0.1", "loopback by default");
        served
    }

    fn start(args: &[&str]) -> Served {
        Served::start_in(std::path::Path::new("."), args)
    }

    /// `target` with the token added to its query.
    fn with_token(&self, target: &str) -> String {
        let sep = if target.contains('?') { '&' } else { '?' };
        format!("{target}{sep}token={}", self.token)
    }

    fn get(&self, target: &str) -> Reply {
        Request::new("GET", self.with_token(target)).send(self.addr)
    }

    /// `get` on a thread of its own, for a request that takes a while.
    fn get_in_background(&self, target: &str) -> std::thread::JoinHandle<Reply> {
        let (request, addr) = (Request::new("GET", self.with_token(target)), self.addr);
        std::thread::spawn(move || request.send(addr))
    }

    fn post(&self, target: &str, body: &str) -> Reply {
        Request::new("POST", self.with_token(target)).body(body).send(self.addr)
    }

    fn stats(&self) -> serde_json::Value {
        self.get("/api/stats").json()
    }

    /// Waits until `stats` satisfies `ready` (at most 60 s).
    fn wait_for(&self, what: &str, ready: impl Fn(&serde_json::Value) -> bool) -> serde_json::Value {
        let start = Instant::now();
        loop {
            let stats = self.stats();
            if ready(&stats) {
                return stats;
            }
            assert!(start.elapsed() < Duration::from_secs(60), "waited 60 s for {what}: {stats}");
            std::thread::sleep(Duration::from_millis(10));
        }
    }

    fn pid(&self) -> i32 {
        self.child.id() as i32
    }

    /// Sends `signal` and waits (at most 30 s) for the exit; its status and stderr.
    fn stop(mut self, signal: i32) -> (ExitStatus, String) {
        // SAFETY: kill takes plain integers; the pid is our own child, not yet waited for.
        assert_eq!(unsafe { libc::kill(self.pid(), signal) }, 0);
        let start = Instant::now();
        let status = loop {
            if let Some(status) = self.child.try_wait().unwrap() {
                break status;
            }
            assert!(start.elapsed() < Duration::from_secs(30), "still running 30 s after signal {signal}");
            std::thread::sleep(Duration::from_millis(20));
        };
        self.drain.take().unwrap().join().unwrap();
        (status, self.stderr.lock().unwrap().clone())
    }
}

impl Drop for Served {
    fn drop(&mut self) {
        if self.child.try_wait().ok().flatten().is_none() {
            let _ = self.child.kill();
            let _ = self.child.wait();
        }
    }
}

/// A small scene: the default at 96 × 64.
const SMALL: &str = "set=width=96&set=height=64";

#[test]
fn every_request_needs_the_token_from_the_printed_url_in_the_query_a_bearer_header_or_the_pages_cookie() {
    let served = Served::start(&[]);
    let send = |target: &str, headers: &[(&str, &str)]| {
        let mut request = Request::new("GET", target);
        for (n, v) in headers {
            request = request.header(n, v);
        }
        request.send(served.addr)
    };
    let wrong = "0".repeat(64);
    for (target, headers) in [
        ("/api/schema".to_string(), vec![]),
        ("/".into(), vec![]),
        (format!("/api/schema?token={wrong}"), vec![]),
        (format!("/api/schema?token={}", &served.token[..63]), vec![]),
        ("/api/schema".into(), vec![("Authorization", format!("Bearer {wrong}"))]),
        ("/render.png".into(), vec![("Cookie", format!("bumpmap-token-{}={wrong}", served.addr.port()))]),
        ("/page/page.js".into(), vec![]),
    ] {
        let headers: Vec<(&str, &str)> = headers.iter().map(|(n, v)| (*n, v.as_str())).collect();
        let reply = send(&target, &headers);
        assert_eq!(reply.status, 403, "{target} {headers:?}: {}", reply.text());
        assert!(reply.text().contains("the token is missing or wrong"), "{}", reply.text());
    }
    let page = served.get("/");
    assert_eq!((page.status, page.header("content-type")), (200, Some("text/html; charset=utf-8")));
    assert!(page.header("content-security-policy").unwrap().starts_with("default-src 'self'"));
    let cookie = page.header("set-cookie").expect("the page sets the token's cookie");
    assert!(cookie.ends_with("; Path=/; HttpOnly; SameSite=Strict"), "{cookie}");
    let cookie = cookie.split(';').next().unwrap();
    assert_eq!(send("/page/page.js", &[("Cookie", cookie)]).status, 200, "the page's script, by its cookie");
    let bearer = format!("Bearer {}", served.token);
    let schema = send("/api/schema", &[("Authorization", &bearer)]);
    assert_eq!(schema.status, 200);
    let keys: Vec<String> = schema.json()["tables"]
        .as_array()
        .unwrap()
        .iter()
        .flat_map(|t| t["keys"].as_array().unwrap().iter().map(|k| k["key"].as_str().unwrap().to_string()))
        .collect();
    assert_eq!((keys.len(), keys[0].as_str(), keys.contains(&"bump.period".to_string())), (59, "width", true));
}

#[test]
fn a_foreign_host_or_origin_is_refused_and_no_cors_header_is_ever_sent() {
    let served = Served::start(&[]);
    let port = served.addr.port();
    let schema = served.with_token("/api/schema");
    for host in [format!("evil.example:{port}"), format!("127.0.0.1:{}", port.wrapping_add(1)), "127.0.0.1".into()] {
        let reply = Request::new("GET", &schema).header("Host", &host).send(served.addr);
        assert_eq!(reply.status, 403, "Host {host}");
        assert!(reply.text().contains("is not this server's address"), "{}", reply.text());
    }
    let localhost = Request::new("GET", &schema).header("Host", &format!("localhost:{port}")).send(served.addr);
    assert_eq!(localhost.status, 200);
    let scene = served.with_token("/api/scene");
    for origin in ["http://evil.example", &format!("http://evil.example:{port}"), "null"] {
        let reply = Request::new("POST", &scene).header("Origin", origin).body("width = 8\n").send(served.addr);
        assert_eq!(reply.status, 403, "Origin {origin}: {}", reply.text());
        assert!(reply.text().contains("is not this server's page"));
        let get = Request::new("GET", &schema).header("Origin", origin).send(served.addr);
        assert_eq!(get.status, 403, "a foreign page cannot read either");
    }
    let own = format!("http://127.0.0.1:{port}");
    let text = bumpmap::scene::DEFAULT_SCENE_TOML;
    let posted = Request::new("POST", &scene).header("Origin", &own).body(text).send(served.addr);
    assert_eq!(posted.status, 200, "{}", posted.text());
    let preflight = Request::new("OPTIONS", &scene).header("Origin", &own).send(served.addr);
    assert_eq!(preflight.status, 405);
    for reply in [&posted, &preflight, &served.get("/api/schema")] {
        assert!(!reply.headers.iter().any(|(n, _)| n.starts_with("access-control-")), "{:?}", reply.headers);
    }
}

#[test]
fn a_body_over_1_mib_is_refused_413_whether_declared_or_streamed() {
    let served = Served::start(&[]);
    let target = served.with_token("/api/scene");
    // Declared: refused before a byte of it is read (none is sent).
    let declared = Request::new("POST", &target).header("Content-Length", "1048577").send(served.addr);
    assert_eq!((declared.status, declared.text().trim()), (413, "the request body is over the limit of 1048576 bytes"));
    // Streamed (chunked), counted as it comes.
    let chunk = "#".repeat(65536);
    let mut chunked = String::new();
    for _ in 0..17 {
        chunked += &format!("{:x}\r\n{chunk}\r\n", chunk.len());
    }
    chunked += "0\r\n\r\n";
    let streamed = Request::new("POST", &target).header("Transfer-Encoding", "chunked");
    let streamed = Request { body: chunked.into_bytes(), ..streamed }.send(served.addr);
    assert_eq!(streamed.status, 413);
    // Exactly 1 MiB is within the limit: the default scene, padded with a comment.
    let text = bumpmap::scene::DEFAULT_SCENE_TOML;
    let padded = format!("{text}#{}\n", "x".repeat((1 << 20) - text.len() - 2));
    assert_eq!(padded.len(), 1 << 20);
    let ok = served.post("/api/scene", &padded);
    assert_eq!(ok.status, 200, "{}", ok.text());
    assert_eq!(ok.json()["name"], "request");
}

/// What `bumpmap render ARGS -o …` prints after `bumpmap: error: `.
fn cli_error(args: &[&str]) -> String {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("x.png");
    let mut all = vec!["render", "-o", out.to_str().unwrap()];
    all.extend(args);
    let o = common::bumpmap(&all);
    assert_eq!(o.status.code(), Some(2));
    common::stderr(&o).trim_end().strip_prefix("bumpmap: error: ").expect("an error").to_string()
}

#[test]
fn a_bad_scene_is_422_with_the_parsers_own_message_as_text_and_the_key_beside_it() {
    let served = Served::start(&[]);
    let bad = served.get("/render.png?convention=eye&set=bump.period=0");
    assert_eq!(bad.status, 422);
    assert_eq!(bad.header("content-type"), Some("text/plain; charset=utf-8"));
    let message = cli_error(&["--set", "bump.period=0"]);
    assert_eq!(message, "--set bump.period=0: bump.period = 0 is out of range: must be in [1e-4, 10000]");
    assert_eq!(bad.text().trim_end(), message);
    assert_eq!(
        (bad.header("x-bumpmap-key"), bad.header("x-bumpmap-at")),
        (Some("bump.period"), Some("--set%20bump.period%3D0"))
    );
    // The same through every scene endpoint, and for an unknown key.
    for path in ["/reference.png", "/metrics.json", "/heatmap.png", "/st.bin", "/api/scene"] {
        let reply = served.get(&format!("{path}?set=bump.perod=0.1"));
        assert_eq!(reply.status, 422, "{path}");
        assert_eq!(reply.text().trim_end(), cli_error(&["--set", "bump.perod=0.1"]), "{path}");
        assert_eq!(reply.header("x-bumpmap-key"), Some("bump.perod"));
    }
    // A posted scene: the line of the body, and no key for a syntax error.
    let posted = served.post("/api/scene", "width = 512\nheight = = 3\n");
    assert_eq!(posted.status, 422);
    assert!(posted.text().starts_with("the request body:2:10: TOML syntax error"), "{}", posted.text());
    assert_eq!(
        (posted.header("x-bumpmap-key"), posted.header("x-bumpmap-at")),
        (None, Some("the%20request%20body%3A2%3A10"))
    );
    let out_of_range = served.post("/api/scene", "width = 0\n[mesh]\nshape = \"plane\"\n");
    assert_eq!(out_of_range.status, 422);
    assert!(
        out_of_range.text().starts_with("the request body:1: width = 0 is out of range"),
        "{}",
        out_of_range.text()
    );
    assert_eq!(out_of_range.header("x-bumpmap-key"), Some("width"));
}

#[test]
fn a_scene_over_the_pixel_budget_is_422_with_a_parser_style_message() {
    let served = Served::start(&["--max-pixels", "10000"]);
    let over = served.get("/render.png?set=width=101&set=height=100");
    assert_eq!(over.status, 422);
    assert_eq!(
        over.text().trim_end(),
        "--set width=101: width × height = 101 × 100 = 10100 pixels is beyond the server's budget: must be at most \
         10000 (bumpmap serve --max-pixels)"
    );
    assert_eq!(over.header("x-bumpmap-key"), Some("width"));
    let within = served.get("/render.png?set=width=100&set=height=100");
    assert_eq!((within.status, within.header("content-type")), (200, Some("image/png")));
    // The server's own scene is 512 × 512: over the budget for every endpoint.
    let scene = served.get("/reference.png");
    assert_eq!(scene.status, 422);
    assert!(
        scene.text().starts_with("built-in default scene:3: width × height = 512 × 512 = 262144 pixels"),
        "{}",
        scene.text()
    );
}

#[test]
fn files_outside_the_root_dot_dot_and_links_out_of_it_are_refused_403() {
    let dir = tempfile::tempdir().unwrap();
    let (root, outside) = (dir.path().join("scenes"), dir.path().join("private"));
    std::fs::create_dir_all(root.join("more")).unwrap();
    std::fs::create_dir_all(&outside).unwrap();
    let scene = format!("{}\n", bumpmap::scene::DEFAULT_SCENE_TOML.replace("width = 512", "width = 40"));
    std::fs::write(root.join("main.toml"), &scene).unwrap();
    std::fs::write(root.join("more/other.toml"), &scene).unwrap();
    std::fs::write(outside.join("secret.toml"), &scene).unwrap();
    std::os::unix::fs::symlink(outside.join("secret.toml"), root.join("link.toml")).unwrap();
    std::os::unix::fs::symlink(&outside, root.join("private")).unwrap();
    let served = Served::start_in(dir.path(), &["scenes/main.toml"]);
    let secret = outside.join("secret.toml");
    for (file, why) in [
        ("../private/secret.toml", "a `..` component"),
        ("more/../../private/secret.toml", "a `..` component"),
        (secret.to_str().unwrap(), "an absolute path"),
        ("/etc/passwd", "an absolute path"),
        ("link.toml", "a symbolic link out of the folder"),
        ("private/secret.toml", "a symbolic link out of the folder"),
    ] {
        for path in ["/api/scene", "/render.png"] {
            let reply = served.get(&format!("{path}?file={}", urlencoding::encode(file)));
            assert_eq!(reply.status, 403, "{path} file={file}: {}", reply.text());
            assert!(reply.text().starts_with(&format!("{file}: refused: {why}; files are read only under ")));
        }
    }
    assert_eq!(served.get("/api/scene?file=missing.toml").status, 404);
    let other = served.get("/api/scene?file=more/other.toml&set=height=30");
    assert_eq!(other.status, 200, "{}", other.text());
    let other = other.json();
    assert_eq!((&other["name"], &other["file"]), (&"other".into(), &"more/other.toml".into()));
    assert!(other["toml"].as_str().unwrap().starts_with("width = 40\nheight = 30\n"));
    let own = served.get("/api/scene").json();
    assert_eq!((&own["name"], &own["file"]), (&"main".into(), &"main.toml".into()));
    assert_eq!(own["folder"], root.canonicalize().unwrap().to_str().unwrap());
    assert_eq!(served.get("/api/scenes").json()["files"], serde_json::json!(["main.toml", "more/other.toml"]));
}

#[test]
fn images_and_metrics_are_what_render_reference_and_compare_write_for_the_same_scene() {
    let dir = tempfile::tempdir().unwrap();
    let sets = ["width=96", "height=64", "mesh.subdivisions=4", "bump.period=0.3"];
    let query: String = sets.iter().map(|s| format!("&set={}", urlencoding::encode(s))).collect();
    let served = Served::start(&[]);
    let mut args: Vec<&str> = sets.iter().flat_map(|s| ["--set", s]).collect();
    for convention in ["surface-local", "eye"] {
        let out = dir.path().join(format!("{convention}.png"));
        let mut render = vec!["render", "--convention", convention, "-o", out.to_str().unwrap()];
        render.extend(&args);
        assert!(common::bumpmap(&render).status.success());
        let reply = served.get(&format!("/render.png?convention={convention}{query}"));
        assert_eq!(reply.status, 200, "{}", reply.text());
        assert_eq!(reply.body, std::fs::read(&out).unwrap(), "{convention}: byte for byte what render writes");
        let timing = reply.header("server-timing").unwrap();
        assert!(
            timing.starts_with("queue;dur=") && timing.contains(", render;dur=") && timing.contains(", total;dur=")
        );
    }
    let out = dir.path().join("reference.png");
    let mut reference = vec!["reference", "-o", out.to_str().unwrap()];
    reference.extend(&args);
    assert!(common::bumpmap(&reference).status.success());
    let reply = served.get(&format!("/reference.png?{query}"));
    assert_eq!(reply.body, std::fs::read(&out).unwrap(), "byte for byte what reference writes");

    let compared = dir.path().join("compare");
    let mut compare = vec!["compare", "-o", compared.to_str().unwrap()];
    compare.append(&mut args);
    assert!(common::bumpmap(&compare).status.success());
    let without_timings = |mut v: serde_json::Value| {
        v.as_object_mut().unwrap().remove("timings_ms").expect("timings");
        v
    };
    let written: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(compared.join("metrics.json")).unwrap()).unwrap();
    let reply = served.get(&format!("/metrics.json?{query}"));
    assert!(reply.header("server-timing").unwrap().contains("reference;dur=0;desc=\"cached\""), "computed before");
    let served_metrics = reply.json();
    assert!(served_metrics["surface_local_vs_reference"]["mean_abs"].as_f64().unwrap() > 0.1);
    assert_eq!(without_timings(served_metrics), without_timings(written), "the same numbers, definitions and scene");

    // The heatmap, pixel for pixel the map at the render's own size.
    for pair in ["surface-local-vs-reference", "eye-vs-reference", "surface-local-vs-eye"] {
        let reply = served.get(&format!("/heatmap.png?pair={pair}{query}"));
        assert_eq!(reply.status, 200, "{pair}");
        let image = image::load_from_memory(&reply.body).unwrap().to_rgb8();
        assert_eq!(image.dimensions(), (96, 64), "{pair}: native resolution");
        assert_eq!(image.get_pixel(0, 0).0, [72, 72, 72], "{pair}: the corner sees no surface");
    }
    assert_eq!(served.get(&format!("/heatmap.png?pair=eye{query}")).status, 400);
    let typo = served.get(&format!("/render.png?conventon=eye{query}"));
    assert_eq!(typo.status, 400);
    assert_eq!(
        typo.text().trim(),
        "conventon: /render.png takes no such parameter; it takes token, file, set, client, seq, convention"
    );
    let scale = served.get("/api/heatmap-scale").json();
    assert_eq!((scale["colors"].as_array().unwrap().len(), &scale["colors"][0]), (256, &serde_json::json!([0, 0, 4])));

    // (s, t) at each pixel centre: NaN off the surface, inside [-1, 1]² on the plane.
    let st = served.get(&format!("/st.bin?{query}"));
    assert_eq!((st.header("x-width"), st.header("x-height")), (Some("96"), Some("64")));
    let values: Vec<f32> = st.body.chunks_exact(4).map(|b| f32::from_le_bytes(b.try_into().unwrap())).collect();
    assert_eq!(values.len(), 96 * 64 * 2);
    assert!(values[0].is_nan() && values[1].is_nan(), "the top-left corner misses the plane");
    let centre = (32 * 96 + 48) * 2;
    assert!(values[centre].abs() < 0.1 && values[centre + 1].abs() < 1.0, "{:?}", &values[centre..centre + 2]);
}

/// A slow reference: 800² of the default scene takes about a second (debug build, 2
/// cores), time for the tests to queue other work behind it.
const SLOW: &str = "set=width=800&set=height=800";

#[test]
fn a_newer_seq_from_the_same_client_supersedes_the_older_requests_and_a_stale_one_is_refused() {
    let served = Served::start(&[]);
    let older = served.get_in_background(&format!("/reference.png?client=page-1&seq=1&{SLOW}"));
    served.wait_for("the older request to be at work", |s| s["in_flight"] == 1);
    let sibling = served.get(&format!("/render.png?client=page-1&seq=1&{SMALL}"));
    assert_eq!(sibling.status, 200, "the same seq belongs to the same state");
    assert!(!older.is_finished(), "the render did not wait for the reference, off the render path");
    let newer = served.get(&format!("/render.png?client=page-1&seq=2&{SMALL}"));
    assert_eq!(newer.status, 200);
    let older = older.join().unwrap();
    assert_eq!((older.status, older.text().trim()), (409, "superseded by seq 2"));
    let stale = served.get(&format!("/render.png?client=page-1&seq=1&{SMALL}"));
    assert_eq!((stale.status, stale.text().trim()), (409, "superseded by seq 2"));
    let other = served.get(&format!("/render.png?client=page-2&seq=1&{SMALL}"));
    assert_eq!(other.status, 200, "another client's sequence is its own");
    assert_eq!(served.get(&format!("/render.png?client=no%20spaces&{SMALL}")).status, 400);
    assert_eq!(served.stats()["superseded"], 2);
}

#[test]
fn a_client_that_goes_away_cancels_its_queued_work() {
    let served = Served::start(&[]);
    let addr = served.addr;
    let busy = served.get_in_background(&format!("/reference.png?{SLOW}"));
    served.wait_for("the first reference to be at work", |s| s["in_flight"] == 1);
    // Another scene's reference waits behind it; its client hangs up.
    let mut gone = client::connect(addr);
    let request = Request::new("GET", served.with_token("/reference.png?set=width=320&set=height=320"));
    std::io::Write::write_all(&mut gone, &request.bytes(&addr.to_string())).unwrap();
    served.wait_for("the second to be queued", |s| s["queued"] == 1);
    drop(gone);
    assert_eq!(busy.join().unwrap().status, 200);
    let stats = served.wait_for("the queue to drain", |s| s["queued"] == 0 && s["in_flight"] == 0);
    assert_eq!((&stats["cancelled"], &stats["references"]), (&1.into(), &1.into()), "never computed: {stats}");
}

#[test]
fn sigint_and_sigterm_stop_the_server_cleanly_after_the_answer_in_flight() {
    for signal in [libc::SIGINT, libc::SIGTERM] {
        let served = Served::start(&[]);
        assert_eq!(served.get(&format!("/render.png?{SMALL}")).status, 200);
        let addr = served.addr;
        let in_flight = served.get_in_background(&format!("/reference.png?{SLOW}"));
        served.wait_for("the reference to be at work", |s| s["in_flight"] == 1);
        let (status, stderr) = served.stop(signal);
        assert_eq!(status.code(), Some(0), "signal {signal}: {stderr}");
        assert!(stderr.ends_with("bumpmap: stopping (a second signal stops at once)\nbumpmap: stopped\n"), "{stderr}");
        assert!(!stderr.contains("error") && !stderr.contains("leak"), "{stderr}");
        let answered = in_flight.join().unwrap();
        assert_eq!(answered.status, 200, "the request in flight is answered before the exit");
        assert!(std::net::TcpStream::connect(addr).is_err(), "nothing listens any more");
    }
}

#[test]
fn a_bind_beyond_loopback_warns_and_a_port_in_use_says_what_to_do() {
    let mut all = common::command(&["serve", "--port", "0", "--bind", "0.0.0.0"]);
    let mut child = all.stdin(Stdio::null()).stdout(Stdio::piped()).stderr(Stdio::piped()).spawn().unwrap();
    let mut first = String::new();
    std::io::BufReader::new(child.stdout.take().unwrap()).read_line(&mut first).unwrap();
    let port: u16 = first.trim().strip_prefix("http://0.0.0.0:").unwrap().split('/').next().unwrap().parse().unwrap();
    // Bound to every address: any IP literal is a Host, a name is not.
    let token = first.trim().split("token=").nth(1).unwrap().to_string();
    let addr: SocketAddr = format!("127.0.0.1:{port}").parse().unwrap();
    let schema = format!("/api/schema?token={token}");
    assert_eq!(Request::new("GET", &schema).send(addr).status, 200);
    assert_eq!(Request::new("GET", &schema).header("Host", &format!("myhost:{port}")).send(addr).status, 403);
    // A second server on the same port.
    let taken = common::bumpmap(&["serve", "--port", &port.to_string(), "--bind", "0.0.0.0"]);
    assert_eq!(taken.status.code(), Some(2));
    let message = common::stderr(&taken);
    assert!(
        message
            .contains(&format!("--port {port}: in use? --port 0 picks a free port: cannot listen on 0.0.0.0:{port}")),
        "{message}"
    );
    child.kill().unwrap();
    child.wait().unwrap();
    let mut stderr = String::new();
    child.stderr.take().unwrap().read_to_string(&mut stderr).unwrap();
    assert!(
        stderr.starts_with("bumpmap: warning: --bind 0.0.0.0: the page and its API are reachable from the network"),
        "{stderr}"
    );
}

/// The resident set of process `pid`, in kB.
fn rss_kb(pid: i32) -> u64 {
    let status = std::fs::read_to_string(format!("/proc/{pid}/status")).unwrap();
    let line = status.lines().find(|l| l.starts_with("VmRSS:")).unwrap();
    line.split_whitespace().nth(1).unwrap().parse().unwrap()
}

/// Sends `EACH` requests from each of `CLIENTS` threads at once, as pages dragging a
/// slider would (each its own scenes, each seq newer, some asking for the metrics);
/// the statuses. `round` makes the scenes new.
fn load(served: &Served, round: usize) -> Vec<u16> {
    const CLIENTS: usize = 50;
    const EACH: usize = 10;
    let threads: Vec<_> = (0..CLIENTS)
        .map(|c| {
            let (addr, token) = (served.addr, served.token.clone());
            std::thread::spawn(move || {
                let mut statuses = Vec::new();
                for n in 0..EACH {
                    let seq = round * EACH + n;
                    let amplitude = 0.001 * (1 + (c * 7 + seq) % 97) as f64;
                    let scene = format!("set=width=96&set=height=96&set=bump.amplitude={amplitude}");
                    let page = format!("client=c{c}&seq={seq}&{scene}");
                    let target = match n % 5 {
                        0 => format!("/render.png?convention=eye&{page}"),
                        1 => format!("/render.png?convention=surface-local&{page}"),
                        2 => format!("/metrics.json?{page}"),
                        3 => "/api/schema?".into(),
                        _ => format!("/api/scene?{scene}"),
                    };
                    statuses.push(Request::new("GET", format!("{target}&token={token}")).send(addr).status);
                }
                statuses
            })
        })
        .collect();
    threads.into_iter().flat_map(|t| t.join().unwrap()).collect()
}

#[test]
fn fifty_clients_over_a_thousand_requests_are_all_answered_with_the_memory_flat() {
    let served = Served::start(&[]);
    let pid = served.pid();
    // Two first rounds of 500 warm every pool, cache and allocator arena up (after
    // one, the RSS could still step up once by 8 MB: 129.7, then 138.2 and 136.6 MB
    // after the next two); then 1000 more in two rounds, the RSS sampled after each.
    // A leak grows each round alike.
    for round in 0..2 {
        let warm_up = load(&served, round);
        assert!(warm_up.iter().all(|&s| s == 200 || s == 503), "{warm_up:?}");
    }
    let mut rss = vec![rss_kb(pid)];
    let start = Instant::now();
    let mut statuses = Vec::new();
    for round in 2..=3 {
        statuses.extend(load(&served, round));
        rss.push(rss_kb(pid));
    }
    let seconds = start.elapsed().as_secs_f64();
    let count = |s: u16| statuses.iter().filter(|&&x| x == s).count();
    assert_eq!(statuses.len(), 1000);
    let (ok, busy) = (count(200), count(503));
    let other: Vec<&u16> = statuses.iter().filter(|&&s| s != 200 && s != 503).collect();
    assert!(other.is_empty(), "answered 200, or 503 when the queue is full; also {} others: {other:?}", other.len());
    assert!(ok >= statuses.len() * 9 / 10, "{ok} of {} answered 200", statuses.len());
    eprintln!(
        "1000 requests from 50 clients in {seconds:.1} s ({:.0}/s): {ok} × 200, {busy} × 503; RSS after the warm-up \
         and after each 500: {rss:?} kB",
        statuses.len() as f64 / seconds,
    );
    let stats = served.stats();
    assert_eq!((&stats["queued"], &stats["in_flight"]), (&0.into(), &0.into()), "{stats}");
    // At 96², one image leaked per render would be 27 kB × 400 renders = 11 MB.
    let (warm, peak) = (rss[0], *rss.iter().max().unwrap());
    assert!(peak <= warm + 8 * 1024, "RSS grew from {warm} kB to {peak} kB over 1000 requests: {rss:?}");
}

/// `bumpmap render`'s PNG of the server's scene with `sets`, as RGBA8 (alpha 255: the file is RGB).
fn rendered_rgba(dir: &std::path::Path, sets: &[&str], convention: &str) -> Vec<u8> {
    let out = dir.join(format!("{convention}.png"));
    let mut args = vec!["render", "--convention", convention, "-o", out.to_str().unwrap()];
    args.extend(sets.iter().flat_map(|s| ["--set", *s]));
    let o = common::bumpmap(&args);
    assert!(o.status.success(), "{}", common::stderr(&o));
    let decoded = image::open(&out).unwrap();
    assert_eq!(decoded.color(), image::ColorType::Rgb8, "render writes RGB");
    decoded.to_rgba8().into_raw()
}

#[test]
fn render_rgba_is_the_pixels_render_writes_unencoded_one_or_both_conventions_in_one_body_and_needs_the_token() {
    let dir = tempfile::tempdir().unwrap();
    // Not the default scene: another pattern, size, time and light.
    let sets =
        ["width=80", "height=56", "bump.pattern=ripple-radial", "bump.time=0.4", "light.position=[0.4, -0.2, -2.5]"];
    let query: String = sets.iter().map(|s| format!("&set={}", urlencoding::encode(s))).collect();
    let served = Served::start(&[]);
    let local = rendered_rgba(dir.path(), &sets, "surface-local");
    let eye = rendered_rgba(dir.path(), &sets, "eye");
    assert_ne!(local, eye, "the two conventions differ on this scene");
    assert_eq!(local.len(), 80 * 56 * 4);

    for (convention, expected, images) in [
        ("eye", eye.clone(), "eye"),
        ("surface-local", local.clone(), "surface-local"),
        ("both", [local.clone(), eye.clone()].concat(), "surface-local, eye"),
    ] {
        let reply = served.get(&format!("/render.rgba?convention={convention}{query}"));
        assert_eq!(reply.status, 200, "{convention}: {}", reply.text());
        assert_eq!(reply.header("content-type"), Some("application/octet-stream"));
        let head = ["x-width", "x-height", "x-images"].map(|h| reply.header(h));
        assert_eq!(head, [Some("80"), Some("56"), Some(images)], "{convention}");
        assert!(reply.body == expected, "{convention}: byte for byte render's pixels, {} bytes", reply.body.len());
        assert!(reply.header("server-timing").unwrap().starts_with("queue;dur="), "{convention}");
    }
    // Without convention=, the scene's own (the default scene's: surface-local).
    assert!(served.get(&format!("/render.rgba?{}", &query[1..])).body == local);

    // Like every route: the token, or nothing.
    let path = format!("/render.rgba?convention=both{query}");
    let without = Request::new("GET", path.clone()).send(served.addr);
    let wrong = Request::new("GET", format!("{path}&token={}", "0".repeat(64))).send(served.addr);
    for reply in [without, wrong] {
        assert_eq!(reply.status, 403, "{}", reply.text());
        assert!(reply.text().contains("the token is missing or wrong"), "{}", reply.text());
        assert!(reply.body.len() < 200, "no pixels");
    }
    let bad = served.get(&format!("/render.rgba?convention=all{query}"));
    assert_eq!((bad.status, bad.text().trim()), (400, "convention=all: expected surface-local, eye or both"));
    assert_eq!(served.get("/render.rgba?set=bump.period=0").status, 422, "a bad scene, as /render.png");
}

#[test]
fn a_superseded_render_already_on_the_gpu_is_still_answered_and_one_still_queued_is_dropped() {
    let served = Served::start(&[]);
    // 4096² (the default budget): long enough on lavapipe for the next requests to queue behind it.
    let big = "set=width=4096&set=height=4096";
    let first = served.get_in_background(&format!("/render.rgba?client=page-1&seq=1&{big}"));
    served.wait_for("the first render to be at work", |s| s["in_flight"] == 1);
    let second = served.get_in_background(&format!("/render.rgba?client=page-1&seq=2&{big}"));
    served.wait_for("the second to wait behind it", |s| s["queued"] == 1);
    let third = served.get(&format!("/render.rgba?client=page-1&seq=3&{SMALL}"));
    assert_eq!((third.status, third.header("x-width")), (200, Some("96")));
    let (first, second) = (first.join().unwrap(), second.join().unwrap());
    assert_eq!((first.status, first.body.len()), (200, 4096 * 4096 * 4), "begun: its answer is sent");
    assert_eq!((second.status, second.text().trim()), (409, "superseded by seq 3"), "never started");
    let stats = served.wait_for("the queue to drain", |s| s["queued"] == 0 && s["in_flight"] == 0);
    assert_eq!((&stats["rendered"], &stats["superseded"]), (&2.into(), &1.into()), "{stats}");
}
