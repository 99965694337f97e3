//! SIGINT and SIGTERM. The first one is noted, and the running command stops after
//! the file it is writing (each command checks [`check`] between files), then exits
//! with 128 + the signal number. A second one removes the temporary files being
//! written at once and exits, so even an impatient Ctrl-C leaves no `.tmp` behind.

use signal_hook::consts::{SIGINT, SIGTERM};
use std::sync::atomic::{AtomicI32, Ordering};

static SIGNAL: AtomicI32 = AtomicI32::new(0);

pub fn install() {
    let Ok(mut signals) = signal_hook::iterator::Signals::new([SIGINT, SIGTERM]) else {
        log::warn!("cannot install the SIGINT/SIGTERM handler; an interrupt may leave temporary files");
        return;
    };
    std::thread::spawn(move || {
        for signal in signals.forever() {
            if SIGNAL.swap(signal, Ordering::SeqCst) != 0 {
                bumpmap::output::remove_temporaries();
                eprintln!("bumpmap: interrupted again by {}; stopped at once", name(signal));
                std::process::exit(128 + signal);
            }
        }
    });
}

/// The signal received, if any.
pub fn signal() -> Option<i32> {
    match SIGNAL.load(Ordering::SeqCst) {
        0 => None,
        s => Some(s),
    }
}

fn name(signal: i32) -> &'static str {
    match signal {
        SIGINT => "SIGINT",
        SIGTERM => "SIGTERM",
        _ => "a signal",
    }
}

/// An error once a signal was received; `progress` says what was done and how to go on.
pub fn check(progress: impl FnOnce() -> String) -> anyhow::Result<()> {
    match signal() {
        None => Ok(()),
        Some(s) => anyhow::bail!("interrupted by {}: {}", name(s), progress()),
    }
}
