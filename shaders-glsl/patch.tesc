#version 460
// Tessellation control for bicubic Bézier patches (16 control points, row-major: row r
// is v, column c is u, as in docs/conventions.md). Chooses how finely each patch is cut:
//   - fixed:    every level = params.x (the CPU path's segments per edge), or
//   - adaptive: each outer level from *that edge's four control points only*: the length
//               of their projected polygon in pixels over the target edge length. Two
//               patches sharing an edge share those points, so they agree and no crack opens.
// Patches whose control hull lies outside one clip plane are culled with zero outer levels
// (the convex-hull property makes the hull a conservative bound of the surface).
// It also computes, once per patch, the scale patch.tese evaluates derivatives at: one over
// the diagonal of the control box (the CPU's `BezierPatch::size`), so the degeneracy
// thresholds are fractions of the patch's size, as in geometry::tessellate.
#extension GL_GOOGLE_include_directive : require
#include "frame.glsl"

layout(vertices = 16) out;

layout(location = 0) in vec3 in_position[];
layout(location = 0) out vec3 out_position[];
// 1 / (diagonal of the control box), or 1 for a patch that is a point.
layout(location = 1) patch out float out_unit;

// TESSELLATION_OFFSET is defined by build.rs from render::patch_pipeline's Rust constant.
layout(push_constant) uniform TessellationConstants {
    layout(offset = TESSELLATION_OFFSET) vec4 params; // x: fixed level (0 = adaptive), y: target edge px, zw: viewport px
} tess;

// MAX_TESSELLATION_LEVEL is defined by build.rs from render::shader_constants (64, the least
// maxTessellationGenerationLevel a device offers).
const float MAX_LEVEL = float(MAX_TESSELLATION_LEVEL);

// Points behind the eye have no meaningful projection: such edges get the finest level.
float edge_level(int i0, int i1, int i2, int i3) {
    vec3 p[4] = vec3[4](in_position[i0], in_position[i1], in_position[i2], in_position[i3]);
    // Walk the edge in a canonical direction, so the neighbour (which lists the same points
    // in reverse) performs bit-for-bit the same arithmetic and gets the same level.
    bool reverse = p[3].x < p[0].x || (p[3].x == p[0].x && (p[3].y < p[0].y || (p[3].y == p[0].y && p[3].z < p[0].z)));
    vec2 screen[4];
    for (int k = 0; k < 4; ++k) {
        vec4 clip = frame.view_proj * vec4(p[reverse ? 3 - k : k], 1.0);
        if (clip.w <= 1e-6) {
            return MAX_LEVEL;
        }
        screen[k] = clip.xy / clip.w * 0.5 * tess.params.zw;
    }
    float pixels = distance(screen[0], screen[1]) + distance(screen[1], screen[2]) + distance(screen[2], screen[3]);
    return clamp(ceil(pixels / tess.params.y), 1.0, MAX_LEVEL);
}

bool hull_outside_frustum() {
    // Per clip plane, how many control points lie outside it.
    ivec3 below = ivec3(0), above = ivec3(0);
    for (int i = 0; i < 16; ++i) {
        vec4 clip = frame.view_proj * vec4(in_position[i], 1.0);
        // Vulkan clip volume: -w <= x, y <= w and 0 <= z <= w.
        below += ivec3(lessThan(clip.xyz, vec3(-clip.w, -clip.w, 0.0)));
        above += ivec3(greaterThan(clip.xyz, vec3(clip.w)));
    }
    return any(equal(below, ivec3(16))) || any(equal(above, ivec3(16)));
}

int cp(int row, int col) {
    return row * 4 + col;
}

void main() {
    out_position[gl_InvocationID] = in_position[gl_InvocationID];
    if (gl_InvocationID != 0) {
        return;
    }
    // The control box's diagonal, min/max over the 16 points (exact operations, so the value
    // does not depend on the order): the same bound for every vertex of the patch.
    vec3 lo = in_position[0], hi = in_position[0];
    for (int i = 1; i < 16; ++i) {
        lo = min(lo, in_position[i]);
        hi = max(hi, in_position[i]);
    }
    float size = distance(lo, hi);
    out_unit = size > 0.0 ? 1.0 / size : 1.0;
    if (hull_outside_frustum()) {
        gl_TessLevelOuter[0] = 0.0;
        gl_TessLevelOuter[1] = 0.0;
        gl_TessLevelOuter[2] = 0.0;
        gl_TessLevelOuter[3] = 0.0;
        gl_TessLevelInner[0] = 0.0;
        gl_TessLevelInner[1] = 0.0;
        return;
    }
    vec4 outer;
    if (tess.params.x > 0.0) {
        outer = vec4(tess.params.x);
    } else {
        // Quad domain: outer[0] is the edge u = 0, [1] is v = 0, [2] is u = 1, [3] is v = 1.
        outer = vec4(
            edge_level(cp(0, 0), cp(1, 0), cp(2, 0), cp(3, 0)),
            edge_level(cp(0, 0), cp(0, 1), cp(0, 2), cp(0, 3)),
            edge_level(cp(0, 3), cp(1, 3), cp(2, 3), cp(3, 3)),
            edge_level(cp(3, 0), cp(3, 1), cp(3, 2), cp(3, 3)));
    }
    gl_TessLevelOuter[0] = outer[0];
    gl_TessLevelOuter[1] = outer[1];
    gl_TessLevelOuter[2] = outer[2];
    gl_TessLevelOuter[3] = outer[3];
    // Interior: as fine as the finer of the two edges running the same way.
    gl_TessLevelInner[0] = max(outer[1], outer[3]);
    gl_TessLevelInner[1] = max(outer[0], outer[2]);
}
