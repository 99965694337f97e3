//! `bumpmap info`: the Vulkan devices, their drivers, and the validation layer. With
//! `--validate` it fails unless validation can run as `--validate` needs it, so CI
//! can use it as a pre-check.

use super::advice::{DRIVER_PACKAGES, LAYER_PACKAGE};
use super::Outcome;
use anyhow::{bail, Result};
use bumpmap::gpu::drivers::LoaderSetup;
use bumpmap::gpu::{self, Validation};
use bumpmap::render::RendererOptions;

pub fn run(options: &RendererOptions) -> Result<Outcome> {
    let listing = gpu::list_devices(&options.device)?;
    let layer = match (listing.validation_layer, listing.sync_validation) {
        (false, _) => format!("not installed (apt-get install {LAYER_PACKAGE})"),
        (true, false) => "installed, without synchronization validation (VK_EXT_validation_features)".to_string(),
        (true, true) => "installed, with synchronization validation".to_string(),
    };
    println!("validation layer VK_LAYER_KHRONOS_validation: {layer}");
    match &listing.loader {
        LoaderSetup::UserChose { variable, value } => println!("drivers: {variable}={value} (bumpmap adds none)"),
        LoaderSetup::Added(paths) => {
            let paths: Vec<String> = paths.iter().map(|p| p.display().to_string()).collect();
            println!("drivers: the loader's own, and {} (added to VK_ADD_DRIVER_FILES)", paths.join(", "))
        }
        LoaderSetup::Only(paths) => {
            let paths: Vec<String> = paths.iter().map(|p| p.display().to_string()).collect();
            println!("drivers: {} alone (VK_DRIVER_FILES)", paths.join(", "))
        }
        LoaderSetup::NothingToAdd => println!("drivers: the loader's own"),
    }
    if listing.devices.is_empty() {
        println!("no Vulkan devices; install the CPU driver: apt-get install {DRIVER_PACKAGES}");
    }
    for d in &listing.devices {
        let mark = if listing.chosen.as_ref().ok() == Some(&d.index) { " (chosen)" } else { "" };
        println!("device {}{mark}: {}", d.index, d.name);
        let max = d.max_image_dimension_2d;
        println!("  type: {}, Vulkan {}, max image {max}x{max}", d.device_type, d.api_version);
        let (driver, key) = (d.driver(), &d.driver_key);
        println!("  driver: {driver}; identity {key} (--device {key}, driver-specific goldens NAME.{key}.png)");
    }
    if let Err(why) = listing.chosen {
        return Err(why.into());
    }
    if options.validation == Validation::Required {
        if !listing.validation_layer {
            bail!(gpu::GpuError::NoValidationLayer);
        }
        if !listing.sync_validation {
            bail!(gpu::GpuError::NoSyncValidation);
        }
    }
    Ok(Outcome::Success)
}
