//! The bump patterns of docs/design.md: each normal is the normal of its own height field,
//! the ripples rotate, travel and animate as specified, and the special points (the
//! radial cone point, the Orange Book cell corners and rims) are defined.

use crate::common;
use bumpmap::math::bump::{self, RADIAL_CENTER_EPSILON};
use bumpmap::scene::BumpPattern;
use common::Rng;
use glam::{DVec2, DVec3};
use std::f64::consts::TAU;

/// Finite-difference step for ∂h/∂s, ∂h/∂t.
const STEP: f64 = 1e-6;
/// Allowed error per normal component against the finite-difference normal. The
/// central difference errs by about STEP²·A·k³/6 ≤ 1e-8 (A = 0.2, P = 0.1) plus
/// rounding ≈ 1e-16·|h|/STEP.
const FD_TOL: f64 = 1e-6;

/// normalize(−∂h/∂s, −∂h/∂t, 1) by central differences (dividing by the step as
/// actually represented).
fn fd_normal(pattern: &BumpPattern, s: f64, t: f64) -> DVec3 {
    let (s0, s1, t0, t1) = (s - STEP, s + STEP, t - STEP, t + STEP);
    let dh_ds = (bump::height(pattern, s1, t) - bump::height(pattern, s0, t)) / (s1 - s0);
    let dh_dt = (bump::height(pattern, s, t1) - bump::height(pattern, s, t0)) / (t1 - t0);
    DVec3::new(-dh_ds, -dh_dt, 1.0).normalize()
}

fn assert_near(a: DVec3, b: DVec3, tol: f64, what: &str) {
    let err = (a - b).abs().max_element();
    assert!(err <= tol, "{what}: {a} vs {b}, error {err:e} > {tol:e}");
}

fn planar(amplitude: f64, period: f64, angle_deg: f64, time: f64) -> BumpPattern {
    BumpPattern::RipplePlanar { amplitude, period, angle_deg, time }
}

fn radial(amplitude: f64, period: f64, center: [f64; 2], time: f64) -> BumpPattern {
    BumpPattern::RippleRadial { amplitude, period, center, time }
}

const ANGLES: [f64; 8] = [0.0, 17.0, 45.0, 90.0, 133.0, 180.0, -60.0, 270.0];
const TIMES: [f64; 4] = [0.0, 0.3, 0.75, 1.7];
const AMPLITUDES: [f64; 3] = [0.01, 0.05, 0.2];
const PERIODS: [f64; 3] = [0.1, 0.37, 1.0];

#[test]
fn planar_ripple_normal_is_the_normal_of_its_height_field() {
    let mut rng = Rng::new(10);
    let mut checked = 0;
    for angle in ANGLES {
        for time in TIMES {
            for a in AMPLITUDES {
                for p in PERIODS {
                    let pattern = planar(a, p, angle, time);
                    for _ in 0..20 {
                        let (s, t) = (rng.range(-2.0, 2.0), rng.range(-2.0, 2.0));
                        let n = bump::normal(&pattern, s, t);
                        assert_near(n, fd_normal(&pattern, s, t), FD_TOL, &format!("{pattern:?} at ({s}, {t})"));
                        checked += 1;
                    }
                }
            }
        }
    }
    assert_eq!(checked, 8 * 4 * 3 * 3 * 20);
}

#[test]
fn radial_ripple_normal_is_the_normal_of_its_height_field_away_from_the_centre() {
    let mut rng = Rng::new(11);
    let centers = [[0.0, 0.0], [0.5, 0.5], [-0.3, 1.2]];
    for center in centers {
        for time in TIMES {
            for a in AMPLITUDES {
                for p in PERIODS {
                    let pattern = radial(a, p, center, time);
                    for _ in 0..20 {
                        let (s, t) = (rng.range(-2.0, 2.0), rng.range(-2.0, 2.0));
                        // The cone point: the height field has no derivative at R = 0.
                        if DVec2::new(s - center[0], t - center[1]).length() < 1e-2 {
                            continue;
                        }
                        let n = bump::normal(&pattern, s, t);
                        assert_near(n, fd_normal(&pattern, s, t), FD_TOL, &format!("{pattern:?} at ({s}, {t})"));
                    }
                }
            }
        }
    }
}

