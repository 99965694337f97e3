//! The files a scene names: a mesh file (`mesh.path`), a normal or height map
//! (`bump.image`), a base colour image (`shading.color_image`).
//!
//! A path is written relative to the scene file (or absolute) and resolved against
//! the scene file's folder when the scene is read; `--set mesh.path=…` and
//! `--vary mesh.path=…` resolve the same way. The resolved scene keeps both: the path
//! as written (what [`Scene::to_toml`](super::Scene::to_toml) prints and the identity
//! names, so a scene moved together with its assets keeps its identity) and where
//! the file is (so the file is found again whatever the working folder).
//!
//! Each file is read and hashed when the scene is read, and so is every file a
//! `.gltf` names in turn (its `.bin` buffers and images): [`AssetPath::contents`].
//! The scene's identity folds in those hashes (see [`super::identity`]), so editing a
//! texture is a change of the scene. A file that cannot be read is an error of the
//! key that names it, with its line.

use std::path::{Path, PathBuf};

use super::identity::{NamedFile, Sha256Digest};
use crate::asset::normal_map::NormalEncoding;
use crate::asset::sampler::{Filter, MipmapMode, Sampler, Wrap};
use crate::asset::{AssetError, Limits, Pick, TangentMode};

/// A file a scene names: as written, where it is, and what it holds.
#[derive(Clone, Debug, PartialEq)]
pub struct AssetPath {
    /// The path as the scene writes it (relative to the scene file, or absolute).
    pub written: String,
    /// The file: the scene file's folder joined with `written`.
    pub resolved: PathBuf,
    /// The file and, for a `.gltf`, the files it names (buffers, images), each with
    /// the SHA-256 of its bytes, paths written as the scene would write them.
    pub contents: Vec<NamedFile>,
}

impl AssetPath {
    /// Resolves `written` against `base` (the scene file's folder), reads and hashes
    /// the file, and for a glTF file the external files it names. Files are read
    /// within `limits`.
    pub fn resolve(written: &str, base: &Path, limits: &Limits) -> Result<AssetPath, AssetError> {
        let resolved = base.join(written);
        let bytes = crate::asset::read_limited(&resolved, limits)?;
        let mut contents = vec![NamedFile { path: written.to_owned(), sha256: Sha256Digest::of(&bytes) }];
        if crate::asset::gltf::is_gltf(&resolved) {
            for (uri, path) in crate::asset::gltf::external_files(&bytes, &resolved)? {
                let dep = crate::asset::read_limited(&path, limits)?;
                contents.push(NamedFile { path: join_written(written, &uri), sha256: Sha256Digest::of(&dep) });
            }
        }
        Ok(AssetPath { written: written.to_owned(), resolved, contents })
    }
}

/// `uri` (relative to the file `written`) as the scene would write it: `written`'s
/// folder, `/`, `uri`.
fn join_written(written: &str, uri: &str) -> String {
    match written.rfind(['/', '\\']) {
        Some(i) => format!("{}/{uri}", &written[..i]),
        None => uri.to_owned(),
    }
}

/// The format of a mesh file (`mesh.shape`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum MeshFormat {
    /// Wavefront OBJ (`.obj`), triangulated; UVs have their origin bottom-left.
    Obj,
    /// glTF 2.0: `.gltf` (with external files or data URIs) or `.glb`.
    Gltf,
}

impl MeshFormat {
    /// The scene-file spelling: `"obj"` or `"gltf"`.
    pub fn name(self) -> &'static str {
        match self {
            MeshFormat::Obj => "obj",
            MeshFormat::Gltf => "gltf",
        }
    }

    /// The file name endings it reads.
    pub fn extensions(self) -> &'static [&'static str] {
        match self {
            MeshFormat::Obj => &["obj"],
            MeshFormat::Gltf => &["gltf", "glb"],
        }
    }
}

/// `[mesh] shape = "obj" | "gltf"`: a mesh file and how to read it.
#[derive(Clone, Debug, PartialEq)]
pub struct MeshFile {
    pub format: MeshFormat,
    pub path: AssetPath,
    /// glTF: a scene other than the default one.
    pub scene: Option<Pick>,
    /// glTF: one node (and its children) instead of a scene.
    pub node: Option<Pick>,
    /// glTF: which `TEXCOORD_n` gives (s, t).
    pub texcoord: u32,
    pub tangents: TangentMode,
}

