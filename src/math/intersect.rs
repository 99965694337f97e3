//! Rays against the exact surfaces of [`Surface`], in model coordinates, and the
//! inverse of each surface's parametrization (point → (s, t)).
//!
//! Every ray here is a model-space ray `P(d) = origin + d·direction` whose parameter
//! `d` is still the eye depth: an affine map keeps the parameter of a line, so the
//! eye ray mapped by the inverse model matrix is parametrized by the same `d` (its
//! direction is then not unit length). Each intersection returns the nearest hit
//! with `near ≤ d ≤ far`, the depth range the GPU clips to.
//!
//! For the sphere and the torus the ray is first re-parametrized about its point
//! closest to the model origin, `o' = origin + d₀·direction` with `d₀ = −(o·v)/(v·v)`,
//! and unit direction `w`: `P = o' + u·w`, `u = (d − d₀)·|v|`, `o' ⊥ w`. Then
//! `|P|² = |o'|² + u²` has no linear term, so the sphere is `u² = r² − |o'|²` and the
//! torus quartic comes out depressed (no cubic term), with all its coefficients of
//! the size of the torus however far away the camera is.
//!
//! Torus. Its implicit equation (e.g. Wikipedia, "Torus") is
//! `F(P) = (|P|² + R² − r²)² − 4R²(x² + y²) = 0`, negative inside the tube. With
//! `c = |o'|² + R² − r²`, `x² + y² = e·u² + f·u + g` (`e = w_x² + w_y²`,
//! `f = 2(o'_x w_x + o'_y w_y)`, `g = o'_x² + o'_y²`) it is
//! `u⁴ + (2c − 4R²e)·u² − 4R²f·u + (c² − 4R²g)`, solved by
//! [`DepressedQuartic`]. Every point of the torus is within `R + r` of its centre, so
//! the roots lie in `|u| ≤ √((R + r)² − |o'|²)` (rays farther than `R + r` from the
//! centre miss at once), and within the slab `|z| ≤ r`.

use super::quartic::DepressedQuartic;
use crate::math::camera::Ray;
use crate::math::mesh::Surface;
use glam::{DVec2, DVec3};
use std::f64::consts::TAU;

/// A ray's nearest intersection with a surface, in model coordinates.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ModelHit {
    /// The ray parameter: the eye depth of the hit.
    pub depth: f64,
    /// The hit point in model coordinates.
    pub point: DVec3,
}

/// The nearest intersection of the model-space `ray` with `surface` with
/// `near ≤ depth ≤ far`, if any.
pub fn nearest(surface: &Surface, ray: &Ray, near: f64, far: f64) -> Option<ModelHit> {
    match *surface {
        Surface::Plane { min, max } => plane(min, max, ray, near, far),
        Surface::Sphere { radius } => sphere(radius, ray, near, far),
        Surface::Torus { major_radius, minor_radius } => torus(major_radius, minor_radius, ray, near, far),
    }
}

/// The patch `z = 0`, `min ≤ (x, y) ≤ max` (edges included). A ray parallel to the
/// plane (edge-on) misses, as the rasterizer draws nothing of an edge-on triangle.
pub fn plane(min: DVec2, max: DVec2, ray: &Ray, near: f64, far: f64) -> Option<ModelHit> {
    if ray.direction.z == 0.0 {
        return None;
    }
    let depth = -ray.origin.z / ray.direction.z;
    if !(depth >= near && depth <= far) {
        return None;
    }
    let p = ray.at(depth);
    let inside = p.x >= min.x && p.x <= max.x && p.y >= min.y && p.y <= max.y;
    // On the plane z is 0 up to rounding; make it exact.
    inside.then_some(ModelHit { depth, point: DVec3::new(p.x, p.y, 0.0) })
}

/// The ray about its point closest to the model origin (see the module notes).
struct CentredRay {
    /// `o'`, perpendicular to `w`.
    closest: DVec3,
    /// Unit direction `w`.
    unit: DVec3,
    /// `d₀`: the depth of `o'`.
    depth0: f64,
    /// `|v|`: `u = (d − d₀)·|v|`.
    speed: f64,
}

