// face_normals.comp: the compute skinning path's second dispatch: one flat normal per triangle
// from its three skinned corners (skin.comp's output), with normal.glsl's flat_normal, the very
// math of flat.geom and the CPU reference: normalize(cross(p1 - p0, p2 - p0)), the zero normal
// for a zero-area triangle. Written once per frame, read by every draw of the frame (cache.vert).
//
// Inputs:  set 0 binding 2, the skinned positions (3 floats a vertex); binding 3, the indices
//          (3 a counter-clockwise triangle); push constants: the vertex and triangle counts.
// Outputs: set 0 binding 4, one unit normal per triangle, octahedral in 2 floats (8 bytes,
//          octahedral.glsl).
#version 450
#extension GL_GOOGLE_include_directive : require
#include "normal.glsl"
#include "octahedral.glsl"

layout(local_size_x = 64) in;

layout(std430, set = 0, binding = 2) readonly buffer Positions {
    float skinned[];
};
layout(std430, set = 0, binding = 3) readonly buffer Indices {
    uint indices[];
};
layout(std430, set = 0, binding = 4) writeonly buffer Normals {
    float normals[];
};

layout(push_constant) uniform Counts {
    uint vertex_count;
    uint triangle_count;
} counts;

vec3 corner(uint i) {
    uint v = indices[i];
    return vec3(skinned[3 * v], skinned[3 * v + 1], skinned[3 * v + 2]);
}

void main() {
    uint t = gl_GlobalInvocationID.y * gl_NumWorkGroups.x * gl_WorkGroupSize.x
           + gl_GlobalInvocationID.x;
    if (t >= counts.triangle_count) {
        return;
    }
    vec3 p0 = corner(3 * t);
    vec3 n = flat_normal(corner(3 * t + 1) - p0, corner(3 * t + 2) - p0);
    vec2 o = oct_encode(n);
    normals[2 * t] = o.x;
    normals[2 * t + 1] = o.y;
}
