// The constants Rust and GLSL share, in one place. `build.rs` includes this file
// and writes `interface.glsl` from `GLSL_INTS`, `GLSL_FLOATS` and `SPECIALIZATION`;
// every shader includes that header, so a code or an id cannot drift between the two.
// Keep this file to plain `pub const` items: build.rs `include!`s it as is.

// `BumpPattern` codes, one per `scene::BumpPattern` variant.
/// `BumpPattern` code of `pattern = "none"`: no bump.
pub const BUMP_NONE: u32 = 0;
/// `BumpPattern` code of `pattern = "ripple-planar"`.
pub const BUMP_RIPPLE_PLANAR: u32 = 1;
/// `BumpPattern` code of `pattern = "ripple-radial"`.
pub const BUMP_RIPPLE_RADIAL: u32 = 2;
/// `BumpPattern` code of `pattern = "orange-book"` (3Dlabs' procedural bumps).
pub const BUMP_ORANGE_BOOK: u32 = 3;
/// `BumpPattern` code of `pattern = "normal-map"`: a tangent-space normal map (a
/// height map is turned into one on the host).
pub const BUMP_NORMAL_MAP: u32 = 4;
/// `ShadingModel` code of `model = "ads"`.
pub const SHADING_ADS: u32 = 0;
/// `ShadingModel` code of `model = "orange-book"`.
pub const SHADING_ORANGE_BOOK: u32 = 1;
// `SurfaceKind` codes: the analytic surface whose exact frame the `ExactFrame`
// variant evaluates per fragment (`glsl/surface_frame.glsl`).
/// `SurfaceKind` code of the plane (its frame is the identity).
pub const SURFACE_PLANE: u32 = 0;
/// `SurfaceKind` code of the sphere (pole axis = model y).
pub const SURFACE_SPHERE: u32 = 1;
/// `SurfaceKind` code of the torus (axis = model z).
pub const SURFACE_TORUS: u32 = 2;

// Specialization constant ids (`layout(constant_id = …)`).
/// Specialization id of `BumpPattern`: which height field the fragment shader evaluates.
pub const SPEC_BUMP_PATTERN: u32 = 0;
/// Specialization id of `ShadingModel`: ads or the Orange Book's.
pub const SPEC_SHADING_MODEL: u32 = 1;
/// Specialization id of `DirectionalLight`: the light position's w is 0 (L is constant).
pub const SPEC_DIRECTIONAL_LIGHT: u32 = 2;
/// Specialization id of `Renormalize`: renormalize the interpolated L and E per fragment.
pub const SPEC_RENORMALIZE: u32 = 3;
/// Specialization id of `ConstantFrame`: the mesh's frame is the same at every vertex
/// (a plane), so the shaders take it from the uniforms.
pub const SPEC_CONSTANT_FRAME: u32 = 4;
/// Error attribution (`compare --ablate`): the per-fragment surface-local program
/// uses the surface's exact frame at the fragment's (s, t), not the interpolated one.
pub const SPEC_EXACT_FRAME: u32 = 5;
/// Which analytic surface that exact frame is evaluated on (`SURFACE_*`).
pub const SPEC_SURFACE_KIND: u32 = 6;
/// A two-channel normal map: z is rebuilt from x and y after the remap.
pub const SPEC_MAP_TWO_CHANNEL: u32 = 7;
/// A base colour texture multiplies the surface colour.
pub const SPEC_COLOR_IMAGE: u32 = 8;
/// The specular exponent of the shading model in use when it is a whole number from
/// 1 to [`MAX_INTEGER_EXPONENT`], else 0 (`pow`): the highlight is then raised by
/// squaring, the loop unrolled on the constant's bits (for 30, four squarings and
/// three products). One pipeline per exponent a run draws.
pub const SPEC_INTEGER_EXPONENT: u32 = 9;

/// Whether the eye convention's constant frame (`ConstantFrame`) is exactly the
/// identity in eye space (B = x, T = y, N = z: a plane under a model-view without
/// rotation): the bump normal then is the eye-space normal as it is, and the
/// fragment shader skips the 3×3 conversion, whose result would be the same
/// (x·1 + y·0 + z·0 = x; only the sign of a zero can differ).
pub const SPEC_IDENTITY_FRAME: u32 = 10;

/// The largest specular exponent raised by squaring: 7 bits, at most 6 squarings
/// and 7 products.
pub const MAX_INTEGER_EXPONENT: u32 = 127;

/// Below this (s,t) distance from the radial ripple's centre the normal is (0,0,1);
/// equals `math::bump::RADIAL_CENTER_EPSILON` (a test checks).
pub const RADIAL_CENTER_EPSILON: f64 = 1e-6;
/// Below this distance between a point light and the surface, L is the normal;
/// equals `math::shading::LIGHT_AT_SURFACE_EPSILON` (a test checks).
pub const LIGHT_AT_SURFACE_EPSILON: f64 = 1e-12;

/// Integer constants the shaders see, as `const int NAME = value;`.
pub const GLSL_INTS: &[(&str, u32)] = &[
    ("BUMP_NONE", BUMP_NONE),
    ("BUMP_RIPPLE_PLANAR", BUMP_RIPPLE_PLANAR),
    ("BUMP_RIPPLE_RADIAL", BUMP_RIPPLE_RADIAL),
    ("BUMP_ORANGE_BOOK", BUMP_ORANGE_BOOK),
    ("BUMP_NORMAL_MAP", BUMP_NORMAL_MAP),
    ("SHADING_ADS", SHADING_ADS),
    ("SHADING_ORANGE_BOOK", SHADING_ORANGE_BOOK),
    ("SURFACE_PLANE", SURFACE_PLANE),
    ("SURFACE_SPHERE", SURFACE_SPHERE),
    ("SURFACE_TORUS", SURFACE_TORUS),
];

/// Float constants the shaders see, as `const float NAME = value;`.
pub const GLSL_FLOATS: &[(&str, f64)] =
    &[("RADIAL_CENTER_EPSILON", RADIAL_CENTER_EPSILON), ("LIGHT_AT_SURFACE_EPSILON", LIGHT_AT_SURFACE_EPSILON)];

/// Specialization constants: (constant_id, GLSL type, name, default), declared as
/// `layout(constant_id = id) const type name = default;`.
pub const SPECIALIZATION: &[(u32, &str, &str, &str)] = &[
    (SPEC_BUMP_PATTERN, "int", "BumpPattern", "BUMP_NONE"),
    (SPEC_SHADING_MODEL, "int", "ShadingModel", "SHADING_ADS"),
    (SPEC_DIRECTIONAL_LIGHT, "bool", "DirectionalLight", "false"),
    (SPEC_RENORMALIZE, "bool", "Renormalize", "false"),
    (SPEC_CONSTANT_FRAME, "bool", "ConstantFrame", "false"),
    (SPEC_EXACT_FRAME, "bool", "ExactFrame", "false"),
    (SPEC_SURFACE_KIND, "int", "SurfaceKind", "SURFACE_PLANE"),
    (SPEC_MAP_TWO_CHANNEL, "bool", "MapTwoChannel", "false"),
    (SPEC_COLOR_IMAGE, "bool", "ColorImage", "false"),
    (SPEC_INTEGER_EXPONENT, "int", "IntegerExponent", "0"),
    (SPEC_IDENTITY_FRAME, "bool", "IdentityFrame", "false"),
];
