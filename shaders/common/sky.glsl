// Analytic sky shared by the sky background and the ambient light: a CIE general sky
// (ISO 15469, coefficients a..e per type) coloured by a zenith-to-horizon blend, under a
// cloud layer of fBm value noise from an integer hash. The CPU twin is
// rastergen/core/sky.py (sky_radiance); every uniform comes from its sky_uniforms().
// The cloud layer is compiled in only with CLOUDS defined (a sky with a cloud cover).
uniform vec3 u_sun_dir;       // unit vector towards the sun, world Z up
uniform vec3 u_sun_radiance;  // sun irradiance on a surface facing it (linear RGB)
uniform vec3 u_sky_zenith;    // linear RGB radiance at the zenith
uniform vec3 u_sky_horizon;   // linear RGB colour at the horizon (relative)
uniform vec4 u_cie_abcd;      // CIE gradation a, b and indicatrix c, d of the sky type
uniform float u_cie_e;        // CIE indicatrix e
uniform vec4 u_cloud;         // noise threshold, edge half width, noise sigma, cover (0: none)
uniform vec3 u_cloud_plane;   // cloud height / feature size, offset x, y (feature sizes)
uniform vec3 u_cloud_light;   // linear RGB radiance of a lit cloud edge
uniform vec4 u_cloud_shape;   // core darkening, silver rim gain, rim width (rad), min up
uniform vec2 u_cloud_fade;    // the layer fades to its mean cover over this range of up
uniform vec4 u_cloud_rot;     // octave k+1 = this row-major 2x2 matrix times octave k

float cie_relative(float cos_theta, float gamma, float sun_zenith) {
    float a = u_cie_abcd.x, b = u_cie_abcd.y, c = u_cie_abcd.z, d = u_cie_abcd.w;
    float ct = max(cos_theta, 0.01);
    float far = exp(d * 1.5707963);
    float f_view = (1.0 + a * exp(b / ct)) * (1.0 + c * (exp(d * gamma) - far) + u_cie_e * cos(gamma) * cos(gamma));
    float f_zen = (1.0 + a * exp(b)) * (1.0 + c * (exp(d * sun_zenith) - far) + u_cie_e * cos(sun_zenith) * cos(sun_zenith));
    return f_view / f_zen;
}

// the cloudless sky above the horizon (continued below it as at the horizon)
vec3 sky_above(vec3 d) {
    float up = max(d.z, 0.0);
    float gamma = acos(clamp(dot(d, u_sun_dir), -1.0, 1.0));
    float sun_zenith = acos(clamp(u_sun_dir.z, -1.0, 1.0));
    float rel = cie_relative(up, gamma, sun_zenith);
    vec3 tint = u_sky_horizon + (vec3(1.0) - u_sky_horizon) * sqrt(up);
    return u_sky_zenith * tint * rel;
}

// below the horizon: light reflected by a ground of albedo 0.15 lit by sun and sky
vec3 sky_ground() {
    return 0.15 * (u_sun_radiance * max(u_sun_dir.z, 0.0) / 3.14159265 + u_sky_zenith);
}

vec3 sky_clear(vec3 d) {
    return d.z >= 0.0 ? sky_above(d) : sky_ground();
}

#if defined(CLOUDS)  // a program variant: llvmpipe runs both sides of a branch
uint cloud_hash(uint x) {  // "lowbias32" (C. Wellons)
    x ^= x >> 16u;
    x *= 0x7feb352du;
    x ^= x >> 15u;
    x *= 0x846ca68bu;
    x ^= x >> 16u;
    return x;
}

// value in [0, 1) at lattice column x of a row whose inner hash is row_hash: the top
// 24 bits of the hash, exact in float32
float cloud_lattice(int x, uint row_hash) {
    return float(cloud_hash(uint(x) ^ row_hash) >> 8u) * (1.0 / 16777216.0);
}

float value_noise(vec2 p, int octave) {
    vec2 f = floor(p);
    ivec2 i = ivec2(f);
    vec2 t = p - f;
    vec2 u = t * t * t * (t * (t * 6.0 - 15.0) + 10.0);
    uint row0 = cloud_hash(uint(i.y) + uint(octave)), row1 = cloud_hash(uint(i.y + 1) + uint(octave));
    float v00 = cloud_lattice(i.x, row0), v10 = cloud_lattice(i.x + 1, row0);
    float v01 = cloud_lattice(i.x, row1), v11 = cloud_lattice(i.x + 1, row1);
    float lo = v00 + (v10 - v00) * u.x, hi = v01 + (v11 - v01) * u.x;
    return lo + (hi - lo) * u.y;
}

float cloud_noise(vec2 p) {
    vec4 rot = u_cloud_rot;
    float total = 0.0, amp = 1.0, norm = 0.0;
    for (int k = 0; k < CLOUD_OCTAVES; ++k) {  // a shared #define: unrolled
        total += amp * value_noise(p, k);
        norm += amp;
        amp *= 0.5;
        p = vec2(rot.x * p.x + rot.y * p.y, rot.z * p.x + rot.w * p.y);
    }
    return total / norm;
}

// the cloud layer over the clear sky ``clear`` along the unit direction ``d``
vec3 sky_clouds(vec3 clear, vec3 d) {
    float cover = u_cloud.w;
    if (cover <= 0.0 || d.z < 0.0) return clear;
    float thresh = u_cloud.x, band = u_cloud.y, sigma = u_cloud.z;
    vec2 p = d.xy / max(d.z, u_cloud_shape.w) * u_cloud_plane.x + u_cloud_plane.yz;
    float n = cloud_noise(p);
    float alpha = smoothstep(thresh - band, thresh + band, n);
    float fade = smoothstep(u_cloud_fade.x, u_cloud_fade.y, d.z);
    alpha = cover + (alpha - cover) * fade;
    float shade = clamp((n - thresh) / (3.0 * sigma), 0.0, 1.0) * fade;
    float gamma = acos(clamp(dot(d, u_sun_dir), -1.0, 1.0));
    float silver = 1.0 + u_cloud_shape.y * exp(-gamma / u_cloud_shape.z) * (1.0 - shade);
    vec3 cloud = u_cloud_light * ((1.0 - u_cloud_shape.x * shade) * silver);
    return clear + (cloud - clear) * alpha;
}

#endif

vec3 sky_radiance(vec3 dir) {
    vec3 d = normalize(dir);
#if defined(CLOUDS)
    return sky_clouds(sky_clear(d), d);
#else
    return sky_clear(d);
#endif
}
