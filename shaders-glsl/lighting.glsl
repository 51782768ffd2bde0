// The lecture's lighting model, per fragment, in linear space (docs/conventions.md, "Lighting"):
//   l = normalize(light.position - p)   v = normalize(camera.position - p)   h = normalize(l + v)
//   c += light.color * step(0, n.l) * (albedo * (n.l) + specular * pow(max(n.h, 0), shininess))
//   c += ambient * albedo
// `n` must be unit length; callers re-normalise interpolated normals (one of the lecture's errata).

// How many of frame.lights to add up: a specialization constant, the scene's light count
// (render::lit_pipeline says why it is not a uniform).
layout(constant_id = 1) const uint LIGHT_COUNT = 1u;

struct Material {
    vec3 albedo;
    float ambient;
    float specular;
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
        vec3 highlight = vec3(m.specular * pow(max(dot(n, h), 0.0), m.shininess));
        c += frame.lights[i].color.rgb * lit * (diffuse + highlight);
    }
    return c;
}

// glTF metallic-roughness as the terms above (docs/gltf.md; scene::gltf_load::blinn_phong_of is
// the same formula on the CPU, for materials without a texture), with alpha = roughness^2:
//   shininess s = 2 / alpha^2 - 2, clamped to [1, 1024] (1024 where alpha = 0),
//   specular F0 (s + 8) / 8 with F0 = 0.04 + 0.96 metallic, diffuse (albedo factor) 1 - metallic.
// Returns (diffuse, specular, shininess).
vec3 metallic_roughness_terms(float metallic, float roughness) {
    metallic = clamp(metallic, 0.0, 1.0);
    roughness = clamp(roughness, 0.0, 1.0);
    float alpha = roughness * roughness;
    float shininess = alpha > 0.0 ? clamp(2.0 / (alpha * alpha) - 2.0, 1.0, 1024.0) : 1024.0;
    float f0 = 0.04 + 0.96 * metallic;
    return vec3(1.0 - metallic, f0 * (shininess + 8.0) / 8.0, shininess);
}
