// Camera uniforms shared by the geometry passes. u_view maps world to OpenCV camera
// coordinates (x right, y down, z forward); u_proj maps those to GL clip space.
uniform mat4 u_view;
uniform mat4 u_proj;
