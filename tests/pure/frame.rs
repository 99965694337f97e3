//! Frame conversions: the rows matrix (eye → surface-local) and the columns matrix
//! (surface-local → eye) are transposes; they are inverses only for orthonormal frames.

use crate::common;
use bumpmap::math::frame::Frame;
use common::Rng;
use glam::{DMat3, DVec3};
use std::f64::consts::FRAC_1_SQRT_2;

fn assert_mat_near(a: DMat3, b: DMat3, tol: f64) {
    let (a, b) = (a.to_cols_array(), b.to_cols_array());
    for k in 0..9 {
        assert!((a[k] - b[k]).abs() <= tol, "entry {k}: {} vs {} (tol {tol})", a[k], b[k]);
    }
}

fn assert_vec_near(a: DVec3, b: DVec3, tol: f64) {
    assert!((a - b).abs().max_element() <= tol, "{a} vs {b} (tol {tol})");
}

#[test]
fn rows_times_columns_is_identity_for_rotated_orthonormal_frames() {
    let mut rng = Rng::new(1);
    for _ in 0..200 {
        let r = rng.rotation();
        let frame = Frame::new(r * DVec3::X, r * DVec3::Y, r * DVec3::Z);
        assert!(frame.is_orthonormal(1e-12));
        assert!(frame.is_right_handed());
        assert_mat_near(frame.rows_matrix() * frame.columns_matrix(), DMat3::IDENTITY, 1e-12);
        assert_mat_near(frame.columns_matrix() * frame.rows_matrix(), DMat3::IDENTITY, 1e-12);
        // Round trip through surface-local and back.
        let v = rng.vec3();
        assert_vec_near(frame.to_eye(frame.to_surface_local(v)), v, 1e-12);
    }
}

#[test]
fn from_normal_tangent_with_perpendicular_inputs_is_orthonormal_and_right_handed() {
    let mut rng = Rng::new(2);
    for _ in 0..200 {
        let r = rng.rotation();
        // Unnormalized inputs: the constructor normalizes them.
        let normal = rng.range(0.2, 5.0) * (r * DVec3::Z);
        let tangent = rng.range(0.2, 5.0) * (r * DVec3::X);
        let frame = Frame::from_normal_tangent(normal, tangent, 1.0);
        assert!(frame.is_orthonormal(1e-12), "{frame:?}");
        assert!(frame.is_right_handed());
        assert_vec_near(frame.tangent_t, r * DVec3::Y, 1e-12);
    }
}

#[test]
fn to_surface_local_and_to_eye_are_the_rows_and_columns_matrices() {
    let mut rng = Rng::new(3);
    for _ in 0..100 {
        // Arbitrary, not orthonormal.
        let frame = Frame::new(rng.vec3(), rng.vec3(), rng.vec3());
        let v = rng.vec3();
        assert_vec_near(frame.to_surface_local(v), frame.rows_matrix() * v, 1e-14);
        assert_vec_near(frame.to_eye(v), frame.columns_matrix() * v, 1e-14);
        assert_mat_near(frame.rows_matrix(), frame.columns_matrix().transpose(), 0.0);
        assert_eq!(frame.rows_matrix().x_axis, DVec3::new(frame.tangent_s.x, frame.tangent_t.x, frame.normal.x));
    }
}

#[test]
fn both_conventions_give_the_same_n_dot_l_at_a_point_for_any_matrix() {
    // dot(n_local, M·L) == dot(Mᵀ·n_local, L): converting L eye → surface-local (rows)
    // or the normal surface-local → eye (columns) gives the same n·L, before any
    // normalization, even for a sheared, scaled frame.
    let mut rng = Rng::new(4);
    let frame = Frame::new(DVec3::new(1.0, 0.3, 0.0), DVec3::new(0.2, 1.5, 0.1), DVec3::new(0.0, 0.4, 0.9));
    assert!(!frame.is_orthonormal(0.1));
    for _ in 0..100 {
        let n_local = rng.vec3();
        let l = rng.vec3();
        let surface_local = n_local.dot(frame.to_surface_local(l));
        let eye = frame.to_eye(n_local).dot(l);
        assert!((surface_local - eye).abs() <= 1e-14, "{surface_local} vs {eye}");
    }
}

