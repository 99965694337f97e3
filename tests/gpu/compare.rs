//! `compare` and its error attribution on lavapipe and on SwiftShader with the validation layer
//! required: where the two conventions agree with the exact answer, where they
//! do not, by how much, and which step of the surface-local pipeline the error
//! comes from.
//!
//! The numbers asserted here were measured (lavapipe, Mesa 22.3.6, LLVM 15; and
//! SwiftShader as Debian 12's Chromium ships it) at the sizes below; the bounds
//! leave a few percent for another LLVM's f32 code, and where SwiftShader differs
//! its own bound is stated beside lavapipe's, with what was measured.
//! Where they come from is said at each test; docs/conventions.md has the
//! pictures. Errors are `mean_abs` in 8-bit levels against the unquantized
//! reference over the pixels both images cover (see `bumpmap::metrics`); the
//! floor of any 8-bit image is ~0.25 (the mean of a uniform rounding error), so
//! "exact" reads 0.25 mean, 0.5 max.

use crate::common::{per_driver, renderer, Driver};
use crate::on_each_driver;
use bumpmap::compare::{self, Ablation, CompareOptions, Comparison, PairKind};
use bumpmap::render::Renderer;
use bumpmap::scene::Scene;

fn load(path: &str, overrides: &[&str]) -> Scene {
    let overrides: Vec<String> = overrides.iter().map(|s| s.to_string()).collect();
    Scene::load(std::path::Path::new(path), &overrides).unwrap_or_else(|e| panic!("{e}"))
}

fn run(r: &mut Renderer, scene: &Scene, ablate: bool) -> Comparison {
    compare::compare(r, scene, &CompareOptions { ablate, truth: None }).unwrap_or_else(|e| panic!("{e}"))
}

/// `lo ≤ v ≤ hi`, with the measured value in the message.
fn assert_within(v: f64, lo: f64, hi: f64, what: &str) {
    assert!(v >= lo && v <= hi, "{what} = {v:.4}, expected in [{lo}, {hi}]");
}

/// The attribution's errors, step by step.
fn errors(a: &Ablation) -> Vec<f64> {
    a.steps.iter().map(|e| e.error).collect()
}

fn share(a: &Ablation, name: &str) -> f64 {
    a.steps.iter().find(|e| e.name == name).and_then(|e| e.share).unwrap_or_else(|| panic!("no share for {name}"))
}

/// What holds for every attribution: six steps, the shares telescope to 1 (by
/// construction: they are differences of one sequence over its first term), and
/// the changes, each step alone pixel by pixel, add up to at least the whole
/// (triangle inequality).
fn assert_accounts(a: &Ablation) {
    let names: Vec<&str> = a.steps.iter().map(|e| e.name).collect();
    assert_eq!(
        names,
        ["surface-local", "renormalize", "per-fragment-vectors", "exact-frame", "exact-geometry", "no-rounding"]
    );
    let sum = a.share_sum.expect("shares");
    assert!((sum - 1.0).abs() < 1e-12, "shares sum to {sum}");
    let parts: f64 = a.steps.iter().filter_map(|e| e.share).sum::<f64>() * a.total();
    assert!((parts - a.total()).abs() < 1e-9, "the parts {parts} make the whole {}", a.total());
    assert!(a.change_sum >= a.total() - 1e-9, "changes {} < whole {}", a.change_sum, a.total());
    assert_eq!(a.steps.last().unwrap().error, 0.0, "the reference against itself");
}

