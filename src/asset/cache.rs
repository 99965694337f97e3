//! A scene's assets, loaded once: the mesh file and the textures its normal map,
//! height map and base colour come from, each with its mip chain, kept while
//! scenes keep using them.
//!
//! A render job, a `stream` of frames, a sweep or a regression suite asks for the
//! assets of every frame's scene; frames that name the same files with the same
//! contents get the very same loaded mesh and texture (an `Arc`), loaded the first
//! time only. The key of each is the file's path and its identity (the SHA-256 of
//! its bytes, and of every file a `.gltf` names, taken when the scene was read), and
//! the options that change what is made of it (tangents, texcoord, scene or node;
//! a texture's role, mipmaps and, for a height map, its amplitude and wrap). So an
//! edited file is a new entry, never a stale one. A few recent entries of each kind
//! are kept (see [`AssetCache::KEEP`]), so a grid over meshes or textures does not
//! grow memory without bound.
//!
//! Textures decode as [`super::texture`] says for their role (normal and height maps
//! UNORM, base colour from sRGB to linear). A height map becomes a normal map here
//! ([`super::normal_map::height_to_normals`], central differences in texel space,
//! with the map's wrap at its edges) and is then sampled and decoded like one, with
//! [`NormalEncoding::DERIVED`]. With mipmaps on, the exact chain
//! ([`super::mipmap::MipChain::generate`]) is what both the GPU and the f64
//! reference sample.

use super::gltf::{ImageSource, TextureRef};
use super::mipmap::MipChain;
use super::normal_map::{height_to_normals, NormalEncoding};
use super::texture::{load_image, Role};
use super::{load_gltf, load_obj, AssetError, ErrorKind, Limits, LoadedMesh, MeshOptions};
use crate::scene::identity::Sha256Digest;
use crate::scene::{AssetPath, BumpPattern, MeshFile, MeshFormat, MeshSpec, Sampling, Scene};
use glam::{DVec2, DVec3, DVec4};
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// A map or image ready to sample: its levels, how it is sampled, and (for a
/// normal map) how its texels decode.
#[derive(Debug, PartialEq)]
pub struct SampledTexture {
    /// Where it came from, for names and messages: a file, or `image 0 of x.glb`.
    pub origin: String,
    /// Every level (mipmaps on) or the base level alone.
    pub chain: MipChain,
    pub sampling: Sampling,
}

impl SampledTexture {
    /// The filtered RGBA at `st`, with the LOD the GPU takes from the screen-space
    /// derivatives of (s, t) (`d_dx` per pixel right, `d_dy` per pixel down): what
    /// `texture()` returns in the shaders, in f64 ([`super::sampler`]).
    pub fn sample(&self, st: DVec2, d_dx: DVec2, d_dy: DVec2) -> DVec4 {
        self.sampling.sampler().sample(&self.chain, st, d_dx, d_dy)
    }
}

/// A normal map (or a height map turned into one) and how to decode its texels.
#[derive(Clone, Debug, PartialEq)]
pub struct NormalTexture {
    pub texture: Arc<SampledTexture>,
    /// How a filtered texel decodes to the (s, t, h) normal: the scene's, times the
    /// glTF material's `normalTexture.scale` when the map is the material's;
    /// [`NormalEncoding::DERIVED`] for a height map.
    pub encoding: NormalEncoding,
}

impl NormalTexture {
    /// The unit (s, t, h) normal at `st`: the filtered texel ([`SampledTexture::sample`]),
    /// then decoded (`mapNormal` in `glsl/bump.glsl`).
    pub fn normal(&self, st: DVec2, d_dx: DVec2, d_dy: DVec2) -> DVec3 {
        self.encoding.decode(self.texture.sample(st, d_dx, d_dy).truncate())
    }
}

/// Everything a scene's frame needs beyond its keys.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SceneAssets {
    /// The mesh file's mesh; `None` for the built-in surfaces.
    pub mesh: Option<Arc<LoadedMesh>>,
    /// The bump map, for `normal-map` and `height-map`.
    pub normal_map: Option<NormalTexture>,
    /// The base colour texture (linear RGB), which multiplies `shading.color`.
    pub base_color: Option<Arc<SampledTexture>>,
}

/// What makes one loaded mesh.
#[derive(Clone, Debug, PartialEq)]
struct MeshKey {
    file: FileKey,
    format: MeshFormat,
    options: MeshOptions,
}

/// A file by path and contents.
#[derive(Clone, Debug, PartialEq, Eq)]
struct FileKey {
    resolved: PathBuf,
    contents: Vec<Sha256Digest>,
}

