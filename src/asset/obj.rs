//! Wavefront OBJ meshes, through `tobj` (triangulated, one index per vertex).
//!
//! The file is read whole (bounded by `max_file_bytes`) and checked line by line
//! before `tobj` sees it, so that an error names its line and nothing is allocated
//! for more corners than the limits allow: every `v`, `vt` and `vn` must parse and
//! be finite, every face corner must name existing elements (1-based, or negative
//! for "counted back from here"), and either every face corner has a `vt` (and a
//! `vn`) or none has. Lines, points, groups, smoothing groups and materials are
//! ignored (the `.mtl` is not read: a scene names its normal map itself).
//!
//! OBJ's texture origin is the image's bottom-left, so `(s, t) = (u, 1 − v)`
//! (exact for `v ≥ ½` and for dyadic fractions such as `k/2ⁿ`; otherwise within half
//! an f32 ulp of 1). An OBJ file has no tangents: `tangents = "file"` is an error.

use super::error::{show, AssetError, ErrorKind, Limits};
use super::files::read_limited;
use super::geometry::Corners;
use super::{Assembly, LoadedMesh, MeshOptions};
use std::path::Path;

/// Loads an OBJ file: every object and group, one [`super::Primitive`] per `tobj` model.
pub fn load_obj(path: &Path, options: &MeshOptions) -> Result<LoadedMesh, AssetError> {
    let fail = |kind| AssetError::new(path, kind);
    if options.texcoord != 0 {
        return Err(fail(ErrorKind::Missing(format!(
            "an OBJ file has one set of texture coordinates, and texcoord = {} asks for another",
            options.texcoord
        ))));
    }
    if options.scene.is_some() || options.node.is_some() {
        return Err(fail(ErrorKind::Unsupported("choosing a scene or a node (an OBJ file has neither)".into())));
    }
    let bytes = read_limited(path, &options.limits)?;
    let text = std::str::from_utf8(&bytes)
        .map_err(|e| fail(ErrorKind::Obj(format!("not UTF-8 text (at byte {})", e.valid_up_to()))))?;
    let corners = check(text, &options.limits).map_err(fail)?;
    Limits::check("the number of corners", "max_vertices", options.limits.max_vertices, corners).map_err(fail)?;
    Limits::check("the number of indices", "max_indices", options.limits.max_indices, corners).map_err(fail)?;

    let load_options =
        tobj::LoadOptions { triangulate: true, single_index: true, ignore_points: true, ignore_lines: true };
    let (models, _materials) =
        tobj::load_obj_buf(&mut std::io::Cursor::new(&bytes), &load_options, |_| Ok(Default::default()))
            .map_err(|e| fail(ErrorKind::Obj(e.to_string())))?;

    let mut assembly = Assembly::new(path);
    for model in &models {
        let m = &model.mesh;
        let count = m.positions.len() / 3;
        let name = format!("object \"{}\"", model.name);
        let consistent = |len: usize, n: usize| len == 0 || len == n * count;
        if !consistent(m.texcoords.len(), 2) || !consistent(m.normals.len(), 3) {
            return Err(fail(ErrorKind::Obj(format!(
                "{name}: some corners have texture coordinates or normals and others not"
            ))));
        }
        let corner = |i: &u32| *i as usize;
        let positions = m.indices.iter().map(corner).map(|i| [0, 1, 2].map(|k| m.positions[3 * i + k])).collect();
        let st = (!m.texcoords.is_empty()).then(|| {
            m.indices.iter().map(corner).map(|i| [m.texcoords[2 * i], 1.0 - m.texcoords[2 * i + 1]]).collect()
        });
        let normals = (!m.normals.is_empty()).then(|| {
            m.indices.iter().map(corner).map(|i| super::unit([0, 1, 2].map(|k| m.normals[3 * i + k]))).collect()
        });
        let corners = Corners { positions, normals, st, tangents: None };
        if corners.triangles() > 0 {
            assembly.add(corners, name, options.tangents, None, glam::DMat4::IDENTITY).map_err(fail)?;
        }
    }
    assembly.finish()
}

