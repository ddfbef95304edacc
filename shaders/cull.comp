// cull.comp: which crowd members the frame draws, and at which level of detail. One invocation
// per member: its clip's bounding sphere at its time, placed, against the six planes of the
// view frustum; a member outside costs no vertex work at all. A visible member is appended to
// its level of detail's list and counted in that level's indirect draw command, which the
// graphics pass then draws with vkCmdDrawIndexedIndirect (instanceCount = the count).
//
// With shadows, a second set of lists for the shadow map: a member outside the view can still
// cast a shadow into it (the low sun throws a long shadow across the picture from a member
// just beside it). Its shadow lies along the light, between the member and the lowest point
// any member reaches (where the ground is): the sphere swept along the light down to there.
// Where that swept sphere meets the view, the member goes into the shadow map's lists (every
// visible member does: the sweep starts at the sphere).
//
// Inputs:  set 0 binding 0 `Instances` (as crowd.vert), binding 2 `Spheres` (per clip and baked
//          frame: centre xyz, radius w, holding the figure up to the next frame), binding 3
//          `Clips` (as crowd.vert).
//          push constants: the camera, the eye, pixels per unit at unit distance, the members,
//          the levels of detail and their thresholds.
// Outputs: binding 1 `Visible` (level l's members at l * stride; the shadow map's at
//          (3 + l) * stride), binding 4 `Draws` (the indirect commands, the camera's three then
//          the shadow map's three, instanceCount counted here from 0; the CPU writes the rest
//          each frame), the count of members culled and of those drawn only into the map.
#version 450

layout(local_size_x = 64) in;

struct Instance {
    vec4 offset_time;
    uint clip;
    float half_cos;
    float half_sin;
    uint pad;
};
struct ClipInfo {
    uint first_key;
    uint frames;
    uint first_sphere;
    float rate;
    uint joints;
    uint pad0;
    uint pad1;
    uint pad2;
};
// VkDrawIndexedIndirectCommand, 20 bytes.
struct DrawCommand {
    uint index_count;
    uint instance_count;
    uint first_index;
    int vertex_offset;
    uint first_instance;
};

layout(std430, set = 0, binding = 0) readonly buffer Instances {
    Instance instances[];
};
layout(std430, set = 0, binding = 1) writeonly buffer Visible {
    uint visible[];
};
layout(std430, set = 0, binding = 2) readonly buffer Spheres {
    vec4 spheres[];
};
layout(std430, set = 0, binding = 3) readonly buffer Clips {
    ClipInfo clips[];
};
layout(std430, set = 0, binding = 4) buffer Draws {
    DrawCommand draws[6];
    uint culled;
    uint shadow_only;
};

layout(push_constant) uniform Push {
    mat4 clip_from_world;
    vec4 eye_scale;  // xyz: the camera's position; w: pixels per unit of size at unit distance
    uvec4 counts;    // x: members; y: levels of detail (1 to 3); z: stride of Visible per
                     // level; w: bit 0 to cull (else every member is drawn), bit 1 to make
                     // the shadow map's lists
    vec4 lod_pixels; // x: the bounding sphere's diameter on screen (pixels) from which level 0
                     // is drawn; y: from which level 1 is; below, level 2
    vec4 light;      // xyz: the unit direction towards the key light; w: the lowest height
                     // (along +Y, the crowd's up) a member reaches, where its shadow ends
} pc;

vec3 rotate(vec4 q, vec3 p) {
    return p + 2.0 * cross(q.xyz, cross(q.xyz, p) + q.w * p);
}

void main() {
    uint i = gl_GlobalInvocationID.x;
    if (i >= pc.counts.x) {
        return;
    }
    Instance m = instances[i];
    ClipInfo c = clips[m.clip];
    uint f = uint(clamp(m.offset_time.w * c.rate, 0.0, float(c.frames - 1u)));
    vec4 s = spheres[c.first_sphere + f];
    vec3 centre = rotate(vec4(0.0, m.half_sin, 0.0, m.half_cos), s.xyz) + m.offset_time.xyz;
    float radius = s.w;

    // POI 30: frustum culling. The planes are rows of clip_from_world combined (Gribb and
    // Hartmann): a point is inside where -w <= x <= w, -w <= y <= w and 0 <= z <= w (Vulkan's
    // depth range). A sphere is out when its centre lies more than its radius outside one.
    bool cull = (pc.counts.w & 1u) != 0u;
    bool shadows = (pc.counts.w & 2u) != 0u;
    // The shadow's far end: the centre carried along the light until the sphere's shadow has
    // passed below the lowest height a member reaches (the floor: the lowest baked sphere, moved
    // down with a member whose clip's cycle descends). The sphere's shadow is a cylinder along
    // the light; a point of it at distance s from the centre, within the radius r of the axis,
    // is at height centre.y - s * rise + (at most r), so every point of it above the floor has
    // s <= (centre.y - floor + r) / rise: a capsule of radius r from the centre to there holds
    // all of it (stopping where the centre meets the floor would miss the shadow's far tip when
    // the light is lower than 45 degrees). A light near the horizon (or below it) throws the
    // shadow anywhere: the member is kept for the map.
    float rise = pc.light.y;
    bool sweep = rise > 0.05;
    float floor_y = pc.light.w + min(m.offset_time.y, 0.0);
    vec3 far_end =
        centre - pc.light.xyz * (max(centre.y - floor_y + radius, 0.0) / max(rise, 0.05));
    bool in_view = true;
    bool shadow_in_view = true;
    if (cull) {
        mat4 t = transpose(pc.clip_from_world);
        vec4 planes[6] = vec4[6](t[3] + t[0], t[3] - t[0], t[3] + t[1], t[3] - t[1], t[2],
                                 t[3] - t[2]);
        for (int p = 0; p < 6; ++p) {
            float len = length(planes[p].xyz);
            float near_side = dot(planes[p].xyz, centre) + planes[p].w;
            if (near_side < -radius * len) {
                in_view = false;
                // The swept sphere (a capsule from the centre to the far end) is out of a
                // plane when both its ends are more than the radius outside it.
                float far_side = dot(planes[p].xyz, far_end) + planes[p].w;
                if (sweep && far_side < -radius * len) {
                    shadow_in_view = false;
                }
            }
        }
    }
    shadow_in_view = shadows && shadow_in_view;
    if (!in_view) {
        atomicAdd(culled, 1u);
        if (!shadow_in_view) {
            return;
        }
        atomicAdd(shadow_only, 1u);
    }

    // level of detail by size on screen: the sphere's diameter in pixels at its distance.
    float distance = max(length(centre - pc.eye_scale.xyz), 1e-6);
    float pixels = 2.0 * radius * pc.eye_scale.w / distance;
    uint lod = pixels >= pc.lod_pixels.x ? 0u : (pixels >= pc.lod_pixels.y ? 1u : 2u);
    lod = min(lod, pc.counts.y - 1u);
    if (in_view) {
        uint slot = atomicAdd(draws[lod].instance_count, 1u);
        visible[lod * pc.counts.z + slot] = i;
    }
    if (shadow_in_view) {
        uint slot = atomicAdd(draws[3u + lod].instance_count, 1u);
        visible[(3u + lod) * pc.counts.z + slot] = i;
    }
}
