//! glTF 2.0 meshes: `.gltf` with external `.bin` files and images, `.glb`, and
//! data URIs.
//!
//! The `gltf` crate parses and validates the JSON and gives the document's
//! structure; everything that touches bytes is done here, bounds-checked, because
//! the crate's importer and accessor readers index slices unchecked (a crafted file
//! could make them panic) and read files without a size bound. So: the GLB container
//! is split here, buffers are read here (external files bounded by
//! `max_file_bytes`, data URIs decoded here), and each accessor is checked to lie
//! inside its buffer view, and the view inside its buffer, before it is read.
//!
//! What is read: every triangle primitive (`TRIANGLES`, `TRIANGLE_STRIP`,
//! `TRIANGLE_FAN`) of the default scene (or [`MeshOptions::scene`], or the subtree of
//! [`MeshOptions::node`] under its transform from the root), under each node's
//! transform; `POSITION`, `NORMAL`, `TEXCOORD_n` (float, or normalized unsigned byte
//! or short), `TANGENT`; u8, u16 or u32 indices; the material's `normalTexture`
//! (with its scale) and `baseColorTexture`. Points and lines are left out (logged).
//! Refused by name: sparse accessors, morph targets, and any extension in
//! `extensionsRequired` (Draco, meshopt, mesh quantization…). Skins are ignored: the
//! mesh is drawn in its bind pose under its node's transform. `KHR_texture_transform`
//! is not applied (logged when a file uses it).
//!
//! Conventions (see the tables in [`crate::asset`]): glTF's UVs are already
//! top-left, so `(s, t) = (u, v)`; a file tangent's `w` is negated on the way in
//! (glTF's bitangent runs up the image, the project's T down it).

use super::error::{show, AssetError, ErrorKind, Limits};
use super::files::read_limited;
use super::geometry::Corners;
use super::sampler::{Filter, MipmapMode, Wrap};
use super::{Assembly, LoadedMesh, MeshOptions, Pick};
use ::gltf::accessor::{DataType, Dimensions};
use ::gltf::mesh::{Mode, Semantic};
use base64::Engine as _;
use glam::DMat4;
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// A glTF material, as far as bumpmap uses it.
#[derive(Clone, Debug, PartialEq)]
pub struct Material {
    /// Its index in the file (`None` for glTF's default material).
    pub index: Option<usize>,
    /// Its `name`, if the file gives one.
    pub name: Option<String>,
    /// `normalTexture`: a tangent-space normal map (sampled as UNORM).
    pub normal_texture: Option<TextureRef>,
    /// `normalTexture.scale`, applied to the map's x and y (1 when absent).
    pub normal_scale: f64,
    /// `pbrMetallicRoughness.baseColorTexture` (sRGB-encoded).
    pub base_color_texture: Option<TextureRef>,
    /// `pbrMetallicRoughness.baseColorFactor`, linear RGBA.
    pub base_color_factor: [f64; 4],
    /// `doubleSided`: lit from both sides, not culled.
    pub double_sided: bool,
}

/// A texture a material uses.
#[derive(Clone, Debug, PartialEq)]
pub struct TextureRef {
    /// Where the image's bytes are.
    pub image: ImageSource,
    /// The `TEXCOORD_n` set it is mapped with (it may differ from the one loaded).
    pub texcoord: u32,
    /// How it is sampled.
    pub sampler: TextureSampler,
}

/// A glTF texture's sampler in the terms of [`super::sampler::Sampler`]; `None` where
/// the file leaves the choice to the viewer.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct TextureSampler {
    /// `wrapS`: across s.
    pub wrap_s: Wrap,
    /// `wrapT`: along t.
    pub wrap_t: Wrap,
    /// `magFilter`, if the file sets it.
    pub mag_filter: Option<Filter>,
    /// The filter within a level and how levels are used: `(Linear, None)` is glTF's
    /// `LINEAR` (no mipmaps), `(Linear, Some(Linear))` its `LINEAR_MIPMAP_LINEAR`.
    pub min_filter: Option<(Filter, Option<MipmapMode>)>,
}

impl TextureSampler {
    fn of(sampler: &::gltf::texture::Sampler) -> TextureSampler {
        use ::gltf::texture::{MagFilter, MinFilter, WrappingMode};
        let wrap = |w| match w {
            WrappingMode::Repeat => Wrap::Repeat,
            WrappingMode::ClampToEdge => Wrap::ClampToEdge,
            WrappingMode::MirroredRepeat => Wrap::MirroredRepeat,
        };
        let (near, lin) = (Filter::Nearest, Filter::Linear);
        TextureSampler {
            wrap_s: wrap(sampler.wrap_s()),
            wrap_t: wrap(sampler.wrap_t()),
            mag_filter: sampler.mag_filter().map(|f| match f {
                MagFilter::Nearest => near,
                MagFilter::Linear => lin,
            }),
            min_filter: sampler.min_filter().map(|f| match f {
                MinFilter::Nearest => (near, None),
                MinFilter::Linear => (lin, None),
                MinFilter::NearestMipmapNearest => (near, Some(MipmapMode::Nearest)),
                MinFilter::LinearMipmapNearest => (lin, Some(MipmapMode::Nearest)),
                MinFilter::NearestMipmapLinear => (near, Some(MipmapMode::Linear)),
                MinFilter::LinearMipmapLinear => (lin, Some(MipmapMode::Linear)),
            }),
        }
    }
}

