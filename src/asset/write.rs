//! Writing a [`Mesh`] as glTF (`.gltf` + `.bin`, `.glb`, or one `.gltf` with data
//! URIs) and as OBJ: how the shipped assets are made (`examples/make_assets.rs`), and
//! what the loader tests read back.
//!
//! The inverse of the loaders' conventions: glTF gets `(u, v) = (s, t)` and
//! `w_gltf = −w`; OBJ gets `vt s (1 − t)` and no tangents.

use super::error::ErrorKind;
use crate::math::mesh::Mesh;
use crate::output::{self, OutputError};
use base64::Engine as _;
use serde_json::{json, Value};
use std::path::{Path, PathBuf};

/// How a glTF asset is split into files.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Layout {
    /// `NAME.gltf`, `NAME.bin` and the image files beside them.
    Separate,
    /// `NAME.glb`, images inside.
    Binary,
    /// `NAME.gltf` alone: buffer and images as base64 data URIs.
    Embedded,
}

/// The index type a glTF file is written with.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum IndexType {
    /// `UNSIGNED_BYTE` indices.
    U8,
    /// `UNSIGNED_SHORT` indices.
    U16,
    /// `UNSIGNED_INT` indices.
    U32,
}

/// An encoded PNG and the file name it has in the [`Layout::Separate`] layout.
#[derive(Clone, Copy, Debug)]
pub struct Image<'a> {
    /// Its name in [`Layout::Separate`], next to the `.gltf` file.
    pub file_name: &'a str,
    /// The encoded PNG.
    pub png: &'a [u8],
}

/// What to write.
#[derive(Clone, Copy, Debug)]
pub struct GltfAsset<'a> {
    /// The file stem: `NAME.gltf`, `NAME.bin`, `NAME.glb`.
    pub name: &'a str,
    /// The triangles and their vertices, written as they are.
    pub mesh: &'a Mesh,
    /// Write `TANGENT` (else the reader generates them).
    pub tangents: bool,
    /// The index type (an error if the largest index does not fit).
    pub indices: IndexType,
    /// The material's `normalTexture` and its scale.
    pub normal_map: Option<(Image<'a>, f64)>,
    /// The material's `baseColorTexture`.
    pub base_color: Option<Image<'a>>,
}

/// The files of a glTF asset, `(file name, bytes)`, the glTF or GLB file first.
/// Errors if the indices do not fit the chosen index type.
///
/// The binary buffer holds, in order, the indices, the vertex attributes and (in the
/// binary layout) the images; accessor 0 is the indices'.
pub fn gltf_files(asset: &GltfAsset, layout: Layout) -> Result<Vec<(String, Vec<u8>)>, ErrorKind> {
    let mut bin = Bin::default();
    let mut accessors = vec![index_accessor(asset.mesh, asset.indices, &mut bin)?];
    let attributes = vertex_accessors(asset.mesh, asset.tangents, &mut bin, &mut accessors);
    let (material, images, mut files) = material(asset, layout, &mut bin);
    let Bin { bytes: mut bin, views } = bin;
    while !bin.len().is_multiple_of(4) {
        bin.push(0);
    }
    let mut doc = json!({
        "asset": { "version": "2.0", "generator": "bumpmap asset::write" },
        "scene": 0,
        "scenes": [{ "nodes": [0] }],
        "nodes": [{ "mesh": 0, "name": asset.name }],
        "meshes": [{ "name": asset.name, "primitives": [{ "attributes": attributes, "indices": 0, "material": 0 }] }],
        "materials": [material],
        "accessors": accessors,
        "bufferViews": views,
        "buffers": [buffer(&bin, layout, asset.name)],
    });
    if !images.is_empty() {
        let textures: Vec<Value> = (0..images.len()).map(|i| json!({ "sampler": 0, "source": i })).collect();
        doc["images"] = json!(images);
        doc["textures"] = json!(textures);
        doc["samplers"] = json!([{}]);
    }
    let json = serde_json::to_vec_pretty(&doc).expect("JSON values serialize");
    let mut out = Vec::new();
    match layout {
        Layout::Separate => {
            out.push((format!("{}.gltf", asset.name), json));
            out.push((format!("{}.bin", asset.name), bin));
        }
        Layout::Embedded => out.push((format!("{}.gltf", asset.name), json)),
        Layout::Binary => out.push((format!("{}.glb", asset.name), glb(json, &bin))),
    }
    files.splice(0..0, out);
    Ok(files)
}

