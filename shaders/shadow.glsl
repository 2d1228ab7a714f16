#version 330 core
// Depth-only pass from the sun for the shadow map (holes of cut meshes let light in).

#if defined(VERTEX_SHADER)
uniform mat4 u_light;  // world -> light clip space (orthographic)
in vec3 in_position;
in vec2 in_uv;
out vec2 v_uv;
void main() {
    v_uv = in_uv;
    gl_Position = u_light * vec4(in_position, 1.0);
}
#endif

#if defined(FRAGMENT_SHADER)
in vec2 v_uv;
#if defined(CUT)  // a cut mesh (a discard costs other meshes the early depth test)
#include "common/cut.glsl"
uniform usampler2D u_damage;  // the damage labels: the base map's alpha (common/cut.glsl)
void main() {
    if (cut_here(u_damage, v_uv)) discard;
}
#else
void main() {}
#endif
#endif
