#version 460
// Per-fragment Blinn-Phong (the lecture's "Phong shading": lighting evaluated per pixel
// from an interpolated, re-normalised normal rather than interpolated vertex colours),
// with an optional tangent-space normal map (the lecture's bump mapping).
//
// Which way round: the lecture moves l and v *into* surface space in the vertex shader.
// tessera instead moves the sampled normal *out* of surface space, per fragment: with up to
// eight point lights, taking l into surface space per vertex would cost 8 extra varyings,
// and the frame is rebuilt here from the interpolated T and N (Gram-Schmidt) so it stays
// orthonormal however far interpolation has pulled the vertex frames apart. The result
// is the same dot products (an orthonormal change of basis preserves them).
#extension GL_GOOGLE_include_directive : require
#include "frame.glsl"
#include "lighting.glsl"

layout(location = 0) in vec3 in_world_position;
layout(location = 1) in vec3 in_normal;
#ifdef PLAIN_VARYINGS
// mesh.frag.plain, beside mesh.vert.plain: only the position and normal come in. The paths
// that read the rest are not in the variants drawn through it (SHADER_PATHS), so these
// stand-ins are never read.
const vec4 in_tangent = vec4(1.0, 0.0, 0.0, 1.0);
const vec2 in_texcoord = vec2(0.0);
const vec4 in_color = vec4(1.0);
const vec2 in_texcoord1 = vec2(0.0);
#else
layout(location = 2) in vec4 in_tangent; // xyz: T, w: handedness
layout(location = 3) in vec2 in_texcoord;
layout(location = 4) in vec4 in_color; // linear vertex colour (glTF COLOR_0), else white
layout(location = 5) in vec2 in_texcoord1; // glTF TEXCOORD_1, else zero
#endif

// Set 1: the object's material textures (a 1x1 flat map for objects without one).
layout(set = 1, binding = 0) uniform sampler2D normal_map;
layout(set = 1, binding = 1) uniform sampler2D toksvig_length; // |Na| of the filtered normal
// sRGB format: the sampler returns linear colour (a 1x1 white for objects without one).
layout(set = 1, binding = 2) uniform sampler2D base_color;
// glTF emissiveTexture (its factor is a push constant) and occlusion (red, strength baked in):
// both sRGB.
layout(set = 1, binding = 3) uniform sampler2D emissive;
layout(set = 1, binding = 4) uniform sampler2D occlusion;
// The lighting texture (render::material::FragmentLighting): glTF metallicRoughnessTexture (G
// roughness, B metallic, linear: a UNORM format) or specularGlossinessTexture (RGB the specular
// colour, sRGB; A glossiness, linear: exactly what an sRGB format decodes).
layout(set = 1, binding = 6) uniform sampler2D lighting_texture;
// glTF KHR_materials_specular's specularTexture (its alpha, linear: a UNORM format) and
// specularColorTexture (RGB, sRGB).
layout(set = 1, binding = 7) uniform sampler2D specular_texture;
layout(set = 1, binding = 8) uniform sampler2D specular_color_texture;

// Which coordinates each texture reads (render::texture_coords): per slot, the rows of a 2x3
// transform (glTF KHR_texture_transform) and in u_row.w the set (0: TEXCOORD_0, 1: TEXCOORD_1).
struct UvReading {
    vec4 u_row;
    vec4 v_row;
};
const uint SLOT_BASE_COLOR = 0u;
const uint SLOT_NORMAL = 1u;
const uint SLOT_EMISSIVE = 2u;
const uint SLOT_OCCLUSION = 3u;
const uint SLOT_LIGHTING = 4u;
const uint SLOT_SPECULAR = 5u;
const uint SLOT_SPECULAR_COLOR = 6u;
layout(set = 1, binding = 5, std140) uniform MaterialBlock {
    UvReading readings[7];
    // Metallic-roughness: x metallicFactor, y roughnessFactor. Specular-glossiness: rgb
    // specularFactor, a glossinessFactor.
    vec4 lighting_factors;
    // rgb: the colour of the non-metallic part's reflectance at normal incidence, its largest
    // channel 1 (white but for glTF KHR_materials_specular's coloured specularColorFactor).
    vec4 dielectric_tint;
    // With flag 14 (KHR_materials_specular's textures): x specularFactor, y the reflectance of
    // the index of refraction; specular_color.rgb specularColorFactor.
    vec4 specular;
    vec4 specular_color;
} block;

