#version 330 core
// Sky background: a full-screen triangle at the far plane, radiance along each pixel's ray.

#if defined(VERTEX_SHADER)
out vec2 v_ndc;
void main() {
    vec2 p = vec2(float((gl_VertexID << 1) & 2), float(gl_VertexID & 2)) * 2.0 - 1.0;
    v_ndc = p;
    gl_Position = vec4(p, 1.0, 1.0);  // z = w: depth 1.0, drawn only where nothing is
}
#endif

#if defined(FRAGMENT_SHADER)
#include "common/sky.glsl"
#include "common/tonemap.glsl"
uniform mat3 u_ray;  // pixel (u, v, 1) of the OpenCV image -> world ray direction
uniform vec2 u_size;
out vec4 out_color;

void main() {
    vec2 pix = vec2(gl_FragCoord.x - 0.5, u_size.y - gl_FragCoord.y - 0.5);
    vec3 dir = normalize(u_ray * vec3(pix, 1.0));
    out_color = vec4(tonemap(sky_radiance(dir)), 1.0);
}
#endif
