//! What a frame draws a scene with: a convention, the flat floor `bench` times the
//! conventions against, or one of the error attribution's steps (`compare --ablate`).

use crate::scene::Convention;

/// A way to draw a scene.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Variant {
    /// One of the two conventions (the scene's own, or the other for comparison).
    Convention(Convention),
    /// Constant colour, same mesh and transform, no frame, bump or lighting: the
    /// floor `bench` measures against.
    FlatFloor,
    /// The surface-local convention with the first steps toward the exact answer
    /// switched on, cumulatively (see [`AblationStep`]).
    Ablation(AblationStep),
}

/// The error attribution's steps from the surface-local convention (the Orange Book:
/// L and E converted to (s,t,h) per vertex, normalized, interpolated, not
/// renormalized) toward the exact answer. Each step keeps the ones before it, so
/// each is one thing switched on; after the last, only the facetted geometry
/// separates the image from the exact reference.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum AblationStep {
    /// (1) The interpolated L and E renormalized per fragment (the `Renormalize`
    /// specialization of the surface-local program).
    Renormalized,
    /// (2) L and E computed per fragment from the interpolated eye-space position
    /// and converted to (s,t,h) with the interpolated frame (B and N normalized,
    /// `T = h·N × B`, as the eye convention builds it), then normalized.
    PerFragmentVectors,
    /// (3) As (2), with the analytic surface's exact frame at the fragment's (s, t)
    /// instead of the interpolated vertex frame.
    ExactFrame,
}

impl AblationStep {
    /// The steps, in the order they are switched on.
    pub const ALL: [AblationStep; 3] =
        [AblationStep::Renormalized, AblationStep::PerFragmentVectors, AblationStep::ExactFrame];

    /// The step's number in the attribution: 1, 2 or 3 (0 is the surface-local
    /// convention as is, 4 the exact geometry, that is the reference).
    pub fn number(self) -> usize {
        match self {
            AblationStep::Renormalized => 1,
            AblationStep::PerFragmentVectors => 2,
            AblationStep::ExactFrame => 3,
        }
    }

    /// A short name: `renormalize`, `per-fragment-vectors`, `exact-frame`.
    pub fn name(self) -> &'static str {
        match self {
            AblationStep::Renormalized => "renormalize",
            AblationStep::PerFragmentVectors => "per-fragment-vectors",
            AblationStep::ExactFrame => "exact-frame",
        }
    }

    /// What the step switches on, in words.
    pub fn description(self) -> &'static str {
        match self {
            AblationStep::Renormalized => "renormalize the interpolated L and E per fragment",
            AblationStep::PerFragmentVectors => {
                "L and E per fragment from the interpolated position, converted with the interpolated frame"
            }
            AblationStep::ExactFrame => "the exact analytic frame at the fragment's (s, t)",
        }
    }
}

impl Variant {
    /// The surface-local convention (the Orange Book; `shading.renormalize` as the scene says).
    pub const SURFACE_LOCAL: Variant = Variant::Convention(Convention::SurfaceLocal);
    /// The eye convention (the bump normal to eye space per fragment).
    pub const EYE: Variant = Variant::Convention(Convention::Eye);

    /// `surface-local`, `eye`, `flat (floor)` or `ablation N (step name)`.
    pub fn name(self) -> &'static str {
        match self {
            Variant::Convention(c) => c.name(),
            Variant::FlatFloor => "flat (floor)",
            Variant::Ablation(AblationStep::Renormalized) => "ablation 1 (renormalize)",
            Variant::Ablation(AblationStep::PerFragmentVectors) => "ablation 2 (per-fragment-vectors)",
            Variant::Ablation(AblationStep::ExactFrame) => "ablation 3 (exact-frame)",
        }
    }
}

impl std::fmt::Display for Variant {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}
