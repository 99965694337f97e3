//! What a strict TOML table takes, as data: each key with its type, default and
//! allowed range, the variants that choose among keys (`mesh.shape`), and the pairs
//! of keys that must be in order (`camera.near < camera.far`).
//!
//! Why data: the strict reader (`super::reader`) takes every key through these
//! definitions and checks, in debug builds, that a table read no key outside them
//! and every key of its variant; the lists in its messages ("[mesh] then takes
//! shape, min, max, subdivisions") and the `--set` variant switch come from them too.
//! So [`SCENE`] is the one list of scene keys, and anything that needs them (a page
//! with a control per key, its ranges and variants) reads it instead of a second,
//! hand-written list. Job files (`jobs::spec`) and tolerance tables
//! (`regress::tolerance`) are described the same way.

use super::limits::*;

/// The allowed range of a number, with its wording for messages.
///
/// Every scene range is bounded so that the value, and what the shaders compute
/// from it, stays representable and precise in f32 (a finite f64 like `1e300` is not).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum NumRange {
    /// `|v| ≤ max`.
    Magnitude(f64),
    /// `0 < v ≤ max`.
    PositiveUpTo(f64),
    /// `lo ≤ v ≤ hi`.
    Between(f64, f64),
    /// `lo ≤ |v| ≤ hi` (so non-zero).
    MagnitudeBetween(f64, f64),
    /// `0 < v < 180`.
    Fov,
}

impl NumRange {
    /// `[0, 1]`.
    pub const UNIT: NumRange = NumRange::Between(0.0, 1.0);

    /// Whether `v` is in the range.
    pub fn contains(self, v: f64) -> bool {
        match self {
            NumRange::Magnitude(max) => v.abs() <= max,
            NumRange::PositiveUpTo(max) => v > 0.0 && v <= max,
            NumRange::Between(lo, hi) => (lo..=hi).contains(&v),
            NumRange::MagnitudeBetween(lo, hi) => (lo..=hi).contains(&v.abs()),
            NumRange::Fov => v > 0.0 && v < 180.0,
        }
    }

    /// The range in words, completing "must be …": `in [1e-4, 10000]`.
    pub fn rule(self) -> String {
        match self {
            NumRange::Magnitude(max) => format!("in [-{}, {}]", bound(max), bound(max)),
            NumRange::PositiveUpTo(max) => format!("in (0, {}]", bound(max)),
            NumRange::Between(lo, hi) => format!("in [{}, {}]", bound(lo), bound(hi)),
            NumRange::MagnitudeBetween(lo, hi) => {
                format!("non-zero, with magnitude in [{}, {}]", bound(lo), bound(hi))
            }
            NumRange::Fov => "in (0, 180)".into(),
        }
    }
}

/// A range bound as people write it: `1e6`, `1e-4`, `0.5`, `100`.
fn bound(v: f64) -> String {
    if v != 0.0 && !(1e-3..1e5).contains(&v.abs()) {
        format!("{v:e}")
    } else {
        super::reader::fmt_f64(v)
    }
}

/// A key whose value is one number (an integer is taken as a float).
#[derive(Debug, PartialEq)]
pub struct Number {
    /// The key's name in its table (`"period"`).
    pub name: &'static str,
    /// `None`: the key is required, or (read as optional) absent means "not set".
    pub default: Option<f64>,
    /// The values it accepts.
    pub range: NumRange,
    /// Words after the range in messages, e.g. `black vs white is 1`.
    pub note: Option<&'static str>,
}

impl Number {
    /// A number with a default and no note.
    pub const fn new(name: &'static str, default: f64, range: NumRange) -> Number {
        Number { name, default: Some(default), range, note: None }
    }
}

/// A key whose value is an array of numbers, each in one range.
#[derive(Debug, PartialEq)]
pub struct Numbers {
    /// The key's name in its table (`"background"`).
    pub name: &'static str,
    /// The default, which also gives the array's length.
    pub default: &'static [f64],
    /// The range of every element.
    pub range: NumRange,
    /// One number also stands for the whole array (`scale = 2`).
    pub one_for_all: bool,
}

impl Numbers {
    /// An array key that takes exactly `default.len()` numbers.
    pub const fn new(name: &'static str, default: &'static [f64], range: NumRange) -> Numbers {
        Numbers { name, default, range, one_for_all: false }
    }
}

/// A key whose value is a whole number in `min..=max`.
#[derive(Debug, PartialEq)]
pub struct Integer {
    /// The key's name in its table (`"width"`).
    pub name: &'static str,
    /// `None`: the key is required, or (read as optional) absent means "not set".
    pub default: Option<u32>,
    /// The smallest value accepted.
    pub min: u32,
    /// The largest value accepted.
    pub max: u32,
    /// Words after the range in messages, e.g. `8-bit levels`.
    pub note: Option<&'static str>,
}

