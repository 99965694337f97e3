//! Meshes against their analytic surfaces: every vertex carries the exact point and
//! the exact orthonormal right-handed frame of its (s, t), the grid has the counts the
//! formulas say, and every triangle faces outward.

use bumpmap::math::frame::Frame;
use bumpmap::math::mesh::{Mesh, Surface, Vertex};
use bumpmap::scene::MeshSpec;
use glam::{DVec2, DVec3, Vec3};

/// Finite-difference step on the surface parameters.
const STEP: f64 = 1e-6;
/// f32 vertex data against f64 truth.
const F32_TOL: f64 = 1e-5;

fn specs() -> Vec<MeshSpec> {
    let mut specs = vec![];
    for subdivisions in [1, 3, 8] {
        specs.push(MeshSpec::Plane { min: [-1.0, -2.0], max: [3.0, 0.5], subdivisions });
    }
    for segments in [[3, 2], [7, 5], [8, 4], [32, 16]] {
        specs.push(MeshSpec::Sphere { radius: 1.5, segments });
    }
    for segments in [[3, 3], [5, 7], [24, 12]] {
        specs.push(MeshSpec::Torus { major_radius: 2.0, minor_radius: 0.5, segments });
    }
    specs
}

fn v3(a: [f32; 3]) -> DVec3 {
    Vec3::from_array(a).as_dvec3()
}

fn st(v: &Vertex) -> DVec2 {
    DVec2::new(v.st[0] as f64, v.st[1] as f64)
}

fn vertex_frame(v: &Vertex) -> Frame {
    let n = v3(v.normal);
    let b = v3([v.tangent[0], v.tangent[1], v.tangent[2]]);
    Frame::new(b, v.tangent[3] as f64 * n.cross(b), n)
}

fn is_sphere_pole(spec: &MeshSpec, v: &Vertex) -> bool {
    matches!(spec, MeshSpec::Sphere { .. }) && (v.st[1] == 0.0 || v.st[1] == 1.0)
}

fn fd_partials(surface: &Surface, p: DVec2) -> (DVec3, DVec3) {
    let ds = (surface.point(p.x + STEP, p.y) - surface.point(p.x - STEP, p.y)) / (2.0 * STEP);
    let dt = (surface.point(p.x, p.y + STEP) - surface.point(p.x, p.y - STEP)) / (2.0 * STEP);
    (ds, dt)
}

#[test]
fn vertex_and_index_counts_follow_the_formulas() {
    for spec in specs() {
        let mesh = Mesh::build(&spec).unwrap();
        let (vertices, indices) = match spec {
            MeshSpec::Plane { subdivisions: n, .. } => ((n + 1) * (n + 1), 6 * n * n),
            MeshSpec::Sphere { segments: [a, b], .. } => ((a + 1) * (b + 1), 6 * a * (b - 1)),
            MeshSpec::Torus { segments: [a, b], .. } => ((a + 1) * (b + 1), 6 * a * b),
            MeshSpec::File(_) => unreachable!("specs() are analytic"),
        };
        assert_eq!(mesh.vertices.len(), vertices as usize, "{spec:?}");
        assert_eq!(mesh.indices.len(), indices as usize, "{spec:?}");
        assert!(mesh.indices.iter().all(|&i| (i as usize) < mesh.vertices.len()), "{spec:?}");
    }
    // Concrete numbers: a 32 × 16 sphere has 33·17 = 561 vertices and 32·15 quads'
    // worth of triangles (the two pole rings have one triangle per quad).
    let sphere = Mesh::build(&MeshSpec::Sphere { radius: 1.0, segments: [32, 16] }).unwrap();
    assert_eq!((sphere.vertices.len(), sphere.indices.len() / 3), (561, 960));
}

#[test]
fn every_vertex_frame_is_orthonormal_and_right_handed() {
    for spec in specs() {
        for v in &Mesh::build(&spec).unwrap().vertices {
            assert_eq!(v.tangent[3], 1.0, "{spec:?}: handedness");
            let frame = vertex_frame(v);
            assert!(frame.is_orthonormal(F32_TOL), "{spec:?}: {frame:?} at st {:?}", v.st);
            assert!(frame.is_right_handed(), "{spec:?}: {frame:?} at st {:?}", v.st);
        }
    }
}

#[test]
fn vertex_position_is_the_surface_point_at_its_st() {
    for spec in specs() {
        let surface = Surface::from_spec(&spec).unwrap();
        for v in &Mesh::build(&spec).unwrap().vertices {
            let p = st(v);
            let err = (v3(v.position) - surface.point(p.x, p.y)).abs().max_element();
            assert!(err <= 1e-6, "{spec:?} at st {:?}: error {err:e}", v.st);
        }
    }
}

#[test]
fn vertex_tangent_is_the_direction_of_increasing_s_by_finite_differences() {
    for spec in specs() {
        let surface = Surface::from_spec(&spec).unwrap();
        for v in Mesh::build(&spec).unwrap().vertices.iter().filter(|v| !is_sphere_pole(&spec, v)) {
            let (ds, _) = fd_partials(&surface, st(v));
            let b = v3([v.tangent[0], v.tangent[1], v.tangent[2]]);
            let err = (b - ds.normalize()).abs().max_element();
            assert!(err <= F32_TOL, "{spec:?} at st {:?}: {b} vs {}", v.st, ds.normalize());
        }
    }
}

