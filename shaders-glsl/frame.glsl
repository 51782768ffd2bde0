// Per-frame uniforms shared by every stage: the camera and the point lights (how many of them
// are used is the pipeline's LIGHT_COUNT, lighting.glsl).
// std140 layout; mirrored by `render::uniforms::FrameUniforms` on the CPU side.

// MAX_LIGHTS is defined by build.rs from render::shader_constants (the Rust value).

struct PointLight {
    vec4 position; // xyz: world position; w unused
    vec4 color;    // rgb: linear colour; a unused
};

layout(set = 0, binding = 0, std140) uniform FrameUniforms {
    mat4 view_proj;
    vec4 camera_position; // xyz; used for v even with an orthographic camera (docs/conventions.md)
    PointLight lights[MAX_LIGHTS];
} frame;
