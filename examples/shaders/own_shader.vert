// own_shader.vert: a host's own vertex shader (examples/own_shader.rs), skinned by vkskin's
// shaders/skinning.glsl. Everything but the skinning call is the host's: its descriptor sets
// (the camera at set 0, the palette at set 1 binding 2, where vkskin's own shaders use set 0
// binding 0), its vertex outputs, its fragment shader.
//
// variant: dualquat -DVKSKIN_DUALQUAT
// variant: normals -DCAPTURE_NORMALS
// variant: dualquat_normals -DVKSKIN_DUALQUAT -DCAPTURE_NORMALS
//
// Inputs:  locations 0-2: `vkskin::skin::SkinInputs` for the blended modes, 28 bytes a vertex:
//            bind-space position, four joints (u16), four weights (unorm16).
//          set 0 binding 0 `Frame` (uniform, the host's): the camera and the lights.
//          set 1 binding 2: skinning.glsl's palette, `vkskin::skin::SkinPalette::bytes()`
//            (mat4 per joint; the `dualquat` variant: a dual quaternion per joint).
// Outputs: location 0 `v_world` (world position), gl_Position. The `normals` variants (the
//          example's check, not a host's) also store every skinned normal at set 1 binding 3.
#version 450
#extension GL_GOOGLE_include_directive : require

#define VKSKIN_PALETTE_SET 1
#define VKSKIN_PALETTE_BINDING 2
#include "skinning.glsl"

layout(std140, set = 0, binding = 0) uniform Frame {
    mat4 clip_from_world;
    vec4 key_light;  // xyz: unit direction towards it, w: strength
    vec4 fill_light;
    vec4 up_ambient; // xyz: the world's up axis, w: ambient
} frame;

layout(location = 0) in vec3 position;
layout(location = 1) in uvec4 joints;
layout(location = 2) in vec4 weights;

#ifdef CAPTURE_NORMALS
layout(std430, set = 1, binding = 3) writeonly buffer Normals {
    vec4 captured_normal[]; // indexed like the vertex buffer
};
#endif

layout(location = 0) out vec3 v_world;

void main() {
    // vkskin's meshes carry no normals (the fragment stage makes flat ones); a host's mesh
    // passes its own here and gets it skinned in `.normal`. This one is +Z in bind space for
    // every vertex: the check compares what it becomes with the CPU's.
    const vec3 normal = vec3(0.0, 0.0, 1.0);
#ifdef VKSKIN_DUALQUAT
    Skinned s = skin_dualquat(position, normal, joints, weights);
#else
    Skinned s = skin_linear(position, normal, joints, weights);
#endif
#ifdef CAPTURE_NORMALS
    captured_normal[gl_VertexIndex] = vec4(s.normal, 0.0);
#endif
    v_world = s.position;
    gl_Position = frame.clip_from_world * vec4(s.position, 1.0);
}
