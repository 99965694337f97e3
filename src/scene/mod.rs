//! The scene: everything one frame needs, as plain data.
//!
//! A [`Scene`] is what a TOML scene file says (see `scenes/` and docs/scenes.md's key
//! table), after strict parsing and range checks ([`Scene::parse`]). It never touches
//! Vulkan: the GPU layer reads it, the CPU reference reads it, tests build it by hand.
//!
//! Coordinates: eye space has the viewer at the origin looking down −z, +x right,
//! +y up. The model transform maps model coordinates to eye coordinates as
//! `translate · Rz · Ry · Rx · scale` (scale first, then rotate about x, y, z, then
//! translate).

pub mod assets;
pub mod grid;
pub mod identity;
mod parse;
pub(crate) mod reader;
pub mod schema;
mod seams;
mod write;

pub use assets::{AssetPath, HeightMap, MeshFile, MeshFormat, NormalMap, Sampling};
pub use identity::{SceneIdentity, Sha256Digest};
pub use limits::MAX_TIME;
pub(crate) use parse::parse_scene_table;
pub use parse::{ExtraTables, SceneError, DEFAULT_SCENE_TOML};

/// The allowed ranges of scene values beyond their meaning (`period > 0`, …): every
/// number is bounded so that it, and what the shaders compute from it in f32,
/// keeps its precision. The key table of docs/scenes.md quotes them.
pub mod limits {
    /// Positions, translations, extents, centres: `|v| ≤ 1e6`.
    pub const MAX_COORD: f64 = 1e6;
    /// Radii and `|scale|`: at least 1e-6 (and at most `MAX_COORD`).
    pub const MIN_SIZE: f64 = 1e-6;
    /// Angles in degrees: `|v| ≤ 1e6`; the ripple angle is reduced modulo 360° in f64
    /// before it reaches the GPU.
    pub const MAX_ANGLE_DEG: f64 = 1e6;
    /// Animation time: `|t| ≤ 1e9`; reduced modulo 1 (one period of `2π·Time`) in f64.
    pub const MAX_TIME: f64 = 1e9;
    /// Ripple amplitude: `|A| ≤ 100`.
    pub const MAX_AMPLITUDE: f64 = 100.0;
    /// Ripple period: in `[1e-4, 1e4]`.
    pub const MIN_PERIOD: f64 = 1e-4;
    /// Ripple period: at most 1e4 (see [`MIN_PERIOD`]).
    pub const MAX_PERIOD: f64 = 1e4;
    /// Orange Book bump density: in `(0, 1e4]`.
    pub const MAX_DENSITY: f64 = 1e4;
    /// Perspective near plane: at least 1e-6; near and far at most 1e9.
    pub const MIN_NEAR: f64 = 1e-6;
    /// Near and far planes: at most 1e9 from the eye (see [`MIN_NEAR`]).
    pub const MAX_DEPTH: f64 = 1e9;
    /// Specular exponents: in `(0, 1e4]`.
    pub const MAX_EXPONENT: f64 = 1e4;
    /// Orange Book specular factor: in `[0, 100]`.
    pub const MAX_SPECULAR_FACTOR: f64 = 100.0;
}

use glam::{DMat4, DVec3};

/// Which quantity is converted between eye and surface-local coordinates.
///
/// See `docs/design.md`: `SurfaceLocal` converts L and E per vertex with the rows-B,T,N
/// matrix (the Orange Book); `Eye` converts the bump normal per fragment with the
/// columns-B,T,N matrix (the seed author's preference).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Convention {
    /// `surface-local`: L and E go to (s,t,h) per vertex, lit in surface-local space.
    SurfaceLocal,
    /// `eye`: the bump normal goes to eye space per fragment, lit in eye space.
    Eye,
}

impl Convention {
    /// Both conventions, surface-local first (the order `--convention both` renders).
    pub const ALL: [Convention; 2] = [Convention::SurfaceLocal, Convention::Eye];

    /// The scene-file spelling: `"surface-local"` or `"eye"`.
    pub fn name(self) -> &'static str {
        match self {
            Convention::SurfaceLocal => "surface-local",
            Convention::Eye => "eye",
        }
    }

    /// The convention spelled `s` as in a scene file; `None` for any other word.
    pub fn from_name(s: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|c| c.name() == s)
    }
}

