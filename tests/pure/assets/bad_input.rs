//! Every class of bad input is an error that names the file and what is wrong, and no
//! input makes a loader panic.

use super::common::Rng;
use super::support::{load_error, repo, tiny_png, Parts};
use bumpmap::asset::texture::{decode_png, load_texture, Role};
use bumpmap::asset::{load_mesh, Limits, MeshOptions};
use serde_json::json;
use std::path::Path;

fn options(limits: Limits) -> MeshOptions {
    MeshOptions { limits, ..Default::default() }
}

#[test]
fn a_missing_or_unreadable_file_or_an_unsupported_format_is_named() {
    let dir = tempfile::tempdir().unwrap();
    let missing = dir.path().join("gone.glb");
    let e = load_error(&missing, &MeshOptions::default());
    assert!(e.starts_with(&format!("{}: cannot read: ", missing.display())), "{e}");
    let folder = dir.path().join("folder.obj");
    std::fs::create_dir(&folder).unwrap();
    assert_eq!(
        load_error(&folder, &MeshOptions::default()),
        format!("{}: cannot read: it is a folder", folder.display())
    );
    let fbx = dir.path().join("model.fbx");
    std::fs::write(&fbx, b"Kaydara FBX Binary").unwrap();
    assert_eq!(
        load_error(&fbx, &MeshOptions::default()),
        format!("{}: unsupported: a mesh file ending in .fbx (bumpmap reads .obj, .gltf and .glb)", fbx.display())
    );
    // A JPEG where a PNG is read, and something that is neither.
    let jpeg = [0xFF, 0xD8, 0xFF, 0xE0, 0, 16, b'J', b'F', b'I', b'F'];
    let e = decode_png(&jpeg, Path::new("albedo.jpg"), Role::BaseColor, &Limits::default()).unwrap_err().to_string();
    assert_eq!(e, "albedo.jpg: unsupported: a JPEG image (textures are read from PNG files)");
    let e = decode_png(b"GIF89a", Path::new("n.png"), Role::NormalMap, &Limits::default()).unwrap_err().to_string();
    assert_eq!(e, "n.png: invalid PNG: not a PNG file");
    // The missing .bin of a .gltf is named, with what referred to it.
    let mut parts = Parts::quad();
    parts.json["buffers"][0]["uri"] = json!("elsewhere.bin");
    let e = load_error(&parts.write(dir.path()), &MeshOptions::default());
    let bin = dir.path().join("elsewhere.bin");
    assert!(e.starts_with(&format!("{}: cannot read: ", bin.display())), "{e}");
    assert!(e.ends_with(&format!("(buffer 0 of {})", dir.path().join("quad.gltf").display())), "{e}");
    parts.json["buffers"][0]["uri"] = json!("https://example.com/quad.bin");
    let e = load_error(&parts.write(dir.path()), &MeshOptions::default());
    assert!(e.ends_with("unsupported: buffer 0's uri \"https://example.com/quad.bin\" (only relative paths and data: URIs are read)"), "{e}");
}

#[test]
fn truncated_or_corrupt_gltf_glb_and_bin_files_are_named_errors() {
    let dir = tempfile::tempdir().unwrap();
    let glb = std::fs::read(repo("assets/plane/plane.glb")).unwrap();
    let path = dir.path().join("cut.glb");
    std::fs::write(&path, &glb[..glb.len() - 100]).unwrap();
    let e = load_error(&path, &MeshOptions::default());
    assert_eq!(
        e,
        format!(
            "{}: invalid glTF: GLB: truncated: the header says {} bytes, the file has {}",
            path.display(),
            glb.len(),
            glb.len() - 100
        )
    );
    let json = std::fs::read(repo("assets/plane/plane.gltf")).unwrap();
    let path = dir.path().join("cut.gltf");
    std::fs::write(&path, &json[..json.len() / 2]).unwrap();
    let e = load_error(&path, &MeshOptions::default());
    assert!(e.starts_with(&format!("{}: invalid glTF: EOF while parsing", path.display())), "{e}");
    std::fs::write(&path, b"{\"asset\": {\"version\": \"2.0\"}, \"accessors\": [{\"componentType\": 5126, \"count\": 1, \"type\": \"VEC9\"}]}").unwrap();
    let e = load_error(&path, &MeshOptions::default());
    assert!(e.contains("invalid glTF: ") && e.contains("accessors"), "{e}");
    // A .bin shorter than the buffer's byteLength.
    let mut parts = Parts::quad();
    let full = parts.bin.len();
    parts.bin.truncate(full - 8);
    let e = load_error(&parts.write(dir.path()), &MeshOptions::default());
    assert!(
        e.ends_with(&format!(
            "quad.gltf: invalid glTF: buffer 0 has {} bytes, and the file declares byteLength {full} (truncated?)",
            full - 8
        )),
        "{e}"
    );
}

