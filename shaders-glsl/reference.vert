#version 460
// The minimal reference loop's vertex stage (`tessera bench --reference`): world-space
// positions and normals, 24 bytes a vertex, and nothing else.

layout(location = 0) in vec3 in_position;
layout(location = 1) in vec3 in_normal;

layout(location = 0) out vec3 out_position;
layout(location = 1) out vec3 out_normal;

layout(push_constant) uniform Constants {
    mat4 view_proj;
} constants;

void main() {
    out_position = in_position;
    out_normal = in_normal;
    gl_Position = constants.view_proj * vec4(in_position, 1.0);
}
