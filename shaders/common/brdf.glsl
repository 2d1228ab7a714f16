// Metallic-roughness BRDF: GGX distribution, height-correlated Smith-GGX visibility,
// Schlick Fresnel; Lambert diffuse. The same model as glTF 2.0 and Blender's Principled BSDF.
const float PI = 3.14159265358979;

float d_ggx(float noh, float alpha) {
    float a2 = alpha * alpha;
    float f = noh * noh * (a2 - 1.0) + 1.0;
    return a2 / (PI * f * f);
}

float v_smith_ggx(float nov, float nol, float alpha) {
    float a2 = alpha * alpha;
    float gv = nol * sqrt(nov * nov * (1.0 - a2) + a2);
    float gl = nov * sqrt(nol * nol * (1.0 - a2) + a2);
    return 0.5 / max(gv + gl, 1e-6);
}

vec3 f_schlick(float voh, vec3 f0) {
    return f0 + (1.0 - f0) * pow(1.0 - voh, 5.0);
}

// The split-sum environment BRDF: (A, B) over (n.v, roughness) from a table that
// rastergen.render.brdf integrates (f0 A + B of the lobe's light), scaled by the light
// that bounces more than once between microfacets, 1 + f0 (1 / (A + B) - 1)
// (Fdez-Aguera 2019; Cycles' multiscatter GGX keeps it too).
uniform sampler2D u_env_brdf;

vec3 env_brdf(vec3 f0, float roughness, float nov) {
    vec2 size = vec2(textureSize(u_env_brdf, 0));
    vec2 at = (vec2(nov, roughness) * (size - 1.0) + 0.5) / size;  // texel centres at ends
    vec2 ab = texture(u_env_brdf, at).rg;
    return (f0 * ab.x + ab.y) * (1.0 + f0 * (1.0 / max(ab.x + ab.y, 1e-3) - 1.0));
}
