#version 450
// Error attribution (compare --ablate): the surface-local convention, the Orange
// Book's way of lighting in (s,t,h), with the light and eye vectors computed per
// fragment from the interpolated eye-space position and converted eye -> (s,t,h)
// there, through the matrix whose rows are B, T, N, then normalized.
//   step 2 (ExactFrame false): the interpolated vertex frame, B and N normalized and
//           T = h*cross(N, B), as glsl/eye.frag builds it;
//   step 3 (ExactFrame true):  the analytic surface's exact frame at the fragment's
//           (s, t) (surface_frame.glsl).
// What is left between step 3 and the exact answer is the facetted geometry: the
// flat triangle's position and (s, t) instead of the exact surface's.
// Lighting is two-sided: seen from behind, the frame is flipped, which negates L
// and E in (s,t,h).
#extension GL_GOOGLE_include_directive : require
#include "uniforms.glsl"
#include "bump.glsl"
#include "lighting.glsl"
#include "surface_frame.glsl"

layout(location = 0) in vec3 ECPosition;
layout(location = 1) in vec4 SDirection;
layout(location = 2) in vec3 ECNormal;
layout(location = 3) in vec2 TexCoord;

layout(location = 0) out vec4 FragColor;

void main()
{
    vec3 b, t, n;
    if (ExactFrame)
        exactSurfaceFrame(TexCoord, b, t, n);
    else
    {
        n = normalize(ECNormal);
        b = normalize(SDirection.xyz);
        t = SDirection.w * cross(n, b);
    }
    float side = gl_FrontFacing ? 1.0 : -1.0;

    vec3 v = lightVector(ECPosition, side * n);
    vec3 LightDir = normalize(vec3(dot(v, b), dot(v, t), dot(v, n)));

    v = ECPosition;                                   // eye -> surface, as in the Orange Book
    vec3 EyeDir = normalize(vec3(dot(v, b), dot(v, t), dot(v, n)));

    vec3 C = surfaceColor(TexCoord);
    FragColor = vec4(shade(bumpNormal(TexCoord), side * LightDir, -side * EyeDir, C), 1.0);   // alpha: covered
}
