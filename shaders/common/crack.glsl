// Cracks as vector distance fields (rastergen.materials.cracks; crack_at is the numpy
// twin of crack_field): per texel the vector to the nearest point of a crack's centre
// line, in texels along +u and +v, stored in RG as round(o / range * CRACK_STEPS) +
// CRACK_ZERO, and in B the crack's width factor at that nearest point (its local half
// width over the sampled one) as round(factor * CRACK_WIDTH_STEPS). CORNER_SLACK,
// FOOT_SPREAD, CRACK_STEPS, CRACK_ZERO and CRACK_WIDTH_STEPS are #defines that the
// loader generates from rastergen.constants.
// The four texels around the point are fetched (level 0, no filtering) and
// interpolated bilinearly here, identically in the label and image passes.
uniform sampler2D u_crack_map;

// xy: offset (texels), z: width factor
vec3 crack_texel(ivec2 p, ivec2 size, float range) {
    vec3 b = floor(texelFetch(u_crack_map, clamp(p, ivec2(0), size - 1), 0).rgb * 255.0 + 0.5);
    return vec3((b.xy - CRACK_ZERO) / CRACK_STEPS * range, b.z / CRACK_WIDTH_STEPS);
}

// Points whose nearest texel lies farther than `reach` texels from a line are answered
// from that one fetch (vec4(0, 0, 1e6, 1e6)): the nearest texel is a corner of the
// cell, so with reach >= half width + CORNER_SLACK this changes no answer of
// crack_inside, and most pixels of a wall are that far from any crack.
// xy: offset (texels) from uv to the centre line, z: its length, w: the distance
// (texels) from the cell's nearest corner to a line, or a large value when the four
// corners' nearest points (their feet) are not on one line (spread over more than
// FOOT_SPREAD texels: the cell straddles the medial axis between two cracks). For a
// crack of local half width `half_width` (texels: the sampled half width crack.x times
// the interpolated width factor) the point is in it when z < half_width and
// w < half_width + CORNER_SLACK (crack_inside). `reach` must be at least
// crack.x * CRACK_WIDTH_MAX + CORNER_SLACK.
vec4 crack_field(vec2 uv, vec2 crack, float reach, out float half_width) {
    ivec2 size = textureSize(u_crack_map, 0);
    half_width = crack.x;
    if (length(crack_texel(ivec2(floor(uv * vec2(size))), size, crack.y).xy) > reach)
        return vec4(0.0, 0.0, 1e6, 1e6);
    vec2 st = uv * vec2(size) - 0.5;
    vec2 i0 = floor(st);
    vec2 f = st - i0;
    ivec2 p = ivec2(i0);
    vec3 t00 = crack_texel(p, size, crack.y);
    vec3 t10 = crack_texel(p + ivec2(1, 0), size, crack.y);
    vec3 t01 = crack_texel(p + ivec2(0, 1), size, crack.y);
    vec3 t11 = crack_texel(p + ivec2(1, 1), size, crack.y);
    vec2 o00 = t00.xy, o10 = t10.xy, o01 = t01.xy, o11 = t11.xy;
    vec2 o = mix(mix(o00, o10, f.x), mix(o01, o11, f.x), f.y);
    half_width = crack.x * mix(mix(t00.z, t10.z, f.x), mix(t01.z, t11.z, f.x), f.y);
    float d = length(o);
    float nearest = min(min(length(o00), length(o10)), min(length(o01), length(o11)));
    vec2 f00 = o00, f10 = o10 + vec2(1.0, 0.0), f01 = o01 + vec2(0.0, 1.0);
    vec2 f11 = o11 + vec2(1.0, 1.0);
    vec2 spread = max(max(f00, f10), max(f01, f11)) - min(min(f00, f10), min(f01, f11));
    return vec4(o, d, length(spread) < FOOT_SPREAD ? nearest : 1e6);
}

bool crack_inside(vec4 field, vec2 crack, float half_width) {
    return crack.x > 0.0 && field.z < half_width && field.w < half_width + CORNER_SLACK;
}

// The image pass's look of a crack (pbr.glsl): the opening, darker towards the centre
// line (albedo factor CRACK_ALBEDO on the line, CRACK_ALBEDO_RIM at the rim, quadratic
// between), and the chipped lips outside it (CRACK_LIP x the local half width x its
// width factor wide: chips where the crack opens wide; lighter by up to
// CRACK_LIP_LIGHT at the rim, fading outwards), each weighted by its share of a box
// filter across the line over the pixel's footprint `fw` (texels): RGB anti-aliased.
// A pixel the label pass calls crack (the test at its centre) keeps at least half the
// darkness of its centre's depth, so labelled pixels read dark at any footprint.
struct CrackLook {
    float albedo;  // factor of the base colour
    float rough;   // blend of the roughness towards 1
    float tilt;    // weight of the normal's tilt towards the line
    vec2 dir;      // unit vector towards the centre line (texels, +u, +v)
};

// the integral of the lip's weight 1 - (y - hw) / lip over [y0, y1] (texels from the line)
float crack_lip_share(float y0, float y1, float hw, float lip) {
    float a = max(y0, hw), b = min(y1, hw + lip);
    if (lip <= 0.0 || b <= a) return 0.0;
    return (b - a) * (1.0 - 0.5 * ((a - hw) + (b - hw)) / lip);
}

CrackLook crack_look(vec2 uv, vec2 crack, float fw) {
    CrackLook k = CrackLook(1.0, 0.0, 0.0, vec2(0.0));
    float widest = crack.x * CRACK_WIDTH_MAX * (1.0 + CRACK_LIP * CRACK_WIDTH_MAX);
    float hw;  // the local half width (texels)
    vec4 c = crack_field(uv, crack, widest + CORNER_SLACK + 0.5 * fw, hw);
    float lip = CRACK_LIP * hw * hw / crack.x;
    if (c.w >= hw + lip + CORNER_SLACK + 0.5 * fw || c.z - 0.5 * fw >= hw + lip) return k;
    float x0 = c.z - 0.5 * fw, x1 = c.z + 0.5 * fw;  // the footprint across the line
    float lo = max(x0, -hw), hi = min(x1, hw);
    float coverage = 0.0, dark = 0.0;
    if (hi > lo) {
        coverage = (hi - lo) / fw;
        dark = ((1.0 - CRACK_ALBEDO) * (hi - lo)
            - (CRACK_ALBEDO_RIM - CRACK_ALBEDO) * (hi * hi * hi - lo * lo * lo) / (3.0 * hw * hw)) / fw;
    }
    k.albedo = 1.0 - clamp(dark, 0.0, 1.0);
    if (crack_inside(c, crack, hw)) {
        float r = c.z / hw;
        k.albedo = min(k.albedo, 0.5 * (1.0 + mix(CRACK_ALBEDO, CRACK_ALBEDO_RIM, r * r)));
        coverage = max(coverage, 0.5);
    }
    // both lips: this side's over [x0, x1], the far side's mirrored
    float chip = (crack_lip_share(x0, x1, hw, lip) + crack_lip_share(-x1, -x0, hw, lip)) / fw;
    k.albedo *= 1.0 + CRACK_LIP_LIGHT * chip;
    k.rough = max(coverage, 0.5 * chip);
    k.tilt = max(coverage, chip);
    k.dir = c.z > 1e-4 ? c.xy / c.z : vec2(0.0);
    return k;
}
