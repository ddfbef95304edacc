// blend.vert: a bind-space vertex with up to four weighted joints -> world space. Linear blend
// skinning (LBS) by default; dual quaternion skinning (DQS, Kavan et al. 2007) in the `dualquat`
// variant. skin.vert (one joint per vertex, the original article's method) is the first lesson;
// read it first: this file is what it becomes when a vertex follows several joints.
//
// variant: dualquat -DDUAL_QUAT
// variant: capture -DCAPTURE_WORLD
// variant: dualquat_capture -DDUAL_QUAT -DCAPTURE_WORLD
// variant: motion -DMOTION_VECTORS
// variant: dualquat_motion -DDUAL_QUAT -DMOTION_VECTORS
// variant: capture_motion -DCAPTURE_WORLD -DMOTION_VECTORS
// variant: dualquat_capture_motion -DDUAL_QUAT -DCAPTURE_WORLD -DMOTION_VECTORS
//
// Inputs:  location 0 `position` (vec3, the vertex in bind space: the mesh as modelled),
//          location 1 `joints` (uvec4, from u16x4) and location 2 `weights` (vec4, from
//          unorm16x4, summing to 1, strongest first): `vkskin::mesh::blend::BlendVertex`, 28
//          bytes, uploaded once.
//          set 0 binding 0, skinning.glsl's palette: per joint, this frame's skin transform
//            palette[j] = world_from_joint(t) x joint_from_bind, a `glam::Mat4` (LBS), or the
//            unit dual quaternion of the same transform, 8 floats (`mesh::dualquat::DualQuat`,
//            DQS). Rewritten every frame (`gpu::pass::SkinPass::write_palette`).
//          push constants `Push` (common.glsl): the camera.
// Outputs: as skin.vert: location 0 `v_world`, location 1 `v_joint` (flat: the strongest joint,
//          for --color joints), gl_Position; the `capture` variants also store each world
//          position at set 1 binding 0. The `motion` variants: as skin.vert's, with the
//          previous frame's blended palette (set 3, motion.glsl) at locations 3 and 4.
//
// Why not joint-space vertices, as skin.vert has: a point in one joint's space belongs to that
// joint alone; four joints would need four joint-space copies of every vertex. So the vertex
// stays in bind space and the inverse bind matrix moves into the palette, per joint, per frame
// (src/mesh/blend.rs, `linear_palette`). With one weight of 1 it is the same product.
#version 450
#extension GL_GOOGLE_include_directive : require
#include "common.glsl"
#ifdef DUAL_QUAT
#define VKSKIN_DUALQUAT
#endif
#include "skinning.glsl" // the palette block (set 0, binding 0), skin_linear, skin_dualquat
#ifdef MOTION_VECTORS
#include "motion.glsl" // set 3: the previous camera and palette
#endif

layout(location = 0) in vec3 position;
layout(location = 1) in uvec4 joints;
layout(location = 2) in vec4 weights;

#ifdef CAPTURE_WORLD
layout(std430, set = 1, binding = 0) writeonly buffer Captured {
    vec4 captured_world[];
};
#endif

layout(location = 0) out vec3 v_world;
layout(location = 1) flat out uint v_joint;
#ifdef MOTION_VECTORS
layout(location = 3) out vec3 v_pixel_now;
layout(location = 4) out vec3 v_pixel_before;

// skin_linear's or skin_dualquat's point, from either palette's four entries.
#ifdef DUAL_QUAT
vec3 motion_blend(DualQuat d0, DualQuat d1, DualQuat d2, DualQuat d3, vec3 p, vec4 w) {
    precise vec3 q = vkskin_dualquat_point(vkskin_dualquat_blend(d0, d1, d2, d3, w), p);
    return q;
}
#else
vec3 motion_blend(mat4 m0, mat4 m1, mat4 m2, mat4 m3, vec3 p, vec4 w) {
    precise vec3 q = (vkskin_linear_blend(m0, m1, m2, m3, w) * vec4(p, 1.0)).xyz;
    return q;
}
#endif
#endif

void main() {
    // The skinning itself is skinning.glsl's. No normal here: flat normals come from the
    // triangle (flat.geom, or lit.frag's derivatives), so the one returned is compiled away.
    const vec3 no_normal = vec3(0.0, 0.0, 1.0);
#ifdef DUAL_QUAT
    vec3 world = skin_dualquat(position, no_normal, joints, weights).position;
#else
    vec3 world = skin_linear(position, no_normal, joints, weights).position;
#endif
#ifdef MOTION_VECTORS
    // skin.vert's motion (POI 34), blended: this frame's palette and last frame's, one code.
    vec3 now = motion_blend(vkskin_palette[joints.x], vkskin_palette[joints.y],
                            vkskin_palette[joints.z], vkskin_palette[joints.w], position, weights);
    vec3 before = motion_blend(motion.previous_palette[joints.x], motion.previous_palette[joints.y],
                               motion.previous_palette[joints.z], motion.previous_palette[joints.w],
                               position, weights);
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
    v_joint = joints.x;
    gl_Position = pc.clip_from_world * vec4(world, 1.0);
}
