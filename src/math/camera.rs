//! The camera as pixels see it: which eye-space ray each image position looks along.
//!
//! This is the one place that says how an image position maps into eye space. The
//! GPU projection (`render::uniforms::clip_from_eye`, which adds Vulkan's y flip and depth range)
//! is built from the same [`Frustum`], and a test checks that every ray lands on its
//! pixel through that matrix; the CPU reference and the tests shoot these rays.
//!
//! Image positions are continuous framebuffer coordinates: `x` from the left edge,
//! `y` from the top edge, in pixels. Pixel `(col, row)` covers `[col, col+1) ×
//! [row, row+1)`, and the rasterizer samples it at its centre `(col + ½, row + ½)`
//! (Vulkan's pixel-centre rule, single sample). Row 0 is the top of the image (+y in
//! eye space).
//!
//! Every ray is parametrized by eye depth: `P(d) = origin + d·direction` with
//! `direction.z = −1`, so `d` is the distance in front of the viewer along −z, and the
//! view volume is `near ≤ d ≤ far`, the depth range the GPU clips to.

use crate::scene::{Camera, Projection};
use glam::{DMat4, DVec3};

/// A ray in eye space: `P(d) = origin + d·direction`, `d` the eye depth (`direction.z = −1`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ray {
    /// The point at depth 0: the eye (perspective), or on the plane z = 0 (orthographic).
    pub origin: DVec3,
    /// The step per unit of eye depth (z = −1; not unit length off-axis in perspective).
    pub direction: DVec3,
}

impl Ray {
    /// The point at eye depth `d`.
    #[inline]
    pub fn at(&self, d: f64) -> DVec3 {
        self.origin + d * self.direction
    }

    /// The ray carried by the affine map `m` (e.g. eye → model). An affine map keeps
    /// a line's parameter, so the result is still parametrized by eye depth; its
    /// direction is no longer unit length.
    pub fn transformed(&self, m: &DMat4) -> Ray {
        Ray { origin: m.transform_point3(self.origin), direction: m.transform_vector3(self.direction) }
    }

    /// A ray's derivative (see [`PixelCamera::ray_derivatives`]) carried by the affine
    /// map `m`: both of its parts are differences of vectors, so only `m`'s linear
    /// part applies.
    pub fn transformed_derivative(&self, m: &DMat4) -> Ray {
        Ray { origin: m.transform_vector3(self.origin), direction: m.transform_vector3(self.direction) }
    }
}

/// The view volume in eye space, as OpenGL's `glFrustum`/`glOrtho` take it: the
/// extents `left..right`, `bottom..top` on the near plane (perspective) or of the
/// box (orthographic), and the depth range `near..far`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Frustum {
    /// `glOrtho`'s box (`true`) or `glFrustum`'s pyramid (`false`).
    pub orthographic: bool,
    /// Eye-space x of the left side (on the near plane, in perspective).
    pub left: f64,
    /// Eye-space x of the right side.
    pub right: f64,
    /// Eye-space y of the bottom side.
    pub bottom: f64,
    /// Eye-space y of the top side.
    pub top: f64,
    /// Eye depth of the near plane (> 0 in perspective).
    pub near: f64,
    /// Eye depth of the far plane (> near).
    pub far: f64,
}

/// A scene's camera at one image size.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PixelCamera {
    /// The view volume, its extents fitted to the image's aspect in perspective.
    pub frustum: Frustum,
    /// Image width in pixels.
    pub width: u32,
    /// Image height in pixels.
    pub height: u32,
}

impl PixelCamera {
    /// The camera of a `width × height` image. A perspective camera's horizontal
    /// extent follows the image's aspect ratio.
    pub fn new(camera: &Camera, width: u32, height: u32) -> PixelCamera {
        let (near, far) = (camera.near, camera.far);
        let frustum = match camera.projection {
            Projection::Orthographic { left, right, bottom, top } => {
                Frustum { orthographic: true, left, right, bottom, top, near, far }
            }
            Projection::Perspective { fov_y_deg } => {
                let top = near * (fov_y_deg.to_radians() / 2.0).tan();
                let right = top * width as f64 / height as f64;
                Frustum { orthographic: false, left: -right, right, bottom: -top, top, near, far }
            }
        };
        PixelCamera { frustum, width, height }
    }

