//! Writes the assets bumpmap ships, under `assets/`, from known height fields (the
//! project's own f64 bump math, `math::bump`), so that nothing is downloaded:
//! `cargo run --example make_assets`. The output is deterministic; the files are
//! committed, and `tests/pure/assets` checks what they hold.
//!
//! Each mesh is built as a tool would export it: positions, normals and UVs, with
//! MikkTSpace tangents (written as glTF `TANGENT` where the asset supplies them).
//! UVs put the image upright: `(u, v) = (s, 1 − t)` of the surface's own parameters
//! (t up), so each map is baked with the surface's bump normal
//! `n = bump::normal(s, t)` turned into the project's frame, whose t runs down the
//! image: `(n.x, −n.y, n.z)`, then encoded green up (glTF).
//!
//! - `plane/`: a normal-mapped plane (planar ripple), as `.gltf` + `.bin` + `.png`,
//!   `.glb`, a data-URI `.gltf`, and an `.obj` of the same mesh without tangents;
//! - `tiles/`: four tiles whose UVs are rotated by 0°, 90°, 180° and 270°, sharing a
//!   radial-ripple map that is symmetric under those rotations, so each lights like
//!   the first; `.gltf` with supplied tangents, `.obj` of the same mesh without;
//! - `mirrored/`: the four tiles and, above them, their mirror images in u (glTF
//!   `w = −1`), `.glb`;
//! - `torus/`: a torus with a baked map of the Orange Book bumps, `.glb`.

use bumpmap::asset::geometry::Corners;
use bumpmap::asset::normal_map::{bake_png, NormalEncoding};
use bumpmap::asset::write::{gltf_files, obj_text, write_files, GltfAsset, Image, IndexType, Layout};
use bumpmap::asset::{from_corners, TangentMode};
use bumpmap::math::bump;
use bumpmap::math::mesh::Mesh;
use bumpmap::scene::{BumpPattern, MeshSpec};
use glam::{DVec2, DVec3};
use std::error::Error;
use std::path::Path;

type Result<T> = std::result::Result<T, Box<dyn Error>>;

/// A map texel's normal in the project's frame, for a bump over the surface's own
/// (s, t) with t up, at the project's `st` (t down): `(s, t_up) = (st.x, 1 − st.y)`.
fn baked(pattern: BumpPattern) -> impl Fn(DVec2) -> DVec3 {
    move |st| {
        let n = bump::normal(&pattern, st.x, 1.0 - st.y);
        DVec3::new(n.x, -n.y, n.z)
    }
}

/// The image upright on a tile: u along +x, v down from the top edge.
fn upright(x: f32, y: f32) -> [f32; 2] {
    [x, 1.0 - y]
}

/// `uv` turned by `quarter_turns` × 90° about the image centre.
fn turned(uv: [f32; 2], quarter_turns: u32) -> [f32; 2] {
    let [mut u, mut v] = uv;
    for _ in 0..quarter_turns {
        (u, v) = (1.0 - v, u);
    }
    [u, v]
}

fn mesh(corners: Corners, name: &str) -> Result<Mesh> {
    Ok(from_corners(corners, name, TangentMode::Mikktspace)?.mesh)
}

fn write_gltf(dir: &Path, asset: &GltfAsset, layouts: &[Layout]) -> Result<()> {
    for &layout in layouts {
        let files = gltf_files(asset, layout)?;
        // The embedded variant shares the name of the separate one: give it its own.
        let files: Vec<(String, Vec<u8>)> = if layout == Layout::Embedded {
            files.into_iter().map(|(n, b)| (n.replace(".gltf", "-embedded.gltf"), b)).collect()
        } else {
            files
        };
        for path in write_files(dir, &files)? {
            println!("{}", path.display());
        }
    }
    Ok(())
}

fn write_obj(dir: &Path, mesh: &Mesh, name: &str) -> Result<()> {
    let path = dir.join(format!("{name}.obj"));
    bumpmap::output::write_file(&path, obj_text(mesh, name).as_bytes())?;
    println!("{}", path.display());
    Ok(())
}

