//! Rendering on lavapipe and on SwiftShader with the validation layer required:
//! any validation message of error severity fails the frame, and so the test.
//! Every test runs on each driver (`NAME::llvmpipe`, `NAME::swiftshader`); a bound
//! that differs between them is stated for each, as measured.
//!
//! Known answers are computed by hand from docs/design.md's formulas at pixel centres;
//! the tolerance is stated per test in 8-bit levels (1 level = 1/255).
//! Pixel (col, row) has its centre at x = (col + ½)/W, y = 1 − (row + ½)/H for the
//! orthographic unit-square camera used here: row 0 is the top (+y).

use crate::common;
use crate::on_each_driver;
use bumpmap::render::{RendererOptions, Variant};
use bumpmap::scene::{Convention, Scene};
use common::{
    every_pattern_model_and_light, exact_unit_plane_pixel, near_orange_book_edge, options, per_driver, renderer,
    renderer_with, Driver, RIPPLE_TAIL, SPHERE_VIEW, UNIT_PLANE_VIEW,
};

fn scene(text: &str) -> Scene {
    Scene::parse(text, "test scene", &[]).unwrap_or_else(|e| panic!("{e}"))
}

fn load(path: &str) -> Scene {
    Scene::load(std::path::Path::new(path), &[]).unwrap_or_else(|e| panic!("{e}"))
}

/// Asserts a pixel's RGB is within `tol` levels of the exact `expected` (in levels).
fn assert_pixel(img: &image::RgbaImage, col: u32, row: u32, expected: [f64; 3], tol: f64, what: &str) {
    let p = img.get_pixel(col, row).0;
    for c in 0..3 {
        let diff = (p[c] as f64 - expected[c]).abs();
        assert!(
            diff <= tol,
            "{what}: pixel ({col},{row}) channel {c} = {} but the exact value is {:.3} levels (|diff| {diff:.3} > {tol})",
            p[c],
            expected[c]
        );
    }
}

fn max_channel_diff(a: &image::RgbaImage, b: &image::RgbaImage) -> u8 {
    a.as_raw().iter().zip(b.as_raw()).map(|(x, y)| x.abs_diff(*y)).max().unwrap_or(0)
}

on_each_driver!(orange_book_scene_known_answer_pixels_in_both_conventions);
fn orange_book_scene_known_answer_pixels_in_both_conventions(driver: Driver) {
    // C = (0.7, 0.6, 0.18), L = normalize(-1,-1,2), Ê = normalize(x, y, -0.5),
    // colour = C·max(n·L,0) + 0.5·max(Ê·reflect(L,n),0), clamped; ×255.
    let s = load("scenes/orange-book-bumps.toml");
    let mut r = renderer(driver);
    let cases = [
        // (col,row), (s,t), n, exact levels
        ((0, 99), "flat corner of a cell at (0.005, 0.005), n = (0,0,1)", [248.797, 227.976, 140.529]),
        ((12, 87), "bump centre (0.125, 0.125), n = (0,0,1)", [219.357, 198.536, 111.089]),
        ((17, 87), "on a bump at (0.175, 0.125): p = (0.2, 0), n = (0.2,0,1)/√1.04", [158.232, 139.858, 62.684]),
        ((12, 92), "on a bump at (0.125, 0.075): p = (0, -0.2), red clamps", [255.0, 232.576, 138.253]),
    ];
    for convention in Convention::ALL {
        let img = r.render_variant(&s, Variant::Convention(convention)).unwrap();
        assert_eq!(img.dimensions(), (100, 100));
        for ((col, row), what, expected) in cases {
            // 1 level: UNORM rounding of an f32 result, plus the per-vertex
            // interpolation of the normalized eye vector in surface-local
            // (measured worst of these pixels and the ripple's: 0.576 on both drivers).
            assert_pixel(&img, col, row, expected, 1.0, &format!("{convention}: {what}"));
        }
    }
}