/// Checks the text line by line (see the module notes) and returns the number of
/// triangle corners the faces make (a face of k corners makes k − 2 triangles).
fn check(text: &str, limits: &Limits) -> Result<u64, ErrorKind> {
    let mut totals = [0u64; 3];
    for (n, line) in lines(text) {
        let mut words = line.split_whitespace();
        let (kind, need, attribute) = match words.next() {
            Some("v") => (0, 3, "position"),
            Some("vt") => (1, 2, "texture coordinate"),
            Some("vn") => (2, 3, "normal"),
            _ => continue,
        };
        let values: Vec<f32> = words
            .take(need)
            .map(|w| w.parse::<f32>())
            .collect::<Result<_, _>>()
            .map_err(|_| ErrorKind::Obj(format!("line {n}: cannot read the {attribute}: {line:?}")))?;
        if values.len() < need {
            return Err(ErrorKind::Obj(format!("line {n}: a {attribute} needs {need} numbers: {line:?}")));
        }
        if values.iter().any(|v| !v.is_finite()) {
            return Err(ErrorKind::NotFinite {
                at: format!("line {n}"),
                attribute,
                vertex: totals[kind] + 1,
                value: show(&values),
            });
        }
        totals[kind] += 1;
        Limits::check("the number of positions", "max_vertices", limits.max_vertices, totals[0])?;
    }

    let mut so_far = [0u64; 3];
    let mut corners = 0u64;
    // Whether the faces so far have vt / vn: the first face decides.
    let mut has: Option<[bool; 2]> = None;
    for (n, line) in lines(text) {
        let mut words = line.split_whitespace();
        match words.next() {
            Some("v") => so_far[0] += 1,
            Some("vt") => so_far[1] += 1,
            Some("vn") => so_far[2] += 1,
            Some("f") => {
                let face: Vec<&str> = words.collect();
                if face.len() < 3 {
                    return Err(ErrorKind::Obj(format!("line {n}: a face needs 3 corners or more: {line:?}")));
                }
                for corner in &face {
                    let mut parts = corner.split('/');
                    let mut present = [false; 2];
                    for (k, part) in (0..3).zip(parts.by_ref()) {
                        if part.is_empty() && k > 0 {
                            continue;
                        }
                        let index: i64 = part
                            .parse()
                            .map_err(|_| ErrorKind::Obj(format!("line {n}: cannot read the face corner {corner:?}")))?;
                        let count = if index < 0 { so_far[k] } else { totals[k] };
                        if index == 0 || index.unsigned_abs() > count {
                            let what = ["position", "texture coordinate", "normal"][k];
                            return Err(ErrorKind::IndexOutOfRange {
                                at: format!("line {n}, {what} of face corner {corner:?}"),
                                index: index.unsigned_abs(),
                                count,
                            });
                        }
                        if k > 0 {
                            present[k - 1] = true;
                        }
                    }
                    if parts.next().is_some() {
                        return Err(ErrorKind::Obj(format!("line {n}: cannot read the face corner {corner:?}")));
                    }
                    match has {
                        None => has = Some(present),
                        Some(h) if h != present => {
                            let what = if h[0] != present[0] { "texture coordinates (vt)" } else { "normals (vn)" };
                            return Err(ErrorKind::Obj(format!(
                                "line {n}: some face corners have {what} and others not (face corner {corner:?})"
                            )));
                        }
                        _ => {}
                    }
                }
                corners += 3 * (face.len() as u64 - 2);
                Limits::check("the number of corners", "max_vertices", limits.max_vertices, corners)?;
            }
            _ => {}
        }
    }
    Ok(corners)
}

/// The lines with their 1-based numbers, comments and surrounding space removed.
fn lines(text: &str) -> impl Iterator<Item = (usize, &str)> {
    text.lines().enumerate().map(|(i, line)| (i + 1, line.split('#').next().unwrap_or("").trim()))
}
