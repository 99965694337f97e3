//! `bumpmap scene`: the scene as it will be rendered, every key resolved (defaults,
//! `--set` overrides, variant switches), printed as a scene file.

use super::{load_scene, Outcome};
use anyhow::Result;
use std::path::PathBuf;

#[derive(clap::Args)]
pub struct SceneArgs {
    /// Scene file (TOML); the built-in default scene when omitted.
    scene: Option<PathBuf>,
    /// Override a scene key by its dotted path (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE", allow_hyphen_values = true)]
    overrides: Vec<String>,
}

pub fn run(args: SceneArgs) -> Result<Outcome> {
    let (scene, _) = load_scene(args.scene.as_deref(), &args.overrides)?;
    print!("{}", scene.to_toml());
    Ok(Outcome::Success)
}
