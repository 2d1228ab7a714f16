#version 330 core
// Ambient-occlusion bake (rastergen.render.bake), two programs in one file:
//   SURFACE: rasterise meshes into a bake target (a texture page in its UV space, the
//            ground seen from above, or with ATLAS the AO atlas of the meshes off the
//            pages in its UV space) writing each texel's world position and normal;
//   GATHER:  for one direction of the sphere, add each texel's cosine-weighted
//            visibility along it (a depth map of the occluders, looked up as a shadow
//            map) to a float accumulator by additive blending.
// Without either define the file is the SURFACE program.

#if !defined(GATHER)
#define SURFACE
#endif

#if defined(SURFACE)
#if defined(VERTEX_SHADER)
uniform mat4 u_map;   // world -> target clip space (unused in UV space)
uniform bool u_uv_space;
in vec3 in_position;
in vec3 in_normal;
in vec2 in_uv;
#if defined(ATLAS)  // the AO atlas of the meshes off the pages: placed by its own UVs
in vec2 in_ao_uv;
#endif
out vec3 v_world;
out vec3 v_normal;
out vec2 v_uv;
void main() {
    v_world = in_position;
    v_normal = in_normal;
    v_uv = in_uv;
#if defined(ATLAS)
    gl_Position = vec4(in_ao_uv * 2.0 - 1.0, 0.0, 1.0);
#else
    gl_Position = u_uv_space ? vec4(in_uv * 2.0 - 1.0, 0.0, 1.0)
                             : u_map * vec4(in_position, 1.0);
#endif
}
#endif
#if defined(FRAGMENT_SHADER)
#if defined(CUT)  // a cut mesh: its spall and rebar texels are holes
#include "common/cut.glsl"
uniform usampler2D u_damage;  // the damage labels: the base map's alpha (common/cut.glsl)
#endif
in vec3 v_world;
in vec3 v_normal;
in vec2 v_uv;
layout(location = 0) out vec4 out_position;
layout(location = 1) out vec4 out_normal;
void main() {
#if defined(CUT)
    if (cut_here(u_damage, v_uv)) discard;
#endif
    out_position = vec4(v_world, 1.0);
    out_normal = vec4(normalize(v_normal), 1.0);
}
#endif
#endif

#if defined(GATHER)
#if defined(VERTEX_SHADER)
in vec2 in_ndc;
void main() { gl_Position = vec4(in_ndc, 0.0, 1.0); }
#endif
#if defined(FRAGMENT_SHADER)
// BAKE_BATCH directions per pass (a #define of the loader's): the texel's position and
// normal are fetched, and the accumulator blended, once for all of them
uniform sampler2D u_position;  // texel world position; w = 0 where nothing was drawn
uniform sampler2D u_normal;
uniform sampler2DShadow u_depth[BAKE_BATCH];  // the occluders seen along each u_dir
uniform mat4 u_light[BAKE_BATCH];             // world -> each depth map's clip space
uniform vec3 u_dir[BAKE_BATCH];               // unit directions visibility is tested along
uniform int u_count;                          // directions in this batch
uniform float u_offset;  // start of the ray off the surface, metres
uniform float u_bias;    // depth comparison bias (the maps' depth units)
layout(location = 0) out vec4 out_sum;
// (visible cosine, cosine) towards the sky's low band: up components in [0, SKY_LOW_Z)
layout(location = 1) out vec4 out_low;

vec4 tap(vec3 p, vec3 n, int k, sampler2DShadow depth, inout vec2 low) {
    float c = dot(n, u_dir[k]);
    if (k >= u_count || c <= 0.0) return vec4(0.0);
    vec4 q = u_light[k] * vec4(p + n * u_offset, 1.0);
    vec3 s = q.xyz / q.w * 0.5 + 0.5;
    float visible = 1.0;
    if (all(greaterThan(s.xy, vec2(0.0))) && all(lessThan(s.xy, vec2(1.0))))
        visible = texture(depth, vec3(s.xy, min(s.z, 1.0) - u_bias));
    float sky = u_dir[k].z > 0.0 ? 1.0 : 0.0;
    float in_low = sky * (u_dir[k].z < SKY_LOW_Z ? 1.0 : 0.0);
    low += vec2(c * visible * in_low, c * in_low);
    // (visible cosine, cosine, visible cosine towards the sky, cosine towards the sky)
    return vec4(c * visible, c, c * visible * sky, c * sky);
}

void main() {
    ivec2 at = ivec2(gl_FragCoord.xy);
    vec4 p = texelFetch(u_position, at, 0);
    if (p.w == 0.0) discard;
    vec3 n = texelFetch(u_normal, at, 0).xyz;
    vec4 sum = vec4(0.0);
    vec2 low = vec2(0.0);
    // sampler arrays take constant indices in GLSL 3.30: one call per element
    sum += tap(p.xyz, n, 0, u_depth[0], low);
    sum += tap(p.xyz, n, 1, u_depth[1], low);
    sum += tap(p.xyz, n, 2, u_depth[2], low);
    sum += tap(p.xyz, n, 3, u_depth[3], low);
    sum += tap(p.xyz, n, 4, u_depth[4], low);
    sum += tap(p.xyz, n, 5, u_depth[5], low);
    sum += tap(p.xyz, n, 6, u_depth[6], low);
    sum += tap(p.xyz, n, 7, u_depth[7], low);
    out_sum = sum;
    out_low = vec4(low, 0.0, 0.0);
}
#endif
#endif
