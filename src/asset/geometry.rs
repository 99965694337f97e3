//! Triangles as corners: the form every loader produces and every step after it
//! works on, and the steps that need no tangent math: generated normals, node
//! transforms, welding.
//!
//! A loader writes each triangle's three corners out in full ([`Corners`]), so
//! nothing is shared between triangles until [`weld`] merges the corners that are
//! identical in every attribute, last. This is the order mikktspace.h asks for:
//! tangents are computed per corner on the unwelded mesh, and a vertex is shared
//! only where position, normal, (s, t) and tangent all agree bit for bit.

use crate::math::mesh::{Mesh, Vertex};
use glam::{DMat3, DMat4, DVec3};
use std::collections::HashMap;

/// Hash maps keyed by vertex bits: foldhash with a fixed seed (fast, and the same
/// every run; the weld order does not depend on it either way).
type Map<K, V> = HashMap<K, V, foldhash::fast::FixedState>;

/// A triangle list as per-corner attributes (corner `3k + i` is corner `i` of
/// triangle `k`), counter-clockwise seen from the normal side. `st` is in the
/// project's convention (origin at the image's top-left); `tangents` too
/// (`w` such that the direction of increasing t is `w · cross(normal, xyz)`).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Corners {
    /// Model-space position of each corner.
    pub positions: Vec<[f32; 3]>,
    /// Unit normal of each corner, if the file gives normals.
    pub normals: Option<Vec<[f32; 3]>>,
    /// `(s, t)` of each corner, if the file gives texture coordinates.
    pub st: Option<Vec<[f32; 2]>>,
    /// Tangent of each corner (`xyz`, handedness `w`), if the file gives them.
    pub tangents: Option<Vec<[f32; 4]>>,
}

impl Corners {
    /// The corners of an indexed mesh, every attribute present (unwelding it).
    pub fn from_mesh(mesh: &Mesh) -> Corners {
        let corner = |i: &u32| mesh.vertices[*i as usize];
        Corners {
            positions: mesh.indices.iter().map(|i| corner(i).position).collect(),
            normals: Some(mesh.indices.iter().map(|i| corner(i).normal).collect()),
            st: Some(mesh.indices.iter().map(|i| corner(i).st).collect()),
            tangents: Some(mesh.indices.iter().map(|i| corner(i).tangent).collect()),
        }
    }

    /// Appends a flat grid of `cells × cells` quads over `[x₀, x₀ + size] × [y₀, y₀ + size]`
    /// in z = 0, normal +z, each quad split along its (0, 0)–(1, 1) diagonal,
    /// counter-clockwise; `st(x, y)` gives the `(s, t)` of each corner from its place
    /// `(x, y) ∈ [0, 1]²` in the grid. For meshes built in code (shipped assets, tests).
    pub fn push_flat_grid(&mut self, [x0, y0]: [f32; 2], size: f32, cells: u32, st: impl Fn(f32, f32) -> [f32; 2]) {
        let at = |i: u32| i as f32 / cells as f32;
        for j in 0..cells {
            for i in 0..cells {
                let quad = [(at(i), at(j)), (at(i + 1), at(j)), (at(i + 1), at(j + 1)), (at(i), at(j + 1))];
                for k in [0, 1, 2, 0, 2, 3] {
                    let (x, y) = quad[k];
                    self.positions.push([x0 + size * x, y0 + size * y, 0.0]);
                    self.normals.get_or_insert_with(Vec::new).push([0.0, 0.0, 1.0]);
                    self.st.get_or_insert_with(Vec::new).push(st(x, y));
                }
            }
        }
    }

    /// Number of triangles.
    pub fn triangles(&self) -> usize {
        self.positions.len() / 3
    }
}

