//! Rays against a mesh's true triangles, in f64: a bounding volume hierarchy and a
//! watertight ray–triangle test, for the CPU reference of a mesh asset.
//!
//! The triangle test is Woop, Benthin and Wald's "Watertight Ray/Triangle
//! Intersection" (JCGT 2013): the ray is sheared so that it runs along +z from the
//! origin, and the three 2D edge functions of the sheared vertices decide the hit.
//! An edge shared by two triangles gets the same edge function in both (the same
//! sheared vertices, the same arithmetic, opposite signs), so a ray through it hits
//! at least one of them: no ray slips through a closed mesh. Edge functions that are
//! exactly zero on all three edges (a ray in the triangle's plane) miss. Both sides
//! are hit (no culling).
//!
//! The hierarchy is built by binned SAH (16 bins on the centroids, leaves of at most
//! 4 triangles, a median split where the bins cannot separate the centroids or the
//! tree gets deep). Boxes are tested with the slab test, its far distance widened by
//! `1 + 2γ₃` (Ize, "Robust BVH Ray Traversal", JCGT 2013) so that rounding never
//! culls a box the ray touches; an axis the ray does not move along is a plain
//! inside/outside test (no 0·∞).

use crate::math::camera::Ray;
use crate::math::mesh::Mesh;
use glam::DVec3;

/// A ray's nearest triangle.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TriangleHit {
    /// Which triangle: `mesh.indices[3·triangle..3·triangle + 3]`.
    pub triangle: u32,
    /// The ray parameter `d` of the hit (`ray.at(d)`).
    pub distance: f64,
    /// The weights of the triangle's three corners, in index order, summing to 1.
    pub barycentric: DVec3,
}

/// A mesh's triangles, indexed for rays.
#[derive(Clone, Debug)]
pub struct Bvh {
    nodes: Vec<Node>,
    /// The triangles in leaf order: vertices and the original index.
    triangles: Vec<([DVec3; 3], u32)>,
}

#[derive(Clone, Copy, Debug)]
struct Node {
    min: DVec3,
    max: DVec3,
    /// A leaf's first triangle, or an inner node's first child (the second follows it).
    first: u32,
    /// Triangles in a leaf; 0 for an inner node.
    count: u32,
}

/// A triangle index past the vertices.
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
#[error("triangle {triangle} uses vertex {index}, and the mesh has {vertices}")]
pub struct BadIndex {
    /// The triangle's index.
    pub triangle: usize,
    /// The vertex index it holds.
    pub index: u32,
    /// How many vertices there are.
    pub vertices: usize,
}

const LEAF: usize = 4;
const BINS: usize = 16;
const MAX_SAH_DEPTH: usize = 48;
const STACK: usize = 128;

impl Bvh {
    /// The hierarchy over `mesh`'s triangles (its f32 positions, exactly, in f64).
    pub fn build(mesh: &Mesh) -> Result<Bvh, BadIndex> {
        let vertices = mesh.vertices.len();
        let mut items: Vec<([DVec3; 3], u32)> = Vec::with_capacity(mesh.indices.len() / 3);
        for (k, tri) in mesh.indices.chunks_exact(3).enumerate() {
            let mut p = [DVec3::ZERO; 3];
            for (c, &i) in tri.iter().enumerate() {
                let v = mesh.vertices.get(i as usize).ok_or(BadIndex { triangle: k, index: i, vertices })?;
                p[c] = DVec3::from_array(v.position.map(f64::from));
            }
            items.push((p, k as u32));
        }
        let centroids: Vec<DVec3> = items.iter().map(|(p, _)| (p[0] + p[1] + p[2]) / 3.0).collect();
        let mut order: Vec<u32> = (0..items.len() as u32).collect();
        let mut nodes = vec![Node { min: DVec3::ZERO, max: DVec3::ZERO, first: 0, count: 0 }];
        let mut builder = Builder { items: &items, centroids: &centroids, nodes: &mut nodes };
        builder.split(0, &mut order, 0, 0);
        let triangles = order.iter().map(|&i| items[i as usize]).collect();
        Ok(Bvh { nodes, triangles })
    }

    /// Number of triangles.
    pub fn len(&self) -> usize {
        self.triangles.len()
    }

    /// Whether there are no triangles.
    pub fn is_empty(&self) -> bool {
        self.triangles.is_empty()
    }

