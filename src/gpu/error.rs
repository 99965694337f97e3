//! The GPU layer's error type: what failed, and what to do about it.

use ash::vk;

/// Debian packages that provide a CPU Vulkan driver and the loader.
pub const DRIVER_PACKAGES: &str = "mesa-vulkan-drivers libvulkan1";

#[derive(Debug, thiserror::Error)]
pub enum GpuError {
    #[error("cannot load the Vulkan loader ({0}); install it with: apt-get install {DRIVER_PACKAGES}")]
    NoLoader(String),
    #[error("no usable Vulkan device{detail}; for the CPU driver (lavapipe) run: apt-get install {DRIVER_PACKAGES}")]
    NoDevice { detail: String },
    #[error("device {wanted:?} not found; available: {available}")]
    DeviceNotFound { wanted: String, available: String },
    #[error(
        "device \"{name}\" supports Vulkan {version}; bumpmap needs Vulkan 1.3 (dynamic rendering, synchronization2)"
    )]
    DeviceTooOld { name: String, version: String },
    #[error("validation was required but {LAYER} is not installed; install it with: apt-get install vulkan-validationlayers")]
    NoValidationLayer,
    #[error("{call} failed: {result}")]
    Vulkan { call: &'static str, result: vk::Result },
    #[error("GPU memory for {what}: {source}")]
    Memory { what: String, source: gpu_allocator::AllocationError },
    #[error("{count} Vulkan validation error(s) in {during}; first: {first}")]
    Validation { count: usize, during: String, first: String },
    #[error("{0}")]
    Limit(String),
}

const LAYER: &str = "VK_LAYER_KHRONOS_validation";

/// `result.vk("vkCreateImage")?` names the failing call in the error.
pub trait VkResultExt<T> {
    fn vk(self, call: &'static str) -> Result<T, GpuError>;
}

impl<T> VkResultExt<T> for Result<T, vk::Result> {
    fn vk(self, call: &'static str) -> Result<T, GpuError> {
        self.map_err(|result| GpuError::Vulkan { call, result })
    }
}
