//! The exact CPU reference: a [`Scene`] rendered in f64 on the analytic surface
//! behind the mesh, with no tessellation and no interpolation.
//!
//! Per sample position (by default one per pixel, at the pixel centre where the
//! rasterizer samples, [`PixelCamera::pixel_ray`]):
//!
//! 1. the eye-space ray of the scene's camera (perspective or orthographic) is
//!    mapped into model space by the inverse of `scene.model.matrix()`; its
//!    parameter stays the eye depth `d` (see [`intersect`]);
//! 2. the nearest intersection with the exact plane patch, sphere or torus with
//!    `near ≤ d ≤ far` is found ([`intersect::nearest`]; the torus is a quartic,
//!    [`quartic`](crate::math::quartic));
//! 3. the hit point's exact (s, t) come from inverting the parametrization
//!    ([`intersect::surface_params`], periodic parameters wrapped to `[0, 1)`), and
//!    its exact frame from [`Surface::frame`] carried into eye space as the vertex
//!    shaders carry a vertex's (`glsl/vertex_frame.glsl`): `B = normalize(M₃·b)`,
//!    `N = normalize(M₃⁻ᵀ·n)`, `T = sign(det M₃)·N × B`
//!    ([`Frame::from_normal_tangent`]). `B ⊥ N` holds exactly for any invertible M₃
//!    (`(M₃b)·(M₃⁻ᵀn) = b·n = 0`), so this frame is orthonormal, and normalizing its
//!    columns as `glsl/eye.frag` does changes nothing;
//! 4. lighting is two-sided (see [`crate::math::shading`]): a point seen from behind
//!    is shaded with [`Frame::flipped`];
//! 5. the bump normal `bump::normal(s, t)` goes to eye space through the frame and
//!    is lit there with the exact per-point light and view vectors:
//!    `shade(normalize([B T N]·n), light_vector(P, N), view_vector(P))`.
//!
//! Front or back. The GPU's `gl_FrontFacing` is the winding of the projected
//! triangle, that is the side of the surface the *ray* comes from; the reference
//! takes the same side on the exact surface: back when `N·direction > 0`. Under a
//! perspective camera the ray direction is `P/d`, so this is the sign of `N·V`
//! (`V = view_vector(P)`); under an orthographic one the rays are parallel to −z
//! while `V` still points at the eye-space origin, and near a sphere's silhouette
//! `N·V < 0` on the side the camera sees: there only the ray direction agrees with
//! the rasterizer.
//!
//! Output. [`render`] returns a [`Reference`]: the RGBA8 image (RGB quantized as the
//! GPU's UNORM8 write does, `round(255·clamp(c, 0, 1))`, the background where
//! nothing is hit; alpha the coverage), the unquantized colours in levels
//! (`255·c`), and the coverage. With `samples = N` the pixel is sampled at the N×N
//! positions `((i + ½)/N, (j + ½)/N)` and box-filtered: the mean colour, a miss
//! counting as the background, and coverage = the fraction of samples that hit.
//!
//! Edges and depth. The plane patch includes its edges (`min ≤ (x, y) ≤ max`), where
//! the rasterizer applies its top-left rule; the depth range includes both ends, as
//! the GPU's clip volume does. The sphere's poles are single points whose longitude
//! is undefined: there `s = 0` and `B` is [`Surface::frame`]'s limit direction for
//! `s = 0`, `+x`. On the seams (`s = 0` on the sphere and torus, `t = 0` on the
//! torus) the wrapped parameter is 0, where the mesh also has vertices at 1.

use crate::math::bump;
use crate::math::camera::{PixelCamera, Ray};
use crate::math::frame::Frame;
use crate::math::intersect;
use crate::math::mesh::Surface;
use crate::math::shading;
use crate::scene::{Projection, Scene};
use glam::{DMat3, DMat4, DVec2, DVec3};
use rayon::prelude::*;

/// The most sub-pixel positions per pixel side (`samples` = N gives N×N per pixel).
pub const MAX_SAMPLES: u32 = 16;

