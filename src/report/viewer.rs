//! The image viewer of every page: `src/serve/page/viewer.js`, one file, which
//! `bumpmap serve` serves as `/page/viewer.js` and the pages written to disk
//! (`compare`'s, `sweep`'s, `regress --report`'s) carry inline as [`SCRIPT`].
//!
//! A page opened from `file://` cannot read back the pixels of the images beside it
//! (Chromium taints a canvas that drew a `file://` image), and the pixel inspector
//! needs them. So a page embeds the PNG bytes themselves, base64 in a JSON block
//! ([`Data`]), and the viewer decodes them (its own PNG decoder, the browser's
//! inflate): what it shows is the file's RGB, byte for byte, with no colour
//! management or premultiplied alpha in between. The exact `(s, t)` of each pixel
//! centre travels the same way, as zlib-compressed little-endian `f32`s in byte
//! planes ([`EmbeddedSt`]).

use super::heatmap::{self, Scale};
use crate::compare::PairKind;
use crate::png_io::{Pixels, PngOptions, Record};
use base64::Engine as _;
use serde::Serialize;
use std::io::Write as _;

/// The viewer, inlined into the pages written to disk.
pub const SCRIPT: &str = include_str!("../serve/page/viewer.js");

/// An image the viewer shows.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Slot {
    /// Its id in the page (`surface-local`, `expected`).
    pub id: String,
    /// Its title over the image.
    pub label: String,
    /// Its name in the inspector.
    pub short: String,
    /// Shown in the side-by-side view.
    pub side: bool,
}

impl Slot {
    /// An image called `label` (`short` in the inspector).
    pub fn new(id: &str, label: &str, short: &str, side: bool) -> Slot {
        Slot { id: id.into(), label: label.into(), short: short.into(), side }
    }
}

/// A pair of images the viewer compares: the inspector's `|Δ|`, and a heatmap.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PairSlot {
    /// Its id (`surface_local_vs_reference`, the key in `metrics.json`).
    pub id: String,
    /// The heatmap's title, `|surface-local − reference|`.
    pub label: String,
    /// Its name in the inspector, `local − ref`.
    pub short: String,
    /// The pair in words, `surface-local vs reference`, for the metrics table.
    pub title: String,
    /// The two images' ids.
    pub a: String,
    /// The second image's id: the pair's `|Δ|` is `|a − b|`.
    pub b: String,
    /// The heatmap is computed by the page from the two 8-bit images (on
    /// [`Scale::levels`]); else the page is given bumpmap's.
    pub computed: bool,
    /// Words after the heatmap's title (`max 107.0 · mean 1.39`).
    pub note: Option<String>,
    /// A computed heatmap that shows where the images differ at all (the
    /// viewer's `amplifiedOf`), not how much on compare's scale.
    pub amplified: bool,
}

impl PairSlot {
    /// The pair `kind` of the three `compare` images, with its heatmap given.
    pub fn compare(kind: PairKind, note: Option<String>) -> PairSlot {
        let (a, b) = match kind {
            PairKind::SurfaceLocalVsReference => ("surface-local", "reference"),
            PairKind::EyeVsReference => ("eye", "reference"),
            PairKind::SurfaceLocalVsEye => ("surface-local", "eye"),
        };
        let short = match kind {
            PairKind::SurfaceLocalVsReference => "local − ref",
            PairKind::EyeVsReference => "eye − ref",
            PairKind::SurfaceLocalVsEye => "local − eye",
        };
        PairSlot {
            id: kind.key().into(),
            label: format!("|{a} − {b}|"),
            short: short.into(),
            title: kind.title().into(),
            a: a.into(),
            b: b.into(),
            computed: false,
            note,
            amplified: false,
        }
    }
}

/// A view of the viewer (its toolbar's buttons).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Mode {
    /// Its id ([`Config::start`] names it): `side`, `swipe`, `blink`, `heatmap`.
    pub id: String,
    /// Its button's text (`side by side`, `blink (1, 2, 3)`).
    pub label: String,
    /// `side`, `swipe`, `blink`, `single` or `heatmap`.
    pub kind: &'static str,
    /// The images it shows (`side`: the panes; `single`: the one); `None`: its default.
    pub images: Option<Vec<String>>,
}

impl Mode {
    /// A view of `kind` showing `images` (`None`: the kind's default).
    pub fn new(id: &str, label: &str, kind: &'static str, images: Option<&[&str]>) -> Mode {
        Mode {
            id: id.into(),
            label: label.into(),
            kind,
            images: images.map(|v| v.iter().map(|s| s.to_string()).collect()),
        }
    }

