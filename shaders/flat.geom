// flat.geom: each triangle's face normal, normalize(cross(w1 - w0, w2 - w0)), in world space.
//
// variant: capture -DCAPTURE_XFB
// variant: motion -DMOTION_VECTORS
//
// Inputs:  the three corners from skin.vert: location 0 `v_world`, location 1 `v_joint`.
// Outputs: the same triangle, each corner carrying the one face normal: location 0 `g_world`,
//          location 1 `g_joint` (flat), location 2 `g_normal` (flat).
//          The `capture` variant also records every emitted corner into transform-feedback
//          buffer 0 as { vec3 world; vec3 normal; } (24 bytes): `gpu::capture`.
//          The `motion` variant passes on the vertex stage's locations 3 and 4 (the pixel
//          positions now and the frame before, motion.glsl), corner by corner.
//
// Counter-clockwise triangles (OBJ's convention) get normals that point out of the surface.
#version 450
#extension GL_GOOGLE_include_directive : require
#include "normal.glsl"

layout(triangles) in;
layout(triangle_strip, max_vertices = 3) out;

layout(location = 0) in vec3 v_world[];
layout(location = 1) flat in uint v_joint[];
#ifdef MOTION_VECTORS
layout(location = 3) in vec3 v_pixel_now[];
layout(location = 4) in vec3 v_pixel_before[];
layout(location = 3) out vec3 g_pixel_now;
layout(location = 4) out vec3 g_pixel_before;
#endif

#ifdef CAPTURE_XFB
layout(xfb_buffer = 0, xfb_stride = 24) out;
layout(location = 0, xfb_buffer = 0, xfb_offset = 0) out vec3 g_world;
layout(location = 2, xfb_buffer = 0, xfb_offset = 12) flat out vec3 g_normal;
#else
layout(location = 0) out vec3 g_world;
layout(location = 2) flat out vec3 g_normal;
#endif
layout(location = 1) flat out uint g_joint;

void main() {
    // POI 12: the skinned corners are only known after skinning, so the flat normal is computed
    // here, per frame, from the world positions, never stored with the mesh.
    // normalize(cross(w1 - w0, w2 - w0)), safe for any size and the zero normal for a
    // zero-area triangle, exactly as the CPU reference does (normal.glsl says how).
    vec3 normal = flat_normal(v_world[1] - v_world[0], v_world[2] - v_world[0]);
    for (int i = 0; i < 3; ++i) {
        gl_Position = gl_in[i].gl_Position;
        g_world = v_world[i];
        g_joint = v_joint[i];
        g_normal = normal;
#ifdef MOTION_VECTORS
        g_pixel_now = v_pixel_now[i];
        g_pixel_before = v_pixel_before[i];
#endif
        EmitVertex();
    }
    EndPrimitive();
}
