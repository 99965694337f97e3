//! PNG decoding against the `image` crate, sRGB, the sampler and the mipmap chain
//! against hand-computed values.

use super::support::repo;
use bumpmap::asset::mipmap::MipChain;
use bumpmap::asset::sampler::{Filter, MipmapMode, Sampler, Wrap};
use bumpmap::asset::texture::{load_texture, srgb_to_linear, Role, Texture};
use bumpmap::asset::Limits;
use glam::DVec2;

fn formats(name: &str) -> std::path::PathBuf {
    repo("tests/fixtures/diff/formats").join(name)
}

/// Within one f32 rounding of `expected`.
fn close(a: f32, expected: f64) -> bool {
    (a as f64 - expected).abs() <= 1e-7 * expected.abs().max(1e-30) + 1e-12
}

#[test]
fn unorm_texels_are_c_over_2_to_the_bits_minus_1_for_each_format() {
    let limits = Limits::default();
    // 16-bit RGB keeps its 16 bits (not rounded to 8).
    let rgb16 = load_texture(&formats("rgb16.png"), Role::NormalMap, &limits).unwrap();
    let reference = image::open(formats("rgb16.png")).unwrap().to_rgb16();
    assert_eq!((rgb16.width, rgb16.height), reference.dimensions());
    for (t, p) in rgb16.texels.iter().zip(reference.pixels()) {
        for c in 0..3 {
            assert!(close(t[c], p[c] as f64 / 65535.0), "{t:?} {p:?}");
        }
        assert_eq!(t[3], 1.0);
    }
    assert!(
        rgb16.texels.iter().any(|t| !((t[0] as f64 * 65535.0).round() as u32).is_multiple_of(257)),
        "some sample is not an 8-bit value"
    );
    for (name, role) in [("rgb8.png", Role::NormalMap), ("palette2.png", Role::NormalMap)] {
        let t = load_texture(&formats(name), role, &limits).unwrap();
        let reference = image::open(formats(name)).unwrap().to_rgb8();
        for (t, p) in t.texels.iter().zip(reference.pixels()) {
            assert!((0..3).all(|c| close(t[c], p[c] as f64 / 255.0)), "{name}: {t:?} {p:?}");
        }
    }
    // Grey (4-bit widened exactly), grey + alpha (alpha dropped): the grey in r, g, b.
    for name in ["gray4.png", "gray16.png", "graya8.png"] {
        let t = load_texture(&formats(name), Role::HeightMap, &limits).unwrap();
        let reference = image::open(formats(name)).unwrap().to_luma16();
        for (t, p) in t.texels.iter().zip(reference.pixels()) {
            assert!(
                close(t[0], p[0] as f64 / 65535.0) && t[0] == t[1] && t[1] == t[2] && t[3] == 1.0,
                "{name}: {t:?} {p:?}"
            );
        }
    }
    // A base colour is decoded from sRGB; alpha stays linear (a tRNS key gives 0).
    let base = load_texture(&formats("gray8-trns.png"), Role::BaseColor, &limits).unwrap();
    let reference = image::open(formats("gray8-trns.png")).unwrap().to_rgba8();
    assert!(reference.pixels().any(|p| p[3] == 0));
    for (t, p) in base.texels.iter().zip(reference.pixels()) {
        assert!(close(t[0], srgb_to_linear(p[0] as f64 / 255.0)) && t[3] == p[3] as f32 / 255.0, "{t:?} {p:?}");
    }
}

#[test]
fn srgb_decodes_with_the_iec_61966_2_1_curve() {
    assert_eq!(srgb_to_linear(0.0), 0.0);
    assert_eq!(srgb_to_linear(1.0), 1.0);
    assert!((srgb_to_linear(0.5) - 0.214_041_140_482_232_5).abs() < 1e-15);
    // The linear segment's end: 0.04045 / 12.92.
    assert!((srgb_to_linear(0.04045) - 0.003_130_804_953_560_371_5).abs() < 1e-17);
}

/// A 2×2 texture: r = 0, 1 on the top row, 2, 3 below.
fn two_by_two() -> MipChain {
    MipChain::single(Texture::from_fn(2, 2, |x, y| [(x + 2 * y) as f32, 0.0, 0.0, 1.0]))
}

fn sampler(filter: Filter, wrap: Wrap) -> Sampler {
    Sampler { mag_filter: filter, min_filter: filter, wrap_s: wrap, wrap_t: wrap, ..Sampler::default() }
}

#[test]
fn nearest_and_linear_with_repeat_and_clamp_read_the_hand_computed_texels() {
    let chain = two_by_two();
    let at = |s: &Sampler, x: f64, y: f64| s.sample_lod(&chain, DVec2::new(x, y), 0.0).x;
    let nearest = sampler(Filter::Nearest, Wrap::Repeat);
    assert_eq!(
        [at(&nearest, 0.25, 0.25), at(&nearest, 0.75, 0.25), at(&nearest, 0.25, 0.75), at(&nearest, 0.99, 0.99)],
        [0.0, 1.0, 2.0, 3.0]
    );
    // s = 1.25 is texel column ⌊2.5⌋ = 2: repeat → column 0, clamp → column 1.
    assert_eq!(at(&nearest, 1.25, 0.25), 0.0);
    assert_eq!(at(&sampler(Filter::Nearest, Wrap::ClampToEdge), 1.25, 0.25), 1.0);
    assert_eq!(at(&nearest, -0.25, -0.25), 3.0, "repeat below zero wraps to the far side");
    let linear = sampler(Filter::Linear, Wrap::Repeat);
    // At a texel centre, that texel; midway, the mean of the neighbours.
    assert_eq!(at(&linear, 0.25, 0.25), 0.0);
    assert_eq!(at(&linear, 0.5, 0.5), 1.5);
    assert_eq!(at(&linear, 0.5, 0.25), 0.5);
    assert_eq!(at(&linear, 0.375, 0.25), 0.25);
    // At s = 0 the left neighbour is column −1: repeat reads column 1, clamp column 0.
    assert_eq!(at(&linear, 0.0, 0.25), 0.5);
    assert_eq!(at(&sampler(Filter::Linear, Wrap::ClampToEdge), 0.0, 0.25), 0.0);
    assert_eq!(at(&sampler(Filter::Linear, Wrap::ClampToEdge), 0.0, 0.0), 0.0);
    assert_eq!(at(&linear, 0.0, 0.0), 1.5, "the corner between all four, wrapped");
}