/// How a map is sampled (`bump.filter`, `bump.wrap`, `bump.mipmaps`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Sampling {
    /// Within a level, for magnification and minification alike; with mipmaps, also
    /// how levels are chosen (linear: the two nearest blended, trilinear).
    pub filter: Filter,
    /// Across s and along t alike: repeat or clamp to edge.
    pub wrap: Wrap,
    /// Whether the full mip chain is made and used (otherwise only the base level).
    pub mipmaps: bool,
}

impl Default for Sampling {
    /// Trilinear, repeating.
    fn default() -> Self {
        Sampling { filter: Filter::Linear, wrap: Wrap::Repeat, mipmaps: true }
    }
}

impl Sampling {
    /// The sampler these settings make, for the GPU and the f64 reference alike.
    /// Without mipmaps the chain has one level, so the mipmap mode has no effect.
    pub fn sampler(&self) -> Sampler {
        let mipmap_mode = match self.filter {
            Filter::Nearest => MipmapMode::Nearest,
            Filter::Linear => MipmapMode::Linear,
        };
        Sampler {
            mag_filter: self.filter,
            min_filter: self.filter,
            mipmap_mode,
            wrap_s: self.wrap,
            wrap_t: self.wrap,
            ..Sampler::default()
        }
    }
}

/// `[bump] pattern = "normal-map"`: a tangent-space normal map.
#[derive(Clone, Debug, PartialEq)]
pub struct NormalMap {
    /// The PNG; `None`: the glTF material's `normalTexture` (its `scale` multiplied
    /// by `encoding.scale`).
    pub image: Option<AssetPath>,
    pub encoding: NormalEncoding,
    pub sampling: Sampling,
}

/// `[bump] pattern = "height-map"`: a grey height map, turned into normals by central
/// differences in texel space ([`crate::asset::normal_map::height_to_normals`]).
#[derive(Clone, Debug, PartialEq)]
pub struct HeightMap {
    pub image: AssetPath,
    /// The height, in texel widths, of a step from 0 to 1 in the image.
    pub amplitude: f64,
    pub sampling: Sampling,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_uri_is_written_relative_to_the_folder_of_the_file_that_names_it() {
        assert_eq!(join_written("../assets/plane/plane.gltf", "plane.bin"), "../assets/plane/plane.bin");
        assert_eq!(join_written("plane.gltf", "textures/n.png"), "textures/n.png");
    }

    #[test]
    fn a_gltf_with_external_files_names_each_with_its_hash() {
        let path = AssetPath::resolve("plane/plane.gltf", Path::new("assets"), &Limits::default()).unwrap();
        let names: Vec<&str> = path.contents.iter().map(|f| f.path.as_str()).collect();
        assert_eq!(names, ["plane/plane.gltf", "plane/plane.bin", "plane/plane-normal.png"]);
        let png = std::fs::read("assets/plane/plane-normal.png").unwrap();
        assert_eq!(path.contents[2].sha256, Sha256Digest::of(&png));
        // A .glb and a data-URI .gltf carry everything inside: one file each.
        for inside in ["plane/plane.glb", "plane/plane-embedded.gltf"] {
            let path = AssetPath::resolve(inside, Path::new("assets"), &Limits::default()).unwrap();
            assert_eq!(path.contents.len(), 1, "{inside}");
        }
        let e = AssetPath::resolve("plane/gone.glb", Path::new("assets"), &Limits::default()).unwrap_err();
        assert!(e.to_string().starts_with("assets/plane/gone.glb: cannot read: "), "{e}");
    }

    #[test]
    fn sampling_makes_the_vulkan_sampler() {
        let s = Sampling { filter: Filter::Nearest, wrap: Wrap::ClampToEdge, mipmaps: true }.sampler();
        assert_eq!(
            (s.mag_filter, s.min_filter, s.mipmap_mode),
            (Filter::Nearest, Filter::Nearest, MipmapMode::Nearest)
        );
        assert_eq!((s.wrap_s, s.wrap_t, s.max_lod), (Wrap::ClampToEdge, Wrap::ClampToEdge, f64::INFINITY));
        assert_eq!(Sampling::default().sampler(), Sampler::default(), "trilinear, repeat");
    }
}