layout(push_constant) uniform MaterialConstants {
    layout(offset = 0) vec4 albedo_ambient;      // rgb: base colour (linear), a: ambient factor
    layout(offset = 16) vec2 specular_shininess; // x: specular strength, y: shininess exponent
    layout(offset = 24) uint alpha;  // UNORM16 pair: base colour alpha factor, alpha cutoff
    // bit 0: Toksvig, 1: base colour texture, 2-3: alpha mode, 4: unlit, 5: emissive,
    // 6: occlusion, 7-8: normal map (0 none, 1 two channels, z rebuilt; 2 three channels),
    // 9: lighting texture (metallic-roughness: the lighting terms from it and the block's
    // factors; with 13 specular-glossiness), 10: vertex colours, 11: metallic tint, 12: emission
    // (10-12 only choose the variant, see SHADER_PATHS), 13: specular-glossiness (the lighting
    // terms from the block's factors, times the lighting texture with 9), 14: KHR_materials_specular's
    // textures (the dielectric reflectance per fragment, in place of emissive.a and the block's tint)
    layout(offset = 28) uint flags;
    layout(offset = 32) vec2 normal_uv_scale;
    layout(offset = 40) float normal_strength;
    // glTF metallic (0 for scene materials, and where the scene's keys replace the mapping):
    // darkens the diffuse colour and tints the highlight (lighting.glsl, `specular_color`).
    layout(offset = 44) float metallic;
    // rgb: emitted light (glTF emissiveFactor x emissiveStrength), times the emissive texture
    // where flag 5 says there is one; linear and unbounded. a: the dielectric F0 (glTF
    // ((ior - 1) / (ior + 1))^2, 0.04 by default), which the metallic tint needs.
    layout(offset = 48) vec4 emissive;
} material;

const uint FLAG_TOKSVIG = 1u;
const uint FLAG_BASE_COLOR = 2u;
const uint FLAG_UNLIT = 16u; // KHR_materials_unlit: the albedo as it is
const uint FLAG_EMISSIVE = 32u;
const uint FLAG_OCCLUSION = 64u;
const uint NORMAL_MAP_SHIFT = 7u;
const uint NORMAL_MAP_BITS = 3u << NORMAL_MAP_SHIFT;
const uint NORMAL_MAP_THREE_CHANNELS = 2u;
const uint FLAG_LIGHTING_TEXTURE = 512u;
const uint FLAG_VERTEX_COLORS = 1024u;
const uint FLAG_METALLIC = 2048u;
const uint FLAG_EMITS = 4096u; // an emissive factor above black
const uint FLAG_SPECULAR_GLOSSINESS = 8192u; // glTF KHR_materials_pbrSpecularGlossiness
const uint FLAG_SPECULAR_TEXTURES = 16384u; // glTF KHR_materials_specular's textures
const uint ALPHA_MASK = 1u;  // glTF alphaMode MASK: discard below the cutoff
const uint ALPHA_BLEND = 2u; // glTF alphaMode BLEND: the pipeline blends with this alpha

