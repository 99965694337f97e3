//! The loaders on the shipped assets and on files changed from them.

use super::support::{load, load_error, load_with, repo, Parts};
use bumpmap::asset::sampler::{Filter, MipmapMode, Wrap};
use bumpmap::asset::texture::{load_image, Role};
use bumpmap::asset::write::{gltf_files, write_files, GltfAsset, IndexType, Layout};
use bumpmap::asset::{from_corners, ImageSource, Limits, MeshOptions, Pick, Provenance, TangentMode, TextureSampler};
use bumpmap::math::mesh::{Mesh, Vertex};
use glam::DVec3;
use serde_json::json;

fn v3(a: [f32; 3]) -> DVec3 {
    DVec3::from_array(a.map(f64::from))
}

/// Every triangle counter-clockwise seen from its corners' normal.
fn counter_clockwise(mesh: &Mesh) -> bool {
    mesh.indices.chunks_exact(3).all(|t| {
        let [a, b, c] = [0, 1, 2].map(|k| mesh.vertices[t[k] as usize]);
        (v3(b.position) - v3(a.position)).cross(v3(c.position) - v3(a.position)).dot(v3(a.normal)) > 0.0
    })
}

#[test]
fn gltf_with_bin_glb_and_data_uris_load_identically_with_their_tangents_and_normal_map() {
    let separate = load(&repo("assets/plane/plane.gltf"));
    let binary = load(&repo("assets/plane/plane.glb"));
    let embedded = load(&repo("assets/plane/plane-embedded.gltf"));
    // 4×4 cells: 25 vertices, 32 triangles.
    assert_eq!((separate.mesh.vertices.len(), separate.mesh.indices.len()), (25, 96));
    assert_eq!(binary.mesh, separate.mesh);
    assert_eq!(embedded.mesh, separate.mesh);
    let mut images = Vec::new();
    for (loaded, path) in [(&separate, "plane.gltf"), (&binary, "plane.glb"), (&embedded, "plane-embedded.gltf")] {
        let [p] = loaded.primitives.as_slice() else { panic!("{path}: one primitive") };
        assert_eq!((p.normals, p.tangents, p.has_st), (Provenance::File, Provenance::File, true), "{path}");
        let m = loaded.shared_material().expect("a material");
        assert_eq!(m.normal_scale, 1.0);
        let normal = m.normal_texture.as_ref().expect("a normalTexture");
        assert_eq!(normal.texcoord, 0);
        match (&normal.image, path) {
            (ImageSource::Path(file), "plane.gltf") => assert_eq!(file, &repo("assets/plane/plane-normal.png")),
            (ImageSource::Bytes { mime_type, origin, .. }, _) if path != "plane.gltf" => {
                assert_eq!(mime_type.as_deref(), Some("image/png"), "{path}");
                assert!(origin.starts_with("image 0 of ") && origin.ends_with(path), "{origin}");
            }
            (other, _) => panic!("{path}: {other:?}"),
        }
        images.push(
            load_image(&normal.image, &repo("assets/plane").join(path), Role::NormalMap, &Limits::default()).unwrap(),
        );
    }
    assert_eq!((images[0].width, images[0].height), (128, 128));
    assert_eq!(images[1], images[0]);
    assert_eq!(images[2], images[0]);
}

