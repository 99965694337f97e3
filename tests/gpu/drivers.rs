//! Where lavapipe and SwiftShader differ, and why: each difference that
//! docs/drivers.md explains, shown on both drivers at once with the figures
//! measured.
//!
//! - lavapipe snaps vertex positions to 1/256 pixel, SwiftShader to 1/16
//!   (`subPixelPrecisionBits` 8 and 4), and both evaluate the interpolated
//!   attributes with the snapped positions: on SwiftShader every varying is up to
//!   1/32 pixel off where the vertices are off its grid, which moves a steep
//!   ripple or a sharp highlight by levels, and flips pixel centres that lie
//!   within 1/32 pixel of a silhouette;
//! - their sin and pow agree within rounding where the attributes are exact;
//! - a clear colour half-way between two levels rounds to even on lavapipe and up
//!   on SwiftShader (shaded colours round to even on both).

use crate::common::{self, exact_unit_plane_pixel, renderer, Driver, UNIT_PLANE_VIEW};
use bumpmap::compare::{self, CompareOptions, PairKind};
use bumpmap::gpu::drivers::{LAVAPIPE, SWIFTSHADER};
use bumpmap::render::Variant;
use bumpmap::scene::Scene;

/// A radial ripple under a point light with a highlight (shininess 32), 100×100
/// orthographic over the unit square, on a plane of 8×8 quads from −0.5 to 1.5:
/// its vertices fall every 25 pixels, on both drivers' sub-pixel grids, until the
/// plane is moved by `offset_px` pixels.
fn ripple_under_a_point_light(offset_px: f64) -> Scene {
    let text = UNIT_PLANE_VIEW.to_string()
        + "[light]\nkind = \"point\"\nposition = [0.45, 0.55, -0.3]\n[bump]\npattern = \"ripple-radial\"\n\
           amplitude = 0.01\nperiod = 0.1\ncenter = [0.3, 0.6]\n[shading]\nmodel = \"ads\"\nka = 0.1\nkd = 0.6\n\
           ks = 0.5\nshininess = 32\n";
    let overrides = [
        "mesh.min=[-0.5,-0.5]".to_string(),
        "mesh.max=[1.5,1.5]".into(),
        "mesh.subdivisions=8".into(),
        format!("model.translate=[{},0.0,-0.5]", offset_px / 100.0),
    ];
    Scene::parse(&text, "test scene", &overrides).unwrap_or_else(|e| panic!("{e}"))
}

/// The eye convention's largest |level − exact| and its pixels above 1 level.
fn eye_error(driver: Driver, scene: &Scene) -> (f64, usize) {
    let c = compare::compare(&mut renderer(driver), scene, &CompareOptions { ablate: false, truth: None }).unwrap();
    let m = c.pairs.metrics(PairKind::EyeVsReference);
    (m.max_abs, m.over(1).unwrap().count)
}

#[test]
fn swiftshader_interpolates_from_vertices_snapped_to_a_sixteenth_of_a_pixel() {
    // On the grid the eye convention is exact on both (measured 0.500 on lavapipe,
    // 0.543 on SwiftShader). Moved by 1/64 and 1/32 pixel, the vertices are off
    // SwiftShader's 1/16 grid: its attributes are evaluated up to 1/32 pixel from
    // where the rasterizer samples, and the ripple's phase and the highlight move
    // (measured 1.643 and 2.967 levels; 71 and 1312 pixels above 1 level), while
    // lavapipe's 1/256 grid keeps them exact (0.500).
    for (offset, swiftshader_at_least) in [(0.0, None), (0.25, None), (1.0 / 64.0, Some(1.5)), (1.0 / 32.0, Some(2.5))]
    {
        let s = ripple_under_a_point_light(offset);
        let (lavapipe, over) = eye_error(&LAVAPIPE, &s);
        assert!(
            lavapipe <= 0.5 + 1e-3 && over == 0,
            "lavapipe, offset {offset} px: {lavapipe:.3} levels, {over} over 1"
        );
        let (swiftshader, over) = eye_error(&SWIFTSHADER, &s);
        match swiftshader_at_least {
            None => assert!(
                swiftshader < 0.6 && over == 0,
                "SwiftShader on its grid: {swiftshader:.3} levels, {over} over 1"
            ),
            Some(bound) => assert!(
                swiftshader > bound && over > 50,
                "SwiftShader, offset {offset} px: {swiftshader:.3} levels ({over} over 1), expected beyond {bound}"
            ),
        }
    }
    common::no_validation_failures();
}

/// The largest |level − exact| of `UNIT_PLANE_VIEW` (vertices every 2 pixels, on
/// both grids) with `overrides`, in the eye convention.
fn unit_plane_error(driver: Driver, overrides: &[&str]) -> f64 {
    let text = UNIT_PLANE_VIEW.to_string() + "[light]\n[bump]\npattern = \"none\"\n[shading]\nmodel = \"ads\"\n";
    let overrides: Vec<String> = overrides.iter().map(|s| s.to_string()).collect();
    let s = Scene::parse(&text, "test scene", &overrides).unwrap_or_else(|e| panic!("{e}"));
    let img = renderer(driver).render_variant(&s, Variant::EYE).unwrap();
    let mut worst = 0.0f64;
    for row in 0..s.height {
        for col in 0..s.width {
            let exact = exact_unit_plane_pixel(&s, col, row);
            let p = img.get_pixel(col, row).0;
            worst = (0..3).fold(worst, |w, c| w.max((p[c] as f64 - exact[c]).abs()));
        }
    }
    worst
}