#[test]
fn vertex_normal_is_the_finite_difference_normal() {
    for spec in specs() {
        let surface = Surface::from_spec(&spec).unwrap();
        for v in Mesh::build(&spec).unwrap().vertices.iter().filter(|v| !is_sphere_pole(&spec, v)) {
            let (ds, dt) = fd_partials(&surface, st(v));
            let expected = ds.cross(dt).normalize();
            let err = (v3(v.normal) - expected).abs().max_element();
            assert!(err <= F32_TOL, "{spec:?} at st {:?}: {:?} vs {expected}", v.st, v.normal);
        }
    }
}

#[test]
fn triangles_are_counter_clockwise_seen_from_the_normal_side() {
    for spec in specs() {
        let mesh = Mesh::build(&spec).unwrap();
        for tri in mesh.indices.chunks_exact(3) {
            let [a, b, c] = [0, 1, 2].map(|k| &mesh.vertices[tri[k] as usize]);
            let face = (v3(b.position) - v3(a.position)).cross(v3(c.position) - v3(a.position));
            assert!(face.length() > 1e-6, "{spec:?}: degenerate triangle {tri:?}");
            for v in [a, b, c] {
                let cos = face.normalize().dot(v3(v.normal));
                assert!(cos > 0.0, "{spec:?}: triangle {tri:?} faces away from vertex st {:?} (cos {cos})", v.st);
            }
        }
    }
}

#[test]
fn st_covers_the_parameter_rectangle_exactly() {
    for spec in specs() {
        let mesh = Mesh::build(&spec).unwrap();
        let (lo, hi) = match spec {
            MeshSpec::Plane { min, max, .. } => (min, max),
            _ => ([0.0, 0.0], [1.0, 1.0]),
        };
        assert_eq!(Surface::from_spec(&spec).unwrap().param_range(), (DVec2::from_array(lo), DVec2::from_array(hi)));
        for axis in 0..2 {
            let values = mesh.vertices.iter().map(|v| v.st[axis]);
            let min = values.clone().fold(f32::INFINITY, f32::min);
            let max = values.fold(f32::NEG_INFINITY, f32::max);
            assert_eq!((min, max), (lo[axis] as f32, hi[axis] as f32), "{spec:?} axis {axis}");
        }
    }
}

#[test]
fn plane_st_is_model_x_y() {
    let mesh = Mesh::build(&MeshSpec::Plane { min: [-1.0, -2.0], max: [3.0, 0.5], subdivisions: 4 }).unwrap();
    for v in &mesh.vertices {
        assert_eq!([v.position[0], v.position[1], v.position[2]], [v.st[0], v.st[1], 0.0]);
        assert_eq!((v.normal, v.tangent), ([0.0, 0.0, 1.0], [1.0, 0.0, 0.0, 1.0]));
    }
}

#[test]
fn seams_are_duplicated_vertices_at_the_same_point() {
    for spec in specs().into_iter().filter(|s| !matches!(s, MeshSpec::Plane { .. })) {
        let mesh = Mesh::build(&spec).unwrap();
        let at = |s: f32, t: f32| mesh.vertices.iter().find(|v| v.st == [s, t]).unwrap();
        for v in mesh.vertices.iter().filter(|v| v.st[0] == 0.0) {
            let twin = at(1.0, v.st[1]);
            assert!((v3(v.position) - v3(twin.position)).length() < 1e-6, "{spec:?}");
            assert!((v3(v.normal) - v3(twin.normal)).length() < 1e-6, "{spec:?}");
        }
        if matches!(spec, MeshSpec::Torus { .. }) {
            for v in mesh.vertices.iter().filter(|v| v.st[1] == 0.0) {
                assert!((v3(v.position) - v3(at(v.st[0], 1.0).position)).length() < 1e-6);
            }
        }
    }
}

#[test]
fn analytic_partials_match_finite_differences() {
    let surfaces = [
        Surface::Plane { min: DVec2::new(-1.0, -1.0), max: DVec2::ONE },
        Surface::Sphere { radius: 1.5 },
        Surface::Torus { major_radius: 2.0, minor_radius: 0.5 },
        // A spindle torus (r > R): ∂P/∂s flips where R + r·cos θ < 0; the frame does not.
        Surface::Torus { major_radius: 0.3, minor_radius: 0.5 },
    ];
    for surface in surfaces {
        for i in 0..=20 {
            for j in 1..20 {
                let (s, t) = (i as f64 / 20.0 - 0.013, j as f64 / 20.0);
                let (ds, dt) = fd_partials(&surface, DVec2::new(s, t));
                let tol = 1e-7 * (1.0 + ds.length().max(dt.length()));
                assert!((surface.dp_ds(s, t) - ds).length() < tol, "{surface:?} ({s}, {t})");
                assert!((surface.dp_dt(s, t) - dt).length() < tol, "{surface:?} ({s}, {t})");
                let frame = surface.frame(s, t);
                assert!(frame.is_orthonormal(1e-14) && frame.is_right_handed(), "{surface:?}");
                // The frame's normal is along ∂P/∂s × ∂P/∂t wherever that is non-zero.
                let cross = surface.dp_ds(s, t).cross(surface.dp_dt(s, t));
                if cross.length() > 1e-9 {
                    let sign = if matches!(surface, Surface::Torus { major_radius: 0.3, .. }) {
                        cross.dot(frame.normal).signum()
                    } else {
                        1.0
                    };
                    assert!((sign * cross.normalize() - frame.normal).length() < 1e-12, "{surface:?}");
                }
            }
        }
    }
}

