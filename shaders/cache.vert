// cache.vert: the compute skinning path's draw: a plain vertex shader over the skin cache, no
// vertex attributes and no index buffer (vertex pulling). The draw is non-indexed with three
// vertices per triangle: vertex i is corner i % 3 of triangle i / 3, its mesh vertex the index
// buffer's entry i (read as a storage buffer); the `depth` variant alone is drawn indexed
// (below). Nothing is skinned here: skin.comp did it once for the frame, face_normals.comp made
// the facet normals, so every draw of the frame (a depth pre-pass, a shadow map, the picture)
// reads the same buffers.
//
// variant: blended -DBLENDED
// variant: motion -DMOTION_VECTORS
// variant: blended_motion -DBLENDED -DMOTION_VECTORS
// variant: depth -DDEPTH_ONLY
//
// The skin cache is set 3 here (set 0 of the dispatches): sets 0 to 2 are the pass's own
// layouts, so the host's shadow map, bound at set 2 through the pass's pipeline layout, stays
// bound and valid for these draws (Vulkan keeps a bound set when the layouts agree on every set
// up to it and on the push constants; binding the cache at set 0 would disturb set 2).
//
// Inputs:  set 3 binding 1, the source vertices (for the joint: `SkinVertex`'s, or the
//            strongest of `BlendVertex`'s in the `blended` variant, for --color joints);
//          binding 2, skinned positions; binding 3, the indices; binding 4, the facet normals,
//          octahedral in 2 floats (skin.comp and face_normals.comp's outputs).
//          push constants `Push` (common.glsl): the camera.
//          The `motion` variants also read binding 6, the skinned positions of the frame
//          before (a copy the dispatches' command buffer made, `gpu::pass::compute`), and
//          binding 7, the slot's motion block (its header: the previous camera and the
//          viewport, motion.glsl), and output at locations 3 and 4 what lit.frag's motion
//          variant turns into a velocity, as skin.vert's motion variant does.
//          The `depth` variant (the shadow map's draw) reads only binding 2 and writes only
//          gl_Position. Its draw is INDEXED, through the mesh's index buffer: depth needs no
//          per-triangle normal, only each vertex's position, which the cache holds per vertex,
//          so gl_VertexIndex is the mesh vertex itself. The vertex shader then runs about once
//          per vertex (the post-transform cache reuses a vertex its neighbours already ran),
//          not once per corner (about six times per vertex on a closed mesh), and the depths
//          are the same: the same positions through the same matrix (BENCHMARKS.md, issue 18).
// Outputs: exactly flat.geom's, so lit.frag (its geometry variant) takes them unchanged:
//          location 0 `g_world`, location 1 `g_joint` (flat), location 2 `g_normal` (flat).
//          The normal is the same on all three corners, and flat: nothing is interpolated.
#version 450
#extension GL_GOOGLE_include_directive : require
#include "common.glsl"
#include "octahedral.glsl"

layout(std430, set = 3, binding = 2) readonly buffer Positions {
    float skinned[];
};
#ifndef DEPTH_ONLY
layout(std430, set = 3, binding = 3) readonly buffer Indices {
    uint indices[];
};
layout(std430, set = 3, binding = 1) readonly buffer Source {
    uint source[];
};
layout(std430, set = 3, binding = 4) readonly buffer Normals {
    float normals[];
};

layout(location = 0) out vec3 g_world;
layout(location = 1) flat out uint g_joint;
layout(location = 2) flat out vec3 g_normal;
#endif

#ifdef MOTION_VECTORS
layout(std430, set = 3, binding = 6) readonly buffer Previous {
    float previous[];
};
// The slot's motion block: only its header is read here (the previous palette after it is the
// vertex path's); motion.glsl's functions use it under the same name.
layout(std430, set = 3, binding = 7) readonly buffer Motion {
    mat4 previous_clip_from_world;
    vec4 viewport;
} motion;
#define VKSKIN_MOTION_BLOCK
#include "motion.glsl"
layout(location = 3) out vec3 v_pixel_now;
layout(location = 4) out vec3 v_pixel_before;
#endif

void main() {
#ifdef DEPTH_ONLY
    // The indexed draw: the index buffer already turned the corner into its mesh vertex.
    uint v = uint(gl_VertexIndex);
    vec3 world = vec3(skinned[3 * v], skinned[3 * v + 1], skinned[3 * v + 2]);
    gl_Position = pc.clip_from_world * vec4(world, 1.0);
#else
    // POI 34: vertex pulling: no geometry stage, yet a flat normal per triangle, because the
    // draw is non-indexed: vertex i knows its triangle (i / 3) and looks its corner up itself.
    uint i = uint(gl_VertexIndex);
    uint t = i / 3u;
    uint v = indices[i];
    vec3 world = vec3(skinned[3 * v], skinned[3 * v + 1], skinned[3 * v + 2]);
#ifdef MOTION_VECTORS
    // The same corner where the previous frame's dispatch put it, through the previous camera:
    // skin.vert's motion math, with the skinning already done (twice: once per frame).
    vec3 before = vec3(previous[3 * v], previous[3 * v + 1], previous[3 * v + 2]);
    precise vec4 now_clip = pc.clip_from_world * vec4(world, 1.0);
    precise vec4 before_clip = motion.previous_clip_from_world * vec4(before, 1.0);
    v_pixel_now = motion_pixel_w(now_clip);
    v_pixel_before = motion_pixel_w(before_clip);
#endif
#ifdef BLENDED
    g_joint = source[7 * v + 3] & 0xFFFFu; // the strongest joint, as blend.vert's v_joint
#else
    g_joint = source[4 * v + 3];
#endif
    g_world = world;
    g_normal = oct_decode(vec2(normals[2 * t], normals[2 * t + 1]));
    gl_Position = pc.clip_from_world * vec4(world, 1.0);
#endif
}
