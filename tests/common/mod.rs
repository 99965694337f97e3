//! Helpers shared by the integration tests.
#![allow(dead_code)] // each test crate uses its own subset

use bumpmap::gpu::drivers::{KnownDriver, KNOWN_DRIVERS, LAVAPIPE, SWIFTSHADER};
use bumpmap::render::{DeviceChoice, Renderer, RendererOptions, Validation};
use bumpmap::scene::Scene;
use glam::{DQuat, DVec3};

/// A driver the GPU tests run on: lavapipe or SwiftShader.
pub type Driver = &'static KnownDriver;

/// The drivers every GPU test runs on, the default first.
pub const DRIVERS: [Driver; 2] = KNOWN_DRIVERS;

/// Runs the GPU test `fn NAME(driver: Driver)` once per driver, as the tests
/// `NAME::llvmpipe` and `NAME::swiftshader`: a failure's name says which driver it
/// ran on, and `cargo test swiftshader` runs one driver's.
#[macro_export]
macro_rules! on_each_driver {
    ($name:ident) => {
        mod $name {
            #[test]
            fn llvmpipe() {
                super::$name(&bumpmap::gpu::drivers::LAVAPIPE);
                $crate::common::no_validation_failures();
            }
            #[test]
            fn swiftshader() {
                super::$name(&bumpmap::gpu::drivers::SWIFTSHADER);
                $crate::common::no_validation_failures();
            }
        }
    };
}

/// Asserts, after a GPU test, that the validation layer (with synchronization
/// validation and best practices) and the allocator's leak check have counted
/// nothing in this process so far, every renderer's teardown included, and
/// prints the count (`--nocapture` shows it). Tests share the process, so a
/// message fails the test that made it or one that ends after it: the suite
/// passes only with none at all.
pub fn no_validation_failures() {
    let n = bumpmap::gpu::validation_failures_in_process();
    println!("validation messages counted in this process: {n}");
    assert_eq!(
        n,
        0,
        "validation messages counted (see the log lines above); ignored by ID: {:?}",
        bumpmap::gpu::IGNORED_MESSAGES.map(|(id, _)| id)
    );
}

/// Renderer options on `driver` with the validation layer required.
pub fn options(driver: Driver) -> RendererOptions {
    RendererOptions { device: DeviceChoice::Driver(driver), validation: Validation::Required, ..Default::default() }
}

/// A renderer on `driver` with the validation layer required.
pub fn renderer(driver: Driver) -> Renderer {
    renderer_with(&options(driver))
}

/// A renderer with `options`; a failure to start says what to install.
pub fn renderer_with(options: &RendererOptions) -> Renderer {
    Renderer::new(options).unwrap_or_else(|e| {
        panic!(
            "{e}: the GPU tests need lavapipe and SwiftShader with VK_LAYER_KHRONOS_validation (apt-get install \
             mesa-vulkan-drivers vulkan-validationlayers chromium-common; scripts/dev installs them)"
        )
    })
}

/// The value measured for `driver`: a bound that differs between the drivers, each
/// stated and measured where it is used.
pub fn per_driver<T>(driver: Driver, llvmpipe: T, swiftshader: T) -> T {
    match driver.key {
        k if k == LAVAPIPE.key => llvmpipe,
        k if k == SWIFTSHADER.key => swiftshader,
        _ => panic!("no bound measured for {}", driver.title),
    }
}

/// Seeded random numbers, so every run checks the same points.
pub struct Rng(fastrand::Rng);

impl Rng {
    pub fn new(seed: u64) -> Rng {
        Rng(fastrand::Rng::with_seed(seed))
    }

    /// Uniform in [lo, hi).
    pub fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.0.f64()
    }

    /// Uniform in the cube [-1, 1)³.
    pub fn vec3(&mut self) -> DVec3 {
        DVec3::new(self.range(-1.0, 1.0), self.range(-1.0, 1.0), self.range(-1.0, 1.0))
    }

    /// A rotation about a random axis by a random angle in [-π, π).
    pub fn rotation(&mut self) -> DQuat {
        let axis = loop {
            let v = self.vec3();
            if v.length() > 0.1 {
                break v.normalize();
            }
        };
        DQuat::from_axis_angle(axis, self.range(-std::f64::consts::PI, std::f64::consts::PI))
    }
}

