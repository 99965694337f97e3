//! Properties that say more than examples (proptest): every scene the schema allows
//! survives `to_toml` and a parse unchanged; the shards of any job partition its
//! images; a diff with a threshold of 1 counts only the pixels further apart than 1
//! (not none: see the test).

use bumpmap::diff::{self, DiffOptions};
use bumpmap::jobs::Shard;
use bumpmap::scene::schema::{Key, NumRange, Table, SCENE};
use bumpmap::scene::Scene;
use proptest::prelude::*;

/// The variants that need files beside the scene (meshes, images): left out, the
/// scenes are made in memory.
const NEEDS_FILES: [&str; 4] = ["obj", "gltf", "normal-map", "height-map"];

/// Picks from `choices`, each in [0, 1), consumed in order: shrinking moves each
/// towards 0, so towards each range's low end and each list's first entry.
struct Picks<'a> {
    choices: &'a [f64],
    next: usize,
}

impl Picks<'_> {
    fn unit(&mut self) -> f64 {
        let u = self.choices[self.next % self.choices.len()];
        self.next += 1;
        u
    }

    fn index(&mut self, len: usize) -> usize {
        ((self.unit() * len as f64) as usize).min(len - 1)
    }

    /// A value of `range`: its bounds a tenth of the time each, else inside it.
    fn number(&mut self, range: NumRange) -> f64 {
        let (u, v) = (self.unit(), self.unit());
        let within = |lo: f64, hi: f64| match u {
            u if u < 0.1 => lo,
            u if u < 0.2 => hi,
            _ => lo + v * (hi - lo),
        };
        match range {
            NumRange::Magnitude(max) => within(-max, max),
            // (0, max]: the low end is the least positive value the text keeps.
            NumRange::PositiveUpTo(max) => within(max * 1e-9, max),
            NumRange::Between(lo, hi) => within(lo, hi),
            NumRange::MagnitudeBetween(lo, hi) => within(lo, hi) * if self.unit() < 0.5 { -1.0 } else { 1.0 },
            NumRange::Fov => within(1e-3, 180.0 - 1e-3),
        }
    }
}

/// TOML for a float: Rust's shortest text that reads back as the same f64.
fn float(v: f64) -> String {
    let text = format!("{v:?}");
    if text.contains(['.', 'e', 'i', 'N']) {
        text
    } else {
        format!("{text}.0")
    }
}

/// One table of a scene, every key the chosen variant takes given a value in its
/// range (the ordered pairs put in order).
fn table(t: &Table, picks: &mut Picks) -> String {
    let variant = t.variant.map(|choice| {
        let names: Vec<&str> = choice.names.iter().copied().filter(|n| !NEEDS_FILES.contains(n)).collect();
        names[picks.index(names.len())]
    });
    let mut values: Vec<(&str, String)> = Vec::new();
    let mut numbers: std::collections::HashMap<&str, Vec<f64>> = Default::default();
    for slot in t.keys {
        if let (Some(only), Some(v)) = (slot.only, variant) {
            if !only.contains(&v) {
                continue;
            }
        }
        let name = slot.key.name();
        let value = match slot.key {
            Key::Choice(c) if Some(c.name) == t.variant.map(|v| v.name) => format!("{:?}", variant.unwrap()),
            Key::Choice(c) => format!("{:?}", c.names[picks.index(c.names.len())]),
            Key::Number(n) => {
                let v = picks.number(n.range);
                numbers.insert(name, vec![v]);
                float(v)
            }
            Key::Numbers(n) => {
                let v: Vec<f64> = (0..n.default.len().max(1)).map(|_| picks.number(n.range)).collect();
                numbers.insert(name, v.clone());
                format!("[{}]", v.iter().map(|x| float(*x)).collect::<Vec<_>>().join(", "))
            }
            Key::Integer(i) => {
                // Up to 4096: a scene parses the same at any size, and is cheap to resolve.
                let hi = i.max.min(4096);
                (i.min + picks.index((hi - i.min + 1) as usize) as u32).to_string()
            }
            Key::Integers(i) => {
                let parts: Vec<String> = i
                    .parts
                    .iter()
                    .map(|(_, lo, hi)| (lo + picks.index((hi.min(&256) - lo + 1) as usize) as u32).to_string())
                    .collect();
                format!("[{}]", parts.join(", "))
            }
            Key::Flag(_) => (picks.unit() < 0.5).to_string(),
            // Paths and node names: of the variants left out.
            Key::Other(_) => continue,
        };
        values.push((name, value));
    }
    // lo < hi, strictly, in each component: the pair's values sorted and, where
    // equal, moved apart.
    for (lo, hi) in t.ordered {
        let (Some(a), Some(b)) = (numbers.get(lo).cloned(), numbers.get(hi).cloned()) else { continue };
        let (mut a, mut b) = (a, b);
        for (x, y) in a.iter_mut().zip(b.iter_mut()) {
            if *x > *y {
                std::mem::swap(x, y);
            }
            if *x == *y {
                *y = *x + x.abs().max(1.0) * 0.5;
            }
        }
        for (name, v) in [(*lo, &a), (*hi, &b)] {
            let text = if v.len() == 1
                && !matches!(t.keys.iter().find(|s| s.key.name() == name).map(|s| s.key), Some(Key::Numbers(_)))
            {
                float(v[0])
            } else {
                format!("[{}]", v.iter().map(|x| float(*x)).collect::<Vec<_>>().join(", "))
            };
            if let Some(entry) = values.iter_mut().find(|(n, _)| *n == name) {
                entry.1 = text;
            }
        }
    }
    let mut out = if t.name.is_empty() { String::new() } else { format!("[{}]\n", t.name) };
    for (name, value) in values {
        out.push_str(&format!("{name} = {value}\n"));
    }
    out
}

