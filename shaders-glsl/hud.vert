#version 450
// The HUD: one instanced quad per glyph, rectangle or graph segment (render/hud/layout.rs).
// Positions are in pixels, origin top left, y down; the HUD pass's viewport is the plain
// (not flipped) one, so pixel y grows downwards in clip space too.

layout(location = 0) in vec4 rect;  // x, y, width, height in pixels
layout(location = 1) in vec4 color; // linear RGB, alpha
layout(location = 2) in uint glyph; // atlas cell

layout(push_constant) uniform HudConstants {
    vec2 extent; // the target's size in pixels
} hud;

layout(location = 0) out vec2 cell_position; // 0..1 across the quad
layout(location = 1) out vec4 out_color;
layout(location = 2) flat out uint out_glyph;

void main() {
    // A triangle strip of four corners: (0,0) (1,0) (0,1) (1,1).
    vec2 corner = vec2(gl_VertexIndex & 1, gl_VertexIndex >> 1);
    vec2 pixel = rect.xy + corner * rect.zw;
    gl_Position = vec4(pixel / hud.extent * 2.0 - 1.0, 0.0, 1.0);
    cell_position = corner;
    out_color = color;
    out_glyph = glyph;
}
