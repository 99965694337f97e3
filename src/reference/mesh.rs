//! The reference for a mesh asset: exact *given the mesh*. The triangles are the
//! surface; what the GPU approximates on them is computed exactly, per sample:
//!
//! 1. the eye-space ray goes to model space (as on an analytic surface) and meets
//!    the true triangles through the [`Bvh`] (watertight, f64, the nearest hit with
//!    `near ≤ d ≤ far`);
//! 2. the vertex attributes are interpolated with the hit's barycentric weights in
//!    f64 (on the triangle they are the perspective-correct weights the rasterizer
//!    approximates): (s, t), and the eye-space normal and tangent as the vertex
//!    shaders put them out (`glsl/vertex_frame.glsl`: `N = normalize(M₃⁻ᵀ·n)`,
//!    `B = normalize(M₃·t.xyz)`, `w = t.w·sign(det M₃)`, per vertex);
//! 3. the frame is MikkTSpace's per-pixel frame (mikktspace.h, "fast transform
//!    out"): the interpolated N and B as they are, **not normalized**, and the
//!    bitangent rebuilt there, `T = w·N × B`; the bump normal goes to eye space as
//!    `normalize(x·B + y·T + z·N)` ([`Shader::shade`]), which is what a baker
//!    working in MikkTSpace inverted;
//! 4. a map is sampled in f64 with the GPU's addressing and filter at the level the
//!    GPU would pick, from the exact derivatives of (s, t) on the hit triangle
//!    ([`st_derivatives`]: the triangle's edges and their (s, t) changes);
//! 5. L and E at the hit point, lighting two-sided.
//!
//! Front or back is the triangle's winding, as `gl_FrontFacing` has it: the renderer
//! draws counter-clockwise triangles (seen from the side their `cross(p₁ − p₀,
//! p₂ − p₀)` points to, in model coordinates) as front faces, and turns the rule over
//! for a mirroring model transform, so the ray is on the front exactly when it runs
//! against that cross product in model coordinates. A file whose normals point away
//! from its winding is lit from the side its winding says, as on the GPU.

use super::shade::{st_derivatives, Hit, Shader};
use super::{ReferenceError, Trace, View};
use crate::asset::bvh::Bvh;
use crate::asset::cache::SceneAssets;
use crate::math::camera::Ray;
use crate::math::frame::Frame;
use crate::math::mesh::Mesh;
use crate::scene::Scene;
use glam::{DVec2, DVec3};

/// One vertex as the fragment stage receives it, in f64.
#[derive(Clone, Copy, Debug, PartialEq)]
struct EyeVertex {
    /// Model coordinates.
    position: DVec3,
    st: DVec2,
    /// Eye-space unit normal.
    normal: DVec3,
    /// Eye-space unit direction of increasing s.
    tangent: DVec3,
    /// `t.w·sign(det M₃)`.
    handedness: f64,
}

/// A mesh scene prepared for tracing.
#[derive(Clone, Debug)]
pub struct MeshTracer<'a> {
    view: View,
    bvh: &'a Bvh,
    indices: &'a [u32],
    vertices: Vec<EyeVertex>,
    shader: Shader<'a>,
}

impl<'a> MeshTracer<'a> {
    /// Prepares `scene` drawn with `mesh` (instead of its `[mesh]`: a loaded mesh
    /// file), its hierarchy `bvh` and the textures of `assets`. Fails for a singular
    /// model transform, a camera the parser would refuse, and a hierarchy not built
    /// over this mesh.
    pub fn new(
        scene: &'a Scene,
        mesh: &'a Mesh,
        bvh: &'a Bvh,
        assets: &'a SceneAssets,
    ) -> Result<MeshTracer<'a>, ReferenceError> {
        let view = View::new(scene)?;
        let triangles = mesh.indices.len() / 3;
        if bvh.len() != triangles {
            return Err(ReferenceError::Unsupported {
                what: format!("a hierarchy of {} triangles over a mesh of {triangles}", bvh.len()),
            });
        }
        let vertices = mesh
            .vertices
            .iter()
            .map(|v| {
                let f = |a: &[f32]| DVec3::new(a[0] as f64, a[1] as f64, a[2] as f64);
                EyeVertex {
                    position: f(&v.position),
                    st: DVec2::new(v.st[0] as f64, v.st[1] as f64),
                    normal: (view.normal_matrix * f(&v.normal)).normalize(),
                    tangent: (view.linear * f(&v.tangent)).normalize(),
                    handedness: v.tangent[3] as f64 * view.handedness,
                }
            })
            .collect();
        Ok(MeshTracer { view, bvh, indices: &mesh.indices, vertices, shader: Shader::new(scene, assets)? })
    }

    /// The nearest hit of the eye-space `ray` in the camera's depth range.
    pub fn hit(&self, ray: &Ray) -> Option<Hit> {
        let f = &self.view.camera.frustum;
        let model_ray = self.view.ray_in_model(ray);
        let hit = self.bvh.intersect(&model_ray, f.near, f.far)?;
        let k = 3 * hit.triangle as usize;
        let [a, b, c] = [0, 1, 2].map(|i| &self.vertices[self.indices[k + i] as usize]);
        let w = hit.barycentric;
        let mix = |f: fn(&EyeVertex) -> DVec3| w.x * f(a) + w.y * f(b) + w.z * f(c);
        let st = w.x * a.st + w.y * b.st + w.z * c.st;
        let (e1, e2) = (b.position - a.position, c.position - a.position);
        let winding = e1.cross(e2);
        let st_derivatives = self.shader.samples().then(|| {
            st_derivatives(
                &model_ray,
                &self.view.ray_derivatives,
                hit.distance,
                winding,
                [e1, e2],
                [b.st - a.st, c.st - a.st],
            )
        });
        let normal = mix(|v| v.normal);
        let tangent = mix(|v| v.tangent);
        let handedness = w.x * a.handedness + w.y * b.handedness + w.z * c.handedness;
        Some(Hit {
            depth: hit.distance,
            eye_point: ray.at(hit.distance),
            model_point: model_ray.at(hit.distance),
            st,
            st_derivatives,
            frame: Frame::new(tangent, handedness * normal.cross(tangent), normal),
            back_facing: winding.dot(model_ray.direction) > 0.0,
        })
    }

    /// The colour at `hit`, each channel in `[0, 1]`.
    pub fn shade(&self, hit: &Hit) -> DVec3 {
        self.shader.shade(hit)
    }
}

impl Trace for MeshTracer<'_> {
    fn sample(&self, x: f64, y: f64) -> Option<(DVec3, DVec2)> {
        self.hit(&self.view.camera.ray(x, y)).map(|hit| (self.shade(&hit), hit.st))
    }
}
