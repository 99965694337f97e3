//! How much memory a command will take, estimated before it allocates, and the
//! budget it must fit: `--max-memory`, by default half the memory available
//! (`MemAvailable` of `/proc/meminfo`). A command whose [`Estimate`] is over its
//! [`Budget`] is refused with the estimate and the key to change, before it
//! allocates anything big, rather than running the machine out of memory.
//!
//! The estimates count the buffers each command holds at its peak, per pixel and
//! per mesh vertex, checked against the peak resident sizes measured with
//! `/usr/bin/time -v` (on lavapipe, whose device memory is host memory): each
//! constant says what it was measured at. Where the count of buffers is larger
//! than what was measured (pages allocated but never touched are not resident),
//! the count is kept: an estimate errs on the safe side.

use crate::scene::{MeshSpec, Scene};

/// Bytes a GPU frame holds a pixel: the colour target and the depth buffer in
/// device memory, the read-back buffer and the CPU copy, 4 B each; each frame in
/// flight past the first adds a read-back buffer. An upper bound: `render` at 4096²
/// (2 frames in flight) peaked at 0.22 GB, 13 B/px, since only the pages touched
/// are resident.
pub const FRAME_BYTES_PER_PIXEL: u64 = 16;

/// Bytes `compare` holds a pixel: two or more GPU images, the reference's f64
/// levels, the difference maps of three pairs and heatmaps (measured:
/// `scenes/torus.toml` at 4096², 3.81 GB peak RSS, 227 B/px; 3.24 GB since the
/// page's (s, t) come from the reference; 2,597,840 KiB, 159 B/px, since the pairs
/// read the images in place instead of as three level images).
pub const COMPARE_BYTES_PER_PIXEL: u64 = 160;

/// More bytes a pixel for each GPU image `compare --ablate` adds (an image, its
/// level image and its difference map).
pub const ABLATION_BYTES_PER_PIXEL: u64 = 44;

/// More bytes a pixel `compare --ablate` holds for the attribution's level images of
/// surface-local, eye and the reference (24 B of f64 levels and 1 B of coverage
/// each), which a plain `compare` reads in place.
pub const ATTRIBUTION_LEVELS_BYTES_PER_PIXEL: u64 = 3 * 25;

/// More bytes a pixel `compare --ablate --truth` holds: the scene's own reference
/// ([`REFERENCE_BYTES_PER_PIXEL`]), which the attribution measures beside the truth's,
/// and its level image (25 B).
pub const TRUTH_ATTRIBUTION_BYTES_PER_PIXEL: u64 = REFERENCE_BYTES_PER_PIXEL + 25;

/// Bytes the full in-memory reference holds a pixel ([`crate::reference::Reference`]:
/// f64 levels and coverage, the covered flags, the RGBA8 image and, with one sample,
/// the f32 (s, t)).
pub const REFERENCE_BYTES_PER_PIXEL: u64 = 24 + 8 + 1 + 4 + 8;

/// Bytes `diff` holds a pixel: both decoded images, the diff image and the encoder,
/// 4 B each (measured: 4096², 0.21 GB peak, 12.5 B/px).
pub const DIFF_BYTES_PER_PIXEL: u64 = 16;

/// Bytes `bake` holds a texel: the map's samples at 16 bits and its PNG (measured:
/// the torus at 4096² and 8 bits, 59 MB peak, 3.5 B a texel).
pub const BAKE_BYTES_PER_TEXEL: u64 = 8;

/// Copies of a mesh held at once: the CPU mesh and its device buffers (the sphere
/// with `segments = [4096, 4096]`, 16.8 M vertices, peaked at 2.49 GB: 2 × (48 B a
/// vertex + 24 B a quad's indices) = 2.42 GB, and the frames).
pub const MESH_COPIES: u64 = 2;