/// Where an image's encoded bytes are.
#[derive(Clone, Debug, PartialEq)]
pub enum ImageSource {
    /// An external file, resolved against the glTF file's folder.
    Path(PathBuf),
    /// Inside the file: a buffer view of a `.glb`, or a data URI.
    Bytes {
        /// The encoded image.
        bytes: Arc<[u8]>,
        /// `mimeType` (`image/png`), if the file gives one.
        mime_type: Option<String>,
        /// What it is, for messages: `image 1 of scene.glb`.
        origin: String,
    },
}

/// What the gltf crate (1.4.1) takes for granted and panics on, found by fuzzing
/// (`fuzz/corpus/gltf/`): every accessor a primitive names (its attributes, its
/// indices, its morph targets') exists, which its validation reads before checking
/// (`mesh.rs`, `primitive_validate_hook`); and every image has a `uri`, or a
/// `bufferView` with its `mimeType`, which `Image::source` unwraps.
fn check_primitive_accessors(root: &::gltf::json::Root) -> Result<(), ErrorKind> {
    for (i, image) in root.images.iter().enumerate() {
        let missing = match (&image.uri, &image.buffer_view, &image.mime_type) {
            (None, None, _) => Some("neither a uri nor a bufferView"),
            (_, Some(_), None) => Some("a bufferView without a mimeType"),
            _ => None,
        };
        if let Some(missing) = missing {
            return Err(ErrorKind::Gltf(format!("images[{i}] has {missing}")));
        }
    }
    let count = root.accessors.len();
    for (m, mesh) in root.meshes.iter().enumerate() {
        for (p, primitive) in mesh.primitives.iter().enumerate() {
            let named = primitive.attributes.values().chain(primitive.indices.iter()).chain(
                primitive.targets.iter().flatten().flat_map(|t| [&t.positions, &t.normals, &t.tangents]).flatten(),
            );
            if let Some(index) = named.map(|i| i.value()).find(|&i| i >= count) {
                return Err(ErrorKind::Gltf(format!(
                    "meshes[{m}].primitives[{p}] names accessor {index}, and the file has {count}"
                )));
            }
        }
    }
    Ok(())
}

/// Loads a `.gltf` or `.glb` file (told apart by the GLB magic, not the name).
pub fn load_gltf(path: &Path, options: &MeshOptions) -> Result<LoadedMesh, AssetError> {
    let fail = |kind| AssetError::new(path, kind);
    let bytes = read_limited(path, &options.limits)?;
    let (json, bin) = if bytes.starts_with(b"glTF") { split_glb(&bytes).map_err(fail)? } else { (&bytes[..], None) };
    let root: ::gltf::json::Root =
        ::gltf::json::deserialize::from_slice(json).map_err(|e| fail(ErrorKind::Gltf(e.to_string())))?;
    if let Some(ext) = root.extensions_required.first() {
        return Err(fail(ErrorKind::Unsupported(format!("the extension {ext}, which the file requires"))));
    }
    for ext in root.extensions_used.iter().filter(|e| e.as_str() == "KHR_texture_transform") {
        log::warn!("{}: uses {ext}, which is not applied (texture coordinates are read as they are)", path.display());
    }
    check_primitive_accessors(&root).map_err(fail)?;
    let document = ::gltf::Document::from_json(root).map_err(|e| fail(ErrorKind::Gltf(validation_message(&e))))?;
    let mut file = File {
        path,
        base: path.parent().unwrap_or(Path::new("")).to_path_buf(),
        bin,
        buffers: HashMap::new(),
        limits: options.limits,
    };
    let instances = instances(&document, options).map_err(fail)?;
    let mut assembly = Assembly::new(path);
    let mut materials: HashMap<Option<usize>, Option<Material>> = HashMap::new();
    let mut corners_total = 0u64;
    for (node, model) in instances {
        let Some(mesh) = node.mesh() else { continue };
        for primitive in mesh.primitives() {
            let place = format!(
                "mesh {}{} primitive {} (node {}{})",
                mesh.index(),
                quoted(mesh.name()),
                primitive.index(),
                node.index(),
                quoted(node.name())
            );
            let Some(corners) = file.corners(&primitive, &place, options, &mut corners_total)? else { continue };
            let material_index = primitive.material().index();
            let material = match materials.get(&material_index) {
                Some(m) => m.clone(),
                None => {
                    let m = file.material(&document, material_index)?;
                    materials.insert(material_index, m.clone());
                    m
                }
            };
            assembly.add(corners, place, options.tangents, material, model).map_err(fail)?;
        }
    }
    assembly.finish()
}

