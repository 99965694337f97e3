//! The `bumpmap` command line: `cli` parses the arguments and wires the library
//! together, one file per subcommand.

mod cli;

fn main() -> std::process::ExitCode {
    cli::main()
}
