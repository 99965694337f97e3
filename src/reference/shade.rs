//! What both tracers share once a ray has hit: the [`Hit`] (point, (s, t) and, for
//! a shader that samples a texture, how it changes per pixel; frame, side), the bump
//! normal there (a procedural pattern or a sampled normal map) and the lighting.
//!
//! Texture LOD. The GPU picks a mip level from the screen-space derivatives of the
//! interpolated (s, t) over a 2×2 quad; the reference takes the exact derivatives at
//! the sample position, by ray differentials (Igehy, "Tracing Ray Differentials",
//! 1999): the camera's ray changes by [`PixelCamera::ray_derivatives`] per pixel;
//! where it meets a surface at depth `d` with normal `g`, the hit point moves by
//! `dP = q − (q·g)/(D·g)·D` with `q = dO + d·dD` (the move within the tangent plane),
//! and `dP = a·e₁ + b·e₂` in the surface's two directions `e₁, e₂` (a triangle's
//! edges, or `∂P/∂s`, `∂P/∂t` on an analytic surface) gives
//! `d(s, t) = a·Δst₁ + b·Δst₂`. [`Sampler::sample`] turns those into λ as Vulkan
//! does.
//!
//! [`PixelCamera::ray_derivatives`]: crate::math::camera::PixelCamera::ray_derivatives

use super::ReferenceError;
use crate::asset::cache::{SampledTexture, SceneAssets};
use crate::asset::mipmap::MipChain;
use crate::asset::normal_map::NormalEncoding;
use crate::asset::sampler::Sampler;
use crate::math::bump;
use crate::math::camera::Ray;
use crate::math::frame::Frame;
use crate::math::shading;
use crate::scene::{BumpPattern, Scene};
use glam::{DVec2, DVec3, DVec4};

/// Where an eye-space ray meets the surface, with everything shading needs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Hit {
    /// Eye depth of the hit (the ray parameter).
    pub depth: f64,
    /// The hit point in eye coordinates.
    pub eye_point: DVec3,
    /// The hit point in model coordinates.
    pub model_point: DVec3,
    /// The (s, t) of the hit point (on an analytic surface exact, periodic parameters
    /// in `[0, 1)`; on a mesh interpolated barycentrically).
    pub st: DVec2,
    /// How `st` changes per pixel to the right and per pixel down, at this point:
    /// `Some` exactly when the tracer that made the hit has a [`Shader`] that
    /// [samples](Shader::samples) a texture, the one reader of them (a procedural
    /// bump under a plain colour skips their ray differentials). Shade a hit with the
    /// tracer that made it.
    pub st_derivatives: Option<[DVec2; 2]>,
    /// The front frame at the hit, in eye coordinates: on an analytic surface its
    /// exact, orthonormal frame; on a mesh the interpolated vertex vectors as they
    /// are (see `reference::mesh`).
    pub frame: Frame,
    /// The ray meets the back of the surface.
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

/// `d(s, t)` per pixel in x and y at a hit (see the module notes): `ray` and its
/// per-pixel derivatives `per_pixel` in one space (model), the hit at ray parameter
/// `depth` on a surface with normal `normal` (any length), spanned there by
/// `directions` along which (s, t) changes by `st_changes`.
///
/// Where the directions do not span a plane (the sphere's poles, where `∂P/∂s`
/// vanishes) (s, t) changes without bound: both derivatives are infinite, which
/// the sampler reads as the coarsest level. A ray along the surface (`D·g = 0`)
/// cannot hit it.
pub fn st_derivatives(
    ray: &Ray,
    per_pixel: &[Ray; 2],
    depth: f64,
    normal: DVec3,
    directions: [DVec3; 2],
    st_changes: [DVec2; 2],
) -> [DVec2; 2] {
    let [e1, e2] = directions;
    let (g11, g12, g22) = (e1.dot(e1), e1.dot(e2), e2.dot(e2));
    let det = g11 * g22 - g12 * g12;
    if !det.is_finite() || det <= 0.0 {
        return [DVec2::INFINITY; 2];
    }
    let facing = ray.direction.dot(normal);
    per_pixel.map(|d| {
        let q = d.origin + depth * d.direction;
        let moved = q - (q.dot(normal) / facing) * ray.direction;
        let (r1, r2) = (moved.dot(e1), moved.dot(e2));
        let a = (g22 * r1 - g12 * r2) / det;
        let b = (g11 * r2 - g12 * r1) / det;
        a * st_changes[0] + b * st_changes[1]
    })
}

