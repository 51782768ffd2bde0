// Per-frame uniforms shared by every stage: the camera and the point lights' positions (how
// many lights are used, and their colours, are specialization constants of the pipeline:
// LIGHT_COUNT and LIGHTk_R/G/B in lighting.glsl).
// std140 layout; mirrored by `render::uniforms::FrameUniforms` on the CPU side.

// MAX_LIGHTS is defined by build.rs from render::shader_constants (the Rust value).

layout(set = 0, binding = 0, std140) uniform FrameUniforms {
    mat4 view_proj;
    vec4 camera_position; // xyz; used for v even with an orthographic camera (docs/conventions.md)
    vec4 light_positions[MAX_LIGHTS]; // xyz: world position; w unused
} frame;