#[test]
fn orange_book_normal_is_the_normal_of_its_height_field_inside_and_outside_bumps() {
    let mut rng = Rng::new(12);
    let (mut inside, mut outside) = (0, 0);
    for density in [1.0, 4.0, 10.5] {
        for size in [0.05, 0.15, 0.25, 0.5] {
            let pattern = BumpPattern::OrangeBook { density, size };
            for _ in 0..400 {
                let (s, t) = (rng.range(-1.5, 1.5), rng.range(-1.5, 1.5));
                let p = DVec2::new(bump::fract(density * s), bump::fract(density * t)) - 0.5;
                // Skip the cell edges (fract jumps) and the rim (slope jumps).
                let edge = 0.5 - 1e-4;
                if p.x.abs() > edge || p.y.abs() > edge || (p.length_squared() - size).abs() < 1e-4 {
                    continue;
                }
                if p.length_squared() < size {
                    inside += 1
                } else {
                    outside += 1
                }
                let n = bump::normal(&pattern, s, t);
                assert_near(n, fd_normal(&pattern, s, t), FD_TOL, &format!("{pattern:?} at ({s}, {t})"));
            }
        }
    }
    assert!(inside > 1000 && outside > 500, "inside {inside}, outside {outside}");
}

#[test]
fn every_normal_is_unit_and_matches_the_normalized_unnormalized_normal() {
    let mut rng = Rng::new(13);
    let patterns = [
        BumpPattern::None,
        planar(0.1, 0.3, 30.0, 0.2),
        radial(0.1, 0.3, [0.2, -0.1], 0.2),
        BumpPattern::OrangeBook { density: 4.0, size: 0.15 },
    ];
    for pattern in patterns {
        for _ in 0..500 {
            let (s, t) = (rng.range(-2.0, 2.0), rng.range(-2.0, 2.0));
            let n = bump::normal(&pattern, s, t);
            assert!((n.length() - 1.0).abs() < 1e-15, "{pattern:?}: |n| = {}", n.length());
            let u = bump::unnormalized_normal(&pattern, s, t);
            assert_eq!(u.z, 1.0);
            assert_near(n, u.normalize(), 1e-15, &format!("{pattern:?}"));
        }
    }
}

#[test]
fn no_bump_is_flat() {
    assert_eq!(bump::height(&BumpPattern::None, 0.3, -7.0), 0.0);
    assert_eq!(bump::normal(&BumpPattern::None, 0.3, -7.0), DVec3::Z);
}

#[test]
fn planar_ripple_at_angle_theta_is_the_unrotated_ripple_rotated_by_theta() {
    let mut rng = Rng::new(14);
    for angle in ANGLES {
        let (sin, cos) = angle.to_radians().sin_cos();
        for _ in 0..50 {
            let (s, t) = (rng.range(-2.0, 2.0), rng.range(-2.0, 2.0));
            // The point of the Θ = 0 ripple with the same phase: t' = w.
            let w = -s * sin + t * cos;
            let n0 = bump::normal(&planar(0.07, 0.3, 0.0, 0.4), rng.range(-2.0, 2.0), w);
            assert!(n0.x == 0.0, "the Θ = 0 ripple only tilts along t: {n0}");
            let rotated = DVec3::new(n0.x * cos - n0.y * sin, n0.x * sin + n0.y * cos, n0.z);
            let n = bump::normal(&planar(0.07, 0.3, angle, 0.4), s, t);
            assert_near(n, rotated, 1e-12, &format!("Θ = {angle}° at ({s}, {t})"));
        }
    }
}

#[test]
fn planar_ripple_travels_along_minus_sin_cos_and_is_constant_across() {
    let mut rng = Rng::new(15);
    let period = 0.3;
    for angle in ANGLES {
        let (sin, cos) = angle.to_radians().sin_cos();
        let travel = DVec2::new(-sin, cos);
        let crest = DVec2::new(cos, sin);
        let pattern = planar(0.05, period, angle, 0.25);
        for _ in 0..50 {
            let p = DVec2::new(rng.range(-2.0, 2.0), rng.range(-2.0, 2.0));
            let h = bump::height(&pattern, p.x, p.y);
            // Constant along the crest direction (cos Θ, sin Θ).
            let q = p + rng.range(-3.0, 3.0) * crest;
            assert!((bump::height(&pattern, q.x, q.y) - h).abs() < 1e-12, "Θ = {angle}°");
            // Periodic with period P along the travel direction (−sin Θ, cos Θ) ...
            let q = p + period * travel;
            assert!((bump::height(&pattern, q.x, q.y) - h).abs() < 1e-12, "Θ = {angle}°");
            // ... and the normal tilts along it only.
            let n = bump::normal(&pattern, p.x, p.y).truncate();
            assert!(n.perp_dot(travel).abs() < 1e-15, "Θ = {angle}°: {n} not along {travel}");
        }
        // At Θ = 0 the wave runs along +t: its phase grows with t.
        if angle == 0.0 {
            assert_eq!(travel, DVec2::Y);
        }
    }
}

