//! Test support: faults injected into a context, so the paths a failing device takes
//! can be tested on a device that does not fail. Not part of the API.
//!
//! A fault is armed for the next GPU context (a [`Renderer`]) created on the calling
//! thread, which takes it: it never travels in [`RendererOptions`] or any other
//! options a program passes, and tests running in parallel on their own threads do
//! not see each other's (as std's `set_output_capture` keeps test output apart).
//! The command line arms one from an environment variable, so its own tests can
//! drive the binary into these paths.
//!
//! [`Renderer`]: crate::render::Renderer
//! [`RendererOptions`]: crate::render::RendererOptions

use std::cell::Cell;

/// What goes wrong, and at which frame (the 0-based submission index of the ring)
/// or allocation.
#[doc(hidden)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Fault {
    /// The fence wait of this frame reports `VK_ERROR_DEVICE_LOST`.
    DeviceLost { frame: u64 },
    /// This frame is recorded but never reaches the queue, as if the device hung on
    /// it: its fence is never signalled, so the real wait runs into its bound.
    Hang { frame: u64 },
    /// The allocation with this 0-based index, counting every memory allocation
    /// the context makes (images, buffers) in order, fails as if device memory ran
    /// out (gpu-allocator's `OutOfMemory`). Each allocation is logged at debug
    /// level with its index, so a test can aim at one.
    AllocationFails { allocation: u64 },
}

thread_local! {
    static ARMED: Cell<Option<Fault>> = const { Cell::new(None) };
}

/// Arms `fault` for the next context created on this thread.
#[doc(hidden)]
pub fn inject(fault: Fault) {
    ARMED.with(|armed| armed.set(Some(fault)));
}

/// The fault armed on this thread, disarming it.
pub(crate) fn take() -> Option<Fault> {
    ARMED.with(Cell::take)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_fault_is_taken_once_and_only_on_its_thread() {
        inject(Fault::Hang { frame: 3 });
        assert_eq!(std::thread::spawn(take).join().unwrap(), None, "another thread sees nothing");
        assert_eq!(take(), Some(Fault::Hang { frame: 3 }));
        assert_eq!(take(), None, "the next context runs clean");
    }
}