/// The unit plane with a planar ripple, lit by a directional light from
/// (0, 0.6, 0.8), diffuse only: colour = C·(ka + kd·n·L).
fn ripple() -> String {
    UNIT_PLANE_VIEW.to_string() + RIPPLE_TAIL
}

on_each_driver!(planar_ripple_known_answers_at_crest_and_steepest_slopes);
fn planar_ripple_known_answers_at_crest_and_steepest_slopes(driver: Driver) {
    // φ = 2π(t/P − Time), P = 0.2, Time = 0.025, A·k = 0.01·2π/0.2 = 0.314159.
    //   row 89: t = 0.105, φ = π (crest): n = (0,0,1), n·L = 0.8
    //   row 94: t = 0.055, φ = π/2: n = (0,-0.314159,1)/1.048187, n·L = 0.583394
    //   row 84: t = 0.155, φ = 3π/2: n = (0, 0.314159,1)/1.048187, n·L = 0.943052
    let crest = [0.8 * 0.66 * 255.0, 0.5 * 0.66 * 255.0, 0.2 * 0.66 * 255.0];
    let f_down = 0.1 + 0.7 * 0.583394;
    let f_up = 0.1 + 0.7 * 0.943052;
    let down = [0.8 * f_down * 255.0, 0.5 * f_down * 255.0, 0.2 * f_down * 255.0];
    let up = [0.8 * f_up * 255.0, 0.5 * f_up * 255.0, 0.2 * f_up * 255.0];
    let s = scene(&ripple());
    let mut r = renderer(driver);
    for convention in Convention::ALL {
        let img = r.render_variant(&s, Variant::Convention(convention)).unwrap();
        for col in [3, 50, 96] {
            // 1 level: f32 evaluation of the same formula, then UNORM rounding.
            assert_pixel(&img, col, 89, crest, 1.0, &format!("{convention}: crest"));
            assert_pixel(&img, col, 94, down, 1.0, &format!("{convention}: slope facing away from the light"));
            assert_pixel(&img, col, 84, up, 1.0, &format!("{convention}: slope facing the light"));
        }
    }
}

on_each_driver!(planar_ripple_at_90_degrees_travels_along_minus_s);
fn planar_ripple_at_90_degrees_travels_along_minus_s(driver: Driver) {
    // Θ = 90°: w = −s, so the image varies along columns and is constant down each one.
    let s = Scene::parse(&ripple(), "test scene", &["bump.angle_deg=90".into(), "light.position=[0.6,0.0,0.8]".into()])
        .unwrap();
    let mut r = renderer(driver);
    let img = r.render(&s).unwrap();
    let column_spread =
        (0..100).map(|row| img.get_pixel(50, row).0[0]).fold((255u8, 0u8), |(lo, hi), v| (lo.min(v), hi.max(v)));
    let row_spread =
        (0..100).map(|col| img.get_pixel(col, 50).0[0]).fold((255u8, 0u8), |(lo, hi), v| (lo.min(v), hi.max(v)));
    assert!(column_spread.1 - column_spread.0 <= 1, "down a column: {column_spread:?}");
    assert!(row_spread.1 - row_spread.0 >= 40, "along a row: {row_spread:?}");
}

on_each_driver!(conventions_agree_within_one_level_on_a_fine_plane_under_a_directional_light);
fn conventions_agree_within_one_level_on_a_fine_plane_under_a_directional_light(driver: Driver) {
    // Perspective, tilted plane, radial ripple, ads with specular: per-vertex L is
    // exact (directional), and at 128 subdivisions the interpolated eye vector's
    // error is far below a level.
    let s = Scene::parse(
        bumpmap::scene::DEFAULT_SCENE_TOML,
        "default",
        &[
            "light.kind=directional".into(),
            "light.position=[0.3,0.8,0.6]".into(),
            "mesh.subdivisions=128".into(),
            "width=256".into(),
            "height=256".into(),
        ],
    )
    .unwrap();
    let mut r = renderer(driver);
    let a = r.render_variant(&s, Variant::Convention(Convention::SurfaceLocal)).unwrap();
    let b = r.render_variant(&s, Variant::Convention(Convention::Eye)).unwrap();
    let lit = a.pixels().filter(|p| p.0 != a.get_pixel(0, 0).0).count();
    assert!(lit > 256 * 256 / 4, "the plane covers a good part of the image ({lit} pixels)");
    let diff = max_channel_diff(&a, &b);
    assert!(diff <= 1, "max difference {diff} levels");
}

