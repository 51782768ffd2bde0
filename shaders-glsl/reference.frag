#version 460
// The minimal reference loop's fragment stage: the same Blinn-Phong as mesh.frag (the
// lecture's model, see docs/conventions.md) for exactly two point lights, with no textures.
// What changes per frame (the camera, the light positions) is in push constants, 112 bytes
// with the vertex stage's matrix; what is fixed for the draw (the material, the light
// colours) is specialised into the pipeline. It is what tessera's frame would cost with
// nothing but the lighting.

layout(location = 0) in vec3 in_position;
layout(location = 1) in vec3 in_normal;

layout(location = 0) out vec4 out_color;

layout(constant_id = 0) const float ALBEDO_R = 0.8;
layout(constant_id = 1) const float ALBEDO_G = 0.8;
layout(constant_id = 2) const float ALBEDO_B = 0.8;
layout(constant_id = 3) const float AMBIENT = 0.0;
layout(constant_id = 4) const float SPECULAR = 1.0;
layout(constant_id = 5) const float SHININESS = 16.0;
layout(constant_id = 6) const float LIGHT0_R = 1.0;
layout(constant_id = 7) const float LIGHT0_G = 1.0;
layout(constant_id = 8) const float LIGHT0_B = 1.0;
layout(constant_id = 9) const float LIGHT1_R = 1.0;
layout(constant_id = 10) const float LIGHT1_G = 1.0;
layout(constant_id = 11) const float LIGHT1_B = 1.0;

layout(push_constant) uniform Constants {
    layout(offset = 64) vec4 camera_position;
    vec4 light_positions[2];
} constants;

void main() {
    vec3 n = normalize(in_normal);
    // Drawn without culling, a surface is lit on the side the camera sees, as in mesh.frag.
    if (!gl_FrontFacing) {
        n = -n;
    }
    vec3 albedo = vec3(ALBEDO_R, ALBEDO_G, ALBEDO_B);
    vec3 light_colors[2] = vec3[2](vec3(LIGHT0_R, LIGHT0_G, LIGHT0_B), vec3(LIGHT1_R, LIGHT1_G, LIGHT1_B));
    vec3 v = normalize(constants.camera_position.xyz - in_position);
    vec3 c = AMBIENT * albedo;
    for (int i = 0; i < 2; ++i) {
        vec3 l = normalize(constants.light_positions[i].xyz - in_position);
        vec3 h = normalize(l + v);
        float n_dot_l = dot(n, l);
        vec3 highlight = vec3(SPECULAR * pow(max(dot(n, h), 0.0), SHININESS));
        c += light_colors[i] * step(0.0, n_dot_l) * (albedo * n_dot_l + highlight);
    }
    out_color = vec4(c, 1.0);
}
