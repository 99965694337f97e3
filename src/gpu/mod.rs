//! The thin Vulkan layer (raw `ash`): a device owner, buffers, images, the offscreen
//! target, pipelines and the uniform block. Nothing here knows about bump maps
//! beyond the shader interface; `crate::render` wires a scene through it.
//!
//! Lifetimes: [`Context`] owns the device; every other object is created from it
//! and destroyed by consuming `destroy(self, ctx)` before the context drops.

mod buffer;
mod context;
pub(crate) mod conv;
mod error;
mod image;
pub(crate) mod pipeline;
mod shaders;
pub(crate) mod target;
pub mod uniforms;
mod validation;

pub(crate) use buffer::Buffer;
pub use context::{Context, ContextOptions, DeviceChoice, DeviceInfo, DeviceListing};
pub use conv::Shader;
pub(crate) use error::VkResultExt;
pub use error::{GpuError, DRIVER_PACKAGES};
pub use validation::{Validation, ValidationMonitor};