on_each_driver!(conventions_diverge_on_a_coarse_plane_under_a_near_point_light);
fn conventions_diverge_on_a_coarse_plane_under_a_near_point_light(driver: Driver) {
    // The point of the program: per-vertex L, interpolated, is not the per-fragment L.
    let s = Scene::parse(
        bumpmap::scene::DEFAULT_SCENE_TOML,
        "default",
        &["mesh.subdivisions=2".into(), "width=128".into(), "height=128".into()],
    )
    .unwrap();
    let mut r = renderer(driver);
    let a = r.render_variant(&s, Variant::Convention(Convention::SurfaceLocal)).unwrap();
    let b = r.render_variant(&s, Variant::Convention(Convention::Eye)).unwrap();
    let diff = max_channel_diff(&a, &b);
    assert!(diff >= 10, "max difference only {diff} levels");
}

on_each_driver!(row_zero_is_plus_y_and_column_zero_is_minus_x);
fn row_zero_is_plus_y_and_column_zero_is_minus_x(driver: Driver) {
    // A plane over the top-left quarter of the view (x ∈ [0, ½], y ∈ [½, 1]) on a
    // black background.
    let text = UNIT_PLANE_VIEW.to_string() + "[light]\n[bump]\npattern = \"none\"\n[shading]\nmodel = \"ads\"\n";
    let s = Scene::parse(&text, "test scene", &["mesh.min=[0.0,0.5]".into(), "mesh.max=[0.5,1.0]".into()]).unwrap();
    let mut r = renderer(driver);
    for convention in Convention::ALL {
        let img = r.render_variant(&s, Variant::Convention(convention)).unwrap();
        let lit = |col: u32, row: u32| img.get_pixel(col, row).0[0] > 0;
        assert!(lit(0, 0) && lit(49, 49), "{convention}: top-left quarter is the plane");
        assert!(!lit(50, 0) && !lit(0, 50) && !lit(99, 99), "{convention}: the rest is background");
    }
}

on_each_driver!(every_shipped_scene_renders_cleanly_in_both_conventions);
fn every_shipped_scene_renders_cleanly_in_both_conventions(driver: Driver) {
    let mut r = renderer(driver);
    let mut paths: Vec<_> = std::fs::read_dir("scenes").unwrap().map(|e| e.unwrap().path()).collect();
    paths.sort();
    assert!(paths.len() >= 5, "scenes/ ships at least five scenes");
    for path in paths {
        let s = Scene::load(&path, &[]).unwrap();
        for convention in Convention::ALL {
            let img = r.render_variant(&s, Variant::Convention(convention)).unwrap();
            let bg = [s.background.x, s.background.y, s.background.z].map(|c| (c * 255.0).round() as u8);
            let covered = img.pixels().filter(|p| p.0[..3] != bg).count();
            assert!(
                covered > (s.width * s.height / 20) as usize,
                "{}: {convention} covers {covered} pixels",
                path.display()
            );
        }
    }
}

on_each_driver!(sphere_silhouette_is_where_the_geometry_says);
fn sphere_silhouette_is_where_the_geometry_says(driver: Driver) {
    // Unit sphere at z = -3, orthographic view of [-2, 2]²: a disc of radius 1
    // = 25 pixels on a 100-pixel image, centred.
    let s = Scene::parse(SPHERE_VIEW, "test scene", &["mesh.segments=[96, 48]".into()]).unwrap();
    let mut r = renderer(driver);
    let img = r.render(&s).unwrap();
    let lit = |col: u32, row: u32| img.get_pixel(col, row).0[..3] != [0, 0, 0];
    assert!(lit(50, 50) && lit(50, 27) && lit(27, 50) && lit(72, 50) && lit(50, 72));
    assert!(!lit(50, 22) && !lit(22, 50) && !lit(77, 50) && !lit(50, 77) && !lit(0, 0));
}

