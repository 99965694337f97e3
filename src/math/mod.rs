//! The formulas, in f64, with no GPU in sight: bump patterns, the surface-local
//! frame, the shading models, meshes with the exact surfaces behind them, the
//! camera's pixel → ray mapping, and rays against those exact surfaces (`intersect`,
//! with the torus' quartic in `quartic`). The shaders in `glsl/` mirror `bump` and
//! `shading` in f32; the CPU reference evaluates them on the exact surface, and the
//! renderer asks `intersect` whether a plane covers every pixel.

pub mod bump;
pub mod camera;
pub mod frame;
pub mod intersect;
pub mod mesh;
pub mod quartic;
pub mod shading;
