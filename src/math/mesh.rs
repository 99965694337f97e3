//! Meshes for the GPU and the exact analytic surfaces behind them, in model coordinates.
//!
//! [`Surface`] is the ground truth: its point, partial derivatives and frame at any
//! `(s, t)`, in f64, for the CPU reference. [`Mesh::build`] samples it on a regular
//! `(s, t)` grid into f32 [`Vertex`]es whose normal and tangent are the surface's
//! analytic ones at the vertex (not averaged face normals), so the only differences
//! between mesh and surface are the flat triangles, f32, and interpolation.
//!
//! Every surface is parametrized so that `cross(∂P/∂s, ∂P/∂t)` points along the
//! outward normal (handedness +1), and triangles are wound counter-clockwise in
//! `(s, t)`, hence counter-clockwise seen from the normal side in model coordinates.
//! (The projection's y flip and a negative model scale change the winding seen on
//! screen; that is the pipeline's business.)

use crate::math::frame::Frame;
use crate::scene::MeshSpec;
use glam::{DVec2, DVec3};
use std::f64::consts::{PI, TAU};
use std::mem::{offset_of, size_of};

/// One vertex as the vertex shaders read it: four f32 attributes, tightly packed.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct Vertex {
    /// Model-space position.
    pub position: [f32; 3],
    /// Model-space unit outward normal.
    pub normal: [f32; 3],
    /// `xyz`: model-space unit direction of increasing s; `w`: handedness ±1, so that
    /// the direction of increasing t is `w · cross(normal, xyz)`.
    pub tangent: [f32; 4],
    /// Texture coordinates (s, t).
    pub st: [f32; 2],
}

impl Vertex {
    /// Bytes from one vertex to the next (48).
    pub const STRIDE: u32 = size_of::<Vertex>() as u32;
    /// Byte offset of `position` (3 × f32).
    pub const POSITION_OFFSET: u32 = offset_of!(Vertex, position) as u32;
    /// Byte offset of `normal` (3 × f32).
    pub const NORMAL_OFFSET: u32 = offset_of!(Vertex, normal) as u32;
    /// Byte offset of `tangent` (4 × f32).
    pub const TANGENT_OFFSET: u32 = offset_of!(Vertex, tangent) as u32;
    /// Byte offset of `st` (2 × f32).
    pub const ST_OFFSET: u32 = offset_of!(Vertex, st) as u32;
}

// Tightly packed: 12 f32 (bytemuck's `Pod` derive also rejects padding).
const _: () = assert!(size_of::<Vertex>() == 12 * size_of::<f32>());

/// A triangle list: counter-clockwise seen from the normal side.
#[derive(Clone, Debug, PartialEq)]
pub struct Mesh {
    /// Every vertex once; seams repeat a position with its own (s,t).
    pub vertices: Vec<Vertex>,
    /// Three indices into `vertices` per triangle.
    pub indices: Vec<u32>,
}