#[test]
fn obj_uvs_are_flipped_to_the_top_left_origin_and_its_tangents_generated() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("quad.obj");
    // The image upright on the quad: OBJ's v = 0 at the bottom edge (y = 0).
    let obj = "o quad\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nvt 0.25 0.75\nvn 0 0 2\n\
               f 1/1/1 2/2/1 3/3/1 4/4/1\n";
    std::fs::write(&path, obj).unwrap();
    let loaded = load(&path);
    assert_eq!(loaded.primitives[0].name, "object \"quad\"");
    assert_eq!(
        (loaded.primitives[0].normals, loaded.primitives[0].tangents),
        (Provenance::File, Provenance::Generated)
    );
    let mesh = &loaded.mesh;
    assert_eq!(mesh.indices.len(), 6, "the quad is triangulated");
    for v in &mesh.vertices {
        // (s, t) = (u, 1 − v): the top-left corner (0, 1, 0) has (0, 0).
        assert_eq!(v.st, [v.position[0], 1.0 - v.position[1]], "{v:?}");
        assert_eq!(v.normal, [0.0, 0.0, 1.0], "normalized");
        // s runs along +x; t runs down the image, −y = w·cross(+z, +x) = w·(+y): w = −1.
        assert_eq!(v.tangent, [1.0, 0.0, 0.0, -1.0]);
    }
    let file = load_error(&path, &MeshOptions { tangents: TangentMode::File, ..Default::default() });
    assert!(
        file.ends_with(
            "object \"quad\" has no tangents, and tangents = \"file\" requires them (\"auto\" generates them)"
        ),
        "{file}"
    );
}

#[test]
fn the_tiles_as_gltf_and_as_obj_are_one_mesh_and_supplied_tangents_equal_generated_ones() {
    let gltf = load(&repo("assets/tiles/tiles.gltf"));
    let obj = load(&repo("assets/tiles/tiles.obj"));
    assert_eq!(gltf.primitives[0].tangents, Provenance::File);
    assert_eq!(obj.primitives[0].tangents, Provenance::Generated);
    // 4 tiles of 3×3 vertices, 8 triangles each.
    assert_eq!((gltf.mesh.vertices.len(), gltf.mesh.indices.len()), (36, 96));
    assert_eq!(obj.mesh, gltf.mesh, "the OBJ (tangents generated) is the glTF (tangents supplied), bit for bit");
    let generated = load_with(
        &repo("assets/tiles/tiles.gltf"),
        &MeshOptions { tangents: TangentMode::Mikktspace, ..Default::default() },
    );
    assert_eq!(generated.primitives[0].tangents, Provenance::Generated);
    assert_eq!(generated.mesh, gltf.mesh);
}

#[test]
fn u8_u16_and_u32_indices_load_the_same_mesh() {
    let dir = tempfile::tempdir().unwrap();
    let plane = load(&repo("assets/plane/plane.glb")).mesh;
    let meshes: Vec<Mesh> = [IndexType::U8, IndexType::U16, IndexType::U32]
        .iter()
        .map(|&indices| {
            let name = format!("{indices:?}");
            let asset =
                GltfAsset { name: &name, mesh: &plane, tangents: true, indices, normal_map: None, base_color: None };
            let paths = write_files(dir.path(), &gltf_files(&asset, Layout::Embedded).unwrap()).unwrap();
            load(&paths[0]).mesh
        })
        .collect();
    assert_eq!(meshes[0], plane);
    assert_eq!(meshes[1], plane);
    assert_eq!(meshes[2], plane);
}

/// A square of four vertices, `(0,0) (1,0) (0,1) (1,1)`, with `indices` drawn in `mode`.
fn square(mode: u32, indices: &[u32]) -> Mesh {
    let dir = tempfile::tempdir().unwrap();
    let v = |x: f32, y: f32| Vertex {
        position: [x, y, 0.0],
        normal: [0.0, 0.0, 1.0],
        tangent: [1.0, 0.0, 0.0, -1.0],
        st: [x, 1.0 - y],
    };
    let mesh = Mesh { vertices: vec![v(0.0, 0.0), v(1.0, 0.0), v(0.0, 1.0), v(1.0, 1.0)], indices: indices.to_vec() };
    let mut parts = Parts::of(&mesh, IndexType::U16);
    parts.primitive()["mode"] = json!(mode);
    load(&parts.write(dir.path())).mesh
}

