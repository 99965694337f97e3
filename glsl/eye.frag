#version 450
// Eye convention: the bump normal goes (s,t,h) -> eye through the matrix whose
// columns are B, T, N, per fragment, and is lit in eye space. B and N are the
// interpolated vertex frame, normalized, and T = h·cross(N, B) (as MikkTSpace
// rebuilds its bitangent per pixel); a mesh whose frame is the same at every vertex
// (a plane) passes it as a uniform instead (ConstantFrame), and when that frame is
// the identity (IdentityFrame) there is nothing to convert. A normal map's normal
// goes through the interpolated frame as it is, B and N unnormalized, T rebuilt
// from them: MikkTSpace's rule, which is how the baker made the map (the vertex
// shader normalized them per vertex). Lighting is two-sided: seen from behind, the
// frame is flipped, which negates the normal.
#extension GL_GOOGLE_include_directive : require
#include "uniforms.glsl"
#include "bump.glsl"
#include "lighting.glsl"

layout(location = 0) in vec3 ECPosition;
layout(location = 1) in vec4 SDirection;
layout(location = 2) in vec3 ECNormal;
layout(location = 3) in vec2 TexCoord;

layout(location = 0) out vec4 FragColor;

void main()
{
    bool mikk = BumpPattern == BUMP_NORMAL_MAP;
    vec3 N = ConstantFrame ? FrameN.xyz : (mikk ? ECNormal : normalize(ECNormal));
    vec3 B = ConstantFrame ? FrameS.xyz : (mikk ? SDirection.xyz : normalize(SDirection.xyz));
    float handedness = ConstantFrame ? FrameS.w : SDirection.w;
    vec3 bump = bumpNormal(TexCoord);
    // IdentityFrame (a ConstantFrame of x, y, z): the product would be bump itself.
    vec3 n = IdentityFrame ? bump : mat3(B, handedness * cross(N, B), N) * bump;
    if (!ConstantFrame)      // an exact frame is orthonormal: it keeps n unit length
        n = normalize(n);
    if (mikk && !ConstantFrame)
        N = normalize(N);      // the light's zero-distance fallback needs it unit
    if (!gl_FrontFacing)
        n = -n;
    vec3 L = unitLightVector(ECPosition, N);
    vec3 V = normalize(-ECPosition);
    FragColor = vec4(shade(n, L, V, surfaceColor(TexCoord)), 1.0);   // alpha: covered
}
