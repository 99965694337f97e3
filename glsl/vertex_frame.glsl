// The vertex inputs and the surface frame in eye coordinates, shared by both
// conventions so they differ only in what they convert.
//   B: direction of increasing s (Orange Book t, glTF tangent)
//   T: direction of increasing t (Orange Book b, glTF bitangent) = handedness * N x B
//   N: the normal
// The tangent is a surface direction, so it goes through MVMatrix; the normal goes
// through NormalMatrix (the Orange Book sends both through gl_NormalMatrix, which
// agrees for rotations and uniform scale). A mirroring model-view matrix flips
// the orientation of cross(N, B), so the handedness is multiplied by its sign.

layout(location = 0) in vec3 MCVertex;
layout(location = 1) in vec3 MCNormal;
layout(location = 2) in vec4 MCTangent;   // xyz = B in model coords, w = handedness
layout(location = 3) in vec2 MCTexCoord;  // (s, t)

void surfaceFrame(out vec3 ecPosition, out vec3 b, out vec3 t, out vec3 n)
{
    ecPosition = vec3(MVMatrix * vec4(MCVertex, 1.0));
    n = normalize(mat3(NormalMatrix) * MCNormal);
    b = normalize(mat3(MVMatrix) * MCTangent.xyz);
    t = cross(n, b) * (MCTangent.w * ModelViewHandedness);
}