/// A loaded texture with the sampler that reads it.
#[derive(Clone, Copy, Debug)]
pub struct Sampled<'a> {
    /// The texture's levels (all of them with mipmaps on, else the base level).
    pub chain: &'a MipChain,
    /// Filter, wrap and mipmap mode, as the GPU's sampler has them.
    pub sampler: Sampler,
}

impl<'a> Sampled<'a> {
    /// `texture` with the sampler its settings make (the GPU's).
    pub fn of(texture: &'a SampledTexture) -> Sampled<'a> {
        Sampled { chain: &texture.chain, sampler: texture.sampling.sampler() }
    }

    /// The filtered texel at `hit`'s (s, t), at the LOD its derivatives give.
    pub fn sample(&self, hit: &Hit) -> DVec4 {
        let [dx, dy] = hit.st_derivatives.expect("a tracer whose shader samples a texture gives its hits derivatives");
        self.sampler.sample(self.chain, hit.st, dx, dy)
    }
}

/// Where the bump normal comes from.
#[derive(Clone, Copy, Debug)]
pub enum Bump<'a> {
    /// A procedural pattern at the hit's (s, t).
    Pattern(&'a BumpPattern),
    /// A normal map (or a height map made one) sampled at the hit's (s, t): the
    /// encoded texels filtered first, decoded after, as the GPU does.
    Map {
        /// The map's texels and the sampler that reads them.
        texture: Sampled<'a>,
        /// How its texels encode the normals: scale, green's direction, channels.
        encoding: NormalEncoding,
    },
}

impl Bump<'_> {
    /// The unit (s, t, h) normal at `hit`.
    pub fn normal(&self, hit: &Hit) -> DVec3 {
        match self {
            Bump::Pattern(pattern) => bump::normal(pattern, hit.st.x, hit.st.y),
            Bump::Map { texture, encoding } => encoding.decode(texture.sample(hit).truncate()),
        }
    }
}

/// A scene's bump, base colour and lighting, for shading hits.
#[derive(Clone, Copy, Debug)]
pub struct Shader<'a> {
    /// The scene whose light and `[shading]` it applies.
    pub scene: &'a Scene,
    /// Where the bump normal comes from: the scene's pattern or its loaded map.
    pub bump: Bump<'a>,
    /// A base colour texture (linear RGB), multiplying `shading.color`.
    pub color: Option<Sampled<'a>>,
}