impl FileKey {
    fn of(path: &AssetPath) -> FileKey {
        FileKey { resolved: path.resolved.clone(), contents: path.contents.iter().map(|f| f.sha256).collect() }
    }
}

/// What makes one sampled texture.
#[derive(Clone, Debug, PartialEq)]
struct TextureKey {
    source: TextureSource,
    role: Role,
    sampling: Sampling,
    /// A height map's amplitude (its normals depend on it).
    amplitude: Option<u64>,
}

#[derive(Clone, Debug, PartialEq)]
enum TextureSource {
    /// A PNG the scene names.
    File(FileKey),
    /// A glTF material's image: the mesh file it is in, and which one.
    Material { mesh: FileKey, which: &'static str },
}

/// Loaded meshes and textures, kept while they are used; see the module notes.
#[derive(Debug, Default)]
pub struct AssetCache {
    meshes: Vec<(MeshKey, Arc<LoadedMesh>)>,
    textures: Vec<(TextureKey, Arc<SampledTexture>)>,
    loads: usize,
    limits: Limits,
}

impl AssetCache {
    /// How many meshes, and how many textures, are kept: the most recently used.
    pub const KEEP: usize = 4;

    /// A cache that reads files within `limits`.
    pub fn new(limits: Limits) -> AssetCache {
        AssetCache { limits, ..AssetCache::default() }
    }

    /// How many files were decoded so far (meshes and images): what a job of many
    /// frames of one scene keeps at one per file.
    pub fn loads(&self) -> usize {
        self.loads
    }

    /// The assets of `scene`, loaded the first time they are asked for.
    pub fn assets(&mut self, scene: &Scene) -> Result<SceneAssets, AssetError> {
        let mesh = match &scene.mesh {
            MeshSpec::File(file) => Some(self.mesh(file)?),
            _ => None,
        };
        let material = mesh.as_ref().and_then(|m| m.shared_material().cloned());
        let mesh_file = match &scene.mesh {
            MeshSpec::File(file) => Some(file),
            _ => None,
        };
        let normal_map = match &scene.bump {
            BumpPattern::NormalMap(map) => {
                let (texture, encoding) = match &map.image {
                    Some(image) => (self.file_texture(image, Role::NormalMap, map.sampling, None)?, map.encoding),
                    None => {
                        let (file, (texture, scale)) = material_texture(mesh_file, &mesh, "normalTexture", |m| {
                            m.normal_texture.clone().map(|t| (t, m.normal_scale))
                        })?;
                        let mut encoding = map.encoding;
                        encoding.scale *= scale;
                        (
                            self.material_texture(file, "normalTexture", &texture, Role::NormalMap, map.sampling)?,
                            encoding,
                        )
                    }
                };
                Some(NormalTexture { texture, encoding })
            }
            BumpPattern::HeightMap(map) => {
                let texture = self.file_texture(&map.image, Role::HeightMap, map.sampling, Some(map.amplitude))?;
                Some(NormalTexture { texture, encoding: NormalEncoding::DERIVED })
            }
            _ => None,
        };
        let base_color =
            match (&scene.shading.color_image, material.as_ref().and_then(|m| m.base_color_texture.clone())) {
                (Some(image), _) => Some(self.file_texture(image, Role::BaseColor, Sampling::default(), None)?),
                (None, Some(texture)) => {
                    let file = mesh_file.expect("a material comes with a mesh file");
                    Some(self.material_texture(
                        file,
                        "baseColorTexture",
                        &texture,
                        Role::BaseColor,
                        Sampling::default(),
                    )?)
                }
                (None, None) => None,
            };
        Ok(SceneAssets { mesh, normal_map, base_color })
    }

    fn mesh(&mut self, file: &MeshFile) -> Result<Arc<LoadedMesh>, AssetError> {
        let options = MeshOptions {
            tangents: file.tangents,
            texcoord: file.texcoord,
            scene: file.scene.clone(),
            node: file.node.clone(),
            limits: self.limits,
        };
        let key = MeshKey { file: FileKey::of(&file.path), format: file.format, options };
        if let Some(mesh) = take(&mut self.meshes, &key) {
            return Ok(mesh);
        }
        let path = &file.path.resolved;
        let start = std::time::Instant::now();
        let loaded = match file.format {
            MeshFormat::Obj => load_obj(path, &key.options)?,
            MeshFormat::Gltf => load_gltf(path, &key.options)?,
        };
        self.loads += 1;
        log::info!(
            "loaded {} ({} triangles) in {:.1} ms",
            path.display(),
            loaded.mesh.indices.len() / 3,
            start.elapsed().as_secs_f64() * 1e3
        );
        let mesh = Arc::new(loaded);
        keep(&mut self.meshes, key, mesh.clone());
        Ok(mesh)
    }