// Specialization constant 0: which optional code paths this pipeline variant contains, as the
// same bits as `material.flags` (render::uniforms::ShaderPaths). Each variant is built for the
// materials that need exactly those paths (render::lit_pipeline), so work a material does not
// need is not in its shader at all: a CPU driver such as llvmpipe runs the body of a branch
// that is false for the whole draw anyway, under an all-false lane mask. The paths:
// - each texture lookup;
// - the alpha test: a shader that can `discard` loses llvmpipe's early depth test, so every
//   hidden layer would be shaded for opaque materials too;
// - blending's alpha, vertex colours, the metallic tint, emission and unlit's choice:
//   arithmetic per fragment (an interpolated vec4 for the colours) that most materials do not
//   need. mesh.vert reads the constant too and writes only the outputs the variant reads.
// The flags still switch each lookup, the alpha mode and unlit per draw, so a variant with more
// paths than a material uses draws it the same; the colour, tint and emission paths give the
// same result where they are not needed (a white stand-in colour, metallic 0, black emission).
// The normal map's channel count stays a per-draw switch inside the normal-map path.
layout(constant_id = 0) const uint SHADER_PATHS = 0xFFFFFFFFu;
const bool BASE_COLOR_PATH = (SHADER_PATHS & FLAG_BASE_COLOR) != 0u;
const bool NORMAL_MAP_PATH = (SHADER_PATHS & NORMAL_MAP_BITS) != 0u;
const bool TOKSVIG_PATH = (SHADER_PATHS & FLAG_TOKSVIG) != 0u;
const bool EMISSIVE_PATH = (SHADER_PATHS & FLAG_EMISSIVE) != 0u;
const bool OCCLUSION_PATH = (SHADER_PATHS & FLAG_OCCLUSION) != 0u;
const bool LIGHTING_TEXTURE_PATH = (SHADER_PATHS & FLAG_LIGHTING_TEXTURE) != 0u;
const bool SPECULAR_GLOSSINESS_PATH = (SHADER_PATHS & FLAG_SPECULAR_GLOSSINESS) != 0u;
const bool SPECULAR_TEXTURES_PATH = (SHADER_PATHS & FLAG_SPECULAR_TEXTURES) != 0u;
const bool ALPHA_TEST_PATH = (SHADER_PATHS & (ALPHA_MASK << 2)) != 0u;
const bool ALPHA_BLEND_PATH = (SHADER_PATHS & (ALPHA_BLEND << 2)) != 0u;
const bool VERTEX_COLOR_PATH = (SHADER_PATHS & FLAG_VERTEX_COLORS) != 0u;
const bool METALLIC_PATH = (SHADER_PATHS & (FLAG_METALLIC | FLAG_LIGHTING_TEXTURE)) != 0u;
const bool UNLIT_PATH = (SHADER_PATHS & FLAG_UNLIT) != 0u;
const bool EMISSION_PATH = (SHADER_PATHS & FLAG_EMITS) != 0u;

layout(location = 0) out vec4 out_color;

// Texture coordinates of `slot`: its set, transformed.
vec2 uv_of(uint slot) {
    UvReading r = block.readings[slot];
    vec3 uv = vec3(r.u_row.w < 0.5 ? in_texcoord : in_texcoord1, 1.0);
    return vec2(dot(r.u_row.xyz, uv), dot(r.v_row.xyz, uv));
}

// Tangent-space normal from the map (docs/conventions.md): x = 2r - 1, y = 2g - 1, and for the
// two-channel formats z = sqrt(max(0, 1 - x^2 - y^2)). Strength scales x, y before z.
vec3 sample_surface_normal(vec2 uv) {
    vec4 texel = texture(normal_map, uv);
    vec2 xy = (texel.rg * 2.0 - 1.0) * material.normal_strength;
    if (((material.flags >> NORMAL_MAP_SHIFT) & 3u) == NORMAL_MAP_THREE_CHANNELS) {
        float z = texel.b * 2.0 - 1.0;
        return normalize(vec3(xy, z));
    }
    return normalize(vec3(xy, sqrt(max(0.0, 1.0 - dot(xy, xy)))));
}

