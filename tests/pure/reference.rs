//! The exact CPU reference against hand-computed answers, dense sampling and its
//! own symmetries. No GPU: these run anywhere.
//!
//! Levels: 1 level = 1/255; `Reference::levels` are the unquantized colours in
//! levels, `Reference::image` the UNORM8-rounded ones.

use crate::common;
use bumpmap::math::camera::Ray;
use bumpmap::math::intersect;
use bumpmap::math::mesh::Surface;
use bumpmap::math::shading;
use bumpmap::reference::{self, ReferenceError, ReferenceOptions, Tracer, MAX_SAMPLES};
use bumpmap::scene::Scene;
use common::{every_pattern_model_and_light, exact_unit_plane_pixel, Rng, RIPPLE_TAIL, SPHERE_VIEW, UNIT_PLANE_VIEW};
use glam::{DVec2, DVec3};
use std::f64::consts::{PI, TAU};

fn scene(text: &str, overrides: &[&str]) -> Scene {
    let overrides: Vec<String> = overrides.iter().map(|s| s.to_string()).collect();
    Scene::parse(text, "test scene", &overrides).unwrap_or_else(|e| panic!("{e}"))
}

fn load(path: &str, overrides: &[&str]) -> Scene {
    let overrides: Vec<String> = overrides.iter().map(|s| s.to_string()).collect();
    Scene::load(std::path::Path::new(path), &overrides).unwrap_or_else(|e| panic!("{e}"))
}

fn render(s: &Scene, samples: u32) -> reference::Reference {
    reference::render(s, &ReferenceOptions { samples }).unwrap_or_else(|e| panic!("{e}"))
}

fn ray(origin: DVec3, direction: DVec3) -> Ray {
    Ray { origin, direction }
}

/// Asserts pixel (col, row)'s exact levels are within `tol` of `expected` and its
/// quantized RGB is `round(expected)`.
fn assert_known_pixel(r: &reference::Reference, col: u32, row: u32, expected: [f64; 3], tol: f64, what: &str) {
    let got = r.level(col, row);
    let px = r.image.get_pixel(col, row).0;
    for c in 0..3 {
        assert!(
            (got[c] - expected[c]).abs() <= tol,
            "{what}: pixel ({col},{row}) channel {c} is {:.6} levels, the hand value {:.3} (tol {tol})",
            got[c],
            expected[c]
        );
        assert_eq!(px[c], expected[c].round() as u8, "{what}: pixel ({col},{row}) channel {c} quantized");
    }
    assert_eq!(px[3], 255, "{what}: pixel ({col},{row}) is covered");
}

// ---------------------------------------------------------------------------------
// Torus intersection against dense sampling of its implicit function.

const R: f64 = 1.0;
const SMALL_R: f64 = 0.4;

fn torus_f(p: DVec3) -> f64 {
    intersect::torus_implicit(R, SMALL_R, p)
}

/// |F|/|∇F|: the distance to the surface to first order.
fn torus_distance(p: DVec3) -> f64 {
    let k = p.length_squared() + R * R - SMALL_R * SMALL_R;
    let grad = 4.0 * k * p - 8.0 * R * R * DVec3::new(p.x, p.y, 0.0);
    torus_f(p).abs() / grad.length()
}

/// What dense sampling says about a ray's first crossing of the torus with depth in
/// `[0, d_max]`: the depth of the first sign change of F on a grid of `steps`
/// cells, refined by bisection, or None.
fn dense_first_crossing(r: &Ray, d_max: f64, steps: usize) -> Option<f64> {
    let h = d_max / steps as f64;
    let f0 = torus_f(r.at(0.0));
    let mut prev = (0.0, f0);
    for i in 1..=steps {
        let d = i as f64 * h;
        let f = torus_f(r.at(d));
        if f == 0.0 || (f < 0.0) != (prev.1 < 0.0) {
            let (mut a, mut b) = (prev.0, d);
            let fa_neg = prev.1 < 0.0;
            for _ in 0..200 {
                let m = 0.5 * (a + b);
                if m <= a || m >= b {
                    break;
                }
                if (torus_f(r.at(m)) < 0.0) == fa_neg {
                    a = m;
                } else {
                    b = m;
                }
            }
            return Some(0.5 * (a + b));
        }
        prev = (d, f);
    }
    None
}

/// How the solver and dense sampling compare on one ray.
#[derive(Debug, PartialEq)]
enum Agreement {
    Both,
    Neither,
    /// The solver found a crossing inside one grid cell that dense sampling stepped over.
    GrazingFoundBySolverOnly,
}

fn compare_with_dense(r: &Ray, d_max: f64, steps: usize, what: &str) -> Agreement {
    let solver = intersect::torus(R, SMALL_R, r, 0.0, d_max);
    let dense = dense_first_crossing(r, d_max, steps);
    let speed = r.direction.length();
    if let Some(hit) = solver {
        assert!(
            torus_distance(hit.point) < 1e-12,
            "{what}: solver hit {hit:?} is {:e} from the surface",
            torus_distance(hit.point)
        );
        assert!((r.at(hit.depth) - hit.point).length() < 1e-12, "{what}: hit point off the ray {hit:?}");
    }
    match (solver, dense) {
        (Some(s), Some(d)) if ((s.depth - d) * speed).abs() < 1e-9 => Agreement::Both,
        (None, None) => Agreement::Neither,
        (Some(s), dense) => {
            // Allowed only before the dense crossing, where the grid cannot see it:
            // F is positive at both ends of the grid cell around the solver's root.
            assert!(dense.is_none_or(|d| s.depth < d), "{what}: solver {s:?}, dense {dense:?}");
            let h = d_max / steps as f64;
            let cell = (s.depth / h).floor();
            let (f_a, f_b) = (torus_f(r.at(cell * h)), torus_f(r.at((cell + 1.0) * h)));
            assert!(f_a > 0.0 && f_b > 0.0, "{what}: solver {s:?}, dense {dense:?}, F at the cell ends {f_a}, {f_b}");
            Agreement::GrazingFoundBySolverOnly
        }
        (None, Some(d)) => panic!("{what}: solver missed the dense crossing at depth {d} (F = {})", torus_f(r.at(d))),
    }
}

