//! # bumpmap
//!
//! Renders procedurally bump-mapped surfaces offscreen with Vulkan (raw `ash`, GLSL
//! compiled to SPIR-V by `build.rs`) in the two coordinate conventions of the
//! classic bump-mapping problem, so they can be compared with each other and with
//! an exact CPU answer ([`reference`](mod@reference), [`compare`](mod@compare)).
//!
//! | | [`Convention::SurfaceLocal`](scene::Convention) (Orange Book) | [`Convention::Eye`](scene::Convention) (mjb's notes) |
//! |---|---|---|
//! | converted | light and eye vectors, eye → (s,t,h), rows B,T,N | bump normal, (s,t,h) → eye, columns B,T,N |
//! | where | per vertex, then interpolated | per fragment |
//!
//! Frame naming: this crate follows the seed notes — **B** is the direction of
//! increasing s, **T** of increasing t, **N** the normal. The Orange Book calls the
//! same vectors t, b, n; glTF/MikkTSpace call them tangent, bitangent, normal.
//!
//! ## Layout
//! The data flows scene → mesh → GPU render → image → compare/report:
//! - pure, tested without a GPU: [`scene`] (plain data, strict TOML parsing,
//!   overrides), [`math`] (bump, frame, shading, meshes with their exact surfaces,
//!   the camera's pixel → ray mapping), [`output`] (atomic file writes), [`png_io`]
//!   (every PNG read and written, with its record of how it was made),
//!   [`bench`](mod@bench) (the timing report), [`reference`](mod@reference) (the
//!   exact CPU rendering on the analytic surfaces: the ground truth), [`metrics`]
//!   (pairwise errors over the pixels both images cover, coverage mismatch),
//!   [`report`] (heatmaps, sheets, JSON, HTML, CSV, plots), [`diff`](mod@diff)
//!   (pixelmatch-exact image comparison);
//! - [`gpu`]: the thin Vulkan layer, which knows nothing of scenes;
//! - [`render`]: maps a scene onto the GPU layer, with frames in flight;
//! - [`compare`](mod@compare): renderer + reference + metrics + error attribution,
//!   for one scene and over a grid (`compare::sweep`);
//! - [`regress`](mod@regress): suites of scenes held to their golden images, for CI
//!   (suite discovery, tolerances, the run, JUnit XML, the HTML report);
//! - [`serve`]: the local web server of `bumpmap serve`, its page and its API.
//!
//! ## Example
//! One renderer, many frames: the device, pipelines and frame slots are created
//! once. [`render::Renderer::stream`] keeps several frames in flight.
//! ```
//! use bumpmap::render::{Renderer, RendererOptions, Variant};
//! use bumpmap::scene::Scene;
//!
//! # fn main() -> Result<(), Box<dyn std::error::Error>> {
//! let mut renderer = Renderer::new(&RendererOptions::default())?;
//! let mut scene = Scene::parse(
//!     bumpmap::scene::DEFAULT_SCENE_TOML,
//!     "default",
//!     &["width=64".into(), "height=64".into()],
//! )?;
//! let base = scene.bump.clone();
//! let frames: Vec<Scene> = (0..3)
//!     .map(|n| {
//!         scene.bump = base.at_time(n as f64 / 24.0);
//!         scene.clone()
//!     })
//!     .collect();
//! // Each frame goes in with a tag (here its number) and comes back with it.
//! let mut sizes = Vec::new();
//! renderer.stream(frames.iter().enumerate().map(|(n, s)| (s, Variant::EYE, n)), |n, pixels| {
//!     sizes.push((n, pixels.width, pixels.height));
//!     Ok::<_, bumpmap::render::RenderError>(())
//! })?;
//! assert_eq!(sizes, [(0, 64, 64), (1, 64, 64), (2, 64, 64)]);
//! # Ok(()) }
//! ```

#![warn(missing_docs)]

pub mod asset;
pub mod bench;
pub mod compare;
pub mod diff;
pub mod gpu;
pub mod huge_pages;
pub mod jobs;
pub mod math;
pub mod memory;
pub mod metrics;
pub mod output;
pub mod png_io;
pub mod reference;
pub mod regress;
pub mod render;
pub mod report;
pub mod scene;
pub mod serve;
