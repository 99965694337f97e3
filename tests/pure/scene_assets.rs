//! Scene keys that name files: `[mesh] shape = "obj" | "gltf"` with `path`, the
//! normal and height maps of `[bump]`, `shading.color_image`. Paths are relative to
//! the scene file; the identity folds in every named file's bytes.

use bumpmap::asset::normal_map::{Channels, Green, NormalEncoding};
use bumpmap::asset::sampler::{Filter, Wrap};
use bumpmap::asset::{Pick, TangentMode};
use bumpmap::scene::grid::{Axis, Grid};
use bumpmap::scene::*;
use std::path::{Path, PathBuf};

/// The shipped plane assets copied into a temporary folder as `assets/plane/`, with
/// a scene folder `scenes/` beside it: (temporary folder, its root).
fn project() -> (tempfile::TempDir, PathBuf) {
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path().to_path_buf();
    std::fs::create_dir_all(root.join("assets/plane")).unwrap();
    std::fs::create_dir_all(root.join("scenes")).unwrap();
    for entry in std::fs::read_dir("assets/plane").unwrap() {
        let path = entry.unwrap().path();
        std::fs::copy(&path, root.join("assets/plane").join(path.file_name().unwrap())).unwrap();
    }
    (dir, root)
}

const PLANE_GLTF: &str = r#"
[mesh]
shape = "gltf"
path = "../assets/plane/plane.gltf"
[bump]
pattern = "normal-map"
[shading]
model = "ads"
"#;

fn write_scene(root: &Path, text: &str) -> PathBuf {
    let path = root.join("scenes/asset.toml");
    std::fs::write(&path, text).unwrap();
    path
}

fn load(path: &Path, set: &[&str]) -> Result<Scene, SceneError> {
    Scene::load(path, &set.iter().map(|s| s.to_string()).collect::<Vec<_>>())
}

#[test]
fn a_mesh_path_is_relative_to_the_scene_file_and_prints_as_written() {
    let (_dir, root) = project();
    let path = write_scene(&root, PLANE_GLTF);
    let scene = load(&path, &[]).unwrap();
    let MeshSpec::File(file) = &scene.mesh else { panic!("{:?}", scene.mesh) };
    assert_eq!(file.format, MeshFormat::Gltf);
    assert_eq!(file.path.written, "../assets/plane/plane.gltf");
    assert_eq!(file.path.resolved, root.join("scenes/../assets/plane/plane.gltf"));
    assert_eq!(
        (file.scene.clone(), file.node.clone(), file.texcoord, file.tangents),
        (None, None, 0, TangentMode::Auto)
    );
    let BumpPattern::NormalMap(map) = &scene.bump else { panic!("{:?}", scene.bump) };
    assert_eq!(map.image, None, "the material's normalTexture");
    assert_eq!(map.encoding, NormalEncoding { scale: 1.0, green: Green::Up, channels: Channels::Xyz });
    assert_eq!(map.sampling, Sampling { filter: Filter::Linear, wrap: Wrap::Repeat, mipmaps: true });
    let text = scene.to_toml();
    assert!(
        text.contains(
            "[mesh]\nshape = \"gltf\"\npath = \"../assets/plane/plane.gltf\"\ntexcoord = 0\ntangents = \"auto\"\n"
        ),
        "{text}"
    );
    assert!(
        text.contains(
            "[bump]\npattern = \"normal-map\"\nscale = 1.0\ngreen = \"up\"\nchannels = \"xyz\"\nfilter = \"linear\"\n\
             wrap = \"repeat\"\nmipmaps = true\n"
        ),
        "{text}"
    );
    // The printed scene, read from the same place, is the same scene.
    let back = Scene::parse(&text, &path.display().to_string(), &[]).unwrap();
    assert_eq!(Scene { origins: Default::default(), ..back }, Scene { origins: Default::default(), ..scene.clone() });
    // An override's path is relative to the scene file too.
    let obj = load(&path, &["mesh.shape=obj", "mesh.path=../assets/plane/plane.obj"]).unwrap();
    let MeshSpec::File(file) = &obj.mesh else { panic!() };
    assert_eq!(
        (file.format, file.path.resolved.clone()),
        (MeshFormat::Obj, root.join("scenes/../assets/plane/plane.obj"))
    );
}

