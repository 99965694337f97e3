//! The exact reference on the analytic plane, sphere or torus behind a built-in
//! mesh (steps 1 to 3 of the module notes in [`crate::reference`]).

use super::shade::{st_derivatives, Bump, Hit, Shader};
use super::{ReferenceError, Trace, View};
use crate::asset::cache::SceneAssets;
use crate::math::camera::{PixelCamera, Ray};
use crate::math::frame::Frame;
use crate::math::intersect;
use crate::math::mesh::Surface;
use crate::scene::{BumpPattern, Scene};
use glam::{DVec2, DVec3};

/// A scene prepared for tracing: its camera and model transform, and its exact surface.
#[derive(Clone, Debug)]
pub struct Tracer<'a> {
    view: View,
    surface: Surface,
    shader: Shader<'a>,
}

impl<'a> Tracer<'a> {
    /// Prepares `scene`; fails for a singular model transform and for surfaces or
    /// cameras outside what the scene parser accepts (possible in scenes built in
    /// code), and for a mesh file or a map (see [`Tracer::with_assets`]).
    pub fn new(scene: &'a Scene) -> Result<Tracer<'a>, ReferenceError> {
        if let BumpPattern::NormalMap(_) | BumpPattern::HeightMap(_) = scene.bump {
            return Err(ReferenceError::Unsupported {
                what: format!("bump.pattern = {:?} without its image loaded (Tracer::with_assets)", scene.bump.name()),
            });
        }
        Tracer::prepare(scene, Shader { scene, bump: Bump::Pattern(&scene.bump), color: None })
    }

    /// Prepares `scene` with its loaded textures (`assets`, whose mesh it does not
    /// use: the surface is the analytic one).
    pub fn with_assets(scene: &'a Scene, assets: &'a SceneAssets) -> Result<Tracer<'a>, ReferenceError> {
        Tracer::prepare(scene, Shader::new(scene, assets)?)
    }

    fn prepare(scene: &'a Scene, shader: Shader<'a>) -> Result<Tracer<'a>, ReferenceError> {
        let Some(surface) = Surface::from_spec(&scene.mesh) else {
            return Err(ReferenceError::Unsupported {
                what: format!("a {} mesh file on the analytic tracer (MeshTracer traces it)", scene.mesh.shape()),
            });
        };
        check_surface(&surface)?;
        Ok(Tracer { view: View::new(scene)?, surface, shader })
    }

    /// The scene's camera at its image size.
    pub fn camera(&self) -> &PixelCamera {
        &self.view.camera
    }

    /// The exact surface, in model coordinates.
    pub fn surface(&self) -> &Surface {
        &self.surface
    }

    /// The eye-space `ray` in model coordinates, still parametrized by eye depth.
    pub fn to_model(&self, ray: &Ray) -> Ray {
        self.view.ray_in_model(ray)
    }

    /// The nearest hit of the eye-space `ray` in the camera's depth range.
    pub fn hit(&self, ray: &Ray) -> Option<Hit> {
        let f = &self.view.camera.frustum;
        let model_ray = self.to_model(ray);
        let model_hit = intersect::nearest(&self.surface, &model_ray, f.near, f.far)?;
        let st = intersect::surface_params(&self.surface, model_hit.point);
        let local = self.surface.frame(st.x, st.y);
        let st_derivatives = self.shader.samples().then(|| {
            st_derivatives(
                &model_ray,
                &self.view.ray_derivatives,
                model_hit.depth,
                local.normal,
                [self.surface.dp_ds(st.x, st.y), self.surface.dp_dt(st.x, st.y)],
                [DVec2::X, DVec2::Y],
            )
        });
        let frame = Frame::from_normal_tangent(
            self.view.normal_matrix * local.normal,
            self.view.linear * local.tangent_s,
            self.view.handedness,
        );
        Some(Hit {
            depth: model_hit.depth,
            eye_point: ray.at(model_hit.depth),
            model_point: model_hit.point,
            st,
            st_derivatives,
            frame,
            back_facing: frame.normal.dot(ray.direction) > 0.0,
        })
    }

    /// The exact colour at `hit`, each channel in `[0, 1]`.
    pub fn shade(&self, hit: &Hit) -> DVec3 {
        self.shader.shade(hit)
    }

    /// The exact colour seen at image position `(x, y)` (framebuffer pixels, y down),
    /// `None` where the ray misses.
    pub fn color_at(&self, x: f64, y: f64) -> Option<DVec3> {
        Trace::sample(self, x, y).map(|(color, _)| color)
    }
}

impl Trace for Tracer<'_> {
    fn sample(&self, x: f64, y: f64) -> Option<(DVec3, DVec2)> {
        self.hit(&self.view.camera.ray(x, y)).map(|hit| (self.shade(&hit), hit.st))
    }
}

/// The scene parser's ranges for the surfaces, for scenes built in code.
fn check_surface(surface: &Surface) -> Result<(), ReferenceError> {
    let unsupported = |what: String| Err(ReferenceError::Unsupported { what });
    match *surface {
        Surface::Plane { min, max } if !(min.is_finite() && max.is_finite() && min.x < max.x && min.y < max.y) => {
            unsupported(format!("a plane from {min} to {max} (needs finite min < max in x and y)"))
        }
        Surface::Sphere { radius } if !(radius > 0.0 && radius.is_finite()) => {
            unsupported(format!("a sphere of radius {radius} (needs a finite radius > 0)"))
        }
        Surface::Torus { major_radius, minor_radius }
            if !(minor_radius > 0.0 && minor_radius < major_radius && major_radius.is_finite()) =>
        {
            unsupported(format!(
                "a torus with major_radius {major_radius} and minor_radius {minor_radius} (needs a ring torus, \
                 0 < minor_radius < major_radius: a horn or spindle torus has points with two (s, t))"
            ))
        }
        _ => Ok(()),
    }
}
