// The exact frame of the analytic surface behind the mesh at (s, t), in eye
// coordinates, for the error attribution's ExactFrame step (compare --ablate).
// The model-space frame mirrors math::mesh::Surface::frame (plane, sphere, torus;
// none of them depends on the radii), and it goes to eye space as
// vertex_frame.glsl carries a vertex's frame. Include after bump.glsl (PI).

void exactSurfaceFrame(vec2 st, out vec3 b, out vec3 t, out vec3 n)
{
    vec3 mb = vec3(1.0, 0.0, 0.0);  // plane: s along x, normal +z
    vec3 mn = vec3(0.0, 0.0, 1.0);
    if (SurfaceKind == SURFACE_SPHERE)
    {
        // Longitude 2*pi*s about the model y axis, latitude pi*(t - 1/2).
        float phi = 2.0 * PI * st.s, lambda = PI * (st.t - 0.5);
        mb = vec3(cos(phi), 0.0, -sin(phi));
        mn = vec3(cos(lambda) * sin(phi), sin(lambda), cos(lambda) * cos(phi));
    }
    else if (SurfaceKind == SURFACE_TORUS)
    {
        // 2*pi*s around the model z axis, 2*pi*t around the tube.
        float phi = 2.0 * PI * st.s, theta = 2.0 * PI * st.t;
        mb = vec3(-sin(phi), cos(phi), 0.0);
        mn = vec3(cos(theta) * cos(phi), cos(theta) * sin(phi), sin(theta));
    }
    n = normalize(mat3(NormalMatrix) * mn);
    b = normalize(mat3(MVMatrix) * mb);
    t = cross(n, b) * ModelViewHandedness;  // every surface is right-handed
}