/// One part of an estimate: how many bytes, for what, and the key that sizes it.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Part {
    /// Bytes.
    pub bytes: u64,
    /// What they hold, in words (`8192×8192 pixels at 160 B`).
    pub what: String,
    /// The key or flag to lower to make it smaller (`width/height`, `mesh.segments`).
    pub key: String,
}

/// The memory a command will take at its peak.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Estimate {
    /// The command and what it works on (`compare of a 8192×8192 scene`).
    pub what: String,
    /// Its parts; the total is their sum.
    pub parts: Vec<Part>,
}

impl Estimate {
    /// The total in bytes.
    pub fn bytes(&self) -> u64 {
        self.parts.iter().map(|p| p.bytes).sum()
    }

    /// The part that weighs most (the first of equals).
    pub fn largest(&self) -> Option<&Part> {
        self.parts.iter().reduce(|a, b| if b.bytes > a.bytes { b } else { a })
    }
}

/// The most memory a command may take.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Budget {
    /// Bytes.
    pub bytes: u64,
    /// Where the figure comes from, in words (`--max-memory 1G`, `half the available memory`).
    pub origin: String,
}

/// A command whose estimate is over its budget.
#[derive(Debug, thiserror::Error, PartialEq, Eq)]
#[error(
    "{what} needs about {estimate} ({parts}), over the memory budget of {budget} ({origin}): lower {key}, or \
     raise the budget with --max-memory"
)]
pub struct OverBudget {
    /// What the estimate is of.
    pub what: String,
    /// The estimate, in words (`11.8 GB`).
    pub estimate: String,
    /// Its parts, in words.
    pub parts: String,
    /// The budget, in words.
    pub budget: String,
    /// Where the budget comes from.
    pub origin: String,
    /// The key to lower: that of the largest part.
    pub key: String,
}

impl Budget {
    /// Half the memory available now (`MemAvailable`), or no limit where that is unknown.
    pub fn half_available() -> Budget {
        match available() {
            Some(bytes) => Budget {
                bytes: bytes / 2,
                origin: format!("half the available memory, {} (MemAvailable)", human(bytes)),
            },
            None => Budget { bytes: u64::MAX, origin: "no limit: /proc/meminfo gives no MemAvailable".into() },
        }
    }

    /// Refuses `estimate` if it is over the budget.
    pub fn check(&self, estimate: &Estimate) -> Result<(), Box<OverBudget>> {
        let bytes = estimate.bytes();
        if bytes <= self.bytes {
            return Ok(());
        }
        let parts: Vec<String> =
            estimate.parts.iter().filter(|p| p.bytes > 0).map(|p| format!("{}: {}", p.what, human(p.bytes))).collect();
        Err(Box::new(OverBudget {
            what: estimate.what.clone(),
            estimate: human(bytes),
            parts: parts.join(", "),
            budget: human(self.bytes),
            origin: self.origin.clone(),
            key: estimate.largest().map_or_else(String::new, |p| p.key.clone()),
        }))
    }
}

/// `MemAvailable` of `/proc/meminfo`, in bytes.
pub fn available() -> Option<u64> {
    parse_meminfo(&std::fs::read_to_string("/proc/meminfo").ok()?)
}

/// `MemAvailable` in bytes from the text of `/proc/meminfo` (`MemAvailable: 123 kB`).
pub fn parse_meminfo(text: &str) -> Option<u64> {
    let line = text.lines().find_map(|l| l.strip_prefix("MemAvailable:"))?;
    let kib: u64 = line.trim().strip_suffix("kB")?.trim().parse().ok()?;
    kib.checked_mul(1024)
}

/// A byte count for a person: `512 B`, `3.4 MB`, `11.8 GB` (powers of 1000).
pub fn human(bytes: u64) -> String {
    const UNITS: [&str; 5] = ["kB", "MB", "GB", "TB", "PB"];
    if bytes < 1000 {
        return format!("{bytes} B");
    }
    let mut value = bytes as f64 / 1000.0;
    let mut unit = 0;
    while value >= 999.95 && unit + 1 < UNITS.len() {
        value /= 1000.0;
        unit += 1;
    }
    format!("{value:.1} {}", UNITS[unit])
}

