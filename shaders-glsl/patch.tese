#version 460
// Tessellation evaluation: the geometry module's bicubic Bézier patch, evaluated per
// generated vertex by the CPU's rule (geometry::tessellate and geometry::patch):
//   - hodograph (difference) form for the partials, at unit size (patch.tesc's per-patch
//     scale), so collapsed edges give exactly zero;
//   - the fast frame N = normalize(Pu x Pv), T = (Pu - N (N.Pu)) / |Pu| where
//     |Pu x Pv| > 1e-5 and |Pu| > 1e-5 (the CPU's f32 thresholds, FALLBACK_NORMAL/TANGENT);
//   - otherwise BezierPatch::frame's chain: the first-order limit stepping inward, a sample
//     stepped 1e-4 inward, the control hull's diagonals, +Z; for T the inward derivative of
//     Pu, then Pv x N, then any unit vector perpendicular to N. The CPU runs that chain in
//     f64 with 1e-10 thresholds; here it runs in f32, where anything below 1e-5 is rounding
//     noise, so every step uses the f32 threshold;
//   - a collapsed edge (its four control points equal) puts its vertices exactly on the point.
//
// Shared edges are evaluated bit for bit alike from both patches (no crack can open): the
// tessellator generates an edge vertex at t in one patch and at 1 - t in a neighbour whose
// edge runs the other way, and (u, v) on an edge of one patch may be (v, u) on the other.
// So the bases of t and of 1 - t are the same numbers in reverse order (see `bases`), every
// sum over four or three terms is added in a symmetric order (first with last, then the
// middle ones), position is contracted rows-first so that on any edge it reduces to the same
// sum over the edge's four points, and `precise` forbids the compiler to fuse or reorder.
// Outputs match mesh.vert, so the same fragment shader lights both.
#extension GL_GOOGLE_include_directive : require
#include "frame.glsl"

// Integer spacing puts vertices at u = i/N, exactly where the CPU tessellator samples;
// ccw: the (u, v) domain's counter-clockwise triangles face along Pu x Pv.
layout(quads, equal_spacing, ccw) in;

layout(location = 0) in vec3 in_position[];
layout(location = 1) patch in float in_unit;

layout(location = 0) out vec3 out_world_position;
layout(location = 1) out vec3 out_normal;
#ifdef PLAIN_VARYINGS
// patch.tese.plain (build.rs), beside mesh.frag.plain: the interface is the position and normal
// alone, for variants whose paths read nothing else (render::lit_pipeline says why); the rest
// are private variables, and their arithmetic is dead code.
vec4 out_tangent;
vec2 out_texcoord;
vec4 out_color;
vec2 out_texcoord1;
#else
layout(location = 2) out vec4 out_tangent;
layout(location = 3) out vec2 out_texcoord;
layout(location = 4) out vec4 out_color; // mesh.frag's vertex colour: patches have none
layout(location = 5) out vec2 out_texcoord1; // mesh.frag's second set: patches have one set
#endif

#ifdef CAPTURE
// Test builds only (patch.tese compiled again with CAPTURE defined): every evaluated vertex
// is appended here, so a test can compare the edge vertices of neighbouring patches.
layout(set = 1, binding = 0, std430) buffer Capture {
    uint count;
    uint capacity;
    uint pad0;
    uint pad1;
    vec4 records[]; // per vertex: (position, patch index), (u, v, 0, 0)
} capture;
#endif

const float FALLBACK_NORMAL = 1e-5;
const float FALLBACK_TANGENT = 1e-5;
const float INWARD_STEP = 1e-4;

vec3 P(int row, int col) {
    return in_position[row * 4 + col];
}

// The parameter t as the pair (t, s = 1 - t), computed so that a neighbour given 1 - t gets
// the same pair swapped: the larger of the two is the one the tessellator produced or its
// complement, and the smaller is 1 minus the larger, which is exact (Sterbenz) for a larger
// value in [0.5, 1]. Both patches therefore hold the very same two numbers.
void split(float t, out float lo_t, out float hi_t) {
    precise float big = t > 0.5 ? t : 1.0 - t;
    precise float small = 1.0 - big;
    lo_t = t > 0.5 ? small : big;  // s = 1 - t
    hi_t = t > 0.5 ? big : small;  // t
}

// Bernstein bases of degree 3, 2 and 1. B_i(t) is computed by the same operations as
// B_{d-i}(1 - t) with s and t exchanged, so the two patches' weights are bit-identical.
void bases(float t, out float b3[4], out float b2[3], out float b1[2]) {
    float s, tt;
    split(t, s, tt);
    precise float ss = s * s;
    precise float ttt = tt * tt;
    b3[0] = ss * s;
    b3[1] = (3.0 * ss) * tt;
    b3[2] = (3.0 * ttt) * s;
    b3[3] = ttt * tt;
    b2[0] = ss;
    b2[1] = 2.0 * (s * tt);
    b2[2] = ttt;
    b1[0] = s;
    b1[1] = tt;
}