impl Mesh {
    /// Tessellates the spec's surface on a regular (s, t) grid.
    ///
    /// - plane: `(n+1)²` vertices, `6n²` indices (`n = subdivisions`).
    /// - sphere `[a, b]`: `(a+1)(b+1)` vertices (the s = 1 seam duplicates s = 0, each
    ///   pole is a row of `a+1` coincident vertices with their own s), `6a(b−1)`
    ///   indices (the degenerate triangles at the poles are left out).
    /// - torus `[a, b]`: `(a+1)(b+1)` vertices (both seams duplicated), `6ab` indices.
    ///
    /// Zero counts are treated as 1. `None` for a mesh file, which is loaded
    /// (`crate::asset`), not built.
    pub fn build(spec: &MeshSpec) -> Option<Mesh> {
        let surface = Surface::from_spec(spec)?;
        let ([cols, rows], is_sphere) = match *spec {
            MeshSpec::Plane { subdivisions, .. } => ([subdivisions; 2], false),
            MeshSpec::Sphere { segments, .. } => (segments, true),
            MeshSpec::Torus { segments, .. } => (segments, false),
            MeshSpec::File(_) => return None,
        };
        let (cols, rows) = (cols.max(1), rows.max(1));
        let (lo, hi) = surface.param_range();

        let row_len = cols + 1;
        let mut vertices = Vec::with_capacity((row_len * (rows + 1)) as usize);
        for j in 0..=rows {
            for i in 0..=cols {
                // Exact end values, so seams and plane edges hit min/max exactly.
                let s = grid_value(lo.x, hi.x, i, cols);
                let t = grid_value(lo.y, hi.y, j, rows);
                // Evaluate the surface at the f32 (s, t) the GPU will see.
                let st = [s as f32, t as f32];
                let (s, t) = (st[0] as f64, st[1] as f64);
                let frame = surface.frame(s, t);
                vertices.push(Vertex {
                    position: surface.point(s, t).as_vec3().to_array(),
                    normal: frame.normal.as_vec3().to_array(),
                    tangent: frame.tangent_s.as_vec3().extend(1.0).to_array(),
                    st,
                });
            }
        }

        let mut indices = Vec::with_capacity((6 * cols * rows) as usize);
        for j in 0..rows {
            for i in 0..cols {
                let v00 = j * row_len + i;
                let (v10, v01, v11) = (v00 + 1, v00 + row_len, v00 + row_len + 1);
                // On the sphere the t = 0 row is all south pole and the t = 1 row all
                // north pole: one triangle of each quad touching a pole is degenerate.
                if !(is_sphere && j == 0) {
                    indices.extend_from_slice(&[v00, v10, v11]);
                }
                if !(is_sphere && j == rows - 1) {
                    indices.extend_from_slice(&[v00, v11, v01]);
                }
            }
        }
        Some(Mesh { vertices, indices })
    }

    /// The vertices as bytes, for a vertex buffer (`Vertex::STRIDE` bytes each).
    pub fn vertex_bytes(&self) -> &[u8] {
        bytemuck::cast_slice(&self.vertices)
    }
}

/// `lo + (hi − lo)·i/n`, exactly `hi` at `i = n`.
fn grid_value(lo: f64, hi: f64, i: u32, n: u32) -> f64 {
    if i == n {
        hi
    } else {
        lo + (hi - lo) * (i as f64 / n as f64)
    }
}

/// The exact surface behind a mesh, in model coordinates, parametrized by (s, t).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Surface {
    /// `P = (s, t, 0)`: (s, t) are model x and y, over `[min, max]`. Normal +z,
    /// direction of increasing s +x, of increasing t +y.
    Plane {
        /// The low corner, model (x, y) = (s, t).
        min: DVec2,
        /// The high corner.
        max: DVec2,
    },
    /// Pole axis = model y. Longitude `φ = 2π·s` (`s ∈ [0, 1]` around), latitude
    /// `λ = π·(t − ½)` (`t ∈ [0, 1]` from the south pole t = 0 to the north pole t = 1):
    /// `P = r·(cos λ·sin φ, sin λ, cos λ·cos φ)`. At (s, t) = (0, ½) the point faces
    /// +z with s along +x, t along +y, normal +z, as on the plane. The direction of
    /// increasing s is `(cos φ, 0, −sin φ)` everywhere, at the poles too (there ∂P/∂s
    /// vanishes; this is its limit direction).
    Sphere {
        /// Radius in model units, centred on the origin.
        radius: f64,
    },
    /// Axis = model z. `φ = 2π·s` around the axis, `θ = 2π·t` around the tube:
    /// `P = ((R + r·cos θ)·cos φ, (R + r·cos θ)·sin φ, r·sin θ)`, outward normal
    /// `(cos θ cos φ, cos θ sin φ, sin θ)`, increasing s along `(−sin φ, cos φ, 0)`,
    /// increasing t along `(−sin θ cos φ, −sin θ sin φ, cos θ)`.
    Torus {
        /// From the axis to the tube's centre line.
        major_radius: f64,
        /// The tube's radius.
        minor_radius: f64,
    },
}

impl Surface {
    /// The surface a mesh spec tessellates; `None` for a mesh file, whose triangles
    /// are all there is.
    pub fn from_spec(spec: &MeshSpec) -> Option<Surface> {
        Some(match *spec {
            MeshSpec::Plane { min, max, .. } => {
                Surface::Plane { min: DVec2::from_array(min), max: DVec2::from_array(max) }
            }
            MeshSpec::Sphere { radius, .. } => Surface::Sphere { radius },
            MeshSpec::Torus { major_radius, minor_radius, .. } => Surface::Torus { major_radius, minor_radius },
            MeshSpec::File(_) => return None,
        })
    }

