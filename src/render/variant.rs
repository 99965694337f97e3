//! What a frame draws a scene with: a convention, or the flat floor `bench` times
//! the conventions against.

use crate::scene::Convention;

/// A way to draw a scene.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Variant {
    /// One of the two conventions (the scene's own, or the other for comparison).
    Convention(Convention),
    /// Constant colour, same mesh and transform, no frame, bump or lighting: the
    /// floor `bench` measures against.
    FlatFloor,
}

impl Variant {
    pub const SURFACE_LOCAL: Variant = Variant::Convention(Convention::SurfaceLocal);
    pub const EYE: Variant = Variant::Convention(Convention::Eye);

    /// `surface-local`, `eye` or `flat (floor)`.
    pub fn name(self) -> &'static str {
        match self {
            Variant::Convention(c) => c.name(),
            Variant::FlatFloor => "flat (floor)",
        }
    }
}

impl std::fmt::Display for Variant {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}
