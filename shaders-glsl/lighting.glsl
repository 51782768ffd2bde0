// The lecture's lighting model, per fragment, in linear space (docs/conventions.md, "Lighting"):
//   l = normalize(light.position - p)   v = normalize(camera.position - p)   h = normalize(l + v)
//   c += light.color * step(0, n.l) * (albedo * (n.l) + specular * pow(max(n.h, 0), shininess))
//   c += ambient * albedo
// `n` must be unit length; callers re-normalise interpolated normals (one of the lecture's errata).
// `specular` is a colour: the lecture's white highlight for scene materials, a metal's own colour
// for glTF metals (`specular_color` below).

// How many of frame.light_positions to add up: a specialization constant, the scene's light count
// (render::lit_pipeline says why it is not a uniform).
layout(constant_id = 1) const uint LIGHT_COUNT = 1u;

// Each light's linear colour, specialization constants 2 + 3k .. 4 + 3k for light k: fixed
// when the renderer is built, like the count, while the positions move in frame.light_positions
// (render::lit_pipeline says why). GLSL has no arrays of specialization constants, so
// `light_color` picks light i's; with i a constant in the unrolled loop it folds away.
#if MAX_LIGHTS != 8
#error "lighting.glsl declares the colours of eight lights: declare MAX_LIGHTS of them"
#endif
layout(constant_id = 2) const float LIGHT0_R = 1.0;
layout(constant_id = 3) const float LIGHT0_G = 1.0;
layout(constant_id = 4) const float LIGHT0_B = 1.0;
layout(constant_id = 5) const float LIGHT1_R = 1.0;
layout(constant_id = 6) const float LIGHT1_G = 1.0;
layout(constant_id = 7) const float LIGHT1_B = 1.0;
layout(constant_id = 8) const float LIGHT2_R = 1.0;
layout(constant_id = 9) const float LIGHT2_G = 1.0;
layout(constant_id = 10) const float LIGHT2_B = 1.0;
layout(constant_id = 11) const float LIGHT3_R = 1.0;
layout(constant_id = 12) const float LIGHT3_G = 1.0;
layout(constant_id = 13) const float LIGHT3_B = 1.0;
layout(constant_id = 14) const float LIGHT4_R = 1.0;
layout(constant_id = 15) const float LIGHT4_G = 1.0;
layout(constant_id = 16) const float LIGHT4_B = 1.0;
layout(constant_id = 17) const float LIGHT5_R = 1.0;
layout(constant_id = 18) const float LIGHT5_G = 1.0;
layout(constant_id = 19) const float LIGHT5_B = 1.0;
layout(constant_id = 20) const float LIGHT6_R = 1.0;
layout(constant_id = 21) const float LIGHT6_G = 1.0;
layout(constant_id = 22) const float LIGHT6_B = 1.0;
layout(constant_id = 23) const float LIGHT7_R = 1.0;
layout(constant_id = 24) const float LIGHT7_G = 1.0;
layout(constant_id = 25) const float LIGHT7_B = 1.0;

vec3 light_color(uint i) {
    if (i == 0u) return vec3(LIGHT0_R, LIGHT0_G, LIGHT0_B);
    if (i == 1u) return vec3(LIGHT1_R, LIGHT1_G, LIGHT1_B);
    if (i == 2u) return vec3(LIGHT2_R, LIGHT2_G, LIGHT2_B);
    if (i == 3u) return vec3(LIGHT3_R, LIGHT3_G, LIGHT3_B);
    if (i == 4u) return vec3(LIGHT4_R, LIGHT4_G, LIGHT4_B);
    if (i == 5u) return vec3(LIGHT5_R, LIGHT5_G, LIGHT5_B);
    if (i == 6u) return vec3(LIGHT6_R, LIGHT6_G, LIGHT6_B);
    return vec3(LIGHT7_R, LIGHT7_G, LIGHT7_B);
}

struct Material {
    vec3 albedo;   // the diffuse colour
    float ambient;
    vec3 specular; // the highlight's colour times its strength
    float shininess;
};

vec3 shade_blinn_phong(vec3 p, vec3 n, Material m) {
    vec3 v = normalize(frame.camera_position.xyz - p);
    vec3 c = m.ambient * m.albedo;
    for (uint i = 0u; i < LIGHT_COUNT; ++i) {
        vec3 l = normalize(frame.light_positions[i].xyz - p);
        vec3 h = normalize(l + v);
        float n_dot_l = dot(n, l);
        float lit = step(0.0, n_dot_l);
        vec3 diffuse = m.albedo * n_dot_l;
        vec3 highlight = m.specular * pow(max(dot(n, h), 0.0), m.shininess);
        c += light_color(i) * lit * (diffuse + highlight);
    }
    return c;
}

