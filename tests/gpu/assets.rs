//! Mesh files, normal and height maps and base colour images on lavapipe and SwiftShader, with the
//! validation layer required: the shipped assets against the f64 formulas at every
//! pixel, the lighting checks every tangent-space tool must pass (turned and mirrored
//! tiles, green up and down, supplied and generated tangents), the three glTF
//! layouts, and each file loaded once however many frames use it.
//!
//! Expected pixels come from the library's f64 mirror of what the shaders do:
//! [`NormalTexture::normal`] (the sampler at the LOD of the exact (s, t)
//! derivatives, then the decode), the frame's columns, and `math::shading`.

use crate::common::{self, Driver, UNIT_PLANE_VIEW};
use crate::on_each_driver;
use bumpmap::asset::cache::{AssetCache, SceneAssets};
use bumpmap::asset::Limits;
use bumpmap::math::shading;
use bumpmap::render::Variant;
use bumpmap::scene::{Convention, Scene};
use glam::{DVec2, DVec3};
use std::path::Path;

fn assets(scene: &Scene) -> SceneAssets {
    AssetCache::new(Limits::default()).assets(scene).unwrap_or_else(|e| panic!("{e}"))
}

/// `text` read as a scene file in the crate's root folder (paths relative to it).
fn scene(text: &str, set: &[&str]) -> Scene {
    let set: Vec<String> = set.iter().map(|s| s.to_string()).collect();
    Scene::parse(text, "test.toml", &set).unwrap_or_else(|e| panic!("{e}"))
}

/// The shipped plane (`assets/plane/`, [-1, 1]², UV (u, v) = ((x + 1)/2, (1 − y)/2))
/// filling a 100×100 orthographic view at eye z = −0.5: pixel (col, row) is at
/// (s, t) = ((col + ½)/100, (row + ½)/100), and its frame is B = +x, T = −y
/// (t runs down the image, w = −1), N = +z.
const ASSET_PLANE_VIEW: &str = r#"
width = 100
height = 100
[camera]
projection = "orthographic"
left = -1.0
right = 1.0
bottom = -1.0
top = 1.0
[model]
translate = [0.0, 0.0, -0.5]
[mesh]
shape = "gltf"
path = "assets/plane/plane.gltf"
[bump]
pattern = "normal-map"
"#;

/// Diffuse under a directional light: no light or eye vector is interpolated, so
/// both conventions are exact but for the map's filtering and f32.
const DIFFUSE: &str = r#"
[light]
kind = "directional"
position = [-0.4, 0.5, 0.8]
[shading]
model = "ads"
color = [0.8, 0.55, 0.2]
ka = 0.1
kd = 0.8
ks = 0.0
"#;

/// A point light near the plane and a sharp highlight: exact per fragment in the eye
/// convention only.
const SPECULAR: &str = r#"
[light]
kind = "point"
position = [0.3, 0.4, 0.2]
[shading]
model = "ads"
color = [0.8, 0.55, 0.2]
ka = 0.1
kd = 0.6
ks = 0.5
shininess = 24.0
"#;

/// Where a pixel of an orthographic 100×100 view is: its eye point, (s, t), the
/// derivatives of (s, t) per pixel right and down, and the frame's B, T, N.
struct Pixel {
    eye: DVec3,
    st: DVec2,
    d_dx: DVec2,
    d_dy: DVec2,
    frame: [DVec3; 3],
}

/// The exact colour, in levels, of `pixel`: the map's normal at the GPU's LOD,
/// through the frame, lit per pixel; the base colour image's texel multiplies C.
fn exact(scene: &Scene, assets: &SceneAssets, p: &Pixel) -> [f64; 3] {
    let local = assets.normal_map.as_ref().map_or(DVec3::Z, |m| m.normal(p.st, p.d_dx, p.d_dy));
    let [b, t, n] = p.frame;
    let normal = (local.x * b + local.y * t + local.z * n).normalize();
    let color = match &assets.base_color {
        Some(c) => scene.shading.color * c.sample(p.st, p.d_dx, p.d_dy).truncate(),
        None => scene.shading.color,
    };
    let l = shading::light_vector(&scene.light, p.eye, n);
    let c = shading::shade_colored(&scene.shading, color, normal, l, shading::view_vector(p.eye));
    (255.0 * c).to_array()
}

