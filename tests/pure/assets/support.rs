//! Helpers for the asset tests: paths, a small quad, glTF files to take apart.

use bumpmap::asset::geometry::Corners;
use bumpmap::asset::write::{gltf_files, GltfAsset, Image, IndexType, Layout};
use bumpmap::asset::{from_corners, load_mesh, LoadedMesh, MeshOptions, TangentMode};
use bumpmap::math::mesh::Mesh;
use serde_json::Value;
use std::path::{Path, PathBuf};

/// A path in the repository.
pub fn repo(path: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(path)
}

pub fn load(path: &Path) -> LoadedMesh {
    load_with(path, &MeshOptions::default())
}

pub fn load_with(path: &Path, options: &MeshOptions) -> LoadedMesh {
    load_mesh(path, options).unwrap_or_else(|e| panic!("{e}"))
}

/// The error message of loading `path`.
pub fn load_error(path: &Path, options: &MeshOptions) -> String {
    match load_mesh(path, options) {
        Ok(_) => panic!("{} loaded", path.display()),
        Err(e) => e.to_string(),
    }
}

/// A unit quad in z = 0, [0, 1]², 2×2 cells, normal +z, the image upright on it
/// (`(s, t) = (x, 1 − y)`), MikkTSpace tangents.
pub fn quad() -> Mesh {
    let mut c = Corners::default();
    c.push_flat_grid([0.0, 0.0], 1.0, 2, |x, y| [x, 1.0 - y]);
    from_corners(c, "quad", TangentMode::Mikktspace).unwrap().mesh
}

/// A 2×2 RGB PNG.
pub fn tiny_png() -> Vec<u8> {
    let mut png = Vec::new();
    let mut e = png::Encoder::new(&mut png, 2, 2);
    e.set_color(png::ColorType::Rgb);
    e.set_depth(png::BitDepth::Eight);
    let mut w = e.write_header().unwrap();
    w.write_image_data(&[128, 128, 255, 200, 128, 255, 128, 200, 255, 60, 60, 255]).unwrap();
    w.finish().unwrap();
    png
}

/// A glTF asset taken apart to be changed: the JSON, the `.bin`, the image.
pub struct Parts {
    pub json: Value,
    pub bin: Vec<u8>,
    pub png: Vec<u8>,
}

impl Parts {
    /// The quad as `quad.gltf` + `quad.bin` + `quad.png`, with tangents and a normal map.
    pub fn quad() -> Parts {
        Parts::of(&quad(), IndexType::U16)
    }

    pub fn of(mesh: &Mesh, indices: IndexType) -> Parts {
        let png = tiny_png();
        let image = Image { file_name: "quad.png", png: &png };
        let asset =
            GltfAsset { name: "quad", mesh, tangents: true, indices, normal_map: Some((image, 0.5)), base_color: None };
        let files = gltf_files(&asset, Layout::Separate).unwrap();
        Parts { json: serde_json::from_slice(&files[0].1).unwrap(), bin: files[1].1.clone(), png: files[2].1.clone() }
    }

    /// Writes the three files into `dir`; the `.gltf`'s path.
    pub fn write(&self, dir: &Path) -> PathBuf {
        std::fs::write(dir.join("quad.bin"), &self.bin).unwrap();
        std::fs::write(dir.join("quad.png"), &self.png).unwrap();
        let path = dir.join("quad.gltf");
        std::fs::write(&path, serde_json::to_vec(&self.json).unwrap()).unwrap();
        path
    }

    /// The first primitive.
    pub fn primitive(&mut self) -> &mut Value {
        &mut self.json["meshes"][0]["primitives"][0]
    }

    /// The accessor index of an attribute of the first primitive.
    pub fn attribute(&self, name: &str) -> usize {
        self.json["meshes"][0]["primitives"][0]["attributes"][name].as_u64().unwrap() as usize
    }

    /// The byte offset in the `.bin` of element `i` of accessor `a` (tightly packed).
    pub fn element_offset(&self, a: usize, i: usize, size: usize) -> usize {
        let view = &self.json["bufferViews"][self.json["accessors"][a]["bufferView"].as_u64().unwrap() as usize];
        view["byteOffset"].as_u64().unwrap() as usize + i * size
    }
}
