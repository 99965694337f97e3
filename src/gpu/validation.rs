//! Validation-layer messages routed into `log`, with errors counted.
//!
//! The debug messenger's user data points at a [`ValidationLog`] shared by the
//! context, so every message reaches the log and every error is counted; the
//! renderer checks the count after each frame and, when validation is required,
//! turns any error into a failure (as wgpu's tests do).

use ash::vk;
use std::ffi::{c_void, CStr};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;

/// Whether the Khronos validation layer is used.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Validation {
    /// Load no layer (the library's default; fastest).
    #[default]
    Off,
    /// Require the layer with synchronization validation, or fail to start; any
    /// validation error fails the frame that produced it (`--validate`, tests).
    Required,
}

pub(crate) const LAYER_NAME: &CStr = c"VK_LAYER_KHRONOS_validation";

/// What the layer reported that fails a frame under `Validation::Required`.
#[derive(Default)]
pub(crate) struct ValidationLog {
    /// Since the last `take_errors`.
    errors: AtomicUsize,
    /// Since the context was created; never reset.
    total: AtomicUsize,
    first_errors: Mutex<Vec<String>>,
    /// The first few since the context was created; never reset.
    all_errors: Mutex<Vec<String>>,
}

/// Counts the validation failures of one context, and stays valid after it is
/// dropped, so a test can check that tearing the device down was clean too.
#[derive(Clone)]
pub struct ValidationMonitor(pub(crate) std::sync::Arc<ValidationLog>);

impl ValidationMonitor {
    /// Validation errors (and validation warnings) reported so far, and memory
    /// the allocator still held when the device was destroyed.
    pub fn failures(&self) -> usize {
        self.0.total.load(Ordering::SeqCst)
    }

    /// The first few failure messages.
    pub fn messages(&self) -> Vec<String> {
        self.0.all_errors.lock().unwrap_or_else(|e| e.into_inner()).clone()
    }
}

impl ValidationLog {
    /// Takes the errors reported since the last call: their count and the first few.
    pub(crate) fn take_errors(&self) -> (usize, Vec<String>) {
        let count = self.errors.swap(0, Ordering::SeqCst);
        let messages = std::mem::take(&mut *self.first_errors.lock().unwrap_or_else(|e| e.into_inner()));
        (count, messages)
    }

    /// Counts a failure found outside the layer (a memory leak at teardown).
    pub(crate) fn record_failure(&self, message: String) {
        log::error!("{message}");
        self.record_error(message);
    }

    fn record_error(&self, message: String) {
        self.errors.fetch_add(1, Ordering::SeqCst);
        self.total.fetch_add(1, Ordering::SeqCst);
        for list in [&self.first_errors, &self.all_errors] {
            let mut list = list.lock().unwrap_or_else(|e| e.into_inner());
            if list.len() < 8 {
                list.push(message.clone());
            }
        }
    }
}

/// The debug-utils callback. `user_data` is a `*const ValidationLog` that outlives
/// the messenger (the context destroys the messenger first).
pub(crate) unsafe extern "system" fn debug_callback(
    severity: vk::DebugUtilsMessageSeverityFlagsEXT,
    types: vk::DebugUtilsMessageTypeFlagsEXT,
    data: *const vk::DebugUtilsMessengerCallbackDataEXT<'_>,
    user_data: *mut c_void,
) -> vk::Bool32 {
    if std::thread::panicking() || data.is_null() {
        return vk::FALSE;
    }
    // SAFETY: the layer passes a valid callback-data struct for the call's duration.
    let data = unsafe { &*data };
    let message = if data.p_message.is_null() {
        String::from("(no message)")
    } else {
        // SAFETY: p_message is a NUL-terminated string owned by the layer.
        unsafe { CStr::from_ptr(data.p_message) }.to_string_lossy().into_owned()
    };
    // Errors, and warnings from the validation checks themselves (not the loader's
    // general chatter), count as failures.
    let counts = severity.contains(vk::DebugUtilsMessageSeverityFlagsEXT::ERROR)
        || (severity.contains(vk::DebugUtilsMessageSeverityFlagsEXT::WARNING)
            && types.contains(vk::DebugUtilsMessageTypeFlagsEXT::VALIDATION));
    if counts {
        log::error!("vulkan {types:?}: {message}");
        if !user_data.is_null() {
            // SAFETY: user_data is the context's shared ValidationLog (see above).
            unsafe { &*(user_data as *const ValidationLog) }.record_error(message);
        }
    } else if severity.contains(vk::DebugUtilsMessageSeverityFlagsEXT::WARNING) {
        log::warn!("vulkan {types:?}: {message}");
    } else if severity.contains(vk::DebugUtilsMessageSeverityFlagsEXT::INFO) {
        log::debug!("vulkan {types:?}: {message}");
    } else {
        log::trace!("vulkan {types:?}: {message}");
    }
    vk::FALSE
}