/// The largest |GPU − exact| over every pixel and channel, in levels, and where;
/// pixels for which `expected` gives `None` are left out.
fn worst(img: &image::RgbaImage, expected: impl Fn(u32, u32) -> Option<[f64; 3]>) -> (f64, (u32, u32)) {
    let mut worst = (0.0, (0, 0));
    for row in 0..img.height() {
        for col in 0..img.width() {
            let p = img.get_pixel(col, row).0;
            let Some(e) = expected(col, row) else { continue };
            for c in 0..3 {
                let d = (p[c] as f64 - e[c]).abs();
                if d > worst.0 {
                    worst = (d, (col, row));
                }
            }
        }
    }
    worst
}

fn asset_plane_pixel(col: u32, row: u32) -> Pixel {
    let st = DVec2::new((col as f64 + 0.5) / 100.0, (row as f64 + 0.5) / 100.0);
    Pixel {
        eye: DVec3::new(2.0 * st.x - 1.0, 1.0 - 2.0 * st.y, -0.5),
        st,
        d_dx: DVec2::new(0.01, 0.0),
        d_dy: DVec2::new(0.0, 0.01),
        frame: [DVec3::X, -DVec3::Y, DVec3::Z],
    }
}

fn the_shipped_normal_mapped_plane_matches_the_f64_formulas_at_every_pixel(driver: Driver) {
    let mut r = common::renderer(driver);
    // (convention, lighting, bound in levels; measured worst in the comments).
    let cases =
        [(Convention::SurfaceLocal, DIFFUSE, 1.0), (Convention::Eye, DIFFUSE, 1.0), (Convention::Eye, SPECULAR, 1.0)];
    for (convention, lighting, bound) in cases {
        let s = scene(&format!("{ASSET_PLANE_VIEW}{lighting}"), &[]);
        let a = assets(&s);
        assert!(a.normal_map.as_ref().unwrap().texture.chain.levels.len() == 8, "128² with its mipmaps");
        let img = r.render_variant(&s, Variant::Convention(convention)).unwrap();
        let (d, at) = worst(&img, |col, row| Some(exact(&s, &a, &asset_plane_pixel(col, row))));
        eprintln!("plane asset, {convention}: worst {d:.3} levels at {at:?}");
        assert!(d <= bound, "{convention}: {d:.3} levels at {at:?}, over {bound}");
    }
}
on_each_driver!(the_shipped_normal_mapped_plane_matches_the_f64_formulas_at_every_pixel);

/// The built-in unit plane (`UNIT_PLANE_VIEW`): (s, t) = (x, y), t up, so t's
/// derivative per pixel down is −0.01; the frame is the eye axes.
fn unit_plane_pixel(s: &Scene, col: u32, row: u32) -> Pixel {
    let (x, y) = common::unit_plane_pixel_centre(s, col, row);
    Pixel {
        eye: DVec3::new(x, y, -0.5),
        st: DVec2::new(x, y),
        d_dx: DVec2::new(0.01, 0.0),
        d_dy: DVec2::new(0.0, -0.01),
        frame: [DVec3::X, DVec3::Y, DVec3::Z],
    }
}

