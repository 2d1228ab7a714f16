#version 330 core
// Sky background: a screen-filling grid at the far plane (drawn only where no geometry
// is). The cloudless sky is smooth (the sun's disc is not drawn), so its radiance is
// evaluated at the grid's vertices and interpolated: a few hundred evaluations instead
// of one per pixel; the cloud layer over it is evaluated per pixel.

#if defined(VERTEX_SHADER)
#include "common/sky.glsl"
#include "common/tonemap.glsl"
uniform mat3 u_ray;   // image pixel (u, v, 1) -> world ray direction
uniform vec2 u_size;  // image width, height in pixels
in vec2 in_ndc;       // grid vertex in normalised device coordinates
out vec3 v_color;  // the cloudless sky's radiance (smooth: interpolated)
out vec3 v_ray;    // the world ray (linear in the pixel: exact when interpolated)

void main() {
    vec2 pix = (in_ndc * 0.5 + 0.5) * u_size - 0.5;  // window rows are image rows
    v_ray = u_ray * vec3(pix, 1.0);
    v_color = sky_above(normalize(v_ray));  // the horizon is decided per pixel
    gl_Position = vec4(in_ndc, 0.0, 1.0);  // depth 0: the far plane of reversed z
}
#endif

#if defined(FRAGMENT_SHADER)
#include "common/sky.glsl"
#include "common/tonemap.glsl"
in vec3 v_color;
in vec3 v_ray;
out vec4 out_color;

void main() {
    // clouds have detail at every scale: evaluated per pixel (only with a cloud cover)
    vec3 d = normalize(v_ray);
    vec3 radiance = d.z >= 0.0 ? sky_clouds(v_color, d) : sky_ground();
#if defined(LINEAR)
    out_color = vec4(radiance, 1.0);  // for the camera model
#else
    out_color = vec4(tonemap(radiance), 1.0);
#endif
}
#endif
