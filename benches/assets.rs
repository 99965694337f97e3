//! `cargo bench --bench assets`: the asset layer's speed on this machine.
//! - the BVH over a 100k-triangle torus, built, then 512×512 primary rays (rayon, all
//!   cores): the CPU reference of a mesh asset must do both in ≤ 1 s on 2 cores;
//! - the CPU reference of that torus, normal-mapped (a 1024² map, trilinear), at
//!   512×512: the BVH built, then every pixel traced, interpolated, sampled and lit
//!   (`reference::render_mesh`);
//! - MikkTSpace on those 100k triangles;
//! - loading a 1M-triangle `.glb` (positions, normals, UVs, tangents).
//!
//! Each figure is the fastest of 3 runs. `cargo test --benches` runs it small.

use bumpmap::asset::bvh::Bvh;
use bumpmap::asset::geometry::Corners;
use bumpmap::asset::write::{gltf_files, write_files, GltfAsset, IndexType, Layout};
use bumpmap::asset::{load_mesh, MeshOptions};
use bumpmap::math::camera::PixelCamera;
use bumpmap::math::mesh::Mesh;
use bumpmap::scene::{Camera, MeshSpec, Projection};
use glam::DVec3;
use rayon::prelude::*;
use std::time::{Duration, Instant};

fn fastest<T>(runs: usize, mut f: impl FnMut() -> T) -> (Duration, T) {
    let mut best = None;
    let mut out = None;
    for _ in 0..runs {
        let start = Instant::now();
        let value = f();
        let took = start.elapsed();
        if best.is_none_or(|b| took < b) {
            best = Some(took);
        }
        out = Some(value);
    }
    (best.expect("one run"), out.expect("one run"))
}

fn torus(triangles_over_2: [u32; 2]) -> Mesh {
    Mesh::build(&MeshSpec::Torus { major_radius: 1.0, minor_radius: 0.4, segments: triangles_over_2 })
        .expect("analytic")
}

fn main() {
    let quick = !std::env::args().any(|a| a == "--bench");
    let (segments, size, big) = if quick { ([25, 20], 64, [50, 40]) } else { ([250, 200], 512, [1000, 500]) };
    let mesh = torus(segments);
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
    let (build, bvh) = fastest(3, || Bvh::build(&mesh).unwrap());
    let (trace, hits) = fastest(3, || {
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
        "BVH: {triangles} triangles built in {:.1} ms; {size}×{size} primary rays in {:.1} ms ({:.0}% hit), {} threads; total {:.1} ms",
        build.as_secs_f64() * 1e3,
        trace.as_secs_f64() * 1e3,
        100.0 * hits as f64 / (size * size) as f64,
        rayon::current_num_threads(),
        (build + trace).as_secs_f64() * 1e3
    );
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
    let (reference, image) = fastest(3, || {
        let bvh = Bvh::build(&mesh).unwrap();
        let tracer = bumpmap::reference::MeshTracer::new(&scene, &mesh, &bvh, &assets).unwrap();
        bumpmap::reference::render_traced(&tracer, &scene, 1).unwrap()
    });
    println!(
        "reference: {triangles} triangles, a {map_side}² map, {size}×{size} ({} pixels covered) in {:.1} ms (BVH included), \
         {} threads",
        image.covered_count,
        reference.as_secs_f64() * 1e3,
        rayon::current_num_threads(),
    );
    let corners = || {
        let mut c = Corners::from_mesh(&mesh);
        c.tangents = None;
        c
    };
    let (mikk, _) = fastest(3, || {
        bumpmap::asset::tangents::mikktspace_tangents(
            &corners().positions,
            corners().normals.as_ref().unwrap(),
            corners().st.as_ref().unwrap(),
        )
    });
    println!("MikkTSpace: {triangles} triangles in {:.1} ms", mikk.as_secs_f64() * 1e3);

    let big = torus(big);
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
    let (load, loaded) = fastest(3, || load_mesh(&path, &MeshOptions::default()).unwrap());
    println!(
        "glTF load: {} triangles, {} vertices ({:.1} MB .glb) in {:.1} ms",
        loaded.mesh.indices.len() / 3,
        loaded.mesh.vertices.len(),
        std::fs::metadata(&path).unwrap().len() as f64 / 1e6,
        load.as_secs_f64() * 1e3
    );
}
