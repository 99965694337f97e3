//! What can go wrong reading an asset, and the sizes that are checked before anything
//! is allocated.

use std::path::{Path, PathBuf};

/// Upper bounds on every size an asset file can ask for. Each is checked before the
/// memory for it is allocated, and an error names the limit it hit.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Limits {
    /// Bytes of any one file read: a mesh, a `.bin` buffer, an image.
    pub max_file_bytes: u64,
    /// Vertices of a mesh: the corners read from the file, before welding.
    pub max_vertices: u64,
    /// Indices of a mesh (three per triangle).
    pub max_indices: u64,
    /// Width or height of a texture, in texels (Vulkan guarantees 4096; lavapipe has 16384).
    pub max_texture_side: u32,
    /// Texels of a texture's base level (each costs 16 bytes as RGBA f32, a third more
    /// with its mipmaps).
    pub max_texture_pixels: u64,
}

impl Default for Limits {
    /// 512 MiB files, 12M corners (4M triangles), 16384-texel sides, 16M-texel images.
    fn default() -> Self {
        Limits {
            max_file_bytes: 512 << 20,
            max_vertices: 12_000_000,
            max_indices: 12_000_000,
            max_texture_side: 16384,
            max_texture_pixels: 16 << 20,
        }
    }
}

impl Limits {
    /// `Ok` if `actual ≤ max`, else the error naming `limit` (the field's name) and `what`.
    pub(crate) fn check(what: impl Into<String>, limit: &'static str, max: u64, actual: u64) -> Result<(), ErrorKind> {
        if actual <= max {
            Ok(())
        } else {
            Err(ErrorKind::TooLarge { what: what.into(), limit, max, actual })
        }
    }
}

/// An asset that could not be read: the file, and what is wrong with it.
#[derive(Debug, thiserror::Error)]
#[error("{}: {kind}", path.display())]
pub struct AssetError {
    /// The file at fault (a glTF's `.bin` or image when that is what is wrong).
    pub path: PathBuf,
    /// What is wrong with it.
    pub kind: ErrorKind,
}

impl AssetError {
    pub(crate) fn new(path: &Path, kind: ErrorKind) -> AssetError {
        AssetError { path: path.to_path_buf(), kind }
    }
}

/// What is wrong with an asset file.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum ErrorKind {
    /// Missing, a folder, unreadable.
    #[error("cannot read: {0}")]
    Unreadable(String),
    /// A format, encoding or feature this loader does not read, named.
    #[error("unsupported: {0}")]
    Unsupported(String),
    /// A size over one of the [`Limits`].
    #[error("{what} is {actual}, over the limit {limit} = {max}")]
    TooLarge {
        /// What is too large (`triangles of mesh 0`).
        what: String,
        /// The [`Limits`] field that bounds it.
        limit: &'static str,
        /// That field's value.
        max: u64,
        /// The size found.
        actual: u64,
    },
    /// Not a well-formed glTF (JSON, GLB container, references), or truncated.
    #[error("invalid glTF: {0}")]
    Gltf(String),
    /// Not a well-formed OBJ, with the line.
    #[error("invalid OBJ: {0}")]
    Obj(String),
    /// Not a well-formed PNG, or truncated.
    #[error("invalid PNG: {0}")]
    Png(String),
    /// An accessor or buffer view reaching past the data it reads.
    #[error("out of bounds: {0}")]
    OutOfBounds(String),
    /// A vertex index at or past the vertex count.
    #[error("{at}: index {index} is out of range (there are {count} vertices)")]
    IndexOutOfRange {
        /// Where in the file (accessor, primitive or line).
        at: String,
        /// The index found.
        index: u64,
        /// The vertex count it must stay below.
        count: u64,
    },
    /// A NaN or infinite attribute value.
    #[error("{at}: {attribute} of vertex {vertex} is not finite: {value}")]
    NotFinite {
        /// Where in the file.
        at: String,
        /// The attribute (`POSITION`, `NORMAL`, …).
        attribute: &'static str,
        /// The vertex's index.
        vertex: u64,
        /// The value as read.
        value: String,
    },
    /// An image whose kind (colour type) cannot serve its role.
    #[error("wrong kind of image: {0}")]
    ImageKind(String),
    /// Something the caller asked for that the file does not have (tangents, a
    /// scene, a node, a texture coordinate set, any triangles).
    #[error("{0}")]
    Missing(String),
}

/// `[x, y, z]` as the file has it, for a not-finite message.
pub(crate) fn show(values: &[f32]) -> String {
    let parts: Vec<String> = values.iter().map(|v| format!("{v}")).collect();
    format!("[{}]", parts.join(", "))
}
