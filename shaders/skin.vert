// skin.vert: a joint-space vertex -> world space, by its joint's matrix. This is the skinning.
//
// variant: static -DSTATIC_WORLD
// variant: capture -DCAPTURE_WORLD
// variant: motion -DMOTION_VECTORS
// variant: static_motion -DSTATIC_WORLD -DMOTION_VECTORS
// variant: capture_motion -DCAPTURE_WORLD -DMOTION_VECTORS
//
// Inputs:  location 0 `position` (vec3) and location 1 `joint` (uint): `vkskin::mesh::SkinVertex`,
//            uploaded once. In the `static` variant `position` is already in world space
//            (the static benchmark, `--skinning cpu`, and the ground plane).
//          set 0 binding 0, skinning.glsl's palette: one world_from_joint matrix per joint,
//            `glam::Mat4`, rewritten every frame (`gpu::pass::SkinPass::write_palette`).
//          push constants `Push` (common.glsl): the camera.
// Outputs: location 0 `v_world` (world position), location 1 `v_joint` (flat), gl_Position.
//          The `capture` variant also stores each world position at set 1 binding 0, so the
//          derivative-normal path (which has no geometry stage to capture from) can be tested.
//          The `motion` variants (`--motion-vectors`, motion.glsl) also skin the vertex with the
//          previous frame's palette (set 3; the `static` one keeps it where it is: the ground
//          moves only with the camera) and output, at locations 3 and 4, its pixel position now
//          and the frame before (times w: motion.glsl says why); lit.frag's `motion` variant
//          turns them into a velocity. `capture_motion` stores that velocity per vertex instead
//          of the world position (set 1), for the tests.
#version 450
#extension GL_GOOGLE_include_directive : require
#include "common.glsl"
#ifndef STATIC_WORLD
#include "skinning.glsl" // the palette block (set 0, binding 0) and skin_rigid
#endif
#ifdef MOTION_VECTORS
#include "motion.glsl" // set 3: the previous camera and palette
#endif

layout(location = 0) in vec3 position;
layout(location = 1) in uint joint;

#ifdef CAPTURE_WORLD
layout(std430, set = 1, binding = 0) writeonly buffer Captured {
    vec4 captured_world[]; // indexed like the vertex buffer; vec4 keeps std430 padding explicit
};
#endif

layout(location = 0) out vec3 v_world;
layout(location = 1) flat out uint v_joint;
#ifdef MOTION_VECTORS
layout(location = 3) out vec3 v_pixel_now;
layout(location = 4) out vec3 v_pixel_before;

// The point moved by a joint matrix: skin_rigid's product, for either palette.
vec3 motion_rigid(mat4 m, vec3 p) {
    precise vec3 q = (m * vec4(p, 1.0)).xyz;
    return q;
}
#endif

void main() {
#ifdef STATIC_WORLD
    vec3 world = position;
#else
    // Skinning is one matrix product (skinning.glsl, skin_rigid).
    vec3 world = skin_rigid(position, joint);
#endif
#ifdef MOTION_VECTORS
    // POI 36: the same vertex through last frame's palette and camera; both sides computed by
    // the same code, so a vertex that did not move gets a velocity of exactly zero.
#ifdef STATIC_WORLD
    vec3 now = position, before = position;
#else
    vec3 now = motion_rigid(vkskin_palette[joint], position);
    vec3 before = motion_rigid(motion.previous_palette[joint], position);
#endif
    precise vec4 now_clip = pc.clip_from_world * vec4(now, 1.0);
    precise vec4 before_clip = motion.previous_clip_from_world * vec4(before, 1.0);
    v_pixel_now = motion_pixel_w(now_clip);
    v_pixel_before = motion_pixel_w(before_clip);
#endif
#if defined(CAPTURE_WORLD) && defined(MOTION_VECTORS)
    captured_world[gl_VertexIndex] = vec4(v_pixel_now.xy / v_pixel_now.z - v_pixel_before.xy / v_pixel_before.z, 0.0, 1.0);
#elif defined(CAPTURE_WORLD)
    captured_world[gl_VertexIndex] = vec4(world, 1.0);
#endif
    v_world = world;
    v_joint = joint;
    gl_Position = pc.clip_from_world * vec4(world, 1.0);
}
