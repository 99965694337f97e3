//! The error attribution's variants (`compare --ablate`) on lavapipe and on
//! SwiftShader with the validation layer required, against the f64 formulas.
//!
//! On a flat plane the frame is the same everywhere and the flat triangles are the
//! surface, so the only things that can separate a variant from the exact answer
//! are the per-vertex light and eye vectors: steps 2 and 3 build them per fragment
//! and must be exact (up to f32 and UNORM rounding) on any plane, however coarse.

use crate::common;
use crate::on_each_driver;
use bumpmap::render::{AblationStep, Variant};
use bumpmap::scene::Scene;
use common::{exact_unit_plane_pixel, renderer, Driver, UNIT_PLANE_VIEW};

/// The largest |pixel − exact| over the image and every channel, in levels.
fn worst(img: &image::RgbaImage, s: &Scene) -> f64 {
    let mut worst = 0.0f64;
    for row in 0..100 {
        for col in 0..100 {
            let e = exact_unit_plane_pixel(s, col, row);
            let p = img.get_pixel(col, row).0;
            for c in 0..3 {
                worst = worst.max((p[c] as f64 - e[c]).abs());
            }
        }
    }
    worst
}

fn plane(overrides: &[&str]) -> Scene {
    let overrides: Vec<String> = overrides.iter().map(|s| s.to_string()).collect();
    // Each variant's keys come from the overrides; start their tables empty.
    let text = UNIT_PLANE_VIEW.to_string() + "[light]\n[bump]\npattern = \"none\"\n[shading]\nmodel = \"ads\"\n";
    Scene::parse(&text, "test scene", &overrides).unwrap_or_else(|e| panic!("{e}"))
}

const PATTERNS: [&[&str]; 3] = [
    &["bump.pattern=ripple-planar", "bump.period=0.15", "bump.amplitude=0.008", "bump.angle_deg=30"],
    &["bump.pattern=ripple-radial", "bump.period=0.2", "bump.amplitude=0.01", "bump.center=[0.3,0.6]", "bump.time=0.2"],
    &["bump.pattern=none"],
];
const MODELS: [&[&str]; 2] = [
    &["shading.model=ads", "shading.ka=0.1", "shading.kd=0.6", "shading.ks=0.5", "shading.shininess=16"],
    &["shading.model=orange-book", "shading.specular_factor=0.5", "shading.specular_exponent=6"],
];
/// A point light close above the plane (0.3 above its centre) and a directional one.
const LIGHTS: [&[&str]; 2] = [
    &["light.kind=point", "light.position=[0.45,0.55,-0.2]"],
    &["light.kind=directional", "light.position=[-0.3,0.5,0.8]"],
];

on_each_driver!(every_ablation_step_matches_the_f64_formulas_on_a_fine_plane);
fn every_ablation_step_matches_the_f64_formulas_on_a_fine_plane(driver: Driver) {
    // 100 quads per side, one per pixel: even the per-vertex steps interpolate over
    // a pixel only. Tolerance 1 level, as for the surface-local convention in
    // render.rs (UNORM rounding 0.5 + f32 + interpolation over one pixel; measured
    // worst 0.537 on lavapipe, 0.566 on SwiftShader).
    let mut r = renderer(driver);
    for pattern in PATTERNS {
        for model in MODELS {
            for light in LIGHTS {
                let overrides: Vec<&str> =
                    ["mesh.subdivisions=100"].iter().chain(pattern).chain(model).chain(light).copied().collect();
                let s = plane(&overrides);
                for step in AblationStep::ALL {
                    let img = r.render_variant(&s, Variant::Ablation(step)).unwrap();
                    let w = worst(&img, &s);
                    assert!(w <= 1.0, "{step:?} with {overrides:?}: {w:.3} levels from the exact value");
                }
            }
        }
    }
}

on_each_driver!(per_fragment_light_and_eye_vectors_are_exact_on_a_coarse_plane);
fn per_fragment_light_and_eye_vectors_are_exact_on_a_coarse_plane(driver: Driver) {
    // One quad (two triangles) for the whole plane and the point light 0.3 above it:
    // per-vertex L is far from the per-fragment one. Steps 2 and 3 build L and E per
    // fragment from the interpolated position, which on a flat triangle is the exact
    // point, so they must be within 0.6 level (UNORM rounding + f32, as the eye
    // convention in render.rs; measured: 0.500 for both models on lavapipe, 0.524
    // (ads) and 0.519 (orange-book) on SwiftShader); the
    // per-vertex steps 0 and 1 are not (measured worst: step 0 166 (ads) and 188
    // (orange-book) levels, step 1 96 and 67: renormalizing fixes the length of
    // the interpolated L, not its direction).
    let mut r = renderer(driver);
    for model in MODELS {
        let overrides: Vec<&str> =
            ["mesh.subdivisions=1"].iter().chain(PATTERNS[0]).chain(model).chain(LIGHTS[0]).copied().collect();
        let s = plane(&overrides);
        let base = worst(&r.render_variant(&s, Variant::SURFACE_LOCAL).unwrap(), &s);
        let renorm = worst(&r.render_variant(&s, Variant::Ablation(AblationStep::Renormalized)).unwrap(), &s);
        let per_fragment =
            worst(&r.render_variant(&s, Variant::Ablation(AblationStep::PerFragmentVectors)).unwrap(), &s);
        let exact_frame = worst(&r.render_variant(&s, Variant::Ablation(AblationStep::ExactFrame)).unwrap(), &s);
        assert!(per_fragment <= 0.6 && exact_frame <= 0.6, "{model:?}: {per_fragment:.3}, {exact_frame:.3}");
        // And so they agree with the eye convention, pixel by pixel, within a level
        // (measured: identical but for a few f32 rounding ties).
        let eye = r.render_variant(&s, Variant::EYE).unwrap();
        for step in [AblationStep::PerFragmentVectors, AblationStep::ExactFrame] {
            let img = r.render_variant(&s, Variant::Ablation(step)).unwrap();
            let diff = img.as_raw().iter().zip(eye.as_raw()).map(|(a, b)| a.abs_diff(*b)).max().unwrap();
            assert!(diff <= 1, "{model:?} {step:?}: {diff} levels from eye");
        }
        assert!(base > 120.0 && renorm > 50.0 && renorm < base, "{model:?}: {base:.3}, {renorm:.3}");
    }
}