/// Why a scene has no reference image.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum ReferenceError {
    #[error(
        "samples = {samples} is out of range: the reference takes 1..={max} sub-pixel positions per pixel side \
         (N×N per pixel; 1 = the pixel centre)",
        max = MAX_SAMPLES
    )]
    Samples { samples: u32 },
    #[error(
        "the model transform is not invertible (det = {determinant:e}): the reference maps each ray into model \
         space with its inverse; every scale component must be non-zero"
    )]
    SingularModel { determinant: f64 },
    #[error("the exact reference cannot render this scene: {what}")]
    Unsupported { what: String },
}

/// How to render the reference.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ReferenceOptions {
    /// Sub-pixel positions per pixel side, `1..=MAX_SAMPLES`: N×N stratified positions
    /// per pixel, box-filtered. 1 samples the pixel centre only.
    pub samples: u32,
}

impl Default for ReferenceOptions {
    fn default() -> Self {
        ReferenceOptions { samples: 1 }
    }
}

/// A reference rendering. Pixel `(col, row)` is entry `row·width + col` of each vector.
#[derive(Clone, Debug, PartialEq)]
pub struct Reference {
    pub width: u32,
    pub height: u32,
    /// The `samples` it was rendered with (N×N per pixel).
    pub samples: u32,
    /// RGB: [`levels`](Self::levels) quantized as a UNORM8 write; alpha:
    /// `round(255·coverage)` (255 where the surface covers the pixel, 0 where not).
    pub image: image::RgbaImage,
    /// The exact colour in levels (`255·c`, in `0..=255`): the mean over the
    /// pixel's samples, misses counting as the background.
    pub levels: Vec<[f64; 3]>,
    /// The fraction of the pixel's samples that hit the surface (`k/N²`).
    pub coverage: Vec<f64>,
    /// Whether any sample of the pixel hit the surface (`coverage > 0`).
    pub covered: Vec<bool>,
    /// How many pixels are `covered`.
    pub covered_count: usize,
}

impl Reference {
    /// The index of pixel `(col, row)` in the vectors.
    #[inline]
    pub fn index(&self, col: u32, row: u32) -> usize {
        row as usize * self.width as usize + col as usize
    }

    /// The exact colour of pixel `(col, row)` in levels.
    pub fn level(&self, col: u32, row: u32) -> [f64; 3] {
        self.levels[self.index(col, row)]
    }

    /// The fraction of pixel `(col, row)`'s samples that hit the surface.
    pub fn coverage_at(&self, col: u32, row: u32) -> f64 {
        self.coverage[self.index(col, row)]
    }

    /// Whether any sample of pixel `(col, row)` hit the surface.
    pub fn is_covered(&self, col: u32, row: u32) -> bool {
        self.covered[self.index(col, row)]
    }
}

/// A level (`255·c`) as a UNORM8 write stores it: `round(clamp(level, 0, 255))`.
#[inline]
pub fn quantize_level(level: f64) -> u8 {
    level.clamp(0.0, 255.0).round() as u8
}

/// A colour channel in `0..=1` as a UNORM8 write stores it: `round(255·clamp(c, 0, 1))`.
#[inline]
pub fn unorm8(c: f64) -> u8 {
    quantize_level(255.0 * c)
}

/// Renders `scene`'s exact reference, in parallel over rows.
pub fn render(scene: &Scene, options: &ReferenceOptions) -> Result<Reference, ReferenceError> {
    let n = options.samples;
    if n == 0 || n > MAX_SAMPLES {
        return Err(ReferenceError::Samples { samples: n });
    }
    let tracer = Tracer::new(scene)?;
    let (width, height) = (scene.width as usize, scene.height as usize);
    let mut levels = vec![[0.0; 3]; width * height];
    let mut coverage = vec![0.0; width * height];
    if width > 0 {
        levels.par_chunks_mut(width).zip(coverage.par_chunks_mut(width)).enumerate().for_each(
            |(row, (levels, coverage))| {
                for (col, (level, cov)) in levels.iter_mut().zip(coverage.iter_mut()).enumerate() {
                    (*level, *cov) = tracer.pixel(col as u32, row as u32, n);
                }
            },
        );
    }
    let mut raw = Vec::with_capacity(width * height * 4);
    for (level, &cov) in levels.iter().zip(&coverage) {
        raw.extend(level.map(quantize_level));
        raw.push(unorm8(cov));
    }
    let image = image::RgbaImage::from_raw(scene.width, scene.height, raw).ok_or_else(|| {
        ReferenceError::Unsupported { what: format!("an image of {} × {} pixels", scene.width, scene.height) }
    })?;
    let covered: Vec<bool> = coverage.iter().map(|&c| c > 0.0).collect();
    let covered_count = covered.iter().filter(|&&c| c).count();
    Ok(Reference {
        width: scene.width,
        height: scene.height,
        samples: n,
        image,
        levels,
        coverage,
        covered,
        covered_count,
    })
}

