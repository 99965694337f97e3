//! `cargo bench --bench assets`: the asset layer's speed on this machine.
//! - the BVH over a 100k-triangle torus, built, then 512×512 primary rays (rayon, all
//!   cores): the CPU reference of a mesh asset must do both in ≤ 1 s on 2 cores;
//! - the CPU reference of that torus, normal-mapped (a 1024² map, trilinear), at
//!   512×512: the BVH built, then every pixel traced, interpolated, sampled and lit
//!   (`reference::render_mesh`);
//! - MikkTSpace on those 100k triangles;
//! - loading a 1M-triangle `.glb` (positions, normals, UVs, tangents);
//! - per frame at 1024², a 100k-triangle normal-mapped glTF plane (224×224 quads,
//!   the shipped 128² normal map) against the procedural plane of
//!   `scenes/fullframe.toml` (2 triangles) and the same ripple on a plane of as
//!   many triangles, in the same full-frame view, each shader and the flat-colour
//!   floor in wall and CPU time: each `bumpmap::bench::run` (as `bumpmap bench`),
//!   one after the other in one run.
//!
//! Each figure is the fastest of 3 runs, in wall time and in the CPU time of the
//! thread that ran it (what a single-threaded step costs, whatever else the machine
//! is doing; for the parallel steps the wall time is the figure). `cargo test
//! --benches` runs it small; `cargo bench --bench assets -- mikktspace load` runs
//! only the sections named (`bvh`, `reference`, `mikktspace`, `load`, `frame`).

use bumpmap::asset::bvh::Bvh;
use bumpmap::asset::geometry::Corners;
use bumpmap::asset::tangents::TangentMode;
use bumpmap::asset::write::{gltf_files, write_files, GltfAsset, IndexType, Layout};
use bumpmap::asset::{load_mesh, MeshOptions};
use bumpmap::math::camera::PixelCamera;
use bumpmap::math::mesh::{Mesh, Vertex};
use bumpmap::scene::{Camera, MeshSpec, Projection};
use glam::DVec3;
use rayon::prelude::*;
use std::time::{Duration, Instant};

/// The CPU time of the calling thread.
fn thread_cpu() -> Duration {
    // SAFETY: clock_gettime only writes the struct it is given.
    let t = unsafe {
        let mut t: libc::timespec = std::mem::zeroed();
        libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut t);
        t
    };
    Duration::new(t.tv_sec as u64, t.tv_nsec as u32)
}

/// Wall and this thread's CPU time of the fastest of `runs` runs of `f` (each the
/// minimum over the runs), and the last run's value.
struct Timed<T> {
    wall: Duration,
    cpu: Duration,
    value: T,
}

impl<T> Timed<T> {
    fn ms(&self) -> String {
        format!("{:.1} ms (thread CPU {:.1} ms)", self.wall.as_secs_f64() * 1e3, self.cpu.as_secs_f64() * 1e3)
    }
}

fn fastest<T>(runs: usize, mut f: impl FnMut() -> T) -> Timed<T> {
    let (mut wall, mut cpu, mut out) = (Duration::MAX, Duration::MAX, None);
    for _ in 0..runs {
        let (start, start_cpu) = (Instant::now(), thread_cpu());
        let value = f();
        wall = wall.min(start.elapsed());
        cpu = cpu.min(thread_cpu() - start_cpu);
        out = Some(value);
    }
    Timed { wall, cpu, value: out.expect("one run") }
}

fn torus(triangles_over_2: [u32; 2]) -> Mesh {
    Mesh::build(&MeshSpec::Torus { major_radius: 1.0, minor_radius: 0.4, segments: triangles_over_2 })
        .expect("analytic")
}

fn main() {
    let quick = !std::env::args().any(|a| a == "--bench");
    // Section names among the arguments (cargo passes `--bench` and the filters).
    let named: Vec<String> = std::env::args().skip(1).filter(|a| !a.starts_with('-')).collect();
    let run = |section: &str| named.is_empty() || named.iter().any(|n| n == section);
    let (segments, size, big) = if quick { ([25, 20], 64, [50, 40]) } else { ([250, 200], 512, [1000, 500]) };
    let mesh = torus(segments);
    if run("bvh") {
        bvh(&mesh, size);
    }
    if run("reference") {
        reference(&mesh, size, quick);
    }
    if run("mikktspace") {
        mikktspace(&mesh);
    }
    if run("load") {
        load(big);
    }
    if run("frame") {
        frame(quick);
    }
}

