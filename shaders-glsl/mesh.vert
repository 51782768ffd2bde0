#version 460
// Vertex stage for CPU-tessellated patch meshes: positions are already in world space
// (objects carry no transform yet), so only the camera's view-projection is applied.
#extension GL_GOOGLE_include_directive : require
#include "frame.glsl"

layout(location = 0) in vec3 in_position;
layout(location = 1) in vec3 in_normal;
layout(location = 2) in vec4 in_tangent; // xyz: T, w: handedness (+1 for patches)
layout(location = 3) in vec2 in_texcoord;
// Linear RGBA (glTF COLOR_0), UNORM16; white for meshes without colours (a stride-0 binding).
layout(location = 4) in vec4 in_color;
// glTF TEXCOORD_1, in a binding of its own; zero for meshes without it (a stride-0 binding).
layout(location = 5) in vec2 in_texcoord1;

layout(location = 0) out vec3 out_world_position;
layout(location = 1) out vec3 out_normal;
layout(location = 2) out vec4 out_tangent;
layout(location = 3) out vec2 out_texcoord;
layout(location = 4) out vec4 out_color;
layout(location = 5) out vec2 out_texcoord1;

void main() {
    out_world_position = in_position;
    out_normal = in_normal;
    out_tangent = in_tangent;
    out_texcoord = in_texcoord;
    out_color = in_color;
    out_texcoord1 = in_texcoord1;
    gl_Position = frame.view_proj * vec4(in_position, 1.0);
}