#[test]
fn torus_first_hit_matches_dense_sign_changes_on_thousands_of_random_rays() {
    // Rays from 3..6 units away aimed at random points of the torus' bounding box,
    // from inside the tube, and through the hole; each with a random speed (the
    // model-space direction of an eye ray is not unit length). 4000 rays × 20000
    // cells of 3e-4..6e-4 depth units each.
    let mut rng = Rng::new(7);
    let mut counts = [0usize; 3];
    let mut tally = |a: Agreement| match a {
        Agreement::Both => counts[0] += 1,
        Agreement::Neither => counts[1] += 1,
        Agreement::GrazingFoundBySolverOnly => counts[2] += 1,
    };
    for i in 0..4000 {
        let speed = rng.range(0.5, 2.0);
        let (origin, target) = match i % 4 {
            // From outside at the bounding box.
            0 | 1 => {
                let o = rng.vec3().normalize() * rng.range(3.0, 6.0);
                let t = DVec3::new(rng.range(-1.4, 1.4), rng.range(-1.4, 1.4), rng.range(-0.4, 0.4));
                (o, t)
            }
            // From outside through the hole (ρ < R − r = 0.6).
            2 => {
                let o = rng.vec3().normalize() * rng.range(3.0, 6.0);
                let a = rng.range(0.0, TAU);
                let t = DVec3::new(a.cos(), a.sin(), 0.0) * rng.range(0.0, 0.6) + DVec3::Z * rng.range(-0.4, 0.4);
                (o, t)
            }
            // From inside the tube: the first crossing is the way out.
            _ => {
                let (s, t) = (rng.range(0.0, 1.0), rng.range(0.0, 1.0));
                let inner = Surface::Torus { major_radius: R, minor_radius: SMALL_R * rng.range(0.0, 0.95) };
                (inner.point(s, t), rng.vec3() * 3.0)
            }
        };
        if (target - origin).length() < 1e-3 {
            continue;
        }
        let dir = (target - origin).normalize() * speed;
        let d_max = 12.0 / speed;
        tally(compare_with_dense(&ray(origin, dir), d_max, 20_000, &format!("random ray {i}")));
    }
    let [both, neither, grazing] = counts;
    assert!(both > 1500 && neither > 500, "hits {both}, misses {neither}, grazing {grazing}");
    // Measured: 3146 agreeing hits, 854 agreeing misses, none found by the solver only.
    assert!(grazing <= 4, "the solver found {grazing} crossings the grid stepped over");
}

#[test]
fn torus_near_tangent_rays_agree_with_dense_sampling() {
    // Tangent lines at random points (anywhere on the tube, also the saddle-shaped
    // inner half), moved off the surface by ±δ along the normal: the hard case for
    // any quartic solver. Each must agree with the grid or be a crossing too narrow
    // for it.
    let torus = Surface::Torus { major_radius: R, minor_radius: SMALL_R };
    let mut rng = Rng::new(8);
    let mut counts = [0usize; 3];
    for i in 0..2000 {
        let (s, t) = (rng.range(0.0, 1.0), rng.range(0.0, 1.0));
        let frame = torus.frame(s, t);
        let a = rng.range(0.0, TAU);
        let dir = a.cos() * frame.tangent_s + a.sin() * frame.tangent_t;
        let delta = [1e-3, 1e-6, -1e-6, -1e-3][i % 4];
        let origin = torus.point(s, t) + delta * frame.normal - 3.0 * dir;
        match compare_with_dense(&ray(origin, dir), 6.0, 60_000, &format!("tangent ray {i} (δ = {delta})")) {
            Agreement::Both => counts[0] += 1,
            Agreement::Neither => counts[1] += 1,
            Agreement::GrazingFoundBySolverOnly => counts[2] += 1,
        }
    }
    // δ = −1e-6 (inside) gives crossings 2·√(2δ/κ) ≥ 1.8e-3 apart (κ ≤ 1/r): wider
    // than the 1e-4 cells, so the grid sees them. Measured: 1337 agreeing hits, 663
    // agreeing misses, none found by the solver only.
    assert!(counts[0] > 1000, "hits {:?}", counts);
    assert!(counts[2] <= 20, "the solver found {} crossings the grid stepped over", counts[2]);
}

#[test]
fn torus_grazing_rays_at_the_outer_equator_hit_at_the_exact_chord() {
    // The outer equator ρ = R + r: a horizontal line in z = 0 at distance D = R + r − ε
    // from the axis crosses the circle ρ = R + r at ±√((R + r)² − D²) from its foot;
    // a vertical line at ρ = R + r − ε crosses the tube circle (ρ − R)² + z² = r² at
    // z = ±√(r² − (r − ε)²). Moved outward by ε both miss.
    let outer = R + SMALL_R;
    let mut rng = Rng::new(9);
    for eps in [1e-3, 1e-6, 1e-9, 1e-12] {
        for _ in 0..50 {
            let phi = rng.range(0.0, TAU);
            let radial = DVec3::new(phi.cos(), phi.sin(), 0.0);
            let around = DVec3::new(-phi.sin(), phi.cos(), 0.0);
            let speed = rng.range(0.5, 2.0);
            let cases = [
                (around, ((outer * outer) - (outer - eps) * (outer - eps)).sqrt()),
                (DVec3::Z, (SMALL_R * SMALL_R - (SMALL_R - eps) * (SMALL_R - eps)).sqrt()),
            ];
            for (dir, half_chord) in cases {
                let foot = (outer - eps) * radial;
                let r = ray(foot - 2.0 * dir, dir * speed);
                let hit = intersect::torus(R, SMALL_R, &r, 0.0, 10.0)
                    .unwrap_or_else(|| panic!("ε = {eps}, dir {dir}: no hit, expected a chord of {half_chord:e}"));
                let u = (hit.depth * speed) - 2.0;
                // Rounding the ray's points (size ≈ 2) to f64 moves them by a few 1e-16,
                // so ε by a relative ~1e-15/ε and the half-chord by half that: the
                // problem itself is no better conditioned (measured 2.2e-7 at ε = 1e-9).
                let tol = half_chord * (1e-9 + 2e-15 / eps);
                assert!((u + half_chord).abs() <= tol, "ε = {eps}, dir {dir}: u = {u:e}, exact −{half_chord:e}");
                let outside = ray((outer + eps) * radial - 2.0 * dir, dir * speed);
                assert_eq!(intersect::torus(R, SMALL_R, &outside, 0.0, 10.0), None, "ε = {eps}, dir {dir}: outside");
            }
        }
    }
}

