//! The thin Vulkan layer (raw `ash`). It knows nothing of scenes, bumps or
//! conventions: it takes plain values — SPIR-V programs with a vertex layout and
//! specialization constants (a pipeline key), vertex and index bytes (geometry),
//! uniform bytes and a target size (a draw) — and gives back pixels ([`Pixels`]).
//! `crate::render` maps a scene onto these, and is the only user of the types that
//! hold Vulkan objects: they are crate-private.
//!
//! - `context`: instance, device choice, device, queue, allocator; the one owner.
//! - [`drivers`]: the drivers known by name (lavapipe, SwiftShader), their ICD
//!   manifests and identities, and what the loader is told of them.
//! - `frames`: the ring of frames in flight, [`Ticket`]s, deferred destruction.
//! - `pipeline`: the pipeline cache.
//! - `buffer`, `image`, `target`, `geometry`, `texture` (sampled textures and the
//!   material set that binds them): resources; `validation`: the debug
//!   messenger; `conv`: all enum and format mapping; [`fault`]: faults tests inject.
//!
//! Lifetimes: every object is created from the context and destroyed by a consuming
//! `destroy(self, ctx)` before the context drops. Destroying is `unsafe`, with a
//! `# Safety` section, wherever a frame in flight could still use the object (as
//! wgpu-hal's `destroy_buffer`): the ring knows which frames are done, and its owner
//! knows when the device is idle. A buffer or image that is dropped instead of
//! destroyed trips a debug assertion, and the allocator's report of what is still
//! live at teardown is counted as a failure by the [`ValidationMonitor`].
#![deny(unsafe_op_in_unsafe_fn)]
#![warn(clippy::undocumented_unsafe_blocks)]

mod buffer;
mod context;
pub(crate) mod conv;
pub mod drivers;
mod error;
#[doc(hidden)]
pub mod fault;
mod frames;
mod geometry;
mod image;
mod pipeline;
mod target;
mod texture;
mod validation;

pub use context::{
    device_label, list_devices, DeviceChoice, DeviceInfo, DeviceListing, ReadbackPath, DEFAULT_WAIT_TIMEOUT,
};
pub use error::GpuError;
pub use frames::{Ticket, DEFAULT_FRAMES_IN_FLIGHT, MAX_FRAMES_IN_FLIGHT};
pub use target::Pixels;
pub use validation::{Validation, ValidationMonitor};

pub(crate) use context::{Context, ContextOptions};
pub(crate) use conv::{VertexFormat, Winding};
pub(crate) use frames::{Draw, FrameRing, Garbage};
pub(crate) use geometry::Geometry;
pub(crate) use pipeline::{PipelineKey, Pipelines, Program, VertexAttribute, MAX_SPECIALIZATION};
pub(crate) use texture::{Material, TextureDesc};