// Symmetric weighted sums: reversing the terms gives the same operations (a + b == b + a
// exactly), and `precise` keeps each product and sum a separate, rounded operation.
vec3 sum4(float w0, vec3 p0, float w1, vec3 p1, float w2, vec3 p2, float w3, vec3 p3) {
    precise vec3 a = w0 * p0;
    precise vec3 b = w1 * p1;
    precise vec3 c = w2 * p2;
    precise vec3 d = w3 * p3;
    precise vec3 total = (a + d) + (b + c);
    return total;
}
vec3 sum3(float w0, vec3 p0, float w1, vec3 p1, float w2, vec3 p2) {
    precise vec3 a = w0 * p0;
    precise vec3 b = w1 * p1;
    precise vec3 c = w2 * p2;
    precise vec3 total = (a + c) + b;
    return total;
}

// P(u, v), contracted rows first (Q_c = Σ_r B_r(v) P(r, c), then Σ_c B_c(u) Q_c), so that on
// an edge u = 0/1 or v = 0/1 the weights 1, 0, 0, 0 reduce it to the symmetric sum over the
// edge's own four points, whichever way the edge lies in the patch.
vec3 position_at(float bu[4], float bv[4]) {
    precise vec3 q[4];
    for (int c = 0; c < 4; ++c) {
        q[c] = sum4(bv[0], P(0, c), bv[1], P(1, c), bv[2], P(2, c), bv[3], P(3, c));
    }
    precise vec3 p = sum4(bu[0], q[0], bu[1], q[1], bu[2], q[2], bu[3], q[3]);
    return p;
}

// Pu and Pv at unit size (the hodograph form: differences of control points).
void partials(float u, float v, out vec3 pu, out vec3 pv) {
    float bu3[4], bu2[3], bu1[2], bv3[4], bv2[3], bv1[2];
    bases(u, bu3, bu2, bu1);
    bases(v, bv3, bv2, bv1);
    vec3 du[4];
    for (int r = 0; r < 4; ++r) {
        du[r] = sum3(bu2[0], P(r, 1) - P(r, 0), bu2[1], P(r, 2) - P(r, 1),
                     bu2[2], P(r, 3) - P(r, 2));
    }
    pu = sum4(bv3[0], du[0], bv3[1], du[1], bv3[2], du[2], bv3[3], du[3]) * (3.0 * in_unit);
    vec3 dv[3];
    for (int r = 0; r < 3; ++r) {
        dv[r] = sum4(bu3[0], P(r + 1, 0) - P(r, 0), bu3[1], P(r + 1, 1) - P(r, 1),
                     bu3[2], P(r + 1, 2) - P(r, 2), bu3[3], P(r + 1, 3) - P(r, 3));
    }
    pv = sum3(bv2[0], dv[0], bv2[1], dv[1], bv2[2], dv[2]) * (3.0 * in_unit);
}

// Second derivatives at unit size, for the limits on collapsed edges.
void second_partials(float u, float v, out vec3 puu, out vec3 puv, out vec3 pvv) {
    float bu3[4], bu2[3], bu1[2], bv3[4], bv2[3], bv1[2];
    bases(u, bu3, bu2, bu1);
    bases(v, bv3, bv2, bv1);
    puu = vec3(0.0);
    for (int r = 0; r < 4; ++r) {
        for (int c = 0; c < 2; ++c) {
            puu += bv3[r] * bu1[c] * ((P(r, c + 2) - P(r, c + 1)) - (P(r, c + 1) - P(r, c)));
        }
    }
    puv = vec3(0.0);
    for (int r = 0; r < 3; ++r) {
        for (int c = 0; c < 3; ++c) {
            puv += bv2[r] * bu2[c] * ((P(r + 1, c + 1) - P(r + 1, c)) - (P(r, c + 1) - P(r, c)));
        }
    }
    pvv = vec3(0.0);
    for (int r = 0; r < 2; ++r) {
        for (int c = 0; c < 4; ++c) {
            pvv += bv1[r] * bu3[c] * ((P(r + 2, c) - P(r + 1, c)) - (P(r + 1, c) - P(r, c)));
        }
    }
    puu *= 6.0 * in_unit;
    puv *= 9.0 * in_unit;
    pvv *= 6.0 * in_unit;
}

