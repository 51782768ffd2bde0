#version 450
// One triangle that covers the whole target, from gl_VertexIndex alone (no vertex buffer):
// clip-space corners (-1, -1), (3, -1), (-1, 3). The resolve reads gl_FragCoord, which is
// in framebuffer pixels whatever the viewport, so the triangle's orientation does not matter.

void main() {
    vec2 corner = vec2((gl_VertexIndex << 1) & 2, gl_VertexIndex & 2);
    gl_Position = vec4(corner * 2.0 - 1.0, 0.0, 1.0);
}
