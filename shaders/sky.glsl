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
out vec3 v_color;       // the cloudless sky (smooth: interpolated), radiance or colour
flat out vec3 v_ground; // below the horizon, radiance or colour
out vec3 v_ray;         // the world ray (linear in the pixel: exact when interpolated)

void main() {
    vec2 pix = (in_ndc * 0.5 + 0.5) * u_size - 0.5;  // window rows are image rows
    v_ray = u_ray * vec3(pix, 1.0);
    v_color = sky_above(normalize(v_ray));  // the horizon is decided per pixel
    v_ground = sky_ground();
#if !defined(CLOUDS) && !defined(LINEAR)
    v_color = tonemap(v_color);  // the cloudless sky's output colour interpolates well
    v_ground = tonemap(v_ground);
#endif
    gl_Position = vec4(in_ndc, 0.0, 1.0);  // depth 0: the far plane of reversed z
}
#endif

#if defined(FRAGMENT_SHADER)
#include "common/sky.glsl"
#include "common/tonemap.glsl"
in vec3 v_color;
flat in vec3 v_ground;
in vec3 v_ray;
out vec4 out_color;

void main() {
    vec3 sky = v_ray.z < 0.0 ? v_ground : v_color;
#if defined(CLOUDS)
    // clouds have detail at every scale: evaluated per pixel
    if (v_ray.z >= 0.0) sky = sky_clouds(v_color, normalize(v_ray));
#if !defined(LINEAR)
    sky = tonemap(sky);
#endif
#endif
    out_color = vec4(sky, 1.0);  // LINEAR: radiance for the camera model
}
#endif
