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
//          set 0 binding 0 `Joints`: per joint, this frame's skin transform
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

layout(location = 0) in vec3 position;
layout(location = 1) in uvec4 joints;
layout(location = 2) in vec4 weights;

#ifdef DUAL_QUAT
// A unit dual quaternion: rotation `real`, then translation t, with dual = 0.5 * (t, 0) * real.
struct DualQuat {
    vec4 real; // (x, y, z, w)
    vec4 dual;
};
layout(std430, set = 0, binding = 0) readonly buffer Joints {
    DualQuat palette[]; // 32 bytes a joint: half a mat4
};
#else
layout(std430, set = 0, binding = 0) readonly buffer Joints {
    mat4 palette[]; // world_from_joint(t) * joint_from_bind
};
#endif

#ifdef CAPTURE_WORLD
layout(std430, set = 1, binding = 0) writeonly buffer Captured {
    vec4 captured_world[];
};
#endif

layout(location = 0) out vec3 v_world;
layout(location = 1) flat out uint v_joint;

#ifdef DUAL_QUAT
// The point p moved by the unit dual quaternion (real, dual): rotate, then translate.
vec3 transform(vec4 real, vec4 dual, vec3 p) {
    vec3 rotated = p + 2.0 * cross(real.xyz, cross(real.xyz, p) + real.w * p);
    return rotated + 2.0 * (real.w * dual.xyz - dual.w * real.xyz + cross(real.xyz, dual.xyz));
}
#endif

void main() {
#ifdef DUAL_QUAT
    // POI: dual quaternion skinning (Kavan's DLB). q and -q are the same rotation: flip every
    // influence into the hemisphere of the strongest before blending, or two nearly equal
    // rotations would cancel out.
    DualQuat d0 = palette[joints.x];
    DualQuat d1 = palette[joints.y];
    DualQuat d2 = palette[joints.z];
    DualQuat d3 = palette[joints.w];
    float w1 = dot(d0.real, d1.real) < 0.0 ? -weights.y : weights.y;
    float w2 = dot(d0.real, d2.real) < 0.0 ? -weights.z : weights.z;
    float w3 = dot(d0.real, d3.real) < 0.0 ? -weights.w : weights.w;
    vec4 real = weights.x * d0.real + w1 * d1.real + w2 * d2.real + w3 * d3.real;
    vec4 dual = weights.x * d0.dual + w1 * d1.dual + w2 * d2.dual + w3 * d3.dual;
    // POI: normalise the blend (both parts by the real part's length: never zero, since every
    // flipped term leans toward d0.real and weights.x >= 1/4), then transform. The result is
    // again a rotation plus a translation, so the skin keeps its thickness under twist.
    float len = length(real);
    vec3 world = transform(real / len, dual / len, position);
#else
    // POI: linear blend skinning: the weighted sum of the joints' skin matrices, then one
    // product with the bind-space vertex (the same as summing four transformed points).
    mat4 skin = weights.x * palette[joints.x] + weights.y * palette[joints.y]
              + weights.z * palette[joints.z] + weights.w * palette[joints.w];
    vec3 world = (skin * vec4(position, 1.0)).xyz;
#endif
#ifdef CAPTURE_WORLD
    captured_world[gl_VertexIndex] = vec4(world, 1.0);
#endif
    v_world = world;
    v_joint = joints.x;
    gl_Position = pc.clip_from_world * vec4(world, 1.0);
}