    /// The nearest triangle the ray hits with `near ≤ d ≤ far`.
    pub fn intersect(&self, ray: &Ray, near: f64, far: f64) -> Option<TriangleHit> {
        if self.triangles.is_empty() {
            return None;
        }
        let sheared = ShearedRay::new(ray);
        let inverse = DVec3::ONE / ray.direction;
        let mut best: Option<TriangleHit> = None;
        let mut far = far;
        let mut stack = [0u32; STACK];
        let mut top = 0;
        let mut at = 0u32;
        loop {
            let node = &self.nodes[at as usize];
            if node.count > 0 {
                let start = node.first as usize;
                for (p, k) in &self.triangles[start..start + node.count as usize] {
                    if let Some((d, b)) = sheared.hit(p, near, far) {
                        far = d;
                        best = Some(TriangleHit { triangle: *k, distance: d, barycentric: b });
                    }
                }
            } else {
                let (a, b) = (node.first, node.first + 1);
                let da = self.nodes[a as usize].entry(ray, inverse, near, far);
                let db = self.nodes[b as usize].entry(ray, inverse, near, far);
                match (da, db) {
                    (Some(x), Some(y)) => {
                        let (first, second) = if x <= y { (a, b) } else { (b, a) };
                        stack[top] = second;
                        top += 1;
                        at = first;
                        continue;
                    }
                    (Some(_), None) => {
                        at = a;
                        continue;
                    }
                    (None, Some(_)) => {
                        at = b;
                        continue;
                    }
                    (None, None) => {}
                }
            }
            if top == 0 {
                return best;
            }
            top -= 1;
            at = stack[top];
        }
    }
}

/// γ₃ = 3ε/(1 − 3ε), ε = 2⁻⁵³ (Pharr, Jakob, Humphreys, *PBRT*, §3.9).
const GAMMA3: f64 = 3.0 * (f64::EPSILON / 2.0) / (1.0 - 3.0 * (f64::EPSILON / 2.0));

impl Node {
    /// The ray distance at which the ray enters the box within `[near, far]`, if it does.
    #[inline]
    fn entry(&self, ray: &Ray, inverse: DVec3, near: f64, far: f64) -> Option<f64> {
        let (mut t0, mut t1) = (near, far);
        for axis in 0..3 {
            let (o, lo, hi) = (ray.origin[axis], self.min[axis], self.max[axis]);
            if ray.direction[axis] == 0.0 {
                if o < lo || o > hi {
                    return None;
                }
                continue;
            }
            let (mut a, mut b) = ((lo - o) * inverse[axis], (hi - o) * inverse[axis]);
            if a > b {
                std::mem::swap(&mut a, &mut b);
            }
            b *= 1.0 + 2.0 * GAMMA3;
            t0 = t0.max(a);
            t1 = t1.min(b);
            if t0 > t1 {
                return None;
            }
        }
        Some(t0)
    }
}

struct Builder<'a> {
    items: &'a [([DVec3; 3], u32)],
    centroids: &'a [DVec3],
    nodes: &'a mut Vec<Node>,
}

fn bounds(points: impl Iterator<Item = DVec3>) -> (DVec3, DVec3) {
    points.fold((DVec3::INFINITY, DVec3::NEG_INFINITY), |(lo, hi), p| (lo.min(p), hi.max(p)))
}

fn area(min: DVec3, max: DVec3) -> f64 {
    let e = (max - min).max(DVec3::ZERO);
    e.x * e.y + e.y * e.z + e.z * e.x
}

impl Builder<'_> {
    /// Fills node `at` with the triangles `order` (which start at `offset` in the
    /// final order), splitting it while that pays.
    fn split(&mut self, at: usize, order: &mut [u32], offset: usize, depth: usize) {
        let (min, max) = bounds(order.iter().flat_map(|&i| self.items[i as usize].0));
        self.nodes[at] = Node { min, max, first: offset as u32, count: order.len() as u32 };
        if order.len() <= LEAF {
            return;
        }
        let (cmin, cmax) = bounds(order.iter().map(|&i| self.centroids[i as usize]));
        let extent = cmax - cmin;
        let axis = if extent.x >= extent.y && extent.x >= extent.z {
            0
        } else if extent.y >= extent.z {
            1
        } else {
            2
        };
        if extent[axis] <= 0.0 {
            return; // all centroids at one point: one leaf
        }
        let mid = if depth < MAX_SAH_DEPTH {
            self.sah_split(order, axis, cmin[axis], extent[axis], area(min, max))
        } else {
            None
        };
        let mid = match mid {
            Some(m) => m,
            None if depth >= MAX_SAH_DEPTH || order.len() > 2 * LEAF => {
                let half = order.len() / 2;
                let c = self.centroids;
                order.select_nth_unstable_by(half, |&a, &b| c[a as usize][axis].total_cmp(&c[b as usize][axis]));
                half
            }
            None => return,
        };
        let first = self.nodes.len();
        self.nodes.push(self.nodes[at]);
        self.nodes.push(self.nodes[at]);
        self.nodes[at] = Node { min, max, first: first as u32, count: 0 };
        let (left, right) = order.split_at_mut(mid);
        self.split(first, left, offset, depth + 1);
        self.split(first + 1, right, offset + mid, depth + 1);
    }

    /// Partitions `order` at the cheapest of the bin boundaries by the surface area
    /// heuristic, if splitting beats a leaf; the index of the first right triangle.
    fn sah_split(&self, order: &mut [u32], axis: usize, lo: f64, extent: f64, parent_area: f64) -> Option<usize> {
        let bin_of = |i: u32| (((self.centroids[i as usize][axis] - lo) / extent * BINS as f64) as usize).min(BINS - 1);
        let mut counts = [0usize; BINS];
        let mut boxes = [(DVec3::INFINITY, DVec3::NEG_INFINITY); BINS];
        for &i in order.iter() {
            let b = bin_of(i);
            counts[b] += 1;
            for p in self.items[i as usize].0 {
                boxes[b] = (boxes[b].0.min(p), boxes[b].1.max(p));
            }
        }
        // Cost of splitting after bin k: area-weighted triangle counts on each side.
        let mut right = [(0usize, 0.0f64); BINS];
        let (mut n, mut bx) = (0, (DVec3::INFINITY, DVec3::NEG_INFINITY));
        for k in (1..BINS).rev() {
            n += counts[k];
            bx = (bx.0.min(boxes[k].0), bx.1.max(boxes[k].1));
            right[k] = (n, area(bx.0, bx.1));
        }
        let (mut n, mut bx) = (0, (DVec3::INFINITY, DVec3::NEG_INFINITY));
        let mut best: Option<(f64, usize)> = None;
        for k in 0..BINS - 1 {
            n += counts[k];
            bx = (bx.0.min(boxes[k].0), bx.1.max(boxes[k].1));
            let (rn, ra) = right[k + 1];
            if n == 0 || rn == 0 {
                continue;
            }
            let cost = n as f64 * area(bx.0, bx.1) + rn as f64 * ra;
            if best.is_none_or(|(c, _)| cost < c) {
                best = Some((cost, k));
            }
        }
        let (cost, k) = best?;
        // A traversal step costs about one triangle test.
        if order.len() <= 2 * LEAF && cost / parent_area.max(f64::MIN_POSITIVE) + 1.0 >= order.len() as f64 {
            return None;
        }
        let mut mid = 0;
        for j in 0..order.len() {
            if bin_of(order[j]) <= k {
                order.swap(j, mid);
                mid += 1;
            }
        }
        Some(mid)
    }
}