/// The triangles as lists of corner positions (x, y).
fn triangles(mesh: &Mesh) -> Vec<[[f32; 2]; 3]> {
    mesh.indices
        .chunks_exact(3)
        .map(|t| {
            [0, 1, 2].map(|k| {
                let p = mesh.vertices[t[k] as usize].position;
                [p[0], p[1]]
            })
        })
        .collect()
}

#[test]
fn strips_and_fans_are_the_triangles_gltf_defines() {
    // A strip 0 1 2 3: (0, 1, 2) and, odd, (1, 3, 2).
    let strip = square(5, &[0, 1, 2, 3]);
    assert_eq!(triangles(&strip), [[[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]], [[1.0, 0.0], [1.0, 1.0], [0.0, 1.0]]]);
    // A fan 0 1 3 2: (1, 3, 0) and (3, 2, 0).
    let fan = square(6, &[0, 1, 3, 2]);
    assert_eq!(triangles(&fan), [[[1.0, 0.0], [1.0, 1.0], [0.0, 0.0]], [[1.0, 1.0], [0.0, 1.0], [0.0, 0.0]]]);
    assert!(counter_clockwise(&strip) && counter_clockwise(&fan));
    // The same square as a list.
    let list = square(4, &[0, 1, 2, 1, 3, 2]);
    assert_eq!(triangles(&list), triangles(&strip));
}

#[test]
fn points_and_lines_are_left_out_and_a_file_of_only_lines_has_no_triangles() {
    let dir = tempfile::tempdir().unwrap();
    let mut parts = Parts::quad();
    let lines = parts.primitive().clone();
    parts.json["meshes"][0]["primitives"].as_array_mut().unwrap().push(lines);
    parts.json["meshes"][0]["primitives"][1]["mode"] = json!(1);
    let loaded = load(&parts.write(dir.path()));
    assert_eq!(loaded.primitives.len(), 1, "the LINES primitive is left out");
    assert_eq!(loaded.mesh, load(&Parts::quad().write(tempfile::tempdir().unwrap().path())).mesh);
    parts.json["meshes"][0]["primitives"][0]["mode"] = json!(0);
    let e = load_error(&parts.write(dir.path()), &MeshOptions::default());
    assert!(e.ends_with("quad.gltf: no triangles to draw"), "{e}");
}

#[test]
fn a_mirroring_node_flips_handedness_keeps_winding_and_matches_mikktspace_on_the_mirrored_mesh() {
    let dir = tempfile::tempdir().unwrap();
    let mut parts = Parts::quad();
    parts.json["nodes"] = json!([
        { "mesh": 0, "name": "quad" },
        { "mesh": 0, "name": "mirror", "translation": [3.0, 0.0, 0.0], "scale": [-1.0, 1.0, 1.0] },
    ]);
    parts.json["scenes"] = json!([{ "nodes": [0, 1] }]);
    let loaded = load(&parts.write(dir.path()));
    assert_eq!(loaded.primitives.len(), 2);
    assert_eq!(loaded.primitives[1].name, "mesh 0 \"quad\" primitive 0 (node 1 \"mirror\")");
    assert!(counter_clockwise(&loaded.mesh));
    let mesh = &loaded.mesh;
    let corners = |range: std::ops::Range<usize>| -> Vec<Vertex> {
        mesh.indices[3 * range.start..3 * range.end].iter().map(|&i| mesh.vertices[i as usize]).collect()
    };
    let (plain, mirrored) =
        (corners(loaded.primitives[0].triangles.clone()), corners(loaded.primitives[1].triangles.clone()));
    assert!(plain.iter().all(|v| v.tangent == [1.0, 0.0, 0.0, -1.0]));
    // Mirrored in x: s now runs along −x, the normal stays +z, t still runs down
    // (−y): −y = w·cross(+z, −x) = w·(−y), so w = +1.
    assert!(
        mirrored.iter().all(|v| v.tangent == [-1.0, 0.0, 0.0, 1.0] && v.normal == [0.0, 0.0, 1.0]),
        "{:?}",
        mirrored[0]
    );
    assert!(mirrored.iter().all(|v| (3.0 - 1.0..=3.0).contains(&v.position[0])));
    // MikkTSpace run on the mirrored corners as they are in the model gives the same.
    let mut c = bumpmap::asset::geometry::Corners::from_mesh(&Mesh {
        vertices: mirrored.clone(),
        indices: (0..mirrored.len() as u32).collect(),
    });
    c.tangents = None;
    let again = from_corners(c, "mirrored", TangentMode::Mikktspace).unwrap();
    assert!(again.mesh.vertices.iter().all(|v| v.tangent == [-1.0, 0.0, 0.0, 1.0]));
}

