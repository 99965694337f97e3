//! The two shading models with answers worked out by hand, and the light and view
//! vectors they are fed.

use bumpmap::math::shading::{light_vector, reflect, shade, view_vector};
use bumpmap::scene::{Light, Shading, ShadingModel};
use glam::DVec3;

const C: DVec3 = DVec3::new(0.7, 0.6, 0.18);

fn orange_book(specular_factor: f64, specular_exponent: f64) -> Shading {
    Shading {
        model: ShadingModel::OrangeBook,
        color: C,
        specular_color: DVec3::ONE,
        ka: 0.0,
        kd: 0.0,
        ks: 0.0,
        shininess: 1.0,
        specular_factor,
        specular_exponent,
        renormalize: false,
        color_image: None,
    }
}

fn ads(ka: f64, kd: f64, ks: f64, shininess: f64) -> Shading {
    Shading {
        model: ShadingModel::Ads,
        color: C,
        specular_color: DVec3::ONE,
        ka,
        kd,
        ks,
        shininess,
        specular_factor: 0.0,
        specular_exponent: 1.0,
        renormalize: false,
        color_image: None,
    }
}

fn assert_near(a: DVec3, b: DVec3, tol: f64) {
    assert!((a - b).abs().max_element() <= tol, "{a} vs {b}");
}

/// n = +z, L = normalize(−1, −1, 2): n·L = 2/√6 = 0.816497.
fn setup() -> (DVec3, DVec3) {
    (DVec3::Z, DVec3::new(-1.0, -1.0, 2.0).normalize())
}

#[test]
fn reflect_is_glsl_reflect() {
    assert_eq!(reflect(DVec3::new(1.0, -1.0, 0.0), DVec3::Y), DVec3::new(1.0, 1.0, 0.0));
    assert_eq!(reflect(DVec3::new(0.0, 0.0, -3.0), DVec3::Z), DVec3::new(0.0, 0.0, 3.0));
}

#[test]
fn orange_book_viewer_on_the_normal() {
    let (n, l) = setup();
    let v = DVec3::Z;
    // Diffuse C·2/√6 = (0.571548, 0.489898, 0.146969). reflect(L, n) = (−1,−1,−2)/√6,
    // Ê = −v = −z, Ê·reflect = 2/√6: specular 0.5·0.816497 = 0.408248 on every channel.
    let c = shade(&orange_book(0.5, 1.0), n, l, v);
    assert_near(c, DVec3::new(0.979796, 0.898146, 0.555217), 1e-6);
    // Exponent 6 (the printed book): (2/√6)⁶ = 8/27, specular 0.5·8/27 = 0.148148.
    let c = shade(&orange_book(0.5, 6.0), n, l, v);
    assert_near(c, C * (2.0 / 6.0_f64.sqrt()) + DVec3::splat(4.0 / 27.0), 1e-12);
    assert_near(c, DVec3::new(0.719696, 0.638046, 0.295117), 1e-6);
}

#[test]
fn orange_book_viewer_in_the_mirror_direction_clamps_red() {
    let (n, l) = setup();
    // v = (1,1,2)/√6: Ê·reflect(L, n) = (1 + 1 + 4)/6 = 1, specular 0.5.
    let v = DVec3::new(1.0, 1.0, 2.0).normalize();
    let c = shade(&orange_book(0.5, 1.0), n, l, v);
    // 0.571548 + 0.5 = 1.071548 → 1; 0.989898; 0.646969.
    assert_near(c, DVec3::new(1.0, 0.989898, 0.646969), 1e-6);
    assert_eq!(c.x, 1.0);
}

#[test]
fn ads_by_hand() {
    let (n, l) = setup();
    let v = DVec3::Z;
    // ka 0.1, kd 0.6, ks 0.3, shininess 4, C_spec = 1:
    // reflect(−L, n) = (1,1,2)/√6, v· = 2/√6, (2/√6)⁴ = 4/9, ks·4/9 = 0.133333;
    // (0.1 + 0.6·0.816497)·C + 0.133333 = 0.589898·C + 0.133333.
    let c = shade(&ads(0.1, 0.6, 0.3, 4.0), n, l, v);
    assert_near(c, DVec3::new(0.546262, 0.487272, 0.239515), 1e-6);
    // The specular colour tints only the highlight.
    let mut tinted = ads(0.1, 0.6, 0.3, 4.0);
    tinted.specular_color = DVec3::new(1.0, 0.0, 0.5);
    let c = shade(&tinted, n, l, v);
    assert_near(c, 0.589898 * C + DVec3::new(0.133333, 0.0, 0.066667), 1e-6);
}