#[test]
fn accessors_and_views_out_of_bounds_and_indices_out_of_range_are_named() {
    let dir = tempfile::tempdir().unwrap();
    let mut parts = Parts::quad();
    let normal = parts.attribute("NORMAL");
    let count = parts.json["accessors"][normal]["count"].as_u64().unwrap();
    let view = parts.json["accessors"][normal]["bufferView"].as_u64().unwrap();
    parts.json["accessors"][normal]["byteOffset"] = json!(12);
    let e = load_error(&parts.write(dir.path()), &MeshOptions::default());
    let place = "mesh 0 \"quad\" primitive 0 (node 0 \"quad\")";
    assert!(
        e.ends_with(&format!(
            "quad.gltf: out of bounds: accessor {normal} ({place} NORMAL) reads bytes 12..{} of bufferView {view}, which has {}",
            12 + 12 * count,
            12 * count
        )),
        "{e}"
    );
    let mut parts = Parts::quad();
    parts.json["bufferViews"][1]["byteOffset"] = json!(parts.bin.len() - 4);
    let e = load_error(&parts.write(dir.path()), &MeshOptions::default());
    assert!(
        e.contains("out of bounds: bufferView 1 (bytes ")
            && e.contains(&format!("reaches past the end of buffer 0 ({} bytes)", parts.bin.len())),
        "{e}"
    );
    // An index past the vertices: the quad has 9.
    let mut parts = Parts::quad();
    let at = parts.element_offset(0, 4, 2);
    parts.bin[at..at + 2].copy_from_slice(&9u16.to_le_bytes());
    let e = load_error(&parts.write(dir.path()), &MeshOptions::default());
    assert!(e.ends_with(&format!("quad.gltf: {place}: index 9 is out of range (there are 9 vertices)")), "{e}");
    // In an OBJ, with its line.
    let obj = dir.path().join("bad.obj");
    std::fs::write(&obj, "v 0 0 0\nv 1 0 0\nv 0 1 0\n# a comment\nf 1 2 4\n").unwrap();
    let e = load_error(&obj, &MeshOptions::default());
    assert_eq!(
        e,
        format!(
            "{}: line 5, position of face corner \"4\": index 4 is out of range (there are 3 vertices)",
            obj.display()
        )
    );
    std::fs::write(&obj, "v 0 0 0\nvt 0 0\nv 1 0 0\nv 0 1 0\nf 1/1 2/-2 3\n").unwrap();
    let e = load_error(&obj, &MeshOptions::default());
    assert!(
        e.ends_with(
            "line 5, texture coordinate of face corner \"2/-2\": index 2 is out of range (there are 1 vertices)"
        ),
        "{e}"
    );
    std::fs::write(&obj, "v 0 0 0\nvt 0 0\nv 1 0 0\nv 0 1 0\nf 1/1 2/1 3\n").unwrap();
    let e = load_error(&obj, &MeshOptions::default());
    assert!(
        e.ends_with(
            "invalid OBJ: line 5: some face corners have texture coordinates (vt) and others not (face corner \"3\")"
        ),
        "{e}"
    );
    std::fs::write(&obj, "v 0 0 zero\n").unwrap();
    let e = load_error(&obj, &MeshOptions::default());
    assert!(e.ends_with("invalid OBJ: line 1: cannot read the position: \"v 0 0 zero\""), "{e}");
}

#[test]
fn nan_or_infinite_positions_are_named_with_the_vertex() {
    let dir = tempfile::tempdir().unwrap();
    let mut parts = Parts::quad();
    let position = parts.attribute("POSITION");
    let at = parts.element_offset(position, 3, 12);
    parts.bin[at..at + 4].copy_from_slice(&f32::NAN.to_le_bytes());
    // POSITION's min/max no longer hold; the loader does not read them.
    let e = load_error(&parts.write(dir.path()), &MeshOptions::default());
    assert!(e.ends_with("quad.gltf: mesh 0 \"quad\" primitive 0 (node 0 \"quad\"): POSITION of vertex 3 is not finite: [NaN, 0.5, 0]"), "{e}");
    let obj = dir.path().join("inf.obj");
    std::fs::write(&obj, "v 0 0 0\nv 1 inf 0\nv 0 1 0\nf 1 2 3\n").unwrap();
    assert_eq!(
        load_error(&obj, &MeshOptions::default()),
        format!("{}: line 2: position of vertex 2 is not finite: [1, inf, 0]", obj.display())
    );
}

