// Exposure, ACES filmic tone curve (Narkowicz 2015 fit) and sRGB encoding.
#include "common/color.glsl"
uniform float u_exposure;

vec3 tonemap(vec3 radiance) {
    vec3 x = radiance * u_exposure;
    vec3 mapped = clamp((x * (2.51 * x + 0.03)) / (x * (2.43 * x + 0.59) + 0.14), 0.0, 1.0);
    return linear_to_srgb(mapped);
}
