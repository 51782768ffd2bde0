// The lecture's lighting model, per fragment, in linear space (docs/conventions.md, "Lighting"):
//   l = normalize(light.position - p)   v = normalize(camera.position - p)   h = normalize(l + v)
//   c += light.color * step(0, n.l) * (albedo * (n.l) + specular * pow(max(n.h, 0), shininess))
//   c += ambient * albedo
// `n` must be unit length; callers re-normalise interpolated normals (one of the lecture's errata).
// `specular` is a colour: the lecture's white highlight for scene materials, a metal's own colour
// for glTF metals (`specular_color` below).

// How many of frame.lights to add up: a specialization constant, the scene's light count
// (render::lit_pipeline says why it is not a uniform).
layout(constant_id = 1) const uint LIGHT_COUNT = 1u;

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
        vec3 l = normalize(frame.lights[i].position.xyz - p);
        vec3 h = normalize(l + v);
        float n_dot_l = dot(n, l);
        float lit = step(0.0, n_dot_l);
        vec3 diffuse = m.albedo * n_dot_l;
        vec3 highlight = m.specular * pow(max(dot(n, h), 0.0), m.shininess);
        c += frame.lights[i].color.rgb * lit * (diffuse + highlight);
    }
    return c;
}

// glTF metallic-roughness as the terms above (docs/gltf.md; scene::gltf_load::blinn_phong_of is
// the same formula on the CPU, for materials without a texture), with alpha = roughness^2:
//   shininess s = 2 / alpha^2 - 2, clamped to [1, 1024] (1024 where alpha = 0),
//   specular strength F0 (s + 8) / 8 with F0 = 0.04 + 0.96 metallic.
// Returns (specular strength, shininess); `specular_color` and `diffuse_color` take the base
// colour's share.
vec2 metallic_roughness_terms(float metallic, float roughness) {
    metallic = clamp(metallic, 0.0, 1.0);
    roughness = clamp(roughness, 0.0, 1.0);
    float alpha = roughness * roughness;
    float shininess = alpha > 0.0 ? clamp(2.0 / (alpha * alpha) - 2.0, 1.0, 1024.0) : 1024.0;
    float f0 = 0.04 + 0.96 * metallic;
    return vec2(f0 * (shininess + 8.0) / 8.0, shininess);
}

// A metal reflects no diffuse light: the diffuse colour is the base colour times 1 - metallic.
vec3 diffuse_color(vec3 base, float metallic) {
    return base * (1.0 - clamp(metallic, 0.0, 1.0));
}

// The highlight's colour: glTF's reflectance at normal incidence is mix(0.04, base, metallic) per
// channel, white for a dielectric and the base colour for a metal. With the strength above
// carrying F0 = 0.04 + 0.96 metallic (its value for a white base), the colour that multiplies it
// is mix(1, base, t) with t = metallic / F0: strength * mix(1, base, t)
// = (s + 8) / 8 * mix(0.04, base, metallic). A scene material has metallic 0: a white highlight.
vec3 specular_color(float strength, vec3 base, float metallic) {
    metallic = clamp(metallic, 0.0, 1.0);
    float t = metallic / (0.04 + 0.96 * metallic);
    return strength * mix(vec3(1.0), base, t);
}