#[test]
fn scenes_and_nodes_are_chosen_by_index_or_name_with_the_transform_from_the_root() {
    let dir = tempfile::tempdir().unwrap();
    let mut parts = Parts::quad();
    parts.json["nodes"] = json!([
        { "mesh": 0, "name": "plain" },
        { "name": "parent", "translation": [10.0, 0.0, 0.0], "children": [2] },
        { "mesh": 0, "name": "child", "translation": [0.0, 5.0, 0.0] },
    ]);
    parts.json["scenes"] = json!([{ "name": "A", "nodes": [0] }, { "name": "B", "nodes": [1] }]);
    parts.json["scene"] = json!(0);
    let path = parts.write(dir.path());
    let min_x = |m: &Mesh| m.vertices.iter().map(|v| v.position[0]).fold(f32::INFINITY, f32::min);
    let min_y = |m: &Mesh| m.vertices.iter().map(|v| v.position[1]).fold(f32::INFINITY, f32::min);
    assert_eq!(min_x(&load(&path).mesh), 0.0, "the default scene");
    let b = load_with(&path, &MeshOptions { scene: Some(Pick::Name("B".into())), ..Default::default() });
    assert_eq!((min_x(&b.mesh), min_y(&b.mesh)), (10.0, 5.0), "scene B: the child under its parent");
    let child = load_with(&path, &MeshOptions { node: Some(Pick::Index(2)), ..Default::default() });
    assert_eq!(child.mesh, b.mesh, "node 2 alone, under its parent's transform");
    let by_name = load_with(&path, &MeshOptions { node: Some(Pick::Name("child".into())), ..Default::default() });
    assert_eq!(by_name.mesh, b.mesh);
    let e = load_error(&path, &MeshOptions { scene: Some(Pick::Name("C".into())), ..Default::default() });
    assert!(e.ends_with("quad.gltf: there is no scene named \"C\" (the file has \"A\", \"B\")"), "{e}");
    let e = load_error(&path, &MeshOptions { node: Some(Pick::Index(7)), ..Default::default() });
    assert!(e.ends_with("quad.gltf: there is no node 7 (the file has 3)"), "{e}");
}

#[test]
fn missing_normals_are_generated_and_missing_texture_coordinates_reported() {
    let dir = tempfile::tempdir().unwrap();
    let mut parts = Parts::quad();
    let attributes = parts.primitive()["attributes"].as_object_mut().unwrap();
    attributes.remove("NORMAL");
    attributes.remove("TEXCOORD_0");
    attributes.remove("TANGENT");
    let loaded = load(&parts.write(dir.path()));
    let p = &loaded.primitives[0];
    assert_eq!((p.normals, p.tangents, p.has_st), (Provenance::Generated, Provenance::Generated, false));
    assert!(!loaded.has_st());
    assert!(loaded.mesh.vertices.iter().all(|v| v.normal == [0.0, 0.0, 1.0] && v.st == [0.0, 0.0]));
    // Without (s, t) every triangle is degenerate in UV: MikkTSpace's fallback.
    assert!(loaded.mesh.vertices.iter().all(|v| v.tangent == [1.0, 0.0, 0.0, -1.0]));
    // TEXCOORD_1 asked for where there is none: reported the same way.
    let other = load_with(&Parts::quad().write(dir.path()), &MeshOptions { texcoord: 1, ..Default::default() });
    assert!(!other.has_st());
}