#[test]
fn every_asset_key_is_read_with_its_values() {
    let (_dir, root) = project();
    let text = r#"
[mesh]
shape = "gltf"
path = "../assets/plane/plane.glb"
node = "plane"
texcoord = 1
tangents = "mikktspace"
[bump]
pattern = "normal-map"
image = "../assets/plane/plane-normal.png"
scale = 0.5
green = "down"
channels = "xy"
filter = "nearest"
wrap = "clamp"
mipmaps = false
[shading]
model = "ads"
color_image = "../assets/plane/plane-normal.png"
"#;
    let path = write_scene(&root, text);
    let scene = load(&path, &[]).unwrap();
    let MeshSpec::File(file) = &scene.mesh else { panic!() };
    assert_eq!(
        (file.node.clone(), file.texcoord, file.tangents),
        (Some(Pick::Name("plane".into())), 1, TangentMode::Mikktspace)
    );
    let BumpPattern::NormalMap(map) = &scene.bump else { panic!() };
    assert_eq!(map.image.as_ref().unwrap().written, "../assets/plane/plane-normal.png");
    assert_eq!(map.encoding, NormalEncoding { scale: 0.5, green: Green::Down, channels: Channels::Xy });
    assert_eq!(map.sampling, Sampling { filter: Filter::Nearest, wrap: Wrap::ClampToEdge, mipmaps: false });
    assert_eq!(
        scene.shading.color_image.as_ref().unwrap().resolved,
        root.join("scenes/../assets/plane/plane-normal.png")
    );
    let back = Scene::parse(&scene.to_toml(), &path.display().to_string(), &[]).unwrap();
    assert_eq!(back.to_toml(), scene.to_toml());
    assert_eq!((back.mesh, back.bump, back.shading), (scene.mesh.clone(), scene.bump.clone(), scene.shading.clone()));
    // A scene by index.
    let by_index = load(&path, &["mesh.node=0"]).unwrap();
    let MeshSpec::File(file) = &by_index.mesh else { panic!() };
    assert_eq!(file.node, Some(Pick::Index(0)));
}

#[test]
fn a_height_map_takes_an_image_and_an_amplitude_in_texel_widths() {
    let (_dir, root) = project();
    let mut grey = Vec::new();
    let mut encoder = png::Encoder::new(&mut grey, 2, 2);
    encoder.set_color(png::ColorType::Grayscale);
    encoder.write_header().unwrap().write_image_data(&[0, 64, 128, 255]).unwrap();
    std::fs::write(root.join("assets/plane/height.png"), grey).unwrap();
    let text = "[mesh]\nshape = \"plane\"\n[bump]\npattern = \"height-map\"\nimage = \"../assets/plane/height.png\"\n\
                amplitude = 2.5\n[shading]\nmodel = \"ads\"\n";
    let scene = load(&write_scene(&root, text), &[]).unwrap();
    let BumpPattern::HeightMap(map) = &scene.bump else { panic!() };
    assert_eq!((map.amplitude, map.sampling), (2.5, Sampling::default()));
    let e = load(&write_scene(&root, &text.replace("image = \"../assets/plane/height.png\"\n", "")), &[])
        .unwrap_err()
        .to_string();
    assert!(
        e.ends_with("asset.toml: missing key bump.image: a PNG file path (relative to the scene file), as a string"),
        "{e}"
    );
}