on_each_driver!(the_compared_reference_equals_the_hand_computed_pixels_of_the_orange_book_plane);
fn the_compared_reference_equals_the_hand_computed_pixels_of_the_orange_book_plane(driver: Driver) {
    // The known answers of tests/gpu/render.rs and tests/pure/reference.rs, by hand
    // from C = (0.7, 0.6, 0.18), L = normalize(−1, −1, 2), Ê = normalize(x, y, −0.5):
    // colour = C·max(n·L, 0) + 0.5·max(Ê·reflect(L, n), 0), clamped, ×255. What
    // `compare` measures against must be them: unquantized within 1e-3 (the hand
    // values' decimals), and its 8-bit image within 0.5 level (rounding).
    let s = load("scenes/orange-book-bumps.toml", &[]);
    let mut r = renderer(driver);
    let c = run(&mut r, &s, false);
    let cases = [
        ((0, 99), [248.797, 227.976, 140.529]),
        ((12, 87), [219.357, 198.536, 111.089]),
        ((17, 87), [158.232, 139.858, 62.684]),
        ((12, 92), [255.0, 232.576, 138.253]),
    ];
    for ((col, row), expected) in cases {
        let exact = c.reference.level(col, row);
        let byte = c.reference.image.get_pixel(col, row).0;
        for ch in 0..3 {
            assert!(
                (exact[ch] - expected[ch]).abs() < 1e-3,
                "({col},{row}) channel {ch}: {} vs {}",
                exact[ch],
                expected[ch]
            );
            assert!((byte[ch] as f64 - expected[ch]).abs() <= 0.5, "({col},{row}) channel {ch}: byte {}", byte[ch]);
        }
        assert_eq!(byte[3], 255, "covered");
    }
    // Directional light, flat plane, 10×10 quads: only the interpolated, not
    // renormalized, eye vector separates surface-local from exact (the viewer at
    // the eye-space origin sees this plane at up to 63° off axis, so E turns by a
    // few degrees per quad). Measured: eye max 0.50 (rounding); surface-local max
    // 1.21, 20 pixels (0.2%) above 1 level, mean 0.274 against eye's 0.253.
    assert!(c.pairs.metrics(PairKind::EyeVsReference).max_abs <= 0.5 + 1e-3);
    let local = c.pairs.metrics(PairKind::SurfaceLocalVsReference);
    assert!(local.max_abs <= 1.3 && local.over(1).unwrap().fraction < 0.005, "{local:?}");
    for kind in PairKind::ALL {
        assert_eq!(c.pairs.metrics(kind).coverage_mismatch.total, 0, "{kind:?}: the plane fills the view");
        assert_eq!(c.pairs.metrics(kind).compared, 100 * 100);
    }
}

on_each_driver!(on_a_fine_plane_under_a_directional_light_both_conventions_are_within_a_level_of_the_exact_answer);
fn on_a_fine_plane_under_a_directional_light_both_conventions_are_within_a_level_of_the_exact_answer(driver: Driver) {
    // Theory: with a directional light L is the same at every vertex and fragment,
    // a plane's frame is constant and its triangles are the surface, so only the
    // per-vertex eye vector is interpolated, over 1/128 of the plane: far below a
    // level. The radial ripple's cone point (the normal jumps at R = 0 when the
    // ripple has moved, bump.time ≠ 0) is excluded: pixels whose exact (s, t) is
    // within 0.02 of the centre (2 pixels here). Measured worst elsewhere on
    // lavapipe: 0.51 (surface-local) and 0.50 (eye) levels, at both times; 0
    // coverage mismatch. On SwiftShader: 1.902 (time 0) and 2.085 (time 0.3) in
    // both conventions, at the highlight, mean 0.2567 and 0.2571: SwiftShader
    // snaps the vertices to 1/16 pixel and interpolates from the snapped
    // positions, so each fragment's attributes are those of a point up to 1/32
    // pixel away, which a highlight of exponent 32 turns into levels
    // (tests/gpu/drivers.rs, docs/drivers.md); and 2 pixels at the plane's far
    // edge are covered by the render and not by the exact surface (the snapped
    // edge has moved over their centres).
    let (bound, coverage) = per_driver(driver, (1.0, 0), (2.2, 2));
    let mut r = renderer(driver);
    for time in ["0", "0.3"] {
        let s = load(
            "scenes/default.toml",
            &[
                "width=192",
                "height=192",
                "mesh.subdivisions=128",
                "light.kind=directional",
                "light.position=[0.3,0.8,0.6]",
                &format!("bump.time={time}"),
            ],
        );
        let c = run(&mut r, &s, false);
        let tracer = bumpmap::reference::Tracer::new(&s).unwrap();
        let near_cone =
            |col: u32, row: u32| tracer.hit(&tracer.camera().pixel_ray(col, row)).is_some_and(|h| h.st.length() < 0.02);
        let excluded = (0..192 * 192).filter(|&i| near_cone(i % 192, i / 192)).count();
        assert!(excluded > 0 && excluded < 40, "{excluded} pixels near the cone point");
        for (kind, image) in [(PairKind::SurfaceLocalVsReference, &c.surface_local), (PairKind::EyeVsReference, &c.eye)]
        {
            let mut worst = 0.0f64;
            for (col, row, p) in image.enumerate_pixels() {
                if p[3] == 0 || !c.reference.is_covered(col, row) || near_cone(col, row) {
                    continue;
                }
                let exact = c.reference.level(col, row);
                worst = (0..3).fold(worst, |w, ch| w.max((p[ch] as f64 - exact[ch]).abs()));
            }
            assert!(worst <= bound, "time {time}, {kind:?}: {worst:.3} levels from the exact answer (allowed {bound})");
            let m = c.pairs.metrics(kind);
            assert!(m.mean_abs < 0.26, "time {time}, {kind:?}: mean {:.4}, the rounding floor", m.mean_abs);
            assert_eq!(m.coverage_mismatch.total, coverage, "time {time}, {kind:?}");
        }
    }
}