#[test]
fn torus_vertical_rays_miss_in_the_hole_and_hit_the_tube_top_elsewhere() {
    // Down −z from z = 5 at radius ρ: inside the hole (ρ < 0.6) and outside (ρ > 1.4)
    // nothing; across the tube the top z = √(r² − (ρ − R)²), at depth 5 − z.
    for i in 0..=300 {
        let rho = 1.6 * i as f64 / 300.0;
        let a = 0.37 * i as f64;
        let r = ray(DVec3::new(rho * a.cos(), rho * a.sin(), 5.0), DVec3::NEG_Z);
        let hit = intersect::torus(R, SMALL_R, &r, 0.0, 20.0);
        let w = SMALL_R * SMALL_R - (rho - R) * (rho - R);
        if w < 0.0 {
            assert_eq!(hit, None, "ρ = {rho}");
        } else {
            let hit = hit.unwrap_or_else(|| panic!("ρ = {rho}: no hit, expected z = {}", w.sqrt()));
            assert!((hit.depth - (5.0 - w.sqrt())).abs() < 1e-9, "ρ = {rho}: {hit:?}, expected z = {}", w.sqrt());
        }
    }
}

#[test]
fn torus_horizontal_ray_through_the_axis_hits_all_four_walls_in_order() {
    // Along −x in z = 0 from x = 5: the quartic is biquadratic (q = 0, Ferrari's weak
    // case), with the walls at x = ±1.4, ±0.6, so at depths 3.6, 4.4, 5.6, 6.4.
    let r = ray(DVec3::new(5.0, 0.0, 0.0), DVec3::NEG_X);
    let mut near = 0.0;
    for expected in [3.6, 4.4, 5.6, 6.4] {
        let hit = intersect::torus(R, SMALL_R, &r, near, 20.0).unwrap_or_else(|| panic!("none after {near}"));
        assert!((hit.depth - expected).abs() < 1e-14, "after depth {near}: {hit:?}, expected {expected}");
        near = hit.depth + 1e-9;
    }
    assert_eq!(intersect::torus(R, SMALL_R, &r, near, 20.0), None);
}

// ---------------------------------------------------------------------------------
// Sphere and plane intersections against hand-computed points.

#[test]
fn sphere_intersections_match_hand_computed_points() {
    // Unit sphere at eye z = −3, orthographic rays down −z: at x the front is at
    // z = −3 + √(1 − x²), depth 3 − √(1 − x²).
    let s = scene(SPHERE_VIEW, &[]);
    let tracer = Tracer::new(&s).unwrap();
    let centre = tracer.hit(&ray(DVec3::ZERO, DVec3::NEG_Z)).unwrap();
    assert!((centre.depth - 2.0).abs() < 1e-15 && (centre.model_point - DVec3::Z).length() < 1e-15);
    assert!((centre.st - DVec2::new(0.0, 0.5)).length() < 1e-15, "(s, t) at +z: {}", centre.st);
    // x = 0.6: depth 2.2, model point (0.6, 0, 0.8), s = atan2(0.6, 0.8)/2π = 0.1024164.
    let h = tracer.hit(&ray(DVec3::new(0.6, 0.0, 0.0), DVec3::NEG_Z)).unwrap();
    assert!((h.depth - 2.2).abs() < 1e-15 && (h.model_point - DVec3::new(0.6, 0.0, 0.8)).length() < 1e-15);
    assert!((h.st - DVec2::new(0.10241638234956672, 0.5)).length() < 1e-15, "{}", h.st);
    // y = 0.6: t = ½ + atan2(0.6, 0.8)/π = 0.7048328.
    let h = tracer.hit(&ray(DVec3::new(0.0, 0.6, 0.0), DVec3::NEG_Z)).unwrap();
    assert!((h.st - DVec2::new(0.0, 0.7048327646991335)).length() < 1e-15, "{}", h.st);
    // Just outside the disc: nothing.
    assert_eq!(tracer.hit(&ray(DVec3::new(0.0, 1.0 + 1e-12, 0.0), DVec3::NEG_Z)), None);
}

#[test]
fn tilted_plane_intersection_matches_hand_computed_point_and_frame() {
    // Plane rotated 45° about x, at eye z = −2: model (s, t, 0) → eye (s, t·c, −2 + t·c),
    // c = √½. The eye ray (0, a, −1)·d meets it where a·d − 2 = −d: d = 2/(1 + a);
    // a = ¼: d = 1.6, t = 0.4/c = 0.5656854. Frame: B = x, T = (0, c, c), N = (0, −c, c).
    let s = scene(
        "[camera]\nprojection = \"perspective\"\n[model]\ntranslate = [0.0, 0.0, -2.0]\nrotate_deg = [45.0, 0.0, \
         0.0]\n[mesh]\nshape = \"plane\"\n[light]\n[bump]\npattern = \"none\"\n[shading]\nmodel = \"ads\"\n",
        &[],
    );
    let tracer = Tracer::new(&s).unwrap();
    let h = tracer.hit(&ray(DVec3::ZERO, DVec3::new(0.0, 0.25, -1.0))).unwrap();
    let c = std::f64::consts::FRAC_1_SQRT_2;
    assert!((h.depth - 1.6).abs() < 1e-14, "{h:?}");
    assert!((h.eye_point - DVec3::new(0.0, 0.4, -1.6)).length() < 1e-14, "{h:?}");
    assert!((h.st - DVec2::new(0.0, 0.565685424949238)).length() < 1e-14, "{h:?}");
    assert!((h.frame.tangent_s - DVec3::X).length() < 1e-15, "{:?}", h.frame);
    assert!((h.frame.tangent_t - DVec3::new(0.0, c, c)).length() < 1e-15, "{:?}", h.frame);
    assert!((h.frame.normal - DVec3::new(0.0, -c, c)).length() < 1e-15, "{:?}", h.frame);
    assert!(!h.back_facing);
    // The default plane is [−1, 1]²: the ray toward the eye point of (s, t) = (0, 1.1)
    // meets the plane off the patch.
    let off_patch = DVec3::new(0.0, 1.1 * c, -2.0 + 1.1 * c);
    assert_eq!(tracer.hit(&ray(DVec3::ZERO, off_patch / -off_patch.z)), None);
}

