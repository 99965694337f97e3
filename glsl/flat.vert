#version 450
// The benchmark floor: same mesh and transform, no frame, no bump, no lighting.
#extension GL_GOOGLE_include_directive : require
#include "uniforms.glsl"

layout(location = 0) in vec3 MCVertex;

void main()
{
    gl_Position = MVPMatrix * vec4(MCVertex, 1.0);
}
