//! The `bumpmap` command line: `cli` parses the arguments and wires the library
//! together, one file per subcommand.

mod cli;

fn main() -> std::process::ExitCode {
    cli::main()
}

/// mimalloc rather than glibc's malloc for the program's own allocations (the
/// drivers keep theirs). glibc maps every block over 128 KB afresh and unmaps it when
/// freed, so each image, level buffer and PNG a command makes costs a page fault per
/// 4 KB touched: `compare` on the default scene took 23,600 faults and 89 ms of
/// its 270 ms CPU in the kernel. mimalloc reuses what was freed: 6,500 faults, and
/// the whole process 158 -> 134 ms (median of 20 interleaved runs, 2026-12-24).
#[global_allocator]
static ALLOCATOR: mimalloc::MiMalloc = mimalloc::MiMalloc;
