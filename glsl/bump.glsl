// Bump normals in surface-local (s,t,h) coordinates, normalized: the procedural
// patterns, and a normal map's filtered texel decoded. The f64 mirrors, with the
// derivations and tests, are src/math/bump.rs and src/asset/normal_map.rs.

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
    float k = 2.0 * PI / Period;
    float nx = -Amplitude * k * sin(k * r - 2.0 * PI * Time);  // unrotated (nx, 0, 1)
    vec2 dir = d / r;                                          // (cos, sin)
    vec3 n = normalize(vec3(nx * dir.x, nx * dir.y, 1.0));
    return r < RADIAL_CENTER_EPSILON ? vec3(0.0, 0.0, 1.0) : n;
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

// A normal map: sample the encoded texel (filtered, trilinear with mipmaps), then
// decode it (decoding after filtering, as asset::normal_map::NormalEncoding::decode):
// x = 2r - 1, y = 2g - 1, z = 2b - 1 or, for a two-channel map, sqrt(max(0, 1 - x^2 - y^2))
// after the remap; x and y times MapScale; t = MapGreen * y (the project's t runs
// down the image, a green-up map's y up it); normalized, a zero vector giving (0, 0, 1).
vec3 mapNormal(vec2 st)
{
    vec3 c = texture(NormalMap, st).rgb;
    float x = 2.0 * c.r - 1.0, y = 2.0 * c.g - 1.0;
    float z = MapTwoChannel ? sqrt(max(0.0, 1.0 - x * x - y * y)) : 2.0 * c.b - 1.0;
    vec3 n = vec3(x * MapScale, MapGreen * y * MapScale, z);
    float len2 = dot(n, n);
    return len2 > 0.0 ? n * inversesqrt(len2) : vec3(0.0, 0.0, 1.0);
}

vec3 bumpNormal(vec2 st)
{
    if (BumpPattern == BUMP_NORMAL_MAP)    return mapNormal(st);
    if (BumpPattern == BUMP_RIPPLE_PLANAR) return ripplePlanar(st);
    if (BumpPattern == BUMP_RIPPLE_RADIAL) return rippleRadial(st);
    if (BumpPattern == BUMP_ORANGE_BOOK)   return orangeBookBumps(st);
    return vec3(0.0, 0.0, 1.0);
}
