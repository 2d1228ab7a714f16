// Exposure, ACES filmic tone curve (Narkowicz 2015 fit; ACES_* from rastergen.constants)
// and sRGB encoding; the Python twin is rastergen.core.colour.tonemap_srgb8.
#include "common/color.glsl"
uniform float u_exposure;

vec3 tonemap(vec3 radiance) {
    vec3 x = radiance * u_exposure;
    vec3 mapped = clamp((x * (ACES_A * x + ACES_B)) / (x * (ACES_C * x + ACES_D) + ACES_E), 0.0, 1.0);
    return linear_to_srgb(mapped);
}