// ---------------------------------------------------------------------------------
// (s, t) inversion.

/// Parameter values on a grid of 1/64 plus values next to the seams.
fn params_with_seams() -> Vec<f64> {
    let mut v: Vec<f64> = (0..64).map(|i| i as f64 / 64.0).collect();
    v.extend([1e-12, 1e-9, 1e-6, 0.5 - 1e-12, 0.5 + 1e-12, 1.0 - 1e-6, 1.0 - 1e-9, 1.0 - 1e-12]);
    v
}

/// Distance between two periodic parameters in [0, 1).
fn circular(a: f64, b: f64) -> f64 {
    let d = (a - b).abs();
    d.min(1.0 - d)
}

#[test]
fn torus_params_round_trip_including_the_seams() {
    let torus = Surface::Torus { major_radius: 2.0, minor_radius: 0.5 };
    for &s in &params_with_seams() {
        for &t in &params_with_seams() {
            let st = intersect::surface_params(&torus, torus.point(s, t));
            assert!((0.0..1.0).contains(&st.x) && (0.0..1.0).contains(&st.y), "({s}, {t}) → {st}");
            // Both angles come from atan2 of coordinates of size ≥ r: 1e-15 turns.
            assert!(circular(st.x, s) < 1e-15 && circular(st.y, t) < 1e-15, "({s}, {t}) → {st}");
        }
    }
    // s = 1 and t = 1 are the seams' other side: they wrap to 0.
    assert_eq!(intersect::surface_params(&torus, torus.point(1.0, 1.0)), DVec2::ZERO);
}

#[test]
fn sphere_params_round_trip_including_the_seam_and_next_to_the_poles() {
    let sphere = Surface::Sphere { radius: 1.5 };
    let mut ts = params_with_seams();
    ts.push(1.0);
    for &s in &params_with_seams() {
        for &t in &ts {
            let p = sphere.point(s, t);
            let st = intersect::surface_params(&sphere, p);
            assert!((0.0..1.0).contains(&st.x) && (0.0..=1.0).contains(&st.y), "({s}, {t}) → {st}");
            assert!((st.y - t).abs() < 1e-15, "({s}, {t}) → {st}");
            // The longitude is atan2 of x = r·cos λ·sin φ and z = r·cos λ·cos φ, each with
            // a relative error of a few ulps, so it is accurate next to the poles too.
            assert!(circular(st.x, s) < 1e-15, "({s}, {t}) → {st}");
            // 1e-16 turns of s move the point by 2π·1.5·1e-16: 1e-14 is a few ulps.
            assert!((sphere.point(st.x, st.y) - p).length() < 1e-14, "({s}, {t}) → {st}");
        }
    }
    // The poles exactly: t is 0 or 1, and s = 0 where x = z = 0.
    assert_eq!(intersect::surface_params(&sphere, DVec3::new(0.0, 1.5, 0.0)), DVec2::new(0.0, 1.0));
    assert_eq!(intersect::surface_params(&sphere, DVec3::new(0.0, -1.5, 0.0)), DVec2::new(0.0, 0.0));
}

#[test]
fn plane_params_are_the_model_x_and_y() {
    let plane = Surface::Plane { min: DVec2::new(-1.0, -2.0), max: DVec2::new(3.0, 0.5) };
    for (s, t) in [(-1.0, -2.0), (3.0, 0.5), (0.25, -0.75), (1e-300, -1e-300)] {
        assert_eq!(intersect::surface_params(&plane, plane.point(s, t)), DVec2::new(s, t));
    }
}

// ---------------------------------------------------------------------------------
// Known-answer pixels on the plane.

#[test]
fn orange_book_scene_known_answer_pixels() {
    // The values of tests/gpu/render.rs, by hand from C = (0.7, 0.6, 0.18),
    // L = normalize(−1, −1, 2), Ê = normalize(x, y, −0.5),
    // colour = C·max(n·L, 0) + 0.5·max(Ê·reflect(L, n), 0), clamped, ×255.
    let r = render(&load("scenes/orange-book-bumps.toml", &[]), 1);
    assert_eq!(r.covered_count, 100 * 100, "the unit plane fills the view");
    let cases = [
        ((0, 99), "flat corner of a cell at (0.005, 0.005), n = (0,0,1)", [248.797, 227.976, 140.529]),
        ((12, 87), "bump centre (0.125, 0.125), n = (0,0,1)", [219.357, 198.536, 111.089]),
        ((17, 87), "on a bump at (0.175, 0.125): p = (0.2, 0), n = (0.2,0,1)/√1.04", [158.232, 139.858, 62.684]),
        ((12, 92), "on a bump at (0.125, 0.075): p = (0, −0.2), red clamps", [255.0, 232.576, 138.253]),
    ];
    for ((col, row), what, expected) in cases {
        // The hand values have 3 decimals: 1e-3 levels.
        assert_known_pixel(&r, col, row, expected, 1e-3, what);
    }
}

/// The same light and shading without a bump: C·(ka + kd·N·L) = (0.8, 0.5, 0.2)·0.66.
const FLAT_TAIL: &str = r#"[light]
kind = "directional"
position = [0.0, 0.6, 0.8]
[bump]
pattern = "none"
[shading]
model = "ads"
color = [0.8, 0.5, 0.2]
ka = 0.1
kd = 0.7
ks = 0.0
"#;

#[test]
fn planar_ripple_known_answers_at_crest_and_steepest_slopes() {
    // φ = 2π(t/P − Time), P = 0.2, Time = 0.025, A·k = 0.01·2π/0.2 = 0.314159.
    //   row 89: t = 0.105, φ = π (crest): n = (0,0,1), n·L = 0.8
    //   row 94: t = 0.055, φ = π/2: n = (0,−0.314159,1)/1.048187, n·L = 0.583394
    //   row 84: t = 0.155, φ = 3π/2: n = (0, 0.314159,1)/1.048187, n·L = 0.943052
    let level = |n_dot_l: f64| {
        let f = 0.1 + 0.7 * n_dot_l;
        [0.8 * f * 255.0, 0.5 * f * 255.0, 0.2 * f * 255.0]
    };
    let r = render(&scene(&(UNIT_PLANE_VIEW.to_string() + RIPPLE_TAIL), &[]), 1);
    for col in [3, 50, 96] {
        // n·L to 6 decimals: ≤ 0.7·0.8·255·5e-7 = 7e-5 levels; 1e-3 leaves a margin.
        assert_known_pixel(&r, col, 89, level(0.8), 1e-3, "crest");
        assert_known_pixel(&r, col, 94, level(0.583394), 1e-3, "slope facing away from the light");
        assert_known_pixel(&r, col, 84, level(0.943052), 1e-3, "slope facing the light");
    }
}