#[test]
fn sparse_accessors_morph_targets_and_required_extensions_are_refused_by_name() {
    let dir = tempfile::tempdir().unwrap();
    let mut parts = Parts::quad();
    let position = parts.attribute("POSITION");
    parts.json["accessors"][position]["sparse"] =
        json!({ "count": 1, "indices": { "bufferView": 0, "componentType": 5123 }, "values": { "bufferView": 1 } });
    let e = load_error(&parts.write(dir.path()), &MeshOptions::default());
    assert!(e.ends_with(&format!("unsupported: accessor {position} (mesh 0 \"quad\" primitive 0 (node 0 \"quad\") POSITION) is sparse (sparse accessors are not read)")), "{e}");
    let mut parts = Parts::quad();
    parts.primitive()["targets"] = json!([{ "POSITION": position }]);
    let e = load_error(&parts.write(dir.path()), &MeshOptions::default());
    assert!(
        e.ends_with("unsupported: mesh 0 \"quad\" primitive 0 (node 0 \"quad\") has morph targets (they are not read)"),
        "{e}"
    );
    let mut parts = Parts::quad();
    parts.json["extensionsUsed"] = json!(["KHR_draco_mesh_compression"]);
    parts.json["extensionsRequired"] = json!(["KHR_draco_mesh_compression"]);
    let e = load_error(&parts.write(dir.path()), &MeshOptions::default());
    assert!(
        e.ends_with("quad.gltf: unsupported: the extension KHR_draco_mesh_compression, which the file requires"),
        "{e}"
    );
}

#[test]
fn every_size_is_bounded_before_allocation_and_the_limit_named() {
    let dir = tempfile::tempdir().unwrap();
    let path = Parts::quad().write(dir.path());
    let size = std::fs::metadata(&path).unwrap().len();
    let e = load_error(&path, &options(Limits { max_file_bytes: size - 1, ..Limits::default() }));
    assert!(
        e.ends_with(&format!(
            "quad.gltf: the file size in bytes is {size}, over the limit max_file_bytes = {}",
            size - 1
        )),
        "{e}"
    );
    let e = load_error(&path, &options(Limits { max_vertices: 8, ..Limits::default() }));
    assert!(e.ends_with("the element count of accessor 1 (mesh 0 \"quad\" primitive 0 (node 0 \"quad\") POSITION) is 9, over the limit max_vertices = 8"), "{e}");
    let e = load_error(&path, &options(Limits { max_indices: 23, ..Limits::default() }));
    assert!(e.ends_with("the element count of accessor 0 (mesh 0 \"quad\" primitive 0 (node 0 \"quad\") indices) is 24, over the limit max_indices = 23"), "{e}");
    // The same mesh drawn by 100 nodes: 2400 corners, counted before they are made.
    let mut parts = Parts::quad();
    parts.json["nodes"] = json!((0..100).map(|_| json!({ "mesh": 0 })).collect::<Vec<_>>());
    parts.json["scenes"][0]["nodes"] = json!((0..100).collect::<Vec<_>>());
    let e = load_error(&parts.write(dir.path()), &options(Limits { max_indices: 2000, ..Limits::default() }));
    assert!(e.ends_with("quad.gltf: the number of indices is 2016, over the limit max_indices = 2000"), "{e}");
    let obj = dir.path().join("big.obj");
    std::fs::write(&obj, "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nf 1 2 4 3\n").unwrap();
    let e = load_error(&obj, &options(Limits { max_vertices: 5, ..Limits::default() }));
    assert_eq!(e, format!("{}: the number of corners is 6, over the limit max_vertices = 5", obj.display()));
    // Textures: the side and the texel count, from the header, before the pixels.
    let png = tiny_png();
    let e = decode_png(&png, Path::new("n.png"), Role::NormalMap, &Limits { max_texture_side: 1, ..Limits::default() })
        .unwrap_err();
    assert_eq!(e.to_string(), "n.png: the image width is 2, over the limit max_texture_side = 1");
    let e =
        decode_png(&png, Path::new("n.png"), Role::NormalMap, &Limits { max_texture_pixels: 3, ..Limits::default() })
            .unwrap_err();
    assert_eq!(e.to_string(), "n.png: the number of texels is 4, over the limit max_texture_pixels = 3");
    // A header claiming 100000 × 100000 is refused without allocating 40 GB.
    let mut huge = png.clone();
    huge[16..20].copy_from_slice(&100_000u32.to_be_bytes());
    huge[20..24].copy_from_slice(&100_000u32.to_be_bytes());
    let crc = crc32(&huge[12..29]);
    huge[29..33].copy_from_slice(&crc.to_be_bytes());
    let e = decode_png(&huge, Path::new("huge.png"), Role::NormalMap, &Limits::default()).unwrap_err();
    assert_eq!(e.to_string(), "huge.png: the image width is 100000, over the limit max_texture_side = 16384");
}

