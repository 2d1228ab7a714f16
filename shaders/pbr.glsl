#version 330 core
// Image pass: metallic-roughness PBR with normal mapping, a sun with a filtered shadow
// map, and ambient light from the analytic sky (SH irradiance + environment BRDF).
//
// Compiled in variants (defines set by the renderer per material): BASE_MAP and
// SURFACE_MAP (textures; NORMAL_MAP: the surface map carries normals), GLOSSY
// (roughness < GLOSSY_BELOW: reflect the sky itself), SHADOW, AO and GROUND_AO (baked
// ambient occlusion over the page UVs, or over the ground by world x, y; AO_ATLAS: the AO
// map of a mesh off the pages, over its atlas UVs), CUT (spall and rebar
// texels are holes, as in the label pass) and CRACK (cracks from a distance field,
// drawn with their coverage of the pixel) and WINDOW (panes: the room behind them and
// the block reflected in them, common/window.glsl). SOFT_SHADOW: the shadow map filtered
// over 3x3 texels (close views). On llvmpipe both sides of a branch cost
// time, so features are compiled in or out rather than switched by uniforms.
// GLOSSY_BELOW, CRACK_TILT (and crack.glsl's constants) are #defines that the loader
// generates from rastergen.constants. CAPTURE: the environment map of the windows
// (rastergen.render.windows), drawn without the inspected building.

#if defined(VERTEX_SHADER)
#include "common/camera.glsl"
uniform mat4 u_light;       // world -> the sun's shadow map over every caster
uniform mat4 u_light_fine;  // world -> the sun's shadow map over the building alone
in vec3 in_position;
in vec3 in_normal;
in vec2 in_uv;
in vec4 in_tangent;
in vec2 in_crack;
#if defined(WINDOW)
in uvec4 in_ids;   // component class, instance id, damage state, scene class
in vec4 in_room;   // the pane's point in its room (metres) and the room's size
in vec2 in_room_cell;  // the room's depth (metres) and its cell id
out vec4 v_room;
flat out vec2 v_room_cell;
flat out uint v_pane;
#endif
#if defined(CAPTURE)
in uvec4 in_ids;
flat out uint v_scene;
#endif
#if defined(AO_ATLAS)
in vec2 in_ao_uv;
out vec2 v_ao_uv;
#endif
out vec3 v_world;
flat out vec2 v_crack;
out vec3 v_normal;
out vec2 v_uv;
out vec4 v_tangent;
out vec4 v_light;
out vec4 v_light_fine;
#if defined(AO) || defined(GROUND_AO)
#include "common/sh.glsl"
// the sky's low band alone, then (10th) the radiance below the horizon, the same in
// every direction (core.sky.ground_radiance; the fragment stage reads it)
uniform vec3 u_sh_low[12];
uniform vec3 u_sh_low_sun[9];  // the sky around the sun in the low band
// the low band's irradiance / pi at the vertex's normal (rgb) and the share of it that
// the sky around the sun gives (a): it varies slowly with the normal, and the faces it
// matters on are flat, so the vertices' geometric normal stands for the normal map's
out vec4 v_low;
#endif
invariant gl_Position;

void main() {
    v_world = in_position;
    v_normal = in_normal;
    v_uv = in_uv;
    v_tangent = in_tangent;
    v_crack = in_crack;
#if defined(CAPTURE)
    v_scene = in_ids.w;
#endif
#if defined(AO_ATLAS)
    v_ao_uv = in_ao_uv;
#endif
#if defined(WINDOW)
    v_room = in_room;
    v_room_cell = in_room_cell;
    v_pane = in_ids.y;
#endif
    v_light = u_light * vec4(in_position, 1.0);
    v_light_fine = u_light_fine * vec4(in_position, 1.0);
#if defined(AO) || defined(GROUND_AO)
    vec3 nv = normalize(in_normal);
    vec3 low[9];
    for (int i = 0; i < 9; ++i) low[i] = u_sh_low[i];
    vec3 lit = max(sh_eval(low, nv), vec3(0.0));
    vec3 luma = vec3(0.2126, 0.7152, 0.0722);
    float around = max(dot(sh_eval(u_sh_low_sun, nv), luma), 0.0);
    float share = clamp(around / max(dot(lit, luma), 1e-6), 0.0, 1.0);
    v_low = vec4(lit * 0.318309886, share);  // lit / pi
#endif
    gl_Position = u_proj * (u_view * vec4(in_position, 1.0));
}
#endif

