//! The thin Vulkan layer (raw `ash`). It knows nothing of scenes, bumps or
//! conventions: it takes plain values — SPIR-V programs with a vertex layout and
//! specialization constants ([`PipelineKey`]), vertex and index bytes
//! ([`Geometry`]), uniform bytes and a target size ([`Draw`]) — and gives back
//! pixels ([`Pixels`]). `crate::render` maps a scene onto these.
//!
//! - [`Context`]: instance, device choice, device, queue, allocator; the one owner.
//! - [`FrameRing`]: frames in flight, tickets, deferred destruction.
//! - [`Pipelines`]: the pipeline cache.
//! - `buffer`, `image`, `target`: resources; `validation`: the debug messenger;
//!   `conv`: all enum and format mapping.
//!
//! Lifetimes: every object is created from the [`Context`] and destroyed by a
//! consuming `destroy(self, ctx)` before the context drops; a buffer or image that
//! is dropped instead trips a debug assertion, and the allocator's report of what is
//! still live at teardown is counted as a failure by the [`ValidationMonitor`].

mod buffer;
mod context;
pub mod conv;
mod error;
mod frames;
mod geometry;
mod image;
mod pipeline;
mod target;
mod validation;

pub use context::{
    Context, ContextOptions, DeviceChoice, DeviceInfo, DeviceListing, ReadbackPath, DEFAULT_WAIT_TIMEOUT,
    INJECT_DEVICE_LOST_ENV,
};
pub use conv::{VertexFormat, Winding};
pub use error::{GpuError, DRIVER_PACKAGES};
pub use frames::{Draw, FrameRing, Ticket, DEFAULT_FRAMES_IN_FLIGHT, MAX_FRAMES_IN_FLIGHT};
pub use geometry::Geometry;
pub use pipeline::{PipelineKey, Pipelines, Program, VertexAttribute, MAX_SPECIALIZATION};
pub use target::Pixels;
pub use validation::{Validation, ValidationMonitor};