on_each_driver!(a_near_point_light_over_large_triangles_is_surface_locals_error_and_eye_is_exact);
fn a_near_point_light_over_large_triangles_is_surface_locals_error_and_eye_is_exact(driver: Driver) {
    // The default scene (a point light 0.3 above a tilted plane) on 2×2 quads, 192².
    // Theory: on a plane, eye builds L and E per fragment from the exact point, so
    // it is exact; surface-local converts L and E at 9 vertices a unit apart and
    // interpolates them, which loses the highlight under the light.
    // Measured on lavapipe: surface-local mean 8.346, max 140.8 levels, 91.0% of
    // the pixels above 1 level; eye mean 0.248, max 0.50 (rounding only). On
    // SwiftShader eye is not quite exact: mean 0.289, max 3.05 levels, in the
    // highlight under the light (1.2 without it, in the ripple), where the
    // attributes it interpolates from vertices snapped to 1/16 pixel are those of
    // a point up to 1/32 pixel away (tests/gpu/drivers.rs, docs/drivers.md);
    // surface-local is as on lavapipe (mean 8.348).
    // Attribution (cumulative, shares of 8.346): renormalizing the shortened
    // interpolated vectors 8.3%, building them per fragment 88.7% (their direction:
    // interpolation turns L away from the light), the exact frame and the exact
    // geometry 0 (a plane's frame is constant and its triangles are the surface,
    // so these steps change no pixel), 8-bit rounding 3.0%. On SwiftShader "exact
    // geometry", the step from its GPU image to the rounded reference, also takes
    // that interpolation error: share 0.49%, change 0.124 levels (lavapipe 0.0001).
    let s = load("scenes/default.toml", &["width=192", "height=192", "mesh.subdivisions=2"]);
    let mut r = renderer(driver);
    let c = run(&mut r, &s, true);
    let local = c.pairs.metrics(PairKind::SurfaceLocalVsReference);
    let eye = c.pairs.metrics(PairKind::EyeVsReference);
    assert_within(local.mean_abs, 8.0, 8.7, "surface-local mean_abs");
    assert_within(local.max_abs, 130.0, 150.0, "surface-local max_abs");
    assert_within(local.over(1).unwrap().fraction, 0.88, 0.94, "surface-local fraction above 1 level");
    let (eye_max, eye_mean) = per_driver(driver, (0.5 + 1e-3, 0.26), (3.2, 0.30));
    assert!(eye.max_abs <= eye_max && eye.mean_abs < eye_mean, "eye: max {}, mean {}", eye.max_abs, eye.mean_abs);
    let a = c.ablation.as_ref().unwrap();
    assert_accounts(a);
    assert_within(share(a, "renormalize"), 0.06, 0.11, "share of renormalize");
    assert_within(share(a, "per-fragment-vectors"), 0.86, 0.91, "share of per-fragment vectors");
    let (geometry_share, change) = per_driver(driver, (1e-3, 1e-3), (0.006, 0.13));
    assert!(share(a, "exact-frame").abs() < 1e-3, "{:?}", errors(a));
    assert!(share(a, "exact-geometry").abs() < geometry_share, "{:?}", errors(a));
    assert_within(share(a, "no-rounding"), 0.025, 0.035, "share of rounding");
    // Steps 2 to 4 are the exact answer rounded: they change (almost) nothing.
    for step in &a.steps[3..5] {
        assert!(step.change.unwrap() < change, "{}: change {:?}", step.name, step.change);
    }
}