/// 100×100 orthographic view of the unit plane (50×50 quads) at eye z = −0.5:
/// pixel centres sit at (s, t) = ((col + ½)/100, 1 − (row + ½)/100). Shared by the
/// GPU tests and the reference's, so both check the very same view.
pub const UNIT_PLANE_VIEW: &str = r#"
width = 100
height = 100
[camera]
projection = "orthographic"
left = 0.0
right = 1.0
bottom = 0.0
top = 1.0
[model]
translate = [0.0, 0.0, -0.5]
[mesh]
shape = "plane"
min = [0.0, 0.0]
max = [1.0, 1.0]
subdivisions = 50
"#;

/// A planar ripple under a directional light from (0, 0.6, 0.8), diffuse only:
/// colour = C·(ka + kd·n·L).
pub const RIPPLE_TAIL: &str = r#"[light]
kind = "directional"
position = [0.0, 0.6, 0.8]
[bump]
pattern = "ripple-planar"
amplitude = 0.01
period = 0.2
angle_deg = 0.0
time = 0.025
[shading]
model = "ads"
color = [0.8, 0.5, 0.2]
ka = 0.1
kd = 0.7
ks = 0.0
"#;

/// The eye-space (x, y) of pixel (col, row)'s centre in `UNIT_PLANE_VIEW`, which is
/// also its (s, t) on the plane.
pub fn unit_plane_pixel_centre(s: &Scene, col: u32, row: u32) -> (f64, f64) {
    ((col as f64 + 0.5) / s.width as f64, 1.0 - (row as f64 + 0.5) / s.height as f64)
}

/// The exact colour, in levels, of pixel (col, row) of `UNIT_PLANE_VIEW`: there
/// (s, t) = (x, y), the frame is the eye axes, and the f64 formulas of
/// `bumpmap::math::bump` and `bumpmap::math::shading` give the answer directly.
pub fn exact_unit_plane_pixel(s: &Scene, col: u32, row: u32) -> [f64; 3] {
    use bumpmap::math::{bump, shading};
    let (x, y) = unit_plane_pixel_centre(s, col, row);
    let p = DVec3::new(x, y, -0.5);
    let n = bump::normal(&s.bump, x, y);
    let c = shading::shade(&s.shading, n, shading::light_vector(&s.light, p, DVec3::Z), shading::view_vector(p));
    [c.x * 255.0, c.y * 255.0, c.z * 255.0]
}

/// Every pattern (planar at 0°, 30° and 90°, radial off-centre, Orange Book, none)
/// × both shading models × both light kinds, on `UNIT_PLANE_VIEW` (100 quads a side):
/// the overrides of each and its scene.
pub fn every_pattern_model_and_light() -> Vec<(Vec<String>, Scene)> {
    let patterns: [&[&str]; 6] = [
        &["bump.pattern=none"],
        &["bump.pattern=ripple-planar", "bump.period=0.2", "bump.amplitude=0.01", "bump.angle_deg=0", "bump.time=0.1"],
        &["bump.pattern=ripple-planar", "bump.period=0.15", "bump.amplitude=0.008", "bump.angle_deg=30"],
        &[
            "bump.pattern=ripple-planar",
            "bump.period=0.25",
            "bump.amplitude=0.02",
            "bump.angle_deg=90",
            "bump.time=0.3",
        ],
        &[
            "bump.pattern=ripple-radial",
            "bump.period=0.2",
            "bump.amplitude=0.01",
            "bump.center=[0.3,0.6]",
            "bump.time=0.2",
        ],
        &["bump.pattern=orange-book", "bump.density=4", "bump.size=0.15"],
    ];
    let models: [&[&str]; 2] = [
        &["shading.model=ads", "shading.ka=0.1", "shading.kd=0.6", "shading.ks=0.5", "shading.shininess=16"],
        &["shading.model=orange-book", "shading.specular_factor=0.5", "shading.specular_exponent=6"],
    ];
    let lights: [&[&str]; 2] = [
        &["light.kind=point", "light.position=[0.2,0.9,0.3]"],
        &["light.kind=directional", "light.position=[-0.3,0.5,0.8]"],
    ];
    // Each variant's keys come from the overrides; start their tables empty.
    let text = UNIT_PLANE_VIEW.to_string() + "[light]\n[bump]\npattern = \"none\"\n[shading]\nmodel = \"ads\"\n";
    let mut out = Vec::new();
    for pattern in patterns {
        for model in models {
            for light in lights {
                let overrides: Vec<String> = ["mesh.subdivisions=100"]
                    .iter()
                    .chain(pattern)
                    .chain(model)
                    .chain(light)
                    .map(|s| s.to_string())
                    .collect();
                let scene = Scene::parse(&text, "test scene", &overrides).unwrap_or_else(|e| panic!("{e}"));
                out.push((overrides, scene));
            }
        }
    }
    out
}

