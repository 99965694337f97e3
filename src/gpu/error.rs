//! The GPU layer's error type: what failed, the Vulkan or allocator error behind it,
//! and what to do about it.
//!
//! Results are sorted the way a caller needs to react to them (as wgpu-hal's
//! `DeviceError` does): out of memory (try a smaller image, fewer frames in flight),
//! device lost (the device is gone: end the command, name the frame), a wait that
//! ran past its bound, and the rest, each keeping its source error.

use ash::vk;
use std::time::Duration;

/// Debian packages that provide a CPU Vulkan driver and the loader.
pub const DRIVER_PACKAGES: &str = "mesa-vulkan-drivers libvulkan1";
/// The Khronos validation layer and the Debian package that has it.
pub(crate) const LAYER: &str = "VK_LAYER_KHRONOS_validation";

#[derive(Debug, thiserror::Error)]
pub enum GpuError {
    #[error("cannot load the Vulkan loader; install it with: apt-get install {DRIVER_PACKAGES}")]
    NoLoader(#[source] ash::LoadingError),
    #[error("no usable Vulkan device{detail}; for the CPU driver (lavapipe) run: apt-get install {DRIVER_PACKAGES}")]
    NoDevice { detail: String },
    /// `--device` matched nothing. The one wording for this everywhere.
    #[error("no Vulkan device matches --device {wanted:?}; available: {available}; use an index or part of a name (see `bumpmap info`)")]
    DeviceNotFound { wanted: String, available: String },
    #[error(
        "device \"{name}\" supports Vulkan {version}; bumpmap needs Vulkan 1.3 (dynamic rendering, synchronization2)"
    )]
    DeviceTooOld { name: String, version: String },
    #[error("validation was required but {LAYER} is not installed; install it with: apt-get install vulkan-validationlayers")]
    NoValidationLayer,
    #[error(
        "validation was required but the installed {LAYER} does not offer VK_EXT_validation_features, so \
         synchronization validation cannot be enabled; install a newer vulkan-validationlayers"
    )]
    NoSyncValidation,
    /// Host or device memory ran out in `call`.
    #[error("out of {kind} memory in {call} ({what}); try a smaller image or fewer frames in flight")]
    OutOfMemory {
        call: &'static str,
        kind: &'static str,
        what: String,
        #[source]
        source: Box<dyn std::error::Error + Send + Sync>,
    },
    /// The device is gone; nothing more can be rendered on it.
    #[error("the Vulkan device was lost in {call} while {during}; the driver reset or crashed: rerun the command")]
    DeviceLost {
        call: &'static str,
        during: String,
        #[source]
        source: vk::Result,
    },
    /// A fence wait ran past its bound.
    #[error("{during} did not finish within {after:?}; the device may be hung or overloaded (raise --gpu-timeout)")]
    Timeout { during: String, after: Duration },
    #[error("{call} failed")]
    Vulkan {
        call: &'static str,
        #[source]
        source: vk::Result,
    },
    #[error("GPU memory for {what}")]
    Allocation {
        what: String,
        #[source]
        source: gpu_allocator::AllocationError,
    },
    #[error("{count} Vulkan validation error(s) in {during}; first: {first}")]
    Validation { count: usize, during: String, first: String },
    /// Something the caller asked for that the device cannot do.
    #[error("{0}")]
    Unsupported(String),
    /// A programming error in the caller: e.g. more frames submitted than slots.
    #[error("{0}")]
    Usage(String),
}

impl GpuError {
    /// Sorts a failed call's result: out-of-memory and device-lost get their own
    /// variants, everything else is [`GpuError::Vulkan`].
    pub(crate) fn from_vk(call: &'static str, result: vk::Result, during: impl FnOnce() -> String) -> GpuError {
        match result {
            vk::Result::ERROR_OUT_OF_HOST_MEMORY => {
                GpuError::OutOfMemory { call, kind: "host", what: during(), source: Box::new(result) }
            }
            vk::Result::ERROR_OUT_OF_DEVICE_MEMORY => {
                GpuError::OutOfMemory { call, kind: "device", what: during(), source: Box::new(result) }
            }
            vk::Result::ERROR_DEVICE_LOST => GpuError::DeviceLost { call, during: during(), source: result },
            _ => GpuError::Vulkan { call, source: result },
        }
    }

    /// An allocator failure; running out of memory is [`GpuError::OutOfMemory`].
    pub(crate) fn allocation(what: &str, source: gpu_allocator::AllocationError) -> GpuError {
        match source {
            gpu_allocator::AllocationError::OutOfMemory => GpuError::OutOfMemory {
                call: "gpu-allocator allocate",
                kind: "device",
                what: what.to_string(),
                source: Box::new(source),
            },
            source => GpuError::Allocation { what: what.to_string(), source },
        }
    }

    /// Whether the device is gone (every later call will fail too).
    pub fn is_device_lost(&self) -> bool {
        matches!(self, GpuError::DeviceLost { .. })
    }
}

/// `result.vk("vkCreateImage")?` names the failing call in the error.
pub trait VkResultExt<T> {
    fn vk(self, call: &'static str) -> Result<T, GpuError>;
}

impl<T> VkResultExt<T> for Result<T, vk::Result> {
    fn vk(self, call: &'static str) -> Result<T, GpuError> {
        self.map_err(|result| GpuError::from_vk(call, result, || call.to_string()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn results_are_sorted_into_memory_device_lost_and_the_rest() {
        let during = || "frame 3".to_string();
        let oom = GpuError::from_vk("vkQueueSubmit", vk::Result::ERROR_OUT_OF_DEVICE_MEMORY, during);
        assert!(matches!(oom, GpuError::OutOfMemory { kind: "device", .. }), "{oom:?}");
        assert!(oom.to_string().contains("smaller image"), "{oom}");
        let lost = GpuError::from_vk("vkWaitForFences", vk::Result::ERROR_DEVICE_LOST, during);
        assert!(lost.is_device_lost());
        assert!(lost.to_string().contains("while frame 3"), "{lost}");
        let other = GpuError::from_vk("vkCreateImage", vk::Result::ERROR_FORMAT_NOT_SUPPORTED, during);
        assert!(matches!(other, GpuError::Vulkan { .. }));
        // The source is kept for `{:#}` chains.
        let source = std::error::Error::source(&other).map(|s| s.to_string());
        assert_eq!(source.as_deref(), Some("Requested format is not supported on this device"));
    }
}