void main() {
    // Interpolation shortens normals; re-normalise (the lecture's shader forgot to).
    vec3 n = normalize(in_normal);
    vec2 alpha_cutoff = unpackUnorm2x16(material.alpha);
    // glTF's base colour: factor × texture × vertex colour, alpha likewise.
    vec3 base = material.albedo_ambient.rgb;
    float alpha = alpha_cutoff.x;
    if (VERTEX_COLOR_PATH) {
        base *= in_color.rgb;
        alpha *= in_color.a;
    }
    if (BASE_COLOR_PATH && (material.flags & FLAG_BASE_COLOR) != 0u) {
        // glTF's base colour: factor (in albedo) times the texture, at its own coordinates.
        vec4 texel = texture(base_color, uv_of(SLOT_BASE_COLOR));
        base *= texel.rgb;
        alpha *= texel.a;
    }
    uint alpha_mode = (material.flags >> 2) & 3u;
    if (ALPHA_TEST_PATH && alpha_mode == ALPHA_MASK && alpha < alpha_cutoff.y) {
        discard;
    }

    bool textured_lighting =
        LIGHTING_TEXTURE_PATH && (material.flags & FLAG_LIGHTING_TEXTURE) != 0u;
    Material m;
    if (SPECULAR_GLOSSINESS_PATH && (material.flags & FLAG_SPECULAR_GLOSSINESS) != 0u) {
        // Specular colour and glossiness: the factors times the texture (white where none).
        vec4 factors = block.lighting_factors;
        if (textured_lighting) {
            factors *= texture(lighting_texture, uv_of(SLOT_LIGHTING));
        }
        m = specular_glossiness_material(base, factors.rgb, factors.a, material.albedo_ambient.a);
    } else {
        float metallic = material.metallic;
        vec2 specular_shininess = material.specular_shininess;
        float dielectric_f0 = material.emissive.a;
        vec3 dielectric_tint = block.dielectric_tint.rgb;
        bool specular_textures =
            SPECULAR_TEXTURES_PATH && (material.flags & FLAG_SPECULAR_TEXTURES) != 0u;
        if (specular_textures) {
            // KHR_materials_specular per fragment: the reflectance per channel, split as the
            // loader splits the factors' (scene::gltf_load::material::dielectric_f0) into its
            // largest channel and its colour.
            float strength = texture(specular_texture, uv_of(SLOT_SPECULAR)).a;
            vec3 colour = texture(specular_color_texture, uv_of(SLOT_SPECULAR_COLOR)).rgb;
            vec3 reflectance = block.specular.x * strength
                * min(block.specular.y * block.specular_color.rgb * colour, vec3(1.0));
            dielectric_f0 = max(reflectance.r, max(reflectance.g, reflectance.b));
            dielectric_tint = dielectric_f0 > 0.0 ? reflectance / dielectric_f0 : vec3(1.0);
        }
        if (textured_lighting) {
            // Per fragment, the formula that materials without a texture get once at load.
            vec4 texel = texture(lighting_texture, uv_of(SLOT_LIGHTING));
            metallic = block.lighting_factors.x * texel.b;
            specular_shininess =
                metallic_roughness_terms(metallic, block.lighting_factors.y * texel.g,
                                         dielectric_f0);
        } else if (specular_textures) {
            // The load's mapping of the factors (scene::gltf_load::blinn_phong_of), with this
            // fragment's reflectance.
            specular_shininess.x =
                normalised_strength(metallic, specular_shininess.y, dielectric_f0);
        }
        m = Material(
            METALLIC_PATH ? diffuse_color(base, metallic) : base,
            material.albedo_ambient.a,
            METALLIC_PATH
                ? specular_color(specular_shininess.x, base, metallic, dielectric_f0,
                                 dielectric_tint)
                : vec3(specular_shininess.x),
            specular_shininess.y);
    }

    if (NORMAL_MAP_PATH && (material.flags & NORMAL_MAP_BITS) != 0u) {
        vec2 uv = uv_of(SLOT_NORMAL) * material.normal_uv_scale;
        // Surface frame (t, b, n) with n in the third column (one of the lecture's errata).
        vec3 t = normalize(in_tangent.xyz - n * dot(n, in_tangent.xyz));
        vec3 b = cross(n, t) * in_tangent.w;
        n = normalize(mat3(t, b, n) * sample_surface_normal(uv));
        if (TOKSVIG_PATH && (material.flags & FLAG_TOKSVIG) != 0u) {
            // Toksvig: a filtered normal shorter than 1 means the bumps under this pixel
            // disagree; widen the highlight accordingly, s' = ft * s with
            // ft = |Na| / (|Na| + s (1 - |Na|)), and keep its energy, scaling strength by
            // (1 + s') / (1 + s).
            float len = max(texture(toksvig_length, uv).r, 1e-3);
            float s = m.shininess;
            float ft = len / (len + s * (1.0 - len));
            m.shininess = ft * s;
            m.specular *= (1.0 + m.shininess) / (1.0 + s);
        }
    }
    // Patches are open surfaces drawn without culling: light the side we are looking at.
    if (!gl_FrontFacing) {
        n = -n;
    }
    // The colour target is sRGB: the hardware encodes this linear value on store.
    if (OCCLUSION_PATH && (material.flags & FLAG_OCCLUSION) != 0u) {
        m.ambient *= texture(occlusion, uv_of(SLOT_OCCLUSION)).r;
    }
    vec3 color = UNLIT_PATH && (material.flags & FLAG_UNLIT) != 0u
        ? base
        : shade_blinn_phong(in_world_position, n, m);
    if (EMISSION_PATH) {
        vec3 emitted = material.emissive.rgb;
        if (EMISSIVE_PATH && (material.flags & FLAG_EMISSIVE) != 0u) {
            emitted *= texture(emissive, uv_of(SLOT_EMISSIVE)).rgb;
        }
        color += emitted;
    }
    out_color = vec4(color, ALPHA_BLEND_PATH && alpha_mode == ALPHA_BLEND ? alpha : 1.0);
}
