//! `bumpmap serve`: the interactive comparison page and its HTTP API
//! (`bumpmap::serve`, `docs/serve.md`). The URL with its token is the first line on
//! stdout; SIGINT or SIGTERM stops the server cleanly (exit 0).

use super::{interrupt, Outcome, SceneInput};
use anyhow::{Context as _, Result};
use bumpmap::render::RendererOptions;
use bumpmap::serve::{ServeError, ServeOptions, Server, ServerScene, DEFAULT_MAX_PIXELS};
use std::net::{IpAddr, Ipv4Addr, SocketAddr};
use std::path::{Path, PathBuf};
use std::time::Duration;

#[derive(clap::Args)]
pub struct ServeArgs {
    #[command(flatten)]
    input: SceneInput,
    /// The port to listen on; 0 picks a free one (the printed URL names it).
    #[arg(long, default_value_t = 8731)]
    port: u16,
    /// The address to listen on; anything but loopback makes the page reachable from the network.
    #[arg(long, value_name = "ADDR", default_value_t = IpAddr::V4(Ipv4Addr::LOCALHOST))]
    bind: IpAddr,
    /// Open the page in a browser (with xdg-open).
    #[arg(long)]
    open: bool,
    /// The folder files are read from (default: the scene file's folder, or the current one).
    #[arg(long, value_name = "DIR")]
    root: Option<PathBuf>,
    /// The largest width × height one request may render.
    #[arg(long, value_name = "N", default_value_t = DEFAULT_MAX_PIXELS,
          value_parser = clap::value_parser!(u64).range(1..))]
    max_pixels: u64,
    #[command(flatten)]
    pub(super) device: super::DeviceArgs,
}

pub fn run(args: ServeArgs, options: RendererOptions) -> Result<Outcome> {
    interrupt::stops_itself();
    let scene = server_scene(&args)?;
    let root = match (&args.root, &args.input.scene) {
        (Some(root), _) => root.clone(),
        (None, Some(file)) => file.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new(".")).into(),
        (None, None) => ".".into(),
    };
    let scene = ServerScene { file: relative_to(args.input.scene.as_deref(), &root), ..scene };
    if !args.bind.is_loopback() {
        eprintln!(
            "bumpmap: warning: --bind {}: the page and its API are reachable from the network, guarded by the token \
             alone (the default, 127.0.0.1, is this machine only)",
            args.bind
        );
    }
    let bind = SocketAddr::new(args.bind, args.port);
    let server = Server::start(ServeOptions { scene, root, bind, max_pixels: args.max_pixels, renderer: options })
        .map_err(|e| match e {
            ServeError::Bind { .. } if args.port != 0 => {
                anyhow::Error::new(e).context(format!("--port {}: in use? --port 0 picks a free port", args.port))
            }
            e => e.into(),
        })?;
    let url = server.url();
    super::print(&format!("{url}\n"));
    eprintln!("bumpmap: serving on {} (Ctrl-C stops)", server.local_addr());
    if args.open {
        open_browser(&url);
    }
    server.run(signalled())?;
    eprintln!("bumpmap: stopped");
    Ok(Outcome::Success)
}

/// The scene as given: its file's text and name, or the built-in default.
fn server_scene(args: &ServeArgs) -> Result<ServerScene> {
    let overrides = args.input.overrides.clone();
    Ok(match &args.input.scene {
        Some(path) => ServerScene {
            text: std::fs::read_to_string(path)
                .with_context(|| format!("{}: cannot read the scene file", path.display()))?,
            origin: path.display().to_string(),
            overrides,
            name: path.file_stem().map_or("scene".into(), |s| s.to_string_lossy().into_owned()),
            file: None,
        },
        None => ServerScene {
            text: bumpmap::scene::DEFAULT_SCENE_TOML.into(),
            origin: "built-in default scene".into(),
            overrides,
            name: "default".into(),
            file: None,
        },
    })
}

/// `file` relative to `root`, when it is under it.
fn relative_to(file: Option<&Path>, root: &Path) -> Option<String> {
    let (file, root) = (file?.canonicalize().ok()?, root.canonicalize().ok()?);
    file.strip_prefix(root).ok().map(|p| p.to_string_lossy().into_owned())
}

/// Resolves on SIGINT or SIGTERM (noted by the handler every command has).
async fn signalled() {
    while interrupt::signal().is_none() {
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
    eprintln!("bumpmap: stopping (a second signal stops at once)");
}

/// Opens `url` with xdg-open, when it is installed.
fn open_browser(url: &str) {
    let found = std::env::var_os("PATH")
        .is_some_and(|path| std::env::split_paths(&path).any(|dir| dir.join("xdg-open").is_file()));
    if !found {
        eprintln!("bumpmap: --open: xdg-open is not installed; open the URL above yourself");
        return;
    }
    let spawned = std::process::Command::new("xdg-open")
        .arg(url)
        .stdin(std::process::Stdio::null())
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn();
    if let Err(e) = spawned {
        eprintln!("bumpmap: --open: cannot run xdg-open: {e}");
    }
}