#[test]
fn a_file_that_cannot_be_read_is_an_error_of_its_key_with_the_line_and_the_file() {
    let (_dir, root) = project();
    let path = write_scene(&root, &PLANE_GLTF.replace("plane.gltf", "gone.gltf"));
    let e = load(&path, &[]).unwrap_err().to_string();
    let file = root.join("scenes/../assets/plane/gone.gltf");
    let expected = format!(
        "{}:4: mesh.path = \"../assets/plane/gone.gltf\": {}: cannot read: No such file or directory (os error 2)",
        path.display(),
        file.display()
    );
    assert_eq!(e, expected);
    // A .gltf whose .bin is gone names the .bin.
    std::fs::remove_file(root.join("assets/plane/plane.bin")).unwrap();
    let e = load(&write_scene(&root, PLANE_GLTF), &[]).unwrap_err().to_string();
    assert!(e.contains(":4: mesh.path = \"../assets/plane/plane.gltf\": "), "{e}");
    assert!(e.contains("plane/plane.bin: cannot read: "), "{e}");
    // Through --set: the argument is named.
    let path = write_scene(&root, &PLANE_GLTF.replace("plane.gltf", "plane.glb"));
    let e = load(&path, &["bump.image=missing.png"]).unwrap_err().to_string();
    assert!(e.starts_with("--set bump.image=missing.png: bump.image = \"missing.png\": "), "{e}");
    assert!(e.contains("scenes/missing.png: cannot read: "), "{e}");
}

#[test]
fn a_path_of_another_format_an_empty_path_and_both_scene_and_node_are_refused_by_name() {
    let (_dir, root) = project();
    let path = write_scene(&root, PLANE_GLTF);
    let cases: [(&[&str], &str); 6] = [
        (
            &["mesh.path=../assets/plane/plane.obj"],
            "mesh.path = \"../assets/plane/plane.obj\": a mesh of shape = \"gltf\" is a file ending in .gltf or .glb \
             (set mesh.shape to the file's format)",
        ),
        (
            &["mesh.shape=obj"],
            "mesh.path = \"../assets/plane/plane.gltf\": a mesh of shape = \"obj\" is a file ending in .obj",
        ),
        (&["mesh.path=\"\""], "mesh.path = \"\": expected a file path (relative to the scene file), as a string"),
        (&["mesh.path=3"], "mesh.path = 3: expected a file path (relative to the scene file), as a string"),
        (
            &["mesh.scene=0", "mesh.node=1"],
            "mesh.node = 1: give mesh.scene or mesh.node, not both (a node is drawn instead of a scene)",
        ),
        (&["mesh.texcoord=32"], "mesh.texcoord = 32 is out of range: must be in 0..=31"),
    ];
    for (set, expected) in cases {
        let e = load(&path, set).unwrap_err().to_string();
        assert!(e.contains(expected), "{set:?}: {e}");
    }
    let e = load(&path, &["mesh.scene=-1"]).unwrap_err().to_string();
    assert!(e.ends_with("mesh.scene = -1: expected a glTF scene: its index (0, 1, …) or its name as a string"), "{e}");
    // A key of the other file format.
    let e = load(&path, &["mesh.shape=obj", "mesh.path=../assets/plane/plane.obj", "mesh.texcoord=1"])
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("mesh.texcoord does not apply when shape = \"obj\"; [mesh] then takes shape, path, tangents"),
        "{e}"
    );
}

