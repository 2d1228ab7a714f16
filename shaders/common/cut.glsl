// Damage labels ride in the alpha of the base colour map (the raster backend's
// upload layout): fetched at level 0 texel by texel, exact (8-bit unorm alpha is not
// sRGB-decoded). damage_at: the DAMAGE id of the texel under uv.
uint damage_at(sampler2D base_map, vec2 uv) {
    ivec2 size = textureSize(base_map, 0);
    ivec2 texel = clamp(ivec2(floor(uv * vec2(size))), ivec2(0), size - 1);
    return uint(texelFetch(base_map, texel, 0).a * 255.0 + 0.5);
}

// Spall holes (SceneMesh.cut): a mesh whose damage texel is spall or rebar is not
// there, so the spall's relief mesh behind it shows. Every pass makes the same
// decision from the same interpolated UV and the same texel (nearest, texelFetch).
bool cut_here(sampler2D base_map, vec2 uv) {
    uint d = damage_at(base_map, uv);
    return d == DAMAGE_SPALL || d == DAMAGE_REBAR;
}
