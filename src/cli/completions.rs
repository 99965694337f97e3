//! `bumpmap completions SHELL`: the shell's completion script on stdout, generated
//! by clap_complete from the same definition that parses the arguments, so it offers
//! every subcommand, option and choice there is.

use super::Outcome;
use anyhow::Result;

#[derive(clap::Args)]
pub struct CompletionsArgs {
    /// The shell to complete in: bash, zsh, fish, elvish or powershell.
    #[arg(value_enum)]
    shell: clap_complete::Shell,
}

pub fn run(args: CompletionsArgs) -> Result<Outcome> {
    let mut script = Vec::new();
    clap_complete::generate(args.shell, &mut super::command(), "bumpmap", &mut script);
    super::print(&String::from_utf8(script)?);
    Ok(Outcome::Success)
}