fn maps_on_the_built_in_plane_match_the_f64_formulas_for_every_sampling_choice(driver: Driver) {
    let mut r = common::renderer(driver);
    let dir = tempfile::tempdir().unwrap();
    let height = dir.path().join("height.png");
    write_height_png(&height);
    let map = "bump.image=assets/tiles/tiles-normal.png";
    let cases: Vec<(Vec<String>, f64)> = vec![
        (vec![map.into()], 1.0),
        (vec![map.into(), "bump.filter=nearest".into(), "bump.mipmaps=false".into()], 1.0),
        (vec![map.into(), "bump.wrap=clamp".into(), "bump.scale=2.5".into(), "bump.green=down".into()], 1.0),
        (vec![map.into(), "bump.channels=xy".into()], 1.0),
        (
            vec![
                "bump.pattern=height-map".into(),
                format!("bump.image={:?}", height.display().to_string()),
                "bump.amplitude=3".into(),
            ],
            1.0,
        ),
        (vec![map.into(), "shading.color_image=assets/plane/plane-normal.png".into()], 1.0),
    ];
    let text = format!("{UNIT_PLANE_VIEW}{}\n[bump]\npattern = \"normal-map\"\n", DIFFUSE);
    for (set, bound) in cases {
        let set: Vec<&str> = set.iter().map(String::as_str).collect();
        let s = scene(&text, &set);
        let a = assets(&s);
        // Nearest filtering: a pixel whose (s, t) is within 1e-4 texel of a texel's
        // edge may pick either texel in f32 (the interpolated t of row 87 is 0.125,
        // exactly the edge of texel row 16 of 128); those are left out.
        let nearest = s.to_toml().contains("filter = \"nearest\"");
        let size = a.normal_map.as_ref().unwrap().texture.chain.base().width as f64;
        let on_edge =
            |p: &Pixel| nearest && [p.st.x, p.st.y].iter().any(|c| ((c * size) - (c * size).round()).abs() < 1e-4);
        for convention in Convention::ALL {
            let img = r.render_variant(&s, Variant::Convention(convention)).unwrap();
            let (d, at) = worst(&img, |col, row| {
                let p = unit_plane_pixel(&s, col, row);
                (!on_edge(&p)).then(|| exact(&s, &a, &p))
            });
            eprintln!("{set:?}, {convention}: worst {d:.3} levels at {at:?}");
            assert!(d <= bound, "{set:?}, {convention}: {d:.3} levels at {at:?}, over {bound}");
        }
    }
}
on_each_driver!(maps_on_the_built_in_plane_match_the_f64_formulas_for_every_sampling_choice);

/// A 64×64 16-bit grey height map: a radial bump.
fn write_height_png(path: &Path) {
    let mut samples = Vec::new();
    for y in 0..64 {
        for x in 0..64 {
            let r = ((x as f64 - 31.5).powi(2) + (y as f64 - 20.5).powi(2)).sqrt();
            let h = 0.5 + 0.5 * (r / 6.0).cos() * (-r / 30.0).exp();
            samples.extend(((h * 65535.0).round() as u16).to_be_bytes());
        }
    }
    let mut bytes = Vec::new();
    let mut encoder = png::Encoder::new(&mut bytes, 64, 64);
    encoder.set_color(png::ColorType::Grayscale);
    encoder.set_depth(png::BitDepth::Sixteen);
    encoder.write_header().unwrap().write_image_data(&samples).unwrap();
    std::fs::write(path, bytes).unwrap();
}

fn the_gltf_with_bin_the_glb_and_the_data_uri_gltf_render_the_same_bytes(driver: Driver) {
    let mut r = common::renderer(driver);
    let base = format!("{ASSET_PLANE_VIEW}{SPECULAR}");
    for convention in Convention::ALL {
        let images: Vec<image::RgbaImage> = ["plane.gltf", "plane.glb", "plane-embedded.gltf"]
            .iter()
            .map(|file| {
                let s = scene(&base, &[&format!("mesh.path=assets/plane/{file}"), &format!("convention={convention}")]);
                r.render(&s).unwrap()
            })
            .collect();
        assert!(images[0] == images[1], "{convention}: .glb differs from .gltf + .bin");
        assert!(images[0] == images[2], "{convention}: the data-URI .gltf differs from .gltf + .bin");
    }
}
on_each_driver!(the_gltf_with_bin_the_glb_and_the_data_uri_gltf_render_the_same_bytes);

