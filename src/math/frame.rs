//! The surface-local frame: the three vectors that relate eye (or model) coordinates
//! to the bump's surface-local coordinates `(s, t, h)`.
//!
//! Naming. The seed notes (mjb, 2007) call the frame `B, T, N`; the Orange Book
//! (Rost, *OpenGL Shading Language*, 3Dlabs' bump shaders) calls the same vectors
//! `t, b, n`; glTF / MikkTSpace call them tangent, bitangent, normal. Here:
//!
//! | here        | meaning                        | seed | Orange Book | glTF      |
//! |-------------|--------------------------------|------|-------------|-----------|
//! | `tangent_s` | direction of increasing s      | B    | t           | tangent   |
//! | `tangent_t` | direction of increasing t      | T    | b           | bitangent |
//! | `normal`    | surface normal (h direction)   | N    | n           | normal    |
//!
//! The two conventions. Eye → surface-local multiplies by the matrix whose **rows** are
//! `tangent_s, tangent_t, normal` ([`Frame::to_surface_local`], the Orange Book's
//! per-vertex conversion of the light and eye vectors); surface-local → eye multiplies
//! by the matrix whose **columns** are the same vectors ([`Frame::to_eye`], the seed
//! author's per-fragment conversion of the bump normal). The rows matrix is the
//! transpose of the columns matrix, so for any `M`, `dot(n_local, M·L) ==
//! dot(Mᵀ·n_local, L)`: at one point and with the same frame the two conventions give
//! the same `n·L`. They diverge when the transpose is not the inverse (a frame that is
//! not orthonormal: sheared tangent, non-uniform scale), when per-vertex results are
//! interpolated across a triangle instead of being computed per fragment, and where
//! the vectors are normalized.

use glam::{DMat3, DVec3};

/// Three vectors, in eye (or model) coordinates, that span the surface-local space.
///
/// Not necessarily orthonormal: [`Frame::from_normal_tangent`] reproduces what the
/// shaders do, which only normalizes the inputs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Frame {
    /// Direction of increasing s (seed `B`, Orange Book `t`, glTF tangent).
    pub tangent_s: DVec3,
    /// Direction of increasing t (seed `T`, Orange Book `b`, glTF bitangent).
    pub tangent_t: DVec3,
    /// Surface normal, the direction of increasing bump height h (seed/Orange Book `N`/`n`).
    pub normal: DVec3,
}

impl Frame {
    /// The frame of the untransformed plane mesh: s along +x, t along +y, normal +z.
    pub const IDENTITY: Frame = Frame { tangent_s: DVec3::X, tangent_t: DVec3::Y, normal: DVec3::Z };

    /// A frame from its three vectors as given (no normalization).
    pub fn new(tangent_s: DVec3, tangent_t: DVec3, normal: DVec3) -> Frame {
        Frame { tangent_s, tangent_t, normal }
    }

    /// The frame as the vertex shaders build it from a vertex's normal and tangent
    /// (`tangent.xyz`, handedness `tangent.w`):
    /// `normal = normalize(normal)`, `tangent_s = normalize(tangent)`,
    /// `tangent_t = handedness · cross(normal, tangent_s)` (Orange Book: `b = cross(n, t)`).
    ///
    /// `tangent_t` is not normalized and the tangent is not orthogonalized against the
    /// normal, exactly like the shaders: if the inputs are not perpendicular the frame
    /// is not orthonormal (`|tangent_t| = sin` of the angle between them).
    pub fn from_normal_tangent(normal: DVec3, tangent: DVec3, handedness: f64) -> Frame {
        let normal = normal.normalize();
        let tangent_s = tangent.normalize();
        let tangent_t = handedness * normal.cross(tangent_s);
        Frame { tangent_s, tangent_t, normal }
    }

    /// The frame a normal map is baked against, as the eye shader builds it per
    /// fragment (MikkTSpace's rule, mikktspace.h): the interpolated `normal` and
    /// `tangent` as they are, **not** normalized, and
    /// `tangent_t = handedness · cross(normal, tangent)` rebuilt from them. A map's
    /// normal `l` then goes to eye space as `normalize(frame.to_eye(l))`. (The vertex
    /// shader normalized each vertex's vectors before they were interpolated.)
    pub fn from_interpolated(normal: DVec3, tangent: DVec3, handedness: f64) -> Frame {
        Frame { tangent_s: tangent, tangent_t: handedness * normal.cross(tangent), normal }
    }

    /// The frame of the back side: all three vectors negated. Lighting is two-sided
    /// (see `crate::math::shading`): a surface seen from behind is shaded with this
    /// frame, so its bumped normal is the front one negated. Still right-handed.
    pub fn flipped(&self) -> Frame {
        Frame { tangent_s: -self.tangent_s, tangent_t: -self.tangent_t, normal: -self.normal }
    }

    /// Eye → surface-local: `[B; T; N]·v = (B·v, T·v, N·v)` (rows matrix).
    #[inline]
    pub fn to_surface_local(&self, v: DVec3) -> DVec3 {
        DVec3::new(self.tangent_s.dot(v), self.tangent_t.dot(v), self.normal.dot(v))
    }

    /// Surface-local → eye: `[B T N]·l = l.x·B + l.y·T + l.z·N` (columns matrix).
    #[inline]
    pub fn to_eye(&self, l: DVec3) -> DVec3 {
        l.x * self.tangent_s + l.y * self.tangent_t + l.z * self.normal
    }

    /// The matrix whose rows are `tangent_s, tangent_t, normal` (eye → surface-local).
    pub fn rows_matrix(&self) -> DMat3 {
        self.columns_matrix().transpose()
    }

    /// The matrix whose columns are `tangent_s, tangent_t, normal` (surface-local → eye).
    pub fn columns_matrix(&self) -> DMat3 {
        DMat3::from_cols(self.tangent_s, self.tangent_t, self.normal)
    }

    /// All three vectors have unit length and are pairwise perpendicular, within `tol`
    /// (on `|len − 1|` and on each `|dot|`).
    pub fn is_orthonormal(&self, tol: f64) -> bool {
        let (b, t, n) = (self.tangent_s, self.tangent_t, self.normal);
        [b, t, n].iter().all(|v| (v.length() - 1.0).abs() <= tol)
            && b.dot(t).abs() <= tol
            && b.dot(n).abs() <= tol
            && t.dot(n).abs() <= tol
    }

    /// `cross(tangent_s, tangent_t)·normal > 0`: (s, t, h) is a right-handed system.
    pub fn is_right_handed(&self) -> bool {
        self.tangent_s.cross(self.tangent_t).dot(self.normal) > 0.0
    }
}