// The Blinn-Phong exponent of a glTF roughness (alpha = roughness^2):
//   s = 2 / alpha^2 - 2, clamped to [1, 1024] (1024 where alpha = 0).
float shininess_of_roughness(float roughness) {
    roughness = clamp(roughness, 0.0, 1.0);
    float alpha = roughness * roughness;
    return alpha > 0.0 ? clamp(2.0 / (alpha * alpha) - 2.0, 1.0, 1024.0) : 1024.0;
}

// The highlight's strength F0 (s + 8) / 8 of normalised Blinn-Phong, F0 = f + (1 - f) metallic
// (f the dielectric F0): the mapping's strength for exponent s.
float normalised_strength(float metallic, float shininess, float dielectric_f0) {
    float f0 = dielectric_f0 + (1.0 - dielectric_f0) * clamp(metallic, 0.0, 1.0);
    return f0 * (shininess + 8.0) / 8.0;
}

// glTF metallic-roughness as the terms above (docs/gltf.md; scene::gltf_load::blinn_phong_of is
// the same formula on the CPU, for materials without a texture), with alpha = roughness^2:
//   shininess s = 2 / alpha^2 - 2, clamped to [1, 1024] (1024 where alpha = 0),
//   specular strength F0 (s + 8) / 8 with F0 = f + (1 - f) metallic, f the dielectric F0
//   (0.04 at glTF's default ior 1.5; KHR_materials_ior's ((ior - 1) / (ior + 1))^2).
// Returns (specular strength, shininess); `specular_color` and `diffuse_color` take the base
// colour's share.
vec2 metallic_roughness_terms(float metallic, float roughness, float dielectric_f0) {
    float shininess = shininess_of_roughness(roughness);
    return vec2(normalised_strength(metallic, shininess, dielectric_f0), shininess);
}

// glTF KHR_materials_pbrSpecularGlossiness as a Material (docs/gltf.md): the same exponent of
// roughness = 1 - glossiness, a highlight F0 (s + 8) / 8 whose colour F0 is the specular colour
// itself, and the extension's diffuse colour, diffuse * (1 - max(F0)): what a surface reflects
// specularly it does not scatter. `diffuse` is the base colour (the extension's diffuse factor
// times its texture and the vertex colour).
Material specular_glossiness_material(vec3 diffuse, vec3 specular, float glossiness,
                                      float ambient) {
    vec3 f0 = clamp(specular, 0.0, 1.0);
    float shininess = shininess_of_roughness(1.0 - clamp(glossiness, 0.0, 1.0));
    float kept = 1.0 - max(f0.r, max(f0.g, f0.b));
    return Material(diffuse * kept, ambient, f0 * ((shininess + 8.0) / 8.0), shininess);
}

// A metal reflects no diffuse light: the diffuse colour is the base colour times 1 - metallic.
vec3 diffuse_color(vec3 base, float metallic) {
    return base * (1.0 - clamp(metallic, 0.0, 1.0));
}

// The highlight's colour: glTF's reflectance at normal incidence is mix(f, base, metallic) per
// channel (f the dielectric F0), white for a dielectric and the base colour for a metal. With the
// strength above carrying F0 = f + (1 - f) metallic (its value for a white base), the colour
// that multiplies it is mix(1, base, t) with t = metallic / F0: strength * mix(1, base, t)
// = (s + 8) / 8 * mix(f, base, metallic). A scene material has metallic 0: a white highlight.
// A coloured dielectric reflectance (KHR_materials_specular) is f * tint per channel, f its
// largest channel and tint's largest 1: the same algebra gives mix(tint, base, t).
vec3 specular_color(float strength, vec3 base, float metallic, float dielectric_f0,
                    vec3 dielectric_tint) {
    metallic = clamp(metallic, 0.0, 1.0);
    float f0 = dielectric_f0 + (1.0 - dielectric_f0) * metallic;
    // ior 1 reflects nothing: no highlight to tint (its strength is 0).
    float t = f0 > 0.0 ? metallic / f0 : 0.0;
    return strength * mix(dielectric_tint, base, t);
}
