//! The BVH against brute force, and watertightness on shared edges and vertices.

use super::common::Rng;
use bumpmap::asset::bvh::{intersect_all, BadIndex, Bvh};
use bumpmap::math::camera::Ray;
use bumpmap::math::mesh::{Mesh, Vertex};
use bumpmap::scene::MeshSpec;
use glam::DVec3;

fn soup(rng: &mut Rng, n: usize) -> Mesh {
    let vertices = (0..3 * n)
        .map(|_| Vertex {
            position: rng.vec3().as_vec3().to_array(),
            normal: [0.0, 0.0, 1.0],
            tangent: [1.0, 0.0, 0.0, 1.0],
            st: [0.0; 2],
        })
        .collect();
    Mesh { vertices, indices: (0..3 * n as u32).collect() }
}

fn point(mesh: &Mesh, triangle: u32, b: DVec3) -> DVec3 {
    let tri = &mesh.indices[3 * triangle as usize..][..3];
    (0..3).map(|k| b[k] * DVec3::from_array(mesh.vertices[tri[k] as usize].position.map(f64::from))).sum()
}

#[test]
fn the_bvh_finds_the_same_nearest_hit_as_testing_every_triangle() {
    let mut rng = Rng::new(3);
    let torus = Mesh::build(&MeshSpec::Torus { major_radius: 0.6, minor_radius: 0.25, segments: [32, 16] }).unwrap();
    for mesh in [soup(&mut rng, 300), torus] {
        let bvh = Bvh::build(&mesh).unwrap();
        assert_eq!(bvh.len(), mesh.indices.len() / 3);
        let mut hits = 0;
        for _ in 0..3000 {
            let origin = 2.0 * rng.vec3();
            let target = 0.8 * rng.vec3();
            let ray = Ray { origin, direction: target - origin };
            let (near, far) = (rng.range(0.0, 0.3), rng.range(0.5, 3.0));
            let fast = bvh.intersect(&ray, near, far);
            let slow = intersect_all(&mesh, &ray, near, far);
            match (fast, slow) {
                (None, None) => {}
                (Some(a), Some(b)) => {
                    hits += 1;
                    assert_eq!(a.distance, b.distance, "{ray:?}");
                    if a.triangle == b.triangle {
                        assert_eq!(a.barycentric, b.barycentric);
                    }
                    assert!((a.barycentric.element_sum() - 1.0).abs() < 1e-12);
                    let p = point(&mesh, a.triangle, a.barycentric);
                    assert!((p - ray.at(a.distance)).length() < 1e-9, "{p} vs {}", ray.at(a.distance));
                    assert!(a.distance >= near && a.distance <= far);
                }
                other => panic!("{ray:?}: {other:?}"),
            }
        }
        assert!(hits > 500, "{hits} hits");
    }
}

#[test]
fn rays_through_shared_edges_and_vertices_never_slip_through() {
    // A 16×16 grid: straight down through every vertex, every edge's midpoint and
    // every cell's diagonal, and from a point above through every vertex.
    let n = 16;
    let mesh = Mesh::build(&MeshSpec::Plane { min: [-1.0, -1.0], max: [1.0, 1.0], subdivisions: n }).unwrap();
    let bvh = Bvh::build(&mesh).unwrap();
    let mut rays = 0;
    for j in 0..=2 * n {
        for i in 0..=2 * n {
            let (x, y) = (-1.0 + i as f64 / n as f64, -1.0 + j as f64 / n as f64);
            let down = Ray { origin: DVec3::new(x, y, 1.0), direction: DVec3::NEG_Z };
            let hit = bvh.intersect(&down, 0.0, 10.0).unwrap_or_else(|| panic!("slipped through at ({x}, {y})"));
            assert_eq!(hit.distance, 1.0);
            let eye = DVec3::new(0.3, -0.2, 2.0);
            let slanted = Ray { origin: eye, direction: DVec3::new(x, y, 0.0) - eye };
            assert!(bvh.intersect(&slanted, 0.0, 10.0).is_some(), "slipped through at ({x}, {y}) from {eye}");
            rays += 2;
        }
    }
    assert_eq!(rays, 2 * 33 * 33);
    // Edge-on: a ray in the plane of the grid misses, as the rasterizer draws nothing.
    let edge_on = Ray { origin: DVec3::new(-2.0, 0.1, 0.0), direction: DVec3::X };
    assert!(bvh.intersect(&edge_on, 0.0, 10.0).is_none());
}

#[test]
fn an_index_past_the_vertices_is_an_error() {
    let mut mesh = Mesh::build(&MeshSpec::Plane { min: [0.0, 0.0], max: [1.0, 1.0], subdivisions: 1 }).unwrap();
    mesh.indices[4] = 9;
    assert_eq!(Bvh::build(&mesh).unwrap_err(), BadIndex { triangle: 1, index: 9, vertices: 4 });
    assert_eq!(Bvh::build(&mesh).unwrap_err().to_string(), "triangle 1 uses vertex 9, and the mesh has 4");
}
