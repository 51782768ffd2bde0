#version 460
// Vertex stage for CPU-tessellated patch meshes and glTF meshes. A vertex is placed by its
// instance's model-to-world rows: the copy's transform for an instanced mesh (glTF
// EXT_mesh_gpu_instancing), the identity for every other mesh, whose vertices are in world
// space already (the identity changes no bit: products by 1, sums with 0). Then the camera's
// view-projection. The vertex is geometry::PackedVertex (28 bytes); its normal and tangent are
// decoded here.
#extension GL_GOOGLE_include_directive : require
#include "frame.glsl"

layout(location = 0) in vec3 in_position;
// Octahedral coordinates as 16-bit integers: normal (x, y), tangent (z, w); w also carries the
// tangent's handedness as its sign, its magnitude 16384 + 16383 v (geometry::packed_vertex).
layout(location = 1) in ivec4 in_frame;
layout(location = 2) in vec2 in_texcoord;
// Linear RGBA (glTF COLOR_0), UNORM16; white for meshes without colours (a stride-0 binding).
layout(location = 4) in vec4 in_color;
// glTF TEXCOORD_1, in a binding of its own; zero for meshes without it (a stride-0 binding).
layout(location = 5) in vec2 in_texcoord1;
// The instance's transform, rows 0..2 of its affine matrix (render::mesh::Instance), read per
// instance; its linear part never mirrors (the loader gives mirrored copies a mirrored mesh).
layout(location = 6) in vec4 in_row0;
layout(location = 7) in vec4 in_row1;
layout(location = 8) in vec4 in_row2;

layout(location = 0) out vec3 out_world_position;
layout(location = 1) out vec3 out_normal;
#ifdef PLAIN_VARYINGS
// mesh.vert.plain (build.rs): the interface is the position and normal alone, for variants
// whose paths read nothing else (`ShaderPaths::reads_position_and_normal_only`). llvmpipe
// copies every declared output through clipping and setup, written or not, so the others are
// private variables here, and mesh.frag.plain does not declare them as inputs.
vec4 out_tangent;
vec2 out_texcoord;
vec4 out_color;
vec2 out_texcoord1;
#else
layout(location = 2) out vec4 out_tangent;
layout(location = 3) out vec2 out_texcoord;
layout(location = 4) out vec4 out_color;
layout(location = 5) out vec2 out_texcoord1;
#endif

// Which outputs to write: the fragment variant's paths (render::uniforms::ShaderPaths, the same
// specialization constant as mesh.frag's). An output the fragment variant does not read is left
// unwritten, so a CPU driver does not carry it through clipping and setup: the tangent only for
// the normal map, the texture coordinates for any lookup, the colour for vertex colours.
layout(constant_id = 0) const uint SHADER_PATHS = 0xFFFFFFFFu;
// mesh.frag's FLAG_* lookups: Toksvig, base colour, emissive, occlusion, the normal map, the
// lighting texture and the specular textures.
const uint LOOKUP_PATHS = 1u | 2u | 32u | 64u | (3u << 7) | 512u | 16384u;
const bool WRITES_TANGENT = (SHADER_PATHS & (3u << 7)) != 0u;
const bool WRITES_TEXCOORDS = (SHADER_PATHS & LOOKUP_PATHS) != 0u;
const bool WRITES_COLOR = (SHADER_PATHS & 1024u) != 0u;

// The direction at octahedral coordinates e in [-1, 1]^2, not yet of unit length: the upper
// half of the octahedron as it is, the lower half unfolded back across the square's diagonals.
vec3 octahedral_direction(vec2 e) {
    vec3 v = vec3(e, 1.0 - abs(e.x) - abs(e.y));
    float fold = max(-v.z, 0.0);
    v.x += v.x >= 0.0 ? -fold : fold;
    v.y += v.y >= 0.0 ? -fold : fold;
    return v;
}

void main() {
    vec4 position = vec4(in_position, 1.0);
    vec3 world = vec3(dot(in_row0, position), dot(in_row1, position), dot(in_row2, position));
    // The linear part's rows a, b, c. A surface direction (the tangent) maps by them; a normal
    // by the cofactor matrix, rows b × c, c × a, a × b: det · the inverse transpose, which
    // points the same way for a transform that does not mirror. Normalised here, not in the
    // fragment shader: interpolating vectors of different lengths would weight the triangle's
    // corners unevenly.
    vec3 a = in_row0.xyz, b = in_row1.xyz, c = in_row2.xyz;
    vec3 n = octahedral_direction(vec2(in_frame.xy) / 32767.0);
    out_world_position = world;
    out_normal = normalize(vec3(dot(cross(b, c), n), dot(cross(c, a), n), dot(cross(a, b), n)));
    if (WRITES_TANGENT) {
        vec2 tangent_oct =
            vec2(float(in_frame.z) / 32767.0, float(abs(in_frame.w) - 16384) / 16383.0);
        float handedness = in_frame.w < 0 ? -1.0 : 1.0;
        vec3 t = octahedral_direction(tangent_oct);
        out_tangent = vec4(normalize(vec3(dot(a, t), dot(b, t), dot(c, t))), handedness);
    }
    if (WRITES_TEXCOORDS) {
        out_texcoord = in_texcoord;
        out_texcoord1 = in_texcoord1;
    }
    if (WRITES_COLOR) {
        out_color = in_color;
    }
    gl_Position = frame.view_proj * vec4(world, 1.0);
#ifdef POINTS
    // mesh.vert.points (build.rs), for glTF POINTS: a pipeline drawing a point list must say
    // how large its points are (Vulkan without maintenance5 leaves the size undefined
    // otherwise); glTF gives points no size, and one pixel is what its viewers draw. Only this
    // variant declares the output, so the triangle and line pipelines carry nothing more.
    gl_PointSize = 1.0;
#endif
}
