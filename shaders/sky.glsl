#version 330 core
// Sky background: a screen-filling grid at the far plane (drawn only where no geometry
// is). The sky is smooth (the sun's disc is not drawn), so its radiance is evaluated
// at the grid's vertices and interpolated: a few hundred evaluations instead of one
// per pixel.

#if defined(VERTEX_SHADER)
#include "common/sky.glsl"
#include "common/tonemap.glsl"
uniform mat3 u_ray;   // image pixel (u, v, 1) -> world ray direction
uniform vec2 u_size;  // image width, height in pixels
in vec2 in_ndc;       // grid vertex in normalised device coordinates
out vec3 v_color;

void main() {
    vec2 pix = (in_ndc * 0.5 + 0.5) * u_size - 0.5;  // window rows are image rows
#if defined(LINEAR)
    v_color = sky_radiance(normalize(u_ray * vec3(pix, 1.0)));
#else
    v_color = tonemap(sky_radiance(normalize(u_ray * vec3(pix, 1.0))));
#endif
    gl_Position = vec4(in_ndc, 0.0, 1.0);  // depth 0: the far plane of reversed z
}
#endif

#if defined(FRAGMENT_SHADER)
in vec3 v_color;
out vec4 out_color;

void main() {
    out_color = vec4(v_color, 1.0);
}
#endif
