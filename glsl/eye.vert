#version 450
// Eye convention (mjb's preference): pass the eye-space frame and position on; the
// fragment shader converts the bump normal to eye coordinates.
#extension GL_GOOGLE_include_directive : require
#include "uniforms.glsl"
#include "vertex_frame.glsl"

layout(location = 0) out vec3 ECPosition;
layout(location = 1) out vec3 SDirection;   // B
layout(location = 2) out vec3 TDirection;   // T
layout(location = 3) out vec3 ECNormal;     // N
layout(location = 4) out vec2 TexCoord;

void main()
{
    surfaceFrame(ECPosition, SDirection, TDirection, ECNormal);
    TexCoord = MCTexCoord;
    gl_Position = MVPMatrix * vec4(MCVertex, 1.0);
}
