//! Helpers shared by the integration tests.
#![allow(dead_code)] // each test crate uses its own subset

use glam::{DQuat, DVec3};

/// Seeded random numbers, so every run checks the same points.
pub struct Rng(fastrand::Rng);

impl Rng {
    pub fn new(seed: u64) -> Rng {
        Rng(fastrand::Rng::with_seed(seed))
    }

    /// Uniform in [lo, hi).
    pub fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.0.f64()
    }

    /// Uniform in the cube [-1, 1)³.
    pub fn vec3(&mut self) -> DVec3 {
        DVec3::new(self.range(-1.0, 1.0), self.range(-1.0, 1.0), self.range(-1.0, 1.0))
    }

    /// A rotation about a random axis by a random angle in [-π, π).
    pub fn rotation(&mut self) -> DQuat {
        let axis = loop {
            let v = self.vec3();
            if v.length() > 0.1 {
                break v.normalize();
            }
        };
        DQuat::from_axis_angle(axis, self.range(-std::f64::consts::PI, std::f64::consts::PI))
    }
}