/// Smooth normals for a triangle list given as corner positions: each corner gets the
/// normalized sum, over the triangles around its position (corners at bit-identical
/// positions are one point, so UV seams stay smooth), of each triangle's
/// `cross(p₁ − p₀, p₂ − p₀)` (its normal scaled by twice its area) times the
/// triangle's angle at that point: area- and angle-weighted. A point only degenerate
/// triangles touch gets `(0, 0, 1)`.
pub fn generate_normals(positions: &[[f32; 3]]) -> Vec<[f32; 3]> {
    let key = |p: &[f32; 3]| p.map(f32::to_bits);
    let mut sums: Map<[u32; 3], DVec3> = Map::with_capacity_and_hasher(positions.len() / 2, Default::default());
    for tri in positions.chunks_exact(3) {
        let p: [DVec3; 3] = std::array::from_fn(|i| DVec3::from_array(tri[i].map(f64::from)));
        let face = (p[1] - p[0]).cross(p[2] - p[0]);
        for i in 0..3 {
            let (a, b) = (p[(i + 1) % 3] - p[i], p[(i + 2) % 3] - p[i]);
            let angle = a.cross(b).length().atan2(a.dot(b));
            *sums.entry(key(&tri[i])).or_insert(DVec3::ZERO) += face * angle;
        }
    }
    positions
        .iter()
        .map(|p| {
            let n = sums[&key(p)];
            let n = if n.length_squared() > 0.0 { n.normalize() } else { DVec3::Z };
            n.as_vec3().to_array()
        })
        .collect()
}

/// Applies a node's model matrix to corners in the node's local space: positions by
/// `m`, normals by the inverse transpose of its 3×3 part, tangent directions by the
/// 3×3 part itself (a tangent is a direction along the surface), all renormalized.
/// A mirroring matrix (negative determinant) flips each tangent's handedness `w`
/// (the bitangent, `w·cross(n, t)`, must follow the mirrored surface) and reverses
/// each triangle's corner order, so that the triangles stay counter-clockwise seen
/// from the normal side (glTF: a negative determinant makes the winding clockwise).
///
/// Returns `false`, changing nothing, if the matrix is singular (a zero scale):
/// such a node has no surface to show.
pub fn transform(corners: &mut Corners, m: DMat4) -> bool {
    if m == DMat4::IDENTITY {
        return true;
    }
    let linear = DMat3::from_mat4(m);
    let det = linear.determinant();
    if det == 0.0 || !det.is_finite() {
        return false;
    }
    let normal_matrix = linear.inverse().transpose();
    let unit = |v: DVec3| v.normalize_or_zero().as_vec3().to_array();
    for p in &mut corners.positions {
        *p = m.transform_point3(DVec3::from_array(p.map(f64::from))).as_vec3().to_array();
    }
    if let Some(normals) = &mut corners.normals {
        for n in normals {
            *n = unit(normal_matrix * DVec3::from_array(n.map(f64::from)));
        }
    }
    let sign = det.signum() as f32;
    if let Some(tangents) = &mut corners.tangents {
        for t in tangents {
            let [x, y, z] = unit(linear * DVec3::new(t[0] as f64, t[1] as f64, t[2] as f64));
            *t = [x, y, z, t[3] * sign];
        }
    }
    if det < 0.0 {
        fn reverse<T>(v: &mut [T]) {
            for tri in v.chunks_exact_mut(3) {
                tri.swap(1, 2);
            }
        }
        reverse(&mut corners.positions);
        corners.normals.as_deref_mut().map(reverse);
        corners.st.as_deref_mut().map(reverse);
        corners.tangents.as_deref_mut().map(reverse);
    }
    true
}