/// Whether pixel (col, row)'s f64 (s, t) lies within 1e-4 of an Orange Book cell edge
/// or bump rim, where f32 may classify it differently.
pub fn near_orange_book_edge(s: &Scene, col: u32, row: u32) -> bool {
    let bumpmap::scene::BumpPattern::OrangeBook { density, size } = s.bump else { return false };
    let (x, y) = unit_plane_pixel_centre(s, col, row);
    let p = [bumpmap::math::bump::fract(density * x) - 0.5, bumpmap::math::bump::fract(density * y) - 0.5];
    let d = p[0] * p[0] + p[1] * p[1];
    (d - size).abs() < 1e-4 || p.iter().any(|c| c.abs() > 0.5 - 1e-4)
}

/// Unit sphere at z = −3 seen orthographically over [−2, 2]² on 100×100 pixels:
/// a disc of radius 25 pixels, centred (the GPU's and the reference's silhouette tests).
pub const SPHERE_VIEW: &str = r#"
width = 100
height = 100
[camera]
projection = "orthographic"
left = -2.0
right = 2.0
bottom = -2.0
top = 2.0
[model]
translate = [0.0, 0.0, -3.0]
[mesh]
shape = "sphere"
radius = 1.0
[light]
position = [1.0, 1.0, 2.0]
[bump]
pattern = "none"
[shading]
model = "ads"
"#;

pub mod webdriver;

/// What headless Chromium runs with in the tests, as root, on this machine's closed
/// network (its background services would otherwise try to reach it and fail).
pub const CHROMIUM_ARGS: [&str; 8] = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
];

/// Runs headless Chromium on the page at `page` with `extra` options (e.g.
/// `--dump-dom`, `--screenshot=…`), in a fresh profile, with the options this
/// machine's closed network needs, and gives it `budget_ms` of virtual time for
/// the page's scripts. Debian's `chromium`; `scripts/dev` installs it.
pub fn chromium(page: &std::path::Path, extra: &[&str], budget_ms: u32) -> std::process::Output {
    let profile = tempfile::tempdir().unwrap();
    let o = std::process::Command::new("chromium")
        .args(CHROMIUM_ARGS)
        .arg(format!("--virtual-time-budget={budget_ms}"))
        .arg(format!("--user-data-dir={}", profile.path().display()))
        .args(extra)
        .arg(format!("file://{}", page.canonicalize().unwrap().display()))
        .stdin(std::process::Stdio::null())
        .output()
        .unwrap_or_else(|e| {
            panic!("cannot run chromium ({e}): `scripts/dev test` installs it (apt-get install chromium)")
        });
    assert!(o.status.success(), "chromium {extra:?}: {}", String::from_utf8_lossy(&o.stderr));
    o
}

/// Runs the bumpmap binary with validation required (commands without a device
/// ignore it).
/// Variables from outside that change what bumpmap does (a CI job's `CI`, a
/// scheduler's array index): cleared, so that a test run inside a CI job or a
/// Slurm or Kubernetes job sees what a user at a terminal sees.
const OUTSIDE_VARS: [&str; 7] = [
    "CI",
    "SLURM_ARRAY_TASK_ID",
    "SLURM_ARRAY_TASK_COUNT",
    "SLURM_ARRAY_TASK_MIN",
    "SLURM_ARRAY_TASK_STEP",
    "JOB_COMPLETION_INDEX",
    "BUMPMAP_SHARDS",
];