    /// The ray through image position `(x, y)` (framebuffer pixels, y down).
    pub fn ray(&self, x: f64, y: f64) -> Ray {
        let f = &self.frustum;
        // Fractions across the view: 0 at the left/bottom edge, 1 at the right/top edge.
        let u = x / self.width as f64;
        let v = 1.0 - y / self.height as f64;
        let ex = f.left + (f.right - f.left) * u;
        let ey = f.bottom + (f.top - f.bottom) * v;
        if f.orthographic {
            Ray { origin: DVec3::new(ex, ey, 0.0), direction: DVec3::NEG_Z }
        } else {
            // (ex, ey) lies on the near plane; scale to depth 1.
            Ray { origin: DVec3::ZERO, direction: DVec3::new(ex / f.near, ey / f.near, -1.0) }
        }
    }

    /// How [`ray`](Self::ray) changes per pixel: `[∂/∂x, ∂/∂y]`, each a [`Ray`] whose
    /// `origin` and `direction` are the derivatives of the ray's origin and direction
    /// (the ray is affine in `(x, y)`, so these are the same everywhere). Ray
    /// differentials (Igehy 1999) carry them to a surface: the CPU reference's
    /// texture LOD.
    pub fn ray_derivatives(&self) -> [Ray; 2] {
        let f = &self.frustum;
        let dx = (f.right - f.left) / self.width as f64;
        let dy = -(f.top - f.bottom) / self.height as f64;
        if f.orthographic {
            [
                Ray { origin: DVec3::new(dx, 0.0, 0.0), direction: DVec3::ZERO },
                Ray { origin: DVec3::new(0.0, dy, 0.0), direction: DVec3::ZERO },
            ]
        } else {
            [
                Ray { origin: DVec3::ZERO, direction: DVec3::new(dx / f.near, 0.0, 0.0) },
                Ray { origin: DVec3::ZERO, direction: DVec3::new(0.0, dy / f.near, 0.0) },
            ]
        }
    }

    /// The ray through pixel `(col, row)`'s centre, where the rasterizer samples it.
    pub fn pixel_ray(&self, col: u32, row: u32) -> Ray {
        self.ray(col as f64 + 0.5, row as f64 + 0.5)
    }

    /// Whether eye depth `d` is inside the view volume (`near ≤ d ≤ far`).
    #[inline]
    pub fn in_depth_range(&self, d: f64) -> bool {
        d >= self.frustum.near && d <= self.frustum.far
    }

