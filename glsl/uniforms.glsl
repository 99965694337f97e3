// Per-frame uniforms and pipeline variants, shared by every shader.
// The Rust mirror is `Uniforms` in src/gpu/uniforms.rs (std140; keep in step).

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
};

// Variants are specialization constants, so each pipeline compiles only its own path.
const int BUMP_NONE = 0;
const int BUMP_RIPPLE_PLANAR = 1;
const int BUMP_RIPPLE_RADIAL = 2;
const int BUMP_ORANGE_BOOK = 3;
const int SHADING_ADS = 0;
const int SHADING_ORANGE_BOOK = 1;

layout(constant_id = 0) const int  BumpPattern = BUMP_NONE;
layout(constant_id = 1) const int  ShadingModel = SHADING_ADS;
layout(constant_id = 2) const bool DirectionalLight = false;
layout(constant_id = 3) const bool Renormalize = false;

// Unnormalized surface -> light vector at an eye-space position.
vec3 lightVector(vec3 ecPosition)
{
    return DirectionalLight ? LightPosition.xyz : LightPosition.xyz - ecPosition;
}