impl CentredRay {
    fn new(ray: &Ray) -> Option<CentredRay> {
        let speed = ray.direction.length();
        if !(speed > 0.0 && speed.is_finite()) {
            return None;
        }
        let unit = ray.direction / speed;
        let depth0 = -ray.origin.dot(ray.direction) / (speed * speed);
        let closest = ray.origin + depth0 * ray.direction;
        // Remove the rounding's component along w, so that |P|² = |o'|² + u² holds.
        let closest = closest - closest.dot(unit) * unit;
        Some(CentredRay { closest, unit, depth0, speed })
    }

    fn u(&self, depth: f64) -> f64 {
        (depth - self.depth0) * self.speed
    }

    fn hit(&self, u: f64) -> ModelHit {
        ModelHit { depth: self.depth0 + u / self.speed, point: self.closest + u * self.unit }
    }
}

/// The sphere `|P| = radius`: `u = ±√(r² − |o'|²)`, nearer root first.
pub fn sphere(radius: f64, ray: &Ray, near: f64, far: f64) -> Option<ModelHit> {
    let c = CentredRay::new(ray)?;
    let miss = c.closest.length();
    if miss > radius {
        return None;
    }
    // (r − m)(r + m) rather than r² − m²: no cancellation near tangency.
    let half = ((radius - miss) * (radius + miss)).sqrt();
    let (lo, hi) = (c.u(near), c.u(far));
    [-half, half].into_iter().find(|&u| u >= lo && u <= hi).map(|u| c.hit(u))
}

/// The ring torus about the model z axis, tube centre circle of radius `major`
/// (R) in z = 0, tube radius `minor` (r < R): the smallest root of the depressed
/// quartic in the depth range (see the module notes).
pub fn torus(major: f64, minor: f64, ray: &Ray, near: f64, far: f64) -> Option<ModelHit> {
    let c = CentredRay::new(ray)?;
    let outer = major + minor;
    let miss2 = c.closest.length_squared();
    if miss2 > outer * outer {
        return None;
    }
    let (o, w) = (c.closest, c.unit);
    let k = miss2 + major * major - minor * minor;
    let e = w.x * w.x + w.y * w.y;
    let f = 2.0 * (o.x * w.x + o.y * w.y);
    let g = o.x * o.x + o.y * o.y;
    let four_r2 = 4.0 * major * major;
    let quartic = DepressedQuartic { p: 2.0 * k - four_r2 * e, q: -four_r2 * f, r: k * k - four_r2 * g };
    // |u| ≤ √((R + r)² − |o'|²). A ray grazing the outer equator has its roots on
    // that bound, where rounding the bound and the quartic's coefficients can move
    // them by ~1e-10·(R + r) (near-tangent: the roots are ill-conditioned); widen
    // the bracket well past that. It only has to contain the roots.
    let bound = (outer * outer - miss2).sqrt() + 1e-6 * outer;
    let (mut lo, mut hi) = (c.u(near).max(-bound), c.u(far).min(bound));
    // And |z| ≤ r: clip to the slab (widened the same way), which rejects rays that
    // pass above or below the tube inside the bounding sphere and tightens the bracket.
    let slab = minor * (1.0 + 1e-6);
    if w.z != 0.0 {
        let (a, b) = ((-slab - o.z) / w.z, (slab - o.z) / w.z);
        (lo, hi) = (lo.max(a.min(b)), hi.min(a.max(b)));
    } else if o.z.abs() > slab {
        return None;
    }
    quartic.first_root_in(lo, hi).map(|u| c.hit(u))
}

/// The torus' implicit function `(|P|² + R² − r²)² − 4R²(x² + y²)`: zero on the
/// surface, negative inside the tube, positive outside.
pub fn torus_implicit(major: f64, minor: f64, p: DVec3) -> f64 {
    let k = p.length_squared() + major * major - minor * minor;
    k * k - 4.0 * major * major * (p.x * p.x + p.y * p.y)
}