/// A scene file made from the schema ([`SCENE`]): every table, each key in range.
fn scene_text(choices: &[f64]) -> String {
    let mut picks = Picks { choices, next: 0 };
    SCENE.iter().map(|t| table(t, &mut picks)).collect::<Vec<_>>().join("\n")
}

/// The scene without where each key came from (which differs between two files).
fn keys_only(mut scene: Scene) -> Scene {
    scene.origins.clear();
    scene
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, ..ProptestConfig::default() })]

    #[test]
    fn every_scene_the_schema_allows_round_trips_through_to_toml(choices in prop::collection::vec(0.0..1.0f64, 160)) {
        let text = scene_text(&choices);
        // A few rules join keys beyond the ordered pairs (a torus thinner than its
        // ring, a light off the surface): such a scene is refused, not read wrong.
        let parsed = Scene::parse(&text, "generated", &[]);
        prop_assume!(parsed.is_ok(), "refused by a rule across keys");
        let scene = parsed.unwrap();
        let written = scene.to_toml();
        let back = Scene::parse(&written, "written", &[])
            .map_err(|e| TestCaseError::fail(format!("{e}\nwritten:\n{written}\nfrom:\n{text}")))?;
        prop_assert_eq!(keys_only(back.clone()), keys_only(scene), "written:\n{}", written);
        // And writing is stable: the text of the text is the text.
        prop_assert_eq!(back.to_toml(), written);
    }

    #[test]
    fn the_shards_of_a_job_partition_its_images(total in 0u64..5000, count in 1u64..300) {
        let mut seen = vec![0u32; total as usize];
        let mut sizes = Vec::new();
        for index in 0..count {
            let shard = Shard { index, count };
            let indices: Vec<u64> = shard.indices(total).collect();
            prop_assert_eq!(indices.len() as u64, shard.len(total));
            for &i in &indices {
                prop_assert!(i < total && shard.contains(i));
                seen[i as usize] += 1;
            }
            sizes.push(indices.len());
            // What `--shard I/N` says is the shard it names.
            prop_assert_eq!(Shard::parse(&format!("{index}/{count}")), Ok(shard));
        }
        prop_assert!(seen.iter().all(|&n| n == 1), "every image in exactly one shard");
        // Balanced: sizes differ by at most one.
        let (lo, hi) = (sizes.iter().min().unwrap(), sizes.iter().max().unwrap());
        prop_assert!(hi - lo <= 1, "sizes {lo}..{hi}");
    }

    /// The issue asked that a diff with threshold 1 find nothing. Under pixelmatch
    /// 8.0.0's metric, which `diff` follows bit for bit, that is false: the threshold
    /// is OKLab HyAB distance, black vs white is 1.00000003 (counted, as pixelmatch
    /// counts it), and opposite saturated colours are further apart (pure blue vs
    /// pure yellow: 1.03). Proptest found such a pair in a 13×19 image. What holds,
    /// checked here against the formula written out plainly (f64 `powf` and `cbrt`,
    /// no tables): at threshold 1 the mismatched pixels are those further apart than
    /// 1, up to the pairs within [`CBRT_TABLE_ERROR`] of it, which pixelmatch's
    /// interpolated cube root may put on either side (CI found one: the next test).
    #[test]
    fn a_diff_with_threshold_1_counts_only_the_pixels_further_apart_than_1(
        (w, h, a, b) in (1u32..24, 1u32..24).prop_flat_map(|(w, h)| {
            let n = (w * h * 3) as usize;
            (Just(w), Just(h), prop::collection::vec(any::<u8>(), n), prop::collection::vec(any::<u8>(), n))
        }),
        checkerboard in any::<bool>(),
    ) {
        let opaque = |rgb: &[u8]| {
            image::RgbaImage::from_raw(w, h, rgb.chunks(3).flat_map(|p| [p[0], p[1], p[2], 255]).collect()).unwrap()
        };
        let (a, b) = (opaque(&a), opaque(&b));
        let distances: Vec<f64> = a.pixels().zip(b.pixels()).map(|(p, q)| hyab(p.0, q.0)).collect();
        let count = |keep: &dyn Fn(f64) -> bool| distances.iter().filter(|&&d| keep(d)).count() as u64;
        let further = count(&|d| d > 1.0 + CBRT_TABLE_ERROR);
        let either_way = count(&|d| (d - 1.0).abs() <= CBRT_TABLE_ERROR);
        let options = DiffOptions { threshold: 1.0, include_aa: true, checkerboard, ..DiffOptions::default() };
        let result = diff::diff(&a, &b, &options, None).unwrap();
        prop_assert!(
            (further..=further + either_way).contains(&result.mismatched),
            "{} mismatched; {further} further apart than 1, {either_way} within the table's error of it",
            result.mismatched
        );
        prop_assert_eq!(result.total, u64::from(w * h));
    }
}