/// `gltf`'s validation error, one line per problem with its JSON path.
fn validation_message(e: &::gltf::Error) -> String {
    match e {
        ::gltf::Error::Validation(problems) => {
            let lines: Vec<String> = problems.iter().map(|(path, error)| format!("{path}: {error}")).collect();
            lines.join("; ")
        }
        other => other.to_string(),
    }
}

fn quoted(name: Option<&str>) -> String {
    name.map_or(String::new(), |n| format!(" {n:?}"))
}

/// The JSON chunk and the BIN chunk (if any) of a GLB file (glTF 2.0 §4.4): a 12-byte
/// header (magic, version 2, total length), then chunks of (length, type, data).
fn split_glb(bytes: &[u8]) -> Result<(&[u8], Option<&[u8]>), ErrorKind> {
    let bad = |m: String| ErrorKind::Gltf(format!("GLB: {m}"));
    let word = |at: usize| -> Option<u32> { Some(u32::from_le_bytes(bytes.get(at..at + 4)?.try_into().ok()?)) };
    let (Some(version), Some(length)) = (word(4), word(8)) else {
        return Err(bad(format!("truncated header ({} bytes)", bytes.len())));
    };
    if version != 2 {
        return Err(ErrorKind::Unsupported(format!("GLB version {version} (only 2 is read)")));
    }
    let length = length as usize;
    if length < 12 {
        return Err(bad(format!("the header says the file has {length} bytes, fewer than the header's 12")));
    }
    if length > bytes.len() {
        return Err(bad(format!("truncated: the header says {length} bytes, the file has {}", bytes.len())));
    }
    let bytes = &bytes[..length];
    let mut chunks = Vec::new();
    let mut at = 12;
    while at < length {
        let (Some(len), Some(kind)) = (word(at), word(at + 4)) else {
            return Err(bad(format!("truncated chunk header at byte {at}")));
        };
        let start = at + 8;
        let end = start.checked_add(len as usize).filter(|&e| e <= length).ok_or_else(|| {
            bad(format!(
                "the chunk at byte {at} says {len} bytes, and the file ends {} bytes after its header",
                length - start.min(length)
            ))
        })?;
        chunks.push((kind, &bytes[start..end]));
        at = end.next_multiple_of(4);
    }
    const JSON: u32 = 0x4E4F_534A;
    const BIN: u32 = 0x004E_4942;
    match chunks.first() {
        Some(&(JSON, json)) => Ok((json, chunks.get(1).filter(|c| c.0 == BIN).map(|c| c.1))),
        _ => Err(bad("the first chunk is not JSON".into())),
    }
}

/// The nodes to draw, each with its model matrix (the product of the transforms
/// from the root down to it).
fn instances<'a>(
    document: &'a ::gltf::Document,
    options: &MeshOptions,
) -> Result<Vec<(::gltf::Node<'a>, DMat4)>, ErrorKind> {
    let local = |node: &::gltf::Node| DMat4::from_cols_array_2d(&node.transform().matrix().map(|c| c.map(f64::from)));
    let (roots, start): (Vec<::gltf::Node>, DMat4) = match &options.node {
        Some(pick) => {
            let node = find(document.nodes(), pick, "node", |n| (n.index(), n.name()))?;
            let mut parent: HashMap<usize, ::gltf::Node> = HashMap::new();
            for n in document.nodes() {
                for c in n.children() {
                    parent.insert(c.index(), n.clone());
                }
            }
            // The transform above the node, root first; a cycle ends the walk.
            let mut above = DMat4::IDENTITY;
            let mut at = node.index();
            for _ in 0..document.nodes().len() {
                match parent.get(&at) {
                    Some(p) => {
                        above = local(p) * above;
                        at = p.index();
                    }
                    None => break,
                }
            }
            (vec![node], above)
        }
        None => {
            let scene = match &options.scene {
                Some(pick) => find(document.scenes(), pick, "scene", |s| (s.index(), s.name()))?,
                None => document
                    .default_scene()
                    .or_else(|| document.scenes().next())
                    .ok_or_else(|| ErrorKind::Missing("the file has no scene (choose a node)".into()))?,
            };
            (scene.nodes().collect(), DMat4::IDENTITY)
        }
    };
    let mut seen = vec![false; document.nodes().len()];
    let mut out = Vec::new();
    let mut stack: Vec<(::gltf::Node, DMat4)> = roots.into_iter().rev().map(|n| (n, start)).collect();
    while let Some((node, above)) = stack.pop() {
        if std::mem::replace(&mut seen[node.index()], true) {
            return Err(ErrorKind::Gltf(format!(
                "node {} is reached twice: the node hierarchy is not a tree",
                node.index()
            )));
        }
        let model = above * local(&node);
        if node.skin().is_some() {
            log::info!("node {}: its skin is ignored (drawn in the bind pose)", node.index());
        }
        let children: Vec<_> = node.children().collect();
        stack.extend(children.into_iter().rev().map(|c| (c, model)));
        out.push((node, model));
    }
    Ok(out)
}