/// `x − floor(x)` in `[0, 1)`: a value that rounds up to 1 (tiny negative `x`) is 0.
#[inline]
pub fn wrap_unit(x: f64) -> f64 {
    let w = x - x.floor();
    if w >= 1.0 {
        0.0
    } else {
        w
    }
}

/// The (s, t) of a point on `surface` (the inverse of [`Surface::point`]), with
/// periodic parameters wrapped to `[0, 1)`:
///
/// - plane: `(x, y)`;
/// - sphere: `s = atan2(x, z)/2π`, `t = ½ + atan2(y, √(x² + z²))/π` (the latitude
///   from atan2, accurate near the poles, where `asin(y/r)` is not); at a pole, where
///   the longitude is undefined, `s = 0`;
/// - torus: `s = atan2(y, x)/2π`, `t = atan2(z, √(x² + y²) − R)/2π`.
///
/// For a point off the surface (rounding) it is the (s, t) of the nearest surface
/// point: the radial projection on the sphere, the point of the tube seen from the
/// nearest tube centre on the torus, `(x, y, 0)` on the plane.
pub fn surface_params(surface: &Surface, p: DVec3) -> DVec2 {
    match *surface {
        Surface::Plane { .. } => DVec2::new(p.x, p.y),
        Surface::Sphere { .. } => {
            let around = p.x.hypot(p.z);
            let s = if around == 0.0 { 0.0 } else { wrap_unit(p.x.atan2(p.z) / TAU) };
            let t = 0.5 + p.y.atan2(around) / std::f64::consts::PI;
            DVec2::new(s, t)
        }
        Surface::Torus { major_radius, .. } => {
            let ring = p.x.hypot(p.y);
            let s = wrap_unit(p.y.atan2(p.x) / TAU);
            let t = wrap_unit(p.z.atan2(ring - major_radius) / TAU);
            DVec2::new(s, t)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ray(origin: [f64; 3], direction: [f64; 3]) -> Ray {
        Ray { origin: DVec3::from(origin), direction: DVec3::from(direction) }
    }

    #[test]
    fn wrap_unit_stays_below_one() {
        assert_eq!(wrap_unit(-1e-18), 0.0);
        assert_eq!(wrap_unit(-0.25), 0.75);
        assert_eq!(wrap_unit(1.0), 0.0);
        assert_eq!(wrap_unit(0.5), 0.5);
    }

    #[test]
    fn sphere_hit_from_outside_is_the_near_side_and_from_inside_the_far_side() {
        // Unit sphere, ray from z = 3 down −z with speed 2 (d counts half units):
        // the surface z = 1 is at d = 1, z = −1 at d = 2.
        let r = ray([0.0, 0.0, 3.0], [0.0, 0.0, -2.0]);
        let h = sphere(1.0, &r, 0.0, 10.0).unwrap();
        assert!((h.depth - 1.0).abs() < 1e-15 && (h.point - DVec3::Z).length() < 1e-15, "{h:?}");
        // Near plane past the front: the back of the sphere.
        let h = sphere(1.0, &r, 1.5, 10.0).unwrap();
        assert!((h.depth - 2.0).abs() < 1e-15 && (h.point + DVec3::Z).length() < 1e-15, "{h:?}");
        // Far plane before the front: nothing.
        assert_eq!(sphere(1.0, &r, 0.0, 0.99), None);
    }

    #[test]
    fn torus_vertical_ray_hits_the_tube_top() {
        // R = 1, r = 0.25, vertical ray at x = 1.1: (x − R)² + z² = r², z = √(0.0525).
        let r = ray([1.1, 0.0, 5.0], [0.0, 0.0, -1.0]);
        let h = torus(1.0, 0.25, &r, 0.0, 100.0).unwrap();
        assert!((h.point.z - 0.0525f64.sqrt()).abs() < 1e-14, "{h:?}");
        assert!((h.depth - (5.0 - 0.0525f64.sqrt())).abs() < 1e-14, "{h:?}");
    }
}
