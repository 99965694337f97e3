// Per-frame uniforms and pipeline variants, shared by every shader.
// The Rust mirror is `Uniforms` in src/render/uniforms.rs (std140; a test checks
// the offsets against the compiled SPIR-V).

layout(std140, set = 0, binding = 0) uniform Uniforms {
    mat4  MVMatrix;          // model -> eye
    mat4  MVPMatrix;         // model -> clip (y flipped: eye +y is image row 0)
    mat4  NormalMatrix;      // inverse transpose of MVMatrix's 3x3, in a mat4
    vec4  LightPosition;     // eye coords; a directional light's direction toward it
    vec4  SurfaceColor;
    vec4  SpecularColor;
    float Ka, Kd, Ks, Shininess;            // ads
    float SpecularFactor, SpecularExponent; // orange-book
    float BumpDensity, BumpSize;            // orange-book bumps
    float Amplitude, Period, Angle, Time;   // ripples (Angle in radians)
    vec2  Center;                           // radial ripple centre in (s,t)
    float ModelViewHandedness;              // sign(det(MVMatrix)): -1 for a mirroring transform
    vec4  FrameS;                           // ConstantFrame: eye-space B; w = handedness of (B, T, N)
    vec4  FrameN;                           // ConstantFrame: eye-space N
    float MapScale;                         // normal map: x and y times this
    float MapGreen;                         // normal map: t = MapGreen * y (-1: green up, +1: down)
};


// The pattern and model codes and the specialization constants (variants, so each
// pipeline compiles only its own path) come from src/render/interface.rs.
#include "interface.glsl"

// Set 1, the material: a normal map (encoded texels, RGBA f32) and a base colour
// (linear RGB). Frames without them bind 1x1 stand-ins.
layout(set = 1, binding = 0) uniform sampler2D NormalMap;
layout(set = 1, binding = 1) uniform sampler2D ColorMap;

// The surface colour C at (s, t): the base colour texture times SurfaceColor, or
// SurfaceColor alone.
vec3 surfaceColor(vec2 st)
{
    return ColorImage ? SurfaceColor.rgb * texture(ColorMap, st).rgb : SurfaceColor.rgb;
}

// Unnormalized surface -> light vector at an eye-space position with front normal
// `normal`. A point light on the surface itself has no direction; it gets the
// limit from above the surface, the normal (src/math/shading.rs has the f64 twin).
vec3 lightVector(vec3 ecPosition, vec3 normal)
{
    if (DirectionalLight)
        return LightPosition.xyz;
    vec3 v = LightPosition.xyz - ecPosition;
    return dot(v, v) < LIGHT_AT_SURFACE_EPSILON * LIGHT_AT_SURFACE_EPSILON ? normal : v;
}

// The same, normalized; `normal` must be unit length. One dot product serves the
// zero-distance test and the normalization.
vec3 unitLightVector(vec3 ecPosition, vec3 normal)
{
    if (DirectionalLight)
        return normalize(LightPosition.xyz);
    vec3 v = LightPosition.xyz - ecPosition;
    float d2 = dot(v, v);
    return d2 < LIGHT_AT_SURFACE_EPSILON * LIGHT_AT_SURFACE_EPSILON ? normal : v * inversesqrt(d2);
}
