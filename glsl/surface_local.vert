#version 450
// Surface-local convention (the Orange Book): per vertex, the light and eye vectors
// go eye -> (s,t,h) through the matrix whose rows are B, T, N, and are normalized.
#extension GL_GOOGLE_include_directive : require
#include "uniforms.glsl"
#include "vertex_frame.glsl"

layout(location = 0) out vec3 LightDir;
layout(location = 1) out vec3 EyeDir;     // eye -> surface, as in the Orange Book
layout(location = 2) out vec2 TexCoord;

void main()
{
    vec3 ecPosition, b, t, n;
    surfaceFrame(ecPosition, b, t, n);

    vec3 v = lightVector(ecPosition, n);
    LightDir = normalize(vec3(dot(v, b), dot(v, t), dot(v, n)));

    v = ecPosition;
    EyeDir = normalize(vec3(dot(v, b), dot(v, t), dot(v, n)));

    TexCoord = MCTexCoord;
    gl_Position = MVPMatrix * vec4(MCVertex, 1.0);
}