/// The exact `(s, t)` of the surface point each pixel centre sees, row 0 (the top)
/// first, `[NaN, NaN]` where the ray misses: what the pages' pixel inspector shows
/// (`bumpmap serve`'s `/st.bin`, the reports' viewer).
pub fn surface_params(scene: &Scene) -> Result<Vec<[f32; 2]>, ReferenceError> {
    let tracer = Tracer::new(scene)?;
    let width = scene.width as usize;
    let mut st = vec![[f32::NAN; 2]; width * scene.height as usize];
    st.par_chunks_mut(width.max(1)).enumerate().for_each(|(row, line)| {
        for (col, out) in line.iter_mut().enumerate() {
            if let Some(hit) = tracer.hit(&tracer.camera().pixel_ray(col as u32, row as u32)) {
                *out = [hit.st.x as f32, hit.st.y as f32];
            }
        }
    });
    Ok(st)
}

/// Where an eye-space ray meets the exact surface, with everything shading needs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Hit {
    /// Eye depth of the hit (the ray parameter).
    pub depth: f64,
    /// The hit point in eye coordinates.
    pub eye_point: DVec3,
    /// The hit point in model coordinates.
    pub model_point: DVec3,
    /// The exact (s, t) of the hit point (periodic parameters in `[0, 1)`).
    pub st: DVec2,
    /// The front (outward) frame at the hit, in eye coordinates.
    pub frame: Frame,
    /// The ray meets the back of the surface (`N·direction > 0`).
    pub back_facing: bool,
}

impl Hit {
    /// The frame lighting uses: [`frame`](Self::frame), flipped on the back side.
    pub fn shading_frame(&self) -> Frame {
        if self.back_facing {
            self.frame.flipped()
        } else {
            self.frame
        }
    }
}

/// A scene prepared for tracing: its camera, exact surface and the model transform's
/// inverse, normal matrix and handedness.
#[derive(Clone, Debug)]
pub struct Tracer<'a> {
    scene: &'a Scene,
    camera: PixelCamera,
    surface: Surface,
    to_model: DMat4,
    /// `M₃`: carries tangents from model to eye coordinates.
    linear: DMat3,
    /// `M₃⁻ᵀ`: carries normals.
    normal_matrix: DMat3,
    /// `sign(det M₃)`: −1 for a mirroring transform.
    handedness: f64,
    /// The background colour.
    background: DVec3,
}