    /// Side by side, swipe, blink and the heatmaps: the views of a comparison.
    pub fn comparison() -> Vec<Mode> {
        vec![
            Mode::new("side", "side by side", "side", None),
            Mode::new("swipe", "swipe", "swipe", None),
            Mode::new("blink", "blink (1, 2, 3)", "blink", None),
            Mode::new("heatmap", "heatmaps", "heatmap", None),
        ]
    }
}

/// An image drawn over every view: its visible pixels hatched (an ignore mask).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Overlay {
    /// The embedded image's id.
    pub id: String,
    /// What the hatching means, beside its toggle.
    pub label: String,
}

/// What the viewer is set up with.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Config {
    /// Every image, in order (keys 1 to 9 blink them).
    pub images: Vec<Slot>,
    /// The pairs compared: the inspector's `|Δ|` and the heatmaps.
    pub pairs: Vec<PairSlot>,
    /// The views, in toolbar order.
    pub modes: Vec<Mode>,
    /// The mode shown first; `None`: the first.
    pub start: Option<String>,
    /// An image hatched over every view (an ignore mask), if any.
    pub overlay: Option<Overlay>,
    /// The heatmaps' colour scale ([`heatmap::scale`]).
    pub scale: Scale,
}

/// An image's PNG bytes, base64.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Embedded {
    /// The [`Slot`] (or, for a heatmap, the [`PairSlot`]) it fills.
    pub id: String,
    /// The PNG file's bytes, in standard base64 ([`base64()`]).
    pub png: String,
}

/// The exact `(s, t)` of every pixel centre, as `f32` byte planes, zlib-compressed,
/// base64.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct EmbeddedSt {
    /// The image's width, in pixels.
    pub width: u32,
    /// The image's height, in pixels.
    pub height: u32,
    /// Per pixel, row 0 (the top) first, `s` and `t` as little-endian `f32` (`NaN,
    /// NaN` where the ray misses) in eight byte planes ([`st_planes`]),
    /// zlib-compressed, in standard base64.
    pub zlib_planes: String,
}

/// What a page written to disk embeds for its viewer.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Data {
    /// How the viewer is set up: its images, pairs and views.
    pub config: Config,
    /// The images' PNGs, by [`Slot`].
    pub images: Vec<Embedded>,
    /// bumpmap's heatmaps, by pair.
    pub heatmaps: Vec<Embedded>,
    /// The exact `(s, t)` of every pixel centre, for the inspector, if the page has it.
    pub st: Option<EmbeddedSt>,
    /// `metrics.json`, for the metrics table.
    pub metrics: Option<serde_json::Value>,
}

impl Data {
    /// The bytes of what it embeds (the images' and the heatmaps' base64, the
    /// `(s, t)` map's): nearly all of its JSON.
    pub fn embedded_len(&self) -> usize {
        let pngs = self.images.iter().chain(&self.heatmaps).map(|e| e.id.len() + e.png.len());
        pngs.sum::<usize>() + self.st.as_ref().map_or(0, |st| st.zlib_planes.len())
    }

    /// A viewer of `images` and `pairs` with `modes`, nothing embedded yet.
    pub fn new(images: Vec<Slot>, pairs: Vec<PairSlot>, modes: Vec<Mode>) -> Data {
        Data {
            config: Config { images, pairs, modes, start: None, overlay: None, scale: heatmap::scale() },
            images: Vec::new(),
            heatmaps: Vec::new(),
            st: None,
            metrics: None,
        }
    }
}

/// `bytes` in standard base64.
pub fn base64(bytes: &[u8]) -> String {
    base64::engine::general_purpose::STANDARD.encode(bytes)
}

/// `pixels` as a PNG (the fast default level, no record), base64: what a page embeds.
pub fn png_base64(pixels: &Pixels<'_>) -> String {
    let mut bytes = Vec::new();
    crate::png_io::encode_png(&mut bytes, pixels, PngOptions::default().level, &Record::default())
        .expect("encoding an image into memory");
    base64(&bytes)
}

/// An RGBA image as [`png_base64`].
pub fn rgba_base64(image: &image::RgbaImage) -> String {
    png_base64(&Pixels::rgba(image))
}

/// An RGB image as [`png_base64`].
pub fn rgb_base64(image: &image::RgbImage) -> String {
    png_base64(&Pixels::rgb(image))
}