/// The BVH over `mesh`, built, then `size`² primary rays through it.
fn bvh(mesh: &Mesh, size: u32) {
    let triangles = mesh.indices.len() / 3;
    let camera = PixelCamera::new(
        &Camera { projection: Projection::Perspective { fov_y_deg: 40.0 }, near: 0.1, far: 10.0 },
        size,
        size,
    );
    // The torus tilted 60° about x, 4 units in front of the eye: rays go to model space.
    let model =
        glam::DMat4::from_translation(DVec3::new(0.0, 0.0, -4.0)) * glam::DMat4::from_rotation_x(60f64.to_radians());
    let to_model = model.inverse();
    let build = fastest(3, || Bvh::build(mesh).unwrap());
    let bvh = &build.value;
    let trace = fastest(3, || {
        (0..size)
            .into_par_iter()
            .map(|row| {
                (0..size)
                    .filter(|&col| {
                        let ray = camera.pixel_ray(col, row);
                        let ray = bumpmap::math::camera::Ray {
                            origin: to_model.transform_point3(ray.origin),
                            direction: to_model.transform_vector3(ray.direction),
                        };
                        bvh.intersect(&ray, 0.1, 10.0).is_some()
                    })
                    .count()
            })
            .sum::<usize>()
    });
    println!(
        "BVH: {triangles} triangles built in {}; {size}×{size} primary rays in {:.1} ms ({:.0}% hit), {} threads; total {:.1} ms",
        build.ms(),
        trace.wall.as_secs_f64() * 1e3,
        100.0 * trace.value as f64 / (size * size) as f64,
        rayon::current_num_threads(),
        (build.wall + trace.wall).as_secs_f64() * 1e3
    );
}

/// The CPU reference of `mesh` (the BVH's view), a map of Orange Book bumps on it.
fn reference(mesh: &Mesh, size: u32, quick: bool) {
    let triangles = mesh.indices.len() / 3;
    // The reference: the same torus and view, a 1024² map of Orange Book bumps.
    let scene = bumpmap::scene::Scene::parse(
        &format!(
            "width = {size}\nheight = {size}\n[camera]\nprojection = \"perspective\"\nfov_y_deg = 40.0\nnear = 0.1\n\
             far = 10.0\n[model]\ntranslate = [0.0, 0.0, -4.0]\nrotate_deg = [60.0, 0.0, 0.0]\n[mesh]\n\
             shape = \"torus\"\n[light]\nposition = [1.0, 2.0, 0.0]\n[bump]\npattern = \"none\"\n[shading]\nmodel = \"ads\"\n"
        ),
        "the bench's torus",
        &[],
    )
    .unwrap();
    let bumps = bumpmap::scene::BumpPattern::OrangeBook { density: 8.0, size: 0.15 };
    let encoding = bumpmap::asset::normal_map::NormalEncoding::default();
    let map_side = if quick { 64 } else { 1024 };
    let base = bumpmap::asset::texture::Texture::from_fn(map_side, map_side, |x, y| {
        let st = glam::DVec2::new((x as f64 + 0.5) / map_side as f64, (y as f64 + 0.5) / map_side as f64);
        let e = encoding.encode(bumpmap::math::bump::normal(&bumps, st.x, st.y)).as_vec3();
        [e.x, e.y, e.z, 1.0]
    });
    let assets = bumpmap::asset::cache::SceneAssets {
        mesh: None,
        normal_map: Some(bumpmap::asset::cache::NormalTexture {
            texture: std::sync::Arc::new(bumpmap::asset::cache::SampledTexture {
                origin: "the bench's map".into(),
                chain: bumpmap::asset::mipmap::MipChain::generate(base),
                sampling: Default::default(),
            }),
            encoding,
        }),
        base_color: None,
    };
    let reference = fastest(3, || {
        let bvh = Bvh::build(mesh).unwrap();
        let tracer = bumpmap::reference::MeshTracer::new(&scene, mesh, &bvh, &assets).unwrap();
        bumpmap::reference::render_traced(&tracer, &scene, 1).unwrap()
    });
    println!(
        "reference: {triangles} triangles, a {map_side}² map, {size}×{size} ({} pixels covered) in {:.1} ms (BVH included), \
         {} threads",
        reference.value.covered_count,
        reference.wall.as_secs_f64() * 1e3,
        rayon::current_num_threads(),
    );
}

/// MikkTSpace on `mesh`'s corners alone, and the loader's whole path for them
/// (tangents generated, then the corners welded: `asset::from_corners`).
fn mikktspace(mesh: &Mesh) {
    let triangles = mesh.indices.len() / 3;
    let mut corners = Corners::from_mesh(mesh);
    corners.tangents = None;
    let mikk = fastest(3, || {
        bumpmap::asset::tangents::mikktspace_tangents(
            &corners.positions,
            corners.normals.as_ref().unwrap(),
            corners.st.as_ref().unwrap(),
        )
    });
    println!("MikkTSpace: {triangles} triangles in {}", mikk.ms());
    // The loader's input is its own: each run gets a copy made before the clock starts.
    let mut copies = vec![corners.clone(); 3];
    let whole = fastest(3, || {
        let corners = copies.pop().expect("a copy per run");
        bumpmap::asset::from_corners(corners, "the bench's torus", TangentMode::Mikktspace).unwrap()
    });
    println!(
        "MikkTSpace and weld (the loader's path): {triangles} triangles, {} vertices in {}",
        whole.value.mesh.vertices.len(),
        whole.ms()
    );
    // The weld alone: the loader's last step, on these corners with their tangents.
    let tangents = &mikk.value;
    let vertices: Vec<Vertex> = (0..corners.positions.len())
        .map(|i| Vertex {
            position: corners.positions[i],
            normal: corners.normals.as_ref().unwrap()[i],
            tangent: tangents[i],
            st: corners.st.as_ref().unwrap()[i],
        })
        .collect();
    let weld = fastest(3, || bumpmap::asset::geometry::weld(&vertices));
    assert_eq!(weld.value, whole.value.mesh, "the weld alone makes the loader's mesh");
    println!("weld: {} corners to {} vertices in {}", vertices.len(), weld.value.vertices.len(), weld.ms());
}

