#version 450
// The HUD's coverage from the glyph atlas (16 x 8 cells of 8 x 8 texels), fetched texel by
// texel: glyphs are drawn at whole-pixel scales, so each fragment shows exactly one texel and
// no filtering blurs the font. Straight alpha, blended over the resolved scene.

layout(set = 0, binding = 0) uniform sampler2D atlas;

layout(location = 0) in vec2 cell_position;
layout(location = 1) in vec4 color;
layout(location = 2) flat in uint glyph;

layout(location = 0) out vec4 out_color;

const int CELL = 8;
const uint COLUMNS = 16u;

void main() {
    ivec2 cell = ivec2(glyph % COLUMNS, glyph / COLUMNS) * CELL;
    ivec2 texel = cell + clamp(ivec2(cell_position * float(CELL)), ivec2(0), ivec2(CELL - 1));
    float coverage = texelFetch(atlas, texel, 0).r;
    if (coverage == 0.0) {
        discard;
    }
    out_color = vec4(color.rgb, color.a * coverage);
}