on_each_driver!(animation_time_moves_the_ripple_and_one_period_brings_it_back);
fn animation_time_moves_the_ripple_and_one_period_brings_it_back(driver: Driver) {
    let s = scene(&ripple());
    let mut r = renderer(driver);
    let base = r.render(&s).unwrap();
    let mut later = s.clone();
    later.bump = s.bump.at_time(0.025 + 0.5);
    let half = r.render(&later).unwrap();
    later.bump = s.bump.at_time(0.025 + 1.0);
    let full = r.render(&later).unwrap();
    assert!(max_channel_diff(&base, &half) > 20, "half a period later the image differs");
    assert!(max_channel_diff(&base, &full) <= 1, "one period later the image is back");
}

on_each_driver!(an_image_beyond_the_device_limit_names_the_key_and_line);
fn an_image_beyond_the_device_limit_names_the_key_and_line(driver: Driver) {
    let mut s = scene(&ripple());
    s.width = 20000;
    s.origins.insert("width".into(), "big.toml:2".into());
    let mut r = renderer(driver);
    let err = r.render(&s).unwrap_err().to_string();
    assert!(err.contains("big.toml:2") && err.contains("width = 20000") && err.contains("1..=16384"), "{err}");
}

on_each_driver!(renderer_reuses_its_device_across_sizes_and_meshes);
fn renderer_reuses_its_device_across_sizes_and_meshes(driver: Driver) {
    let mut r = renderer(driver);
    let a = scene(&ripple());
    let mut b = a.clone();
    b.width = 37;
    b.height = 23;
    let first = r.render(&a).unwrap();
    assert_eq!(r.render(&b).unwrap().dimensions(), (37, 23));
    let torus = load("scenes/torus.toml");
    r.render(&torus).unwrap();
    assert_eq!(r.render(&a).unwrap(), first, "the same scene renders the same image again");
}

on_each_driver!(renormalizing_per_fragment_moves_surface_local_toward_eye_and_leaves_eye_alone);
fn renormalizing_per_fragment_moves_surface_local_toward_eye_and_leaves_eye_alone(driver: Driver) {
    // Coarse plane, near point light: the interpolated LightDir/EyeDir are short of
    // unit length mid-triangle; renormalizing them removes that part of the gap.
    let mean_diff = |a: &image::RgbaImage, b: &image::RgbaImage| {
        a.as_raw().iter().zip(b.as_raw()).map(|(x, y)| x.abs_diff(*y) as f64).sum::<f64>() / a.as_raw().len() as f64
    };
    let coarse = ["mesh.subdivisions=2".to_string(), "width=128".into(), "height=128".into()];
    let base = Scene::parse(bumpmap::scene::DEFAULT_SCENE_TOML, "default", &coarse).unwrap();
    let mut renorm = base.clone();
    renorm.shading.renormalize = true;
    let mut r = renderer(driver);
    let eye = r.render_variant(&base, Variant::Convention(Convention::Eye)).unwrap();
    let local = r.render_variant(&base, Variant::Convention(Convention::SurfaceLocal)).unwrap();
    let local_renorm = r.render_variant(&renorm, Variant::Convention(Convention::SurfaceLocal)).unwrap();
    assert_eq!(r.render_variant(&renorm, Variant::Convention(Convention::Eye)).unwrap(), eye);
    let (before, after) = (mean_diff(&local, &eye), mean_diff(&local_renorm, &eye));
    assert!(after < before * 0.97, "mean |surface-local − eye| {before:.3} → {after:.3} levels");
}

fn mirror_columns(img: &image::RgbaImage) -> image::RgbaImage {
    image::imageops::flip_horizontal(img)
}