/// A byte count as `--max-memory` takes it: a whole number of bytes, or one with a
/// unit, `k`/`M`/`G`/`T` (powers of 1000, `B` optional) or `KiB`/`MiB`/`GiB`/`TiB`
/// (powers of 1024): `4G`, `512MiB`, `1.5GB`.
pub fn parse_size(text: &str) -> Result<u64, String> {
    let t = text.trim();
    let split = t.find(|c: char| !(c.is_ascii_digit() || c == '.')).unwrap_or(t.len());
    let (number, unit) = t.split_at(split);
    let number: f64 =
        number.parse().map_err(|_| format!("{text:?}: expected a size such as 4G, 512MiB or 1000000 (bytes)"))?;
    let scale: u64 = match unit.trim().to_ascii_lowercase().as_str() {
        "" | "b" => 1,
        "k" | "kb" => 1000,
        "m" | "mb" => 1000_u64.pow(2),
        "g" | "gb" => 1000_u64.pow(3),
        "t" | "tb" => 1000_u64.pow(4),
        "kib" => 1 << 10,
        "mib" => 1 << 20,
        "gib" => 1 << 30,
        "tib" => 1 << 40,
        other => return Err(format!("{text:?}: unknown unit {other:?} (k, M, G, T or KiB, MiB, GiB, TiB)")),
    };
    let bytes = number * scale as f64;
    if !(bytes >= 1.0 && bytes < u64::MAX as f64) {
        return Err(format!("{text:?}: expected at least 1 byte"));
    }
    Ok(bytes as u64)
}

/// The key that sizes the image of `scene`: `width/height`, or the flag that set
/// them in place of the keys (`--size`).
fn size_key(scene: &Scene) -> String {
    match scene.origin_of("width") {
        Some(flag) if flag.starts_with("--") && !flag.contains(' ') => flag.to_string(),
        _ => "width/height".into(),
    }
}

/// `pixels` pixels at `per_pixel` bytes of `scene`'s image.
fn pixels_part(scene: &Scene, pixels: u64, per_pixel: u64, what: &str) -> Part {
    Part {
        bytes: pixels.saturating_mul(per_pixel),
        what: format!("{what}, {}×{} pixels at {per_pixel} B", scene.width, scene.height),
        key: size_key(scene),
    }
}

fn image_pixels(scene: &Scene) -> u64 {
    scene.width as u64 * scene.height as u64
}

/// A built-in mesh's vertices and quads (`None` for a mesh file: its size is the
/// asset loader's limits' business).
fn mesh_size(scene: &Scene) -> Option<(u64, u64, &'static str)> {
    match &scene.mesh {
        MeshSpec::Plane { subdivisions, .. } => {
            let n = *subdivisions as u64;
            Some(((n + 1) * (n + 1), n * n, "mesh.subdivisions"))
        }
        MeshSpec::Sphere { segments, .. } | MeshSpec::Torus { segments, .. } => {
            let [a, b] = segments.map(u64::from);
            Some(((a + 1) * (b + 1), a * b, "mesh.segments"))
        }
        _ => None,
    }
}

/// The mesh's part: its vertices and indices, [`MESH_COPIES`] times.
pub fn mesh(scene: &Scene) -> Option<Part> {
    let (vertices, quads, key) = mesh_size(scene)?;
    let bytes = MESH_COPIES * (vertices * crate::math::mesh::Vertex::STRIDE as u64 + quads * 6 * 4);
    Some(Part { bytes, what: format!("the mesh, {vertices} vertices"), key: key.into() })
}

fn estimate(what: String, parts: impl IntoIterator<Item = Part>, scene: &Scene) -> Estimate {
    Estimate { what, parts: parts.into_iter().chain(mesh(scene)).collect() }
}