/// The PNG chunk CRC (ISO 3309), to forge a header.
fn crc32(bytes: &[u8]) -> u32 {
    let mut c = !0u32;
    for &b in bytes {
        c ^= b as u32;
        for _ in 0..8 {
            c = if c & 1 != 0 { 0xEDB8_8320 ^ (c >> 1) } else { c >> 1 };
        }
    }
    !c
}

#[test]
fn truncated_corrupt_and_wrong_kind_pngs_are_named() {
    let png = std::fs::read(repo("assets/tiles/tiles-normal.png")).unwrap();
    let limits = Limits::default();
    for cut in [png.len() - 1, png.len() - 12, png.len() / 2, 40, 9] {
        let e = decode_png(&png[..cut], Path::new("t.png"), Role::NormalMap, &limits).unwrap_err().to_string();
        assert!(e.starts_with("t.png: invalid PNG: "), "cut at {cut}: {e}");
    }
    let mut flipped = png.clone();
    flipped[png.len() / 2] ^= 0x10;
    let e = decode_png(&flipped, Path::new("t.png"), Role::NormalMap, &limits).unwrap_err().to_string();
    assert!(e.starts_with("t.png: invalid PNG: "), "{e}");
    let formats = repo("tests/fixtures/diff/formats");
    let e = load_texture(&formats.join("gray8.png"), Role::NormalMap, &limits).unwrap_err().to_string();
    assert!(
        e.ends_with(
            "gray8.png: wrong kind of image: a normal map needs an RGB or RGBA image; this PNG is grey (8-bit)"
        ),
        "{e}"
    );
    let e = load_texture(&formats.join("graya16.png"), Role::NormalMap, &limits).unwrap_err().to_string();
    assert!(
        e.ends_with("wrong kind of image: a normal map needs an RGB or RGBA image; this PNG is grey + alpha (16-bit)"),
        "{e}"
    );
    let e = load_texture(&formats.join("rgb8.png"), Role::HeightMap, &limits).unwrap_err().to_string();
    assert!(
        e.ends_with("rgb8.png: wrong kind of image: a height map needs a grey image; this PNG is RGB (8-bit)"),
        "{e}"
    );
    let e = load_texture(&formats.join("palette2.png"), Role::HeightMap, &limits).unwrap_err().to_string();
    assert!(e.ends_with("wrong kind of image: a height map needs a grey image; this PNG is palette (2-bit)"), "{e}");
}

/// Loads `bytes` as `name` in `dir`, and says whether the loader panicked.
fn panics(dir: &Path, name: &str, bytes: &[u8]) -> bool {
    let path = dir.join(name);
    std::fs::write(&path, bytes).unwrap();
    let result = std::panic::catch_unwind(|| {
        let _ = load_mesh(&path, &MeshOptions::default());
        let _ = decode_png(bytes, &path, Role::NormalMap, &Limits::default());
    });
    result.is_err()
}

#[test]
fn no_truncation_or_corruption_of_a_glb_gltf_obj_or_png_makes_a_loader_panic() {
    let dir = tempfile::tempdir().unwrap();
    let sources: Vec<(&str, Vec<u8>)> = vec![
        ("a.glb", std::fs::read(repo("assets/plane/plane.glb")).unwrap()),
        ("a.gltf", std::fs::read(repo("assets/plane/plane-embedded.gltf")).unwrap()),
        ("a.obj", std::fs::read(repo("assets/tiles/tiles.obj")).unwrap()),
        ("a.png", std::fs::read(repo("assets/tiles/tiles-normal.png")).unwrap()),
    ];
    let mut rng = Rng::new(12);
    let mut tried = 0;
    for (name, bytes) in &sources {
        let step = (bytes.len() / 60).max(1);
        for cut in (0..bytes.len()).step_by(step) {
            assert!(!panics(dir.path(), name, &bytes[..cut]), "{name} cut at {cut}");
            tried += 1;
        }
        for _ in 0..60 {
            let mut b = bytes.clone();
            for _ in 0..1 + (rng.range(0.0, 4.0) as usize) {
                let at = rng.range(0.0, b.len() as f64) as usize;
                b[at] = rng.range(0.0, 256.0) as u8;
            }
            assert!(!panics(dir.path(), name, &b), "{name} corrupted");
            tried += 1;
        }
    }
    // The .bin of a .gltf, corrupted where the accessors read it.
    for _ in 0..60 {
        let mut p = Parts::quad();
        for _ in 0..4 {
            let at = rng.range(0.0, p.bin.len() as f64) as usize;
            p.bin[at] = rng.range(0.0, 256.0) as u8;
        }
        let path = p.write(dir.path());
        assert!(std::panic::catch_unwind(|| load_mesh(&path, &MeshOptions::default()).map(drop)).is_ok());
        tried += 1;
    }
    assert!(tried > 500, "{tried}");
}
