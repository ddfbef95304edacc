// crowd.vert: one vertex of one crowd member -> world space. The mesh is uploaded once and drawn
// once per level of detail with instanceCount = the members that level shows (written by
// cull.comp); gl_InstanceIndex picks the member. Read skin.vert and blend.vert first: this is
// the same skinning, with the joint transforms found per member.
//
// Default: the *baked* path, rigid (one joint per vertex, joint-space vertices).
// variant: linear -DBLEND
// variant: dualquat -DBLEND -DDUAL_QUAT
// variant: palettes -DPALETTES
// variant: palettes_linear -DPALETTES -DBLEND
// variant: palettes_dualquat -DPALETTES -DBLEND -DDUAL_QUAT
// variant: capture -DCAPTURE_WORLD
// variant: linear_capture -DBLEND -DCAPTURE_WORLD
// variant: dualquat_capture -DBLEND -DDUAL_QUAT -DCAPTURE_WORLD
// variant: palettes_capture -DPALETTES -DCAPTURE_WORLD
// variant: palettes_linear_capture -DPALETTES -DBLEND -DCAPTURE_WORLD
// variant: palettes_dualquat_capture -DPALETTES -DBLEND -DDUAL_QUAT -DCAPTURE_WORLD
//
// Inputs:  rigid: `vkskin::mesh::SkinVertex` (skin.vert's); BLEND: `BlendVertex` (blend.vert's).
//          set 0 binding 0 `Instances`: per member, `vkskin::crowd::Instance` (32 bytes, written
//            by the CPU every frame): its clip, its time in the clip, its placement.
//          set 0 binding 1 `Visible`: member indices, level of detail by level of detail
//            (cull.comp); this draw's start at pc.crowd.x.
//          set 0 binding 2: baked: `Keys`, every clip's skin transforms at every baked frame
//            (`vkskin::crowd::Key`, uploaded once); PALETTES: per member a whole palette,
//            written by the CPU every frame (mat4, or dual quaternions), already placed.
//          set 0 binding 3 `Clips`: where each clip's keys start, its frames, its bake rate,
//            joints per frame (`vkskin::crowd::ClipInfo`).
// Outputs: as skin.vert. The capture variants write member m's vertex v at m * pc.crowd.y + v
//          (drawn without culling: gl_InstanceIndex is the member).
#version 450
#extension GL_GOOGLE_include_directive : require
#include "common.glsl"
// skinning.glsl: the blends and the rotations; in the PALETTES variants also its palette
// block, here at binding 2 (one whole palette per member, indexed member * joints + joint).
#ifdef PALETTES
#define VKSKIN_PALETTE_BINDING 2
#ifdef DUAL_QUAT
#define VKSKIN_DUALQUAT
#endif
#else
#define VKSKIN_NO_PALETTE
#endif
#include "skinning.glsl"

layout(location = 0) in vec3 position;
#ifdef BLEND
layout(location = 1) in uvec4 joints;
layout(location = 2) in vec4 weights;
#else
layout(location = 1) in uint joint;
#endif

struct Instance {
    vec4 offset_time; // xyz: placement offset; w: seconds into the clip
    uint clip;
    float half_cos;   // the placement's turn about +Y: quaternion (0, half_sin, 0, half_cos)
    float half_sin;
    uint pad;
};
layout(std430, set = 0, binding = 0) readonly buffer Instances {
    Instance instances[];
};
layout(std430, set = 0, binding = 1) readonly buffer Visible {
    uint visible[];
};

// A rigid transform: rotation quaternion q, then uniform scale s before it, then translation t
// (baked rigid/linear keys); or a dual quaternion (real, dual).
struct Key {
    vec4 a;
    vec4 b;
};

#ifndef PALETTES
// (PALETTES: skinning.glsl's block, per member, per joint: world_from_joint, x joint_from_bind
// for linear, or its dual quaternion; already placed.)
layout(std430, set = 0, binding = 2) readonly buffer Keys {
    Key keys[];
};
#endif

struct ClipInfo {
    uint first_key;
    uint frames;
    uint first_sphere;
    float rate; // baked frames per second
    uint joints; // keys per frame (the same for every clip: one skeleton)
    uint pad0;
    uint pad1;
    uint pad2;
};
layout(std430, set = 0, binding = 3) readonly buffer Clips {
    ClipInfo clips[];
};

