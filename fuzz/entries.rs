//! The fuzzed entry points, one per target: each takes any bytes, runs them through
//! the parser or loader the program uses, and panics only where an invariant breaks
//! (an error is a fine answer to bad input; a panic, a hang or an allocation beyond
//! the limits is a finding). Shared by the fuzz targets (`fuzz/fuzz_targets/`) and
//! the main suite's replay of the corpora (`tests/pure/fuzz_corpora.rs`), so a
//! corpus file is checked by the very same code in both.

use bumpmap::asset::{self, texture, Limits, TangentMode};
use bumpmap::scene::Scene;
use std::path::{Path, PathBuf};

/// An entry point: any bytes in, a panic only where an invariant breaks.
pub type Entry = fn(&[u8]);

/// The targets, by name (the folders of `fuzz/corpus/`).
pub const TARGETS: [(&str, Entry); 8] = [
    ("scene", scene),
    ("job", job),
    ("suite_toml", suite_toml),
    ("png", png),
    ("obj", obj),
    ("gltf", gltf),
    ("texture", texture),
    ("serve", serve),
];

/// Small limits, so a file that asks for much is refused quickly, as the defaults
/// refuse a larger one.
fn limits() -> Limits {
    Limits {
        max_file_bytes: 1 << 20,
        max_vertices: 100_000,
        max_indices: 100_000,
        max_texture_side: 1024,
        max_texture_pixels: 1 << 18,
    }
}

/// A folder of this thread for the loaders that read files (in memory where
/// /dev/shm exists); [`remove_scratch`] removes it.
fn scratch() -> PathBuf {
    thread_local! {
        static DIR: PathBuf = {
            let shm = Path::new("/dev/shm");
            let base = if shm.is_dir() { shm.to_path_buf() } else { std::env::temp_dir() };
            let id = format!("{:?}", std::thread::current().id()).replace(|c: char| !c.is_ascii_digit(), "");
            base.join(format!("bumpmap-fuzz-{}-{id}", std::process::id()))
        };
    }
    let dir = DIR.with(PathBuf::clone);
    std::fs::create_dir_all(&dir).expect("a scratch folder");
    dir
}

/// Removes this thread's scratch folder (the replay tests' last step).
pub fn remove_scratch() {
    let _ = std::fs::remove_dir_all(scratch());
}

/// `name` in `folder`, written with `text` unless it is there.
fn beside(folder: &Path, name: &str, text: &str) {
    if !folder.join(name).exists() {
        std::fs::create_dir_all(folder).unwrap();
        std::fs::write(folder.join(name), text).unwrap();
    }
}

/// `data` written to `name` in the scratch folder.
fn file(name: &str, data: &[u8]) -> PathBuf {
    let path = scratch().join(name);
    std::fs::write(&path, data).expect("writing the scratch file");
    path
}

/// Text of the input: the parsers take UTF-8 (a file that is not is refused before
/// them, by `read_to_string`).
fn text(data: &[u8]) -> Option<&str> {
    std::str::from_utf8(data).ok()
}

/// A scene file, then `--set` overrides: the input's lines after a line `---`.
pub fn scene(data: &[u8]) {
    let Some(text) = text(data) else { return };
    let (scene_text, sets) = text.split_once("\n---\n").unwrap_or((text, ""));
    let overrides: Vec<String> = sets.lines().map(str::to_owned).collect();
    let Ok(scene) = Scene::parse(scene_text, "fuzz.toml", &overrides) else { return };
    // What parses writes back to what parses into the same scene.
    let written = scene.to_toml();
    let back = Scene::parse(&written, "written", &[]).unwrap_or_else(|e| panic!("{e}\n{written}"));
    assert_eq!(back.to_toml(), written, "to_toml is stable");
    let _ = bumpmap::scene::identity::recorded(&scene);
}

/// A job file, read as `bumpmap job` reads it (its scene files relative to the
/// scratch folder), then planned.
pub fn job(data: &[u8]) {
    let Some(text) = text(data) else { return };
    // The scene a job file may name, beside it.
    let folder = scratch().join("job");
    beside(&folder, "s.toml", bumpmap::scene::DEFAULT_SCENE_TOML);
    // A job naming a file outside its folder would read it: keep to the seeds' own.
    if text.contains("/dev/") || text.contains("..") {
        return;
    }
    let Ok(spec) = bumpmap::jobs::JobSpec::parse(text, &folder.join("job.toml"), None) else { return };
    let Ok(plan) = bumpmap::jobs::Plan::new(&spec) else { return };
    // Every image has a scene and a name; the shards of 3 cover the job.
    let len = plan.len();
    for i in [0, len / 2, len - 1] {
        let image = plan.image(i);
        let _ = plan.scene(&image);
        assert!(!plan.file_name(&image).is_empty());
    }
    let shards: u64 = (0..3).map(|index| bumpmap::jobs::Shard { index, count: 3 }.len(len)).sum();
    assert_eq!(shards, len);
}

