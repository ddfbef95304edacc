// skinning.glsl: skinning as functions any vertex shader can call. vkskin's own skin.vert,
// blend.vert and crowd.vert include it, and so can a host's shader with its own pipeline,
// layout and shading (examples/own_shader.rs; bevy's `skin_model` is the same idea).
// Not compiled alone. The Rust side: `vkskin::skin` gives exactly the buffers it reads, and
// `vkskin::skin::SKINNING_GLSL` is this file's text for a host's build script.
//
// Use:     #define VKSKIN_PALETTE_SET 1        // optional, default 0
//          #define VKSKIN_PALETTE_BINDING 2    // optional, default 0
//          #define VKSKIN_DUALQUAT             // only for skin_dualquat (the palette is then
//                                              //   dual quaternions, not matrices)
//          #include "skinning.glsl"
//          (`#extension GL_GOOGLE_include_directive : require` before it, glslang's -I or the
//          file next to the shader.) `#define VKSKIN_NO_PALETTE` leaves the block out and keeps
//          only the math on values (crowd.vert's baked path reads its own buffers).
//
// What the host binds: ONE storage buffer at (VKSKIN_PALETTE_SET, VKSKIN_PALETTE_BINDING),
// visible to the vertex stage, read-only, holding one entry per joint (`vkskin::skin::SkinPalette`):
//   rigid and linear: a mat4, std430 = 64 bytes, column-major = `glam::Mat4` as it is in memory;
//   dualquat:         a DualQuat { vec4 real; vec4 dual; }, 32 bytes = `vkskin::mesh::dualquat::DualQuat`.
// And the vertex attributes (`vkskin::skin::SkinInputs`):
//   rigid:            vec3 position (R32G32B32_SFLOAT, offset 0) + uint joint (R32_UINT,
//                     offset 12), stride 16 = `vkskin::mesh::SkinVertex`; the position is in its
//                     JOINT's space (moved there once, at bind time).
//   linear, dualquat: vec3 position (offset 0), uvec4 joints (R16G16B16A16_UINT, offset 12),
//                     vec4 weights (R16G16B16A16_UNORM, offset 20, summing to 1, strongest
//                     first), stride 28 = `vkskin::mesh::blend::BlendVertex`; the position is in
//                     BIND space (the mesh as modelled).
// A normal passed in is in the same space as the position. Every result is in the palette's
// world space (vkskin's: the mesh's frame, Y up).

#ifndef VKSKIN_SKINNING_GLSL
#define VKSKIN_SKINNING_GLSL

#ifndef VKSKIN_PALETTE_SET
#define VKSKIN_PALETTE_SET 0
#endif
#ifndef VKSKIN_PALETTE_BINDING
#define VKSKIN_PALETTE_BINDING 0
#endif

// A unit dual quaternion: rotation `real`, then translation t, with dual = 0.5 * (t, 0) * real.
// 32 bytes a joint: half a mat4.
struct DualQuat {
    vec4 real; // (x, y, z, w)
    vec4 dual;
};

// A skinned vertex of the blended modes: where it is, and which way its surface faces (unit).
struct Skinned {
    vec3 position;
    vec3 normal;
};

// Which palette block the including shader gets (with it skin_rigid and skin_linear, or
// skin_dualquat): a palette holds matrices or dual quaternions, never both; none at all with
// VKSKIN_NO_PALETTE, where only the math on values is left.
#if !defined(VKSKIN_NO_PALETTE) && !defined(VKSKIN_DUALQUAT)
#define VKSKIN_MATRIX_PALETTE
#endif
#if !defined(VKSKIN_NO_PALETTE) && defined(VKSKIN_DUALQUAT)
#define VKSKIN_DUALQUAT_PALETTE
#endif

// q v q*, for a unit quaternion q = (xyz, w).
vec3 vkskin_rotate(vec4 q, vec3 v) {
    return v + 2.0 * cross(q.xyz, cross(q.xyz, v) + q.w * v);
}

// ---- 1. Rigid: one joint per vertex, joint-space vertices ----------------------------------

#ifdef VKSKIN_MATRIX_PALETTE
// POI 10: the joint palette. std430 lays a mat4 out as 64 column-major bytes, exactly glam::Mat4:
// rigid, world_from_joint; linear, world_from_joint(t) * joint_from_bind.
layout(std430, set = VKSKIN_PALETTE_SET, binding = VKSKIN_PALETTE_BINDING) readonly buffer VkskinPalette {
    mat4 vkskin_palette[];
};

// POI 11: skinning is one matrix product: the vertex was moved into its joint's space once, at
// bind time, so this frame's joint matrix carries it straight to world space.
vec3 skin_rigid(vec3 position, uint joint) {
    return (vkskin_palette[joint] * vec4(position, 1.0)).xyz;
}