fn find<'a, T>(
    items: impl ExactSizeIterator<Item = T> + Clone,
    pick: &Pick,
    what: &str,
    key: impl Fn(&T) -> (usize, Option<&'a str>),
) -> Result<T, ErrorKind> {
    let count = items.len();
    let found = items.clone().find(|item| match pick {
        Pick::Index(i) => key(item).0 == *i,
        Pick::Name(name) => key(item).1 == Some(name.as_str()),
    });
    found.ok_or_else(|| {
        let names: Vec<String> = items.filter_map(|i| key(&i).1.map(|n| format!("{n:?}"))).collect();
        ErrorKind::Missing(match pick {
            Pick::Index(i) => format!("there is no {what} {i} (the file has {count})"),
            Pick::Name(n) => format!("there is no {what} named {n:?} (the file has {})", names.join(", ")),
        })
    })
}

/// The file being read: its buffers, loaded when first needed.
struct File<'a> {
    path: &'a Path,
    base: PathBuf,
    bin: Option<&'a [u8]>,
    buffers: HashMap<usize, Arc<[u8]>>,
    limits: Limits,
}

impl File<'_> {
    fn fail(&self, kind: ErrorKind) -> AssetError {
        AssetError::new(self.path, kind)
    }

    /// The bytes of a URI: a base64 data URI, or a file relative to the glTF file.
    fn uri_bytes(&self, uri: &str, what: &str) -> Result<Vec<u8>, AssetError> {
        if let Some(data) = data_uri(uri) {
            return data.map(|(_, bytes)| bytes).map_err(|m| self.fail(ErrorKind::Gltf(format!("{what}: {m}"))));
        }
        let path = self.resolve(uri, what)?;
        read_limited(&path, &self.limits).map_err(|mut e| {
            if let ErrorKind::Unreadable(m) = &mut e.kind {
                *m = format!("{m} ({what} of {})", self.path.display());
            }
            e
        })
    }

    /// The path of a relative URI (percent-decoded) against the glTF file's folder.
    fn resolve(&self, uri: &str, what: &str) -> Result<PathBuf, AssetError> {
        let decoded = decode_uri(uri, what).map_err(|k| self.fail(k))?;
        Ok(self.base.join(decoded))
    }

    fn buffer(&mut self, buffer: ::gltf::Buffer) -> Result<Arc<[u8]>, AssetError> {
        let index = buffer.index();
        if let Some(data) = self.buffers.get(&index) {
            return Ok(data.clone());
        }
        let what = format!("buffer {index}");
        Limits::check(
            format!("{what}'s byteLength"),
            "max_file_bytes",
            self.limits.max_file_bytes,
            buffer.length() as u64,
        )
        .map_err(|k| self.fail(k))?;
        let data: Vec<u8> = match buffer.source() {
            ::gltf::buffer::Source::Bin => self
                .bin
                .ok_or_else(|| {
                    self.fail(ErrorKind::Gltf(format!("{what} is the GLB's BIN chunk, and the file has none")))
                })?
                .to_vec(),
            ::gltf::buffer::Source::Uri(uri) => self.uri_bytes(uri, &what)?,
        };
        if data.len() < buffer.length() {
            return Err(self.fail(ErrorKind::Gltf(format!(
                "{what} has {} bytes, and the file declares byteLength {} (truncated?)",
                data.len(),
                buffer.length()
            ))));
        }
        let data: Arc<[u8]> = data.into();
        self.buffers.insert(index, data.clone());
        Ok(data)
    }

    /// The bytes of a buffer view, checked to lie inside its buffer.
    fn view(&mut self, view: &::gltf::buffer::View) -> Result<(Arc<[u8]>, std::ops::Range<usize>), AssetError> {
        let data = self.buffer(view.buffer())?;
        let (start, len) = (view.offset(), view.length());
        match start.checked_add(len) {
            Some(end) if end <= data.len() => Ok((data, start..end)),
            _ => Err(self.fail(ErrorKind::OutOfBounds(format!(
                "bufferView {} (bytes {start}..{}) reaches past the end of buffer {} ({} bytes)",
                view.index(),
                start as u128 + len as u128,
                view.buffer().index(),
                data.len()
            )))),
        }
    }

    /// An accessor's elements as f64 components (`dims` each), checked and converted
    /// (normalized integers to [0, 1]). `limit` bounds its count before anything is read.
    fn read(
        &mut self,
        accessor: &::gltf::Accessor,
        place: &str,
        allowed: &[(DataType, bool)],
        dims: Dimensions,
        limit: (&'static str, u64),
    ) -> Result<Vec<f64>, AssetError> {
        let what = format!("accessor {} ({place})", accessor.index());
        let (ty, normalized) = (accessor.data_type(), accessor.normalized());
        if accessor.dimensions() != dims || !allowed.contains(&(ty, normalized)) {
            return Err(self.fail(ErrorKind::Gltf(format!(
                "{what} is {:?} {ty:?}{}, which glTF does not allow there",
                accessor.dimensions(),
                if normalized { " normalized" } else { "" }
            ))));
        }
        if accessor.sparse().is_some() {
            return Err(self.fail(ErrorKind::Unsupported(format!("{what} is sparse (sparse accessors are not read)"))));
        }
        let count = accessor.count();
        Limits::check(format!("the element count of {what}"), limit.0, limit.1, count as u64)
            .map_err(|k| self.fail(k))?;
        let n = dims.multiplicity();
        let size = ty.size();
        let Some(view) = accessor.view() else {
            // No buffer view: all zeros (glTF 2.0 §3.6.2.1).
            return Ok(vec![0.0; count * n]);
        };
        let (data, range) = self.view(&view)?;
        let bytes = &data[range];
        let element = n * size;
        let stride = view.stride().unwrap_or(element);
        if stride < element {
            return Err(self.fail(ErrorKind::Gltf(format!(
                "bufferView {} has byteStride {stride}, less than the {element}-byte elements of {what}",
                view.index()
            ))));
        }
        let offset = accessor.offset();
        let end = (count as u128).saturating_sub(1) * stride as u128 + if count > 0 { element as u128 } else { 0 };
        let end = offset as u128 + end;
        if end > bytes.len() as u128 {
            return Err(self.fail(ErrorKind::OutOfBounds(format!(
                "{what} reads bytes {offset}..{end} of bufferView {}, which has {}",
                view.index(),
                bytes.len()
            ))));
        }
        let mut out = Vec::with_capacity(count * n);
        for i in 0..count {
            let e = &bytes[offset + i * stride..][..element];
            for c in e.chunks_exact(size) {
                out.push(match ty {
                    DataType::F32 => f32::from_le_bytes([c[0], c[1], c[2], c[3]]) as f64,
                    DataType::U8 if normalized => c[0] as f64 / 255.0,
                    DataType::U16 if normalized => u16::from_le_bytes([c[0], c[1]]) as f64 / 65535.0,
                    DataType::U8 => c[0] as f64,
                    DataType::U16 => u16::from_le_bytes([c[0], c[1]]) as f64,
                    DataType::U32 => u32::from_le_bytes([c[0], c[1], c[2], c[3]]) as f64,
                    DataType::I8 => (c[0] as i8 as f64 / 127.0).max(-1.0),
                    DataType::I16 => (i16::from_le_bytes([c[0], c[1]]) as f64 / 32767.0).max(-1.0),
                });
            }
        }
        Ok(out)
    }

    /// A float attribute as `N`-vectors, every component finite.
    fn attribute<const N: usize>(
        &mut self,
        accessor: &::gltf::Accessor,
        place: &str,
        name: &'static str,
        allowed: &[(DataType, bool)],
        dims: Dimensions,
    ) -> Result<Vec<[f32; N]>, AssetError> {
        let values =
            self.read(accessor, &format!("{place} {name}"), allowed, dims, ("max_vertices", self.limits.max_vertices))?;
        let mut out = Vec::with_capacity(values.len() / N);
        for (i, v) in values.chunks_exact(N).enumerate() {
            let v: [f32; N] = std::array::from_fn(|k| v[k] as f32);
            if v.iter().any(|x| !x.is_finite()) {
                return Err(self.fail(ErrorKind::NotFinite {
                    at: place.to_string(),
                    attribute: name,
                    vertex: i as u64,
                    value: show(&v),
                }));
            }
            out.push(v);
        }
        Ok(out)
    }

    /// One primitive's corners in its local space, or `None` for a primitive that is
    /// not made of triangles (logged): its vertex attributes, its triangles' indices,
    /// then one corner per triangle corner.
    fn corners(
        &mut self,
        primitive: &::gltf::Primitive,
        place: &str,
        options: &MeshOptions,
        corners_total: &mut u64,
    ) -> Result<Option<Corners>, AssetError> {
        let mode = primitive.mode();
        if !matches!(mode, Mode::Triangles | Mode::TriangleStrip | Mode::TriangleFan) {
            log::info!("{}: {place} is {mode:?}, not triangles: left out", self.path.display());
            return Ok(None);
        }
        if primitive.morph_targets().len() > 0 {
            return Err(self.fail(ErrorKind::Unsupported(format!("{place} has morph targets (they are not read)"))));
        }
        let vertices = self.vertex_attributes(primitive, place, options)?;
        let indices = self.triangle_indices(primitive, place, vertices.positions.len(), corners_total)?;
        Ok(Some(unroll(mode, &indices, &vertices)))
    }

    /// A primitive's vertex attributes, one element per vertex (a [`Corners`] whose
    /// corner k is vertex k), in the project's conventions: unit normals, unit
    /// tangents with the project's handedness.
    fn vertex_attributes(
        &mut self,
        primitive: &::gltf::Primitive,
        place: &str,
        options: &MeshOptions,
    ) -> Result<Corners, AssetError> {
        let float = [(DataType::F32, false)];
        let position = primitive
            .get(&Semantic::Positions)
            .ok_or_else(|| self.fail(ErrorKind::Gltf(format!("{place} has no POSITION"))))?;
        let count = position.count();
        let positions: Vec<[f32; 3]> = self.attribute(&position, place, "POSITION", &float, Dimensions::Vec3)?;
        let same_count = |accessor: &::gltf::Accessor, name: &str| -> Result<(), AssetError> {
            if accessor.count() == count {
                Ok(())
            } else {
                Err(self.fail(ErrorKind::Gltf(format!(
                    "{place}: {name} has {} elements and POSITION {count}",
                    accessor.count()
                ))))
            }
        };
        let normal = primitive.get(&Semantic::Normals);
        let tangent = primitive.get(&Semantic::Tangents);
        let texcoord = primitive.get(&Semantic::TexCoords(options.texcoord));
        for (a, name) in [(&normal, "NORMAL"), (&tangent, "TANGENT"), (&texcoord, "TEXCOORD")] {
            if let Some(a) = a {
                same_count(a, name)?;
            }
        }
        let normals: Option<Vec<[f32; 3]>> = match &normal {
            Some(a) => Some(
                self.attribute(a, place, "NORMAL", &float, Dimensions::Vec3)?.into_iter().map(super::unit).collect(),
            ),
            None => None,
        };
        let tangents: Option<Vec<[f32; 4]>> = match &tangent {
            Some(a) => {
                let t: Vec<[f32; 4]> = self.attribute(a, place, "TANGENT", &float, Dimensions::Vec4)?;
                // glTF's w makes w·cross(n, t) point up the image; the project's, down it.
                Some(
                    t.into_iter()
                        .map(|[x, y, z, w]| {
                            let [x, y, z] = super::unit([x, y, z]);
                            [x, y, z, -w]
                        })
                        .collect(),
                )
            }
            None => None,
        };
        let st: Option<Vec<[f32; 2]>> = match &texcoord {
            Some(a) => {
                let allowed = [(DataType::F32, false), (DataType::U8, true), (DataType::U16, true)];
                Some(self.attribute(a, place, "TEXCOORD", &allowed, Dimensions::Vec2)?)
            }
            None => {
                log::info!("{}: {place} has no TEXCOORD_{}", self.path.display(), options.texcoord);
                None
            }
        };
        Ok(Corners { positions, normals, st, tangents })
    }

    /// A primitive's indices (`0..count` without an index accessor), checked: a whole
    /// number of triangles, each index below `count`, and the corners of every
    /// primitive so far (`corners_total`, updated) within the limits.
    fn triangle_indices(
        &mut self,
        primitive: &::gltf::Primitive,
        place: &str,
        count: usize,
        corners_total: &mut u64,
    ) -> Result<Vec<u32>, AssetError> {
        let mode = primitive.mode();
        let indices: Vec<u32> = match primitive.indices() {
            Some(a) => {
                let allowed = [(DataType::U8, false), (DataType::U16, false), (DataType::U32, false)];
                let values = self.read(
                    &a,
                    &format!("{place} indices"),
                    &allowed,
                    Dimensions::Scalar,
                    ("max_indices", self.limits.max_indices),
                )?;
                values.into_iter().map(|v| v as u32).collect()
            }
            None => (0..count as u32).collect(),
        };
        if mode == Mode::Triangles && !indices.len().is_multiple_of(3) {
            return Err(self.fail(ErrorKind::Gltf(format!(
                "{place}: {} indices is not a whole number of triangles",
                indices.len()
            ))));
        }
        *corners_total += 3 * triangle_count(mode, indices.len()) as u64;
        Limits::check("the number of corners", "max_vertices", self.limits.max_vertices, *corners_total)
            .map_err(|k| self.fail(k))?;
        Limits::check("the number of indices", "max_indices", self.limits.max_indices, *corners_total)
            .map_err(|k| self.fail(k))?;
        if let Some(&bad) = indices.iter().find(|&&i| i as usize >= count) {
            return Err(self.fail(ErrorKind::IndexOutOfRange {
                at: place.to_string(),
                index: bad as u64,
                count: count as u64,
            }));
        }
        Ok(indices)
    }

    fn material(&mut self, document: &::gltf::Document, index: Option<usize>) -> Result<Option<Material>, AssetError> {
        let Some(index) = index else { return Ok(None) };
        let Some(m) = document.materials().nth(index) else { return Ok(None) };
        let normal = m.normal_texture();
        let pbr = m.pbr_metallic_roughness();
        let normal_texture = match &normal {
            Some(n) => Some(self.texture(n.texture(), n.tex_coord())?),
            None => None,
        };
        let base_color_texture = match pbr.base_color_texture() {
            Some(info) => Some(self.texture(info.texture(), info.tex_coord())?),
            None => None,
        };
        Ok(Some(Material {
            index: Some(index),
            name: m.name().map(str::to_string),
            normal_texture,
            normal_scale: normal.as_ref().map_or(1.0, |n| n.scale() as f64),
            base_color_texture,
            base_color_factor: pbr.base_color_factor().map(f64::from),
            double_sided: m.double_sided(),
        }))
    }

    fn texture(&mut self, texture: ::gltf::Texture, texcoord: u32) -> Result<TextureRef, AssetError> {
        let sampler = TextureSampler::of(&texture.sampler());
        Ok(TextureRef { image: self.image(texture.source())?, texcoord, sampler })
    }

    fn image(&mut self, image: ::gltf::Image) -> Result<ImageSource, AssetError> {
        let origin = format!("image {} of {}", image.index(), self.path.display());
        match image.source() {
            ::gltf::image::Source::View { view, mime_type } => {
                let (data, range) = self.view(&view)?;
                Ok(ImageSource::Bytes { bytes: data[range].into(), mime_type: Some(mime_type.to_string()), origin })
            }
            ::gltf::image::Source::Uri { uri, mime_type } => match data_uri(uri) {
                Some(decoded) => {
                    let (media, bytes) =
                        decoded.map_err(|m| self.fail(ErrorKind::Gltf(format!("image {}: {m}", image.index()))))?;
                    let mime_type = mime_type.map(str::to_string).or(media);
                    Ok(ImageSource::Bytes { bytes: bytes.into(), mime_type, origin })
                }
                None => Ok(ImageSource::Path(self.resolve(uri, &format!("image {}", image.index()))?)),
            },
        }
    }
}