/// A suite's `regress.toml`, with one scene `a.toml` in the suite.
pub fn suite_toml(data: &[u8]) {
    let root = scratch().join("suite");
    beside(&root, "a.toml", bumpmap::scene::DEFAULT_SCENE_TOML);
    std::fs::write(root.join(bumpmap::regress::tolerance::SUITE_FILE), data).unwrap();
    let _ = bumpmap::regress::Suite::load(&root);
}

/// A PNG as `diff` and `regress` read it: decoded (its record too), compared with
/// itself and with its inverse, read as a golden.
pub fn png(data: &[u8]) {
    let Ok(png) = bumpmap::png_io::decode_png(data) else {
        // The golden reader refuses the same file the same way.
        let path = file("golden.png", data);
        assert!(bumpmap::regress::golden::read_golden(&path).is_err());
        return;
    };
    let a = &png.image;
    let pixels = u64::from(a.width()) * u64::from(a.height());
    let mut inverse = a.clone();
    inverse.pixels_mut().for_each(|p| p.0 = p.0.map(|c| 255 - c));
    let options = bumpmap::diff::DiffOptions { window: Some(3), diff_image: true, ..Default::default() };
    let same = bumpmap::diff::diff(a, a, &options, None).expect("an image compares with itself");
    assert_eq!(same.mismatched, 0, "an image matches itself");
    let other = bumpmap::diff::diff(a, &inverse, &options, None).expect("two images of one size compare");
    assert!(other.mismatched <= pixels && other.total == pixels);
    assert!(other.window_max.unwrap_or(0) <= 9);
    let path = file("golden.png", data);
    let golden = bumpmap::regress::golden::read_golden(&path).expect("a PNG that decodes is a golden").unwrap();
    assert_eq!(&golden.image, a, "diff and regress read the same pixels");
}

fn mesh_options() -> asset::MeshOptions {
    asset::MeshOptions { tangents: TangentMode::Auto, texcoord: 0, scene: None, node: None, limits: limits() }
}

/// An OBJ file, loaded (welded, tangents made) as a scene's `mesh.path`.
pub fn obj(data: &[u8]) {
    let path = file("mesh.obj", data);
    if let Ok(mesh) = asset::load_obj(&path, &mesh_options()) {
        assert!(mesh.mesh.indices.iter().all(|&i| (i as usize) < mesh.mesh.vertices.len()));
    }
}

/// A glTF file (JSON or GLB), loaded as a scene's `mesh.path`.
pub fn gltf(data: &[u8]) {
    let path = file("mesh.gltf", data);
    if let Ok(mesh) = asset::load_gltf(&path, &mesh_options()) {
        assert!(mesh.mesh.indices.iter().all(|&i| (i as usize) < mesh.mesh.vertices.len()));
    }
}

/// A PNG as a normal map, a height map (then made normals) and a base colour.
pub fn texture(data: &[u8]) {
    let path = Path::new("fuzz.png");
    for role in [texture::Role::NormalMap, texture::Role::HeightMap, texture::Role::BaseColor] {
        let Ok(t) = texture::decode_png(data, path, role, &limits()) else { continue };
        assert!(u64::from(t.width) * u64::from(t.height) <= limits().max_texture_pixels);
        if role == texture::Role::HeightMap {
            let normals = asset::normal_map::height_to_normals(&t, 0.05, [Default::default(); 2]);
            assert_eq!((normals.width, normals.height), (t.width, t.height));
        }
    }
}

/// What `serve` reads from a request without a device: the `Host` and `Origin`
/// headers, a file name under its root, and a scene body with `set` parameters.
/// The input's lines: host, origin, file name, then the body.
pub fn serve(data: &[u8]) {
    let Some(text) = text(data) else { return };
    let mut lines = text.splitn(4, '\n');
    let (host, origin, name, body) = (
        lines.next().unwrap_or(""),
        lines.next().unwrap_or(""),
        lines.next().unwrap_or(""),
        lines.next().unwrap_or(""),
    );
    use bumpmap::serve::security::Hosts;
    for bound in ["127.0.0.1:8080", "0.0.0.0:8080", "[::1]:8080"] {
        let hosts = Hosts::new(bound.parse().unwrap());
        if hosts.accepts(host) {
            // Only with the port (`08080` is 8080: the fuzzer's first finding was
            // this check's, when it compared text).
            let port = host.rsplit_once(':').and_then(|(_, p)| p.parse::<u16>().ok());
            assert_eq!(port, Some(8080), "{bound} accepted {host:?}");
        }
        let _ = hosts.accepts_origin(origin);
    }
    let root_dir = scratch().join("root");
    beside(&root_dir.join("scenes"), "a.toml", bumpmap::scene::DEFAULT_SCENE_TOML);
    let root = bumpmap::serve::files::Root::new(&root_dir).unwrap();
    if let Ok(path) = root.resolve(name) {
        assert!(path.starts_with(root.path()), "{name:?} resolved outside the root: {}", path.display());
    }
    let (body, sets) = body.split_once("\n---\n").unwrap_or((body, ""));
    let sets: Vec<String> = sets.lines().map(str::to_owned).collect();
    let _ = Scene::parse(body, "request body", &sets);
}