/// The `(s, t)` map of a `width × height` image (a one-sample reference's
/// [`st`](crate::reference::Reference::st), or [`crate::reference::surface_params`]),
/// as a page embeds it.
pub fn embed_st(width: u32, height: u32, st: &[[f32; 2]]) -> EmbeddedSt {
    // One write of the whole map: flate2 zero-fills its output's spare capacity on
    // every write, so 4-byte writes cost far more than the compression (0.4 s at 512²).
    // In planes, zlib-rs' level 1 (its quick strategy) leaves the default scene's map
    // at 317 KB in 3.3 ms; the pairs as they are took level 2 to make 469 KB in 9.5 ms
    // (level 1: 602 KB, 5.4 ms; the compression alone, measured 2026-12-24 on an
    // idle core).
    let planes = st_planes(st);
    let mut z = flate2::write::ZlibEncoder::new(Vec::with_capacity(planes.len() / 4), flate2::Compression::new(1));
    z.write_all(&planes).expect("into memory");
    EmbeddedSt { width, height, zlib_planes: base64(&z.finish().expect("into memory")) }
}

/// An `(s, t)` map as eight byte planes of `n = st.len()` bytes each: plane `4c + b`
/// holds byte `b` (little-endian) of channel `c` (0: `s`, 1: `t`) of every pixel in
/// turn. Neighbouring pixels' floats share their sign, exponent and high mantissa
/// bytes, so those planes are long runs where the pairs interleaved are not: the
/// compression is faster and the map a third smaller (see [`embed_st`]).
pub fn st_planes(st: &[[f32; 2]]) -> Vec<u8> {
    let n = st.len();
    let mut planes = vec![0u8; n * 8];
    for (i, pair) in st.iter().enumerate() {
        for (c, value) in pair.iter().enumerate() {
            for (b, byte) in value.to_le_bytes().into_iter().enumerate() {
                planes[(4 * c + b) * n + i] = byte;
            }
        }
    }
    planes
}

/// The [`st_bytes`] of an embedded map: what the viewer's `load` makes of it.
#[cfg(test)]
pub(crate) fn embedded_st_bytes(e: &EmbeddedSt) -> Vec<u8> {
    let z = base64::engine::general_purpose::STANDARD.decode(&e.zlib_planes).unwrap();
    let mut planes = Vec::new();
    std::io::Read::read_to_end(&mut flate2::read::ZlibDecoder::new(&z[..]), &mut planes).unwrap();
    let n = planes.len() / 8;
    (0..n * 8).map(|k| planes[(k % 8) * n + k / 8]).collect()
}

/// An `(s, t)` map as the pages read it (the embedded map inflated, `serve`'s
/// `/st.bin`): each pixel's `s` then `t` as little-endian f32, row 0 first. Copied
/// pair by pair into a buffer of the final size (a chain of byte iterators took
/// 10 ms at 512², as long as the compression).
pub fn st_bytes(st: &[[f32; 2]]) -> Vec<u8> {
    let mut bytes = Vec::with_capacity(st.len() * 8);
    for [s, t] in st {
        bytes.extend_from_slice(&s.to_le_bytes());
        bytes.extend_from_slice(&t.to_le_bytes());
    }
    bytes
}

/// `value` as JSON that may stand inside a `<script>` element: every `<` is
/// written `\u003c` (valid JSON, and no `</script>` can end the element early).
pub fn script_json(value: &impl Serialize) -> String {
    let mut out = String::new();
    push_script_json(&mut out, value, 0);
    out
}

/// [`script_json`] appended to `out`, with room for `size_hint` bytes made first: the
/// JSON is written, `<` escaped, straight into `out` (a page's embedded images make
/// it megabytes; a whole 4096² comparison, 156 MB), not into a string of its own,
/// then a copy with the escapes, then the page.
pub fn push_script_json(out: &mut String, value: &impl Serialize, size_hint: usize) {
    /// Bytes in, with every `<` written as `\u003c`: inside a string (the only place
    /// JSON has one) the same character, and never the start of `</script>`.
    struct Escaping<'a>(&'a mut Vec<u8>);
    impl std::io::Write for Escaping<'_> {
        fn write(&mut self, bytes: &[u8]) -> std::io::Result<usize> {
            let mut pieces = bytes.split(|&b| b == b'<');
            if let Some(first) = pieces.next() {
                self.0.extend_from_slice(first);
            }
            for piece in pieces {
                self.0.extend_from_slice(b"\\u003c");
                self.0.extend_from_slice(piece);
            }
            Ok(bytes.len())
        }
        fn flush(&mut self) -> std::io::Result<()> {
            Ok(())
        }
    }
    let mut bytes = std::mem::take(out).into_bytes();
    bytes.reserve(size_hint);
    serde_json::to_writer(Escaping(&mut bytes), value).expect("plain data into memory");
    *out = String::from_utf8(bytes).expect("JSON is UTF-8 and `out` was a string");
}

