//! Real assets, with no GPU in sight: OBJ and glTF meshes, their MikkTSpace
//! tangents, normal, height and colour maps with their mipmaps, an f64 sampler that
//! does what Vulkan's does, a BVH for rays against the true triangles, and file
//! hashes.
//!
//! A loader reads every triangle as three full corners ([`geometry::Corners`]),
//! generates what the file lacks (normals, then tangents) in each primitive's own
//! space, applies the node's transform, and welds identical corners last into the
//! project's [`Mesh`]. Every size is checked against
//! [`Limits`] before it is allocated; every problem is an [`AssetError`] naming the
//! file and what is wrong, never a panic.
//!
//! ## Texture coordinates
//! The mesh's `(s, t)` have their origin at the image's **top-left**, as glTF's and
//! Vulkan's do: a sampler reads `(s, t)` as they are, texel column `⌊s·width⌋`, row
//! `⌊t·height⌋`, and row 0 is the top row of the PNG. So **increasing t runs down
//! the image**.
//!
//! | file | its coordinates | `(s, t)` |
//! |------|-----------------|----------|
//! | glTF | `TEXCOORD_n = (u, v)`, origin top-left | `(u, v)` |
//! | OBJ  | `vt u v`, origin bottom-left | `(u, 1 − v)` |
//!
//! ## The frame, in each naming
//! The project's B, T, N (seed notes: B along increasing s, T along increasing t) are
//! [`Vertex`]'s `tangent.xyz`, `w·cross(normal,
//! tangent.xyz)` and `normal`. Because t runs down the image while glTF's bitangent
//! and a green-up map's +y run up it:
//!
//! | project | glTF / three.js / Sample Viewer | MikkTSpace fed `(s, t)` |
//! |---------|---------------------------------|--------------------------|
//! | B: increasing s = `tangent.xyz` | tangent `xyz` (increasing u) | tangent |
//! | T: increasing t (down the image) = `w·cross(N, B)` | −bitangent (bitangent = `w_gltf·cross(N, tangent)`, up the image) | bitangent |
//! | N | normal | normal |
//! | `w` | `−w_gltf` | its sign, as it is |
//! | a green-up texel's normal `(x, y, z)` | `x·tangent + y·bitangent + z·N` | — |
//! | … in (s, t, h) | | `(x, −y, z)`, see [`normal_map`] |
//!
//! So an upright, unmirrored glTF quad (`w_gltf = +1`) has `w = −1` here, and a
//! mirrored UV island (`w_gltf = −1`) has `w = +1`. The surface normal a map gives is
//! the same either way: `x·B + (−y)·T + z·N = x·tangent + y·bitangent + z·N`.
//!
//! Modules: [`cache`] (a scene's assets, loaded once), [`error`] (limits and errors), [`files`] (bounded reads, SHA-256),
//! [`geometry`] (corners, generated normals, transforms, welding), [`tangents`]
//! (MikkTSpace), [`obj`], [`gltf`](mod@gltf), [`write`](mod@write) (glTF and OBJ out, for the
//! shipped assets and the tests), [`texture`] (PNG → texels), [`normal_map`]
//! (texel → (s,t,h) normal, height maps), [`mipmap`], [`sampler`], [`bvh`].

pub mod bvh;
pub mod cache;
pub mod error;
pub mod files;
pub mod geometry;
pub mod gltf;
pub mod mipmap;
pub mod normal_map;
pub mod obj;
pub mod sampler;
pub mod tangents;
pub mod texture;
pub mod write;

pub use self::error::{AssetError, ErrorKind, Limits};
pub use self::files::{file_sha256, read_limited};
pub use self::gltf::{load_gltf, ImageSource, Material, TextureRef, TextureSampler};
pub use self::obj::load_obj;
pub use self::tangents::{Provenance, TangentMode};

use self::geometry::Corners;
use crate::math::mesh::{Mesh, Vertex};
use glam::{DMat4, DVec3};
use std::ops::Range;
use std::path::{Path, PathBuf};

/// A glTF scene or node, by index or by name.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Pick {
    /// The `n`th in the file's array, from 0.
    Index(usize),
    /// The first one with this `name`.
    Name(String),
}

/// How to load a mesh file.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct MeshOptions {
    /// Where tangents come from.
    pub tangents: TangentMode,
    /// Which `TEXCOORD_n` a glTF file's `(s, t)` come from (0 for OBJ).
    pub texcoord: u32,
    /// A glTF scene other than the default one.
    pub scene: Option<Pick>,
    /// A glTF node (with its children and its transform from the root) instead of a scene.
    pub node: Option<Pick>,
    /// Bounds on what a file may make the loader read and allocate.
    pub limits: Limits,
}

/// A loaded mesh file: the welded mesh in model coordinates, and where each part of
/// it came from.
#[derive(Clone, Debug, PartialEq)]
pub struct LoadedMesh {
    /// The welded triangles, every vertex with a normal, a tangent and `(s, t)`.
    pub mesh: Mesh,
    /// In mesh order: each one's triangles follow the one before's.
    pub primitives: Vec<Primitive>,
}

