#version 330 core
// Occlusion pass (rastergen.render.occlusion): depth along the optical axis and the
// instance id of the nearest surface, for a scene's occluders drawn in one call. The
// same camera transform as the label pass (label.glsl), no textures: holes cut by
// spalls are drawn closed and spall reliefs are left out by the caller.

#if defined(VERTEX_SHADER)
#include "common/camera.glsl"
in vec3 in_position;
in uint in_instance;
out float v_zcam;
flat out uint v_instance;

void main() {
    vec4 cam = u_view * vec4(in_position, 1.0);
    v_zcam = cam.z;
    v_instance = in_instance;
    gl_Position = u_proj * cam;
}
#endif

#if defined(FRAGMENT_SHADER)
in float v_zcam;
flat in uint v_instance;
layout(location = 0) out float out_depth;   // z along the optical axis, m (R32F)
layout(location = 1) out uint out_instance; // instance id (R16UI)

void main() {
    out_depth = v_zcam;
    out_instance = v_instance;
}
#endif