#[test]
fn the_identity_folds_in_every_named_file_so_an_edited_texture_changes_it() {
    let (_dir, root) = project();
    let path = write_scene(&root, PLANE_GLTF);
    let before = load(&path, &[]).unwrap();
    let id = SceneIdentity::of(&before);
    let named: Vec<&str> = id.files.iter().map(|f| f.path.as_str()).collect();
    assert_eq!(named, ["../assets/plane/plane.gltf", "../assets/plane/plane.bin", "../assets/plane/plane-normal.png"]);
    assert_ne!(id.digest(), id.toml, "named files are folded in");
    // Edit one byte of the normal map's pixel data (its last IDAT byte before the CRC).
    let png = root.join("assets/plane/plane-normal.png");
    let mut bytes = std::fs::read(&png).unwrap();
    let at = bytes.len() - 20;
    bytes[at] ^= 1;
    std::fs::write(&png, &bytes).unwrap();
    let after = load(&path, &[]).unwrap();
    assert_eq!(after.to_toml(), before.to_toml(), "the keys did not change");
    let changed = SceneIdentity::of(&after);
    assert_eq!(changed.toml, id.toml);
    assert_ne!(changed.hex(), id.hex(), "the texture did");
    assert_eq!(changed.files[2].path, "../assets/plane/plane-normal.png");
    assert_ne!(changed.files[2].sha256, id.files[2].sha256);
    assert_eq!(changed.files[..2], id.files[..2]);
}

#[test]
fn a_grid_may_vary_the_mesh_path_each_relative_to_the_scene_file() {
    let (_dir, root) = project();
    let path = write_scene(&root, &PLANE_GLTF.replace("plane.gltf", "plane.glb"));
    let grid = Grid::new(vec![Axis::parse(
        "mesh.path=../assets/plane/plane.glb,../assets/plane/plane-embedded.gltf",
        "--vary mesh.path=…",
    )
    .unwrap()])
    .unwrap();
    let text = std::fs::read_to_string(&path).unwrap();
    let origin = path.display().to_string();
    let scenes: Vec<Scene> = (0..2).map(|n| grid.scene(&text, &origin, None, &[], n).unwrap()).collect();
    let resolved: Vec<PathBuf> = scenes
        .iter()
        .map(|s| match &s.mesh {
            MeshSpec::File(f) => f.path.resolved.clone(),
            other => panic!("{other:?}"),
        })
        .collect();
    assert_eq!(
        resolved,
        [root.join("scenes/../assets/plane/plane.glb"), root.join("scenes/../assets/plane/plane-embedded.gltf")]
    );
    assert_ne!(SceneIdentity::of(&scenes[0]).hex(), SceneIdentity::of(&scenes[1]).hex());
    // A render job re-reads the resolved scene, from its folder, for each point.
    let resolved = scenes[0].to_toml();
    let again = Scene::parse_relative(&resolved, "the resolved scene", &scenes[0].base, &[]).unwrap();
    assert_eq!(again.mesh, scenes[0].mesh);
    let other = Scene::parse_relative(
        &resolved,
        "the resolved scene",
        &scenes[0].base,
        &["mesh.path=../assets/plane/plane.gltf".into()],
    )
    .unwrap();
    let MeshSpec::File(file) = &other.mesh else { panic!() };
    assert_eq!(file.path.resolved, root.join("scenes/../assets/plane/plane.gltf"));
    assert_eq!(scenes[0].base, root.join("scenes"));
}

#[test]
fn the_recorded_scene_names_each_file_with_its_hash_and_reads_back_as_the_scene() {
    let (_dir, root) = project();
    let path = write_scene(&root, PLANE_GLTF);
    let scene = load(&path, &[]).unwrap();
    let text = bumpmap::scene::identity::recorded(&scene);
    let id = SceneIdentity::of(&scene);
    let files = bumpmap::scene::identity::recorded_files(&text);
    let expected: Vec<(String, String)> = id.files.iter().map(|f| (f.path.clone(), f.sha256.hex())).collect();
    assert_eq!(files, expected);
    assert!(text.ends_with(&format!("# file ../assets/plane/plane-normal.png sha256 {}\n", id.files[2].sha256)));
    let back = Scene::parse(&text, &path.display().to_string(), &[]).unwrap();
    assert_eq!(SceneIdentity::of(&back), id);
    // A scene that names no file records its TOML alone.
    let plain = Scene::default_scene();
    assert_eq!(bumpmap::scene::identity::recorded(&plain), plain.to_toml());
}
