// skin.vert: a joint-space vertex -> world space, by its joint's matrix. This is the skinning.
//
// variant: static -DSTATIC_WORLD
// variant: capture -DCAPTURE_WORLD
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
#version 450
#extension GL_GOOGLE_include_directive : require
#include "common.glsl"
#ifndef STATIC_WORLD
#include "skinning.glsl" // the palette block (set 0, binding 0) and skin_rigid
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

void main() {
#ifdef STATIC_WORLD
    vec3 world = position;
#else
    // Skinning is one matrix product (skinning.glsl, skin_rigid).
    vec3 world = skin_rigid(position, joint);
#endif
#ifdef CAPTURE_WORLD
    captured_world[gl_VertexIndex] = vec4(world, 1.0);
#endif
    v_world = world;
    v_joint = joint;
    gl_Position = pc.clip_from_world * vec4(world, 1.0);
}