    /// The image position `(x, y)` an eye-space point projects to (the inverse of
    /// [`ray`](Self::ray) for points in front of the viewer).
    pub fn project(&self, p: DVec3) -> (f64, f64) {
        let f = &self.frustum;
        let (ex, ey) = if f.orthographic { (p.x, p.y) } else { (p.x * f.near / -p.z, p.y * f.near / -p.z) };
        let u = (ex - f.left) / (f.right - f.left);
        let v = (ey - f.bottom) / (f.top - f.bottom);
        (u * self.width as f64, (1.0 - v) * self.height as f64)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn camera(projection: Projection) -> Camera {
        Camera { projection, near: 0.5, far: 10.0 }
    }

    #[test]
    fn orthographic_pixel_centres_are_evenly_spaced_and_row_zero_is_the_top() {
        let c = PixelCamera::new(
            &camera(Projection::Orthographic { left: 0.0, right: 1.0, bottom: 0.0, top: 1.0 }),
            100,
            50,
        );
        let r = c.pixel_ray(0, 0);
        assert_eq!(r.origin, DVec3::new(0.005, 0.99, 0.0));
        assert_eq!(r.direction, DVec3::NEG_Z);
        let r = c.pixel_ray(99, 49);
        assert!((r.origin - DVec3::new(0.995, 0.01, 0.0)).length() < 1e-15);
    }

    #[test]
    fn perspective_rays_span_the_field_of_view_and_follow_the_aspect() {
        let c = PixelCamera::new(&camera(Projection::Perspective { fov_y_deg: 90.0 }), 200, 100);
        // The top edge of the image at depth 1 is at y = tan(45°) = 1; x spans ±2.
        let top_left = c.ray(0.0, 0.0);
        assert!((top_left.at(1.0) - DVec3::new(-2.0, 1.0, -1.0)).length() < 1e-12);
        let centre = c.ray(100.0, 50.0);
        assert!((centre.direction - DVec3::NEG_Z).length() < 1e-12);
        assert!((c.ray(200.0, 100.0).at(3.0) - DVec3::new(6.0, -3.0, -3.0)).length() < 1e-12);
    }

    #[test]
    fn project_inverts_ray() {
        for projection in [
            Projection::Perspective { fov_y_deg: 37.0 },
            Projection::Orthographic { left: -2.0, right: 1.0, bottom: -0.5, top: 3.0 },
        ] {
            let c = PixelCamera::new(&camera(projection), 64, 48);
            for (x, y) in [(0.5, 0.5), (13.25, 40.0), (63.5, 2.0)] {
                let p = c.ray(x, y).at(4.0);
                let (px, py) = c.project(p);
                assert!((px - x).abs() < 1e-9 && (py - y).abs() < 1e-9, "({x},{y}) -> ({px},{py})");
            }
        }
    }

    #[test]
    fn a_transformed_ray_keeps_its_depth_parameter() {
        let ray = Ray { origin: DVec3::new(1.0, 2.0, 0.0), direction: DVec3::new(0.5, 0.0, -1.0) };
        let m = DMat4::from_scale_rotation_translation(
            DVec3::new(2.0, 3.0, 0.5),
            glam::DQuat::from_rotation_z(0.3),
            DVec3::new(-1.0, 4.0, 7.0),
        );
        let moved = ray.transformed(&m);
        for d in [0.0, 0.25, 3.0] {
            assert!((moved.at(d) - m.transform_point3(ray.at(d))).length() < 1e-12, "d = {d}");
        }
        // Scaled by 2, 3 and ½ after the turn: no longer unit speed along z.
        assert!((moved.direction.z - -0.5).abs() < 1e-15, "{moved:?}");
    }

    #[test]
    fn ray_derivatives_are_one_pixel_of_ray_in_each_direction() {
        for projection in [
            Projection::Perspective { fov_y_deg: 37.0 },
            Projection::Orthographic { left: -2.0, right: 1.0, bottom: -0.5, top: 3.0 },
        ] {
            let c = PixelCamera::new(&camera(projection), 64, 48);
            let [dx, dy] = c.ray_derivatives();
            let (a, right, down) = (c.ray(10.25, 7.5), c.ray(11.25, 7.5), c.ray(10.25, 8.5));
            for (d, b) in [(dx, right), (dy, down)] {
                assert!((a.origin + d.origin - b.origin).length() < 1e-12, "{d:?}");
                assert!((a.direction + d.direction - b.direction).length() < 1e-12, "{d:?}");
            }
        }
        // A 90° perspective 200 px high: the view is 2 units tall at depth 1, 1/100 per pixel, y down.
        let c = PixelCamera::new(&camera(Projection::Perspective { fov_y_deg: 90.0 }), 200, 200);
        let [dx, dy] = c.ray_derivatives();
        assert!((dx.direction - DVec3::new(0.01, 0.0, 0.0)).length() < 1e-15);
        assert!((dy.direction - DVec3::new(0.0, -0.01, 0.0)).length() < 1e-15);
    }

    #[test]
    fn the_depth_range_is_near_to_far_inclusive() {
        let c = PixelCamera::new(&camera(Projection::Perspective { fov_y_deg: 45.0 }), 8, 8);
        assert!(c.in_depth_range(0.5) && c.in_depth_range(10.0) && c.in_depth_range(3.0));
        assert!(!c.in_depth_range(0.499) && !c.in_depth_range(10.001));
    }
}
