#version 450
// Eye convention (mjb's preference): pass the eye-space position, the direction of
// increasing s and the normal on; the fragment shader rebuilds T = h·cross(N, B)
// from the interpolated pair (as MikkTSpace does with its bitangent) and converts
// the bump normal to eye coordinates.
#extension GL_GOOGLE_include_directive : require
#include "uniforms.glsl"
#include "vertex_frame.glsl"

layout(location = 0) out vec3 ECPosition;
layout(location = 1) out vec4 SDirection;   // xyz: B; w: handedness of (B, T, N)
layout(location = 2) out vec3 ECNormal;     // N
layout(location = 3) out vec2 TexCoord;

void main()
{
    vec3 b, t, n;
    surfaceFrame(ECPosition, b, t, n);
    SDirection = vec4(b, MCTangent.w * ModelViewHandedness);
    ECNormal = n;
    TexCoord = MCTexCoord;
    gl_Position = MVPMatrix * vec4(MCVertex, 1.0);
}