    fn file_texture(
        &mut self,
        image: &AssetPath,
        role: Role,
        sampling: Sampling,
        amplitude: Option<f64>,
    ) -> Result<Arc<SampledTexture>, AssetError> {
        let key = TextureKey {
            source: TextureSource::File(FileKey::of(image)),
            role,
            sampling,
            amplitude: amplitude.map(f64::to_bits),
        };
        let source = ImageSource::Path(image.resolved.clone());
        self.texture(key, &source, &image.resolved, image.resolved.display().to_string(), amplitude)
    }

    fn material_texture(
        &mut self,
        file: &MeshFile,
        which: &'static str,
        texture: &TextureRef,
        role: Role,
        sampling: Sampling,
    ) -> Result<Arc<SampledTexture>, AssetError> {
        if texture.texcoord != file.texcoord {
            log::warn!(
                "{}: the material's {which} is mapped with TEXCOORD_{}, and the mesh was read with TEXCOORD_{} \
                 (mesh.texcoord): it is sampled at the latter",
                file.path.resolved.display(),
                texture.texcoord,
                file.texcoord
            );
        }
        let key = TextureKey {
            source: TextureSource::Material { mesh: FileKey::of(&file.path), which },
            role,
            sampling,
            amplitude: None,
        };
        let origin = match &texture.image {
            ImageSource::Path(p) => p.display().to_string(),
            ImageSource::Bytes { origin, .. } => origin.clone(),
        };
        self.texture(key, &texture.image, &file.path.resolved, origin, None)
    }

    fn texture(
        &mut self,
        key: TextureKey,
        source: &ImageSource,
        gltf_path: &Path,
        origin: String,
        amplitude: Option<f64>,
    ) -> Result<Arc<SampledTexture>, AssetError> {
        if let Some(texture) = take(&mut self.textures, &key) {
            return Ok(texture);
        }
        let start = std::time::Instant::now();
        let mut base = load_image(source, gltf_path, key.role, &self.limits)?;
        self.loads += 1;
        log::info!("loaded {origin} ({}×{}) in {:.1} ms", base.width, base.height, start.elapsed().as_secs_f64() * 1e3);
        if let Some(amplitude) = amplitude {
            base = height_to_normals(&base, amplitude, [key.sampling.wrap; 2]);
        }
        let chain = if key.sampling.mipmaps { MipChain::generate(base) } else { MipChain::single(base) };
        let texture = Arc::new(SampledTexture { origin, chain, sampling: key.sampling });
        keep(&mut self.textures, key, texture.clone());
        Ok(texture)
    }
}

/// The glTF material's texture `which` of the mesh file, or an error naming what
/// to set instead.
fn material_texture<'f, T>(
    file: Option<&'f MeshFile>,
    mesh: &Option<Arc<LoadedMesh>>,
    which: &str,
    pick: impl Fn(&super::Material) -> Option<T>,
) -> Result<(&'f MeshFile, T), AssetError> {
    let missing = |path: &Path, why: String| {
        AssetError::new(
            path,
            ErrorKind::Missing(format!("{why}: give bump.image, or use a mesh whose material has one")),
        )
    };
    let (Some(file), Some(mesh)) = (file, mesh) else {
        return Err(missing(
            Path::new("the scene"),
            format!("bump.image is not given, and a built-in mesh has no material {which}"),
        ));
    };
    let path = &file.path.resolved;
    if mesh.primitives.iter().all(|p| p.material.is_none()) {
        return Err(missing(path, format!("bump.image is not given, and the mesh has no material with a {which}")));
    }
    let Some(material) = mesh.shared_material() else {
        return Err(missing(path, "bump.image is not given, and the mesh's primitives use different materials".into()));
    };
    let texture = pick(material)
        .ok_or_else(|| missing(path, format!("bump.image is not given, and the material has no {which}")))?;
    Ok((file, texture))
}

/// The entry for `key`, moved to the front (most recently used).
fn take<K: PartialEq, V: Clone>(entries: &mut Vec<(K, V)>, key: &K) -> Option<V> {
    let i = entries.iter().position(|(k, _)| k == key)?;
    let entry = entries.remove(i);
    let value = entry.1.clone();
    entries.insert(0, entry);
    Some(value)
}

/// Adds an entry at the front, dropping the least recently used past [`AssetCache::KEEP`].
fn keep<K, V>(entries: &mut Vec<(K, V)>, key: K, value: V) {
    entries.insert(0, (key, value));
    entries.truncate(AssetCache::KEEP);
}