/// An orthographic view of `rows` rows of the shipped 1×1 tiles (4 a row, 1.25
/// apart), 80 pixels a unit: tile (k, j) covers the 80×80 block at column 100·k,
/// row 100·j from the bottom row up.
fn tiles_view(path: &str, rows: u32) -> String {
    let top = 1.25 * (rows - 1) as f64 + 1.0;
    format!(
        "width = 400\nheight = {}\n[camera]\nprojection = \"orthographic\"\nleft = 0.0\nright = 5.0\nbottom = 0.0\n\
         top = {top}\n[model]\ntranslate = [0.0, 0.0, -0.5]\n[mesh]\nshape = \"gltf\"\npath = \"{path}\"\n\
         [bump]\npattern = \"normal-map\"\n{GRAZING}",
        (80.0 * top) as u32
    )
}

/// A directional light at a low angle, diffuse only: the normal alone decides every
/// level (a highlight would also depend on where the tile is, through the view
/// vector to the eye at the origin).
const GRAZING: &str = r#"
[light]
kind = "directional"
position = [-0.8, 0.5, 0.35]
[shading]
model = "ads"
color = [0.8, 0.55, 0.2]
ka = 0.1
kd = 0.9
ks = 0.0
"#;

/// The largest difference, in levels, between tile (k, j)'s block and tile (0, 0)'s,
/// over the pixels inside both (a block's border rows and columns, where the tile's
/// edge falls, are left out).
fn tile_difference(img: &image::RgbaImage, k: u32, j: u32) -> (u8, (u32, u32)) {
    let bottom = img.height() - 80;
    let mut worst = (0, (0, 0));
    for y in 1..79 {
        for x in 1..79 {
            let a = img.get_pixel(x, bottom + y).0;
            let b = img.get_pixel(100 * k + x, bottom - 100 * j + y).0;
            assert!(a[3] == 255 && b[3] == 255, "pixel ({x}, {y}) of tile ({k}, {j}) is covered");
            let d = (0..3).map(|c| a[c].abs_diff(b[c])).max().unwrap();
            if d > worst.0 {
                worst = (d, (x, y));
            }
        }
    }
    worst
}

fn each_turned_or_mirrored_tile_lights_like_the_unturned_one(driver: Driver) {
    // The tiles' UVs are turned by 0°, 90°, 180° and 270° (and, in mirrored.glb, the
    // row above mirrored in u, w = −1): the map is a radial ripple symmetric under
    // those turns and the mirror, so every tile shows the same surface. Bound: 1
    // level (the GPU's filtering weights are not exactly symmetric); measured 1
    // (turned) and 1 (mirrored) on lavapipe.
    let mut r = common::renderer(driver);
    for convention in Convention::ALL {
        let set = [format!("convention={convention}")];
        let set: Vec<&str> = set.iter().map(String::as_str).collect();
        let tiles = r.render(&scene(&tiles_view("assets/tiles/tiles.gltf", 1), &set)).unwrap();
        for k in 1..4 {
            let (d, at) = tile_difference(&tiles, k, 0);
            eprintln!("{convention}: tile {k} (turned {}°) differs by {d} at {at:?}", 90 * k);
            assert!(d <= 1, "{convention}: tile {k}, turned by {}°, differs by {d} levels at {at:?}", 90 * k);
        }
        let mirrored = r.render(&scene(&tiles_view("assets/mirrored/mirrored.glb", 2), &set)).unwrap();
        for (k, j) in (0..4).flat_map(|k| [(k, 0), (k, 1)]).skip(1) {
            let (d, at) = tile_difference(&mirrored, k, j);
            eprintln!("{convention}: mirrored.glb tile ({k}, {j}) differs by {d} at {at:?}");
            assert!(d <= 1, "{convention}: tile ({k}, {j}) of mirrored.glb differs by {d} levels at {at:?}");
        }
    }
}
on_each_driver!(each_turned_or_mirrored_tile_lights_like_the_unturned_one);

