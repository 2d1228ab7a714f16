#version 330 core
// Exact label pass: one geometry pass into integer targets, no blending, no MSAA.
// A label pixel is the label of the surface point seen at the pixel centre.
// Variant CRACK: the mesh has a crack distance field (common/crack.glsl); a point in
// a crack is labelled crack where the damage texture says nothing.
// Variant DEPTH_ONLY: the depth target alone, at location 0 (a render that asks for no
// label but depth, such as the image pass's depth pre-pass): the same depths and holes.
// Variant CUT: the mesh is cut by its spall field (SceneMesh.cut); ONLY_SCENE: meshes of
// other scene classes than u_only_scene are left out. Both discard fragments, and a
// shader that can discard loses llvmpipe's early depth test (every covered fragment is
// shaded, hidden or not), so only the meshes that need them get them.
// DAMAGE_* (label ids) and LOC_* (output locations, the order of the raster backend's
// label targets) are #defines that the loader generates from rastergen.constants.

#if defined(VERTEX_SHADER)
#include "common/camera.glsl"
in vec3 in_position;
in vec3 in_normal;
in vec2 in_uv;
in uvec4 in_ids;  // component class, instance id, damage-state label, scene class
in vec2 in_crack;  // crack half width and offset range, texels (0: none)
out float v_zcam;
flat out vec2 v_crack;
out vec3 v_normal;
out vec2 v_uv;
flat out uvec4 v_ids;
// the image pass (pbr.glsl) tests its depth for equality with this pass's: both compute
// gl_Position by the same expression, and invariant keeps the compiler from making the
// two differ
invariant gl_Position;

void main() {
    vec4 cam = u_view * vec4(in_position, 1.0);
    v_zcam = cam.z;
    v_normal = in_normal;
    v_uv = in_uv;
    v_ids = in_ids;
    v_crack = in_crack;
    gl_Position = u_proj * cam;
}
#endif

#if defined(FRAGMENT_SHADER)
#include "common/cut.glsl"
#if defined(CRACK)
#include "common/crack.glsl"
#endif
uniform usampler2D u_damage;  // the damage labels: the base map's alpha (common/cut.glsl)
uniform bool u_has_damage;
uniform bool u_inside;        // inside a spall: spall unless rebar (SceneMesh.inside_spall)
#if defined(ONLY_SCENE)
uniform uint u_only_scene;    // only meshes of this scene class
#endif
in float v_zcam;
in vec3 v_normal;
in vec2 v_uv;
flat in uvec4 v_ids;
flat in vec2 v_crack;
#if defined(DEPTH_ONLY)
layout(location = 0) out float out_depth;  // z along the optical axis, m (R32F)
void main() {
#if defined(ONLY_SCENE)
    if (v_ids.w != u_only_scene) discard;
#endif
#if defined(CUT)
    if (cut_here(u_damage, v_uv)) discard;  // spall and rebar texels are holes
#endif
    out_depth = v_zcam;
}
#else
// one target per label, so that each reads back as a contiguous image
layout(location = LOC_COMPONENT_CLASS) out uint out_class;  // component_class id (R8UI)
layout(location = LOC_INSTANCE) out uint out_instance;      // instance id (R16UI)
layout(location = LOC_DAMAGE_STATE) out uint out_state;     // damage_state id (R8UI)
layout(location = LOC_DAMAGE) out uint out_damage;          // damage id (R8UI)
layout(location = LOC_DEPTH) out float out_depth;    // z along the optical axis, m (R32F)
layout(location = LOC_NORMALS) out vec4 out_normal;  // world-space unit normal (RGBA32F)
layout(location = LOC_SCENE) out uint out_scene;            // scene class id (R8UI)

void main() {
#if defined(ONLY_SCENE)
    if (v_ids.w != u_only_scene) discard;
#endif
    uint damage = DAMAGE_NONE;
    if (u_has_damage) {
        damage = damage_at(u_damage, v_uv);  // nearest by construction
#if defined(CUT)
        // spall and rebar texels are holes; a cut face that stays is outside the spall
        // outline, also on a spall texel
        if (cut_here(u_damage, v_uv)) discard;
        if (damage == DAMAGE_SPALL || damage == DAMAGE_REBAR) damage = DAMAGE_NONE;
#endif
        if (u_inside && damage != DAMAGE_REBAR) damage = DAMAGE_SPALL;
    }
#if defined(CRACK)
    if (damage == DAMAGE_NONE && v_crack.x > 0.0) {
        float half_width;  // the crack's local half width (texels)
        vec4 field = crack_field(v_uv, v_crack, v_crack.x * CRACK_WIDTH_MAX + CORNER_SLACK, half_width);
        if (crack_inside(field, v_crack, half_width)) damage = DAMAGE_CRACK;
    }
#endif
    out_class = v_ids.x;
    out_instance = v_ids.y;
    out_state = v_ids.z;
    out_damage = damage;
    out_depth = v_zcam;
    out_normal = vec4(normalize(v_normal), 1.0);
    out_scene = v_ids.w;
}
#endif
#endif
