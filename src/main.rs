//! The `bumpmap` command line: `cli` parses the arguments and wires the library
//! together, one file per subcommand.

mod cli;

fn main() -> std::process::ExitCode {
    cli::main()
}

/// mimalloc rather than glibc's malloc for the program's own allocations (the
/// drivers keep theirs). glibc serves large blocks with fresh `mmap`s and gives them
/// back when freed, so each image, level buffer and PNG a command makes is faulted
/// in 4 KB pages: `compare` on the default scene took 22,600 faults and 73 ms of
/// system time. mimalloc asks for transparent huge pages and reuses what was freed:
/// 6,300 faults, 41 ms, and the whole process 155 -> 127 ms (hyperfine, median of
/// 30, 2026-12-24; docs/benchmarks.md, "compare, sixth pass").
#[global_allocator]
static ALLOCATOR: mimalloc::MiMalloc = mimalloc::MiMalloc;