fn green_down_on_a_green_flipped_map_lights_as_green_up_on_the_original(driver: Driver) {
    let dir = tempfile::tempdir().unwrap();
    let flipped = dir.path().join("flipped.png");
    let mut img = image::open("assets/plane/plane-normal.png").unwrap().to_rgb8();
    for p in img.pixels_mut() {
        p.0[1] = 255 - p.0[1];
    }
    img.save(&flipped).unwrap();
    let mut r = common::renderer(driver);
    for convention in Convention::ALL {
        let c = format!("convention={convention}");
        let up = r.render(&scene(&format!("{ASSET_PLANE_VIEW}{SPECULAR}"), &[&c])).unwrap();
        let image = format!("bump.image={:?}", flipped.display().to_string());
        let down =
            r.render(&scene(&format!("{ASSET_PLANE_VIEW}{SPECULAR}"), &[&c, &image, "bump.green=down"])).unwrap();
        // 1 − g in f32 and the filtering of it are not exactly 1 − (the filtered g).
        let d = max_channel_diff(&up, &down);
        eprintln!("{convention}: green up vs flipped green down: {d} levels");
        assert!(d <= 1, "{convention}: {d} levels");
    }
}
on_each_driver!(green_down_on_a_green_flipped_map_lights_as_green_up_on_the_original);

fn max_channel_diff(a: &image::RgbaImage, b: &image::RgbaImage) -> u8 {
    a.as_raw().iter().zip(b.as_raw()).map(|(x, y)| x.abs_diff(*y)).max().unwrap_or(0)
}

fn supplied_tangents_render_like_generated_ones(driver: Driver) {
    let mut r = common::renderer(driver);
    for convention in Convention::ALL {
        let c = format!("convention={convention}");
        let view = tiles_view("assets/tiles/tiles.gltf", 1);
        let supplied = r.render(&scene(&view, &[&c])).unwrap();
        let generated = r.render(&scene(&view, &[&c, "mesh.tangents=mikktspace"])).unwrap();
        // The file's tangents are MikkTSpace's of the same corners: the same bits.
        assert!(supplied == generated, "{convention}: generated tangents render differently");
        // The same mesh as an .obj without tangents (and UVs written as 1 − v):
        let obj = r
            .render(&scene(
                &view,
                &[&c, "mesh.shape=obj", "mesh.path=assets/tiles/tiles.obj", "bump.image=assets/tiles/tiles-normal.png"],
            ))
            .unwrap();
        let d = max_channel_diff(&supplied, &obj);
        eprintln!("{convention}: tiles.obj (generated tangents) vs tiles.gltf (supplied): {d} levels");
        assert!(d <= 1, "{convention}: {d} levels");
    }
}
on_each_driver!(supplied_tangents_render_like_generated_ones);

fn a_stream_of_frames_loads_each_file_once(driver: Driver) {
    let mut r = common::renderer(driver);
    let base = scene(&format!("{ASSET_PLANE_VIEW}{SPECULAR}"), &[]);
    let frames: Vec<(Scene, Variant)> = (0..12)
        .map(|i| {
            let mut s = base.clone();
            s.light = bumpmap::scene::Light::Point { position: DVec3::new(0.05 * i as f64, 0.4, 0.2) };
            (s, if i % 2 == 0 { Variant::SURFACE_LOCAL } else { Variant::EYE })
        })
        .collect();
    let mut seen = 0;
    r.stream(frames.iter().map(|(s, v)| (s, *v, ())), |(), pixels| {
        seen += 1;
        assert!(bumpmap::render::covered_pixels(&pixels) == 100 * 100);
        Ok::<_, bumpmap::render::RenderError>(())
    })
    .unwrap();
    assert_eq!(seen, 12);
    assert_eq!(r.assets().loads(), 2, "the mesh and its normal map, once each");
    // Another scene naming the same files (and the glTF's data-URI twin, another file).
    r.render(&scene(&format!("{ASSET_PLANE_VIEW}{DIFFUSE}"), &[])).unwrap();
    assert_eq!(r.assets().loads(), 2);
    r.render(&scene(&format!("{ASSET_PLANE_VIEW}{DIFFUSE}"), &["mesh.path=assets/plane/plane.glb"])).unwrap();
    assert_eq!(r.assets().loads(), 4, "another file: its mesh and its embedded image");
    assert_eq!(r.retired_pending(), 0);
}
on_each_driver!(a_stream_of_frames_loads_each_file_once);