// A joint-space normal under rigid skinning: the joint's rotation (its uniform scale, if the
// alignment has one, is removed by the normalize).
vec3 skin_rigid_normal(vec3 normal, uint joint) {
    return normalize(mat3(vkskin_palette[joint]) * normal);
}
#endif

// ---- 2. Linear blend skinning: up to four joints, bind-space vertices -----------------------

// POI 21: linear blend skinning: the weighted sum of the joints' skin matrices, then one
// product with the bind-space vertex (the same as summing four transformed points).
mat4 vkskin_linear_blend(mat4 m0, mat4 m1, mat4 m2, mat4 m3, vec4 weights) {
    return weights.x * m0 + weights.y * m1 + weights.z * m2 + weights.w * m3;
}

// POI 22: the normal under a blended matrix: its cofactor matrix, not the matrix itself. A blend
// of rotations is not a rotation (it shrinks and shears under twist), so mat3(skin) would tilt
// a normal off the surface. The cofactor is the inverse-transpose times det: the normalize
// removes det, no division is needed (safe at a collapsed elbow, where det -> 0), and it is
// exactly what the skinned surface's own tangents give: cross(M a, M b) = cofactor(M) cross(a, b).
vec3 vkskin_cofactor_normal(mat3 m, vec3 normal) {
    mat3 cofactor = mat3(cross(m[1], m[2]), cross(m[2], m[0]), cross(m[0], m[1]));
    return normalize(cofactor * normal);
}

#ifdef VKSKIN_MATRIX_PALETTE
// Linear blend skinning of a bind-space vertex and its normal.
Skinned skin_linear(vec3 position, vec3 normal, uvec4 joints, vec4 weights) {
    mat4 skin = vkskin_linear_blend(vkskin_palette[joints.x], vkskin_palette[joints.y],
                                    vkskin_palette[joints.z], vkskin_palette[joints.w], weights);
    return Skinned((skin * vec4(position, 1.0)).xyz, vkskin_cofactor_normal(mat3(skin), normal));
}
#endif

// ---- 3. Dual quaternion skinning: the same inputs, a rigid blend ----------------------------

// The point p moved by the unit dual quaternion d: rotate, then translate.
vec3 vkskin_dualquat_point(DualQuat d, vec3 p) {
    return vkskin_rotate(d.real, p)
         + 2.0 * (d.real.w * d.dual.xyz - d.dual.w * d.real.xyz + cross(d.real.xyz, d.dual.xyz));
}

// POI 23: dual quaternion skinning (Kavan's DLB). q and -q are the same rotation: flip every
// influence into the hemisphere of the strongest before blending, or two nearly equal
// rotations would cancel out. Then normalise the blend (both parts by the real part's length:
// never zero, since every flipped term leans toward d0.real and weights.x >= 1/4). The result
// is again a rotation plus a translation, so the skin keeps its thickness under twist.
DualQuat vkskin_dualquat_blend(DualQuat d0, DualQuat d1, DualQuat d2, DualQuat d3, vec4 weights) {
    float w1 = dot(d0.real, d1.real) < 0.0 ? -weights.y : weights.y;
    float w2 = dot(d0.real, d2.real) < 0.0 ? -weights.z : weights.z;
    float w3 = dot(d0.real, d3.real) < 0.0 ? -weights.w : weights.w;
    vec4 real = weights.x * d0.real + w1 * d1.real + w2 * d2.real + w3 * d3.real;
    vec4 dual = weights.x * d0.dual + w1 * d1.dual + w2 * d2.dual + w3 * d3.dual;
    float len = length(real);
    return DualQuat(real / len, dual / len);
}

#ifdef VKSKIN_DUALQUAT_PALETTE
layout(std430, set = VKSKIN_PALETTE_SET, binding = VKSKIN_PALETTE_BINDING) readonly buffer VkskinPalette {
    DualQuat vkskin_palette[]; // per joint: the skin transform as a unit dual quaternion
};

// Dual quaternion skinning of a bind-space vertex. The normal turns by the blend's rotation
// alone: the blend is rigid, so no inverse-transpose is needed.
Skinned skin_dualquat(vec3 position, vec3 normal, uvec4 joints, vec4 weights) {
    DualQuat d = vkskin_dualquat_blend(vkskin_palette[joints.x], vkskin_palette[joints.y],
                                       vkskin_palette[joints.z], vkskin_palette[joints.w], weights);
    return Skinned(vkskin_dualquat_point(d, position), normalize(vkskin_rotate(d.real, normal)));
}
#endif

#endif // VKSKIN_SKINNING_GLSL