on_each_driver!(on_a_coarse_sphere_both_conventions_diverge_and_every_step_toward_the_exact_answer_helps);
fn on_a_coarse_sphere_both_conventions_diverge_and_every_step_toward_the_exact_answer_helps(driver: Driver) {
    // scenes/sphere.toml (Orange Book bumps, 16 around) on 8×4 segments, 192².
    // Theory: across triangles 45° wide the frame turns, the interpolated L and E
    // come out short (cos 22.5° = 0.92 halfway between two vertices) and turned,
    // and the flat triangles lie inside the sphere (by 1 − cos 22.5° = 7.6% of the
    // radius at an edge's midpoint, more inside a face), so
    // each pixel sees another point and another (s, t) than the exact surface:
    // the bumps land elsewhere.
    // Measured: surface-local mean 23.18, eye 14.78 (eye has the vectors per
    // fragment but the facets' (s, t)); between them 14.14; 3242 pixels covered by
    // the polygon outline or the sphere only (kept out of the errors).
    // Attribution of 23.18: renormalize 31.6%, per-fragment vectors 4.8%, exact
    // frame 2.0%, exact geometry 60.7% (the bumps in the wrong place), rounding
    // 1.0%; the error falls at every step. SwiftShader: the same to the digits
    // shown, but exact frame 1.9% and 3246 outline pixels (lavapipe 3242).
    let s = load("scenes/sphere.toml", &["width=192", "height=192", "mesh.segments=[8,4]"]);
    let mut r = renderer(driver);
    let c = run(&mut r, &s, true);
    let local = c.pairs.metrics(PairKind::SurfaceLocalVsReference);
    let eye = c.pairs.metrics(PairKind::EyeVsReference);
    let between = c.pairs.metrics(PairKind::SurfaceLocalVsEye);
    assert_within(local.mean_abs, 22.0, 24.4, "surface-local mean_abs");
    assert_within(eye.mean_abs, 14.0, 15.5, "eye mean_abs");
    assert_within(between.mean_abs, 13.4, 14.9, "surface-local vs eye mean_abs");
    assert!(local.mean_abs > 1.4 * eye.mean_abs, "surface-local is further from the exact answer than eye");
    assert_within(local.coverage_mismatch.total as f64, 3000.0, 3500.0, "silhouette pixels");
    assert_eq!(between.coverage_mismatch.total, 0, "the two conventions rasterize the same triangles");
    let a = c.ablation.as_ref().unwrap();
    assert_accounts(a);
    let e = errors(a);
    assert!(e.windows(2).all(|w| w[1] < w[0]), "every step reduces the error: {e:?}");
    assert_within(share(a, "renormalize"), 0.29, 0.34, "share of renormalize");
    assert_within(share(a, "per-fragment-vectors"), 0.035, 0.06, "share of per-fragment vectors");
    assert_within(share(a, "exact-frame"), 0.01, 0.03, "share of the exact frame");
    assert_within(share(a, "exact-geometry"), 0.58, 0.64, "share of the exact geometry");
}