impl std::fmt::Display for Convention {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// `[camera]`: projection from eye coordinates to the image.
#[derive(Clone, Debug, PartialEq)]
pub enum Projection {
    /// `left, right, bottom, top` are eye-space x/y extents of the view volume.
    Orthographic {
        /// Eye-space x of the view volume's left side.
        left: f64,
        /// Eye-space x of its right side (> `left`).
        right: f64,
        /// Eye-space y of its bottom side.
        bottom: f64,
        /// Eye-space y of its top side (> `bottom`).
        top: f64,
    },
    /// Vertical field of view; the aspect ratio is the image's width / height.
    Perspective {
        /// Vertical field of view in degrees, in (0, 180).
        fov_y_deg: f64,
    },
}

/// `[camera]`: the projection and its clip planes.
#[derive(Clone, Debug, PartialEq)]
pub struct Camera {
    /// `camera.projection` with its own keys.
    pub projection: Projection,
    /// Distance to the near clip plane (> 0 for perspective, ≥ 0 for orthographic).
    pub near: f64,
    /// Distance to the far clip plane (> near).
    pub far: f64,
}

/// `[model]`: model → eye transform.
#[derive(Clone, Debug, PartialEq)]
pub struct ModelTransform {
    /// Eye-space offset of the model's origin, applied last.
    pub translate: DVec3,
    /// Euler angles in degrees, applied about x, then y, then z.
    pub rotate_deg: DVec3,
    /// Per-axis scale (non-zero).
    pub scale: DVec3,
}

impl ModelTransform {
    /// `translate · Rz · Ry · Rx · scale`.
    pub fn matrix(&self) -> DMat4 {
        let r = self.rotate_deg * (std::f64::consts::PI / 180.0);
        DMat4::from_translation(self.translate)
            * DMat4::from_rotation_z(r.z)
            * DMat4::from_rotation_y(r.y)
            * DMat4::from_rotation_x(r.x)
            * DMat4::from_scale(self.scale)
    }
}

/// `[mesh]`: the surface and its tessellation. (s,t) parametrizations are documented
/// on each analytic surface in `crate::math::mesh`.
#[derive(Clone, Debug, PartialEq)]
pub enum MeshSpec {
    /// Model x,y in `[min, max]`, z = 0, `subdivisions` quads per side.
    Plane {
        /// The low corner's model (x, y); on the plane (s,t) = (x,y), so also its (s,t).
        min: [f64; 2],
        /// The high corner's model (x, y), each component > `min`'s.
        max: [f64; 2],
        /// Quads along each side, 1..=2048.
        subdivisions: u32,
    },
    /// `segments = [around, pole to pole]`.
    Sphere {
        /// Radius in model units, centred on the model origin.
        radius: f64,
        /// Quads `[around (3..=4096), pole to pole (2..=4096)]`.
        segments: [u32; 2],
    },
    /// Axis along model z; `segments = [around, around the tube]`.
    Torus {
        /// Distance from the axis to the tube's centre line, model units.
        major_radius: f64,
        /// The tube's radius (< `major_radius`).
        minor_radius: f64,
        /// Quads `[around the axis, around the tube]`, each 3..=4096.
        segments: [u32; 2],
    },
    /// A mesh file (OBJ or glTF): triangles with their own (s, t) and frame; no
    /// analytic surface behind it.
    File(MeshFile),
}

impl MeshSpec {
    /// The scene-file spelling of `mesh.shape`.
    pub fn shape(&self) -> &'static str {
        match self {
            MeshSpec::Plane { .. } => "plane",
            MeshSpec::Sphere { .. } => "sphere",
            MeshSpec::Torus { .. } => "torus",
            MeshSpec::File(file) => file.format.name(),
        }
    }
}

/// `[light]`, in eye coordinates.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Light {
    /// A point light at `position`; L = normalize(position − P).
    Point {
        /// Eye-space position of the light.
        position: DVec3,
    },
    /// A light at infinity in the direction `direction` (the scene key is `position`,
    /// as OpenGL's w = 0 light position); L = normalize(direction).
    Directional {
        /// Eye-space direction toward the light (non-zero, not necessarily unit).
        direction: DVec3,
    },
}