impl<'a> Shader<'a> {
    /// The scene's shading with its loaded `assets`: the normal map, if it has one,
    /// instead of the procedural pattern, and the base colour texture.
    /// Fails for a map pattern whose map `assets` lacks.
    pub fn new(scene: &'a Scene, assets: &'a SceneAssets) -> Result<Shader<'a>, ReferenceError> {
        let bump = match (&assets.normal_map, &scene.bump) {
            (Some(map), _) => Bump::Map { texture: Sampled::of(&map.texture), encoding: map.encoding },
            (None, BumpPattern::NormalMap(_) | BumpPattern::HeightMap(_)) => {
                return Err(ReferenceError::Unsupported {
                    what: format!("bump.pattern = {:?} without its map loaded", scene.bump.name()),
                })
            }
            (None, pattern) => Bump::Pattern(pattern),
        };
        Ok(Shader { scene, bump, color: assets.base_color.as_deref().map(Sampled::of) })
    }

    /// Whether it samples a texture (a normal map, a base colour texture), which
    /// reads the hits' [`Hit::st_derivatives`] for its level of detail.
    pub fn samples(&self) -> bool {
        matches!(self.bump, Bump::Map { .. }) || self.color.is_some()
    }

    /// The colour at `hit`, each channel in `[0, 1]`: the bump normal goes to eye
    /// space through the shading frame, `n = normalize([B T N]·n_local)`, and is lit
    /// there with the per-point light and view vectors.
    pub fn shade(&self, hit: &Hit) -> DVec3 {
        let frame = hit.shading_frame();
        let n = frame.to_eye(self.bump.normal(hit)).normalize();
        let l = shading::light_vector(&self.scene.light, hit.eye_point, frame.normal.normalize());
        let v = shading::view_vector(hit.eye_point);
        let shading = &self.scene.shading;
        let color = match self.color {
            Some(texture) => shading.color * texture.sample(hit).truncate(),
            None => shading.color,
        };
        shading::shade_colored(shading, color, n, l, v)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_head_on_ray_on_a_plane_moves_by_its_origin_step() {
        // An orthographic ray down −z onto z = 0, one pixel = (0.01, −0.02) in x, y;
        // (s, t) = (x, y)/2: d(s, t)/dx = (0.005, 0), d(s, t)/dy = (0, −0.01).
        let ray = Ray { origin: DVec3::new(0.3, 0.4, 5.0), direction: DVec3::NEG_Z };
        let per_pixel = [
            Ray { origin: DVec3::new(0.01, 0.0, 0.0), direction: DVec3::ZERO },
            Ray { origin: DVec3::new(0.0, -0.02, 0.0), direction: DVec3::ZERO },
        ];
        let d = st_derivatives(
            &ray,
            &per_pixel,
            5.0,
            DVec3::Z,
            [DVec3::X, DVec3::Y],
            [DVec2::new(0.5, 0.0), DVec2::new(0.0, 0.5)],
        );
        assert_eq!(d, [DVec2::new(0.005, 0.0), DVec2::new(0.0, -0.01)]);
    }

    #[test]
    fn a_grazing_perspective_ray_stretches_the_step_by_the_slant() {
        // Eye at the origin, the tilted plane tan α·x + z = −h, (s, t) = (x, y) of the
        // hit point: the derivatives against central differences of the exact hit.
        let (h, tan_a) = (2.0, 0.7);
        let normal = DVec3::new(tan_a, 0.0, 1.0); // plane: tan_a·x + z = −h
        let e1 = DVec3::new(1.0, 0.0, -tan_a);
        let e2 = DVec3::Y;
        let hit_of = |dir: DVec3| {
            let d = -h / normal.dot(dir);
            d * dir
        };
        let st_of = |p: DVec3| DVec2::new(p.x, p.y); // s = x along e1's x, t = y
        let dir = DVec3::new(0.1, 0.05, -1.0);
        let depth = -h / normal.dot(dir);
        let step = 1e-3;
        let per_pixel = [
            Ray { origin: DVec3::ZERO, direction: DVec3::new(step, 0.0, 0.0) },
            Ray { origin: DVec3::ZERO, direction: DVec3::new(0.0, -step, 0.0) },
        ];
        let ray = Ray { origin: DVec3::ZERO, direction: dir };
        let d = st_derivatives(&ray, &per_pixel, depth, normal, [e1, e2], [DVec2::X, DVec2::Y]);
        // Central differences of the exact (s, t) over a tenth of the step.
        let fd = |delta: DVec3| {
            let h = 0.01; // a change of 1e-5 in the direction
            (st_of(hit_of(dir + h * delta)) - st_of(hit_of(dir - h * delta))) / (2.0 * h)
        };
        let expected = [fd(per_pixel[0].direction), fd(per_pixel[1].direction)];
        for k in 0..2 {
            assert!((d[k] - expected[k]).length() < 1e-9 * step, "{k}: {} against {}", d[k], expected[k]);
        }
        // Degenerate directions (a pole): infinite.
        let d = st_derivatives(&ray, &per_pixel, depth, normal, [DVec3::ZERO, e2], [DVec2::X, DVec2::Y]);
        assert_eq!(d, [DVec2::INFINITY; 2]);
    }
}
