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

#ifdef PALETTES
layout(std430, set = 0, binding = 2) readonly buffer Palettes {
#ifdef DUAL_QUAT
    Key palettes[]; // per member, per joint: (real, dual), placed
#else
    mat4 palettes[]; // per member, per joint: world_from_joint (x joint_from_bind), placed
#endif
};
#else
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

// q p q*, for a unit quaternion q = (xyz, w).
vec3 rotate(vec4 q, vec3 p) {
    return p + 2.0 * cross(q.xyz, cross(q.xyz, p) + q.w * p);
}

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

// POI: the baked blend. Two neighbouring baked frames of joint j, blended at fraction t: the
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

#ifdef DUAL_QUAT
// The point p moved by the unit dual quaternion (real, dual), as blend.vert.
vec3 dq_transform(vec4 real, vec4 dual, vec3 p) {
    return rotate(real, p) + 2.0 * (real.w * dual.xyz - dual.w * real.xyz + cross(real.xyz, dual.xyz));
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
#ifdef DUAL_QUAT
    Key d0 = palettes[base + joints.x];
    Key d1 = palettes[base + joints.y];
    Key d2 = palettes[base + joints.z];
    Key d3 = palettes[base + joints.w];
    float w1 = dot(d0.a, d1.a) < 0.0 ? -weights.y : weights.y;
    float w2 = dot(d0.a, d2.a) < 0.0 ? -weights.z : weights.z;
    float w3 = dot(d0.a, d3.a) < 0.0 ? -weights.w : weights.w;
    vec4 real = weights.x * d0.a + w1 * d1.a + w2 * d2.a + w3 * d3.a;
    vec4 dual = weights.x * d0.b + w1 * d1.b + w2 * d2.b + w3 * d3.b;
    float len = length(real);
    world = dq_transform(real / len, dual / len, position);
#elif defined(BLEND)
    mat4 skin = weights.x * palettes[base + joints.x] + weights.y * palettes[base + joints.y]
              + weights.z * palettes[base + joints.z] + weights.w * palettes[base + joints.w];
    world = (skin * vec4(position, 1.0)).xyz;
#else
    world = (palettes[base + joint] * vec4(position, 1.0)).xyz;
#endif
#else
    // The baked way: the member's two baked frames, blended, then placed.
    Frames fr = frames_at(m);
#ifdef DUAL_QUAT
    Key d0 = sample_key(fr, joints.x);
    Key d1 = sample_key(fr, joints.y);
    Key d2 = sample_key(fr, joints.z);
    Key d3 = sample_key(fr, joints.w);
    float w1 = dot(d0.a, d1.a) < 0.0 ? -weights.y : weights.y;
    float w2 = dot(d0.a, d2.a) < 0.0 ? -weights.z : weights.z;
    float w3 = dot(d0.a, d3.a) < 0.0 ? -weights.w : weights.w;
    vec4 real = weights.x * d0.a + w1 * d1.a + w2 * d2.a + w3 * d3.a;
    vec4 dual = weights.x * d0.b + w1 * d1.b + w2 * d2.b + w3 * d3.b;
    float len = length(real);
    vec3 local = dq_transform(real / len, dual / len, position);
#elif defined(BLEND)
    // Linear blend: the weighted sum of the four transformed points (the same as the weighted
    // sum of their matrices applied once).
    vec3 local = vec3(0.0);
    for (int i = 0; i < 4; ++i) {
        Key k = sample_key(fr, joints[i]);
        local += weights[i] * (rotate(k.a, k.b.w * position) + k.b.xyz);
    }
#else
    Key k = sample_key(fr, joint);
    vec3 local = rotate(k.a, k.b.w * position) + k.b.xyz;
#endif
    // POI: the placement, per member: a turn about +Y and an offset over the ground.
    vec4 place = vec4(0.0, m.half_sin, 0.0, m.half_cos);
    world = rotate(place, local) + m.offset_time.xyz;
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