#[test]
fn their_sin_and_pow_agree_within_rounding_where_the_attributes_are_exact() {
    // pow: the highlight alone (ka = kd = 0, ks = 1) at exponents 1 to 128 under a
    // directional light: measured 0.500 to 0.502 on both. sin: a planar ripple lit
    // diffusely, periods 1 and 0.1: 0.500 and 0.451 on both.
    let light = ["light.kind=directional", "light.position=[0.3,0.4,1.0]", "shading.color=[1,1,1]"];
    for shininess in ["1", "8", "32", "128"] {
        let shininess = format!("shading.shininess={shininess}");
        let highlight: Vec<&str> =
            light.iter().copied().chain(["shading.ka=0", "shading.kd=0", "shading.ks=1", &shininess]).collect();
        for driver in common::DRIVERS {
            let e = unit_plane_error(driver, &highlight);
            assert!(e <= 0.51, "{} {shininess}: {e:.3} levels from the exact pow", driver.title);
        }
    }
    for (period, amplitude) in [("1.0", "0.1"), ("0.1", "0.01")] {
        let (period, amplitude) = (format!("bump.period={period}"), format!("bump.amplitude={amplitude}"));
        let ripple = [
            "light.kind=directional",
            "light.position=[0.0,0.6,0.8]",
            "shading.color=[1,1,1]",
            "shading.ka=0",
            "shading.kd=1",
            "shading.ks=0",
            "bump.pattern=ripple-planar",
            &period,
            &amplitude,
        ];
        for driver in common::DRIVERS {
            let e = unit_plane_error(driver, &ripple);
            assert!(e <= 0.5 + 1e-3, "{} {period}: {e:.3} levels from the exact sin", driver.title);
        }
    }
    common::no_validation_failures();
}

#[test]
fn the_default_scenes_two_edge_pixels_that_only_lavapipe_covers_lie_a_thousandth_of_a_pixel_inside() {
    // Pixels (27, 275) and (484, 275) have their centres 0.0009 pixel inside the
    // plane's left and right edges: inside with the vertices on lavapipe's 1/256
    // grid (−0.0016 from the snapped edge), outside on SwiftShader's 1/16 grid
    // (+0.0043). They are the only pixels whose coverage differs, by 64 and 81
    // levels against the background.
    let s = Scene::default_scene();
    let lavapipe = renderer(&LAVAPIPE).render(&s).unwrap();
    let swiftshader = renderer(&SWIFTSHADER).render(&s).unwrap();
    let differing: Vec<(u32, u32)> = lavapipe
        .enumerate_pixels()
        .filter(|(x, y, p)| (p[3] == 0) != (swiftshader.get_pixel(*x, *y)[3] == 0))
        .map(|(x, y, _)| (x, y))
        .collect();
    assert_eq!(differing, [(27, 275), (484, 275)]);
    for ((x, y), levels) in differing.into_iter().zip([64, 81]) {
        let (a, b) = (lavapipe.get_pixel(x, y), swiftshader.get_pixel(x, y));
        assert_eq!((a[3], b[3]), (255, 0), "({x}, {y}): covered on lavapipe only");
        let d = (0..3).map(|c| a[c].abs_diff(b[c])).max().unwrap();
        assert_eq!(d, levels, "({x}, {y}): {:?} against the background {:?}", a.0, b.0);
    }
    common::no_validation_failures();
}

#[test]
fn a_clear_colour_half_way_between_levels_rounds_to_even_on_lavapipe_and_up_on_swiftshader() {
    // 0.3 · 255 and 0.7 · 255 are 76.5 and 178.5 in f32, 0.5 · 255 is 127.5.
    let view = "width = 4\nheight = 4\nbackground = [0.3, 0.5, 0.7]\n[mesh]\nshape = \"plane\"\n[bump]\n\
                pattern = \"none\"\n[shading]\nmodel = \"ads\"\n";
    let empty = Scene::parse(view, "test", &["model.translate=[0.0,0.0,5.0]".into()]).unwrap();
    let flat = Scene::parse(
        view,
        "test",
        &[
            "camera.fov_y_deg=5".into(),
            "model.translate=[0.0,0.0,-3.0]".into(),
            "shading.ka=1".into(),
            "shading.kd=0".into(),
            "shading.ks=0".into(),
            "shading.color=[0.3,0.5,0.7]".into(),
        ],
    )
    .unwrap();
    for (driver, clear) in [(&LAVAPIPE, [76, 128, 178]), (&SWIFTSHADER, [77, 128, 179])] {
        let mut r = renderer(driver);
        let cleared = r.render(&empty).unwrap();
        assert_eq!(cleared.get_pixel(1, 1).0, [clear[0], clear[1], clear[2], 0], "{}: the clear", driver.title);
        let shaded = r.render(&flat).unwrap();
        assert_eq!(shaded.get_pixel(1, 1).0, [76, 128, 178, 255], "{}: the same colour shaded", driver.title);
    }
    common::no_validation_failures();
}