#[test]
fn time_moves_the_waves_one_period_per_unit_time() {
    let mut rng = Rng::new(16);
    let period = 0.3;
    for angle in [0.0_f64, 45.0, 133.0] {
        let (sin, cos) = angle.to_radians().sin_cos();
        let travel = DVec2::new(-sin, cos);
        for _ in 0..50 {
            let p = DVec2::new(rng.range(-2.0, 2.0), rng.range(-2.0, 2.0));
            let time = rng.range(0.0, 2.0);
            let dt = rng.range(-1.0, 1.0);
            let now = planar(0.05, period, angle, time);
            let later = now.at_time(time + dt);
            // A whole unit of time is a whole period: the same surface.
            let h = bump::height(&now, p.x, p.y);
            assert!((bump::height(&now.at_time(time + 1.0), p.x, p.y) - h).abs() < 1e-12);
            // dt later, the same height sits dt·P further along the travel direction.
            let q = p + dt * period * travel;
            assert!((bump::height(&later, q.x, q.y) - h).abs() < 1e-12);
        }
    }
    // The radial ripple moves outward at the same speed.
    let center = [0.1, -0.2];
    let now = radial(0.05, period, center, 0.3);
    for r in [0.05, 0.4, 1.3] {
        for dt in [0.1, 0.5, 1.0] {
            let h = bump::height(&now, center[0] + r, center[1]);
            let h_later = bump::height(&now.at_time(0.3 + dt), center[0], center[1] + r + dt * period);
            assert!((h_later - h).abs() < 1e-12, "r = {r}, dt = {dt}");
        }
    }
}

#[test]
fn radial_ripple_height_and_slope_by_hand() {
    // A = 0.05, P = 0.25 (k = 8π), Time = 0, at R = 1/16 along +s: φ = π/2.
    let pattern = radial(0.05, 0.25, [0.5, 0.5], 0.0);
    let (s, t) = (0.5 + 0.0625, 0.5);
    assert!(bump::height(&pattern, s, t).abs() < 1e-15); // −A·cos(π/2)
    let u = bump::unnormalized_normal(&pattern, s, t);
    // Nx = −A·k·sin(π/2) = −0.4π, radial direction +s.
    assert_near(u, DVec3::new(-0.4 * std::f64::consts::PI, 0.0, 1.0), 1e-14, "radial +s");
    // The same distance along −t: the tilt turns with the direction.
    let u = bump::unnormalized_normal(&pattern, 0.5, 0.5 - 0.0625);
    assert_near(u, DVec3::new(0.0, 0.4 * std::f64::consts::PI, 1.0), 1e-14, "radial −t");
}

#[test]
fn radial_ripple_cone_point_is_flat_and_neighbours_approach_the_radial_slope() {
    let (a, p, time) = (0.05, 0.2, 0.1);
    let center = [0.3, -0.4];
    let pattern = radial(a, p, center, time);
    // Exactly at the centre, and anywhere within the epsilon: (0, 0, 1).
    assert_eq!(bump::normal(&pattern, center[0], center[1]), DVec3::Z);
    assert_eq!(bump::unnormalized_normal(&pattern, center[0], center[1]), DVec3::Z);
    let inside = 0.5 * RADIAL_CENTER_EPSILON;
    assert_eq!(bump::normal(&pattern, center[0] + inside, center[1]), DVec3::Z);

    // It is a real cone point: the limit slope −A·k·sin(−2π·Time) = 0.5π·sin(0.2π)
    // = 0.923291 is not 0.
    let k = TAU / p;
    let limit = -a * k * (-TAU * time).sin();
    assert!((limit - 0.923_291).abs() < 1e-6, "{limit}");
    for angle in [0.0_f64, 1.0, 2.5, 4.0] {
        let dir = DVec2::from_angle(angle);
        for r in [1e-3, 1e-4, 1e-5, 2.0 * RADIAL_CENTER_EPSILON] {
            let q = DVec2::from_array(center) + r * dir;
            let slope = bump::unnormalized_normal(&pattern, q.x, q.y).truncate();
            // |slope(r) − limit| ≤ A·k²·r (the slope's derivative in r is bounded by A·k²).
            let err = (slope - limit * dir).length();
            assert!(err <= a * k * k * r * (1.0 + 1e-9), "r = {r}: {slope} vs {}", limit * dir);
        }
    }
}