/// Triangles in a list (`Triangles`), strip or fan of `indices` indices.
fn triangle_count(mode: Mode, indices: usize) -> usize {
    match mode {
        Mode::Triangles => indices / 3,
        _ => indices.saturating_sub(2),
    }
}

/// The triangle list of `indices` in `mode`: each triangle's three corners, taking
/// each attribute of `vertices` at the corner's vertex.
fn unroll(mode: Mode, indices: &[u32], vertices: &Corners) -> Corners {
    // glTF 2.0 §3.7.2.1: strip triangle i is (i, i+1+i%2, i+2−i%2), fan (i+1, i+2, 0).
    let pick = |k: usize| -> usize {
        let (tri, corner) = (k / 3, k % 3);
        indices[match mode {
            Mode::TriangleStrip => [tri, tri + 1 + tri % 2, tri + 2 - tri % 2][corner],
            Mode::TriangleFan => [tri + 1, tri + 2, 0][corner],
            _ => k,
        }] as usize
    };
    let n = 3 * triangle_count(mode, indices.len());
    Corners {
        positions: (0..n).map(|k| vertices.positions[pick(k)]).collect(),
        normals: vertices.normals.as_ref().map(|v| (0..n).map(|k| v[pick(k)]).collect()),
        st: vertices.st.as_ref().map(|v| (0..n).map(|k| v[pick(k)]).collect()),
        tangents: vertices.tangents.as_ref().map(|v| (0..n).map(|k| v[pick(k)]).collect()),
    }
}

