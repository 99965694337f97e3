//! Baking a scene's procedural bump into a tangent-space normal map
//! (`bumpmap bake`), in the mesh's UV layout, so that the procedural surface and
//! its baked twin can be compared.
//!
//! The texel at column x, row y holds the pattern's exact (s, t, h) normal at the
//! texel's centre `(s, t) = ((x + ½)/size, (y + ½)/size)`, encoded green up (glTF's
//! convention, [`NormalEncoding::default`]) and rounded to 8 or 16 bits
//! ([`bake_png`]). A map is sampled at the mesh's own (s, t) (row ⌊t·size⌋), so every
//! texel is where the mesh samples that (s, t), whatever its UV islands: the map
//! sampled at a point decodes to the pattern's normal there up to rounding and
//! filtering, which is what baking it measures. Every texel is baked, also those no
//! triangle uses, so that filtering across an island's edge reads the pattern, not
//! a border.
//!
//! A map covers (s, t) in `[0, 1]²` once; a mesh whose (s, t) leave it would be drawn
//! with the map repeated, which is not the pattern there, so it is refused. A
//! pattern that does not repeat over `[0, 1]²` (the ripples, mostly) is best sampled
//! with `bump.wrap = "clamp"`: a repeating sampler filters the opposite edges
//! together within half a texel of them.

use crate::asset::normal_map::{bake_png, NormalEncoding};
use crate::asset::LoadedMesh;
use crate::math::bump;
use crate::math::mesh::Surface;
use crate::scene::{BumpPattern, Scene};
use glam::DVec2;

/// The largest map side: the side of the largest square texture a scene may load
/// back (`asset::Limits::max_texture_pixels`, 16M texels).
pub const MAX_BAKE_SIZE: u32 = 4096;

/// How far (s, t) may stray outside `[0, 1]` (f32 rounding of a UV written as 0 or 1).
const ST_SLACK: f64 = 1e-6;

/// Why a scene could not be baked.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum BakeError {
    /// The scene's bump is a map already, not a procedural pattern.
    #[error(
        "bump.pattern = {pattern:?} is already a map: bake turns a procedural pattern (ripple-planar, \
         ripple-radial, orange-book, none) into a normal map"
    )]
    NotProcedural {
        /// The pattern's name in the scene file: `normal-map` or `height-map`.
        pattern: &'static str,
    },
    /// The mesh (or one of its primitives) has no (s, t) to lay the map out by.
    #[error("{mesh} has no texture coordinates: there is no UV layout to bake into")]
    NoTextureCoordinates {
        /// The mesh, as the message names it: a primitive's name, or `the … mesh`.
        mesh: String,
    },
    /// The mesh's (s, t) leave `[0, 1]²`, which a map covers once.
    #[error(
        "{mesh} has (s, t) from ({:.6}, {:.6}) to ({:.6}, {:.6}), and a map covers [0, 1]² once: the pattern \
         outside it cannot be baked (the map would repeat there)",
        min.x, min.y, max.x, max.y
    )]
    OutsideTheMap {
        /// The mesh file's path as written in the scene, or the built-in surface
        /// (`the built-in … (mesh.min and mesh.max)`).
        mesh: String,
        /// The least s and the least t the mesh spans.
        min: DVec2,
        /// The greatest s and the greatest t the mesh spans.
        max: DVec2,
    },
    /// [`BakeOptions::size`] is outside `1..=`[`MAX_BAKE_SIZE`].
    #[error("a map of {size}×{size} texels: the size must be 1..={MAX_BAKE_SIZE}")]
    Size {
        /// The side asked for, in texels.
        size: u32,
    },
    /// [`BakeOptions::bits`] is neither 8 nor 16.
    #[error("{bits}-bit samples: a baked map has 8 or 16")]
    Bits {
        /// The bits per sample asked for.
        bits: u8,
    },
    /// The PNG encoder failed (its message).
    #[error("encoding the PNG: {0}")]
    Encode(String),
}

/// How to bake.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct BakeOptions {
    /// Width and height of the map, in texels.
    pub size: u32,
    /// Bits per PNG sample: 8 or 16.
    pub bits: u8,
}

impl Default for BakeOptions {
    /// 1024×1024, 8 bits.
    fn default() -> Self {
        BakeOptions { size: 1024, bits: 8 }
    }
}

/// The (s, t) the scene's mesh spans: the built-in surface's parameter range, or the
/// loaded mesh file's bounding box in (s, t).
fn st_range(scene: &Scene, mesh: Option<&LoadedMesh>) -> Result<(DVec2, DVec2), BakeError> {
    if let Some(surface) = Surface::from_spec(&scene.mesh) {
        return Ok(surface.param_range());
    }
    let name = || format!("the {} mesh", scene.mesh.shape());
    let loaded = mesh.ok_or_else(|| BakeError::NoTextureCoordinates { mesh: name() })?;
    if !loaded.has_st() {
        let without = loaded.primitives.iter().find(|p| !p.has_st).map_or_else(name, |p| p.name.clone());
        return Err(BakeError::NoTextureCoordinates { mesh: without });
    }
    let (mut min, mut max) = (DVec2::INFINITY, DVec2::NEG_INFINITY);
    for v in &loaded.mesh.vertices {
        let st = DVec2::new(v.st[0] as f64, v.st[1] as f64);
        (min, max) = (min.min(st), max.max(st));
    }
    Ok((min, max))
}

/// The PNG of `scene`'s procedural bump baked into its mesh's UV layout (see the
/// module notes). `mesh` is the loaded mesh file, for a scene that draws one.
pub fn bake(scene: &Scene, mesh: Option<&LoadedMesh>, options: &BakeOptions) -> Result<Vec<u8>, BakeError> {
    if let BumpPattern::NormalMap(_) | BumpPattern::HeightMap(_) = scene.bump {
        return Err(BakeError::NotProcedural { pattern: scene.bump.name() });
    }
    if !(1..=MAX_BAKE_SIZE).contains(&options.size) {
        return Err(BakeError::Size { size: options.size });
    }
    if !matches!(options.bits, 8 | 16) {
        return Err(BakeError::Bits { bits: options.bits });
    }
    let (min, max) = st_range(scene, mesh)?;
    if min.min_element() < -ST_SLACK || max.max_element() > 1.0 + ST_SLACK {
        let mesh = match &scene.mesh {
            crate::scene::MeshSpec::File(file) => file.path.written.clone(),
            other => format!("the built-in {} (mesh.min and mesh.max)", other.shape()),
        };
        return Err(BakeError::OutsideTheMap { mesh, min, max });
    }
    let pattern = &scene.bump;
    bake_png(options.size, options.size, options.bits, &NormalEncoding::default(), |st| {
        bump::normal(pattern, st.x, st.y)
    })
    .map_err(BakeError::Encode)
}