impl<'a> Tracer<'a> {
    /// Prepares `scene`; fails for a singular model transform and for surfaces or
    /// cameras outside what the scene parser accepts (possible in scenes built in code).
    pub fn new(scene: &'a Scene) -> Result<Tracer<'a>, ReferenceError> {
        check_scene(scene)?;
        let model = scene.model.matrix();
        let linear = DMat3::from_mat4(model);
        let determinant = linear.determinant();
        if !(determinant != 0.0 && determinant.is_finite()) {
            return Err(ReferenceError::SingularModel { determinant });
        }
        let to_model = model.inverse();
        if !to_model.is_finite() {
            return Err(ReferenceError::SingularModel { determinant });
        }
        Ok(Tracer {
            scene,
            camera: PixelCamera::new(&scene.camera, scene.width, scene.height),
            surface: Surface::from_spec(&scene.mesh),
            to_model,
            linear,
            normal_matrix: linear.inverse().transpose(),
            handedness: determinant.signum(),
            background: scene.background,
        })
    }

    /// The scene's camera at its image size.
    pub fn camera(&self) -> &PixelCamera {
        &self.camera
    }

    /// The exact surface, in model coordinates.
    pub fn surface(&self) -> &Surface {
        &self.surface
    }

    /// The eye-space `ray` in model coordinates, still parametrized by eye depth.
    pub fn to_model(&self, ray: &Ray) -> Ray {
        ray.transformed(&self.to_model)
    }

    /// The nearest hit of the eye-space `ray` in the camera's depth range.
    pub fn hit(&self, ray: &Ray) -> Option<Hit> {
        let f = &self.camera.frustum;
        let model_hit = intersect::nearest(&self.surface, &self.to_model(ray), f.near, f.far)?;
        let st = intersect::surface_params(&self.surface, model_hit.point);
        let local = self.surface.frame(st.x, st.y);
        let frame = Frame::from_normal_tangent(
            self.normal_matrix * local.normal,
            self.linear * local.tangent_s,
            self.handedness,
        );
        Some(Hit {
            depth: model_hit.depth,
            eye_point: ray.at(model_hit.depth),
            model_point: model_hit.point,
            st,
            frame,
            back_facing: frame.normal.dot(ray.direction) > 0.0,
        })
    }

    /// The exact colour at `hit`, each channel in `[0, 1]`.
    pub fn shade(&self, hit: &Hit) -> DVec3 {
        let frame = hit.shading_frame();
        let n = frame.to_eye(bump::normal(&self.scene.bump, hit.st.x, hit.st.y)).normalize();
        let l = shading::light_vector(&self.scene.light, hit.eye_point, frame.normal);
        let v = shading::view_vector(hit.eye_point);
        shading::shade(&self.scene.shading, n, l, v)
    }

    /// The exact colour seen at image position `(x, y)` (framebuffer pixels, y down),
    /// `None` where the ray misses.
    pub fn color_at(&self, x: f64, y: f64) -> Option<DVec3> {
        self.hit(&self.camera.ray(x, y)).map(|hit| self.shade(&hit))
    }

    /// Pixel `(col, row)` with `n × n` samples: (colour in levels, coverage).
    fn pixel(&self, col: u32, row: u32, n: u32) -> ([f64; 3], f64) {
        let step = 1.0 / n as f64;
        let mut sum = DVec3::ZERO;
        let mut hits = 0u32;
        for j in 0..n {
            let y = row as f64 + (j as f64 + 0.5) * step;
            for i in 0..n {
                let x = col as f64 + (i as f64 + 0.5) * step;
                match self.color_at(x, y) {
                    Some(c) => {
                        sum += c;
                        hits += 1;
                    }
                    None => sum += self.background,
                }
            }
        }
        let count = (n * n) as f64;
        ((255.0 * (sum / count)).to_array(), hits as f64 / count)
    }
}

/// The scene parser's ranges for what the reference relies on, for scenes built in code.
fn check_scene(scene: &Scene) -> Result<(), ReferenceError> {
    let unsupported = |what: String| Err(ReferenceError::Unsupported { what });
    let surface = Surface::from_spec(&scene.mesh);
    match surface {
        Surface::Plane { min, max } if !(min.is_finite() && max.is_finite() && min.x < max.x && min.y < max.y) => {
            return unsupported(format!("a plane from {min} to {max} (needs finite min < max in x and y)"));
        }
        Surface::Sphere { radius } if !(radius > 0.0 && radius.is_finite()) => {
            return unsupported(format!("a sphere of radius {radius} (needs a finite radius > 0)"));
        }
        Surface::Torus { major_radius, minor_radius }
            if !(minor_radius > 0.0 && minor_radius < major_radius && major_radius.is_finite()) =>
        {
            return unsupported(format!(
                "a torus with major_radius {major_radius} and minor_radius {minor_radius} (needs a ring torus, \
                 0 < minor_radius < major_radius: a horn or spindle torus has points with two (s, t))"
            ));
        }
        _ => {}
    }
    let c = &scene.camera;
    let near_ok = match c.projection {
        Projection::Perspective { fov_y_deg } => {
            if !(fov_y_deg > 0.0 && fov_y_deg < 180.0) {
                return unsupported(format!("a perspective camera with fov_y_deg = {fov_y_deg} (needs 0 < fov < 180)"));
            }
            c.near > 0.0
        }
        Projection::Orthographic { .. } => c.near >= 0.0,
    };
    if !(near_ok && c.near < c.far && c.far.is_finite()) {
        return unsupported(format!(
            "a camera with near = {} and far = {} (needs 0 < near < far for perspective, 0 ≤ near < far for \
             orthographic)",
            c.near, c.far
        ));
    }
    Ok(())
}
