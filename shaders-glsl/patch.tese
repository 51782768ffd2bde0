#version 460
// Tessellation evaluation: the geometry module's bicubic Bézier patch, evaluated per
// generated vertex. Same formulas as `geometry::patch` — hodograph (difference) form for
// the partials, the limit normal from second derivatives where Pu x Pv vanishes on a
// collapsed edge, T = normalize(Pu - N (N.Pu)) — so both paths shade identically.
// Outputs match mesh.vert, so the same fragment shader lights both.
#extension GL_GOOGLE_include_directive : require
#include "frame.glsl"

// Integer spacing puts vertices at u = i/N, exactly where the CPU tessellator samples;
// ccw: the (u, v) domain's counter-clockwise triangles face along Pu x Pv.
layout(quads, equal_spacing, ccw) in;

layout(location = 0) in vec3 in_position[];

layout(location = 0) out vec3 out_world_position;
layout(location = 1) out vec3 out_normal;
layout(location = 2) out vec4 out_tangent;
layout(location = 3) out vec2 out_texcoord;

vec3 P(int row, int col) {
    return in_position[row * 4 + col];
}

// Bernstein bases of degree 3, 2 and 1 at t.
void bases(float t, out float b3[4], out float b2[3], out float b1[2]) {
    float s = 1.0 - t;
    b3 = float[4](s * s * s, 3.0 * s * s * t, 3.0 * s * t * t, t * t * t);
    b2 = float[3](s * s, 2.0 * s * t, t * t);
    b1 = float[2](s, t);
}

void main() {
    float u = gl_TessCoord.x;
    float v = gl_TessCoord.y;
    float bu3[4], bu2[3], bu1[2], bv3[4], bv2[3], bv1[2];
    bases(u, bu3, bu2, bu1);
    bases(v, bv3, bv2, bv1);

    vec3 position = vec3(0.0), pu = vec3(0.0), pv = vec3(0.0);
    for (int r = 0; r < 4; ++r) {
        for (int c = 0; c < 4; ++c) {
            position += bv3[r] * bu3[c] * P(r, c);
        }
        for (int c = 0; c < 3; ++c) {
            pu += bv3[r] * bu2[c] * (P(r, c + 1) - P(r, c));
        }
    }
    for (int r = 0; r < 3; ++r) {
        for (int c = 0; c < 4; ++c) {
            pv += bv2[r] * bu3[c] * (P(r + 1, c) - P(r, c));
        }
    }

    // Only directions are taken from the derivatives, so they are scaled to a patch of unit
    // size: |Pu x Pv| is then about 1 at any scale, where at 1e-12 or 1e12 units it would
    // underflow or overflow (the same rule as geometry::tessellate).
    vec3 lo = P(0, 0), hi = P(0, 0);
    for (int i = 1; i < 16; ++i) {
        lo = min(lo, in_position[i]);
        hi = max(hi, in_position[i]);
    }
    float size = distance(lo, hi);
    float unit = size > 0.0 ? 1.0 / size : 1.0;
    const float tiny_area = 1e-10;
    const float tiny_length = 1e-10;
    pu *= 3.0 * unit;
    pv *= 3.0 * unit;

    // Second derivatives: only needed on collapsed edges, but cheap next to rasterisation.
    vec3 puu = vec3(0.0), puv = vec3(0.0), pvv = vec3(0.0);
    for (int r = 0; r < 4; ++r) {
        for (int c = 0; c < 2; ++c) {
            puu += bv3[r] * bu1[c] * ((P(r, c + 2) - P(r, c + 1)) - (P(r, c + 1) - P(r, c)));
        }
    }
    for (int r = 0; r < 3; ++r) {
        for (int c = 0; c < 3; ++c) {
            puv += bv2[r] * bu2[c] * ((P(r + 1, c + 1) - P(r + 1, c)) - (P(r, c + 1) - P(r, c)));
        }
    }
    for (int r = 0; r < 2; ++r) {
        for (int c = 0; c < 4; ++c) {
            pvv += bv1[r] * bu3[c] * ((P(r + 2, c) - P(r + 1, c)) - (P(r + 1, c) - P(r, c)));
        }
    }
    puu *= 6.0 * unit;
    puv *= 9.0 * unit;
    pvv *= 6.0 * unit;
    // One-sided limits are taken stepping toward the patch centre.
    vec2 inward = vec2(0.5 - u, 0.5 - v);
    if (inward == vec2(0.0)) {
        inward = vec2(1.0);
    }

    vec3 n = cross(pu, pv);
    if (length(n) <= tiny_area) {
        // Limit normal: first-order change of Pu x Pv stepping inward (see geometry::patch).
        n = cross(inward.x * puu + inward.y * puv, pv) + cross(pu, inward.x * puv + inward.y * pvv);
    }
    if (length(n) <= tiny_area) {
        // Control hull diagonals, as OpenSubdiv does.
        n = cross((P(3, 3) - P(0, 0)) * unit, (P(3, 0) - P(0, 3)) * unit);
    }
    n = length(n) > 0.0 ? normalize(n) : vec3(0.0, 0.0, 1.0);

    vec3 t = pu - n * dot(n, pu);
    if (length(t) <= tiny_length) {
        vec3 pu_inward = inward.x * puu + inward.y * puv;
        t = pu_inward - n * dot(n, pu_inward);
    }
    if (length(t) <= tiny_length) {
        t = cross(pv - n * dot(n, pv), n);
    }
    t = length(t) > tiny_length ? normalize(t) : normalize(cross(abs(n.x) < 0.9 ? vec3(1, 0, 0) : vec3(0, 1, 0), n));

    out_world_position = position;
    out_normal = n;
    out_tangent = vec4(t, 1.0);
    out_texcoord = vec2(u, 1.0 - v);
    gl_Position = frame.view_proj * vec4(position, 1.0);
}
