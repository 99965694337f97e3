// The two shading models. n: unit normal; L: surface -> light; V: surface -> viewer;
// all three in the same space (surface-local or eye); C: the surface colour
// (surfaceColor(st)). The f64 mirror is src/math/shading.rs.

vec3 shade(vec3 n, vec3 L, vec3 V, vec3 C)
{
    vec3 litColor;
    if (ShadingModel == SHADING_ORANGE_BOOK)
    {
        // 3Dlabs: EyeDir is eye -> surface, so it is -V here.
        litColor = C * max(dot(n, L), 0.0);
        float spec = pow(max(dot(-V, reflect(L, n)), 0.0), SpecularExponent);
        litColor += vec3(spec * SpecularFactor);
    }
    else
    {
        float nDotL = dot(n, L);
        litColor = Ka * C + Kd * max(nDotL, 0.0) * C;
        // V·reflect(−L, n) = 2(n·L)(n·V) − L·V, without building the reflected vector.
        float vDotR = 2.0 * nDotL * dot(n, V) - dot(L, V);
        if (nDotL > 0.0)
            litColor += Ks * pow(max(vDotR, 0.0), Shininess) * SpecularColor.rgb;
    }
    return clamp(litColor, 0.0, 1.0);
}
