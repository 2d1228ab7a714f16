// Irradiance from 9 spherical-harmonic coefficients (Ramamoorthi & Hanrahan 2001);
// the coefficients already include the cosine-lobe convolution (rastergen/scene/sky.py).
uniform vec3 u_sh[9];      // the whole sky
uniform vec3 u_sh_sun[9];  // the sky around the sun alone (rastergen.core.sky.around_sun)

vec3 sh_eval(vec3 c[9], vec3 n) {
    return c[0] * 0.282095
        + c[1] * 0.488603 * n.y + c[2] * 0.488603 * n.z + c[3] * 0.488603 * n.x
        + c[4] * 1.092548 * n.x * n.y + c[5] * 1.092548 * n.y * n.z
        + c[6] * 0.315392 * (3.0 * n.z * n.z - 1.0)
        + c[7] * 1.092548 * n.x * n.z + c[8] * 0.546274 * (n.x * n.x - n.y * n.y);
}

vec3 sh_irradiance(vec3 n) { return sh_eval(u_sh, n); }