/// `[bump]`: the bump pattern, evaluated at the fragment's (s,t): procedural, or a
/// normal or height map sampled there.
#[derive(Clone, Debug, PartialEq)]
pub enum BumpPattern {
    /// A flat surface: height 0, normal (0, 0, 1).
    None,
    /// Planar ripple: wave travelling along (−sin Θ, cos Θ) in (s,t).
    RipplePlanar {
        /// A: peak height in units of s and t, in [−100, 100].
        amplitude: f64,
        /// P: wavelength in units of s and t, in [1e-4, 1e4].
        period: f64,
        /// Θ: the wave's direction in degrees, from +t toward −s.
        angle_deg: f64,
        /// Animation time: the wave advances one period per unit.
        time: f64,
    },
    /// Radial ripple about `center` in (s,t).
    RippleRadial {
        /// A: peak height in units of s and t, in [−100, 100].
        amplitude: f64,
        /// P: wavelength in units of s and t, in [1e-4, 1e4].
        period: f64,
        /// The rings' centre in (s,t).
        center: [f64; 2],
        /// Animation time: the rings advance one period per unit.
        time: f64,
    },
    /// The Orange Book procedural bumps: `density` bumps per unit of s and t, `size`
    /// the squared radius threshold in cell units (0 < size ≤ 0.5 covers a cell).
    OrangeBook {
        /// Bumps per unit of s and of t, in (0, 1e4].
        density: f64,
        /// The squared cell-unit radius of each bump, in (0, 0.5].
        size: f64,
    },
    /// A tangent-space normal map.
    NormalMap(NormalMap),
    /// A grey height map.
    HeightMap(HeightMap),
}

impl BumpPattern {
    /// The scene-file spelling.
    pub fn name(&self) -> &'static str {
        match self {
            BumpPattern::None => "none",
            BumpPattern::RipplePlanar { .. } => "ripple-planar",
            BumpPattern::RippleRadial { .. } => "ripple-radial",
            BumpPattern::OrangeBook { .. } => "orange-book",
            BumpPattern::NormalMap(_) => "normal-map",
            BumpPattern::HeightMap(_) => "height-map",
        }
    }

    /// The animation time of a ripple; `None` for patterns that do not move.
    pub fn time(&self) -> Option<f64> {
        match *self {
            BumpPattern::RipplePlanar { time, .. } | BumpPattern::RippleRadial { time, .. } => Some(time),
            _ => None,
        }
    }

    /// The same pattern at another animation time (patterns without time are unchanged).
    pub fn at_time(&self, t: f64) -> Self {
        match *self {
            BumpPattern::RipplePlanar { amplitude, period, angle_deg, .. } => {
                BumpPattern::RipplePlanar { amplitude, period, angle_deg, time: t }
            }
            BumpPattern::RippleRadial { amplitude, period, center, .. } => {
                BumpPattern::RippleRadial { amplitude, period, center, time: t }
            }
            ref other => other.clone(),
        }
    }
}

/// `[shading] model`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum ShadingModel {
    /// ka·C + kd·max(n·L,0)·C + ks·spec·C_spec (the seed author's usual model).
    Ads,
    /// C·max(n·L,0) + specular_factor·pow(max(Ê·reflect(L,n),0), exponent) (3Dlabs).
    OrangeBook,
}

impl ShadingModel {
    /// The scene-file spelling: `"ads"` or `"orange-book"`.
    pub fn name(self) -> &'static str {
        match self {
            ShadingModel::Ads => "ads",
            ShadingModel::OrangeBook => "orange-book",
        }
    }
}

/// `[shading]`: the model and all its coefficients (each model reads its own).
#[derive(Clone, Debug, PartialEq)]
pub struct Shading {
    /// Which formula lights the surface.
    pub model: ShadingModel,
    /// Surface colour C, each channel in 0..=1.
    pub color: DVec3,
    /// Specular colour C_spec (ads), each channel in 0..=1.
    pub specular_color: DVec3,
    /// ads ambient coefficient, in 0..=1.
    pub ka: f64,
    /// ads diffuse coefficient, in 0..=1.
    pub kd: f64,
    /// ads specular coefficient, in 0..=1.
    pub ks: f64,
    /// ads specular exponent (> 0).
    pub shininess: f64,
    /// orange-book specular factor (≥ 0).
    pub specular_factor: f64,
    /// orange-book specular exponent (> 0; 1 in 3Dlabs' files, 6 in the printed book).
    pub specular_exponent: f64,
    /// Renormalize the interpolated L and E per fragment in the surface-local
    /// convention. Off by default: the Orange Book does not.
    pub renormalize: bool,
    /// A base colour image (sRGB PNG) whose texel multiplies `color`. Without one, a
    /// glTF mesh's `baseColorTexture` is used, if its material has one.
    pub color_image: Option<AssetPath>,
}