/// A relative URI percent-decoded; any other scheme than `data:` (handled before) is
/// refused by name.
fn decode_uri(uri: &str, what: &str) -> Result<String, ErrorKind> {
    if uri.split('/').next().is_some_and(|first| first.contains(':')) {
        return Err(ErrorKind::Unsupported(format!(
            "{what}'s uri {uri:?} (only relative paths and data: URIs are read)"
        )));
    }
    urlencoding::decode(uri)
        .map(|d| d.into_owned())
        .map_err(|_| ErrorKind::Gltf(format!("{what}'s uri {uri:?} is not percent-encoded UTF-8")))
}

/// Whether `path` names a glTF file (`.gltf` or `.glb`, any case).
pub fn is_gltf(path: &Path) -> bool {
    path.extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| e.eq_ignore_ascii_case("gltf") || e.eq_ignore_ascii_case("glb"))
}

/// The external files the glTF file `path` (whose bytes are `bytes`) names: each
/// buffer and image given by a relative URI (not a data URI, not the GLB's BIN
/// chunk), in the file's order, each once, as the URI percent-decoded and as the
/// path it resolves to. What a scene's identity hashes beside the file itself.
pub fn external_files(bytes: &[u8], path: &Path) -> Result<Vec<(String, PathBuf)>, AssetError> {
    let fail = |kind| AssetError::new(path, kind);
    let json = if bytes.starts_with(b"glTF") { split_glb(bytes).map_err(fail)?.0 } else { bytes };
    let root: ::gltf::json::Root =
        ::gltf::json::deserialize::from_slice(json).map_err(|e| fail(ErrorKind::Gltf(e.to_string())))?;
    let base = path.parent().unwrap_or(Path::new(""));
    let buffers = root.buffers.iter().enumerate().map(|(i, b)| (b.uri.as_deref(), format!("buffer {i}")));
    let images = root.images.iter().enumerate().map(|(i, m)| (m.uri.as_deref(), format!("image {i}")));
    let mut out: Vec<(String, PathBuf)> = Vec::new();
    for (uri, what) in buffers.chain(images) {
        let Some(uri) = uri.filter(|u| !u.starts_with("data:")) else { continue };
        let decoded = decode_uri(uri, &what).map_err(fail)?;
        if !out.iter().any(|(u, _)| *u == decoded) {
            let resolved = base.join(&decoded);
            out.push((decoded, resolved));
        }
    }
    Ok(out)
}

