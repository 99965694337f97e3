// Procedural bump normals in surface-local (s,t,h) coordinates, normalized.
// The f64 mirror, with the derivations and tests, is src/bump.rs.

const float PI = 3.14159265358979;

// Planar ripple (mjb's notes): travels along (-sin A, cos A); h = -Amp cos(phi).
vec3 ripplePlanar(vec2 st)
{
    float k = 2.0 * PI / Period;
    float c = cos(Angle), s = sin(Angle);
    float phi = k * (-st.s * s + st.t * c) - 2.0 * PI * Time;
    float ny = -Amplitude * k * sin(phi);     // unrotated normal (0, ny, 1)
    return normalize(vec3(-ny * s, ny * c, 1.0));
}

// Radial ripple: R replaces the wave coordinate, the normal is rotated by the
// direction of (s,t) - Center without atan. At the cone point R = 0 the normal
// is defined as (0, 0, 1), the mean of the normals around it.
vec3 rippleRadial(vec2 st)
{
    vec2 d = st - Center;
    float r = length(d);
    if (r < RADIAL_CENTER_EPSILON)
        return vec3(0.0, 0.0, 1.0);
    float k = 2.0 * PI / Period;
    float nx = -Amplitude * k * sin(k * r - 2.0 * PI * Time);  // unrotated (nx, 0, 1)
    vec2 dir = d / r;                                          // (cos, sin)
    return normalize(vec3(nx * dir.x, nx * dir.y, 1.0));
}

// 3Dlabs' procedural bumps (Rost, OpenGL Shading Language, ch. 11).
vec3 orangeBookBumps(vec2 st)
{
    vec2 p = fract(BumpDensity * st) - vec2(0.5);
    float d = dot(p, p);
    float f = inversesqrt(d + 1.0);
    if (d >= BumpSize)
    {
        p = vec2(0.0);
        f = 1.0;
    }
    return vec3(p.x, p.y, 1.0) * f;
}

vec3 bumpNormal(vec2 st)
{
    if (BumpPattern == BUMP_RIPPLE_PLANAR) return ripplePlanar(st);
    if (BumpPattern == BUMP_RIPPLE_RADIAL) return rippleRadial(st);
    if (BumpPattern == BUMP_ORANGE_BOOK)   return orangeBookBumps(st);
    return vec3(0.0, 0.0, 1.0);
}
