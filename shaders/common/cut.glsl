// Spall holes (SceneMesh.cut): a mesh whose damage texel is spall (2) or rebar (3)
// is not there, so the spall's relief mesh behind it shows. Every pass makes the same
// decision from the same interpolated UV and the same texel (nearest, texelFetch).
bool cut_here(usampler2D damage_map, vec2 uv) {
    ivec2 size = textureSize(damage_map, 0);
    ivec2 texel = clamp(ivec2(floor(uv * vec2(size))), ivec2(0), size - 1);
    uint d = texelFetch(damage_map, texel, 0).r;
    return d == 2u || d == 3u;
}
