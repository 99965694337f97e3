//! The tests that need neither a Vulkan device nor the `bumpmap` binary: the bump,
//! frame and shading math, meshes, the exact CPU reference, scene and job files,
//! the pixelmatch-exact diff and the asset layer.
//!
//! One test binary per subject (as ripgrep keeps `tests/tests.rs`): every binary
//! links the whole crate again, so the suite has three — `pure`, `gpu` and `cli`.

#[path = "../common/mod.rs"]
mod common;

mod assets;
mod bake;
mod bump;
mod diff_fixtures;
mod diff_known_answers;
mod frame;
mod fuzz_corpora;
mod jobs;
mod mesh;
mod properties;
mod reference;
mod reference_mesh;
mod scene;
mod scene_assets;
mod shading;
