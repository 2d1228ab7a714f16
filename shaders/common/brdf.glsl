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

// Karis' analytic fit of the split-sum environment BRDF (mobile approximation).
vec3 env_brdf(vec3 f0, float roughness, float nov) {
    const vec4 c0 = vec4(-1.0, -0.0275, -0.572, 0.022);
    const vec4 c1 = vec4(1.0, 0.0425, 1.04, -0.04);
    vec4 r = roughness * c0 + c1;
    float a004 = min(r.x * r.x, exp2(-9.28 * nov)) * r.x + r.y;
    vec2 ab = vec2(-1.04, 1.04) * a004 + r.zw;
    return f0 * ab.x + ab.y;
}