#[test]
fn a_sheared_frame_has_transpose_not_inverse_and_the_conventions_diverge_once_normalized() {
    // Tangent at 45° to the normal: B = (1,0,1)/√2, N = z, T = cross(N, B) = (0, 1/√2, 0),
    // as the shaders build it (no Gram–Schmidt, T not normalized).
    let frame = Frame::from_normal_tangent(DVec3::Z, DVec3::new(1.0, 0.0, 1.0), 1.0);
    assert_vec_near(frame.tangent_s, DVec3::new(FRAC_1_SQRT_2, 0.0, FRAC_1_SQRT_2), 1e-15);
    assert_vec_near(frame.tangent_t, DVec3::new(0.0, FRAC_1_SQRT_2, 0.0), 1e-15);
    assert!(!frame.is_orthonormal(0.1));
    assert!(frame.is_right_handed());

    // rows · columns is the Gram matrix of B, T, N, not the identity.
    let gram = DMat3::from_cols(
        DVec3::new(1.0, 0.0, FRAC_1_SQRT_2),
        DVec3::new(0.0, 0.5, 0.0),
        DVec3::new(FRAC_1_SQRT_2, 0.0, 1.0),
    );
    assert_mat_near(frame.rows_matrix() * frame.columns_matrix(), gram, 1e-15);

    // n_local = (1,0,1)/√2, L = +x. Unnormalized both give n·L = 0.5 ...
    let n_local = DVec3::new(FRAC_1_SQRT_2, 0.0, FRAC_1_SQRT_2);
    let l = DVec3::X;
    let eye_normal = frame.to_eye(n_local);
    let l_local = frame.to_surface_local(l);
    assert!((eye_normal.dot(l) - 0.5).abs() < 1e-15);
    assert!((n_local.dot(l_local) - 0.5).abs() < 1e-15);
    // ... but normalizing the converted vector, as each convention does, gives
    // cos 67.5° = 0.382683 (eye) against cos 45° = 0.707107 (surface-local).
    let eye = eye_normal.normalize().dot(l);
    let surface_local = n_local.dot(l_local.normalize());
    assert!((eye - (std::f64::consts::PI / 8.0).sin()).abs() < 1e-12, "{eye}");
    assert!((surface_local - FRAC_1_SQRT_2).abs() < 1e-12, "{surface_local}");
}

#[test]
fn handedness_minus_one_flips_tangent_t_only() {
    let mut rng = Rng::new(5);
    for _ in 0..50 {
        let r = rng.rotation();
        let (n, t) = (r * DVec3::Z, r * DVec3::X);
        let right = Frame::from_normal_tangent(n, t, 1.0);
        let left = Frame::from_normal_tangent(n, t, -1.0);
        assert_eq!(left.tangent_t, -right.tangent_t);
        assert_eq!(left.tangent_s, right.tangent_s);
        assert_eq!(left.normal, right.normal);
        assert!(right.is_right_handed());
        assert!(!left.is_right_handed());
        assert!(left.is_orthonormal(1e-12));
    }
}

#[test]
fn identity_frame_maps_s_t_h_to_x_y_z() {
    let f = Frame::IDENTITY;
    let v = DVec3::new(0.25, -2.0, 3.5);
    assert_eq!(f.to_surface_local(v), v);
    assert_eq!(f.to_eye(v), v);
    assert_eq!(Frame::from_normal_tangent(DVec3::Z, DVec3::X, 1.0), Frame::IDENTITY);
}

#[test]
fn is_orthonormal_respects_its_tolerance() {
    let f = Frame::new(DVec3::X * (1.0 + 1e-6), DVec3::Y, DVec3::Z);
    assert!(f.is_orthonormal(2e-6));
    assert!(!f.is_orthonormal(5e-7));
    let g = Frame::new(DVec3::X, DVec3::new(1e-6, 1.0, 0.0), DVec3::Z);
    assert!(g.is_orthonormal(2e-6));
    assert!(!g.is_orthonormal(5e-7));
}