#[test]
fn unit_plane_reference_equals_the_f64_formulas_at_every_pixel_for_every_pattern_model_and_light() {
    // The identity frame and exact (s, t): the reference is these formulas, to the
    // rounding of the ray's inverse transform (1e-9 levels, measured 2e-12).
    let mut checked = 0;
    for (overrides, s) in every_pattern_model_and_light() {
        let r = render(&s, 1);
        assert_eq!(r.covered_count, 10_000, "{overrides:?}");
        for row in 0..100 {
            for col in 0..100 {
                let exact = exact_unit_plane_pixel(&s, col, row);
                let got = r.level(col, row);
                for c in 0..3 {
                    assert!(
                        (got[c] - exact[c]).abs() <= 1e-9,
                        "{overrides:?}: pixel ({col},{row}) channel {c}: {} vs exact {}",
                        got[c],
                        exact[c]
                    );
                    assert_eq!(r.image.get_pixel(col, row).0[c], reference::quantize_level(exact[c]));
                }
                checked += 1;
            }
        }
    }
    assert_eq!(checked, 24 * 10_000);
}

// ---------------------------------------------------------------------------------
// Coverage and the two-sided rule.

#[test]
fn sphere_silhouette_covers_exactly_the_pixel_centres_inside_the_disc() {
    // Pixel (col, row)'s centre is (x, y) = (−2 + (col + ½)/25, 2 − (row + ½)/25):
    // inside the unit disc ⇔ (2col + 1 − 100)² + (2row + 1 − 100)² ≤ 2500. No centre
    // is on the circle (a sum of two odd squares is 2 mod 8, 2500 is 4 mod 8).
    // Counted: 1976 centres (π·25² = 1963.5).
    let r = render(&scene(SPHERE_VIEW, &[]), 1);
    let mut inside = 0;
    for row in 0..100 {
        for col in 0..100 {
            let (i, j) = (2 * col as i64 + 1 - 100, 2 * row as i64 + 1 - 100);
            let disc = i * i + j * j <= 2500;
            inside += disc as usize;
            assert_eq!(r.is_covered(col, row), disc, "pixel ({col},{row})");
            assert_eq!(r.image.get_pixel(col, row).0[3], if disc { 255 } else { 0 }, "alpha at ({col},{row})");
            if !disc {
                assert_eq!(r.image.get_pixel(col, row).0[..3], [0, 0, 0], "background at ({col},{row})");
            }
        }
    }
    assert_eq!(inside, 1976);
    assert_eq!(r.covered_count, 1976);
}

#[test]
fn orthographic_sphere_is_front_facing_to_its_rim_although_n_dot_v_is_negative_there() {
    // The rasterizer's facing is the side the ray comes from. Orthographic rays run
    // along −z while V points at the eye-space origin: at the rim pixel (74, 50),
    // x = 0.98, the front point is (0.98, −0.02, −2.80) with N = (0.98, −0.02, 0.20),
    // V ∝ (−0.98, 0.02, 2.80), N·V = (−0.96 + 0.56)/2.97 < 0, yet the ray sees the
    // front: the reference must shade it as front.
    let s = scene(SPHERE_VIEW, &[]);
    let tracer = Tracer::new(&s).unwrap();
    let mut rim_with_negative_n_dot_v = 0;
    for row in 0..100 {
        for col in 0..100 {
            let Some(h) = tracer.hit(&tracer.camera().pixel_ray(col, row)) else { continue };
            assert!(!h.back_facing, "pixel ({col},{row}) seen from the front");
            if h.frame.normal.dot(shading::view_vector(h.eye_point)) < 0.0 {
                rim_with_negative_n_dot_v += 1;
            }
        }
    }
    assert!(rim_with_negative_n_dot_v > 50, "{rim_with_negative_n_dot_v} rim pixels have N·V < 0");
    let h = tracer.hit(&tracer.camera().pixel_ray(74, 50)).unwrap();
    assert!(h.frame.normal.dot(shading::view_vector(h.eye_point)) < 0.0 && !h.back_facing, "{h:?}");
}

/// An orthographic view of the plane [−1, 1]² at eye z = −2 over [−1, 1]².
const SQUARE_VIEW: &str = r#"
width = 64
height = 64
[camera]
projection = "orthographic"
left = -1.0
right = 1.0
bottom = -1.0
top = 1.0
[model]
translate = [0.0, 0.0, -2.0]
[mesh]
shape = "plane"
min = [-1.0, -1.0]
max = [1.0, 1.0]
"#;

#[test]
fn back_face_of_a_plane_turned_about_y_is_the_mirror_of_the_front() {
    // Turned 180° about y, the plane shows its back: (s, t) at eye (X, Y) is (−X, Y),
    // and the flipped frame (B, T, N) = (+x, −y, +z) makes the bumped normal
    // (n_s, −n_t, n_h)(−X, Y). A ripple along s (angle 90°: n_t = 0) under a directional
    // light and diffuse shading (ks = 0) is then exactly the front view mirrored left
    // to right. Without the two-sided rule it would be ambient only (n·L < 0).
    let tail = r#"[light]
kind = "directional"
position = [0.5, 0.0, 1.0]
[bump]
pattern = "ripple-planar"
amplitude = 0.02
period = 0.3
angle_deg = 90.0
time = 0.1
[shading]
model = "ads"
ka = 0.1
kd = 0.8
ks = 0.0
"#;
    let text = SQUARE_VIEW.to_string() + tail;
    let front = render(&scene(&text, &[]), 1);
    let back_scene = scene(&text, &["model.rotate_deg=[0.0,180.0,0.0]"]);
    let ambient = 0.1 * back_scene.shading.color.x * 255.0;
    let back = render(&back_scene, 1);
    assert_eq!((front.covered_count, back.covered_count), (64 * 64, 64 * 64));
    let tracer = Tracer::new(&back_scene).unwrap();
    let mut spread = (f64::INFINITY, 0.0f64);
    for row in 0..64 {
        for col in 0..64 {
            assert!(tracer.hit(&tracer.camera().pixel_ray(col, row)).unwrap().back_facing, "({col},{row})");
            let (b, f) = (back.level(col, row), front.level(63 - col, row));
            for c in 0..3 {
                assert!(
                    (b[c] - f[c]).abs() < 1e-9,
                    "({col},{row}) channel {c}: back {} vs front mirrored {}",
                    b[c],
                    f[c]
                );
            }
            spread = (spread.0.min(b[0]), spread.1.max(b[0]));
        }
    }
    // Lit, and the ripple shows: A·k = 0.42 tilts n by up to 23° about L's 27°, so
    // n·L ∈ [0.66, 1] and red ≥ (0.1 + 0.8·0.66)·C = 6.3× ambient, spread ≈ 0.27·C·255.
    assert!(spread.0 > 5.0 * ambient && spread.1 - spread.0 > ambient, "red {spread:?} levels, ambient {ambient}");
}

