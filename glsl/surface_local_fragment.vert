#version 450
// Error attribution (compare --ablate), steps 2 and 3: the surface-local convention
// with L and E built per fragment instead of per vertex. The vertex shader passes
// on what the fragment shader builds them from: the eye-space position, the frame
// (B with its handedness, and N) and (s, t).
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