/// A GPU render of `scene` (`render`, a job, `bench`, `serve`) with `in_flight`
/// frames in flight.
pub fn render(scene: &Scene, in_flight: usize) -> Estimate {
    let per_pixel = FRAME_BYTES_PER_PIXEL + 4 * in_flight.saturating_sub(1) as u64;
    let pixels = pixels_part(scene, image_pixels(scene), per_pixel, "the frames");
    estimate(format!("rendering a {}×{} scene", scene.width, scene.height), [pixels], scene)
}

/// `reference`, which renders band by band ([`crate::reference::render_bands`]):
/// one band of f64 levels and coverage, and the PNG encoder's rows.
pub fn reference(scene: &Scene) -> Estimate {
    let band = image_pixels(scene).min(crate::reference::BAND_PIXELS as u64);
    let per_pixel = crate::reference::BAND_BYTES_PER_PIXEL as u64 + 8;
    let part = Part {
        bytes: band * per_pixel,
        what: format!("a band of {band} pixels at {per_pixel} B"),
        key: size_key(scene),
    };
    estimate(format!("the reference of a {}×{} scene", scene.width, scene.height), [part], scene)
}

/// `compare` (and each point of `sweep`): the GPU images, the full reference, the
/// metrics' images; `ablate` adds the attribution's GPU steps and level images, and
/// with a `truth` too the scene's own reference beside the truth's.
pub fn compare(scene: &Scene, ablate: bool, truth: bool) -> Estimate {
    let attribution = 3 * ABLATION_BYTES_PER_PIXEL + ATTRIBUTION_LEVELS_BYTES_PER_PIXEL;
    let per_pixel = COMPARE_BYTES_PER_PIXEL
        + match (ablate, truth) {
            (false, _) => 0,
            (true, false) => attribution,
            (true, true) => attribution + TRUTH_ATTRIBUTION_BYTES_PER_PIXEL,
        };
    let pixels = pixels_part(scene, image_pixels(scene), per_pixel, "the images and maps");
    estimate(format!("comparing a {}×{} scene", scene.width, scene.height), [pixels], scene)
}

/// Bytes `compare` in bands ([`crate::compare::banded`]) holds a pixel of a band:
/// the reference's band (f64 levels and coverage, 32 B, and its RGBA8, 4 B), the two
/// GPU frames' targets (colour and depth, 16 B), their copies (8 B) and the three
/// pairs' difference maps (3 × 16 B).
pub const BANDED_COMPARE_BYTES_PER_PIXEL: u64 = 32 + 4 + 16 + 8 + 3 * 16;

/// `compare` in bands of whole rows, and the rows of a band: as many as fit in
/// `budget` bytes beside what the bands do not scale (the six pictures of the sheet
/// and the page, the heatmaps' scale strip, the mesh), at most
/// [`crate::reference::BAND_PIXELS`] pixels, one row at least.
pub fn compare_banded(scene: &Scene, budget: u64) -> (Estimate, u32) {
    let (w, h) = (scene.width as u64, scene.height as u64);
    let (tw, th) = crate::report::heatmap::display_size(scene.width, scene.height);
    let shown = tw as u64 * th as u64;
    // Whole pictures up to 512 a side (RGB); beyond, the box filter's sums for the
    // three images (16 B) and a picked RGB pixel for the three maps.
    let pictures = if tw as u64 >= w { 6 * w * h * 3 } else { 3 * shown * 16 + 3 * shown * 3 };
    let strip = (crate::report::heatmap::SCALE_WIDTH as u64 + 8) * h * 3;
    let fixed = Part {
        bytes: pictures + strip,
        what: format!("the sheet's six {tw}×{th} pictures and the heatmaps' scale"),
        key: size_key(scene),
    };
    let mesh_bytes = mesh(scene).map_or(0, |p| p.bytes);
    let row_bytes = w.max(1) * BANDED_COMPARE_BYTES_PER_PIXEL;
    let most = (crate::reference::BAND_PIXELS as u64 / w.max(1)).clamp(1, h.max(1));
    let room = budget.saturating_sub(fixed.bytes + mesh_bytes) / row_bytes;
    let rows = room.clamp(1, most);
    let band = Part {
        bytes: rows * row_bytes,
        what: format!(
            "a band of {} of {w} pixels at {BANDED_COMPARE_BYTES_PER_PIXEL} B",
            crate::report::count(rows as usize, "row")
        ),
        key: size_key(scene),
    };
    let what = format!("comparing a {}×{} scene in bands", scene.width, scene.height);
    (estimate(what, [band, fixed], scene), rows as u32)
}