#if defined(FRAGMENT_SHADER)
#include "common/brdf.glsl"
#include "common/sh.glsl"
#include "common/sky.glsl"
#include "common/tonemap.glsl"
#if defined(CUT)
#include "common/cut.glsl"
uniform usampler2D u_damage;  // the damage labels: the base map's alpha (common/cut.glsl)
#endif
#if defined(CRACK)
#include "common/crack.glsl"
#endif
#if defined(WINDOW)
#include "common/window.glsl"
in vec4 v_room;
flat in vec2 v_room_cell;
flat in uint v_pane;
#endif
#if defined(AO_ATLAS)
in vec2 v_ao_uv;
#endif
#if defined(CAPTURE)
flat in uint v_scene;
uniform uint u_skip_scene;  // the environment map leaves out the inspected building
uniform uint u_ground_classes;  // bit k: scene class k is ground
#endif
uniform vec4 u_base_color;  // linear RGBA factor
uniform float u_roughness;
uniform float u_metallic;
uniform sampler2D u_base_map;    // sRGB texture: sampled as linear
uniform float u_anisotropy;      // the most trilinear taps along a footprint's long axis
// RG: tangent-space normal x, y (glTF convention; z rebuilt), B: roughness, A: metallic
uniform sampler2D u_surface_map;
uniform vec3 u_eye;
// every caster, framing them all (left half) and framing the building (right half)
uniform sampler2DShadow u_shadow;
uniform float u_shadow_texel;       // the depth bias per unit of slope of the left half
uniform float u_shadow_fine_texel;  // of the right half
#if defined(AO) || defined(GROUND_AO)
// RGBA: ambient occlusion, sky visibility, the visibility of the sky's low band (up to
// SKY_LOW_Z) and of the sky above it (baked: rastergen.render.bake)
uniform sampler2D u_ao;
// (the vertex stage's) 10th: the radiance below the horizon, the one the SH hold; 11th
// and 12th: its parts, the sun's light on the ground and open ground's light of the sky
uniform vec3 u_sh_low[12];
in vec4 v_low;
#endif
#if defined(GROUND_SKY)
// the ground's AO map (R: the open share of its sky) by world x, y: how much sky the
// ground a surface sees below its horizon itself sees
uniform sampler2D u_ground_map;
uniform float u_ground_z;  // the ground's height
#endif
#if defined(BOUNCE)
// the mean radiance of what stands around the building, as an ambient cube (+x, -x,
// +y, -y, +z, -z; rastergen.render.windows.block_light)
uniform vec3 u_block[6];
vec3 cube(vec3 c[6], vec3 n) {
    vec3 n2 = n * n;
    return n2.x * (n.x >= 0.0 ? c[0] : c[1]) + n2.y * (n.y >= 0.0 ? c[2] : c[3])
        + n2.z * (n.z >= 0.0 ? c[4] : c[5]);
}
#endif
#if defined(GROUND_AO) || defined(GROUND_SKY)
uniform vec4 u_ground_rect;  // the ground map's world rectangle: x0, y0, x1, y1
#endif
in vec3 v_world;
in vec3 v_normal;
in vec2 v_uv;
in vec4 v_tangent;
in vec4 v_light;
in vec4 v_light_fine;
flat in vec2 v_crack;
out vec4 out_color;

// The base map filtered anisotropically: up to u_anisotropy trilinear taps spaced along
// the long axis of the pixel's footprint in the map, each at the mip level of the
// footprint's length over the taps (the level of the short axis where they suffice), as
// GL's anisotropic filter is specified; one tap, GL's trilinear filter, where the
// footprint is round. llvmpipe's own anisotropic filter (an elliptical weighted average
// over nearest texels of one level) costs its ellipse's box on every pixel, the round
// ones too: on walls seen square-on, most of a frame, this costs one trilinear tap, and
// a block of pixels that all need one tap skips the loop's second
// (docs/benchmarks.md)
#if defined(BASE_MAP)
vec4 base_map(vec2 uv) {
    vec2 size = vec2(textureSize(u_base_map, 0));
    vec2 dx = dFdx(uv), dy = dFdy(uv);
    float lx = dot(dx * size, dx * size), ly = dot(dy * size, dy * size);
    float major = sqrt(max(lx, ly)), minor = sqrt(min(lx, ly));
    float taps = clamp(floor(major / max(minor, 1e-6) + 0.5), 1.0, u_anisotropy);
    float lod = log2(max(major / taps, 1e-6));
    vec2 step = (lx > ly ? dx : dy) / taps;
    vec4 sum = textureLod(u_base_map, uv - 0.5 * (taps - 1.0) * step, lod);
    for (float i = 1.0; i < taps; i += 1.0)
        sum += textureLod(u_base_map, uv + (i - 0.5 * (taps - 1.0)) * step, lod);
    return sum / taps;
}
#endif