// glam's DVec3::any_orthonormal_vector (Duff et al. 2017), for the last tangent fallback.
vec3 any_orthonormal(vec3 n) {
    float sign = n.z >= 0.0 ? 1.0 : -1.0;
    float a = -1.0 / (sign + n.z);
    float b = n.x * n.y * a;
    return vec3(b, sign + n.y * n.y * a, -n.y);
}

// BezierPatch::frame's fallback chain, for samples the fast path rejects.
void fallback_frame(float u, float v, vec3 pu, vec3 pv, out vec3 n, out vec3 t) {
    vec3 puu, puv, pvv;
    second_partials(u, v, puu, puv, pvv);
    // One-sided limits are taken stepping toward the patch centre.
    vec2 inward = vec2(0.5 - u, 0.5 - v);
    if (inward == vec2(0.0)) {
        inward = vec2(1.0);
    }

    n = cross(pu, pv);
    if (!(length(n) > FALLBACK_NORMAL)) {
        // First-order change of Pu x Pv stepping inward (see geometry::patch).
        n = cross(inward.x * puu + inward.y * puv, pv) + cross(pu, inward.x * puv + inward.y * pvv);
    }
    if (!(length(n) > FALLBACK_NORMAL)) {
        vec2 step = INWARD_STEP * inward / length(inward);
        vec3 pu_in, pv_in;
        partials(u + step.x, v + step.y, pu_in, pv_in);
        n = cross(pu_in, pv_in);
    }
    if (!(length(n) > FALLBACK_NORMAL)) {
        // Control hull diagonals, as OpenSubdiv does.
        n = cross((P(3, 3) - P(0, 0)) * in_unit, (P(3, 0) - P(0, 3)) * in_unit);
    }
    n = length(n) > 0.0 ? normalize(n) : vec3(0.0, 0.0, 1.0);

    t = pu - n * dot(n, pu);
    if (!(length(t) > FALLBACK_TANGENT)) {
        vec3 pu_inward = inward.x * puu + inward.y * puv;
        t = pu_inward - n * dot(n, pu_inward);
    }
    if (!(length(t) > FALLBACK_TANGENT)) {
        vec3 pv_flat = pv - n * dot(n, pv);
        t = cross(pv_flat, n);
    }
    t = length(t) > FALLBACK_TANGENT ? normalize(t) : any_orthonormal(n);
}

bool same4(vec3 a, vec3 b, vec3 c, vec3 d) {
    return a == b && b == c && c == d;
}

void main() {
    float u = gl_TessCoord.x;
    float v = gl_TessCoord.y;
    float bu3[4], bu2[3], bu1[2], bv3[4], bv2[3], bv1[2];
    bases(u, bu3, bu2, bu1);
    bases(v, bv3, bv2, bv1);

    precise vec3 position = position_at(bu3, bv3);
    // A collapsed edge is one point, bit for bit (as the CPU's collapsed rows): its triangles
    // have exactly zero area, and every patch meeting there agrees on it.
    if ((v == 0.0 || v == 1.0)) {
        int r = v == 0.0 ? 0 : 3;
        if (same4(P(r, 0), P(r, 1), P(r, 2), P(r, 3))) {
            position = P(r, 0);
        }
    }
    if ((u == 0.0 || u == 1.0)) {
        int c = u == 0.0 ? 0 : 3;
        if (same4(P(0, c), P(1, c), P(2, c), P(3, c))) {
            position = P(0, c);
        }
    }

    vec3 pu, pv;
    partials(u, v, pu, pv);
    vec3 c = cross(pu, pv);
    vec3 n, t;
    if (dot(c, c) > FALLBACK_NORMAL * FALLBACK_NORMAL && dot(pu, pu) > FALLBACK_TANGENT * FALLBACK_TANGENT) {
        // The CPU's fast path: N ⟂ Pu, so |Pu - N (N.Pu)| is |Pu| to rounding.
        n = c / sqrt(dot(c, c));
        t = (pu - n * dot(n, pu)) / sqrt(dot(pu, pu));
    } else {
        fallback_frame(u, v, pu, pv, n, t);
    }

    out_world_position = position;
    out_normal = n;
    out_tangent = vec4(t, 1.0);
    out_texcoord = vec2(u, 1.0 - v);
    out_color = vec4(1.0);
    out_texcoord1 = out_texcoord;
    gl_Position = frame.view_proj * vec4(position, 1.0);

#ifdef CAPTURE
    uint slot = atomicAdd(capture.count, 1u);
    if (slot < capture.capacity) {
        capture.records[2u * slot] = vec4(position, float(gl_PrimitiveID));
        capture.records[2u * slot + 1u] = vec4(u, v, 0.0, 0.0);
    }
#endif
}
