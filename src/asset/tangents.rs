//! Tangents: taken from the file, or generated with MikkTSpace (`bevy_mikktspace`, a
//! port of the reference `mikktspace.c` that gives its results bit for bit).
//!
//! MikkTSpace's bitangent is the direction of increasing v of the coordinates it is
//! given, and its sign `w` makes `w·cross(n, t)` that bitangent. It is fed the
//! project's (s, t) unchanged, so its tangent is the direction of increasing s, its
//! bitangent the direction of increasing t, and its sign is the project's `w` as it
//! is: no flip here. glTF's `w` is the opposite sign, because glTF's bitangent points
//! up the image (decreasing t): the glTF Sample Viewer, three.js
//! (`computeMikkTSpaceTangents(…, negateSign = true)`) and Bevy run MikkTSpace on
//! glTF's UVs and then negate its sign to get glTF's `w`; the glTF loader negates
//! the file's `w` on the way in for the same reason (see the frame table in
//! [`crate::asset`]).
//!
//! It runs per corner on the unwelded triangles (mikktspace.h: "DO NOT use an already
//! existing index list"), with the angular threshold off (`genTangSpaceDefault`).
//! Where a corner gets no tangent (a degenerate triangle with no neighbour to borrow
//! from: zero area in (s, t) or in space), it gets what `mikktspace.c` writes there:
//! tangent (1, 0, 0), bitangent (0, 1, 0), orientation not preserved, so `w = −1`.

use super::error::ErrorKind;
use super::geometry::Corners;

/// Where tangents come from (`mesh.tangents` in a scene).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum TangentMode {
    /// The file's, where it has them; generated (MikkTSpace) where it has not.
    #[default]
    Auto,
    /// Always generated, ignoring any in the file.
    Mikktspace,
    /// The file's; an error where it has none.
    File,
}

/// Where a mesh's normals or tangents came from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Provenance {
    /// Read from the file.
    File,
    /// Computed by the loader.
    Generated,
}

/// MikkTSpace tangents, one per corner of the triangle list (`positions`, `normals`
/// and `st` are per corner, three per triangle), in the project's convention:
/// `xyz` the unit direction of increasing s (made perpendicular to the normal), `w`
/// such that `w·cross(normal, xyz)` is the direction of increasing t.
///
/// All three slices must be the same length, a multiple of 3; a shorter one is read
/// as if its missing corners were degenerate.
pub fn mikktspace_tangents(positions: &[[f32; 3]], normals: &[[f32; 3]], st: &[[f32; 2]]) -> Vec<[f32; 4]> {
    let corners = positions.len().min(normals.len()).min(st.len()) / 3 * 3;
    let mut geometry = Mikk { positions, normals, st, tangents: vec![FALLBACK; positions.len() / 3 * 3] };
    geometry.tangents.truncate(corners);
    // Its error type has no values in bevy_mikktspace 1.0 (it cannot fail).
    let _ = bevy_mikktspace::generate_tangents(&mut geometry);
    let mut tangents = geometry.tangents;
    tangents.resize(positions.len() / 3 * 3, FALLBACK);
    tangents
}

/// What `mikktspace.c` writes for a corner it could not give a tangent.
const FALLBACK: [f32; 4] = [1.0, 0.0, 0.0, -1.0];

struct Mikk<'a> {
    positions: &'a [[f32; 3]],
    normals: &'a [[f32; 3]],
    st: &'a [[f32; 2]],
    tangents: Vec<[f32; 4]>,
}

impl bevy_mikktspace::Geometry for Mikk<'_> {
    fn num_faces(&self) -> usize {
        self.tangents.len() / 3
    }
    fn num_vertices_of_face(&self, _face: usize) -> usize {
        3
    }
    fn position(&self, face: usize, vert: usize) -> [f32; 3] {
        self.positions[face * 3 + vert]
    }
    fn normal(&self, face: usize, vert: usize) -> [f32; 3] {
        self.normals[face * 3 + vert]
    }
    fn tex_coord(&self, face: usize, vert: usize) -> [f32; 2] {
        self.st[face * 3 + vert]
    }
    fn set_tangent(&mut self, tangent: Option<bevy_mikktspace::TangentSpace>, face: usize, vert: usize) {
        self.tangents[face * 3 + vert] = tangent.map_or(FALLBACK, |t| t.tangent_encoded());
    }
}

/// Gives `corners` their tangents as `mode` asks, and says where they came from.
/// `at` names the primitive for an error. Normals must be there already; missing
/// (s, t) are read as all zero (every triangle degenerate: the fallback tangent).
pub(crate) fn resolve(corners: &mut Corners, mode: TangentMode, at: &str) -> Result<Provenance, ErrorKind> {
    match (mode, corners.tangents.is_some()) {
        (TangentMode::File, false) => {
            return Err(ErrorKind::Missing(format!(
                "{at} has no tangents, and tangents = \"file\" requires them (\"auto\" generates them)"
            )))
        }
        (TangentMode::File | TangentMode::Auto, true) => {
            // glTF requires w = ±1; take the sign of anything else.
            for t in corners.tangents.iter_mut().flatten() {
                t[3] = if t[3] < 0.0 { -1.0 } else { 1.0 };
            }
            return Ok(Provenance::File);
        }
        _ => {}
    }
    let normals = corners.normals.as_deref().unwrap_or(&[]);
    let zeros;
    let st = match corners.st.as_deref() {
        Some(st) => st,
        None => {
            zeros = vec![[0.0; 2]; corners.positions.len()];
            &zeros
        }
    };
    corners.tangents = Some(mikktspace_tangents(&corners.positions, normals, st));
    Ok(Provenance::Generated)
}
