#version 450
// Surface-local convention: the bump normal stays in (s,t,h) and is lit there with
// the interpolated LightDir and EyeDir, not renormalized (as the Orange Book does)
// unless the Renormalize variant is chosen. Lighting is two-sided: seen from
// behind, the frame is flipped, which negates L and E in (s,t,h).
#extension GL_GOOGLE_include_directive : require
#include "uniforms.glsl"
#include "bump.glsl"
#include "lighting.glsl"

layout(location = 0) in vec3 LightDir;
layout(location = 1) in vec3 EyeDir;
layout(location = 2) in vec2 TexCoord;

layout(location = 0) out vec4 FragColor;

void main()
{
    float side = gl_FrontFacing ? 1.0 : -1.0;
    vec3 L = side * (Renormalize ? normalize(LightDir) : LightDir);
    vec3 E = side * (Renormalize ? normalize(EyeDir) : EyeDir);
    FragColor = vec4(shade(bumpNormal(TexCoord), L, -E, surfaceColor(TexCoord)), 1.0);   // alpha: covered
}