#[test]
fn orange_book_known_values() {
    // Density 4 (cells of 0.25), size 0.15.
    let pattern = BumpPattern::OrangeBook { density: 4.0, size: 0.15 };
    // Cell centre: p = (0, 0), flat top.
    assert_eq!(bump::normal(&pattern, 0.125, 0.125), DVec3::Z);
    assert_eq!(bump::height(&pattern, 0.125, 0.125), 0.0);
    // 0.05 to the right: c = (0.7, 0.5), p = (0.2, 0), d = 0.04, normal (0.2, 0, 1)/√1.04.
    let n = bump::normal(&pattern, 0.125 + 0.05, 0.125);
    assert_near(n, DVec3::new(0.2, 0.0, 1.0) / 1.04_f64.sqrt(), 1e-12, "p = (0.2, 0)");
    assert!((bump::height(&pattern, 0.175, 0.125) + 0.04 / 8.0).abs() < 1e-12);
    // Diagonal: c = (0.3, 0.6), p = (−0.2, 0.1), d = 0.05.
    let n = bump::normal(&pattern, 0.075, 0.15);
    assert_near(n, DVec3::new(-0.2, 0.1, 1.0) / 1.05_f64.sqrt(), 1e-12, "p = (−0.2, 0.1)");
    // Cell corner (0, 0): p = (−0.5, −0.5), d = 0.5 ≥ S: flat, on the base −S/(2D).
    assert_eq!(bump::normal(&pattern, 0.0, 0.0), DVec3::Z);
    assert_eq!(bump::height(&pattern, 0.0, 0.0), -0.15 / 8.0);

    // Exactly on the rim (d = S, all values exact in binary): flat.
    let rim = BumpPattern::OrangeBook { density: 4.0, size: 0.0625 };
    // c = (0.75, 0.5): p = (0.25, 0), d = 0.0625.
    assert_eq!(bump::normal(&rim, 0.1875, 0.125), DVec3::Z);
    assert_eq!(bump::unnormalized_normal(&rim, 0.1875, 0.125), DVec3::Z);
    // Just inside the rim the slope is p.x ≈ 0.25: the rim is a crease.
    let n = bump::normal(&rim, 0.1875 - 1e-9, 0.125);
    assert!((n.x / n.z - 0.25).abs() < 1e-8, "{n}");
}

#[test]
fn orange_book_height_is_continuous_across_the_rim() {
    let pattern = BumpPattern::OrangeBook { density: 4.0, size: 0.0625 };
    let (inside, outside) =
        (bump::height(&pattern, 0.1875 - 1e-9, 0.125), bump::height(&pattern, 0.1875 + 1e-9, 0.125));
    assert!((inside - outside).abs() < 1e-9, "{inside} vs {outside}");
    assert_eq!(outside, -0.0625 / 8.0);
}

#[test]
fn orange_book_bumps_repeat_across_zero_like_glsl_fract() {
    // GLSL fract(x) = x − floor(x); Rust's f64::fract (x − trunc(x)) would mirror the
    // pattern for negative s, t.
    assert_eq!(bump::fract(-0.25), 0.75);
    assert_eq!(bump::fract(1.25), 0.25);
    let mut rng = Rng::new(17);
    let density = 4.0;
    let pattern = BumpPattern::OrangeBook { density, size: 0.2 };
    for _ in 0..500 {
        let (s, t) = (rng.range(0.0, 1.0), rng.range(0.0, 1.0));
        let shift = -(rng.range(1.0, 12.0).floor()) / density;
        let a = bump::normal(&pattern, s, t);
        let b = bump::normal(&pattern, s + shift, t + shift);
        // Equal up to the rounding of s + shift, except where that rounding crosses an edge.
        if (a - b).abs().max_element() > 1e-9 {
            let p = DVec2::new(bump::fract(density * s), bump::fract(density * t)) - 0.5;
            assert!(
                p.abs().max_element() > 0.5 - 1e-9 || (p.length_squared() - 0.2).abs() < 1e-9,
                "({s}, {t}): {a} vs {b}"
            );
        }
    }
}
