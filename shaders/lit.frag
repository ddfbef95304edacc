// lit.frag: light a flat-shaded facet with a key light, a fill light and ambient.
//
// variant: derivatives -DDERIVATIVE_NORMALS
// variant: shadows -DSHADOWS
// variant: derivatives_shadows -DDERIVATIVE_NORMALS -DSHADOWS
// variant: motion -DMOTION_VECTORS
// variant: derivatives_motion -DDERIVATIVE_NORMALS -DMOTION_VECTORS
// variant: shadows_motion -DSHADOWS -DMOTION_VECTORS
// variant: derivatives_shadows_motion -DDERIVATIVE_NORMALS -DSHADOWS -DMOTION_VECTORS
//
// Inputs:  location 0 `g_world` (world position), location 1 `g_joint` (flat),
//          location 2 `g_normal` (flat, from flat.geom). The `derivatives` variant, for devices
//          without geometry shaders, takes its inputs straight from skin.vert and has no
//          `g_normal`: it rebuilds the facet normal from the screen-space derivatives of the
//          world position, which are constant across a triangle.
//          push constants `Push` (common.glsl): lights, colour mode, ground cell size.
//          The `shadows` variants also read the key light's shadow map at set 2
//          (shadow.glsl); without them the shader is exactly what it was before shadows.
// Outputs: location 0 `color`, linear RGB into an sRGB attachment. The `motion` variants also
//          write location 1, the screen-space velocity in pixels (now minus the frame before,
//          x right, y down) into an RG16F or RG32F attachment, from inputs 3 and 4 (motion.glsl).
#version 450
#extension GL_GOOGLE_include_directive : require
#include "common.glsl"
#include "normal.glsl"
#ifdef SHADOWS
#include "shadow.glsl"
#endif

layout(location = 0) in vec3 g_world;
layout(location = 1) flat in uint g_joint;
#ifndef DERIVATIVE_NORMALS
layout(location = 2) flat in vec3 g_normal;
#endif

layout(location = 0) out vec4 color;
#ifdef MOTION_VECTORS
layout(location = 3) in vec3 g_pixel_now;
layout(location = 4) in vec3 g_pixel_before;
layout(location = 1) out vec2 velocity;
#endif

void main() {
#ifdef DERIVATIVE_NORMALS
    // Vulkan's framebuffer is y-down, so this order (dFdy first) faces the viewer, whichever
    // way the triangle is wound: this path is two-sided by construction.
    vec3 n = flat_normal(dFdy(g_world), dFdx(g_world));
#else
    // POI 13: two-sided: seen from behind (a lone triangle, an open or inconsistently wound mesh),
    // a face is lit as its other side, with the flipped normal. Counter-clockwise corners are
    // the front (pipeline.rs); a closed mesh's back faces are hidden by the depth test.
    vec3 n = gl_FrontFacing ? g_normal : -g_normal;
#endif
    vec3 up = pc.up_cell.xyz;

    vec3 base;
    if (g_joint == GROUND_JOINT) {
        // Checkerboard in the plane: drop the up component so the cells do not flicker where
        // the plane sits on a cell boundary.
        vec3 q = floor((g_world - dot(g_world, up) * up) / pc.up_cell.w);
        base = mod(q.x + q.y + q.z, 2.0) < 0.5 ? vec3(0.42) : vec3(0.30);
    } else if (pc.color_mode == COLOR_JOINTS) {
        base = joint_color(g_joint); // the joint each vertex was bound to (--color joints)
    } else {
        base = vec3(0.80, 0.62, 0.48); // clay
    }

    float key = max(dot(n, pc.key_light.xyz), 0.0) * pc.key_light.w;
#ifdef SHADOWS
    key *= key_visibility(g_world, n); // the key light only: fill and sky are not shadowed
#endif
    float fill = max(dot(n, pc.fill_light.xyz), 0.0) * pc.fill_light.w;
    // A little sky from above, a little less from below: tells up from down at a glance.
    float sky = pc.ambient * (0.75 + 0.25 * dot(n, up));
    color = vec4(base * (key + fill + sky), 1.0);
#ifdef MOTION_VECTORS
    // The perspective divide of motion.glsl's pixel positions, per fragment.
    velocity = g_pixel_now.xy / g_pixel_now.z - g_pixel_before.xy / g_pixel_before.z;
#endif
}