on_each_driver!(a_mirroring_model_transform_renders_the_mirror_image);
fn a_mirroring_model_transform_renders_the_mirror_image(driver: Driver) {
    // scale x by −1 and look at x ∈ [−1, 0]: the same surface, mirrored. The light
    // (0, 0.6, 0.8) and the viewer are symmetric about x = 0, so every pixel must
    // equal its mirror. A frame built as cross(N, B) without the transform's
    // handedness flips T here, and so every slope's tilt along t.
    let original =
        Scene::parse(&ripple(), "test scene", &["bump.angle_deg=30".into(), "shading.ks=0.5".into()]).unwrap();
    let mirrored = Scene::parse(
        &ripple(),
        "test scene",
        &[
            "bump.angle_deg=30".into(),
            "shading.ks=0.5".into(),
            "model.scale=[-1.0,1.0,1.0]".into(),
            "camera.left=-1.0".into(),
            "camera.right=0.0".into(),
        ],
    )
    .unwrap();
    let mut r = renderer(driver);
    for convention in Convention::ALL {
        let a = r.render_variant(&original, Variant::Convention(convention)).unwrap();
        let b = r.render_variant(&mirrored, Variant::Convention(convention)).unwrap();
        let diff = max_channel_diff(&mirror_columns(&a), &b);
        assert!(diff <= 1, "{convention}: mirrored render differs from the mirror image by {diff} levels");
    }
}

on_each_driver!(tearing_the_renderer_down_reports_no_validation_failures);
fn tearing_the_renderer_down_reports_no_validation_failures(driver: Driver) {
    // Leaked objects are reported by the layer at vkDestroyDevice, after the last
    // frame's check; the monitor outlives the renderer to see them.
    let mut r = renderer(driver);
    r.render(&scene(&ripple())).unwrap();
    r.render(&load("scenes/torus.toml")).unwrap();
    r.render_variant(&load("scenes/sphere.toml"), Variant::FlatFloor).unwrap();
    let monitor = r.validation_monitor();
    drop(r);
    assert_eq!(monitor.failures(), 0);
}

on_each_driver!(every_pattern_model_and_light_matches_the_f64_formulas_pixel_by_pixel);
fn every_pattern_model_and_light_matches_the_f64_formulas_pixel_by_pixel(driver: Driver) {
    // Eye is per fragment, so it must match the exact value to within UNORM
    // rounding (0.5 level) plus f32 arithmetic: 0.6 level at every pixel (measured
    // worst: 0.500 on lavapipe, 0.533 on SwiftShader, whose f32 arithmetic
    // differs in the last bits; the vertices here lie on both drivers' sub-pixel
    // grids, see tests/gpu/drivers.rs). Surface-local interpolates L and E from the
    // vertices, one quad per pixel here, which adds a little: 1 level (measured
    // worst: 0.677 on both). Pixels whose f64 (s,t) lies within 1e-4 of an Orange
    // Book cell edge or rim are skipped (f32 may classify them differently).
    let mut r = renderer(driver);
    let mut checked = 0;
    for (overrides, s) in every_pattern_model_and_light() {
        for (convention, tol) in [(Convention::Eye, 0.6), (Convention::SurfaceLocal, 1.0)] {
            let img = r.render_variant(&s, Variant::Convention(convention)).unwrap();
            let mut worst = (0.0f64, 0, 0);
            for row in 0..100 {
                for col in 0..100 {
                    if near_orange_book_edge(&s, col, row) {
                        continue;
                    }
                    let exact = exact_unit_plane_pixel(&s, col, row);
                    let got = img.get_pixel(col, row).0;
                    for c in 0..3 {
                        let d = (got[c] as f64 - exact[c]).abs();
                        if d > worst.0 {
                            worst = (d, col, row);
                        }
                    }
                    checked += 1;
                }
            }
            assert!(
                worst.0 <= tol,
                "{convention} with {overrides:?}: pixel ({}, {}) is {:.3} levels from the exact value (allowed {tol})",
                worst.1,
                worst.2,
                worst.0
            );
        }
    }
    assert!(checked > 450_000, "checked {checked} pixels");
}