/// Merges the corners that are identical in every attribute (bit for bit), keeping
/// the first occurrence of each in order: `mesh.indices[k]` is the vertex of
/// `corners[k]`, so triangle `k` of the result is triangle `k` of the corners.
pub fn weld(corners: &[Vertex]) -> Mesh {
    let mut index_of: Map<[u32; 12], u32> = Map::with_capacity_and_hasher(corners.len() / 2, Default::default());
    let mut vertices = Vec::with_capacity(corners.len() / 2);
    let indices = corners
        .iter()
        .map(|v| {
            let words: &[u32; 12] = bytemuck::cast_ref(v);
            *index_of.entry(*words).or_insert_with(|| {
                vertices.push(*v);
                (vertices.len() - 1) as u32
            })
        })
        .collect();
    Mesh { vertices, indices }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: [f32; 3], b: [f64; 3], tol: f64) -> bool {
        a.iter().zip(b).all(|(x, y)| (*x as f64 - y).abs() <= tol)
    }

    #[test]
    fn a_cube_corner_normal_weights_its_faces_by_area_and_angle() {
        // The point at the origin touches a 2×2 square in z = 0 (two triangles of
        // area 2, each with a 45° angle there) and a triangle in x = 0 of area ½
        // with a 90° angle there.
        let positions = [
            // z = 0, normal +z: (0,0,0) (2,0,0) (2,2,0) and (0,0,0) (2,2,0) (0,2,0).
            [0.0, 0.0, 0.0],
            [2.0, 0.0, 0.0],
            [2.0, 2.0, 0.0],
            [0.0, 0.0, 0.0],
            [2.0, 2.0, 0.0],
            [0.0, 2.0, 0.0],
            // x = 0, normal +x: (0,0,0) (0,1,0) (0,0,1).
            [0.0, 0.0, 0.0],
            [0.0, 1.0, 0.0],
            [0.0, 0.0, 1.0],
        ];
        let normals = generate_normals(&positions);
        // At the origin: +z · (|cross| = 4) · (π/4) twice, +x · 1 · (π/2).
        // Sum (π/2, 0, 2π): normalized (1, 0, 4)/√17.
        let expected = [1.0 / 17f64.sqrt(), 0.0, 4.0 / 17f64.sqrt()];
        for corner in [0, 3, 6] {
            assert!(close(normals[corner], expected, 1e-7), "corner {corner}: {:?}", normals[corner]);
        }
        // (2,0,0) is only in the first triangle: +z.
        assert!(close(normals[1], [0.0, 0.0, 1.0], 0.0));
        // (0,1,0) only in the x = 0 triangle.
        assert!(close(normals[7], [1.0, 0.0, 0.0], 0.0));
    }

    #[test]
    fn a_mirroring_transform_flips_handedness_and_keeps_counter_clockwise_winding() {
        let mut corners = Corners {
            positions: vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]],
            normals: Some(vec![[0.0, 0.0, 1.0]; 3]),
            st: Some(vec![[0.0, 1.0], [1.0, 1.0], [0.0, 0.0]]),
            tangents: Some(vec![[1.0, 0.0, 0.0, -1.0]; 3]),
        };
        // Mirror in x, then scale y by 2.
        let m = DMat4::from_scale(DVec3::new(-1.0, 2.0, 1.0));
        assert!(transform(&mut corners, m));
        assert_eq!(corners.positions, [[0.0, 0.0, 0.0], [0.0, 2.0, 0.0], [-1.0, 0.0, 0.0]]);
        assert_eq!(corners.st.as_ref().unwrap(), &[[0.0, 1.0], [0.0, 0.0], [1.0, 1.0]]);
        assert_eq!(corners.tangents.as_ref().unwrap()[0], [-1.0, 0.0, 0.0, 1.0]);
        assert_eq!(corners.normals.as_ref().unwrap()[0], [0.0, 0.0, 1.0]);
        // Counter-clockwise seen from +z: cross(p1 − p0, p2 − p0)·n > 0.
        let p: Vec<DVec3> = corners.positions.iter().map(|p| DVec3::from_array(p.map(f64::from))).collect();
        assert!((p[1] - p[0]).cross(p[2] - p[0]).z > 0.0);
        // The bitangent w·cross(n, t) = 1·cross(+z, −x) = −y: still the direction of
        // increasing t (t falls from p0 to p1, which moved to +y).
        let t = corners.tangents.as_ref().unwrap()[0];
        let b = t[3] as f64 * DVec3::Z.cross(DVec3::new(t[0] as f64, t[1] as f64, t[2] as f64));
        assert_eq!(b, DVec3::NEG_Y);
        // A zero scale has no surface: refused, nothing changed.
        let before = corners.clone();
        assert!(!transform(&mut corners, DMat4::from_scale(DVec3::new(1.0, 0.0, 1.0))));
        assert_eq!(corners, before);
    }

    #[test]
    fn welding_merges_only_bit_identical_corners_and_keeps_triangle_order() {
        let v = |x: f32, w: f32| Vertex {
            position: [x, 0.0, 0.0],
            normal: [0.0, 0.0, 1.0],
            tangent: [1.0, 0.0, 0.0, w],
            st: [x, 0.0],
        };
        let corners = [v(0.0, 1.0), v(1.0, 1.0), v(2.0, 1.0), v(2.0, 1.0), v(1.0, 1.0), v(1.0, -1.0), v(-0.0, 1.0)];
        let mesh = weld(&corners);
        assert_eq!(mesh.indices, [0, 1, 2, 2, 1, 3, 4]);
        assert_eq!(mesh.vertices, [v(0.0, 1.0), v(1.0, 1.0), v(2.0, 1.0), v(1.0, -1.0), v(-0.0, 1.0)]);
    }
}
