// Cracks as vector distance fields (rastergen.materials.cracks; crack_at is the numpy
// twin of crack_field): per texel the vector to the nearest point of a crack's centre
// line, in texels along +u and +v, stored in RG8 as round(o / range * CRACK_STEPS) +
// CRACK_ZERO. CORNER_SLACK, FOOT_SPREAD, CRACK_STEPS and CRACK_ZERO are #defines that the
// loader generates from rastergen.constants.
// The four texels around the point are fetched (level 0, no filtering) and
// interpolated bilinearly here, identically in the label and image passes.
uniform sampler2D u_crack_map;

vec2 crack_texel(ivec2 p, ivec2 size, float range) {
    vec2 b = floor(texelFetch(u_crack_map, clamp(p, ivec2(0), size - 1), 0).rg * 255.0 + 0.5);
    return (b - CRACK_ZERO) / CRACK_STEPS * range;
}

// Points whose nearest texel lies farther than `reach` texels from a line are answered
// from that one fetch (vec4(0, 0, 1e6, 1e6)): the nearest texel is a corner of the
// cell, so with reach >= half width + CORNER_SLACK this changes no answer of
// crack_inside, and most pixels of a wall are that far from any crack.
// xy: offset (texels) from uv to the centre line, z: its length, w: the distance
// (texels) from the cell's nearest corner to a line, or a large value when the four
// corners' nearest points (their feet) are not on one line (spread over more than
// FOOT_SPREAD texels: the cell straddles the medial axis between two cracks). For a
// crack of half width crack.x (texels) the point is in it when z < crack.x and
// w < crack.x + CORNER_SLACK (crack_inside).
vec4 crack_field(vec2 uv, vec2 crack, float reach) {
    ivec2 size = textureSize(u_crack_map, 0);
    if (length(crack_texel(ivec2(floor(uv * vec2(size))), size, crack.y)) > reach)
        return vec4(0.0, 0.0, 1e6, 1e6);
    vec2 st = uv * vec2(size) - 0.5;
    vec2 i0 = floor(st);
    vec2 f = st - i0;
    ivec2 p = ivec2(i0);
    vec2 o00 = crack_texel(p, size, crack.y);
    vec2 o10 = crack_texel(p + ivec2(1, 0), size, crack.y);
    vec2 o01 = crack_texel(p + ivec2(0, 1), size, crack.y);
    vec2 o11 = crack_texel(p + ivec2(1, 1), size, crack.y);
    vec2 o = mix(mix(o00, o10, f.x), mix(o01, o11, f.x), f.y);
    float d = length(o);
    float nearest = min(min(length(o00), length(o10)), min(length(o01), length(o11)));
    vec2 f00 = o00, f10 = o10 + vec2(1.0, 0.0), f01 = o01 + vec2(0.0, 1.0);
    vec2 f11 = o11 + vec2(1.0, 1.0);
    vec2 spread = max(max(f00, f10), max(f01, f11)) - min(min(f00, f10), min(f01, f11));
    return vec4(o, d, length(spread) < FOOT_SPREAD ? nearest : 1e6);
}

bool crack_inside(vec4 field, vec2 crack) {
    return crack.x > 0.0 && field.z < crack.x && field.w < crack.x + CORNER_SLACK;
}