/// `bumpmap ARGS` with the validation layer required and none of the outside
/// variables; set a folder, variables or pipes on it, then run it.
pub fn command(args: &[&str]) -> std::process::Command {
    let mut command = std::process::Command::new(env!("CARGO_BIN_EXE_bumpmap"));
    command.args(args).env("BUMPMAP_VALIDATE", "1");
    for v in OUTSIDE_VARS {
        command.env_remove(v);
    }
    command
}

/// Runs [`command`] to the end.
pub fn bumpmap(args: &[&str]) -> std::process::Output {
    command(args).output().expect("run bumpmap")
}

/// Runs [`command`] in `dir` to the end.
pub fn bumpmap_in(dir: &std::path::Path, args: &[&str]) -> std::process::Output {
    command(args).current_dir(dir).output().expect("run bumpmap")
}

pub fn stderr(o: &std::process::Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

pub fn stdout(o: &std::process::Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

/// The names in `dir`, sorted.
pub fn files_in(dir: &std::path::Path) -> Vec<String> {
    let mut names: Vec<String> =
        std::fs::read_dir(dir).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
    names.sort();
    names
}

/// A small tmpfs mounted at a folder for the life of the value: a full disk or a
/// read-only file system made on purpose. The tests run as root (as the quick
/// start does), so mounting must work: it panics saying so if it does not.
pub struct Tmpfs {
    /// Where it is mounted.
    pub path: std::path::PathBuf,
}

impl Tmpfs {
    /// Mounts a tmpfs with `options` (e.g. `size=200k` or `size=1m,ro`) at `path`,
    /// creating the folder.
    pub fn new(path: &std::path::Path, options: &str) -> Tmpfs {
        std::fs::create_dir_all(path).unwrap();
        let o = std::process::Command::new("mount")
            .args(["-t", "tmpfs", "-o", options, "tmpfs"])
            .arg(path)
            .output()
            .expect("run mount");
        assert!(
            o.status.success(),
            "mounting a tmpfs at {} needs root (the tests run as root, as the quick start does): {}",
            path.display(),
            stderr(&o)
        );
        Tmpfs { path: path.to_path_buf() }
    }

    /// Remounts it with `options` (`size=8m`, `ro`, `rw`), retrying while it is
    /// busy (a file open for writing keeps tmpfs from turning read-only).
    pub fn remount(&self, options: &str) {
        let start = std::time::Instant::now();
        loop {
            let o = std::process::Command::new("mount")
                .args(["-o", &format!("remount,{options}")])
                .arg(&self.path)
                .output()
                .expect("run mount");
            if o.status.success() {
                return;
            }
            assert!(start.elapsed().as_secs() < 20, "cannot remount {} {options}: {}", self.path.display(), stderr(&o));
            std::thread::sleep(std::time::Duration::from_millis(1));
        }
    }
}

impl Drop for Tmpfs {
    fn drop(&mut self) {
        let _ = std::process::Command::new("umount").arg("-l").arg(&self.path).status();
    }
}

/// Every PNG under `dir` (recursively) decodes whole, and no temporary file
/// (`*.tmp`) is left; returns the PNGs' names, sorted.
pub fn whole_pngs(dir: &std::path::Path) -> Vec<String> {
    let mut pngs = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for entry in std::fs::read_dir(&d).unwrap() {
            let path = entry.unwrap().path();
            let name = path.file_name().unwrap().to_string_lossy().into_owned();
            assert!(!name.ends_with(".tmp"), "a temporary file left: {}", path.display());
            if path.is_dir() {
                stack.push(path);
            } else if name.ends_with(".png") {
                image::open(&path).unwrap_or_else(|e| panic!("{}: not a whole PNG: {e}", path.display()));
                pngs.push(name);
            }
        }
    }
    pngs.sort();
    pngs
}