#[test]
fn back_face_equals_the_front_of_the_mirrored_plane_with_the_bumps_inverted() {
    // The same points seen from behind (rotate 180° about y) and from the front of the
    // mirrored plane (scale x by −1): the back's flipped frame (+x, −y, +z) gives
    // (n_s, −n_t, n_h); the mirror's frame (−x, +y, +z) (handedness −1) gives
    // (−n_s, n_t, n_h). They agree when the slopes are negated: the ripple half a
    // period later (−A·cos(φ − π) = A·cos φ). Any light, specular, perspective.
    let text = r#"
width = 64
height = 64
[camera]
projection = "perspective"
fov_y_deg = 60.0
[model]
translate = [0.0, 0.0, -2.0]
[mesh]
shape = "plane"
min = [-1.0, -1.0]
max = [1.0, 1.0]
[light]
kind = "point"
position = [0.4, 0.3, -1.2]
[bump]
pattern = "ripple-planar"
amplitude = 0.02
period = 0.3
angle_deg = 30.0
time = 0.1
[shading]
model = "ads"
ks = 0.6
shininess = 20.0
"#;
    let back = render(&scene(text, &["model.rotate_deg=[0.0,180.0,0.0]"]), 1);
    let mirror = render(&scene(text, &["model.scale=[-1.0,1.0,1.0]", "bump.time=0.6"]), 1);
    assert!(back.covered_count > 2000, "{} pixels", back.covered_count);
    assert_eq!(back.covered, mirror.covered);
    let worst = back
        .levels
        .iter()
        .zip(&mirror.levels)
        .flat_map(|(a, b)| (0..3).map(|c| (a[c] - b[c]).abs()))
        .fold(0.0, f64::max);
    assert!(worst < 1e-9, "back vs mirrored front: {worst:e} levels");
}

#[test]
fn camera_inside_the_sphere_sees_the_back_face_everywhere() {
    // Perspective camera at the centre of a sphere of radius 2: every ray leaves through
    // the inside at depth ≤ 2, every hit is back-facing and is lit as the inside.
    let s = scene(
        "width = 32\nheight = 32\n[camera]\nprojection = \"perspective\"\nfov_y_deg = 60.0\n[mesh]\nshape = \
         \"sphere\"\nradius = 2.0\n[light]\nposition = [0.0, 0.0, 0.0]\n[bump]\npattern = \"none\"\n[shading]\nmodel = \
         \"ads\"\n",
        &[],
    );
    let tracer = Tracer::new(&s).unwrap();
    for row in 0..32 {
        for col in 0..32 {
            let r = tracer.camera().pixel_ray(col, row);
            let h = tracer.hit(&r).unwrap_or_else(|| panic!("({col},{row}) misses"));
            assert!(h.back_facing && (h.eye_point.length() - 2.0).abs() < 1e-14, "({col},{row}): {h:?}");
            // The flipped normal points back at the eye (and the light) there.
            assert!((h.shading_frame().normal + h.eye_point / 2.0).length() < 1e-14, "({col},{row}): {h:?}");
        }
    }
    assert_eq!(render(&s, 1).covered_count, 32 * 32);
}

// ---------------------------------------------------------------------------------
// Perspective.

#[test]
fn perspective_hit_points_project_back_to_their_pixel_centres_and_lie_on_the_surface() {
    for path in ["scenes/default.toml", "scenes/sphere.toml", "scenes/torus.toml"] {
        let s = load(path, &["width=96", "height=80"]);
        let tracer = Tracer::new(&s).unwrap();
        let surface = *tracer.surface();
        let mut hits = 0;
        for row in 0..80 {
            for col in 0..96 {
                let Some(h) = tracer.hit(&tracer.camera().pixel_ray(col, row)) else { continue };
                hits += 1;
                let (x, y) = tracer.camera().project(h.eye_point);
                assert!(
                    (x - (col as f64 + 0.5)).abs() < 1e-9 && (y - (row as f64 + 0.5)).abs() < 1e-9,
                    "{path}: pixel ({col},{row}) hit projects to ({x}, {y})"
                );
                // The (s, t) name the hit point: the surface's point there is the hit.
                let on_surface = surface.point(h.st.x, h.st.y);
                assert!((on_surface - h.model_point).length() < 1e-12, "{path}: ({col},{row}) {h:?}");
                assert!(!h.back_facing, "{path}: closed or front-lit surfaces are seen from the front");
            }
        }
        assert!(hits > 96 * 80 / 5, "{path}: {hits} hits");
    }
}

