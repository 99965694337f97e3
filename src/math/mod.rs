//! The formulas, in f64, with no GPU in sight: bump patterns, the surface-local
//! frame, the shading models, meshes with the exact surfaces behind them, and the
//! camera's pixel → ray mapping. The shaders in `glsl/` mirror `bump` and `shading`
//! in f32; the CPU reference evaluates them on the exact surface.

pub mod bump;
pub mod camera;
pub mod frame;
pub mod mesh;
pub mod shading;