on_each_driver!(on_a_coarse_torus_both_conventions_diverge_and_every_step_toward_the_exact_answer_helps);
fn on_a_coarse_torus_both_conventions_diverge_and_every_step_toward_the_exact_answer_helps(driver: Driver) {
    // scenes/torus.toml (a planar ripple, a directional light) on 12×6 segments, 192².
    // Theory: as on the sphere; 60° around the tube per segment puts an edge's
    // midpoint 1 − cos 30° = 13% of the tube radius inside the tube. The light is
    // directional, so per-vertex L is only
    // wrong through the turning frame, and the interpolated E through the
    // perspective. Measured: surface-local mean 11.63, eye 9.57, between them
    // 6.27; attribution of 11.63: renormalize 20.1%, per-fragment vectors 0.8%,
    // exact frame 3.3%, exact geometry 73.5%, rounding 2.2%. SwiftShader:
    // surface-local 11.64, eye 9.59, between 6.28; renormalize 20.0%, exact
    // geometry 73.7%, the rest the same.
    let s = load("scenes/torus.toml", &["width=192", "height=192", "mesh.segments=[12,6]"]);
    let mut r = renderer(driver);
    let c = run(&mut r, &s, true);
    let local = c.pairs.metrics(PairKind::SurfaceLocalVsReference);
    let eye = c.pairs.metrics(PairKind::EyeVsReference);
    assert_within(local.mean_abs, 11.0, 12.3, "surface-local mean_abs");
    assert_within(eye.mean_abs, 9.0, 10.1, "eye mean_abs");
    assert_within(c.pairs.metrics(PairKind::SurfaceLocalVsEye).mean_abs, 5.9, 6.7, "surface-local vs eye mean_abs");
    assert!(local.mean_abs > 1.15 * eye.mean_abs, "surface-local is further from the exact answer than eye");
    let a = c.ablation.as_ref().unwrap();
    assert_accounts(a);
    let e = errors(a);
    assert!(e.windows(2).all(|w| w[1] < w[0]), "every step reduces the error: {e:?}");
    assert_within(share(a, "renormalize"), 0.18, 0.22, "share of renormalize");
    assert_within(share(a, "per-fragment-vectors"), 0.0, 0.02, "share of per-fragment vectors");
    assert_within(share(a, "exact-frame"), 0.02, 0.045, "share of the exact frame");
    assert_within(share(a, "exact-geometry"), 0.70, 0.77, "share of the exact geometry");
}