#[test]
fn non_uniformly_scaled_torus_frame_is_the_normal_matrix_normal_and_orthonormal() {
    // Scale (1.6, 0.7, 1.2) and a rotation: the eye-space normal must be perpendicular
    // to both eye-space tangents M₃·∂P/∂s and M₃·∂P/∂t (what M₃⁻ᵀ guarantees), B must
    // point along M₃·∂P/∂s, and the frame is orthonormal and right-handed (B ⊥ N for
    // any invertible M₃, handedness +1 here).
    let s = load("scenes/torus.toml", &["width=64", "height=64", "model.scale=[1.6,0.7,1.2]"]);
    let tracer = Tracer::new(&s).unwrap();
    let m3 = glam::DMat3::from_mat4(s.model.matrix());
    let surface = *tracer.surface();
    let mut hits = 0;
    for row in 0..64 {
        for col in 0..64 {
            let Some(h) = tracer.hit(&tracer.camera().pixel_ray(col, row)) else { continue };
            hits += 1;
            let ds = (m3 * surface.dp_ds(h.st.x, h.st.y)).normalize();
            let dt = (m3 * surface.dp_dt(h.st.x, h.st.y)).normalize();
            let f = h.frame;
            assert!(f.normal.dot(ds).abs() < 1e-14 && f.normal.dot(dt).abs() < 1e-14, "({col},{row}): {f:?}");
            assert!((f.tangent_s - ds).length() < 1e-14, "({col},{row}): {f:?}");
            assert!(f.is_orthonormal(1e-14) && f.is_right_handed(), "({col},{row}): {f:?}");
        }
    }
    assert!(hits > 500, "{hits} hits");
}

// ---------------------------------------------------------------------------------
// Sub-pixel samples.

#[test]
fn one_sample_is_the_pixel_centre() {
    let s = load("scenes/torus.toml", &["width=48", "height=48"]);
    let r = render(&s, 1);
    let tracer = Tracer::new(&s).unwrap();
    for row in 0..48 {
        for col in 0..48 {
            let expected = tracer.color_at(col as f64 + 0.5, row as f64 + 0.5).unwrap_or(s.background) * 255.0;
            assert_eq!(r.level(col, row), expected.to_array(), "({col},{row})");
        }
    }
    assert_eq!(r, reference::render(&s, &ReferenceOptions::default()).unwrap());
}

#[test]
fn four_by_four_samples_of_a_constant_colour_are_that_colour() {
    // No bump, directional light, no specular: C·(ka + kd·N·L) everywhere, with
    // N·L = 0.8 for L = (0, 0.6, 0.8): (0.8, 0.5, 0.2)·0.66·255 levels.
    let s = scene(&(UNIT_PLANE_VIEW.to_string() + FLAT_TAIL), &[]);
    let r = render(&s, 4);
    let expected = [0.8 * 0.66 * 255.0, 0.5 * 0.66 * 255.0, 0.2 * 0.66 * 255.0];
    assert_eq!(r.covered_count, 10_000);
    for (i, level) in r.levels.iter().enumerate() {
        assert_eq!(r.coverage[i], 1.0);
        for c in 0..3 {
            assert!((level[c] - expected[c]).abs() < 1e-9, "pixel {i} channel {c}: {} vs {}", level[c], expected[c]);
        }
    }
}

#[test]
fn edge_pixel_coverage_is_the_fraction_of_samples_on_the_patch() {
    // The plane ends at x = 0.503, 30% into column 50 (x ∈ [0.50, 0.51]). With 16×16
    // samples at x = 0.50 + (i + ½)/1600 the patch holds i = 0..4 (i + ½ ≤ 4.8): 5/16 of
    // each row, so coverage 0.3125 (the area 0.3 within 1/16), alpha round(255·0.3125)
    // = 80, colour 5/16 plane + 11/16 background.
    let s = scene(&(UNIT_PLANE_VIEW.to_string() + FLAT_TAIL), &["mesh.max=[0.503,1.0]"]);
    let r = render(&s, 16);
    let plane = 0.8 * 0.66 * 255.0;
    for row in [0, 37, 99] {
        assert_eq!(r.coverage_at(50, row), 0.3125);
        assert!((r.coverage_at(50, row) - 0.3).abs() <= 1.0 / 16.0);
        assert_eq!(r.image.get_pixel(50, row).0[3], 80);
        assert!((r.level(50, row)[0] - 0.3125 * plane).abs() < 1e-9, "{:?}", r.level(50, row));
        assert_eq!((r.coverage_at(49, row), r.coverage_at(51, row)), (1.0, 0.0));
    }
    assert_eq!(r.covered_count, 51 * 100);
}

#[test]
fn sphere_disc_coverage_sums_to_its_area_in_pixels() {
    // With 8×8 samples the summed coverage estimates the disc's area π·25² = 1963.50
    // pixels; 1 pixel is about the error of 8×8 stratified sampling summed along the
    // ~157-pixel rim (measured +0.19).
    let r = render(&scene(SPHERE_VIEW, &[]), 8);
    let area: f64 = r.coverage.iter().sum();
    assert!((area - PI * 625.0).abs() < 1.0, "summed coverage {area}");
    let partial = r.coverage.iter().filter(|&&c| c > 0.0 && c < 1.0).count();
    assert!(partial > 100 && partial < 250, "{partial} rim pixels partly covered");
}

#[test]
fn zero_samples_and_more_than_the_maximum_are_errors_that_say_what_is_allowed() {
    let s = scene(SPHERE_VIEW, &[]);
    for samples in [0, MAX_SAMPLES + 1, 1000] {
        let err = reference::render(&s, &ReferenceOptions { samples }).unwrap_err();
        assert!(matches!(err, ReferenceError::Samples { samples: s } if s == samples), "{err:?}");
        let msg = err.to_string();
        assert!(msg.contains(&format!("samples = {samples}")) && msg.contains("1..=16"), "{msg}");
    }
    assert!(reference::render(&s, &ReferenceOptions { samples: MAX_SAMPLES }).is_ok());
}

#[test]
fn scenes_the_reference_cannot_render_exactly_are_errors_that_name_why() {
    let mut s = scene(SPHERE_VIEW, &[]);
    s.model.scale = DVec3::new(1.0, 0.0, 1.0);
    let err = reference::render(&s, &ReferenceOptions::default()).unwrap_err();
    assert!(matches!(err, ReferenceError::SingularModel { .. }), "{err}");
    assert!(err.to_string().contains("not invertible"), "{err}");

    let mut s = load("scenes/torus.toml", &[]);
    s.mesh = bumpmap::scene::MeshSpec::Torus { major_radius: 0.5, minor_radius: 0.5, segments: [8, 8] };
    let err = reference::render(&s, &ReferenceOptions::default()).unwrap_err().to_string();
    assert!(err.contains("ring torus") && err.contains("minor_radius 0.5"), "{err}");
}