/// One drawn primitive (glTF: a mesh primitive under one node; OBJ: an object or group).
#[derive(Clone, Debug, PartialEq)]
pub struct Primitive {
    /// Where it is in the file, for messages: `mesh 0 "Plane" primitive 0 (node 1 "Plane")`.
    pub name: String,
    /// Its triangles: `mesh.indices[3·k..3·k + 3]` for `k` in the range.
    pub triangles: Range<usize>,
    /// Whether the file gives it texture coordinates (without them every `(s, t)` is
    /// zero and its tangents are MikkTSpace's fallback: a normal map cannot be used).
    pub has_st: bool,
    /// Whether its normals are the file's or generated (area- and angle-weighted).
    pub normals: Provenance,
    /// Whether its tangents are the file's or generated (MikkTSpace).
    pub tangents: Provenance,
    /// glTF's material, if the primitive has one.
    pub material: Option<Material>,
}

impl LoadedMesh {
    /// Whether every primitive has texture coordinates.
    pub fn has_st(&self) -> bool {
        self.primitives.iter().all(|p| p.has_st)
    }

    /// The material all primitives share, if they share one (a glTF file whose
    /// primitives use different materials has none to give).
    pub fn shared_material(&self) -> Option<&Material> {
        let first = self.primitives.first()?.material.as_ref()?;
        self.primitives.iter().all(|p| p.material.as_ref() == Some(first)).then_some(first)
    }
}

/// Loads a mesh file by its extension: `.obj`, or `.gltf` / `.glb`.
pub fn load_mesh(path: &Path, options: &MeshOptions) -> Result<LoadedMesh, AssetError> {
    let extension = path.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase);
    match extension.as_deref() {
        Some("obj") => load_obj(path, options),
        Some("gltf" | "glb") => load_gltf(path, options),
        other => Err(AssetError::new(
            path,
            ErrorKind::Unsupported(format!(
                "a mesh file ending in {} (bumpmap reads .obj, .gltf and .glb)",
                other.map_or("nothing".to_string(), |e| format!(".{e}"))
            )),
        )),
    }
}

/// A mesh made from corners given in code (one primitive named `name`, no transform),
/// exactly as a loader would make it from a file: missing normals and tangents
/// generated, corners welded. For meshes built by hand (the shipped assets, tests).
pub fn from_corners(corners: Corners, name: &str, tangents: TangentMode) -> Result<LoadedMesh, AssetError> {
    let path = Path::new(name);
    let mut assembly = Assembly::new(path);
    assembly.add(corners, name.to_string(), tangents, None, DMat4::IDENTITY).map_err(|k| AssetError::new(path, k))?;
    assembly.finish()
}

/// `v` normalized, or zero where `v` is zero; a `v` already of unit length (within
/// f32 rounding) is kept bit for bit, so that a file's unit vectors are what it says.
pub(crate) fn unit(v: [f32; 3]) -> [f32; 3] {
    let d = DVec3::from_array(v.map(f64::from));
    if (d.length() - 1.0).abs() <= 4.0 * f32::EPSILON as f64 {
        v
    } else {
        d.normalize_or_zero().as_vec3().to_array()
    }
}

/// The primitives of one file as they are added, and their corners, welded at the end.
pub(crate) struct Assembly {
    path: PathBuf,
    corners: Vec<Vertex>,
    primitives: Vec<Primitive>,
}

impl Assembly {
    pub(crate) fn new(path: &Path) -> Assembly {
        Assembly { path: path.to_path_buf(), corners: Vec::new(), primitives: Vec::new() }
    }

    /// Adds a primitive given in its local space: generates missing normals (with a
    /// log line) and tangents as `mode` asks, there, then applies `model` (see
    /// [`geometry::transform`]). A singular `model` adds nothing (logged).
    pub(crate) fn add(
        &mut self,
        mut corners: Corners,
        name: String,
        mode: TangentMode,
        material: Option<Material>,
        model: DMat4,
    ) -> Result<(), ErrorKind> {
        let normals = if corners.normals.is_some() {
            Provenance::File
        } else {
            log::info!("{}: {name} has no normals: generated area- and angle-weighted ones", self.path.display());
            corners.normals = Some(geometry::generate_normals(&corners.positions));
            Provenance::Generated
        };
        let tangents = tangents::resolve(&mut corners, mode, &name)?;
        if !geometry::transform(&mut corners, model) {
            log::info!("{}: {name} is under a singular transform (a zero scale): left out", self.path.display());
            return Ok(());
        }
        let has_st = corners.st.is_some();
        let first = self.corners.len() / 3;
        let (n, st, t) = (corners.normals.unwrap_or_default(), corners.st, corners.tangents.unwrap_or_default());
        self.corners.extend(corners.positions.iter().enumerate().map(|(i, &position)| Vertex {
            position,
            normal: n[i],
            tangent: t[i],
            st: st.as_ref().map_or([0.0; 2], |st| st[i]),
        }));
        self.primitives.push(Primitive {
            name,
            triangles: first..self.corners.len() / 3,
            has_st,
            normals,
            tangents,
            material,
        });
        Ok(())
    }

    /// The welded mesh; an error if no triangle was added.
    pub(crate) fn finish(self) -> Result<LoadedMesh, AssetError> {
        if self.corners.is_empty() {
            return Err(AssetError::new(&self.path, ErrorKind::Missing("no triangles to draw".into())));
        }
        Ok(LoadedMesh { mesh: geometry::weld(&self.corners), primitives: self.primitives })
    }
}