fn main() -> Result<()> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets");

    // The plane: [-1, 1]², 4×4 cells, a planar ripple at 30°.
    let ripple = BumpPattern::RipplePlanar { amplitude: 0.01, period: 0.25, angle_deg: 30.0, time: 0.0 };
    let png = bake_png(128, 128, 8, &NormalEncoding::default(), baked(ripple))?;
    let mut corners = Corners::default();
    corners.push_flat_grid([-1.0, -1.0], 2.0, 4, upright);
    let plane = mesh(corners, "plane")?;
    let dir = root.join("plane");
    let normal = Image { file_name: "plane-normal.png", png: &png };
    let asset = GltfAsset {
        name: "plane",
        mesh: &plane,
        tangents: true,
        indices: IndexType::U16,
        normal_map: Some((normal, 1.0)),
        base_color: None,
    };
    write_gltf(&dir, &asset, &[Layout::Separate, Layout::Binary, Layout::Embedded])?;
    write_obj(&dir, &plane, "plane")?;

    // Tiles: four 1×1 tiles in a row, 2×2 cells each, UVs turned by 0..3 quarter turns.
    let radial = BumpPattern::RippleRadial { amplitude: 0.004, period: 0.125, center: [0.5, 0.5], time: 0.0 };
    let tiles_png = bake_png(128, 128, 8, &NormalEncoding::default(), baked(radial))?;
    let row = |corners: &mut Corners, y0: f32, mirror: bool| {
        for k in 0..4 {
            corners.push_flat_grid([1.25 * k as f32, y0], 1.0, 2, |x, y| {
                let [u, v] = turned(upright(x, y), k);
                if mirror {
                    [1.0 - u, v]
                } else {
                    [u, v]
                }
            });
        }
    };
    let mut corners = Corners::default();
    row(&mut corners, 0.0, false);
    let tiles = mesh(corners, "tiles")?;
    let dir = root.join("tiles");
    let normal = Image { file_name: "tiles-normal.png", png: &tiles_png };
    let asset = GltfAsset {
        name: "tiles",
        mesh: &tiles,
        tangents: true,
        indices: IndexType::U8,
        normal_map: Some((normal, 1.0)),
        base_color: None,
    };
    write_gltf(&dir, &asset, &[Layout::Separate])?;
    write_obj(&dir, &tiles, "tiles")?;

    // Mirrored: the same row, and above it the row mirrored in u.
    let mut corners = Corners::default();
    row(&mut corners, 0.0, false);
    row(&mut corners, 1.25, true);
    let mirrored = mesh(corners, "mirrored")?;
    let normal = Image { file_name: "tiles-normal.png", png: &tiles_png };
    let asset = GltfAsset {
        name: "mirrored",
        mesh: &mirrored,
        tangents: true,
        indices: IndexType::U16,
        normal_map: Some((normal, 1.0)),
        base_color: None,
    };
    write_gltf(&root.join("mirrored"), &asset, &[Layout::Binary])?;

    // The torus: R = 1, r = 0.4, 48 × 24 segments, Orange Book bumps, UV (s, 1 − t).
    let spec = MeshSpec::Torus { major_radius: 1.0, minor_radius: 0.4, segments: [48, 24] };
    let analytic = Mesh::build(&spec).ok_or("a torus is analytic")?;
    let mut corners = Corners::from_mesh(&analytic);
    corners.tangents = None;
    for st in corners.st.iter_mut().flatten() {
        st[1] = 1.0 - st[1];
    }
    let torus = mesh(corners, "torus")?;
    let bumps = BumpPattern::OrangeBook { density: 8.0, size: 0.15 };
    let torus_png = bake_png(256, 128, 8, &NormalEncoding::default(), baked(bumps))?;
    let normal = Image { file_name: "torus-normal.png", png: &torus_png };
    let asset = GltfAsset {
        name: "torus",
        mesh: &torus,
        tangents: true,
        indices: IndexType::U16,
        normal_map: Some((normal, 1.0)),
        base_color: None,
    };
    write_gltf(&root.join("torus"), &asset, &[Layout::Binary])?;
    Ok(())
}