on_each_driver!(compare_opening_measures_what_compare_does_and_the_renderer_keeps_the_assets_it_was_handed);
fn compare_opening_measures_what_compare_does_and_the_renderer_keeps_the_assets_it_was_handed(driver: Driver) {
    use bumpmap::asset::cache::AssetCache;
    use std::sync::Arc;
    // scenes/tiles-obj.toml (an OBJ mesh and a normal map: two files), 96², with the
    // attribution: the device opened while the reference is computed gives the same
    // images and numbers as an open renderer.
    let s = load("scenes/tiles-obj.toml", &["width=96", "height=96"]);
    let options = CompareOptions { ablate: true, truth: None };
    let (mut opened, c, early) =
        compare::compare_opening(|| Ok(renderer(driver)), &s, &options, |r| r.against().clone())
            .unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(early, c.reference, "the early hook sees the reference the comparison is measured against");
    let again = run(&mut renderer(driver), &s, true);
    assert_eq!((&c.surface_local, &c.eye), (&again.surface_local, &again.eye));
    assert_eq!(c.reference.levels, again.reference.levels);
    for kind in PairKind::ALL {
        assert_eq!(c.pairs.metrics(kind), again.pairs.metrics(kind), "{kind:?}");
    }
    assert_eq!(c.ablation.as_ref().map(|a| &a.steps), again.ablation.as_ref().map(|a| &a.steps));
    // The renderer's cache holds the scene's two files, each decoded once.
    assert_eq!(opened.assets().loads(), 2);
    // A cache handed over is the one the renderer draws from: the same mesh, not a
    // second load of the file.
    let mut cache = AssetCache::new(Default::default());
    let mesh = cache.assets(&s).unwrap().mesh.expect("a mesh file");
    opened.adopt_assets(cache);
    opened.render(&s).unwrap_or_else(|e| panic!("{e}"));
    assert!(Arc::ptr_eq(&opened.scene_assets(&s).unwrap().mesh.expect("a mesh file"), &mesh));
    assert_eq!(opened.assets().loads(), 2);
}
/// `compare_banded` in bands of 64 and of 37 rows gives `compare`'s numbers and
/// pixels: on SwiftShader every metric to the last bit and every pixel (its bands
/// are byte-identical to the whole frame); on lavapipe the reference's pixels and
/// the coverage exactly, the GPU pixels within 1 level in a few (the band's
/// attribute origin, see `bands_of_a_frame_are_the_whole_frames_pixels`), so the
/// means within 1e-3 level (measured on the 256² sphere: at most 2.3e-5).
fn banded_compare_gives_the_whole_frames_numbers(driver: Driver) {
    use bumpmap::compare::banded::compare_banded;
    use bumpmap::metrics::PixelDifference;
    use bumpmap::reference::RowHooks;
    let mut r = renderer(driver);
    let scene = load("scenes/sphere.toml", &["width=256", "height=256"]);
    let whole = run(&mut r, &scene, false);
    for band in [64u32, 37] {
        let (mut local, mut eye, mut exact, mut maps) = (Vec::new(), Vec::new(), Vec::new(), [vec![], vec![], vec![]]);
        let mut firsts = Vec::new();
        let banded = compare_banded(&mut r, &scene, band, &RowHooks::NONE, &mut |b| {
            firsts.push(b.first_row);
            local.extend_from_slice(b.surface_local);
            eye.extend_from_slice(b.eye);
            exact.extend_from_slice(b.reference);
            for (map, band_map) in maps.iter_mut().zip(b.maps) {
                map.extend_from_slice(band_map);
            }
            Ok(())
        })
        .unwrap();
        assert_eq!(firsts, (0..256).step_by(band as usize).collect::<Vec<u32>>());
        assert_eq!(exact, whole.reference.image.as_raw().as_slice(), "the reference, bit for bit");
        assert_eq!(
            banded.covered,
            [0, 1, 2].map(|i| [&whole.surface_local, &whole.eye, &whole.reference.image][i]
                .pixels()
                .filter(|p| p[3] != 0)
                .count())
        );
        for (i, kind) in PairKind::ALL.into_iter().enumerate() {
            let (b, w) = (banded.metrics(kind), whole.pairs.metrics(kind));
            let at = format!("{kind:?}, bands of {band}");
            assert_eq!((b.compared, &b.coverage_mismatch), (w.compared, &w.coverage_mismatch), "{at}");
            let outside =
                |m: &[PixelDifference]| m.iter().map(|p| matches!(p, PixelDifference::Value(_))).collect::<Vec<_>>();
            assert_eq!(outside(&maps[i]), outside(&whole.pairs.get(kind).map.pixels), "{at}");
            match driver.key {
                "swiftshader" => {
                    assert_eq!(b, w, "{at}: every number to the last bit");
                    assert_eq!(maps[i], whole.pairs.get(kind).map.pixels, "{at}");
                }
                _ => {
                    assert!(
                        (b.mean_abs - w.mean_abs).abs() < 1e-3 && (b.rmse - w.rmse).abs() < 1e-3,
                        "{at}: {b:?} {w:?}"
                    );
                    assert!((b.max_abs - w.max_abs).abs() <= 1.0, "{at}");
                }
            }
        }
        if driver.key == "swiftshader" {
            assert_eq!(
                (local.as_slice(), eye.as_slice()),
                (whole.surface_local.as_raw().as_slice(), whole.eye.as_raw().as_slice())
            );
        }
    }
}
on_each_driver!(banded_compare_gives_the_whole_frames_numbers);
