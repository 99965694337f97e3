//! # bumpmap
//!
//! Renders procedurally bump-mapped surfaces offscreen with Vulkan (raw `ash`, GLSL
//! compiled to SPIR-V by `build.rs`) in the two coordinate conventions of the
//! classic bump-mapping problem, so they can be compared with each other and, later,
//! with an exact CPU answer.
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
//! - pure, tested without a GPU: [`scene`] (TOML scenes), [`math`] (bump, frame,
//!   shading, meshes with their exact surfaces, the camera),
//!   [`output`] (atomic PNG writes), [`bench`](mod@bench) (timing report),
//!   [`diff`](mod@diff) (pixelmatch-exact image comparison);
//! - the thin Vulkan layer: [`gpu`]; the batch renderer on top: [`render`].
//!
//! ## Example
//! One renderer, many frames: the device, pipelines and target are created once.
//! ```
//! use bumpmap::render::{Renderer, RendererOptions, Shader};
//! use bumpmap::scene::{Convention, Scene};
//!
//! # fn main() -> Result<(), Box<dyn std::error::Error>> {
//! let mut renderer = Renderer::new(&RendererOptions::default())?;
//! let mut scene = Scene::parse(
//!     bumpmap::scene::DEFAULT_SCENE_TOML,
//!     "default",
//!     &["width=64".into(), "height=64".into()],
//! )?;
//! let base = scene.bump;
//! for frame in 0..3 {
//!     scene.bump = base.at_time(frame as f64 / 24.0);
//!     let local = renderer.render_with(&scene, Shader::Convention(Convention::SurfaceLocal))?;
//!     let eye = renderer.render_with(&scene, Shader::Convention(Convention::Eye))?;
//!     assert_eq!(local.dimensions(), (64, 64));
//!     assert_eq!(eye.dimensions(), (64, 64));
//! }
//! # Ok(()) }
//! ```

pub mod bench;
pub mod diff;
pub mod gpu;
pub mod math;
pub mod output;
pub mod render;
pub mod scene;
