// own_shader.frag: the host's fragment shader (examples/own_shader.rs). It lights the figure as
// vkskin's lit.frag does on its `derivatives` path (the facet normal from the screen-space
// derivatives of the world position, clay, a key light, a fill light and a sky term), so that
// the example can compare its picture with vkskin's pass pixel for pixel. A real host shades
// as it likes; `normal.glsl` is vkskin's (found through the same -I folder as skinning.glsl),
// used so that not one bit of the normal differs.
//
// Inputs:  location 0 `v_world`; set 0 binding 0 `Frame`, as own_shader.vert.
// Outputs: location 0 `color`, linear RGB into an sRGB attachment.
#version 450
#extension GL_GOOGLE_include_directive : require
#include "normal.glsl"

layout(std140, set = 0, binding = 0) uniform Frame {
    mat4 clip_from_world;
    vec4 key_light;
    vec4 fill_light;
    vec4 up_ambient;
} frame;

layout(location = 0) in vec3 v_world;
layout(location = 0) out vec4 color;

void main() {
    vec3 n = flat_normal(dFdy(v_world), dFdx(v_world));
    vec3 up = frame.up_ambient.xyz;
    vec3 base = vec3(0.80, 0.62, 0.48); // clay
    float key = max(dot(n, frame.key_light.xyz), 0.0) * frame.key_light.w;
    float fill = max(dot(n, frame.fill_light.xyz), 0.0) * frame.fill_light.w;
    float sky = frame.up_ambient.w * (0.75 + 0.25 * dot(n, up));
    color = vec4(base * (key + fill + sky), 1.0);
}
