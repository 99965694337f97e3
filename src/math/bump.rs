//! Procedural bump patterns: height fields over the surface-local `(s, t)` and their
//! normals, in f64. These are the reference formulas; `glsl/` mirrors them in f32.
//!
//! Sources: the planar and radial ripples are from the seed notes ("Bump Mapping",
//! mjb, April 24 2007); the bumps are 3Dlabs' procedural bump shaders as printed in
//! Rost's *OpenGL Shading Language* (the Orange Book). See `docs/design.md`.
//!
//! Every normal is surface-local and equals `normalize(−∂h/∂s, −∂h/∂t, 1)` of its
//! pattern's [`height`] (the tests check this by finite differences), so a sign or
//! rotation mistake in either shows up as a mismatch between the two.
//!
//! A normal or height map (`BumpPattern::NormalMap`, `HeightMap`) has no formula:
//! its normal is sampled from its image, not evaluated here. These functions treat
//! a map as the flat surface (height 0, normal (0, 0, 1)); callers that draw or trace
//! maps sample them instead.
//!
//! `fract` is GLSL's `x − floor(x)` (in `[0, 1)` also for negative x), not Rust's
//! `f64::fract` (`x − trunc(x)`, negative for negative x).

use crate::scene::BumpPattern;
use glam::{DVec2, DVec3};
use std::f64::consts::TAU;

/// Below this distance from the radial ripple's centre, (s,t) is taken to be the cone
/// point and [`normal`] returns `(0, 0, 1)`.
///
/// The radial ripple's height `−A·cos(k·R − 2π·Time)` has a cone point at `R = 0`
/// whenever its radial slope `−A·k·sin(−2π·Time)` is non-zero: the normal there is
/// undefined (the seed's rotation by `atan(t, s)` is GLSL's undefined `atan(0, 0)`).
/// `(0, 0, 1)` is the average of the normals around the point (by symmetry the
/// tilts cancel), and is exact when the slope at the centre is zero.
pub const RADIAL_CENTER_EPSILON: f64 = 1e-6;

/// GLSL `fract`: `x − floor(x)`, in `[0, 1)` (or exactly 1.0 by rounding, for a negative
/// x of magnitude below half an ulp of 1, as in GLSL).
#[inline]
pub fn fract(x: f64) -> f64 {
    x - x.floor()
}

/// The bump height `h` at `(s, t)`, in the units of s and t.
///
/// - none: `0`.
/// - planar ripple: `−A·cos φ`, `φ = k·w − 2π·Time`, `k = 2π/P`, `w = −s·sinΘ + t·cosΘ`.
/// - radial ripple: `−A·cos φ`, `φ = k·R − 2π·Time`, `R = |(s,t) − c|`.
/// - Orange Book bumps: `−min(d, S)/(2·D)`, `d = |fract(D·(s,t)) − ½|²`: paraboloid caps
///   of height `S/(2D)` on a flat base. The Orange Book shader only has the normal;
///   this is the height field it is the normal of (`−∂h/∂s = p.x` inside a bump).
pub fn height(pattern: &BumpPattern, s: f64, t: f64) -> f64 {
    match *pattern {
        BumpPattern::None => 0.0,
        BumpPattern::RipplePlanar { amplitude, period, angle_deg, time } => {
            let (sin, cos) = angle_deg.to_radians().sin_cos();
            let w = -s * sin + t * cos;
            -amplitude * (TAU / period * w - TAU * time).cos()
        }
        BumpPattern::RippleRadial { amplitude, period, center, time } => {
            let r = DVec2::new(s - center[0], t - center[1]).length();
            -amplitude * (TAU / period * r - TAU * time).cos()
        }
        BumpPattern::OrangeBook { density, size } => {
            let d = orange_book_offset(density, s, t).length_squared();
            -d.min(size) / (2.0 * density)
        }
        BumpPattern::NormalMap(_) | BumpPattern::HeightMap(_) => 0.0,
    }
}

/// `(−∂h/∂s, −∂h/∂t, 1)`: the surface-local normal before normalization.
///
/// At the radial ripple's cone point (`R < RADIAL_CENTER_EPSILON`) it is `(0, 0, 1)`.
pub fn unnormalized_normal(pattern: &BumpPattern, s: f64, t: f64) -> DVec3 {
    match *pattern {
        BumpPattern::None => DVec3::Z,
        BumpPattern::RipplePlanar { amplitude, period, angle_deg, time } => {
            // Seed: at Θ = 0 the wave runs along t, normal (0, Ny, 1); rotate by Θ.
            let (sin, cos) = angle_deg.to_radians().sin_cos();
            let k = TAU / period;
            let w = -s * sin + t * cos;
            let ny = -amplitude * k * (k * w - TAU * time).sin();
            // Nx' = Nx·cosΘ − Ny·sinΘ, Ny' = Nx·sinΘ + Ny·cosΘ with Nx = 0.
            DVec3::new(-ny * sin, ny * cos, 1.0)
        }
        BumpPattern::RippleRadial { amplitude, period, center, time } => {
            // Seed: the wave along x, normal (Nx, 0, 1) with R for x, rotated by the
            // direction angle of (s,t) − c; cosΘ = Δs/R, sinΘ = Δt/R (no atan).
            let delta = DVec2::new(s - center[0], t - center[1]);
            let r = delta.length();
            if r < RADIAL_CENTER_EPSILON {
                return DVec3::Z;
            }
            let k = TAU / period;
            let nx = -amplitude * k * (k * r - TAU * time).sin();
            let dir = delta / r;
            DVec3::new(nx * dir.x, nx * dir.y, 1.0)
        }
        BumpPattern::OrangeBook { density, size } => {
            let p = orange_book_offset(density, s, t);
            if p.length_squared() >= size {
                DVec3::Z
            } else {
                p.extend(1.0)
            }
        }
        BumpPattern::NormalMap(_) | BumpPattern::HeightMap(_) => DVec3::Z,
    }
}

/// The unit surface-local normal of the bumped surface at `(s, t)`:
/// `normalize(unnormalized_normal(pattern, s, t))`.
///
/// For the Orange Book bumps this is the shader's `(p.x, p.y, 1)·f`,
/// `f = 1/sqrt(d + 1)`, since `|(p.x, p.y, 1)|² = d + 1`.
#[inline]
pub fn normal(pattern: &BumpPattern, s: f64, t: f64) -> DVec3 {
    unnormalized_normal(pattern, s, t).normalize()
}

/// Orange Book: `p = fract(D·(s,t)) − ½`, the offset from the cell centre in cell units.
#[inline]
fn orange_book_offset(density: f64, s: f64, t: f64) -> DVec2 {
    DVec2::new(fract(density * s), fract(density * t)) - DVec2::splat(0.5)
}
