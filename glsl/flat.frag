#version 450
#extension GL_GOOGLE_include_directive : require
#include "uniforms.glsl"

layout(location = 0) out vec4 FragColor;

void main()
{
    FragColor = vec4(SurfaceColor.rgb, 1.0);
}
