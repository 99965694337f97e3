//! Baking a procedural bump into a normal map (`reference::bake`): the map read
//! back decodes to the pattern within its quantization bound at the texel centres,
//! and between them its bilinear filtering error falls with the square of the
//! texel size; what cannot be baked is refused by name.

use bumpmap::asset::geometry::Corners;
use bumpmap::asset::mipmap::MipChain;
use bumpmap::asset::normal_map::NormalEncoding;
use bumpmap::asset::sampler::{Sampler, Wrap};
use bumpmap::asset::texture::{decode_png, Role, Texture};
use bumpmap::asset::{from_corners, Limits, TangentMode};
use bumpmap::math::bump;
use bumpmap::reference::bake::{bake, BakeError, BakeOptions};
use bumpmap::scene::Scene;
use glam::{DVec2, DVec3};
use std::path::Path;

/// The default scene's radial ripple, centred on a plane over [0, 1]².
fn unit_plane() -> Scene {
    let overrides: Vec<String> =
        ["mesh.min=[0.0, 0.0]", "mesh.max=[1.0, 1.0]", "bump.center=[0.5, 0.5]"].map(String::from).to_vec();
    Scene::parse(bumpmap::scene::DEFAULT_SCENE_TOML, "test", &overrides).unwrap()
}

fn baked(scene: &Scene, size: u32, bits: u8) -> Texture {
    let png = bake(scene, None, &BakeOptions { size, bits }).unwrap();
    decode_png(&png, Path::new("baked.png"), Role::NormalMap, &Limits::default()).unwrap()
}

fn angle_deg(a: DVec3, b: DVec3) -> f64 {
    a.angle_between(b).to_degrees()
}

#[test]
fn a_baked_map_decodes_to_the_pattern_at_its_texel_centres_within_the_rounding_bound() {
    let scene = unit_plane();
    let mut worst = vec![];
    for bits in [8u8, 16] {
        let map = baked(&scene, 128, bits);
        assert_eq!((map.width, map.height), (128, 128));
        let mut max = 0.0f64;
        for y in 0..128 {
            for x in 0..128 {
                let [r, g, b, _] = map.texel(x, y).map(f64::from);
                let n = NormalEncoding::default().decode(DVec3::new(r, g, b));
                let st = DVec2::new((x as f64 + 0.5) / 128.0, (y as f64 + 0.5) / 128.0);
                max = max.max(angle_deg(n, bump::normal(&scene.bump, st.x, st.y)));
            }
        }
        // Each channel is off by at most half a step, 1/(2M) with M = 2ᵇ − 1, so the
        // vector 2c − 1 by at most √3/M: the angle by at most asin(√3/M).
        let bound = (3f64.sqrt() / ((1u32 << bits) - 1) as f64).asin().to_degrees();
        assert!(max <= bound, "{bits} bits: {max}° over the bound {bound}°");
        worst.push(max);
    }
    // Measured: 0.340° at 8 bits, 0.00136° at 16 (bounds 0.389° and 0.00151°).
    assert!(worst[0] > 0.3 && worst[1] < 0.0015, "{worst:?}");
}

/// The largest angle between the pattern and a `size`² 16-bit map of it, sampled
/// bilinearly (magnified, level 0) at 4096 points between the texel centres.
fn filtering_error(scene: &Scene, size: u32) -> f64 {
    let chain = MipChain::single(baked(scene, size, 16));
    let sampler = Sampler { wrap_s: Wrap::ClampToEdge, wrap_t: Wrap::ClampToEdge, ..Sampler::default() };
    let mut rng = fastrand::Rng::with_seed(12);
    let mut max = 0.0f64;
    for _ in 0..4096 {
        // Away from the ripple's centre, where its normal has a cone point, and from
        // the outer half texel of the coarsest map, where there is no texel centre
        // beyond to filter with (the ripple is not periodic: a repeating sampler
        // would blend the opposite edges there).
        let st = DVec2::new(rng.f64(), rng.f64());
        if (st - DVec2::splat(0.5)).length() < 0.05
            || st.min_element() < 1.0 / 128.0
            || st.max_element() > 127.0 / 128.0
        {
            continue;
        }
        let texel = sampler.sample_lod(&chain, st, -1.0).truncate();
        let n = NormalEncoding::default().decode(texel);
        max = max.max(angle_deg(n, bump::normal(&scene.bump, st.x, st.y)));
    }
    max
}

#[test]
fn between_texel_centres_the_filtering_error_falls_with_the_square_of_the_texel_size() {
    let scene = unit_plane();
    let errors: Vec<f64> = [64, 128, 256, 512].map(|size| filtering_error(&scene, size)).to_vec();
    // Measured: 0.799°, 0.197°, 0.0473°, 0.0126°: 4.06, 4.16 and 3.76 times less per
    // doubling (at 512² the 16-bit rounding, up to 0.0014°, starts to show).
    for pair in errors.windows(2) {
        let ratio = pair[0] / pair[1];
        assert!((3.5..4.5).contains(&ratio), "{errors:?}");
    }
    assert!(errors[3] < 0.015, "{errors:?}");
}

#[test]
fn what_cannot_be_baked_is_refused_by_name() {
    // The default plane spans [−1, 1]²: a map would repeat over it.
    let default = Scene::default_scene();
    let e = bake(&default, None, &BakeOptions::default()).unwrap_err();
    assert_eq!(
        e.to_string(),
        "the built-in plane (mesh.min and mesh.max) has (s, t) from (-1.000000, -1.000000) to (1.000000, 1.000000), \
         and a map covers [0, 1]² once: the pattern outside it cannot be baked (the map would repeat there)"
    );
    let scene = unit_plane();
    assert_eq!(bake(&scene, None, &BakeOptions { size: 0, bits: 8 }), Err(BakeError::Size { size: 0 }));
    assert_eq!(bake(&scene, None, &BakeOptions { size: 4097, bits: 8 }), Err(BakeError::Size { size: 4097 }));
    assert_eq!(bake(&scene, None, &BakeOptions { size: 8, bits: 12 }), Err(BakeError::Bits { bits: 12 }));
    // A mesh file without texture coordinates has no layout to bake into.
    let mut c = Corners::default();
    c.push_flat_grid([0.0, 0.0], 1.0, 1, |x, y| [x, y]);
    c.st = None;
    let loaded = from_corners(c, "flat", TangentMode::Auto).unwrap();
    let text = bumpmap::scene::DEFAULT_SCENE_TOML.replace(
        "shape = \"plane\"\nmin = [-1.0, -1.0]\nmax = [1.0, 1.0]\nsubdivisions = 8",
        "shape = \"obj\"\npath = \"assets/plane/plane.obj\"",
    );
    let with_file = Scene::parse(&text, "Cargo.toml", &[]).unwrap_or_else(|e| panic!("{e}"));
    let e = bake(&with_file, Some(&loaded), &BakeOptions::default()).unwrap_err();
    assert_eq!(e, BakeError::NoTextureCoordinates { mesh: "flat".into() });
    assert_eq!(e.to_string(), "flat has no texture coordinates: there is no UV layout to bake into");
}
