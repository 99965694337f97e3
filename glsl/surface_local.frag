#version 450
// Surface-local convention: the bump normal stays in (s,t,h) and is lit there with
// the interpolated LightDir and EyeDir, not renormalized (as the Orange Book does)
// unless the Renormalize variant is chosen.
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
    vec3 L = Renormalize ? normalize(LightDir) : LightDir;
    vec3 E = Renormalize ? normalize(EyeDir) : EyeDir;
    FragColor = vec4(shade(bumpNormal(TexCoord), L, -E), 1.0);
}
