//! SIGINT and SIGTERM: every command stops within [`GRACE`] of the first one, exits
//! with 128 + the signal number (130 / 143), and leaves nothing half-written.
//!
//! The first signal is noted. A command checks it where it can stop cleanly (each
//! row of a reference, each frame, each point, each scene: [`check`], [`signal`])
//! and ends there with a message saying what was done and how to go on. A command
//! that saw the signal has [`FINISH`] to end so (a job finishes the frames being
//! encoded); one that did not see it within [`GRACE`] (inside one long GPU frame, a
//! PNG encode) is stopped where it is: the temporary files and staging folders being
//! written are removed ([`bumpmap::output::remove_temporaries`], which waits for a
//! folder being moved into place), and the process exits. Every file it wrote
//! before is complete, since each is renamed into place whole. A second signal
//! stops at once the same way.
//!
//! `serve` ends by itself on a signal (exit 0): it says so with [`stops_itself`].

use signal_hook::consts::{SIGINT, SIGTERM};
use std::sync::atomic::{AtomicBool, AtomicI32, Ordering};
use std::sync::Mutex;
use std::time::Duration;

/// How long a command that has not seen the signal may run on after it.
pub const GRACE: Duration = Duration::from_millis(80);
/// How long a command that has seen the signal may take to finish the file it is writing.
pub const FINISH: Duration = Duration::from_secs(1);

/// The first signal received (0: none).
static SIGNAL: AtomicI32 = AtomicI32::new(0);
/// Whether the command has seen the signal (asked [`signal`] after it came).
static SEEN: AtomicBool = AtomicBool::new(false);
/// Whether the command ends by itself on a signal (no hard stop after [`GRACE`]).
static STOPS_ITSELF: AtomicBool = AtomicBool::new(false);
/// What the command says to do after a hard stop (e.g. "rerun the command to resume").
static HINT: Mutex<Option<String>> = Mutex::new(None);
/// Set by whoever ends the process (the command returning from `main`, or a hard
/// stop), under the lock, so the two never both do.
static ENDING: Mutex<bool> = Mutex::new(false);

pub fn install() {
    let Ok(mut signals) = signal_hook::iterator::Signals::new([SIGINT, SIGTERM]) else {
        log::warn!("cannot install the SIGINT/SIGTERM handler; an interrupt may leave temporary files");
        return;
    };
    std::thread::spawn(move || {
        for signal in signals.forever() {
            match SIGNAL.compare_exchange(0, signal, Ordering::SeqCst, Ordering::SeqCst) {
                Ok(_) => {
                    std::thread::spawn(move || watchdog(signal));
                }
                Err(first) => stop_now(first, Some(signal)),
            }
        }
    });
}

/// After the first `signal`: a hard stop unless the command ended by itself in time.
fn watchdog(signal: i32) {
    std::thread::sleep(GRACE);
    if STOPS_ITSELF.load(Ordering::SeqCst) {
        return;
    }
    if SEEN.load(Ordering::SeqCst) {
        std::thread::sleep(FINISH);
    }
    stop_now(signal, None);
}

/// Removes the files being written and exits with 128 + `first`, unless `main` is
/// already returning.
fn stop_now(first: i32, again: Option<i32>) {
    let mut ending = ENDING.lock().unwrap_or_else(|e| e.into_inner());
    if *ending {
        return;
    }
    *ending = true;
    bumpmap::output::remove_temporaries();
    let hint = HINT.lock().unwrap_or_else(|e| e.into_inner()).clone();
    eprintln!("bumpmap: {}", hard_stop_message(first, again, hint.as_deref()));
    // `_exit`: no atexit handler (a driver's) may hold the exit up.
    // SAFETY: `_exit` takes any status and does not return.
    unsafe { libc::_exit(128 + first) }
}

/// What a hard stop says: the signals (the first, and a second if it came) and
/// what to do next.
fn hard_stop_message(first: i32, again: Option<i32>, hint: Option<&str>) -> String {
    let how = match again {
        Some(s) if s == first => format!("{} twice", name(first)),
        Some(s) => format!("{}, then {}", name(first), name(s)),
        None => name(first).to_string(),
    };
    let hint = hint.map_or(String::new(), |h| format!("; {h}"));
    format!(
        "interrupted by {how}: stopped at once; the files being written were removed, every file written before is \
         complete{hint}"
    )
}

/// Called by `main` as the command returns: from now on no hard stop happens (it
/// waits for one under way, which ends the process).
pub fn ending() {
    *ENDING.lock().unwrap_or_else(|e| e.into_inner()) = true;
}

/// The command ends by itself when [`signal`] says so (`serve`): no hard stop.
pub fn stops_itself() {
    STOPS_ITSELF.store(true, Ordering::SeqCst);
}

/// What a hard stop tells the user to do next, e.g. "rerun the command to resume".
pub fn set_hint(hint: impl Into<String>) {
    *HINT.lock().unwrap_or_else(|e| e.into_inner()) = Some(hint.into());
}

/// The signal received, if any. Asking marks it seen: the command is stopping.
pub fn signal() -> Option<i32> {
    match SIGNAL.load(Ordering::SeqCst) {
        0 => None,
        s => {
            SEEN.store(true, Ordering::SeqCst);
            Some(s)
        }
    }
}

/// Whether a signal was received, for the loops of the library (`stop` callbacks).
pub fn stopping() -> bool {
    signal().is_some()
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_hard_stop_names_the_first_signal_then_the_second() {
        let m = hard_stop_message(SIGTERM, Some(SIGINT), None);
        assert!(m.starts_with("interrupted by SIGTERM, then SIGINT: stopped at once;"), "{m}");
        let m = hard_stop_message(SIGINT, Some(SIGINT), Some("rerun the command to resume"));
        assert!(m.starts_with("interrupted by SIGINT twice: ") && m.ends_with("; rerun the command to resume"), "{m}");
        let m = hard_stop_message(SIGTERM, None, None);
        assert_eq!(
            m,
            "interrupted by SIGTERM: stopped at once; the files being written were removed, every file written \
             before is complete"
        );
    }
}
