// The two shading models. n: unit normal; L: surface -> light; V: surface -> viewer;
// all three in the same space (surface-local or eye); C: the surface colour
// (surfaceColor(st)). The f64 mirror is src/math/shading.rs.

// x^e for x >= 0. A whole-number exponent up to 127 (IntegerExponent, a
// specialization constant: the exponent itself, 0 for pow) is raised by squaring:
// the loop runs on the constant's bits, so the compiler unrolls it to the squarings
// and products that exponent needs (for 30, the products of x^2, x^4, x^8 and x^16
// in that order: four squarings and three products after 1 * x^2), where llvmpipe's
// pow is exp2(e * log2(x)), two polynomial approximations.
float specularPower(float x, float e)
{
    if (IntegerExponent == 0)
        return pow(x, e);
    float result = 1.0, square = x;
    for (int bit = 0; bit < 7; bit++)
    {
        if (((IntegerExponent >> bit) & 1) != 0)
            result *= square;
        square *= square;
    }
    return result;
}

vec3 shade(vec3 n, vec3 L, vec3 V, vec3 C)
{
    vec3 litColor;
    if (ShadingModel == SHADING_ORANGE_BOOK)
    {
        // 3Dlabs: EyeDir is eye -> surface, so it is -V here.
        litColor = C * max(dot(n, L), 0.0);
        float spec = specularPower(max(dot(-V, reflect(L, n)), 0.0), SpecularExponent);
        litColor += vec3(spec * SpecularFactor);
    }
    else
    {
        float nDotL = dot(n, L);
        litColor = Ka * C + Kd * max(nDotL, 0.0) * C;
        // V·reflect(−L, n) = 2(n·L)(n·V) − L·V, without building the reflected vector.
        float vDotR = 2.0 * nDotL * dot(n, V) - dot(L, V);
        // A select, not a branch: llvmpipe shades 8 pixels at once and would run
        // the branch under a mask anyway; adding +0 leaves the colour as it was.
        float spec = nDotL > 0.0 ? Ks * specularPower(max(vDotR, 0.0), Shininess) : 0.0;
        litColor += spec * SpecularColor.rgb;
    }
    return clamp(litColor, 0.0, 1.0);
}