/// Pixelmatch takes cube roots from a 4096-step table, interpolated linearly above
/// its 8th step (below, exactly). Cube roots are concave, so the table errs low, by at
/// most h²/8 · |f''| at the 8th step: (1/4096)² / 8 · (2/9)(8/4096)^(−5/3) = 5.43e-5 in
/// each of l, m and s. Through OKLab's second matrix (row sums of magnitudes 1.008 for
/// L, 4.857 for a, 1.617 for b) and the toe (dLr/dL ≤ 1.2) that moves a HyAB distance by
/// at most 1.2 · 1.008 · 5.43e-5 + √(4.857² + 1.617²) · 5.43e-5 = 3.4e-4 a colour, so a
/// pair's by at most twice that. Measured over all 2²⁴ colours (a review, 2026-12-24):
/// the table errs by at most 4.91e-5 in a channel and moves one colour's distance by at
/// most 1.49e-4 (#040805), a pair's by at most 2.97e-4. Rounded up.
const CBRT_TABLE_ERROR: f64 = 4e-4;

/// The pair CI's proptest run found (2026-12-24): 0.9999978 apart by the formula, yet
/// counted at threshold 1, by `diff` and by pixelmatch 8.0.0 itself (node, the same
/// two pixels, `includeAA: true`: 1 mismatched). Dark [13, 8, 4] falls where the cube
/// root table errs most.
#[test]
fn a_pair_just_within_1_by_the_formula_is_counted_as_pixelmatch_counts_it() {
    let (p, q) = ([13, 8, 4, 255], [180, 245, 114, 255]);
    let d = hyab(p, q);
    assert!(d < 1.0 && 1.0 - d < CBRT_TABLE_ERROR, "{d}");
    let one = |c: [u8; 4]| image::RgbaImage::from_raw(1, 1, c.to_vec()).unwrap();
    let options = DiffOptions { threshold: 1.0, include_aa: true, ..DiffOptions::default() };
    assert_eq!(diff::diff(&one(p), &one(q), &options, None).unwrap().mismatched, 1);
}