#[test]
fn every_shipped_scene_has_a_reference_with_background_and_alpha_where_nothing_is_hit() {
    let mut paths: Vec<_> = std::fs::read_dir("scenes").unwrap().map(|e| e.unwrap().path()).collect();
    paths.sort();
    assert!(paths.len() >= 5);
    for path in paths {
        let s = Scene::load(&path, &["width=64".into(), "height=64".into()]).unwrap();
        // The asset scenes too (mesh files, maps: traced on the true triangles).
        let r = render(&s, 1);
        let bg = [s.background.x, s.background.y, s.background.z].map(reference::unorm8);
        assert!(r.covered_count > 64 * 64 / 20, "{}: {} pixels", path.display(), r.covered_count);
        for (i, p) in r.image.pixels().enumerate() {
            let covered = r.covered[i];
            assert_eq!(p.0[3], if covered { 255 } else { 0 }, "{}: pixel {i}", path.display());
            if !covered {
                assert_eq!(p.0[..3], bg, "{}: pixel {i}", path.display());
            }
            assert!(r.levels[i].iter().all(|l| (0.0..=255.0).contains(l)), "{}: {:?}", path.display(), r.levels[i]);
        }
    }
}

#[test]
fn surface_params_are_each_pixel_centres_exact_s_t_and_nan_off_the_surface() {
    // On the unit plane seen orthographically, (s, t) is the pixel centre's (x, y).
    let plane = Scene::parse(&(common::UNIT_PLANE_VIEW.to_string() + common::RIPPLE_TAIL), "test", &[]).unwrap();
    let st = bumpmap::reference::surface_params(&plane).unwrap();
    assert_eq!(st.len(), 100 * 100);
    for (col, row) in [(0, 0), (99, 0), (37, 58), (99, 99)] {
        let (s, t) = common::unit_plane_pixel_centre(&plane, col, row);
        let got = st[(row * 100 + col) as usize];
        assert!(
            (got[0] as f64 - s).abs() < 1e-6 && (got[1] as f64 - t).abs() < 1e-6,
            "({col}, {row}): {got:?} vs ({s}, {t})"
        );
    }
    // The sphere covers a disc of radius 25 pixels at the centre: the corners miss.
    let sphere = Scene::parse(common::SPHERE_VIEW, "test", &[]).unwrap();
    let st = bumpmap::reference::surface_params(&sphere).unwrap();
    assert!(st[0][0].is_nan() && st[0][1].is_nan(), "corner {:?}", st[0]);
    let centre = st[50 * 100 + 50];
    assert!((0.0..1.0).contains(&centre[0]) && (0.0..1.0).contains(&centre[1]), "centre {centre:?}");
}

#[test]
fn a_one_sample_reference_keeps_the_surface_params_bit_for_bit_and_more_samples_none() {
    // What a compare page's inspector shows comes from the reference's own trace: the
    // same (s, t) as tracing the pixel centres again, hits and misses alike.
    let bits = |st: &[[f32; 2]]| st.iter().map(|p| p.map(f32::to_bits)).collect::<Vec<_>>();
    for (path, sets) in [
        ("scenes/torus.toml", &["width=64", "height=48"][..]),
        ("scenes/sphere.toml", &["width=40", "height=40"][..]),
        ("scenes/tiles-obj.toml", &["width=48", "height=48"][..]),
    ] {
        let s = load(path, sets);
        let traced = bumpmap::reference::surface_params(&s).unwrap();
        let r = render(&s, 1);
        let kept = r.st.as_deref().unwrap_or_else(|| panic!("{path}: one sample keeps its (s, t)"));
        assert_eq!(bits(kept), bits(&traced), "{path}");
        let misses = kept.iter().filter(|p| p[0].is_nan()).count();
        assert!(misses > 0 && misses < kept.len(), "{path}: {misses} misses of {}", kept.len());
        assert_eq!(misses, r.covered.iter().filter(|&&c| !c).count(), "{path}: a miss is an uncovered pixel");
        assert!(render(&s, 2).st.is_none(), "{path}: no sample lies on a pixel centre with 2×2");
    }
}

#[test]
fn a_hit_carries_its_st_derivatives_exactly_when_its_tracer_samples_a_texture() {
    use bumpmap::asset::bvh::Bvh;
    use bumpmap::asset::cache::AssetCache;
    use bumpmap::asset::Limits;
    use bumpmap::math::camera::PixelCamera;
    use bumpmap::reference::MeshTracer;
    // A procedural bump under a plain colour samples nothing; a normal map (a height
    // map is made one) or a base colour texture samples.
    let cases: [(&str, &[&str], bool); 6] = [
        ("scenes/default.toml", &[], false),
        ("scenes/height-map.toml", &[], true),
        ("scenes/height-map.toml", &["bump.pattern=ripple-radial"], true),
        ("scenes/normal-mapped-plane.toml", &[], true),
        ("scenes/tiles-obj.toml", &[], true),
        ("scenes/tiles-obj.toml", &["bump.pattern=ripple-radial"], false),
    ];
    for (path, overrides, samples) in cases {
        let s = load(path, overrides);
        let assets = AssetCache::new(Limits::default()).assets(&s).unwrap();
        let camera = PixelCamera::new(&s.camera, s.width, s.height);
        // The first pixel of the middle row, from the centre out, that sees the surface.
        let first_hit = |hit: &dyn Fn(&Ray) -> Option<bumpmap::reference::Hit>| {
            (0..s.width / 2).find_map(|dx| hit(&camera.pixel_ray(s.width / 2 + dx, s.height / 2)))
        };
        let hit = match &assets.mesh {
            Some(loaded) => {
                let bvh = Bvh::build(&loaded.mesh).unwrap();
                let tracer = MeshTracer::new(&s, &loaded.mesh, &bvh, &assets).unwrap();
                first_hit(&|ray| tracer.hit(ray))
            }
            None => {
                let tracer = Tracer::with_assets(&s, &assets).unwrap();
                first_hit(&|ray| tracer.hit(ray))
            }
        };
        let hit = hit.unwrap_or_else(|| panic!("{path} {overrides:?}: the middle row misses"));
        assert_eq!(hit.st_derivatives.is_some(), samples, "{path} {overrides:?}");
        if let Some([dx, dy]) = hit.st_derivatives {
            assert!(dx.is_finite() && dy.is_finite() && dx.length() > 0.0 && dy.length() > 0.0, "{path}: {dx} {dy}");
        }
    }
}