on_each_driver!(a_plane_seen_from_behind_is_lit_as_its_back_side);
fn a_plane_seen_from_behind_is_lit_as_its_back_side(driver: Driver) {
    // Two-sided lighting: from behind, the frame is flipped, so the bumped normal is
    // the front one negated. A planar ripple along t seen from behind (the plane
    // turned 180° about y, so eye x is −s) is therefore the front view of the ripple
    // with the amplitude negated, mirrored in x; the ripple does not vary along s, so
    // the mirror changes nothing. One-sided lighting would leave the back ambient.
    let front =
        Scene::parse(&ripple(), "test scene", &["bump.amplitude=-0.01".into(), "shading.ks=0.4".into()]).unwrap();
    let back = Scene::parse(
        &ripple(),
        "test scene",
        &[
            "model.rotate_deg=[0.0,180.0,0.0]".into(),
            "shading.ks=0.4".into(),
            "camera.left=-1.0".into(),
            "camera.right=0.0".into(),
        ],
    )
    .unwrap();
    // The light stays on the viewer's side, where the back side faces.
    let mut r = renderer(driver);
    for convention in Convention::ALL {
        let a = r.render_variant(&front, Variant::Convention(convention)).unwrap();
        let b = r.render_variant(&back, Variant::Convention(convention)).unwrap();
        assert_eq!(b.get_pixel(50, 50).0[3], 255, "{convention}: the back side covers the view");
        let diff = max_channel_diff(&mirror_columns(&a), &b);
        assert!(diff <= 1, "{convention}: the back side differs from the negated front by {diff} levels");
    }
}

on_each_driver!(a_point_light_exactly_on_a_vertex_lights_the_triangles_around_it);
fn a_point_light_exactly_on_a_vertex_lights_the_triangles_around_it(driver: Driver) {
    // The default scene's plane has a vertex at model (0, 0), eye (0, 0, −3.2), which
    // projects to the image centre. Before the zero-distance rule, normalize(0) at
    // that vertex made the six triangles around it a flat ambient hexagon in the
    // surface-local convention. Now L there is the normal: per vertex L = (0, 0, 1).
    let s = Scene::parse(
        bumpmap::scene::DEFAULT_SCENE_TOML,
        "default",
        &["light.position=[0.0,0.0,-3.2]".into(), "width=128".into(), "height=128".into()],
    )
    .unwrap();
    let ambient = [0.1 * 0.8 * 255.0, 0.1 * 0.55 * 255.0, 0.1 * 0.2 * 255.0];
    let mut r = renderer(driver);
    let img = r.render_variant(&s, Variant::SURFACE_LOCAL).unwrap();
    // Pixels around the centre, inside the hexagon (one quad is 1/8 of the plane).
    for (col, row) in [(64, 64), (63, 63), (60, 66), (67, 61)] {
        let p = img.get_pixel(col, row).0;
        assert!(
            (p[0] as f64 - ambient[0]).abs() > 40.0,
            "pixel ({col},{row}) = {p:?} is (close to) ambient {ambient:?}"
        );
    }
    let eye = r.render_variant(&s, Variant::EYE).unwrap();
    assert!(eye.pixels().all(|p| p.0[3] == 255 || p.0[3] == 0), "no NaN coverage artefacts");
}

