//! Tangents and the frame conventions: MikkTSpace against tangents worked out by
//! hand, which way t runs in an image, mirrored and rotated UV islands lighting like
//! their twin, and green-down maps.

use super::common::Rng;
use super::support::{load, repo};
use bumpmap::asset::bvh::Bvh;
use bumpmap::asset::geometry::Corners;
use bumpmap::asset::mipmap::MipChain;
use bumpmap::asset::normal_map::{Green, NormalEncoding};
use bumpmap::asset::sampler::{Filter, MipmapMode, Sampler, Wrap};
use bumpmap::asset::tangents::mikktspace_tangents;
use bumpmap::asset::texture::{decode_png, load_texture, Role, Texture};
use bumpmap::asset::Limits;
use bumpmap::math::camera::Ray;
use bumpmap::math::frame::Frame;
use bumpmap::math::mesh::Mesh;
use glam::{DMat2, DVec2, DVec3};
use std::f64::consts::TAU;

fn v3(a: [f32; 3]) -> DVec3 {
    DVec3::from_array(a.map(f64::from))
}

/// Positions, normals and (s, t) of a mesh's corners.
type CornerArrays = (Vec<[f32; 3]>, Vec<[f32; 3]>, Vec<[f32; 2]>);

/// A 3×3 grid of quads over [0, 1]² in z = 0, as corners, with `st(x, y)`.
fn grid(st: impl Fn(f64, f64) -> DVec2) -> CornerArrays {
    let mut c = Corners::default();
    c.push_flat_grid([0.0, 0.0], 1.0, 3, |x, y| st(x as f64, y as f64).as_vec2().to_array());
    (c.positions, c.normals.unwrap(), c.st.unwrap())
}

#[test]
fn mikktspace_on_an_affine_uv_map_gives_the_direction_of_dp_ds_and_the_handedness_of_dp_dt() {
    // (s, t) = A·(x, y) + c with a sheared A: P = A⁻¹·((s, t) − c), so ∂P/∂s and
    // ∂P/∂t are the columns of A⁻¹ = [[0.75, −0.25], [0.125, 0.5]] / det A.
    let a = DMat2::from_cols(DVec2::new(0.5, -0.125), DVec2::new(0.25, 0.75));
    for mirror in [1.0, -1.0] {
        // Mirrored: s negated.
        let a = DMat2::from_diagonal(DVec2::new(mirror, 1.0)) * a;
        let (p, n, st) = grid(|x, y| a * DVec2::new(x, y) + DVec2::new(0.1, 0.2));
        let tangents = mikktspace_tangents(&p, &n, &st);
        let inverse = a.inverse();
        let (dp_ds, dp_dt) = (inverse.x_axis.extend(0.0), inverse.y_axis.extend(0.0));
        let expected = dp_ds.normalize();
        // w: the sign that makes w·cross(N, tangent) point along ∂P/∂t.
        let w = DVec3::Z.cross(expected).dot(dp_dt).signum();
        assert_eq!(w, mirror, "mirroring s flips the handedness");
        for (k, t) in tangents.iter().enumerate() {
            let got = DVec3::new(t[0] as f64, t[1] as f64, t[2] as f64);
            assert!((got - expected).length() < 1e-6, "corner {k}: {got} vs {expected}");
            assert_eq!(t[3] as f64, w, "corner {k}");
        }
    }
}