// Jimenez et al. 2016: the occlusion a surface of this albedo sees once light bounces
// between it and its occluders (a fit to path-traced references)
vec3 multi_bounce(float ao, vec3 albedo) {
    vec3 a = 2.0404 * albedo - 0.3324;
    vec3 b = -4.7951 * albedo + 0.6417;
    vec3 c = 2.7552 * albedo + 0.6903;
    return max(vec3(ao), ((ao * a + b) * ao + c) * ao);
}

float sun_visibility(float nol) {
#if !defined(SHADOW)
    return 1.0;
#else
    // two cascades side by side in one map (rastergen.render.raster._Shadow): the
    // building's own (about 1 cm texels on a small building: spall rims shade their
    // cavities) where it reaches, the whole block's elsewhere; one set of taps at the
    // one that applies
    vec3 f = v_light_fine.xyz / v_light_fine.w * 0.5 + 0.5;
    vec3 p = v_light.xyz / v_light.w * 0.5 + 0.5;
    bool in_fine = all(greaterThan(f.xy, vec2(0.002))) && all(lessThan(f.xy, vec2(0.998)));
    if (!in_fine && (p.x < 0.0 || p.x > 1.0 || p.y < 0.0 || p.y > 1.0)) return 1.0;
    vec2 texel = 1.0 / vec2(textureSize(u_shadow, 0));  // of the atlas (2 maps wide)
    // the block's taps stay a texel inside its half (none reads the building's map)
    vec2 at = in_fine ? vec2(0.5 + 0.5 * f.x, f.y)
                      : vec2(min(0.5 * p.x, 0.5 - 2.0 * texel.x), clamp(p.y, texel.y, 1.0 - texel.y));
    float z = in_fine ? f.z : p.z;
    float per_slope = in_fine ? u_shadow_fine_texel : u_shadow_texel;
    float bias = per_slope * (1.0 + 2.0 * sqrt(1.0 - nol * nol) / max(nol, 0.1));
    float ref = min(z, 1.0) - bias;
#if defined(SOFT_SHADOW)
    // four bilinear taps half a texel apart: a 3x3-texel filter, no stair steps at
    // close range
    vec2 h = 0.5 * texel;
    return 0.25 * (texture(u_shadow, vec3(at + vec2(-h.x, -h.y), ref))
        + texture(u_shadow, vec3(at + vec2(h.x, -h.y), ref))
        + texture(u_shadow, vec3(at + vec2(-h.x, h.y), ref))
        + texture(u_shadow, vec3(at + vec2(h.x, h.y), ref)));
#else
    // one bilinear comparison tap: the hardware's 2x2 percentage-closer filter
    return texture(u_shadow, vec3(at, ref));
#endif
#endif
}