#ifdef CAPTURE_WORLD
layout(std430, set = 1, binding = 0) writeonly buffer Captured {
    vec4 captured_world[];
};
#endif

layout(location = 0) out vec3 v_world;
layout(location = 1) flat out uint v_joint;

#ifndef PALETTES
// Where this member is in its clip: the key index of the baked frame below its time, the
// next frame's offset from it, and the fraction between them.
struct Frames {
    uint k0;
    uint k1;
    float t;
};
Frames frames_at(Instance m) {
    ClipInfo c = clips[m.clip];
    float last = float(c.frames - 1u);
    float f = clamp(m.offset_time.w * c.rate, 0.0, last);
    float f0 = floor(f);
    uint i0 = uint(f0);
    uint i1 = min(i0 + 1u, c.frames - 1u);
    Frames fr;
    fr.k0 = c.first_key + i0 * c.joints;
    fr.k1 = c.first_key + i1 * c.joints;
    fr.t = f - f0;
    return fr;
}

// POI 29: the baked blend. Two neighbouring baked frames of joint j, blended at fraction t: the
// rotations by nlerp (the second flipped into the first's hemisphere, so they do not cancel),
// the translations (and scales) by lerp. For dual quaternions the same lerp of both parts;
// the normalisation waits until the influences are blended too.
Key sample_key(Frames fr, uint j) {
    Key k0 = keys[fr.k0 + j];
    Key k1 = keys[fr.k1 + j];
    float s = dot(k0.a, k1.a) < 0.0 ? -1.0 : 1.0;
    Key k;
    k.a = mix(k0.a, s * k1.a, fr.t);
#ifdef DUAL_QUAT
    k.b = mix(k0.b, s * k1.b, fr.t);
#else
    k.a = normalize(k.a);
    k.b = mix(k0.b, k1.b, fr.t);
#endif
    return k;
}
#endif

void main() {
#ifdef CAPTURE_WORLD
    uint member = gl_InstanceIndex;
#else
    uint member = visible[pc.crowd.x + gl_InstanceIndex];
#endif
    Instance m = instances[member];
    vec3 world;
#ifdef PALETTES
    // The plain way: this member's own palette, written by the CPU this frame, placed.
    uint base = member * clips[0].joints;
    const vec3 no_normal = vec3(0.0, 0.0, 1.0); // flat normals come from the triangle
#ifdef DUAL_QUAT
    world = skin_dualquat(position, no_normal, joints + uvec4(base), weights).position;
#elif defined(BLEND)
    world = skin_linear(position, no_normal, joints + uvec4(base), weights).position;
#else
    world = skin_rigid(position, base + joint);
#endif
#else
    // The baked way: the member's two baked frames, blended, then placed.
    Frames fr = frames_at(m);
#ifdef DUAL_QUAT
    Key k0 = sample_key(fr, joints.x);
    Key k1 = sample_key(fr, joints.y);
    Key k2 = sample_key(fr, joints.z);
    Key k3 = sample_key(fr, joints.w);
    DualQuat d = vkskin_dualquat_blend(DualQuat(k0.a, k0.b), DualQuat(k1.a, k1.b),
                                       DualQuat(k2.a, k2.b), DualQuat(k3.a, k3.b), weights);
    vec3 local = vkskin_dualquat_point(d, position);
#elif defined(BLEND)
    // Linear blend: the weighted sum of the four transformed points (the same as the weighted
    // sum of their matrices applied once).
    vec3 local = vec3(0.0);
    for (int i = 0; i < 4; ++i) {
        Key k = sample_key(fr, joints[i]);
        local += weights[i] * (vkskin_rotate(k.a, k.b.w * position) + k.b.xyz);
    }
#else
    Key k = sample_key(fr, joint);
    vec3 local = vkskin_rotate(k.a, k.b.w * position) + k.b.xyz;
#endif
    // the placement, per member: a turn about +Y and an offset over the ground.
    vec4 place = vec4(0.0, m.half_sin, 0.0, m.half_cos);
    world = vkskin_rotate(place, local) + m.offset_time.xyz;
#endif
#ifdef CAPTURE_WORLD
    captured_world[member * pc.crowd.y + gl_VertexIndex] = vec4(world, 1.0);
#endif
    v_world = world;
#ifdef BLEND
    v_joint = joints.x;
#else
    v_joint = joint;
#endif
    gl_Position = pc.clip_from_world * vec4(world, 1.0);
}