/// OKLab HyAB distance of two opaque sRGB colours, |ΔLr| + √(Δa² + Δb²), from the
/// formulas (Björn Ottosson, "A perceptual color space for image processing", 2020,
/// with the toe Lr of "Two new color spaces for color picking", 2021), as pixelmatch
/// 8.0.0 defines its colour delta.
fn hyab(p: [u8; 4], q: [u8; 4]) -> f64 {
    let lab = |c: [u8; 4]| {
        let lin = |v: u8| {
            let c = f64::from(v) / 255.0;
            if c <= 0.04045 {
                c / 12.92
            } else {
                ((c + 0.055) / 1.055).powf(2.4)
            }
        };
        let (r, g, b) = (lin(c[0]), lin(c[1]), lin(c[2]));
        let l = (0.4122214708 * r + 0.5363325363 * g + 0.0514459929 * b).cbrt();
        let m = (0.2119034982 * r + 0.6806995451 * g + 0.1073969566 * b).cbrt();
        let s = (0.0883024619 * r + 0.2817188376 * g + 0.6299787005 * b).cbrt();
        let big_l = 0.2104542553 * l + 0.7936177850 * m - 0.0040720468 * s;
        let (k1, k2) = (0.206, 0.03);
        let k3 = (1.0 + k1) / (1.0 + k2);
        let x = k3 * big_l - k1;
        let lr = 0.5 * (x + (x * x + 4.0 * k2 * k3 * big_l).sqrt());
        let a = 1.9779984951 * l - 2.4285922050 * m + 0.4505937099 * s;
        let b = 0.0259040371 * l + 0.7827717662 * m - 0.8086757660 * s;
        (lr, a, b)
    };
    let ((l1, a1, b1), (l2, a2, b2)) = (lab(p), lab(q));
    (l1 - l2).abs() + ((a1 - a2).powi(2) + (b1 - b2).powi(2)).sqrt()
}

#[test]
fn opposite_saturated_colours_are_further_apart_than_threshold_1() {
    // The measured distances behind the property above.
    let (black, white) = ([0, 0, 0, 255], [255, 255, 255, 255]);
    let (blue, yellow) = ([0, 0, 255, 255], [255, 255, 0, 255]);
    assert!((hyab(black, white) - 1.0).abs() < 1e-6, "{}", hyab(black, white));
    assert!(hyab(blue, yellow) > 1.02, "{}", hyab(blue, yellow));
    let one = |p: [u8; 4]| image::RgbaImage::from_pixel(1, 1, image::Rgba(p));
    let options = DiffOptions { threshold: 1.0, ..DiffOptions::default() };
    assert_eq!(diff::diff(&one(blue), &one(yellow), &options, None).unwrap().mismatched, 1);
}

#[test]
fn the_generated_scenes_cover_every_variant_and_mostly_parse() {
    // Not a property: the generator's own check, so the round trip above is not
    // vacuous. Over 400 seeded draws every non-file variant appears and most parse.
    let mut rng = fastrand::Rng::with_seed(15);
    let mut parsed = 0;
    let mut texts = String::new();
    for _ in 0..400 {
        let choices: Vec<f64> = (0..160).map(|_| rng.f64()).collect();
        let text = scene_text(&choices);
        if Scene::parse(&text, "generated", &[]).is_ok() {
            parsed += 1;
            texts.push_str(&text);
        }
    }
    assert!(parsed > 300, "only {parsed} of 400 generated scenes parse");
    for variant in [
        "plane",
        "sphere",
        "torus",
        "orthographic",
        "perspective",
        "directional",
        "ripple-planar",
        "orange-book",
        "ads",
    ] {
        assert!(texts.contains(&format!("\"{variant}\"")), "{variant} never generated");
    }
}
