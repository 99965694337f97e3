//! The `bumpmap` command line: `cli` parses the arguments and wires the library
//! together, one file per subcommand.

mod cli;

/// glibc's allocator, with large blocks on huge pages (see the module).
#[global_allocator]
static ALLOCATOR: bumpmap::huge_pages::HugePageAlloc = bumpmap::huge_pages::HugePageAlloc;

fn main() -> std::process::ExitCode {
    cli::main()
}