#[test]
fn mikktspace_on_a_cylinder_gives_the_circles_tangent_at_every_vertex() {
    // 16 segments around the z axis, z from 0 to 1, normals radial, (s, t) = (φ/2π, 1 − z).
    let seg = 16;
    let (mut p, mut n, mut st) = (Vec::new(), Vec::new(), Vec::new());
    let at = |k: u32, z: f64| {
        let phi = TAU * k as f64 / seg as f64;
        (
            DVec3::new(phi.cos(), phi.sin(), z),
            DVec3::new(phi.cos(), phi.sin(), 0.0),
            DVec2::new(k as f64 / seg as f64, 1.0 - z),
        )
    };
    for k in 0..seg {
        let quad = [at(k, 0.0), at(k + 1, 0.0), at(k + 1, 1.0), at(k, 1.0)];
        for c in [0, 1, 2, 0, 2, 3] {
            p.push(quad[c].0.as_vec3().to_array());
            n.push(quad[c].1.as_vec3().to_array());
            st.push(quad[c].2.as_vec2().to_array());
        }
    }
    let tangents = mikktspace_tangents(&p, &n, &st);
    let mut worst = 0.0f64;
    for (k, t) in tangents.iter().enumerate() {
        let phi = (p[k][1] as f64).atan2(p[k][0] as f64);
        // ∂P/∂s ∝ (−sin φ, cos φ, 0); t runs down z: −z = w·cross(radial, that) = w·(+z), w = −1.
        let expected = DVec3::new(-phi.sin(), phi.cos(), 0.0);
        worst = worst.max((DVec3::new(t[0] as f64, t[1] as f64, t[2] as f64) - expected).length());
        assert_eq!(t[3], -1.0, "corner {k}");
    }
    assert!(worst < 1e-6, "worst tangent error {worst}");
}

#[test]
fn t_runs_down_the_image_and_a_green_up_texel_tilts_toward_the_top_of_an_upright_image() {
    // Rows hold 0, 1/3, 2/3, 1 from the top: increasing t reads them in that order.
    let rows = Texture::from_fn(1, 4, |_, y| [y as f32 / 3.0, 0.0, 0.0, 1.0]);
    let chain = MipChain::single(rows);
    let nearest = Sampler { mag_filter: Filter::Nearest, min_filter: Filter::Nearest, ..Sampler::default() };
    for row in 0..4 {
        let v = nearest.sample_lod(&chain, DVec2::new(0.5, (row as f64 + 0.5) / 4.0), 0.0).x;
        assert_eq!(v, (row as f32 / 3.0) as f64);
    }
    // The plane asset shows its map upright: t = 0 on its top edge (y = +1).
    let plane = load(&repo("assets/plane/plane.gltf")).mesh;
    for v in &plane.vertices {
        assert_eq!(v.st[1], (1.0 - v.position[1]) / 2.0, "{v:?}");
        assert_eq!(v.tangent, [1.0, 0.0, 0.0, -1.0], "t down the image: w = −1");
    }
    // The file's own TANGENT.w is +1 (an unmirrored glTF island).
    let json: serde_json::Value =
        serde_json::from_slice(&std::fs::read(repo("assets/plane/plane.gltf")).unwrap()).unwrap();
    let accessor =
        &json["accessors"][json["meshes"][0]["primitives"][0]["attributes"]["TANGENT"].as_u64().unwrap() as usize];
    let offset =
        json["bufferViews"][accessor["bufferView"].as_u64().unwrap() as usize]["byteOffset"].as_u64().unwrap() as usize;
    let bin = std::fs::read(repo("assets/plane/plane.bin")).unwrap();
    let w_gltf = f32::from_le_bytes(bin[offset + 12..offset + 16].try_into().unwrap()) as f64;
    assert_eq!(w_gltf, 1.0);
    // A texel pointing up the image, (½, 1, ½), green up: the normal points up the
    // quad (+y), through the project's frame and through glTF's formula alike.
    let v = plane.vertices[0];
    let up = NormalEncoding::default().decode(DVec3::new(0.5, 1.0, 0.5));
    let project = Frame::from_normal_tangent(v3(v.normal), DVec3::X, v.tangent[3] as f64).to_eye(up);
    let gltf_bitangent = w_gltf * v3(v.normal).cross(DVec3::X);
    assert_eq!(project, DVec3::Y);
    assert_eq!(gltf_bitangent, DVec3::Y);
}