#[test]
fn ads_with_the_light_at_or_below_the_horizon_is_ambient_only() {
    let n = DVec3::Z;
    let shading = ads(0.1, 0.6, 0.3, 4.0);
    // Light straight below; viewer anywhere.
    let c = shade(&shading, n, DVec3::NEG_Z, DVec3::new(0.0, 0.6, 0.8));
    assert_eq!(c, 0.1 * C);
    // Grazing light (n·L = 0) with the viewer exactly in its mirror direction: no highlight.
    let c = shade(&shading, n, DVec3::X, DVec3::NEG_X);
    assert_eq!(c, 0.1 * C);
}

#[test]
fn orange_book_highlight_is_not_gated_on_n_dot_l() {
    // Light just below the horizon, L = normalize(1, 0, −0.1); viewer near the
    // opposite horizon, v = normalize(−1, 0, 0.1). Ê·reflect(L, n) = 0.99/1.01.
    let n = DVec3::Z;
    let l = DVec3::new(1.0, 0.0, -0.1).normalize();
    let v = DVec3::new(-1.0, 0.0, 0.1).normalize();
    let c = shade(&orange_book(0.5, 1.0), n, l, v);
    assert_near(c, DVec3::splat(0.5 * 0.99 / 1.01), 1e-12);
    // The ads model shows only its ambient term there.
    assert_eq!(shade(&ads(0.1, 0.6, 0.3, 1.0), n, l, v), 0.1 * C);
}

#[test]
fn both_models_reflect_the_same_way() {
    // Ê·reflect(L, n) = v·reflect(−L, n) with Ê = −v: with ka = 0 and kd = 1, ads and
    // orange-book with the same exponent differ only by the n·L > 0 gate.
    let (n, l) = setup();
    let v = DVec3::new(0.3, 0.4, 0.866).normalize();
    let mut a = ads(0.0, 1.0, 0.25, 3.0);
    a.specular_color = DVec3::ONE;
    let ob = orange_book(0.25, 3.0);
    assert_near(shade(&a, n, l, v), shade(&ob, n, l, v), 1e-15);
}

#[test]
fn shaded_colours_are_clamped_to_one() {
    let (n, l) = setup();
    let c = shade(&ads(1.0, 1.0, 1.0, 1.0), n, l, DVec3::new(1.0, 1.0, 2.0).normalize());
    assert_eq!(c, DVec3::ONE);
    let c = shade(&orange_book(3.0, 1.0), n, l, DVec3::new(1.0, 1.0, 2.0).normalize());
    assert_eq!(c, DVec3::ONE);
}

#[test]
fn shade_uses_its_vectors_as_given() {
    // Not renormalized: a light vector of length ½ (an interpolated per-vertex vector)
    // halves the diffuse term.
    let (n, l) = setup();
    let full = shade(&orange_book(0.0, 1.0), n, l, DVec3::Z);
    let half = shade(&orange_book(0.0, 1.0), n, 0.5 * l, DVec3::Z);
    assert_near(half, 0.5 * full, 1e-15);
}

#[test]
fn light_and_view_vectors() {
    let p = DVec3::new(3.0, 4.0, 0.0);
    let n = DVec3::new(0.0, 0.6, 0.8);
    let point = Light::Point { position: DVec3::ZERO };
    assert_near(light_vector(&point, p, n), DVec3::new(-0.6, -0.8, 0.0), 1e-15);
    let point = Light::Point { position: DVec3::new(3.0, 4.0, 2.0) };
    assert_near(light_vector(&point, p, n), DVec3::Z, 1e-15);
    // A directional light is the same everywhere.
    let sun = Light::Directional { direction: DVec3::new(0.0, 0.0, 5.0) };
    assert_eq!(light_vector(&sun, p, n), DVec3::Z);
    assert_eq!(light_vector(&sun, DVec3::new(-7.0, 1.0, -30.0), n), DVec3::Z);
    // Viewer at the eye-space origin.
    assert_near(view_vector(DVec3::new(3.0, 0.0, -4.0)), DVec3::new(-0.6, 0.0, 0.8), 1e-15);
}

#[test]
fn a_point_light_on_the_surface_shines_along_the_normal() {
    // normalize(0) would be NaN; the limit from above the surface is the normal.
    let n = DVec3::new(0.0, 0.6, 0.8);
    let p = DVec3::new(0.25, -1.0, -3.0);
    let on = Light::Point { position: p };
    assert_eq!(light_vector(&on, p, n), n);
    let almost = Light::Point { position: p + DVec3::splat(1e-13) };
    assert_eq!(light_vector(&almost, p, n), n, "within LIGHT_AT_SURFACE_EPSILON");
    let above = Light::Point { position: p + 1e-6 * n };
    assert_near(light_vector(&above, p, n), n, 1e-9);
    let beside = Light::Point { position: p + DVec3::new(1e-9, 0.0, 0.0) };
    assert_near(light_vector(&beside, p, n), DVec3::X, 1e-6);
}
