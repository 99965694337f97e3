//! The two lighting models, in f64, and the light and view vectors they take.
//!
//! [`shade`] is space-agnostic: `n`, `l` and `v` only have to be in the same space
//! (eye coordinates in the `eye` convention, surface-local in `surface-local`). It
//! uses the vectors as given and normalizes nothing, so a caller can reproduce the
//! Orange Book's interpolated, not renormalized, light and eye vectors.
//!
//! The two models differ in more than their terms: `ads` gates its highlight on
//! `n·L > 0`, `orange-book` does not (3Dlabs' shader has no such test), so with the
//! light just below the horizon an orange-book highlight can still show. Both reflect
//! the same way: `Ê·reflect(L, n) = v·reflect(−L, n)` with `Ê = −v`.
//!
//! Lighting is two-sided: a surface seen from behind is lit as its back side, with
//! the frame flipped (`B, T, N → −B, −T, −N`, see [`Frame::flipped`]), which negates
//! the bumped normal. The shaders decide with `gl_FrontFacing` (the winding on
//! screen), the CPU reference with the sign of `N·(−ray direction)` on the exact
//! surface: the same test, which is the sign of `N·V` under a perspective camera.
//!
//! [`Frame::flipped`]: crate::math::frame::Frame::flipped

use crate::scene::{Light, Shading, ShadingModel};
use glam::DVec3;

/// GLSL `reflect(I, N) = I − 2·dot(N, I)·N` (`n` should be unit length).
#[inline]
pub fn reflect(i: DVec3, n: DVec3) -> DVec3 {
    i - 2.0 * n.dot(i) * n
}

/// The colour of a surface point, each channel clamped to [0, 1].
///
/// `n`: unit normal; `l`: unit surface → light vector; `v`: unit surface → viewer
/// vector, all in one space.
///
/// - ads: `ka·C + kd·max(n·l, 0)·C + ks·spec·C_spec`, with
///   `spec = pow(max(v·reflect(−l, n), 0), shininess)` if `n·l > 0`, else 0.
/// - orange-book: `C·max(n·l, 0) + specular_factor·pow(max(Ê·reflect(l, n), 0),
///   specular_exponent)` added to every channel, with `Ê = −v` (the Orange Book's
///   `EyeDir`, eye → surface).
pub fn shade(shading: &Shading, n: DVec3, l: DVec3, v: DVec3) -> DVec3 {
    shade_colored(shading, shading.color, n, l, v)
}

/// [`shade`] with the surface colour `color` in place of `shading.color`: what a
/// base colour texture gives, `shading.color · texel.rgb` (`surfaceColor` in
/// `glsl/uniforms.glsl`).
pub fn shade_colored(shading: &Shading, color: DVec3, n: DVec3, l: DVec3, v: DVec3) -> DVec3 {
    let n_dot_l = n.dot(l);
    let color = match shading.model {
        ShadingModel::Ads => {
            let spec = if n_dot_l > 0.0 { v.dot(reflect(-l, n)).max(0.0).powf(shading.shininess) } else { 0.0 };
            shading.ka * color + shading.kd * n_dot_l.max(0.0) * color + shading.ks * spec * shading.specular_color
        }
        ShadingModel::OrangeBook => {
            let eye_dir = -v;
            let spec = eye_dir.dot(reflect(l, n)).max(0.0).powf(shading.specular_exponent);
            color * n_dot_l.max(0.0) + DVec3::splat(shading.specular_factor * spec)
        }
    };
    color.clamp(DVec3::ZERO, DVec3::ONE)
}

/// Below this distance (eye units) between a point light and the surface point, the
/// light vector is taken to be the surface normal.
pub const LIGHT_AT_SURFACE_EPSILON: f64 = 1e-12;

/// Unit surface → light vector at the eye-space point `p_eye` with unit front normal
/// `normal`: `normalize(position − p_eye)` for a point light, `normalize(direction)`
/// for a directional one.
///
/// A point light on the surface itself (closer than [`LIGHT_AT_SURFACE_EPSILON`]) has
/// no direction; it gets the limit from above the surface, the normal. (Without this
/// rule a light exactly on a vertex gives `normalize(0)` = NaN per vertex in the
/// surface-local convention, and the triangles around it render as flat ambient.)
/// The shaders' `lightVector` in `glsl/uniforms.glsl` follows the same rule.
pub fn light_vector(light: &Light, p_eye: DVec3, normal: DVec3) -> DVec3 {
    match *light {
        Light::Point { position } => {
            let v = position - p_eye;
            if v.length() < LIGHT_AT_SURFACE_EPSILON {
                normal
            } else {
                v.normalize()
            }
        }
        Light::Directional { direction } => direction.normalize(),
    }
}

/// Unit surface → viewer vector at the eye-space point `p_eye`: `normalize(−p_eye)`.
///
/// The viewer is at the eye-space origin also under an orthographic camera, as in
/// the classic shaders (the Orange Book's `EyeDir` is the eye-space position).
pub fn view_vector(p_eye: DVec3) -> DVec3 {
    (-p_eye).normalize()
}