/// One frame's full description.
#[derive(Clone, Debug, PartialEq)]
pub struct Scene {
    /// Image width in pixels (1 ..= device limit).
    pub width: u32,
    /// Image height in pixels (1 ..= device limit).
    pub height: u32,
    /// Which quantity goes between eye and surface-local space.
    pub convention: Convention,
    /// Clear colour, each channel in 0..=1.
    pub background: DVec3,
    /// `[camera]`: eye space → clip space.
    pub camera: Camera,
    /// `[model]`: model space → eye space.
    pub model: ModelTransform,
    /// `[mesh]`: the surface and its tessellation.
    pub mesh: MeshSpec,
    /// `[light]`: the one light, in eye space.
    pub light: Light,
    /// `[bump]`: the height field over (s,t).
    pub bump: BumpPattern,
    /// `[shading]`: the lighting model and its coefficients.
    pub shading: Shading,
    /// The folder the scene's file paths are relative to: the scene file's (for an
    /// inline scene, the file's that holds it). Re-reading the resolved scene
    /// ([`Scene::parse_relative`] with [`Scene::to_toml`]) from here finds the same
    /// files.
    pub base: std::path::PathBuf,
    /// Where each key was set (`file:line` or `--set key=…`), for errors found after
    /// parsing, such as an image size beyond a device's limit. Empty for scenes built
    /// in code.
    pub origins: std::collections::BTreeMap<String, String>,
}

impl Scene {
    /// The built-in default scene (`scenes/default.toml`): a radial ripple on a plane
    /// under a point light.
    pub fn default_scene() -> Scene {
        Scene::parse(DEFAULT_SCENE_TOML, "scenes/default.toml", &[]).expect("the built-in default scene parses")
    }

    /// Reads and parses a scene file; `overrides` are `key=value` strings as given to
    /// `--set` (dotted key paths, TOML values; a bare word is taken as a string).
    pub fn load(path: &std::path::Path, overrides: &[String]) -> Result<Scene, SceneError> {
        let text = read_file(path, "scene file")?;
        Scene::parse(&text, &path.display().to_string(), overrides)
    }

    /// Parses scene text; `origin` names the source in error messages.
    pub fn parse(text: &str, origin: &str, overrides: &[String]) -> Result<Scene, SceneError> {
        parse::parse_scene(text, origin, overrides)
    }

    /// Parses scene text whose file paths are relative to `base` (not to `origin`'s
    /// folder): how a resolved scene ([`Scene::to_toml`]) is read again, with
    /// overrides, where it came from.
    pub fn parse_relative(
        text: &str,
        origin: &str,
        base: &std::path::Path,
        overrides: &[String],
    ) -> Result<Scene, SceneError> {
        parse::parse_scene_relative(text, origin, base, overrides)
    }

    /// Parses scene text whose top level may also hold the tables named in `extra`
    /// (e.g. `&["regress"]`), which are returned whole for their own reader: their
    /// spans are those of `text`. Every other key is read as strictly as by
    /// [`Scene::parse`].
    pub fn parse_with_extra(
        text: &str,
        origin: &str,
        overrides: &[String],
        extra: &[&str],
    ) -> Result<(Scene, ExtraTables), SceneError> {
        parse::parse_scene_with_extra(text, origin, overrides, extra)
    }

    /// The files the scene names, in its order: the mesh file, the bump's image, the
    /// base colour image (each with the files it names in turn, see
    /// [`AssetPath::contents`]).
    pub fn files(&self) -> impl Iterator<Item = &AssetPath> {
        let mesh = match &self.mesh {
            MeshSpec::File(file) => Some(&file.path),
            _ => None,
        };
        let bump = match &self.bump {
            BumpPattern::NormalMap(map) => map.image.as_ref(),
            BumpPattern::HeightMap(map) => Some(&map.image),
            _ => None,
        };
        mesh.into_iter().chain(bump).chain(self.shading.color_image.as_ref())
    }

    /// Where `key` (dotted path) was set, if known.
    pub fn origin_of(&self, key: &str) -> Option<&str> {
        self.origins.get(key).map(String::as_str)
    }
}

/// The text of the `what` (`scene file`, `job file`) at `path`; the error says which
/// file could not be read and why, a folder given for a file included.
pub fn read_file(path: &std::path::Path, what: &str) -> Result<String, SceneError> {
    let io = |message: String| SceneError::Io { path: path.display().to_string(), message };
    if path.is_dir() {
        return Err(io(format!("a folder, not a {what}; give the .toml file")));
    }
    std::fs::read_to_string(path).map_err(|e| io(format!("cannot read the {what}: {e}")))
}