/// Loading a `.glb` of a torus of `2·segments` triangles.
fn load(segments: [u32; 2]) {
    let big = torus(segments);
    let dir = tempfile::tempdir().unwrap();
    let asset = GltfAsset {
        name: "big",
        mesh: &big,
        tangents: true,
        indices: IndexType::U32,
        normal_map: None,
        base_color: None,
    };
    let path = write_files(dir.path(), &gltf_files(&asset, Layout::Binary).unwrap()).unwrap().remove(0);
    let load = fastest(3, || load_mesh(&path, &MeshOptions::default()).unwrap());
    println!(
        "glTF load: {} triangles, {} vertices ({:.1} MB .glb) in {}",
        load.value.mesh.indices.len() / 3,
        load.value.mesh.vertices.len(),
        std::fs::metadata(&path).unwrap().len() as f64 / 1e6,
        load.ms()
    );
}

/// Per frame: a 100k-triangle normal-mapped glTF plane against the procedural plane,
/// in `scenes/fullframe.toml`'s view, at 1024².
fn frame(quick: bool) {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let (size, frames, cells) = if quick { (64, 1, 8) } else { (1024, 30, 224) };
    let plane = Mesh::build(&MeshSpec::Plane { min: [-1.0; 2], max: [1.0; 2], subdivisions: cells }).expect("a plane");
    let png = std::fs::read(root.join("assets/plane/plane-normal.png")).unwrap();
    let asset = GltfAsset {
        name: "plane-100k",
        mesh: &plane,
        tangents: true,
        indices: IndexType::U32,
        normal_map: Some((bumpmap::asset::write::Image { file_name: "plane-normal.png", png: &png }, 1.0)),
        base_color: None,
    };
    let dir = tempfile::tempdir().unwrap();
    write_files(dir.path(), &gltf_files(&asset, Layout::Binary).unwrap()).unwrap();
    let procedural_text = std::fs::read_to_string(root.join("scenes/fullframe.toml")).unwrap();
    let mesh_text = procedural_text
        .replace(
            "shape = \"plane\"\nmin = [-1.0, -1.0]\nmax = [1.0, 1.0]\nsubdivisions = 1",
            "shape = \"gltf\"\npath = \"plane-100k.glb\"",
        )
        .replace(
            "pattern = \"ripple-radial\"\namplitude = 0.02\nperiod = 0.25\ncenter = [0.0, 0.0]",
            "pattern = \"normal-map\"",
        );
    assert_ne!(mesh_text, procedural_text, "scenes/fullframe.toml's mesh and bump as this bench expects them");
    std::fs::write(dir.path().join("mesh.toml"), &mesh_text).unwrap();
    let sized = |mut scene: bumpmap::scene::Scene| {
        (scene.width, scene.height) = (size, size);
        scene
    };
    let procedural = sized(bumpmap::scene::Scene::load(&root.join("scenes/fullframe.toml"), &[]).unwrap());
    let mesh = sized(bumpmap::scene::Scene::load(&dir.path().join("mesh.toml"), &[]).unwrap());
    let options = bumpmap::render::RendererOptions::default();
    let time = |scene| {
        bumpmap::bench::run(&options, scene, frames, &|| false)
            .unwrap_or_else(|e| panic!("{e}"))
            .expect("never asked to stop")
    };
    // The same ripple on a plane of as many triangles as the mesh: what the
    // triangles cost apart from the map.
    let grid = sized(
        bumpmap::scene::Scene::load(&root.join("scenes/fullframe.toml"), &[format!("mesh.subdivisions={cells}")])
            .unwrap(),
    );
    let (a, b, c) = (time(&procedural), time(&mesh), time(&grid));
    let row = |r: &bumpmap::bench::BenchReport, shader: &str| {
        r.rows
            .iter()
            .find(|row| row.shader == shader)
            .map_or((f64::NAN, f64::NAN), |row| (row.median_ms, row.median_cpu_ms))
    };
    let triangles = plane.indices.len() / 3;
    println!("per frame at {size}×{size} on {}, median ms, wall / CPU (lavapipe's threads included):", a.device);
    for shader in ["surface-local", "eye", "flat (floor)"] {
        let ((pw, pc), (mw, mc), (gw, gc)) = (row(&a, shader), row(&b, shader), row(&c, shader));
        println!(
            "  {shader}: procedural plane (2 triangles) {pw:.2} / {pc:.2}, normal-mapped glTF plane ({triangles} \
             triangles) {mw:.2} / {mc:.2}: {:.2}× / {:.2}×; procedural plane of {triangles} triangles {gw:.2} / {gc:.2}",
            mw / pw,
            mc / pc
        );
    }
}
