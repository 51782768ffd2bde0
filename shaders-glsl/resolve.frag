#version 450
// The MSAA resolve as a shader: each pixel is the mean of its samples. The multisampled image
// has an sRGB format, so texelFetch returns its samples decoded to linear light, they are
// averaged there, and the sRGB target encodes the mean on store: the same arithmetic as the
// AVERAGE resolve mode (render/resolve.rs says when this pass replaces it).
#extension GL_EXT_samplerless_texture_functions : require

// The target's sample count, fixed when the pipeline is made: the loop unrolls.
layout(constant_id = 0) const int SAMPLES = 4;

layout(set = 0, binding = 0) uniform texture2DMS multisampled;

layout(location = 0) out vec4 resolved;

void main() {
    ivec2 pixel = ivec2(gl_FragCoord.xy);
    vec4 sum = vec4(0.0);
    for (int i = 0; i < SAMPLES; ++i) {
        sum += texelFetch(multisampled, pixel, i);
    }
    resolved = sum * (1.0 / float(SAMPLES));
}
