// cache.vert: the compute skinning path's draw: a plain vertex shader over the skin cache, no
// vertex attributes and no index buffer (vertex pulling). The draw is non-indexed with three
// vertices per triangle: vertex i is corner i % 3 of triangle i / 3, its mesh vertex the index
// buffer's entry i (read as a storage buffer). Nothing is skinned here: skin.comp did it once
// for the frame, face_normals.comp made the facet normals, so every draw of the frame (a depth
// pre-pass, a shadow map, the picture) reads the same buffers.
//
// variant: blended -DBLENDED
//
// Inputs:  set 0 binding 1, the source vertices (for the joint: `SkinVertex`'s, or the
//            strongest of `BlendVertex`'s in the `blended` variant, for --color joints);
//          binding 2, skinned positions; binding 3, the indices; binding 4, the facet normals,
//          octahedral in 2 floats (skin.comp and face_normals.comp's outputs).
//          push constants `Push` (common.glsl): the camera.
// Outputs: exactly flat.geom's, so lit.frag (its geometry variant) takes them unchanged:
//          location 0 `g_world`, location 1 `g_joint` (flat), location 2 `g_normal` (flat).
//          The normal is the same on all three corners, and flat: nothing is interpolated.
#version 450
#extension GL_GOOGLE_include_directive : require
#include "common.glsl"
#include "octahedral.glsl"

layout(std430, set = 0, binding = 1) readonly buffer Source {
    uint source[];
};
layout(std430, set = 0, binding = 2) readonly buffer Positions {
    float skinned[];
};
layout(std430, set = 0, binding = 3) readonly buffer Indices {
    uint indices[];
};
layout(std430, set = 0, binding = 4) readonly buffer Normals {
    float normals[];
};

layout(location = 0) out vec3 g_world;
layout(location = 1) flat out uint g_joint;
layout(location = 2) flat out vec3 g_normal;

void main() {
    // POI 34: vertex pulling: no geometry stage, yet a flat normal per triangle, because the
    // draw is non-indexed: vertex i knows its triangle (i / 3) and looks its corner up itself.
    uint i = uint(gl_VertexIndex);
    uint t = i / 3u;
    uint v = indices[i];
    vec3 world = vec3(skinned[3 * v], skinned[3 * v + 1], skinned[3 * v + 2]);
#ifdef BLENDED
    g_joint = source[7 * v + 3] & 0xFFFFu; // the strongest joint, as blend.vert's v_joint
#else
    g_joint = source[4 * v + 3];
#endif
    g_world = world;
    g_normal = oct_decode(vec2(normals[2 * t], normals[2 * t + 1]));
    gl_Position = pc.clip_from_world * vec4(world, 1.0);
}