/// The indices as `index_type`, in a view of their own, and their accessor; an
/// error if the largest index does not fit.
fn index_accessor(mesh: &Mesh, index_type: IndexType, bin: &mut Bin) -> Result<Value, ErrorKind> {
    let max_index = mesh.indices.iter().copied().max().unwrap_or(0);
    let (component, bytes): (u32, Vec<u8>) = match index_type {
        IndexType::U8 if max_index <= u8::MAX as u32 => (5121, mesh.indices.iter().map(|&i| i as u8).collect()),
        IndexType::U16 if max_index <= u16::MAX as u32 => {
            (5123, mesh.indices.iter().flat_map(|&i| (i as u16).to_le_bytes()).collect())
        }
        IndexType::U32 => (5125, mesh.indices.iter().flat_map(|&i| i.to_le_bytes()).collect()),
        other => return Err(ErrorKind::Unsupported(format!("vertex index {max_index} as {other:?}"))),
    };
    let v = bin.view(&bytes, Some(34963));
    Ok(json!({ "bufferView": v, "componentType": component, "count": mesh.indices.len(), "type": "SCALAR" }))
}

/// `POSITION` (with its bounds, which glTF requires), `NORMAL`, `TEXCOORD_0` and,
/// with `tangents`, `TANGENT` (glTF's handedness), each in a view of its own, their
/// accessors appended to `accessors`; returns the primitive's `attributes`.
fn vertex_accessors(
    mesh: &Mesh,
    tangents: bool,
    bin: &mut Bin,
    accessors: &mut Vec<Value>,
) -> serde_json::Map<String, Value> {
    let (mut lo, mut hi) = ([f32::INFINITY; 3], [f32::NEG_INFINITY; 3]);
    for v in &mesh.vertices {
        for k in 0..3 {
            lo[k] = lo[k].min(v.position[k]);
            hi[k] = hi[k].max(v.position[k]);
        }
    }
    let verts = &mesh.vertices;
    let mut columns: Vec<(&str, &str, Vec<f32>, Value)> = vec![
        ("POSITION", "VEC3", verts.iter().flat_map(|v| v.position).collect(), json!({ "min": lo, "max": hi })),
        ("NORMAL", "VEC3", verts.iter().flat_map(|v| v.normal).collect(), json!({})),
        ("TEXCOORD_0", "VEC2", verts.iter().flat_map(|v| v.st).collect(), json!({})),
    ];
    if tangents {
        let t = verts.iter().flat_map(|v| [v.tangent[0], v.tangent[1], v.tangent[2], -v.tangent[3]]).collect();
        columns.push(("TANGENT", "VEC4", t, json!({})));
    }
    let mut attributes = serde_json::Map::new();
    for (name, ty, values, extra) in columns {
        let bytes: Vec<u8> = values.iter().flat_map(|f| f.to_le_bytes()).collect();
        let mut a = json!({
            "bufferView": bin.view(&bytes, Some(34962)),
            "componentType": 5126,
            "count": verts.len(),
            "type": ty,
        });
        if let Value::Object(m) = extra {
            a.as_object_mut().expect("an object").extend(m);
        }
        accessors.push(a);
        attributes.insert(name.to_string(), json!(accessors.len() - 1));
    }
    attributes
}

/// The material, with the asset's normal map and base colour as its textures; its
/// `images`, and the image files the separate layout writes beside the glTF file.
fn material(asset: &GltfAsset, layout: Layout, bin: &mut Bin) -> (Value, Vec<Value>, Vec<NamedFile>) {
    let mut images: Vec<Value> = Vec::new();
    let mut files: Vec<NamedFile> = Vec::new();
    let mut image = |bin: &mut Bin, img: &Image| -> usize {
        images.push(match layout {
            Layout::Separate => {
                files.push((img.file_name.to_string(), img.png.to_vec()));
                json!({ "uri": img.file_name })
            }
            Layout::Embedded => json!({ "uri": format!("data:image/png;base64,{}", BASE64.encode(img.png)) }),
            Layout::Binary => json!({ "bufferView": bin.view(img.png, None), "mimeType": "image/png" }),
        });
        images.len() - 1
    };
    let mut material = json!({ "pbrMetallicRoughness": { "metallicFactor": 0.0, "roughnessFactor": 0.5 } });
    if let Some((img, scale)) = &asset.normal_map {
        let i = image(bin, img);
        material["normalTexture"] = json!({ "index": i, "scale": scale });
    }
    if let Some(img) = &asset.base_color {
        let i = image(bin, img);
        material["pbrMetallicRoughness"]["baseColorTexture"] = json!({ "index": i });
    }
    (material, images, files)
}