impl Integer {
    /// An integer with a default and no note.
    pub const fn new(name: &'static str, default: u32, min: u32, max: u32) -> Integer {
        Integer { name, default: Some(default), min, max, note: None }
    }
}

/// A key whose value is an array of whole numbers, each with its name and range.
#[derive(Debug, PartialEq)]
pub struct Integers {
    /// The key's name in its table (`"segments"`).
    pub name: &'static str,
    /// The default, which also gives the array's length.
    pub default: &'static [u32],
    /// Each element's name and range, `("around", 3, 4096)`.
    pub parts: &'static [(&'static str, u32, u32)],
}

/// A key whose value is one of a few names.
#[derive(Debug, PartialEq)]
pub struct Choice {
    /// The key's name in its table (`"shape"`).
    pub name: &'static str,
    /// `None`: the key is required.
    pub default: Option<&'static str>,
    /// The accepted values, in the order messages list them.
    pub names: &'static [&'static str],
}

/// A key whose value is `true` or `false`.
#[derive(Debug, PartialEq)]
pub struct Flag {
    /// The key's name in its table (`"renormalize"`).
    pub name: &'static str,
    /// The value when the key is absent.
    pub default: bool,
}

/// A key of a type of its own (a path, a list of overrides, a sub-table), read by
/// the table's own code; `expects` completes "expected …" in its messages.
#[derive(Debug, PartialEq)]
pub struct Other {
    /// The key's name in its table (`"scene"`).
    pub name: &'static str,
    /// What the value must be, completing "expected …" (`an array of strings, …`).
    pub expects: &'static str,
}