    /// The (s, t) rectangle the mesh covers: `(min, max)` for the plane, `[0,1]²` otherwise.
    pub fn param_range(&self) -> (DVec2, DVec2) {
        match *self {
            Surface::Plane { min, max } => (min, max),
            _ => (DVec2::ZERO, DVec2::ONE),
        }
    }

    /// The point at (s, t).
    pub fn point(&self, s: f64, t: f64) -> DVec3 {
        match *self {
            Surface::Plane { .. } => DVec3::new(s, t, 0.0),
            Surface::Sphere { radius } => radius * sphere_direction(s, t),
            Surface::Torus { major_radius, minor_radius } => {
                let (sin_phi, cos_phi) = (TAU * s).sin_cos();
                let (sin_theta, cos_theta) = (TAU * t).sin_cos();
                let ring = major_radius + minor_radius * cos_theta;
                DVec3::new(ring * cos_phi, ring * sin_phi, minor_radius * sin_theta)
            }
        }
    }

    /// `∂P/∂s` at (s, t) (zero at the sphere's poles).
    pub fn dp_ds(&self, s: f64, t: f64) -> DVec3 {
        match *self {
            Surface::Plane { .. } => DVec3::X,
            Surface::Sphere { radius } => {
                let (sin_phi, cos_phi) = (TAU * s).sin_cos();
                let cos_lambda = (PI * (t - 0.5)).cos();
                TAU * radius * cos_lambda * DVec3::new(cos_phi, 0.0, -sin_phi)
            }
            Surface::Torus { major_radius, minor_radius } => {
                let (sin_phi, cos_phi) = (TAU * s).sin_cos();
                let ring = major_radius + minor_radius * (TAU * t).cos();
                TAU * ring * DVec3::new(-sin_phi, cos_phi, 0.0)
            }
        }
    }

    /// `∂P/∂t` at (s, t).
    pub fn dp_dt(&self, s: f64, t: f64) -> DVec3 {
        match *self {
            Surface::Plane { .. } => DVec3::Y,
            Surface::Sphere { radius } => {
                let (sin_phi, cos_phi) = (TAU * s).sin_cos();
                let (sin_lambda, cos_lambda) = (PI * (t - 0.5)).sin_cos();
                PI * radius * DVec3::new(-sin_lambda * sin_phi, cos_lambda, -sin_lambda * cos_phi)
            }
            Surface::Torus { minor_radius, .. } => {
                let (sin_phi, cos_phi) = (TAU * s).sin_cos();
                let (sin_theta, cos_theta) = (TAU * t).sin_cos();
                TAU * minor_radius * DVec3::new(-sin_theta * cos_phi, -sin_theta * sin_phi, cos_theta)
            }
        }
    }

    /// The orthonormal, right-handed frame at (s, t): `tangent_s` the unit direction of
    /// increasing s (the analytic limit at the sphere's poles), `normal` the outward
    /// unit normal, `tangent_t = normal × tangent_s` (handedness +1).
    pub fn frame(&self, s: f64, t: f64) -> Frame {
        let (tangent_s, normal) = match *self {
            Surface::Plane { .. } => (DVec3::X, DVec3::Z),
            Surface::Sphere { .. } => {
                let (sin_phi, cos_phi) = (TAU * s).sin_cos();
                (DVec3::new(cos_phi, 0.0, -sin_phi), sphere_direction(s, t))
            }
            Surface::Torus { .. } => {
                let (sin_phi, cos_phi) = (TAU * s).sin_cos();
                let (sin_theta, cos_theta) = (TAU * t).sin_cos();
                (DVec3::new(-sin_phi, cos_phi, 0.0), DVec3::new(cos_theta * cos_phi, cos_theta * sin_phi, sin_theta))
            }
        };
        Frame::new(tangent_s, normal.cross(tangent_s), normal)
    }
}

/// Unit vector of the sphere at (s, t): `(cos λ·sin φ, sin λ, cos λ·cos φ)`.
fn sphere_direction(s: f64, t: f64) -> DVec3 {
    let (sin_phi, cos_phi) = (TAU * s).sin_cos();
    let (sin_lambda, cos_lambda) = (PI * (t - 0.5)).sin_cos();
    DVec3::new(cos_lambda * sin_phi, sin_lambda, cos_lambda * cos_phi)
}
