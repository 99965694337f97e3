//! The GPU layer's error type: what failed, and the Vulkan or allocator error behind
//! it. What to do about it (a package to install, a flag to change) is the program's
//! to say, which knows its flags and its distribution: the command line adds it.
//!
//! Results are sorted the way a caller needs to react to them (as wgpu-hal's
//! `DeviceError` does): out of memory, device lost (the device is gone: end the
//! command, name the frame), a wait that ran past its bound, and the rest, each
//! keeping its source error.

use ash::vk;
use std::time::Duration;

/// The Khronos validation layer.
pub(crate) const LAYER: &str = "VK_LAYER_KHRONOS_validation";

/// Why the GPU layer failed.
#[derive(Debug, thiserror::Error)]
pub enum GpuError {
    /// No Vulkan loader (libvulkan) could be loaded.
    #[error("cannot load the Vulkan loader (libvulkan)")]
    NoLoader(#[source] ash::LoadingError),
    /// The loader found no driver, or no device with a graphics queue.
    #[error("no usable Vulkan device{detail}")]
    NoDevice {
        /// What was found instead, starting with its separator (`: …`), or empty.
        detail: String,
    },
    /// A [`DeviceChoice`](super::DeviceChoice) matched nothing.
    #[error("no Vulkan device matches {wanted:?}; available: {available}")]
    DeviceNotFound {
        /// The index or name fragment asked for.
        wanted: String,
        /// Every device, as `index: "name"`, or `none`.
        available: String,
    },
    /// A [`DeviceChoice::Driver`](super::DeviceChoice::Driver) whose driver offers no device.
    #[error("no {} device ({}): {why}; available: {available}", driver.title, driver.key)]
    DriverNotFound {
        /// The driver asked for ([`KnownDriver`](super::drivers::KnownDriver)):
        /// lavapipe or SwiftShader.
        driver: &'static super::drivers::KnownDriver,
        /// Why the loader offers none: not installed, or the user chose other drivers.
        why: super::drivers::Absence,
        /// Every device, as `index: "name"`, or `none`.
        available: String,
    },
    /// The device lacks Vulkan 1.3.
    #[error(
        "device \"{name}\" supports Vulkan {version}; bumpmap needs Vulkan 1.3 (dynamic rendering, synchronization2)"
    )]
    DeviceTooOld {
        /// The device's name.
        name: String,
        /// The Vulkan version it supports, `major.minor.patch`.
        version: String,
    },
    /// [`Validation::Required`](super::Validation::Required) without the layer.
    #[error("validation was required but {LAYER} is not installed")]
    NoValidationLayer,
    /// [`Validation::Required`](super::Validation::Required) with a layer too old
    /// for synchronization validation.
    #[error(
        "validation was required but the installed {LAYER} does not offer VK_EXT_validation_features, so \
         synchronization validation cannot be enabled"
    )]
    NoSyncValidation,
    /// Host or device memory ran out in `call`.
    #[error("out of {kind} memory in {call} ({what})")]
    OutOfMemory {
        /// The Vulkan or allocator call that failed (`vkQueueSubmit`).
        call: &'static str,
        /// `host` or `device`.
        kind: &'static str,
        /// What was being created or done.
        what: String,
        /// The Vulkan result or allocator error.
        #[source]
        source: Box<dyn std::error::Error + Send + Sync>,
    },
    /// The device is gone; nothing more can be rendered on it.
    #[error("the Vulkan device was lost in {call} while {during}")]
    DeviceLost {
        /// The call that returned `VK_ERROR_DEVICE_LOST`.
        call: &'static str,
        /// What was being done, e.g. which frame was rendering.
        during: String,
        /// Always `VK_ERROR_DEVICE_LOST`.
        #[source]
        source: vk::Result,
    },
    /// A fence wait ran past its bound.
    #[error("{during} did not finish within {after:?}")]
    Timeout {
        /// What was waited for, e.g. which frame.
        during: String,
        /// The bound the wait ran past.
        after: Duration,
    },
    /// Any other failed Vulkan call.
    #[error("{call} failed")]
    Vulkan {
        /// The failed call (`vkCreateImage`).
        call: &'static str,
        /// Its result.
        #[source]
        source: vk::Result,
    },
    /// The allocator failed for another reason than running out of memory.
    #[error("GPU memory for {what}")]
    Allocation {
        /// The named allocation it was for.
        what: String,
        /// The allocator's error.
        #[source]
        source: gpu_allocator::AllocationError,
    },
    /// The layer reported errors under [`Validation::Required`](super::Validation::Required).
    #[error("{count} Vulkan validation error(s) in {during}; first: {first}")]
    Validation {
        /// Error messages the layer sent.
        count: usize,
        /// What was being done when they were counted.
        during: String,
        /// The first message, whole.
        first: String,
    },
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
pub(crate) trait VkResultExt<T> {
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
        assert_eq!(oom.to_string(), "out of device memory in vkQueueSubmit (frame 3)");
        let lost = GpuError::from_vk("vkWaitForFences", vk::Result::ERROR_DEVICE_LOST, during);
        assert!(lost.is_device_lost());
        assert_eq!(lost.to_string(), "the Vulkan device was lost in vkWaitForFences while frame 3");
        let other = GpuError::from_vk("vkCreateImage", vk::Result::ERROR_FORMAT_NOT_SUPPORTED, during);
        assert!(matches!(other, GpuError::Vulkan { .. }));
        // The source is kept for `{:#}` chains.
        let source = std::error::Error::source(&other).map(|s| s.to_string());
        assert_eq!(source.as_deref(), Some("Requested format is not supported on this device"));
    }
}