#[test]
fn the_material_gives_the_normal_map_with_its_scale_and_the_base_colour() {
    let dir = tempfile::tempdir().unwrap();
    let mut parts = Parts::quad();
    parts.json["materials"][0]["pbrMetallicRoughness"]["baseColorTexture"] = json!({ "index": 0, "texCoord": 1 });
    parts.json["materials"][0]["pbrMetallicRoughness"]["baseColorFactor"] = json!([0.5, 0.25, 1.0, 1.0]);
    parts.json["materials"][0]["doubleSided"] = json!(true);
    let path = parts.write(dir.path());
    let loaded = load(&path);
    let m = loaded.shared_material().unwrap();
    assert_eq!((m.index, m.normal_scale, m.double_sided), (Some(0), 0.5, true));
    assert_eq!(m.normal_texture.as_ref().unwrap().image, ImageSource::Path(dir.path().join("quad.png")));
    let base = m.base_color_texture.as_ref().unwrap();
    assert_eq!((base.texcoord, &base.image), (1, &ImageSource::Path(dir.path().join("quad.png"))));
    assert_eq!(m.base_color_factor, [0.5, 0.25, 1.0, 1.0]);
    // The writer's sampler is `{}`: repeat, filters left to the viewer.
    let unspecified = TextureSampler { wrap_s: Wrap::Repeat, wrap_t: Wrap::Repeat, mag_filter: None, min_filter: None };
    assert_eq!(base.sampler, unspecified);
    // NEAREST, LINEAR_MIPMAP_LINEAR, MIRRORED_REPEAT, CLAMP_TO_EDGE.
    parts.json["samplers"] = json!([{ "magFilter": 9728, "minFilter": 9987, "wrapS": 33648, "wrapT": 33071 }]);
    let loaded = load(&parts.write(dir.path()));
    let sampler = loaded.shared_material().unwrap().normal_texture.as_ref().unwrap().sampler;
    assert_eq!(
        sampler,
        TextureSampler {
            wrap_s: Wrap::MirroredRepeat,
            wrap_t: Wrap::ClampToEdge,
            mag_filter: Some(Filter::Nearest),
            min_filter: Some((Filter::Linear, Some(MipmapMode::Linear))),
        }
    );
    // A percent-encoded image name is decoded.
    std::fs::write(dir.path().join("a b.png"), &parts.png).unwrap();
    parts.json["images"][0]["uri"] = json!("a%20b.png");
    let loaded = load(&parts.write(dir.path()));
    let image = &loaded.shared_material().unwrap().normal_texture.as_ref().unwrap().image;
    assert_eq!(image, &ImageSource::Path(dir.path().join("a b.png")));
}

#[test]
fn the_shipped_assets_load_with_their_tangents_and_maps() {
    for (path, vertices, indices) in [
        ("assets/plane/plane.gltf", 25, 96),
        ("assets/tiles/tiles.gltf", 36, 96),
        ("assets/mirrored/mirrored.glb", 72, 192),
        // 49 × 25 grid vertices, 48 × 24 × 2 triangles.
        ("assets/torus/torus.glb", 49 * 25, 6912),
    ] {
        let loaded = load(&repo(path));
        assert_eq!((loaded.mesh.vertices.len(), loaded.mesh.indices.len()), (vertices, indices), "{path}");
        assert!(loaded.has_st(), "{path}");
        assert!(
            loaded.primitives.iter().all(|p| p.tangents == Provenance::File && p.normals == Provenance::File),
            "{path}"
        );
        let map = loaded.shared_material().and_then(|m| m.normal_texture.clone()).expect(path);
        let texture = load_image(&map.image, &repo(path), Role::NormalMap, &Limits::default()).unwrap();
        assert!(texture.width >= 128 && texture.height >= 128, "{path}");
        assert!(counter_clockwise(&loaded.mesh), "{path}");
    }
}