/// A ray prepared for the watertight test: the axis it moves along most (`kz`, its
/// sign folded in so that winding is kept), the other two, and the shear.
struct ShearedRay {
    origin: DVec3,
    k: [usize; 3],
    shear: DVec3,
}

impl ShearedRay {
    fn new(ray: &Ray) -> ShearedRay {
        let d = ray.direction;
        let a = d.abs();
        let kz = if a.x >= a.y && a.x >= a.z {
            0
        } else if a.y >= a.z {
            1
        } else {
            2
        };
        let (mut kx, mut ky) = ((kz + 1) % 3, (kz + 2) % 3);
        if d[kz] < 0.0 {
            std::mem::swap(&mut kx, &mut ky);
        }
        let shear = DVec3::new(d[kx] / d[kz], d[ky] / d[kz], 1.0 / d[kz]);
        ShearedRay { origin: ray.origin, k: [kx, ky, kz], shear }
    }

    /// The hit's distance and barycentric weights, if the ray hits triangle `p` with
    /// `near ≤ d ≤ far`.
    #[inline]
    fn hit(&self, p: &[DVec3; 3], near: f64, far: f64) -> Option<(f64, DVec3)> {
        let [kx, ky, kz] = self.k;
        let s = self.shear;
        let rel = p.map(|v| v - self.origin);
        let x = rel.map(|r| r[kx] - s.x * r[kz]);
        let y = rel.map(|r| r[ky] - s.y * r[kz]);
        // Edge functions; e[i] is the weight of corner i.
        let e = [x[1] * y[2] - y[1] * x[2], x[2] * y[0] - y[2] * x[0], x[0] * y[1] - y[0] * x[1]];
        if (e[0] < 0.0 || e[1] < 0.0 || e[2] < 0.0) && (e[0] > 0.0 || e[1] > 0.0 || e[2] > 0.0) {
            return None;
        }
        let det = e[0] + e[1] + e[2];
        if det == 0.0 {
            return None;
        }
        let z = rel.map(|r| s.z * r[kz]);
        let d = (e[0] * z[0] + e[1] * z[1] + e[2] * z[2]) / det;
        if !(d >= near && d <= far) {
            return None;
        }
        Some((d, DVec3::new(e[0], e[1], e[2]) / det))
    }
}

/// The nearest hit of `ray` among all of `mesh`'s triangles by the same watertight
/// test, without a hierarchy: what [`Bvh::intersect`] must agree with.
pub fn intersect_all(mesh: &Mesh, ray: &Ray, near: f64, far: f64) -> Option<TriangleHit> {
    let sheared = ShearedRay::new(ray);
    let mut best: Option<TriangleHit> = None;
    let mut far = far;
    for (k, tri) in mesh.indices.chunks_exact(3).enumerate() {
        let p = [0, 1, 2].map(|c| DVec3::from_array(mesh.vertices[tri[c] as usize].position.map(f64::from)));
        if let Some((d, b)) = sheared.hit(&p, near, far) {
            far = d;
            best = Some(TriangleHit { triangle: k as u32, distance: d, barycentric: b });
        }
    }
    best
}
