// shadow.glsl: how much of the key light reaches a point, from the key light's shadow map.
// Included by lit.frag's `shadows` variants only; not compiled alone.
//
// Inputs:  set 2 binding 0 `shadow_map`, the depth the key light sees (D32_SFLOAT, drawn this
//            frame by the depth-only pass, `gpu::shadow`), read through a comparison sampler:
//            `texture(shadow_map, vec3(uv, ref))` is 1 where ref <= the stored depth (lit) and
//            0 where something nearer to the light stood in the way (LESS_OR_EQUAL).
//          set 2 binding 1 `ShadowLight`: the light's matrix and the filter's sizes.
//          Rust twin: `gpu::shadow::ShadowLight` (96 bytes).
//
// Only the key light is shadowed: the fill and the ambient sky light everything, so a shadowed
// side still reads as a shape.

layout(set = 2, binding = 0) uniform sampler2DShadow shadow_map;
layout(set = 2, binding = 1) uniform ShadowLight {
    mat4 light_from_world; // the key light's orthographic view-projection (Vulkan clip space)
    vec4 light_dir;        // xyz: unit direction towards the key light (world); w: unused
    vec4 sizes;            // x: one texel of the map, in uv; y: one texel, in world units;
                           // z: the normal offset, in texels; w: the receiver slope bias, in
                           // depth units of one texel
} shadow_light;

// POI 35: a shadow test is one comparison of two depths seen from the light: this point's, and
// the nearest the light saw along the same ray. The percentage-closer filter (PCF) averages 3x3
// such comparisons (each one already 2x2 with a LINEAR comparison sampler), so the edge is a
// soft ramp, not stair steps of map texels.
float key_visibility(vec3 world, vec3 n) {
    vec3 l = shadow_light.light_dir.xyz;
    float cos_l = clamp(dot(n, l), 0.0, 1.0);
    // Acne: a lit surface compared against its own depth, rounded to the map's texels, shadows
    // itself in stripes wherever it is not square to the light. Two cures, both growing with the
    // slope: move the point out along its normal by a texel or so (the normal offset: the
    // further from square, the more), and compare a little nearer (the slope bias, below).
    float sin_l = sqrt(1.0 - cos_l * cos_l);
    vec3 p = world + n * (shadow_light.sizes.y * shadow_light.sizes.z * sin_l);
    vec4 clip = shadow_light.light_from_world * vec4(p, 1.0);
    vec3 ndc = clip.xyz / clip.w; // orthographic: w is 1, the division is exact
    vec2 uv = ndc.xy * 0.5 + 0.5; // Vulkan's y-down clip space is also the map's row order
    if (any(lessThan(uv, vec2(0.0))) || any(greaterThan(uv, vec2(1.0)))) {
        return 1.0; // outside the map: nothing the light saw stands in the way
    }
    float tan_l = sin_l / max(cos_l, 0.05);
    // Beyond the light's far plane every caster is nearer (clamped to 1, it compares as
    // shadowed only behind a caster); before its near plane there is none.
    float depth = clamp(ndc.z - shadow_light.sizes.w * min(tan_l, 20.0), 0.0, 1.0);
    float texel = shadow_light.sizes.x;
    float sum = 0.0;
    for (int y = -1; y <= 1; ++y) {
        for (int x = -1; x <= 1; ++x) {
            sum += texture(shadow_map, vec3(uv + vec2(x, y) * texel, depth));
        }
    }
    return sum / 9.0;
}
