// Analytic sky shared by the sky background and the ambient light.
// Relative luminance: CIE standard clear sky (ISO 15469 type 12) or CIE overcast;
// colour: a zenith-to-horizon blend. The CPU twin is rastergen/scene/sky.py: keep both equal.
uniform vec3 u_sun_dir;       // unit vector towards the sun, world Z up
uniform vec3 u_sun_radiance;  // sun irradiance on a surface facing it (linear RGB)
uniform vec3 u_sky_zenith;    // linear RGB radiance at the zenith
uniform vec3 u_sky_horizon;   // linear RGB colour at the horizon (relative)
uniform int u_sky_overcast;   // 1: CIE overcast distribution

float cie_clear(float cos_theta, float gamma, float sun_zenith) {
    const float a = -1.0, b = -0.32, c = 10.0, d = -3.0, e = 0.45;
    float ct = max(cos_theta, 0.01);
    float f_view = (1.0 + a * exp(b / ct)) * (1.0 + c * (exp(d * gamma) - exp(d * 1.5707963)) + e * cos(gamma) * cos(gamma));
    float f_zen = (1.0 + a * exp(b)) * (1.0 + c * (exp(d * sun_zenith) - exp(d * 1.5707963)) + e * cos(sun_zenith) * cos(sun_zenith));
    return f_view / f_zen;
}

vec3 sky_radiance(vec3 dir) {
    vec3 d = normalize(dir);
    float up = max(d.z, 0.0);
    float rel;
    if (u_sky_overcast == 1) {
        rel = (1.0 + 2.0 * up) / 3.0;
    } else {
        float gamma = acos(clamp(dot(d, u_sun_dir), -1.0, 1.0));
        float sun_zenith = acos(clamp(u_sun_dir.z, -1.0, 1.0));
        rel = cie_clear(up, gamma, sun_zenith);
    }
    vec3 tint = mix(u_sky_horizon, vec3(1.0), pow(up, 0.5));
    // below the horizon: light reflected by a ground of albedo 0.15 lit by sun and sky
    vec3 below = 0.15 * (u_sun_radiance * max(u_sun_dir.z, 0.0) / 3.14159265 + u_sky_zenith);
    return d.z >= 0.0 ? u_sky_zenith * tint * rel : below;
}
