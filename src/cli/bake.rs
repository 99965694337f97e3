//! `bumpmap bake SCENE -o normal.png`: the scene's procedural bump as a tangent-space
//! normal map in its mesh's UV layout (see `bumpmap::reference::bake`), written
//! atomically. No Vulkan device is opened.

use super::{Outcome, SceneInput};
use anyhow::{Context as _, Result};
use bumpmap::asset::cache::AssetCache;
use bumpmap::asset::Limits;
use bumpmap::reference::bake::{self, BakeOptions, MAX_BAKE_SIZE};
use std::path::PathBuf;

#[derive(clap::Args)]
pub struct BakeArgs {
    #[command(flatten)]
    input: SceneInput,
    /// The PNG to write: RGB, green up (glTF), 8 or 16 bits per sample.
    #[arg(short, long)]
    output: PathBuf,
    /// Width and height of the map, in texels.
    #[arg(long, value_name = "N", default_value_t = BakeOptions::default().size, value_parser = size)]
    size: u32,
    /// Bits per sample: 8 or 16.
    #[arg(long, value_name = "BITS", default_value_t = BakeOptions::default().bits, value_parser = bits)]
    bits: u8,
}

/// `--size`: `1..=MAX_BAKE_SIZE`.
fn size(text: &str) -> Result<u32, String> {
    match text.parse::<u32>() {
        Ok(v) if (1..=MAX_BAKE_SIZE).contains(&v) => Ok(v),
        _ => Err(format!("{text}: expected a whole number of texels in 1..={MAX_BAKE_SIZE}")),
    }
}

/// `--bits`: 8 or 16.
fn bits(text: &str) -> Result<u8, String> {
    match text {
        "8" => Ok(8),
        "16" => Ok(16),
        _ => Err(format!("{text}: expected 8 or 16 (bits per PNG sample)")),
    }
}

pub fn run(args: BakeArgs) -> Result<Outcome> {
    bumpmap::png_io::check_png_name(&args.output, "-o", "a normal map").map_err(anyhow::Error::msg)?;
    let (scene, _) = args.input.load()?;
    super::check_memory(&bumpmap::memory::bake(&scene, args.size))?;
    let assets = AssetCache::new(Limits::default()).assets(&scene)?;
    let options = BakeOptions { size: args.size, bits: args.bits };
    let png = bake::bake(&scene, assets.mesh.as_deref(), &options)
        .with_context(|| format!("nothing was written to {}", args.output.display()))?;
    bumpmap::output::write_file(&args.output, &png)?;
    super::print(&format!("{}\n", args.output.display()));
    Ok(Outcome::Success)
}