#[test]
fn sphere_frame_at_s0_t_half_is_the_plane_frame_and_poles_use_the_limit_tangent() {
    let sphere = Surface::Sphere { radius: 2.0 };
    let f = sphere.frame(0.0, 0.5);
    for (a, b) in [(f.tangent_s, DVec3::X), (f.tangent_t, DVec3::Y), (f.normal, DVec3::Z)] {
        assert!((a - b).length() < 1e-15, "{a} vs {b}");
    }
    assert!((sphere.point(0.0, 0.5) - DVec3::new(0.0, 0.0, 2.0)).length() < 1e-15);
    // t = 0 south pole, t = 1 north pole; s = ¼ is longitude 90°, facing +x.
    assert!((sphere.point(0.3, 0.0) - DVec3::new(0.0, -2.0, 0.0)).length() < 1e-15);
    assert!((sphere.point(0.3, 1.0) - DVec3::new(0.0, 2.0, 0.0)).length() < 1e-15);
    assert!((sphere.point(0.25, 0.5) - DVec3::new(2.0, 0.0, 0.0)).length() < 1e-15);
    for s in [0.0, 0.1, 0.37, 0.8] {
        assert!(sphere.dp_ds(s, 1.0).length() < 1e-15, "∂P/∂s vanishes at the pole");
        for (pole, near) in [(0.0, 1e-6), (1.0, 1.0 - 1e-6)] {
            let f = sphere.frame(s, pole);
            assert!((f.tangent_s - sphere.dp_ds(s, near).normalize()).length() < 1e-12);
            assert!((f.tangent_t - sphere.frame(s, near).tangent_t).length() < 1e-5);
            assert!(f.is_orthonormal(1e-14) && f.is_right_handed());
        }
    }
}

#[test]
fn torus_frame_by_hand() {
    let torus = Surface::Torus { major_radius: 2.0, minor_radius: 0.5 };
    // s = 0, t = 0: the outer equator on +x; s along +y, t along +z, normal +x.
    assert!((torus.point(0.0, 0.0) - DVec3::new(2.5, 0.0, 0.0)).length() < 1e-15);
    let f = torus.frame(0.0, 0.0);
    for (a, b) in [(f.tangent_s, DVec3::Y), (f.tangent_t, DVec3::Z), (f.normal, DVec3::X)] {
        assert!((a - b).length() < 1e-15, "{a} vs {b}");
    }
    // t = ½: the inner equator, normal towards the axis.
    assert!((torus.point(0.0, 0.5) - DVec3::new(1.5, 0.0, 0.0)).length() < 1e-15);
    assert!((torus.frame(0.0, 0.5).normal - DVec3::NEG_X).length() < 1e-15);
    // t = ¼: the top of the tube.
    assert!((torus.point(0.25, 0.25) - DVec3::new(0.0, 2.0, 0.5)).length() < 1e-15);
    assert!((torus.frame(0.25, 0.25).normal - DVec3::Z).length() < 1e-15);
}

#[test]
fn vertex_layout_and_byte_views() {
    assert_eq!(Vertex::STRIDE, 48);
    assert_eq!(
        [Vertex::POSITION_OFFSET, Vertex::NORMAL_OFFSET, Vertex::TANGENT_OFFSET, Vertex::ST_OFFSET],
        [0, 12, 24, 40]
    );
    let mesh = Mesh::build(&MeshSpec::Torus { major_radius: 2.0, minor_radius: 0.5, segments: [5, 7] }).unwrap();
    let bytes = mesh.vertex_bytes();
    assert_eq!(bytes.len(), mesh.vertices.len() * 48);
    let v = &mesh.vertices[9];
    let at = |offset: u32, k: usize| {
        let o = 9 * 48 + offset as usize + 4 * k;
        f32::from_ne_bytes(bytes[o..o + 4].try_into().unwrap())
    };
    assert_eq!([at(Vertex::POSITION_OFFSET, 0), at(Vertex::POSITION_OFFSET, 2)], [v.position[0], v.position[2]]);
    assert_eq!(at(Vertex::NORMAL_OFFSET, 1), v.normal[1]);
    assert_eq!(at(Vertex::TANGENT_OFFSET, 3), v.tangent[3]);
    assert_eq!([at(Vertex::ST_OFFSET, 0), at(Vertex::ST_OFFSET, 1)], v.st);
}
