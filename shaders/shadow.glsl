#version 330 core
// Depth-only pass from the sun for the shadow map.

#if defined(VERTEX_SHADER)
uniform mat4 u_light;  // world -> light clip space (orthographic)
in vec3 in_position;
void main() {
    gl_Position = u_light * vec4(in_position, 1.0);
}
#endif

#if defined(FRAGMENT_SHADER)
void main() {}
#endif
