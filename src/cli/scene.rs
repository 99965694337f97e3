//! `bumpmap scene`: the scene as it will be rendered, every key resolved (defaults,
//! `--set` overrides, variant switches), printed as a scene file, with a comment
//! line naming each file it names and its SHA-256.

use super::{Outcome, SceneInput};
use anyhow::Result;

#[derive(clap::Args)]
pub struct SceneArgs {
    #[command(flatten)]
    input: SceneInput,
}

pub fn run(args: SceneArgs) -> Result<Outcome> {
    let (scene, _) = args.input.load()?;
    print!("{}", bumpmap::scene::identity::recorded(&scene));
    Ok(Outcome::Success)
}
