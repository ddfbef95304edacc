// blend.vert: a bind-space vertex with up to four weighted joints -> world space. Linear blend
// skinning (LBS) by default; dual quaternion skinning (DQS, Kavan et al. 2007) in the `dualquat`
// variant. skin.vert (one joint per vertex, the original article's method) is the first lesson;
// read it first: this file is what it becomes when a vertex follows several joints.
//
// variant: dualquat -DDUAL_QUAT
// variant: capture -DCAPTURE_WORLD
// variant: dualquat_capture -DDUAL_QUAT -DCAPTURE_WORLD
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
//          position at set 1 binding 0.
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

void main() {
    // The skinning itself is skinning.glsl's. No normal here: flat normals come from the
    // triangle (flat.geom, or lit.frag's derivatives), so the one returned is compiled away.
    const vec3 no_normal = vec3(0.0, 0.0, 1.0);
#ifdef DUAL_QUAT
    vec3 world = skin_dualquat(position, no_normal, joints, weights).position;
#else
    vec3 world = skin_linear(position, no_normal, joints, weights).position;
#endif
#ifdef CAPTURE_WORLD
    captured_world[gl_VertexIndex] = vec4(world, 1.0);
#endif
    v_world = world;
    v_joint = joints.x;
    gl_Position = pc.clip_from_world * vec4(world, 1.0);
}