void main() {
#if defined(CAPTURE)
    if (v_scene == u_skip_scene) discard;
#endif
#if defined(CUT)
    if (cut_here(u_damage, v_uv)) discard;
#endif
    vec4 base = u_base_color;
#if defined(BASE_MAP)
    base *= base_map(v_uv);
#endif
    float rough = u_roughness, metal = u_metallic;
#if defined(SURFACE_MAP)
    vec4 surface = texture(u_surface_map, v_uv);
    rough *= surface.b;
    metal *= surface.a;
#endif
    float crack = 0.0;  // the weight of the normal's tilt into the crack
    vec2 crack_dir = vec2(0.0);
#if defined(CRACK)
    // the pixel's footprint in texels (derivatives outside the branch)
    vec2 st = v_uv * vec2(textureSize(u_crack_map, 0));
    float fw = max(max(length(dFdx(st)), length(dFdy(st))), 1e-4);
    if (v_crack.x > 0.0) {
        // the label pass's test at the pixel centre; around it the opening's depth
        // shading and the chipped lips over the footprint (RGB anti-aliased, labels exact)
        CrackLook look = crack_look(v_uv, v_crack, fw);
        base.rgb *= look.albedo;
        rough = mix(rough, 1.0, look.rough);
        crack = look.tilt;
        crack_dir = look.dir;
    }
#endif
    rough = clamp(rough, 0.03, 1.0);
    vec3 n = normalize(v_normal);
#if defined(NORMAL_MAP)
    vec3 t = normalize(v_tangent.xyz - n * dot(n, v_tangent.xyz));
    vec3 b = cross(n, t) * v_tangent.w;
    vec3 tn;
    tn.xy = surface.rg * 2.0 - 1.0;
    tn.z = sqrt(max(1.0 - dot(tn.xy, tn.xy), 0.0));
#if defined(CRACK)
    tn = normalize(tn + vec3(crack_dir * CRACK_TILT * crack, 0.0));
#endif
    n = normalize(mat3(t, b, n) * tn);
#endif
    vec3 v = normalize(u_eye - v_world);
    if (dot(n, v) < 0.0) n = -n;  // thin or back-facing surfaces shade from the viewed side
    vec3 l = u_sun_dir;
    vec3 h = normalize(v + l);
    float nov = max(dot(n, v), 1e-4), nol = max(dot(n, l), 0.0);
    float alpha = rough * rough;
    vec3 f0 = mix(vec3(0.04), base.rgb, metal);
    vec3 diffuse_color = base.rgb * (1.0 - metal);

    vec3 color = vec3(0.0);
    float sun_seen = nol > 0.0 ? sun_visibility(nol) : 1.0;
    if (nol > 0.0) {
        vec3 f = f_schlick(max(dot(v, h), 0.0), f0);
        vec3 spec = d_ggx(max(dot(n, h), 0.0), alpha) * v_smith_ggx(nov, nol, alpha) * f;
        vec3 diff = (1.0 - f) * diffuse_color / PI;
        color += (diff + spec) * u_sun_radiance * nol * sun_seen;
    }
    // ambient: SH irradiance; rough surfaces reflect that blurred sky along their lobe's
    // dominant direction, glossy ones (glass, wet paint: the GLOSSY variant) the sky
    // along the reflected ray. What casts
    // a shadow here hides the sky around the sun with it (a building across the street
    // under a low sun: that sky is the brightest): its share goes with the sun's
    vec3 sky_sh[9];  // the sky this pixel sees: the sky around the sun goes with the sun
    for (int i = 0; i < 9; ++i) sky_sh[i] = (u_sh[i] - (1.0 - sun_seen) * u_sh_sun[i]) / PI;
    vec3 irradiance = sh_eval(sky_sh, n);
    vec3 r = reflect(-v, n);
    // a rough lobe's light comes from between the mirror ray and the normal (Lagarde and
    // de Rousiers 2014, the specular dominant direction): a rough metal pole mirrors the
    // sky above and the street below, not the irradiance of its normal
    vec3 dom = normalize(mix(n, r, (1.0 - alpha) * (sqrt(1.0 - alpha) + alpha)));
    vec3 env_spec = sh_eval(sky_sh, dom);
    float spec_share = 1.0;  // of the environment's light through env_brdf
#if defined(WINDOW)
    // a pane is GLASS_TRANSMISSION clear glass, a sharp mirror by Fresnel of the block
    // around the building (the environment map, marched as a distance impostor), as the
    // path tracer's thin clear glass; the rest is its own dirty surface with its lobe.
    // The environment map holds what occludes the sky around the building, so the mirror
    // is not darkened by the baked sky visibility (the pane's frame and the facade
    // rarely lie on a mirrored ray)
    vec3 mirror = environment(v_world, r);
    spec_share = 1.0 - GLASS_TRANSMISSION;
#endif
#if defined(GLOSSY)
#if defined(WINDOW)
    env_spec = mix(mirror, sh_irradiance(r) / PI, rough / GLOSSY_BELOW);
#else
    env_spec = mix(sky_radiance(r), sh_irradiance(r) / PI, rough / GLOSSY_BELOW);
#endif
#endif
    // baked ambient occlusion (rastergen.render.bake): R the open share of the
    // hemisphere, G of its sky, B and A of the sky's two bands. What occludes the rest
    // sends light of its own: with BOUNCE, the block's around the building (the
    // environment map's mean radiance, cosine-weighted, over the hemisphere of the
    // normal, and of the reflection's
    // dominant direction: rastergen.render.windows.block_light; a wall across the street
    // in the sun lights a shaded one); else light bouncing between occluders of the
    // surface's own albedo (multi-bounce)
#if defined(AO) || defined(GROUND_AO)
    vec4 open_sky = vec4(1.0);
#if defined(AO_ATLAS)
    open_sky = texture(u_ao, v_ao_uv);
#elif defined(AO)
    open_sky = texture(u_ao, v_uv);
#else
    vec2 at = (v_world.xy - u_ground_rect.xy) / (u_ground_rect.zw - u_ground_rect.xy);
    if (all(greaterThanEqual(at, vec2(0.0))) && all(lessThanEqual(at, vec2(1.0))))
        open_sky = texture(u_ao, at);
#endif
    // what the open share sees: the sky's low band and the sky above it, each through
    // its own visibility (the neighbours across a street hide the low sky, the
    // brightest, first), and the ground below the horizon (uniform radiance; its
    // cosine-weighted share of the hemisphere is (1 - n.z) / 2) through what AO leaves
    vec3 e_low = v_low.rgb * (1.0 - (1.0 - sun_seen) * v_low.a);
    float below = 0.5 * (1.0 - n.z);
    vec3 ground = u_sh_low[9];
    vec3 e_high = max(irradiance - e_low - ground * below, vec3(0.0));
    vec3 ground_here = ground;
#if defined(GROUND_SKY)
    // the ground a point sees below its horizon lies about its height in front of it
    vec2 g_at = (v_world.xy + n.xy * max(v_world.z - u_ground_z, 0.5) - u_ground_rect.xy)
        / (u_ground_rect.zw - u_ground_rect.xy);
    if (all(greaterThanEqual(g_at, vec2(0.0))) && all(lessThanEqual(g_at, vec2(1.0))))
        ground_here = u_sh_low[10] + texture(u_ground_map, g_at).r * u_sh_low[11];
#endif
    vec3 seen = e_low * open_sky.b + e_high * open_sky.a
        + ground_here * max(open_sky.r - open_sky.g * (1.0 - below), 0.0);
#if defined(BOUNCE)
    vec3 ambient = seen + (1.0 - open_sky.r) * cube(u_block, n);
#if defined(WINDOW)
    vec3 spec_fill = vec3(0.0);  // the glass mirrors the environment map itself
#else
    vec3 spec_fill = cube(u_block, dom);
#endif
    color += diffuse_color * ambient + spec_share
        * (env_spec * open_sky.g + (1.0 - open_sky.g) * spec_fill) * env_brdf(f0, rough, nov);
#else
    // the occluders send back the share (G(ao) - ao) / (1 - ao) of the light they hide
    vec3 back = (multi_bounce(open_sky.r, diffuse_color) - open_sky.r)
        / max(1.0 - open_sky.r, 1e-3);
    color += diffuse_color * (seen + max(irradiance - seen, vec3(0.0)) * back)
        + spec_share * env_spec * env_brdf(f0, rough, nov) * open_sky.g;
#endif
#else
    color += diffuse_color * irradiance + spec_share * env_spec * env_brdf(f0, rough, nov);
#endif
#if defined(WINDOW)
    // the clear glass: what it mirrors, and the room behind it through what it does not
    float fr = f_schlick(nov, vec3(0.04)).r;
    color += GLASS_TRANSMISSION * fr * mirror;
    vec3 pane_n = normalize(v_normal);
    if (v_room.z > 0.0 && dot(pane_n, v) > 0.0 && abs(pane_n.z) < 0.5) {
        color += (1.0 - fr) * GLASS_TRANSMISSION
            * interior(v_room, v_room_cell, pane_n, -v, v_pane, (sh_irradiance(pane_n)
                + u_sun_radiance * max(dot(pane_n, u_sun_dir), 0.0) * sun_seen) / PI);
    }
#endif
#if defined(LINEAR)
#if defined(CAPTURE)
    // alpha: the distance from the capture point (the windows' mirrored rays march
    // through it), negative on the ground (the occluders' light, BOUNCE, is what stands
    // on it)
    float away = length(v_world - u_eye);
    out_color = vec4(color, ((u_ground_classes >> v_scene) & 1u) == 1u ? -away : away);
#else
    out_color = vec4(color, 1.0);  // linear radiance for the camera model (float target)
#endif
#else
    out_color = vec4(tonemap(color), 1.0);
#endif
}
#endif