/// What the eye convention uses at model point (x, y) of a flat mesh in z = 0: the
/// ray straight down, the hit's barycentric (s, t), normal and tangent, the
/// bitangent rebuilt from the interpolated (unnormalized) normal and tangent, and
/// the map sampled bilinearly there. `w_sign` multiplies the vertex handedness (−1
/// plays glTF's w into the project's formula, the classic mistake).
fn frame_and_texel(mesh: &Mesh, bvh: &Bvh, map: &MipChain, x: f64, y: f64, w_sign: f64) -> (Frame, DVec3) {
    let ray = Ray { origin: DVec3::new(x, y, 1.0), direction: DVec3::NEG_Z };
    let hit = bvh.intersect(&ray, 0.0, 2.0).unwrap_or_else(|| panic!("no hit at ({x}, {y})"));
    let tri = &mesh.indices[3 * hit.triangle as usize..][..3];
    let vs = [0, 1, 2].map(|k| mesh.vertices[tri[k] as usize]);
    let b = hit.barycentric.to_array();
    let mix = |f: &dyn Fn(&bumpmap::math::mesh::Vertex) -> DVec3| (0..3).map(|k| b[k] * f(&vs[k])).sum::<DVec3>();
    let normal = mix(&|v| v3(v.normal));
    let tangent = mix(&|v| DVec3::new(v.tangent[0] as f64, v.tangent[1] as f64, v.tangent[2] as f64));
    let st = mix(&|v| DVec3::new(v.st[0] as f64, v.st[1] as f64, 0.0)).truncate();
    let w = vs[0].tangent[3] as f64 * w_sign;
    let sampler = Sampler { wrap_s: Wrap::ClampToEdge, wrap_t: Wrap::ClampToEdge, ..Sampler::default() };
    (Frame::new(tangent, w * normal.cross(tangent), normal), sampler.sample_lod(map, st, 0.0).truncate())
}

/// The eye-space normal a frame and a green-up texel give.
fn lit(frame: &Frame, texel: DVec3) -> DVec3 {
    frame.to_eye(NormalEncoding::default().decode(texel)).normalize()
}

#[test]
fn mirrored_and_rotated_tiles_light_like_the_unrotated_tile() {
    let loaded = load(&repo("assets/mirrored/mirrored.glb"));
    let mesh = &loaded.mesh;
    let bvh = Bvh::build(mesh).unwrap();
    let map = MipChain::single(
        load_texture(&repo("assets/tiles/tiles-normal.png"), Role::NormalMap, &Limits::default()).unwrap(),
    );
    // The bottom row is unmirrored (glTF w = +1, w = −1 here), the top row mirrored.
    for v in &mesh.vertices {
        let mirrored = v.position[1] > 1.2;
        assert_eq!(v.tangent[3], if mirrored { 1.0 } else { -1.0 }, "{v:?}");
    }
    let (mut worst, mut wrong_w, mut frozen) = (0.0f64, 0.0f64, 0.0f64);
    for tile in 0..8 {
        let (x0, y0) = (1.25 * (tile % 4) as f64, 1.25 * (tile / 4) as f64);
        for j in 0..9 {
            for i in 0..9 {
                let (x, y) = (0.06 + 0.11 * i as f64, 0.06 + 0.11 * j as f64);
                let (twin_frame, twin_texel) = frame_and_texel(mesh, &bvh, &map, x, y, 1.0);
                let twin = lit(&twin_frame, twin_texel);
                let (frame, texel) = frame_and_texel(mesh, &bvh, &map, x0 + x, y0 + y, 1.0);
                worst = worst.max((lit(&frame, texel) - twin).length());
                if tile >= 4 {
                    let (flipped, texel) = frame_and_texel(mesh, &bvh, &map, x0 + x, y0 + y, -1.0);
                    wrong_w = wrong_w.max((lit(&flipped, texel) - twin).length());
                }
                if tile == 1 {
                    // The quarter-turned tile lit with the first tile's frame, not its own.
                    frozen = frozen.max((lit(&twin_frame, texel) - twin).length());
                }
            }
        }
    }
    // The baked map is symmetric under these turns and mirrors texel for texel (8-bit
    // rounding could break a tie differently on the two sides; none does), so the
    // tiles agree to rounding: measured 8.4e-8.
    assert!(worst < 1e-6, "worst difference from the unrotated tile {worst}");
    // The check can fail: glTF's w used as the project's, or a frame that does not
    // turn with the UVs, is far off.
    assert!(wrong_w > 0.1, "{wrong_w}");
    assert!(frozen > 0.1, "{frozen}");
}