/// The HTML of a viewer appended to `out`: its element (`id`), its data in a JSON
/// block (`id-data`, written straight into `out`), and a script that starts it
/// (`BumpmapViewer.fromData`) once the page is parsed, then runs `init`, the page's
/// own script (it may use `data` and the promise `started`, which resolves to the
/// viewer). The page carries [`SCRIPT`] once, for all its viewers.
pub fn push_element(out: &mut String, id: &str, data: &Data, init: &str) {
    out.push_str(&format!("<div id=\"{id}\"></div>\n<script type=\"application/json\" id=\"{id}-data\">"));
    // Room for the data and what follows it on a page: the viewer's script and the
    // page's tail, beside which the rest of the JSON (the config, the metrics) is small.
    push_script_json(out, data, data.embedded_len() + SCRIPT.len() + (256 << 10));
    out.push_str(&format!(
        "</script>\n<script>\n\
         document.addEventListener(\"DOMContentLoaded\", () => {{\n  \
         const data = JSON.parse(document.getElementById(\"{id}-data\").textContent);\n  \
         const started = BumpmapViewer.fromData(document.getElementById(\"{id}\"), data);\n{init}\n}});\n</script>\n"
    ));
}

/// [`SCRIPT`] as the element a page carries once.
pub fn script_element() -> String {
    format!("<script>{SCRIPT}</script>\n")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn json_in_a_script_element_cannot_end_it() {
        let json = script_json(&serde_json::json!({"toml": "name = \"</script><script>alert(1)</script>\""}));
        assert!(!json.contains('<'), "{json}");
        let back: serde_json::Value = serde_json::from_str(&json).unwrap();
        assert_eq!(back["toml"], "name = \"</script><script>alert(1)</script>\"");
    }

    #[test]
    fn json_appended_to_a_page_keeps_the_page_and_escapes_every_less_than_sign() {
        let mut page = String::from("<p>before</p>");
        let value = serde_json::json!({"a": "<<x<", "b": ["</script>", 3]});
        push_script_json(&mut page, &value, 1 << 20);
        assert_eq!(page, r#"<p>before</p>{"a":"\u003c\u003cx\u003c","b":["\u003c/script>",3]}"#);
        assert!(page.capacity() >= 1 << 20, "the room asked for is made once");
    }

    #[test]
    fn the_st_map_is_embedded_as_zlib_compressed_byte_planes_of_little_endian_floats() {
        let st = [[0.25f32, 0.5], [f32::NAN, f32::NAN], [1.0, -2.0]];
        let e = embed_st(3, 1, &st);
        assert_eq!(embedded_st_bytes(&e), st_bytes(&st), "the pairs back, bit for bit");
        assert_eq!((e.width, e.height), (3, 1));
        // Plane 4c + b: byte b of channel c for each pixel. 0.25 = 0x3e800000,
        // 0.5 = 0x3f000000, 1.0 = 0x3f800000, -2.0 = 0xc0000000, NaN = 0x7fc00000.
        // Plane p is bytes 3p to 3p + 2 here.
        let planes = st_planes(&st);
        assert_eq!(planes.len(), 24);
        assert_eq!(planes[6..12], [0x80, 0xc0, 0x80, 0x3e, 0x7f, 0x3f], "s's bytes 2 and 3");
        assert_eq!(planes[18..24], [0x00, 0xc0, 0x00, 0x3f, 0x7f, 0xc0], "t's bytes 2 and 3");
        assert!(planes[..6].iter().chain(&planes[12..18]).all(|&b| b == 0), "the low bytes");
    }

    #[test]
    fn st_bytes_are_s_then_t_as_little_endian_f32_pixel_by_pixel() {
        // 1.0 is 0x3f800000, -2.0 is 0xc0000000; a miss keeps its NaN bits.
        let bytes = st_bytes(&[[1.0, -2.0], [f32::NAN, 0.0]]);
        assert_eq!(bytes[..8], [0, 0, 0x80, 0x3f, 0, 0, 0, 0xc0]);
        assert_eq!(bytes[8..12], f32::NAN.to_le_bytes());
        assert_eq!(bytes.len(), 16);
    }

    #[test]
    fn an_embedded_png_decodes_to_the_same_pixels() {
        let img = image::RgbaImage::from_fn(5, 3, |x, y| {
            image::Rgba([x as u8 * 40, y as u8 * 80, 7, if x == 2 { 0 } else { 255 }])
        });
        let bytes = base64::engine::general_purpose::STANDARD.decode(rgba_base64(&img)).unwrap();
        assert_eq!(crate::png_io::decode_png(&bytes).unwrap().image, img);
    }
}
