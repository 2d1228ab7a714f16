// Irradiance from 9 spherical-harmonic coefficients (Ramamoorthi & Hanrahan 2001);
// the coefficients already include the cosine-lobe convolution (rastergen/scene/sky.py).
uniform vec3 u_sh[9];

vec3 sh_irradiance(vec3 n) {
    return u_sh[0] * 0.282095
        + u_sh[1] * 0.488603 * n.y + u_sh[2] * 0.488603 * n.z + u_sh[3] * 0.488603 * n.x
        + u_sh[4] * 1.092548 * n.x * n.y + u_sh[5] * 1.092548 * n.y * n.z
        + u_sh[6] * 0.315392 * (3.0 * n.z * n.z - 1.0)
        + u_sh[7] * 1.092548 * n.x * n.z + u_sh[8] * 0.546274 * (n.x * n.x - n.y * n.y);
}