#[test]
fn green_down_on_a_green_flipped_map_equals_green_up_on_the_original() {
    let path = repo("assets/tiles/tiles-normal.png");
    let limits = Limits::default();
    let original = load_texture(&path, Role::NormalMap, &limits).unwrap();
    // The same map with its green channel flipped, as an 8-bit PNG: g → 255 − g.
    let mut samples = Vec::new();
    for t in &original.texels {
        samples.extend([t[0], 1.0 - t[1], t[2]].map(|c| (c * 255.0).round() as u8));
    }
    let mut png = Vec::new();
    let mut e = png::Encoder::new(&mut png, original.width, original.height);
    e.set_color(png::ColorType::Rgb);
    e.set_depth(png::BitDepth::Eight);
    let mut w = e.write_header().unwrap();
    w.write_image_data(&samples).unwrap();
    w.finish().unwrap();
    let flipped = decode_png(&png, &path, Role::NormalMap, &limits).unwrap();
    let (a, b) = (MipChain::generate(original), MipChain::generate(flipped));
    let up = NormalEncoding::default();
    let down = NormalEncoding { green: Green::Down, ..up };
    let sampler = Sampler { mipmap_mode: MipmapMode::Linear, ..Sampler::default() };
    let mut rng = Rng::new(7);
    let mut worst = 0.0f64;
    for _ in 0..500 {
        let st = DVec2::new(rng.range(-0.5, 1.5), rng.range(-0.5, 1.5));
        let (dx, dy) = (
            DVec2::new(rng.range(-0.05, 0.05), rng.range(-0.05, 0.05)),
            DVec2::new(rng.range(-0.05, 0.05), rng.range(-0.05, 0.05)),
        );
        let n_up = up.decode(sampler.sample(&a, st, dx, dy).truncate());
        let n_down = down.decode(sampler.sample(&b, st, dx, dy).truncate());
        worst = worst.max((n_up - n_down).length());
    }
    // 255 − g and 1 − g/255 round to f32 differently by at most an ulp.
    assert!(worst < 1e-6, "{worst}");
}

#[test]
fn a_triangle_degenerate_in_uv_takes_the_tangent_of_its_neighbour_as_mikktspace_documents() {
    // A: (0,0) (1,0) (0,1) with the image upright; B: (1,0) (1,1) (0,1) whose (s, t)
    // are collinear, (1,1) (½,½) (0,0): zero area in UV. They share the edge (1,0)–(0,1).
    let p = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [1.0, 1.0, 0.0], [0.0, 1.0, 0.0]];
    let st = [[0.0, 1.0], [1.0, 1.0], [0.0, 0.0], [1.0, 1.0], [0.5, 0.5], [0.0, 0.0]];
    let n = [[0.0, 0.0, 1.0]; 6];
    let t = mikktspace_tangents(&p, &n, &st);
    for (corner, tangent) in t[..3].iter().enumerate() {
        assert_eq!(*tangent, [1.0, 0.0, 0.0, -1.0], "A, corner {corner}");
    }
    // B's corners on the shared edge inherit A's tangent space.
    assert_eq!(t[3], t[1]);
    assert_eq!(t[5], t[2]);
    assert!(t.iter().all(|t| t.iter().all(|c| c.is_finite())));
}
