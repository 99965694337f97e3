//! The library on two Vulkan drivers, lavapipe and SwiftShader, with the validation
//! layer required: rendering against the f64 formulas, frames in flight, compare
//! and its error attribution, the job pipeline. Any validation message fails its
//! test. Every test runs on each driver (`common::on_each_driver!`), as
//! `NAME::llvmpipe` and `NAME::swiftshader`.

#[path = "../common/mod.rs"]
mod common;

mod ablation;
mod assets;
mod assets_reference;
mod compare;
mod drivers;
mod frames_in_flight;
mod jobs;
mod render;