/// One key of a table, whatever its type.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Key {
    /// One number ([`Number`]).
    Number(&'static Number),
    /// An array of numbers ([`Numbers`]).
    Numbers(&'static Numbers),
    /// One whole number ([`Integer`]).
    Integer(&'static Integer),
    /// An array of whole numbers, each with its own range ([`Integers`]).
    Integers(&'static Integers),
    /// One of a few names ([`Choice`]).
    Choice(&'static Choice),
    /// `true` or `false` ([`Flag`]).
    Flag(&'static Flag),
    /// A type read by the table's own code ([`Other`]).
    Other(&'static Other),
}

impl Key {
    /// The key's name in its table.
    pub fn name(self) -> &'static str {
        match self {
            Key::Number(k) => k.name,
            Key::Numbers(k) => k.name,
            Key::Integer(k) => k.name,
            Key::Integers(k) => k.name,
            Key::Choice(k) => k.name,
            Key::Flag(k) => k.name,
            Key::Other(k) => k.name,
        }
    }
}

/// A key of a table and the variants it applies to.
#[derive(Debug, PartialEq)]
pub struct Slot {
    /// The key's definition.
    pub key: Key,
    /// The values of the table's variant key under which it applies; `None`: always.
    pub only: Option<&'static [&'static str]>,
}

/// A key that applies whatever the variant.
pub const fn always(key: Key) -> Slot {
    Slot { key, only: None }
}

/// A key that applies under the variants `only`.
pub const fn only(only: &'static [&'static str], key: Key) -> Slot {
    Slot { key, only: Some(only) }
}

/// What one table takes.
#[derive(Debug, PartialEq)]
pub struct Table {
    /// The table's name, `""` for a file's top level.
    pub name: &'static str,
    /// The key whose value picks which of the keys apply (`mesh.shape`), if any; it
    /// is also among `keys`.
    pub variant: Option<&'static Choice>,
    /// Every key, in the order they are read and listed. A name may appear more than
    /// once, with another type or range under other variants (`camera.near`).
    pub keys: &'static [Slot],
    /// Pairs `(lo, hi)` of number keys that must satisfy `lo < hi` (in each
    /// component) wherever both apply.
    pub ordered: &'static [(&'static str, &'static str)],
}

impl Table {
    /// Every key name, each once, in order.
    pub fn names(&self) -> Vec<&'static str> {
        let mut out: Vec<&'static str> = Vec::new();
        for slot in self.keys {
            if !out.contains(&slot.key.name()) {
                out.push(slot.key.name());
            }
        }
        out
    }

    /// The keys that apply when the variant key is `variant` (every key for a table
    /// without variants), in order.
    pub fn keys_of<'a>(&'a self, variant: Option<&'a str>) -> impl Iterator<Item = Key> + 'a {
        self.keys
            .iter()
            .filter(move |s| match (s.only, variant) {
                (None, _) => true,
                (Some(names), Some(v)) => names.contains(&v),
                (Some(_), None) => false,
            })
            .map(|s| s.key)
    }

    /// The names of [`Self::keys_of`].
    pub fn names_of(&self, variant: Option<&str>) -> Vec<&'static str> {
        self.keys_of(variant).map(Key::name).collect()
    }

    /// Whether `name` is the table's variant key.
    pub fn is_variant_key(&self, name: &str) -> bool {
        self.variant.is_some_and(|v| v.name == name)
    }
}

/// A scene file's tables: the top level first, then `[camera]`, `[model]`, `[mesh]`,
/// `[light]`, `[bump]` and `[shading]`, in the order the parser reads them.
pub const SCENE: [&Table; 7] =
    [&TOP, &camera::TABLE, &model::TABLE, &mesh::TABLE, &light::TABLE, &bump::TABLE, &shading::TABLE];

const COORD: NumRange = NumRange::Magnitude(MAX_COORD);
const SIZE: NumRange = NumRange::Between(MIN_SIZE, MAX_COORD);
const PERIOD: NumRange = NumRange::Between(MIN_PERIOD, MAX_PERIOD);
const ANGLE: NumRange = NumRange::Magnitude(MAX_ANGLE_DEG);
const DEPTH: NumRange = NumRange::Between(0.0, MAX_DEPTH);

/// The top level's keys.
pub mod top {
    use super::*;
    /// `width`: image width in pixels (also bounded by the device's limit when rendered).
    pub const WIDTH: Integer = Integer::new("width", 512, 1, 16384);
    /// `height`: image height in pixels (also bounded by the device's limit when rendered).
    pub const HEIGHT: Integer = Integer::new("height", 512, 1, 16384);
    /// `convention`: which quantity goes between eye and surface-local space.
    pub const CONVENTION: Choice =
        Choice { name: "convention", default: Some("surface-local"), names: &["surface-local", "eye"] };
    /// `background`: the clear colour, RGB each in [0, 1].
    pub const BACKGROUND: Numbers = Numbers::new("background", &[0.0; 3], NumRange::UNIT);
}

/// The top level of a scene file (its tables are the other entries of [`SCENE`]).
pub const TOP: Table = Table {
    name: "",
    variant: None,
    keys: &[
        always(Key::Integer(&top::WIDTH)),
        always(Key::Integer(&top::HEIGHT)),
        always(Key::Choice(&top::CONVENTION)),
        always(Key::Numbers(&top::BACKGROUND)),
    ],
    ordered: &[],
};

/// `[camera]`.
pub mod camera {
    use super::*;
    /// `camera.projection`: the variant key of `[camera]`.
    pub const PROJECTION: Choice =
        Choice { name: "projection", default: Some("perspective"), names: &["orthographic", "perspective"] };
    /// `camera.left`: eye-space x of the orthographic view volume's left side.
    pub const LEFT: Number = Number::new("left", -1.0, COORD);
    /// `camera.right`: eye-space x of its right side (> left).
    pub const RIGHT: Number = Number::new("right", 1.0, COORD);
    /// `camera.bottom`: eye-space y of the orthographic view volume's bottom side.
    pub const BOTTOM: Number = Number::new("bottom", -1.0, COORD);
    /// `camera.top`: eye-space y of its top side (> bottom).
    pub const TOP: Number = Number::new("top", 1.0, COORD);
    /// `camera.fov_y_deg`: the perspective camera's vertical field of view, in degrees.
    pub const FOV_Y_DEG: Number = Number::new("fov_y_deg", 45.0, NumRange::Fov);
    /// A perspective camera's near plane is in front of the eye.
    pub const NEAR_PERSPECTIVE: Number = Number::new("near", 0.1, NumRange::Between(MIN_NEAR, MAX_DEPTH));
    /// An orthographic camera's near plane may be at the eye.
    pub const NEAR_ORTHOGRAPHIC: Number = Number::new("near", 0.1, DEPTH);
    /// `camera.far`: distance from the eye to the far clip plane (> near).
    pub const FAR: Number = Number::new("far", 100.0, DEPTH);

    const ORTHO: &[&str] = &["orthographic"];
    const PERSPECTIVE: &[&str] = &["perspective"];
    /// The `[camera]` table.
    pub const TABLE: Table = Table {
        name: "camera",
        variant: Some(&PROJECTION),
        keys: &[
            always(Key::Choice(&PROJECTION)),
            only(ORTHO, Key::Number(&LEFT)),
            only(ORTHO, Key::Number(&RIGHT)),
            only(ORTHO, Key::Number(&BOTTOM)),
            only(ORTHO, Key::Number(&TOP)),
            only(PERSPECTIVE, Key::Number(&FOV_Y_DEG)),
            only(PERSPECTIVE, Key::Number(&NEAR_PERSPECTIVE)),
            only(ORTHO, Key::Number(&NEAR_ORTHOGRAPHIC)),
            always(Key::Number(&FAR)),
        ],
        ordered: &[("left", "right"), ("bottom", "top"), ("near", "far")],
    };
}

/// `[model]`.
pub mod model {
    use super::*;
    /// `model.translate`: eye-space offset of the model origin, applied last.
    pub const TRANSLATE: Numbers = Numbers::new("translate", &[0.0; 3], COORD);
    /// `model.rotate_deg`: Euler angles in degrees about x, then y, then z.
    pub const ROTATE_DEG: Numbers = Numbers::new("rotate_deg", &[0.0; 3], ANGLE);
    /// `model.scale`: per-axis scale, applied first; one number scales all three axes.
    pub const SCALE: Numbers = Numbers {
        name: "scale",
        default: &[1.0; 3],
        range: NumRange::MagnitudeBetween(MIN_SIZE, MAX_COORD),
        one_for_all: true,
    };
    /// The `[model]` table.
    pub const TABLE: Table = Table {
        name: "model",
        variant: None,
        keys: &[always(Key::Numbers(&TRANSLATE)), always(Key::Numbers(&ROTATE_DEG)), always(Key::Numbers(&SCALE))],
        ordered: &[],
    };
}

/// `[mesh]`.
pub mod mesh {
    use super::*;
    /// `mesh.shape`: the variant key of `[mesh]` (required).
    pub const SHAPE: Choice =
        Choice { name: "shape", default: None, names: &["plane", "sphere", "torus", "obj", "gltf"] };
    /// `mesh.min`: the plane's low corner, model (x, y) = (s, t).
    pub const MIN: Numbers = Numbers::new("min", &[-1.0; 2], COORD);
    /// `mesh.max`: the plane's high corner (> min in each component).
    pub const MAX: Numbers = Numbers::new("max", &[1.0; 2], COORD);
    /// `mesh.subdivisions`: the plane's quads per side.
    pub const SUBDIVISIONS: Integer = Integer::new("subdivisions", 32, 1, 2048);
    /// `mesh.radius`: the sphere's radius, model units.
    pub const RADIUS: Number = Number::new("radius", 1.0, SIZE);
    /// `mesh.segments` of a sphere: quads around the pole axis and from pole to pole.
    pub const SPHERE_SEGMENTS: Integers =
        Integers { name: "segments", default: &[64, 32], parts: &[("around", 3, 4096), ("pole_to_pole", 2, 4096)] };
    /// `mesh.major_radius`: the torus' distance from its axis to the tube's centre line.
    pub const MAJOR_RADIUS: Number = Number::new("major_radius", 1.0, SIZE);
    /// `mesh.minor_radius`: the torus' tube radius (< major_radius).
    pub const MINOR_RADIUS: Number = Number::new("minor_radius", 0.25, SIZE);
    /// `mesh.segments` of a torus: quads around the axis and around the tube.
    pub const TORUS_SEGMENTS: Integers =
        Integers { name: "segments", default: &[64, 32], parts: &[("around", 3, 4096), ("around_tube", 3, 4096)] };
    /// A mesh file's path, relative to the scene file.
    pub const PATH: Other = Other { name: "path", expects: "a file path (relative to the scene file), as a string" };
    /// A glTF scene (by index or name) instead of the file's default scene.
    pub const SCENE: Other =
        Other { name: "scene", expects: "a glTF scene: its index (0, 1, …) or its name as a string" };
    /// A glTF node (with its children, under its transform from the root) instead of a scene.
    pub const NODE: Other =
        Other { name: "node", expects: "a glTF node: its index (0, 1, …) or its name as a string" };
    /// Which `TEXCOORD_n` of a glTF file gives (s, t).
    pub const TEXCOORD: Integer = Integer::new("texcoord", 0, 0, 31);
    /// `mesh.tangents`: the file's tangents, MikkTSpace's, or `auto` (the file's when it has them).
    pub const TANGENTS: Choice =
        Choice { name: "tangents", default: Some("auto"), names: &["auto", "mikktspace", "file"] };

    const PLANE: &[&str] = &["plane"];
    const SPHERE: &[&str] = &["sphere"];
    const TORUS: &[&str] = &["torus"];
    const FILES: &[&str] = &["obj", "gltf"];
    const GLTF: &[&str] = &["gltf"];
    /// The `[mesh]` table.
    pub const TABLE: Table = Table {
        name: "mesh",
        variant: Some(&SHAPE),
        keys: &[
            always(Key::Choice(&SHAPE)),
            only(PLANE, Key::Numbers(&MIN)),
            only(PLANE, Key::Numbers(&MAX)),
            only(PLANE, Key::Integer(&SUBDIVISIONS)),
            only(SPHERE, Key::Number(&RADIUS)),
            only(SPHERE, Key::Integers(&SPHERE_SEGMENTS)),
            only(TORUS, Key::Number(&MAJOR_RADIUS)),
            only(TORUS, Key::Number(&MINOR_RADIUS)),
            only(TORUS, Key::Integers(&TORUS_SEGMENTS)),
            only(FILES, Key::Other(&PATH)),
            only(GLTF, Key::Other(&SCENE)),
            only(GLTF, Key::Other(&NODE)),
            only(GLTF, Key::Integer(&TEXCOORD)),
            only(FILES, Key::Choice(&TANGENTS)),
        ],
        ordered: &[("min", "max"), ("minor_radius", "major_radius")],
    };
}

/// `[light]`.
pub mod light {
    use super::*;
    /// `light.kind`: the variant key of `[light]`.
    pub const KIND: Choice = Choice { name: "kind", default: Some("point"), names: &["point", "directional"] };
    /// A point light's position, or the direction toward a directional light (as
    /// OpenGL's w = 0 light position), which must then be non-zero.
    pub const POSITION: Numbers = Numbers::new("position", &[1.0, 1.0, 2.0], COORD);
    /// The `[light]` table.
    pub const TABLE: Table = Table {
        name: "light",
        variant: Some(&KIND),
        keys: &[always(Key::Choice(&KIND)), always(Key::Numbers(&POSITION))],
        ordered: &[],
    };
}

/// `[bump]`.
pub mod bump {
    use super::*;
    /// `bump.pattern`: the variant key of `[bump]` (required).
    pub const PATTERN: Choice = Choice {
        name: "pattern",
        default: None,
        names: &["none", "ripple-planar", "ripple-radial", "orange-book", "normal-map", "height-map"],
    };
    /// `bump.amplitude`: a ripple's peak height A, in units of s and t.
    pub const AMPLITUDE: Number = Number::new("amplitude", 0.01, NumRange::Magnitude(MAX_AMPLITUDE));
    /// `bump.period`: a ripple's wavelength P, in units of s and t.
    pub const PERIOD: Number = Number::new("period", 0.1, super::PERIOD);
    /// `bump.angle_deg`: the planar ripple's direction Θ in degrees (it travels along (−sin Θ, cos Θ)).
    pub const ANGLE_DEG: Number = Number::new("angle_deg", 0.0, ANGLE);
    /// `bump.center`: the radial ripple's centre in (s, t).
    pub const CENTER: Numbers = Numbers::new("center", &[0.0; 2], COORD);
    /// `bump.time`: a ripple's animation time; one unit moves it by one period.
    pub const TIME: Number = Number::new("time", 0.0, NumRange::Magnitude(MAX_TIME));
    /// `bump.density`: Orange Book bumps per unit of s and of t.
    pub const DENSITY: Number = Number::new("density", 4.0, NumRange::PositiveUpTo(MAX_DENSITY));
    /// `bump.size`: the Orange Book bump's squared radius in cell units (0.5 covers the cell).
    pub const SIZE: Number = Number::new("size", 0.15, NumRange::PositiveUpTo(0.5));
    /// A normal or height map's PNG, relative to the scene file. A normal map without
    /// one takes the glTF material's `normalTexture`.
    pub const IMAGE: Other =
        Other { name: "image", expects: "a PNG file path (relative to the scene file), as a string" };
    /// glTF's `normalTexture.scale`: multiplies the map's x and y.
    pub const SCALE: Number = Number::new("scale", 1.0, NumRange::Magnitude(MAX_AMPLITUDE));
    /// `bump.green`: whether the map's green channel points up +t (glTF, OpenGL) or down (DirectX).
    pub const GREEN: Choice = Choice { name: "green", default: Some("up"), names: &["up", "down"] };
    /// `bump.channels`: `xyz` stored, or `xy` with z rebuilt as sqrt(1 − x² − y²).
    pub const CHANNELS: Choice = Choice { name: "channels", default: Some("xyz"), names: &["xyz", "xy"] };
    /// A height map's height, in texel widths, of a step from 0 to 1 in the image.
    pub const HEIGHT_AMPLITUDE: Number = Number {
        name: "amplitude",
        default: Some(1.0),
        range: NumRange::Magnitude(MAX_AMPLITUDE),
        note: Some("texel widths per unit of the image's grey"),
    };
    /// `bump.filter`: linear (trilinear with mipmaps) or nearest.
    pub const FILTER: Choice = Choice { name: "filter", default: Some("linear"), names: &["linear", "nearest"] };
    /// `bump.wrap`: repeat or clamp to edge, in s and t alike.
    pub const WRAP: Choice = Choice { name: "wrap", default: Some("repeat"), names: &["repeat", "clamp"] };
    /// `bump.mipmaps`: make and use the full mip chain.
    pub const MIPMAPS: Flag = Flag { name: "mipmaps", default: true };

    const RIPPLES: &[&str] = &["ripple-planar", "ripple-radial"];
    const MAPS: &[&str] = &["normal-map", "height-map"];
    const NORMAL_MAP: &[&str] = &["normal-map"];
    /// The `[bump]` table.
    pub const TABLE: Table = Table {
        name: "bump",
        variant: Some(&PATTERN),
        keys: &[
            always(Key::Choice(&PATTERN)),
            only(RIPPLES, Key::Number(&AMPLITUDE)),
            only(RIPPLES, Key::Number(&PERIOD)),
            only(&["ripple-planar"], Key::Number(&ANGLE_DEG)),
            only(&["ripple-radial"], Key::Numbers(&CENTER)),
            only(RIPPLES, Key::Number(&TIME)),
            only(&["orange-book"], Key::Number(&DENSITY)),
            only(&["orange-book"], Key::Number(&SIZE)),
            only(MAPS, Key::Other(&IMAGE)),
            only(NORMAL_MAP, Key::Number(&SCALE)),
            only(NORMAL_MAP, Key::Choice(&GREEN)),
            only(NORMAL_MAP, Key::Choice(&CHANNELS)),
            only(&["height-map"], Key::Number(&HEIGHT_AMPLITUDE)),
            only(MAPS, Key::Choice(&FILTER)),
            only(MAPS, Key::Choice(&WRAP)),
            only(MAPS, Key::Flag(&MIPMAPS)),
        ],
        ordered: &[],
    };
}

/// `[shading]`.
pub mod shading {
    use super::*;
    /// `shading.model`: the variant key of `[shading]` (required).
    pub const MODEL: Choice = Choice { name: "model", default: None, names: &["ads", "orange-book"] };
    /// `shading.color`: the surface colour C, RGB in [0, 1].
    pub const COLOR: Numbers = Numbers::new("color", &[0.7, 0.6, 0.18], NumRange::UNIT);
    /// `shading.renormalize`: renormalize the interpolated L and E per fragment (surface-local).
    pub const RENORMALIZE: Flag = Flag { name: "renormalize", default: false };
    /// `shading.specular_color`: the ads highlight colour C_spec, RGB in [0, 1].
    pub const SPECULAR_COLOR: Numbers = Numbers::new("specular_color", &[1.0; 3], NumRange::UNIT);
    /// `shading.ka`: the ads ambient coefficient.
    pub const KA: Number = Number::new("ka", 0.1, NumRange::UNIT);
    /// `shading.kd`: the ads diffuse coefficient.
    pub const KD: Number = Number::new("kd", 0.7, NumRange::UNIT);
    /// `shading.ks`: the ads specular coefficient.
    pub const KS: Number = Number::new("ks", 0.4, NumRange::UNIT);
    /// `shading.shininess`: the ads specular exponent.
    pub const SHININESS: Number = Number::new("shininess", 32.0, NumRange::PositiveUpTo(MAX_EXPONENT));
    /// `shading.specular_factor`: the Orange Book specular weight.
    pub const SPECULAR_FACTOR: Number =
        Number::new("specular_factor", 0.5, NumRange::Between(0.0, MAX_SPECULAR_FACTOR));
    /// `shading.specular_exponent`: the Orange Book specular exponent (1 in 3Dlabs' files, 6 in the printed book).
    pub const SPECULAR_EXPONENT: Number = Number::new("specular_exponent", 1.0, NumRange::PositiveUpTo(MAX_EXPONENT));
    /// A base colour PNG (sRGB), relative to the scene file: it multiplies `color`.
    pub const COLOR_IMAGE: Other =
        Other { name: "color_image", expects: "a PNG file path (relative to the scene file), as a string" };

    const ADS: &[&str] = &["ads"];
    const ORANGE_BOOK: &[&str] = &["orange-book"];
    /// The `[shading]` table.
    pub const TABLE: Table = Table {
        name: "shading",
        variant: Some(&MODEL),
        keys: &[
            always(Key::Choice(&MODEL)),
            always(Key::Numbers(&COLOR)),
            always(Key::Flag(&RENORMALIZE)),
            always(Key::Other(&COLOR_IMAGE)),
            only(ADS, Key::Numbers(&SPECULAR_COLOR)),
            only(ADS, Key::Number(&KA)),
            only(ADS, Key::Number(&KD)),
            only(ADS, Key::Number(&KS)),
            only(ADS, Key::Number(&SHININESS)),
            only(ORANGE_BOOK, Key::Number(&SPECULAR_FACTOR)),
            only(ORANGE_BOOK, Key::Number(&SPECULAR_EXPONENT)),
        ],
        ordered: &[],
    };
}

/// The keys of `tables` as a markdown table (key, where it applies, default,
/// allowed values), as the guide's key references print it: `docs/scenes.md` holds
/// the one of [`SCENE`], and a test keeps it equal to this.
pub fn markdown(tables: &[&Table]) -> String {
    use super::reader::{fmt_arr, fmt_f64};
    let mut out = String::from("| key | applies | default | allowed |\n|---|---|---|---|\n");
    for table in tables {
        for slot in table.keys {
            let name = slot.key.name();
            let key = if table.name.is_empty() { name.to_string() } else { format!("{}.{name}", table.name) };
            let applies = match (slot.only, table.variant) {
                (Some(only), Some(variant)) => {
                    let names: Vec<String> =
                        only.iter().map(|v| format!("`{variant_key} = \"{v}\"`", variant_key = variant.name)).collect();
                    names.join(", ")
                }
                _ => "always".to_string(),
            };
            let quoted = |names: &[&str]| names.iter().map(|n| format!("`\"{n}\"`")).collect::<Vec<_>>().join(", ");
            let (default, allowed) = match slot.key {
                Key::Number(k) => (
                    k.default.map_or("required".into(), |d| format!("`{}`", fmt_f64(d))),
                    format!("a number {}", k.range.rule()),
                ),
                Key::Numbers(k) => (
                    format!("`{}`", fmt_arr(k.default)),
                    format!(
                        "{} numbers{}, each {}",
                        k.default.len(),
                        if k.one_for_all { " (or one for all)" } else { "" },
                        k.range.rule()
                    ),
                ),
                Key::Integer(k) => (
                    k.default.map_or("required".into(), |d| format!("`{d}`")),
                    format!("a whole number in {}..={}", k.min, k.max),
                ),
                Key::Integers(k) => (
                    format!("`{:?}`", k.default),
                    k.parts.iter().map(|(n, lo, hi)| format!("{n} in {lo}..={hi}")).collect::<Vec<_>>().join(", "),
                ),
                Key::Choice(k) => (k.default.map_or("required".into(), |d| format!("`\"{d}\"`")), quoted(k.names)),
                Key::Flag(k) => (format!("`{}`", k.default), "`true`, `false`".into()),
                Key::Other(k) => ("see above".into(), k.expects.to_string()),
            };
            out.push_str(&format!("| `{key}` | {applies} | {default} | {allowed} |\n"));
        }
    }
    out
}

/// The scene table called `name` (`""`: the top level).
pub fn scene_table(name: &str) -> Option<&'static Table> {
    SCENE.into_iter().find(|t| t.name == name)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::{Scene, DEFAULT_SCENE_TOML};

    /// Every variant of every table, as `--set` assignments of its variant key.
    fn every_variant() -> Vec<(&'static Table, Option<&'static str>)> {
        let mut out = Vec::new();
        for table in SCENE {
            match table.variant {
                Some(choice) => out.extend(choice.names.iter().map(|&v| (table, Some(v)))),
                None => out.push((table, None)),
            }
        }
        out
    }

    /// The keys `Scene::to_toml` writes in `table`, in order.
    fn written_keys(toml: &str, table: &str) -> Vec<String> {
        let mut current = String::new();
        let mut keys = Vec::new();
        for line in toml.lines() {
            if let Some(name) = line.strip_prefix('[').and_then(|l| l.strip_suffix(']')) {
                current = name.to_owned();
            } else if let Some((key, _)) = line.split_once(" = ") {
                if current == table {
                    keys.push(key.to_owned());
                }
            }
        }
        keys
    }

    /// A one-texel grey PNG in a temporary folder, for the height-map variant.
    fn grey_png(dir: &std::path::Path) -> String {
        let path = dir.join("height.png");
        let mut bytes = Vec::new();
        let mut encoder = png::Encoder::new(&mut bytes, 1, 1);
        encoder.set_color(png::ColorType::Grayscale);
        encoder.write_header().unwrap().write_image_data(&[128]).unwrap();
        std::fs::write(&path, bytes).unwrap();
        path.display().to_string()
    }

    #[test]
    fn each_variant_parses_and_prints_exactly_the_keys_its_definition_lists() {
        // Parsing also checks (debug builds) that the reader took exactly these keys.
        let dir = tempfile::tempdir().unwrap();
        let height = grey_png(dir.path());
        let variants = every_variant();
        assert_eq!(variants.len(), 1 + 2 + 1 + 5 + 2 + 6 + 2, "top, camera, model, mesh, light, bump, shading");
        for (table, variant) in variants {
            let mut set: Vec<String> =
                variant.map(|v| format!("{}.{}={v}", table.name, table.variant.unwrap().name)).into_iter().collect();
            // The keys a variant requires, and the optional file keys, so that they print.
            set.extend(
                match variant {
                    Some("obj") => vec!["mesh.path=assets/plane/plane.obj".to_string()],
                    Some("gltf") => vec!["mesh.path=assets/plane/plane.glb".to_string()],
                    Some("normal-map") => vec!["bump.image=assets/plane/plane-normal.png".to_string()],
                    Some("height-map") => vec![format!("bump.image={height:?}")],
                    _ => vec![],
                }
                .into_iter()
                .chain((table.name == "shading").then(|| "shading.color_image=assets/plane/plane-normal.png".into())),
            );
            let scene = Scene::parse(DEFAULT_SCENE_TOML, "default", &set).unwrap_or_else(|e| panic!("{set:?}: {e}"));
            // A glTF file's scene and node are unset unless chosen (below).
            let expected: Vec<&str> = table
                .names_of(variant)
                .into_iter()
                .filter(|k| !(variant == Some("gltf") && ["scene", "node"].contains(k)))
                .collect();
            assert_eq!(written_keys(&scene.to_toml(), table.name), expected, "[{}] {variant:?}", table.name);
        }
        for (pick, written) in [("mesh.scene=0", "scene"), ("mesh.node=\"Plane\"", "node")] {
            let set = ["mesh.shape=gltf", "mesh.path=assets/plane/plane.glb", pick].map(String::from);
            let scene = Scene::parse(DEFAULT_SCENE_TOML, "default", &set).unwrap();
            let keys = written_keys(&scene.to_toml(), "mesh");
            assert_eq!(keys, ["shape", "path", written, "texcoord", "tangents"]);
        }
    }

    #[test]
    fn the_scene_keys_can_be_listed_with_their_types_defaults_and_ranges() {
        let all: usize = SCENE.iter().map(|t| t.names().len()).sum();
        assert_eq!(all, 4 + 8 + 3 + 13 + 2 + 15 + 11);
        assert_eq!(
            camera::TABLE.names_of(Some("orthographic")),
            ["projection", "left", "right", "bottom", "top", "near", "far"]
        );
        assert_eq!(camera::TABLE.names_of(Some("perspective")), ["projection", "fov_y_deg", "near", "far"]);
        // One name, two definitions: near may be 0 only for an orthographic camera.
        let near = |v| camera::TABLE.keys_of(Some(v)).find(|k| k.name() == "near").unwrap();
        assert_eq!(near("perspective"), Key::Number(&camera::NEAR_PERSPECTIVE));
        assert_eq!(near("orthographic"), Key::Number(&camera::NEAR_ORTHOGRAPHIC));
        assert!(!camera::NEAR_PERSPECTIVE.range.contains(0.0) && camera::NEAR_ORTHOGRAPHIC.range.contains(0.0));
        assert_eq!(bump::PERIOD.range, NumRange::Between(1e-4, 1e4));
        assert_eq!(bump::PERIOD.range.rule(), "in [1e-4, 10000]");
        assert_eq!((top::WIDTH.default, top::WIDTH.min, top::WIDTH.max), (Some(512), 1, 16384));
        assert_eq!(mesh::SHAPE.default, None, "required");
        assert_eq!(mesh::SPHERE_SEGMENTS.parts[1], ("pole_to_pole", 2, 4096));
        assert_eq!(mesh::TORUS_SEGMENTS.parts[1], ("around_tube", 3, 4096));
        assert_eq!((model::SCALE.one_for_all, model::TRANSLATE.one_for_all), (true, false), "scale = 2 is allowed");
        assert_eq!(
            shading::TABLE.names_of(Some("orange-book")),
            ["model", "color", "renormalize", "color_image", "specular_factor", "specular_exponent"]
        );
        assert_eq!(mesh::TABLE.names_of(Some("obj")), ["shape", "path", "tangents"]);
        assert_eq!(mesh::TABLE.names_of(Some("gltf")), ["shape", "path", "scene", "node", "texcoord", "tangents"]);
        assert_eq!(
            bump::TABLE.names_of(Some("normal-map")),
            ["pattern", "image", "scale", "green", "channels", "filter", "wrap", "mipmaps"]
        );
        assert_eq!(
            bump::TABLE.names_of(Some("height-map")),
            ["pattern", "image", "amplitude", "filter", "wrap", "mipmaps"]
        );
        // One name, two definitions: a height map's amplitude is in texel widths.
        let amplitude = |v| bump::TABLE.keys_of(Some(v)).find(|k| k.name() == "amplitude").unwrap();
        assert_eq!(amplitude("height-map"), Key::Number(&bump::HEIGHT_AMPLITUDE));
        assert_eq!((bump::HEIGHT_AMPLITUDE.default, bump::AMPLITUDE.default), (Some(1.0), Some(0.01)));
        assert_eq!(scene_table("mesh").unwrap().ordered, [("min", "max"), ("minor_radius", "major_radius")]);
        assert!(scene_table("lens").is_none());
    }
}
