// Damage labels ride in the alpha of the base colour map (the raster backend's
// upload layout, rastergen.render.upload.damage_alpha): per texel the DAMAGE id in the
// low SPALL_ID_BITS bits and, above them, the spalls' signed distance field (stored
// SPALL_ZERO + d * SPALL_STEPS, d in texels, positive inside). The GL gets that alpha as
// a texture of its own, one-level R8UI (rastergen.render.context.damage_texture), fetched
// texel by texel as integers: exact. SPALL_* are #defines that the loader generates
// from rastergen.constants.
uint alpha_at(usampler2D damage, ivec2 texel, ivec2 size) {
    return texelFetch(damage, clamp(texel, ivec2(0), size - 1), 0).r;
}

// damage_at: the DAMAGE id of the texel under uv (nearest).
uint damage_at(usampler2D damage, vec2 uv) {
    ivec2 size = textureSize(damage, 0);
    uint a = alpha_at(damage, ivec2(floor(uv * vec2(size))), size);
    return a & ((1u << SPALL_ID_BITS) - 1u);
}

// Spall holes (SceneMesh.cut): a mesh is not there where the spall field, interpolated
// bilinearly between the four texel centres around uv (fetched, not filtered: the same
// arithmetic in every pass), exceeds SPALL_ZERO: the outline runs below a texel, and at a
// texel centre the hole is the texel's label (spall or rebar). The spall's relief mesh
// behind shows through. Every pass makes the same decision from the same interpolated UV.
bool cut_here(usampler2D damage, vec2 uv) {
    ivec2 size = textureSize(damage, 0);
    vec2 st = uv * vec2(size) - 0.5;
    vec2 i0 = floor(st);
    vec2 f = st - i0;
    ivec2 p = ivec2(i0);
    float q00 = float(alpha_at(damage, p, size) >> SPALL_ID_BITS);
    float q10 = float(alpha_at(damage, p + ivec2(1, 0), size) >> SPALL_ID_BITS);
    float q01 = float(alpha_at(damage, p + ivec2(0, 1), size) >> SPALL_ID_BITS);
    float q11 = float(alpha_at(damage, p + ivec2(1, 1), size) >> SPALL_ID_BITS);
    return mix(mix(q00, q10, f.x), mix(q01, q11, f.x), f.y) > SPALL_ZERO;
}