on_each_driver!(a_plane_that_fills_the_view_writes_every_pixel_without_a_clear);
fn a_plane_that_fills_the_view_writes_every_pixel_without_a_clear(driver: Driver) {
    // UNIT_PLANE_VIEW's plane fills its view, so the frame is drawn without the colour
    // clear. Drawn into a slot that just held a sphere on a coloured background, and
    // into a fresh one, it must be the same image, covered everywhere.
    let plane = scene(&ripple());
    let sphere = Scene::parse(SPHERE_VIEW, "test scene", &["background=[1.0, 0.0, 1.0]".into()]).unwrap();
    let mut stale = renderer_with(&RendererOptions { frames_in_flight: 1, ..options(driver) });
    stale.render(&sphere).unwrap();
    let over_stale = stale.render(&plane).unwrap();
    let fresh = renderer(driver).render(&plane).unwrap();
    assert!(over_stale == fresh, "stale pixels show through: max diff {}", max_channel_diff(&over_stale, &fresh));
    assert!(fresh.pixels().all(|p| p.0[3] == 255), "every pixel covered");
    // A plane that leaves background around it is cleared: the same check.
    let tilted = Scene::parse(&ripple(), "test scene", &["model.rotate_deg=[0.0, 0.0, 20.0]".into()]).unwrap();
    stale.render(&sphere).unwrap();
    let over_stale = stale.render(&tilted).unwrap();
    let fresh = renderer(driver).render(&tilted).unwrap();
    assert!(over_stale == fresh, "stale pixels show through: max diff {}", max_channel_diff(&over_stale, &fresh));
    assert!(fresh.pixels().any(|p| p.0[3] == 0), "the corners are background");
}

/// A band of a frame (`Renderer::submit_rows`: the viewport moved up by the band's
/// first row) holds the whole frame's pixels, for bands of 64 rows (512 = 8 × 64)
/// and of 37 (13 bands and a last one of 31 rows), in both conventions, on the
/// sphere (edges, two-sided, depth) and the torus (the silhouette crossing band
/// edges, self-occlusion). On SwiftShader byte for byte. On lavapipe the coverage is
/// the same pixel for pixel, but a few colours are 1 level off (measured: 16 to 28
/// of the 262144 pixels, max 1 level): llvmpipe evaluates the attributes' plane
/// equations from the framebuffer's origin, which a band moves, so an f32 rounding
/// lands a channel on the other side of .5 now and then.
fn bands_of_a_frame_are_the_whole_frames_pixels(driver: Driver) {
    use bumpmap::render::Variant;
    let mut r = renderer(driver);
    for file in ["scenes/sphere.toml", "scenes/torus.toml"] {
        let overrides = ["width=512".to_string(), "height=512".to_string()];
        let scene = Scene::load(std::path::Path::new(file), &overrides).unwrap();
        for variant in [Variant::SURFACE_LOCAL, Variant::EYE] {
            let whole = r.render_variant(&scene, variant).unwrap();
            for band in [64u32, 37] {
                let bands = (0..512).step_by(band as usize).map(|y| (&scene, variant, y..(y + band).min(512), y));
                let mut rows: Vec<u8> = Vec::with_capacity(whole.as_raw().len());
                let mut firsts = Vec::new();
                r.stream_rows(bands, |first, pixels| {
                    firsts.push((first, pixels.height));
                    (0..pixels.height).for_each(|y| rows.extend_from_slice(pixels.row(y)));
                    Ok::<_, bumpmap::render::RenderError>(())
                })
                .unwrap();
                assert_eq!(firsts.len(), 512usize.div_ceil(band as usize), "{file} {variant} {band}");
                assert_eq!(firsts.last().unwrap().1, if band == 64 { 64 } else { 512 - 13 * 37 });
                let differing = rows.chunks(4).zip(whole.as_raw().chunks(4)).filter(|(a, b)| a != b).count();
                let max = rows.iter().zip(whole.as_raw()).map(|(a, b)| a.abs_diff(*b)).max().unwrap();
                let alpha = rows.chunks(4).zip(whole.as_raw().chunks(4)).filter(|(a, b)| a[3] != b[3]).count();
                let at = format!("{file} {variant}, bands of {band}: {differing} pixels differ, by up to {max} levels");
                assert_eq!(alpha, 0, "{at}: the coverage differs");
                assert!(differing <= per_driver(driver, 40, 0) && max <= per_driver(driver, 1, 0), "{at}");
            }
        }
        let err = r.submit_rows(&scene, Variant::EYE, 500..513).unwrap_err().to_string();
        assert!(err.contains("rows 500..513 of a frame 512 rows high"), "{err}");
    }
}
on_each_driver!(bands_of_a_frame_are_the_whole_frames_pixels);
