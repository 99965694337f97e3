//! The library on a Vulkan device (lavapipe), with the validation layer required:
//! rendering against the f64 formulas, frames in flight, compare and its error
//! attribution, the job pipeline. Any validation message fails its test.

#[path = "../common/mod.rs"]
mod common;

mod ablation;
mod assets;
mod assets_reference;
mod compare;
mod frames_in_flight;
mod jobs;
mod render;
