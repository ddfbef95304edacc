// skin.comp: the compute skinning path's first dispatch (`--skinning compute`): every vertex of
// the mesh skinned once per frame, by the same skinning.glsl functions as skin.vert and
// blend.vert, into a device-local buffer of packed positions (the skin cache, one per frame in
// flight). face_normals.comp then makes one flat normal per triangle from it, and cache.vert
// draws it: no geometry stage anywhere (MoltenVK, WebGPU and many mobile drivers have none).
//
// variant: linear -DLINEAR
// variant: dualquat -DDUAL_QUAT
// variant: linear8 -DLINEAR -DEIGHT
// variant: dualquat8 -DDUAL_QUAT -DEIGHT
//
// Inputs:  set 0 binding 0, skinning.glsl's palette (a plain storage buffer, so the compute
//            stage reads it as the vertex stage does): world_from_joint (rigid),
//            world_from_joint x joint_from_bind (linear) or its dual quaternions (dualquat).
//          set 0 binding 1, the source vertices as 32-bit words: rigid, `SkinVertex` (4 words:
//            joint-space position, joint); blended, `BlendVertex` (7 words: bind-space
//            position, joints as u16 pairs, unorm16 weights as pairs).
//          set 0 binding 5 (the `EIGHT` variants), influences 4..7: 4 words a vertex, joints
//            as u16 pairs then unorm16 weights as pairs (glTF's JOINTS_1 / WEIGHTS_1).
//          push constants: the vertex and triangle counts.
// Outputs: set 0 binding 2, the world position of every vertex, 3 floats each (12 bytes).
// The set's other bindings (compute.rs): 3 the indices, 4 the facet normals (face_normals.comp).
#version 450
#extension GL_GOOGLE_include_directive : require
#ifdef DUAL_QUAT
#define VKSKIN_DUALQUAT
#endif
#include "skinning.glsl" // the palette block (set 0, binding 0) and the skinning functions

layout(local_size_x = 64) in;

layout(std430, set = 0, binding = 1) readonly buffer Source {
    uint source[];
};
layout(std430, set = 0, binding = 2) writeonly buffer Positions {
    float skinned[];
};
#ifdef EIGHT
layout(std430, set = 0, binding = 5) readonly buffer Second {
    uint second[];
};
#endif

layout(push_constant) uniform Counts {
    uint vertex_count;
    uint triangle_count;
} counts;

vec3 word_position(uint base) {
    return vec3(uintBitsToFloat(source[base]), uintBitsToFloat(source[base + 1]),
                uintBitsToFloat(source[base + 2]));
}

// Two u16 joint indices from one word, little-endian: the first is the low half.
uvec2 joint_pair(uint word) {
    return uvec2(word & 0xFFFFu, word >> 16);
}

void main() {
    // A dispatch has at most 65535 groups in x; bigger meshes go on in y (compute.rs, `groups`).
    uint v = gl_GlobalInvocationID.y * gl_NumWorkGroups.x * gl_WorkGroupSize.x
           + gl_GlobalInvocationID.x;
    if (v >= counts.vertex_count) {
        return;
    }
#if !defined(LINEAR) && !defined(DUAL_QUAT)
    // Rigid: `SkinVertex`, 16 bytes.
    vec3 world = skin_rigid(word_position(4 * v), source[4 * v + 3]);
#else
    // Blended: `BlendVertex`, 28 bytes; unpackUnorm2x16 divides by 65535 as the vertex path's
    // R16G16B16A16_UNORM attribute format does.
    uint b = 7 * v;
    vec3 position = word_position(b);
    uvec4 joints = uvec4(joint_pair(source[b + 3]), joint_pair(source[b + 4]));
    vec4 weights = vec4(unpackUnorm2x16(source[b + 5]), unpackUnorm2x16(source[b + 6]));
    const vec3 no_normal = vec3(0.0, 0.0, 1.0); // flat normals come from the triangle
#ifndef EIGHT
#ifdef DUAL_QUAT
    vec3 world = skin_dualquat(position, no_normal, joints, weights).position;
#else
    vec3 world = skin_linear(position, no_normal, joints, weights).position;
#endif
#else
    // Eight influences: a second set of four (glTF's JOINTS_1/WEIGHTS_1) read beside the
    // 28-byte vertex. Both blends are sums, so eight are two sums of four (weights 0..7 sum to
    // 1 together, strongest first), with dual quaternions flipped into the strongest's hemisphere
    // as skinning.glsl's four are.
    uint s = 4 * v;
    uvec4 joints1 = uvec4(joint_pair(second[s]), joint_pair(second[s + 1]));
    vec4 weights1 = vec4(unpackUnorm2x16(second[s + 2]), unpackUnorm2x16(second[s + 3]));
#ifdef DUAL_QUAT
    DualQuat d0 = vkskin_palette[joints.x];
    vec4 real = vec4(0.0);
    vec4 dual = vec4(0.0);
    for (int k = 0; k < 4; ++k) {
        DualQuat a = vkskin_palette[joints[k]];
        float wa = dot(d0.real, a.real) < 0.0 ? -weights[k] : weights[k];
        real += wa * a.real;
        dual += wa * a.dual;
    }
    for (int k = 0; k < 4; ++k) {
        DualQuat a = vkskin_palette[joints1[k]];
        float wa = dot(d0.real, a.real) < 0.0 ? -weights1[k] : weights1[k];
        real += wa * a.real;
        dual += wa * a.dual;
    }
    float len = length(real);
    vec3 world = vkskin_dualquat_point(DualQuat(real / len, dual / len), position);
#else
    mat4 skin = vkskin_linear_blend(vkskin_palette[joints.x], vkskin_palette[joints.y],
                                    vkskin_palette[joints.z], vkskin_palette[joints.w], weights)
              + vkskin_linear_blend(vkskin_palette[joints1.x], vkskin_palette[joints1.y],
                                    vkskin_palette[joints1.z], vkskin_palette[joints1.w], weights1);
    vec3 world = (skin * vec4(position, 1.0)).xyz;
#endif
#endif
#endif
    skinned[3 * v] = world.x;
    skinned[3 * v + 1] = world.y;
    skinned[3 * v + 2] = world.z;
}
