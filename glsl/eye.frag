#version 450
// Eye convention: the bump normal goes (s,t,h) -> eye through the matrix whose
// columns are B, T, N, per fragment, and is lit in eye space. Lighting is
// two-sided: seen from behind, the frame is flipped, which negates the normal.
#extension GL_GOOGLE_include_directive : require
#include "uniforms.glsl"
#include "bump.glsl"
#include "lighting.glsl"

layout(location = 0) in vec3 ECPosition;
layout(location = 1) in vec3 SDirection;
layout(location = 2) in vec3 TDirection;
layout(location = 3) in vec3 ECNormal;
layout(location = 4) in vec2 TexCoord;

layout(location = 0) out vec4 FragColor;

void main()
{
    vec3 N = normalize(ECNormal);
    mat3 surfaceToEye = mat3(normalize(SDirection), normalize(TDirection), N);
    vec3 n = normalize(surfaceToEye * bumpNormal(TexCoord));
    if (!gl_FrontFacing)
        n = -n;
    vec3 L = normalize(lightVector(ECPosition, N));
    vec3 V = normalize(-ECPosition);
    FragColor = vec4(shade(n, L, V), 1.0);   // alpha: covered
}