/// A data URI's media type (if it names one) and its decoded bytes.
type DataUri = (Option<String>, Vec<u8>);

/// `Some` for a `data:` URI: its media type and decoded bytes, or why it cannot be
/// decoded (glTF's data URIs are base64; padding may be left out).
fn data_uri(uri: &str) -> Option<Result<DataUri, String>> {
    let rest = uri.strip_prefix("data:")?;
    Some((|| {
        let (header, data) = rest.split_once(',').ok_or("a data URI without a comma")?;
        let media = header.strip_suffix(";base64").ok_or("a data URI that is not base64")?;
        let engine = base64::engine::GeneralPurpose::new(
            &base64::alphabet::STANDARD,
            base64::engine::GeneralPurposeConfig::new()
                .with_decode_padding_mode(base64::engine::DecodePaddingMode::Indifferent),
        );
        let bytes = engine.decode(data).map_err(|e| format!("its base64 data URI does not decode: {e}"))?;
        Ok(((!media.is_empty()).then(|| media.to_string()), bytes))
    })())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_glb_header_that_lies_about_its_length_is_an_error_not_a_panic() {
        let mut glb = b"glTF".to_vec();
        glb.extend(2u32.to_le_bytes());
        glb.extend(4u32.to_le_bytes()); // shorter than the header itself
        assert_eq!(
            split_glb(&glb).unwrap_err().to_string(),
            "invalid glTF: GLB: the header says the file has 4 bytes, fewer than the header's 12"
        );
        let mut glb = b"glTF".to_vec();
        glb.extend(2u32.to_le_bytes());
        glb.extend(24u32.to_le_bytes());
        glb.extend(u32::MAX.to_le_bytes()); // a chunk longer than the file
        glb.extend(0x4E4F_534Au32.to_le_bytes());
        glb.extend(b"{}  ");
        let e = split_glb(&glb).unwrap_err().to_string();
        assert!(e.contains("GLB: the chunk at byte 12 says 4294967295 bytes"), "{e}");
        assert_eq!(split_glb(&glb[..6]).unwrap_err().to_string(), "invalid glTF: GLB: truncated header (6 bytes)");
    }

    #[test]
    fn data_uris_decode_with_or_without_padding() {
        let (media, bytes) = data_uri("data:application/octet-stream;base64,AAEC").unwrap().unwrap();
        assert_eq!((media.as_deref(), bytes.as_slice()), (Some("application/octet-stream"), &[0u8, 1, 2][..]));
        assert_eq!(data_uri("data:;base64,AAE").unwrap().unwrap(), (None, vec![0, 1]));
        assert_eq!(data_uri("data:text/plain,hello").unwrap().unwrap_err(), "a data URI that is not base64");
        assert!(data_uri("quad.bin").is_none());
    }
}