#[test]
fn mirrored_repeat_reflects_at_every_edge_as_vulkan_defines() {
    // Size 3: 0 1 2 | 2 1 0 | 0 1 2 …, and to the left 0 1 2 2 1 0 read backwards.
    let got: Vec<i64> = (-4..8).map(|i| Wrap::MirroredRepeat.index(i, 3)).collect();
    assert_eq!(got, [2, 2, 1, 0, 0, 1, 2, 2, 1, 0, 0, 1]);
    let chain = two_by_two();
    let mirrored = sampler(Filter::Nearest, Wrap::MirroredRepeat);
    let at = |x: f64| mirrored.sample_lod(&chain, DVec2::new(x, 0.25), 0.0).x;
    // s = 1.25 is column 2, mirrored to 1; 1.75 is column 3 → 0; −0.25 is −1 → 0.
    assert_eq!([at(1.25), at(1.75), at(-0.25), at(-0.75)], [1.0, 0.0, 0.0, 1.0]);
}

/// Levels of constant value 10, 20, 30 (4×4, 2×2, 1×1).
fn constant_levels() -> MipChain {
    let level = |n: u32, v: f32| Texture::from_fn(n, n, |_, _| [v, 0.0, 0.0, 1.0]);
    MipChain { levels: vec![level(4, 10.0), level(2, 20.0), level(1, 30.0)] }
}

#[test]
fn the_lod_comes_from_the_longer_derivative_and_picks_levels_as_vulkan_does() {
    let chain = constant_levels();
    let trilinear = Sampler::default();
    let mip_nearest = Sampler { mipmap_mode: MipmapMode::Nearest, ..Sampler::default() };
    let st = DVec2::new(0.3, 0.6);
    // One texel per pixel (4 texels, 1/4 per pixel): λ = 0.
    let (dx, dy) = (DVec2::new(0.25, 0.0), DVec2::new(0.0, 0.25));
    assert_eq!(trilinear.lod(&chain, dx, dy), 0.0);
    assert_eq!(trilinear.sample(&chain, st, dx, dy).x, 10.0);
    // Two texels per pixel across, one down: ρ = max(2, 1), λ = 1.
    assert_eq!(trilinear.lod(&chain, DVec2::new(0.5, 0.0), dy), 1.0);
    // Four texels per pixel down: λ = 2 (anisotropy is off: the longer one counts).
    assert_eq!(trilinear.lod(&chain, dx, DVec2::new(0.0, 1.0)), 2.0);
    // A diagonal derivative: ρ = |(1, 1)| = √2 texels, λ = ½.
    assert!((trilinear.lod(&chain, DVec2::new(0.25, 0.25), DVec2::ZERO) - 0.5).abs() < 1e-15);
    // Between levels: linear blends by frac(λ), nearest rounds ⌈λ + ½⌉ − 1.
    for (lambda, linear, nearest) in
        [(1.25, 22.5, 20.0), (1.5, 25.0, 20.0), (1.6, 26.0, 30.0), (0.5, 15.0, 10.0), (9.0, 30.0, 30.0)]
    {
        assert!((trilinear.sample_lod(&chain, st, lambda).x - linear).abs() < 1e-12, "λ = {lambda}");
        assert_eq!(mip_nearest.sample_lod(&chain, st, lambda).x, nearest, "λ = {lambda}");
    }
    // The bias and the clamp apply to λ.
    let biased = Sampler { lod_bias: 1.0, ..Sampler::default() };
    assert_eq!(biased.sample(&chain, st, dx, dy).x, 20.0);
    let clamped = Sampler { max_lod: 0.5, ..Sampler::default() };
    assert_eq!(clamped.sample(&chain, st, DVec2::new(1.0, 0.0), dy).x, 15.0);
    // λ ≤ 0 magnifies (mag filter), λ > 0 minifies (min filter), in one level.
    let single = two_by_two();
    let mixed = Sampler { mag_filter: Filter::Nearest, min_filter: Filter::Linear, ..Sampler::default() };
    assert_eq!(mixed.sample_lod(&single, DVec2::new(0.5, 0.5), 0.0).x, 3.0);
    assert_eq!(mixed.sample_lod(&single, DVec2::new(0.5, 0.5), 0.5).x, 1.5);
}

#[test]
fn a_generated_chain_of_a_checkerboard_averages_to_its_mean_at_every_level() {
    let board = Texture::from_fn(8, 4, |x, y| [((x + y) % 2) as f32, 1.0, 0.5, 1.0]);
    let chain = MipChain::generate(board);
    let sizes: Vec<_> = chain.levels.iter().map(|l| (l.width, l.height)).collect();
    assert_eq!(sizes, [(8, 4), (4, 2), (2, 1), (1, 1)]);
    for level in &chain.levels[1..] {
        assert!(level.texels.iter().all(|t| *t == [0.5, 1.0, 0.5, 1.0]), "{level:?}");
    }
}
