//! bumpmap (crate docs written later)
pub mod bench;
pub mod bump;
pub mod frame;
pub mod gpu;
pub mod mesh;
pub mod output;
pub mod render;
pub mod scene;
pub mod shading;