/// The one buffer: `NAME.bin`, a data URI, or (binary layout) the GLB's BIN chunk.
fn buffer(bin: &[u8], layout: Layout, name: &str) -> Value {
    match layout {
        Layout::Separate => json!({ "byteLength": bin.len(), "uri": format!("{name}.bin") }),
        Layout::Embedded => json!({
            "byteLength": bin.len(),
            "uri": format!("data:application/octet-stream;base64,{}", BASE64.encode(bin)),
        }),
        Layout::Binary => json!({ "byteLength": bin.len() }),
    }
}

/// A file to write: its name and its bytes.
type NamedFile = (String, Vec<u8>);

const BASE64: base64::engine::GeneralPurpose = base64::engine::general_purpose::STANDARD;

/// The binary buffer being laid out, and its buffer views.
#[derive(Default)]
struct Bin {
    bytes: Vec<u8>,
    views: Vec<Value>,
}

impl Bin {
    /// Appends `data` (4-byte aligned) as a new buffer view; its index.
    fn view(&mut self, data: &[u8], target: Option<u32>) -> usize {
        while !self.bytes.len().is_multiple_of(4) {
            self.bytes.push(0);
        }
        let mut v = json!({ "buffer": 0, "byteOffset": self.bytes.len(), "byteLength": data.len() });
        if let Some(t) = target {
            v["target"] = json!(t);
        }
        self.bytes.extend_from_slice(data);
        self.views.push(v);
        self.views.len() - 1
    }
}

/// A GLB container (glTF 2.0 §4.4): header, the JSON chunk padded with spaces, the BIN
/// chunk padded with zeros.
pub fn glb(mut json: Vec<u8>, bin: &[u8]) -> Vec<u8> {
    while !json.len().is_multiple_of(4) {
        json.push(b' ');
    }
    let mut bin = bin.to_vec();
    while !bin.len().is_multiple_of(4) {
        bin.push(0);
    }
    let total = 12 + 8 + json.len() + if bin.is_empty() { 0 } else { 8 + bin.len() };
    let mut out = Vec::with_capacity(total);
    out.extend_from_slice(b"glTF");
    out.extend(2u32.to_le_bytes());
    out.extend((total as u32).to_le_bytes());
    out.extend((json.len() as u32).to_le_bytes());
    out.extend(0x4E4F_534Au32.to_le_bytes());
    out.extend(&json);
    if !bin.is_empty() {
        out.extend((bin.len() as u32).to_le_bytes());
        out.extend(0x004E_4942u32.to_le_bytes());
        out.extend(&bin);
    }
    out
}

/// The mesh as OBJ text: positions, `vt s (1 − t)`, normals, and 1-based faces that
/// use the same index for all three; no tangents (OBJ has none).
pub fn obj_text(mesh: &Mesh, name: &str) -> String {
    use std::fmt::Write as _;
    let mut s = format!("# bumpmap asset::write\no {name}\n");
    for v in &mesh.vertices {
        let [x, y, z] = v.position;
        let _ = writeln!(s, "v {x} {y} {z}");
    }
    for v in &mesh.vertices {
        let _ = writeln!(s, "vt {} {}", v.st[0], 1.0 - v.st[1]);
    }
    for v in &mesh.vertices {
        let [x, y, z] = v.normal;
        let _ = writeln!(s, "vn {x} {y} {z}");
    }
    for tri in mesh.indices.chunks_exact(3) {
        let [a, b, c] = [tri[0] + 1, tri[1] + 1, tri[2] + 1];
        let _ = writeln!(s, "f {a}/{a}/{a} {b}/{b}/{b} {c}/{c}/{c}");
    }
    s
}

/// Writes `files` into `dir`, each atomically; their paths.
pub fn write_files(dir: &Path, files: &[(String, Vec<u8>)]) -> Result<Vec<PathBuf>, OutputError> {
    files
        .iter()
        .map(|(name, bytes)| {
            let path = dir.join(name);
            output::write_file(&path, bytes).map(|()| path)
        })
        .collect()
}
