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
    /// Require the layer with synchronization validation and the best-practices
    /// checks, or fail to start; any validation error or warning (but those
    /// [`IGNORED_MESSAGES`] lists) fails the frame that produced it (`--validate`, tests).
    Required,
}

pub(crate) const LAYER_NAME: &CStr = c"VK_LAYER_KHRONOS_validation";

/// Best-practices messages that are not counted, by message ID, each with why.
/// Everything else the layer warns of counts as a failure.
pub const IGNORED_MESSAGES: [(&str, &str); 1] = [(
    "UNASSIGNED-BestPractices-vkCreateInstance-specialuse-extension-debugging",
    "VK_EXT_debug_utils and VK_EXT_validation_features are enabled only when validating, which is the \
     debugging use they are meant for",
)];

/// Whether the message with this ID is one of [`IGNORED_MESSAGES`].
fn ignored(id: &str) -> bool {
    IGNORED_MESSAGES.iter().any(|(ignored, _)| *ignored == id)
}

/// Validation failures counted in this process, by every context together (what
/// a test suite asserts to be zero at the end of each test); never reset.
static REPORTED: AtomicUsize = AtomicUsize::new(0);

/// The validation errors and warnings (and teardown leaks) counted so far in
/// this process, by every context together.
pub fn validation_failures_in_process() -> usize {
    REPORTED.load(Ordering::SeqCst)
}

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
        REPORTED.fetch_add(1, Ordering::SeqCst);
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
    let id = if data.p_message_id_name.is_null() {
        String::new()
    } else {
        // SAFETY: p_message_id_name is a NUL-terminated string owned by the layer.
        unsafe { CStr::from_ptr(data.p_message_id_name) }.to_string_lossy().into_owned()
    };
    let message = if data.p_message.is_null() {
        String::from("(no message)")
    } else {
        // SAFETY: p_message is a NUL-terminated string owned by the layer.
        unsafe { CStr::from_ptr(data.p_message) }.to_string_lossy().into_owned()
    };
    // Errors, and warnings from the validation and best-practices checks
    // themselves (not the loader's general chatter), count as failures, but the
    // best-practices messages IGNORED lists.
    let counts = !ignored(&id)
        && (severity.contains(vk::DebugUtilsMessageSeverityFlagsEXT::ERROR)
            || (severity.contains(vk::DebugUtilsMessageSeverityFlagsEXT::WARNING)
                && types.intersects(
                    vk::DebugUtilsMessageTypeFlagsEXT::VALIDATION | vk::DebugUtilsMessageTypeFlagsEXT::PERFORMANCE,
                )));
    if ignored(&id) {
        log::debug!("vulkan {types:?} [{id}] (ignored, see validation::IGNORED_MESSAGES): {message}");
    } else if counts {
        log::error!("vulkan {types:?} [{id}]: {message}");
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
