#version 330 core
// Flat-coloured preview of a building: class colours, a sun and a sky/ground ambient term.

#if defined(VERTEX_SHADER)
uniform mat4 u_view_proj;
in vec3 in_position;
in vec3 in_normal;
in vec3 in_color;  // sRGB class colour, 0-1
out vec3 v_normal;
out vec3 v_color;

void main() {
    gl_Position = u_view_proj * vec4(in_position, 1.0);
    v_normal = in_normal;
    v_color = in_color;
}
#endif

#if defined(FRAGMENT_SHADER)
#include "common/color.glsl"
uniform vec3 u_sun_dir;  // unit vector towards the sun, world Z up
in vec3 v_normal;
in vec3 v_color;
out vec4 out_color;

void main() {
    vec3 n = normalize(v_normal);
    vec3 albedo = srgb_to_linear(v_color);
    float sun = max(dot(n, u_sun_dir), 0.0);
    float sky = 0.5 + 0.5 * n.z;  // hemisphere: brighter when facing up
    vec3 ambient = mix(vec3(0.18, 0.16, 0.14), vec3(0.35, 0.40, 0.50), sky);
    vec3 light = vec3(1.0, 0.97, 0.9) * sun * 0.8 + ambient;
    out_color = vec4(linear_to_srgb(albedo * light), 1.0);
}
#endif
