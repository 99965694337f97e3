//! The `bumpmap` command line: `cli` parses the arguments and wires the library
//! together, one file per subcommand.

mod cli;

fn main() -> std::process::ExitCode {
    return_freed_memory_at_once();
    cli::main()
}

/// mimalloc's `mi_option_purge_delay` (the bindings do not name it: its place in v2's
/// option list, after `mi_option_eager_commit_delay`).
const MI_OPTION_PURGE_DELAY: libmimalloc_sys::mi_option_t = libmimalloc_sys::mi_option_eager_commit_delay + 1;

/// Freed memory goes back to the system when it is freed, as under glibc, not 10 ms
/// later at the allocator's next call: a render of a 16.8 M-vertex mesh otherwise
/// kept the 1.2 GB of its uploaded CPU mesh through the whole render, and peaked 4%
/// higher (2.59 GB against 2.48; the estimate is 2.42); now 2.49 GB, dropping to 1.26
/// after the upload as under glibc. Costs `compare` 6.6 ms (130.2 -> 136.8, 20
/// interleaved rounds). A user's `MIMALLOC_PURGE_DELAY` still wins.
fn return_freed_memory_at_once() {
    if std::env::var_os("MIMALLOC_PURGE_DELAY").is_none() {
        // SAFETY: mimalloc's options are plain integers it reads when it decides; this
        // runs before the program starts a thread (mimalloc's option setters are not
        // thread-safe).
        unsafe { libmimalloc_sys::mi_option_set(MI_OPTION_PURGE_DELAY, 0) };
    }
}

/// mimalloc rather than glibc's malloc for the program's own allocations (the
/// drivers keep theirs). glibc serves large blocks with fresh `mmap`s and gives them
/// back when freed, so each image, level buffer and PNG a command makes is faulted
/// in 4 KB pages: `compare` on the default scene took 22,600 faults and 73 ms of
/// system time. mimalloc asks for transparent huge pages and reuses what was freed:
/// 6,300 faults, 41 ms, and the whole process 155 -> 127 ms (hyperfine, median of
/// 30, 2026-12-24; docs/benchmarks.md, "compare, sixth pass"); with freed memory
/// returned at once (below), 167 -> 138 ms in a slower hour.
#[global_allocator]
static ALLOCATOR: mimalloc::MiMalloc = mimalloc::MiMalloc;
