//! `cargo bench --bench serve`: the latency of `bumpmap serve`'s API as the page sees
//! it, from a request's first byte to its answer's last, over loopback: both
//! conventions of a new scene at 512², requested at once as the page requests them
//! after a slider moves; one convention alone; and the exact reference of a new
//! scene. `BUMPMAP_BENCH_SIZE` and `BUMPMAP_BENCH_ROUNDS` change the size and count.

#[path = "../tests/cli/serve/client.rs"]
mod client;

use bumpmap::render::RendererOptions;
use bumpmap::serve::{ServeOptions, Server, ServerScene, DEFAULT_MAX_PIXELS};
use client::Request;
use std::net::SocketAddr;
use std::time::Instant;

fn env_or(name: &str, default: usize) -> usize {
    std::env::var(name).ok().and_then(|v| v.parse().ok()).unwrap_or(default)
}

/// Milliseconds from sending `targets` at once (one connection each) to the last
/// byte of the last answer, and the answers' `Server-Timing` entries.
fn at_once(addr: SocketAddr, targets: &[String]) -> (f64, Vec<(String, f64)>) {
    let start = Instant::now();
    let threads: Vec<_> = targets
        .iter()
        .map(|t| {
            let request = Request::new("GET", t.clone());
            std::thread::spawn(move || request.send(addr))
        })
        .collect();
    let mut timings = Vec::new();
    for t in threads {
        let reply = t.join().unwrap();
        assert_eq!(reply.status, 200, "{}", reply.text());
        for entry in reply.header("server-timing").unwrap_or("").split(", ") {
            if let Some((name, rest)) = entry.split_once(";dur=") {
                timings.push((name.to_string(), rest.split(';').next().unwrap().parse().unwrap()));
            }
        }
    }
    (start.elapsed().as_secs_f64() * 1e3, timings)
}

/// The request-to-last-byte times of `rounds`, and each server-side entry's times.
fn measure(rounds: impl Iterator<Item = (f64, Vec<(String, f64)>)>) -> (Vec<f64>, Vec<(String, Vec<f64>)>) {
    let (mut total, mut entries) = (Vec::new(), Vec::<(String, Vec<f64>)>::new());
    for (ms, timings) in rounds {
        total.push(ms);
        for (name, dur) in timings {
            match entries.iter_mut().find(|(n, _)| *n == name) {
                Some((_, v)) => v.push(dur),
                None => entries.push((name, vec![dur])),
            }
        }
    }
    (total, entries)
}

/// `min / median / p90` of `ms`.
fn summary(ms: &mut [f64]) -> String {
    ms.sort_by(f64::total_cmp);
    let at = |q: f64| ms[((ms.len() - 1) as f64 * q).round() as usize];
    format!("{:6.1} / {:6.1} / {:6.1} ms", ms[0], at(0.5), at(0.9))
}

fn main() {
    // `cargo test --benches` runs this with no `--bench` flag: keep that quick.
    let quick = !std::env::args().any(|a| a == "--bench");
    let size = if quick { 64 } else { env_or("BUMPMAP_BENCH_SIZE", 512) };
    let rounds = if quick { 2 } else { env_or("BUMPMAP_BENCH_ROUNDS", 40) };
    let server = Server::start(ServeOptions {
        scene: ServerScene {
            text: bumpmap::scene::DEFAULT_SCENE_TOML.into(),
            origin: "built-in default scene".into(),
            overrides: vec![format!("width={size}"), format!("height={size}")],
            name: "default".into(),
            file: None,
        },
        root: ".".into(),
        bind: "127.0.0.1:0".parse().unwrap(),
        max_pixels: DEFAULT_MAX_PIXELS,
        renderer: RendererOptions::default(),
    })
    .unwrap_or_else(|e| panic!("{e}"));
    let (addr, token) = (server.local_addr(), server.token().to_string());
    let (stop, stopped) = tokio::sync::oneshot::channel::<()>();
    let serving = std::thread::spawn(move || server.run(async move { drop(stopped.await) }));

    // A new scene each time, as a dragged slider makes: the light moves down.
    let scene = |n: usize| format!("set=light.position=[0.2,0.3,{:.4}]&token={token}", -2.0 - 0.01 * n as f64);
    let pair = |n: usize| {
        ["surface-local", "eye"].map(|c| format!("/render.png?convention={c}&client=bench&seq={n}&{}", scene(n)))
    };
    for n in 0..3 {
        at_once(addr, &pair(n));
    }
    let both = measure((0..rounds).map(|n| at_once(addr, &pair(100 + n))));
    let one = measure((0..rounds).map(|n| at_once(addr, &pair(200 + n)[1..])));
    let reference =
        measure((0..rounds.min(10)).map(|n| at_once(addr, &[format!("/reference.png?{}", scene(300 + n))])));
    println!("bumpmap serve, {size}×{size}, default scene, {rounds} rounds (min / median / p90):");
    for (what, (mut total, entries)) in
        [("both conventions at once", both), ("eye alone", one), ("reference (new scene)", reference)]
    {
        println!("  {what:<25} request to last byte {}", summary(&mut total));
        for (name, mut ms) in entries.into_iter().filter(|(n, _)| n != "total") {
            println!("  {:<25}   server {name:<9}      {}", "", summary(&mut ms));
        }
    }
    stop.send(()).unwrap();
    serving.join().unwrap().unwrap();
}