/// `bake` at `size × size` texels: the samples and the PNG.
pub fn bake(scene: &Scene, size: u32) -> Estimate {
    let texels = size as u64 * size as u64;
    let part = Part {
        bytes: texels * BAKE_BYTES_PER_TEXEL,
        what: format!("{size}×{size} texels at {BAKE_BYTES_PER_TEXEL} B"),
        key: "--size".into(),
    };
    estimate(format!("baking a {size}×{size} map"), [part], scene)
}

/// `diff` of two `width × height` images.
pub fn diff(width: u32, height: u32) -> Estimate {
    let part = Part {
        bytes: width as u64 * height as u64 * DIFF_BYTES_PER_PIXEL,
        what: format!("{width}×{height} pixels at {DIFF_BYTES_PER_PIXEL} B"),
        key: "the images' size".into(),
    };
    Estimate { what: format!("diffing two {width}×{height} images"), parts: vec![part] }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scene(overrides: &[&str]) -> Scene {
        let o: Vec<String> = overrides.iter().map(|s| s.to_string()).collect();
        Scene::parse(crate::scene::DEFAULT_SCENE_TOML, "default", &o).unwrap()
    }

    #[test]
    fn sizes_parse_with_their_units_and_bad_ones_say_what_is_expected() {
        assert_eq!(parse_size("4G"), Ok(4_000_000_000));
        assert_eq!(parse_size("512MiB"), Ok(512 << 20));
        assert_eq!(parse_size("1.5GB"), Ok(1_500_000_000));
        assert_eq!(parse_size(" 1000 "), Ok(1000));
        assert_eq!(parse_size("2 gib"), Ok(2 << 30));
        assert!(parse_size("4X").unwrap_err().contains("unknown unit"));
        assert!(parse_size("G").unwrap_err().contains("expected a size"));
        assert!(parse_size("0").unwrap_err().contains("at least 1 byte"));
        assert_eq!(human(999), "999 B");
        assert_eq!(human(11_811_160_064), "11.8 GB");
        assert_eq!(human(999_999_999), "1.0 GB");
    }

    #[test]
    fn meminfo_gives_mem_available_in_bytes() {
        let text = "MemTotal:       24000000 kB\nMemFree:  100 kB\nMemAvailable:   21000000 kB\n";
        assert_eq!(parse_meminfo(text), Some(21_000_000 * 1024));
        assert_eq!(parse_meminfo("MemTotal: 1 kB\n"), None);
    }

    #[test]
    fn a_compare_at_8192_is_refused_naming_the_estimate_and_width_height() {
        let s = scene(&["width=8192", "height=8192"]);
        let e = compare(&s, false, false);
        // 8192² × 160 B = 10.7 GB, and the default plane (8×8 quads): 2 × (81 × 48 + 64 × 24) B.
        assert_eq!(e.bytes(), 8192 * 8192 * 160 + 2 * (81 * 48 + 64 * 24));
        let budget = Budget { bytes: 1 << 30, origin: "--max-memory 1GiB".into() };
        let err = budget.check(&e).unwrap_err().to_string();
        assert!(err.starts_with("comparing a 8192×8192 scene needs about 10.7 GB ("), "{err}");
        assert!(err.contains("over the memory budget of 1.1 GB (--max-memory 1GiB): lower width/height"), "{err}");
        assert!(Budget { bytes: e.bytes(), origin: String::new() }.check(&e).is_ok(), "the budget is inclusive");
    }

    #[test]
    fn the_attribution_against_a_truth_counts_the_own_reference_beside_the_truths() {
        let s = scene(&["width=100", "height=10"]);
        let [plain, ablate, truth, both] =
            [(false, false), (true, false), (false, true), (true, true)].map(|(a, t)| compare(&s, a, t).bytes());
        assert_eq!(ablate - plain, 1000 * (3 * 44 + 75));
        assert_eq!(truth, plain, "a truth alone replaces the own reference");
        assert_eq!(both - ablate, 1000 * (45 + 25));
    }

    #[test]
    fn a_dense_sphere_names_mesh_segments_and_bench_names_size() {
        let mut s = scene(&["width=256", "height=256", "mesh.shape=\"sphere\"", "mesh.segments=[4096,4096]"]);
        let e = render(&s, 1);
        // 4097² vertices of 48 B and 4096² quads of 6 u32 indices, twice: 2.42 GB (measured: 2.49 GB peak).
        assert_eq!(e.largest().unwrap().bytes, 2 * (4097 * 4097 * 48 + 4096 * 4096 * 24));
        let err = Budget { bytes: 1 << 30, origin: "x".into() }.check(&e).unwrap_err();
        assert_eq!(err.key, "mesh.segments");
        s.origins.insert("width".into(), "--size".into());
        (s.width, s.height) = (16384, 16384);
        let err = Budget { bytes: 1 << 30, origin: "x".into() }.check(&render(&s, 3)).unwrap_err();
        assert_eq!(err.key, "--size");
    }

    #[test]
    fn the_streamed_reference_is_bounded_whatever_the_size() {
        let small = reference(&scene(&["width=8192", "height=8192"])).bytes();
        let large = reference(&scene(&["width=16384", "height=16384"])).bytes();
        assert_eq!(small, large);
        assert!(small < 64 << 20, "{small}");
    }

    #[test]
    fn a_banded_compare_at_8192_fits_1_gb_and_its_bands_shrink_to_the_budget() {
        let big = scene(&["width=8192", "height=8192"]);
        let (e, rows) = compare_banded(&big, 1_000_000_000);
        // Bands of 2²⁰ pixels (128 rows of 8192) at 108 B, the box filter's sums and
        // the picked maps at 512², the 158-pixel scale strip, the default plane.
        assert_eq!(rows, 128);
        let fixed = 3 * 512 * 512 * 16 + 3 * 512 * 512 * 3 + 158 * 8192 * 3;
        assert_eq!(e.bytes(), 128 * 8192 * 108 + fixed + 2 * (81 * 48 + 64 * 24));
        assert!(e.bytes() < 150_000_000, "{}", human(e.bytes()));
        assert!(Budget { bytes: 1_000_000_000, origin: "--max-memory 1G".into() }.check(&e).is_ok());
        // At 512² under 10 MB: the six whole pictures (4.7 MB) and the strip (0.2 MB) leave
        // room for 90 rows (89 beside the sphere's mesh: tests/cli/compare.rs); under 4 MB
        // not even one row fits, and the estimate says so.
        let small = scene(&["width=512", "height=512"]);
        assert_eq!(compare_banded(&small, 10_000_000).1, 90);
        let (e, rows) = compare_banded(&small, 4_000_000);
        assert_eq!(rows, 1);
        let err = Budget { bytes: 4_000_000, origin: "x".into() }.check(&e).unwrap_err().to_string();
        assert!(
            err.starts_with("comparing a 512×512 scene in bands needs about 5.0 MB (a band of 1 row of 512"),
            "{err}"
        );
    }
}
