// shadow_raster.comp: the compute skinning path's shadow map, rasterized in a compute shader
// (`--shadow-raster compute`): one invocation per triangle of the skin cache writes the depth the
// key light sees at every map texel its triangle covers, with an atomic minimum. The same
// depths the depth-only draw (cache.vert's `depth` variant, `--shadow-raster hardware`) writes:
// the same positions through the same matrix, the same texel centres, the same faces culled,
// the same slope-scaled bias; tests/gpu_shadow_raster.rs compares the two maps texel by texel.
//
// Why a rasterizer in a compute shader: on the compute path every vertex is already skinned
// (skin.comp), so the map needs only each triangle's three corners. A figure's triangles are
// small in the map (a 99k-vertex figure covers about two texels per triangle in a 1024² map),
// and small triangles are where a hardware rasterizer spends its time on work per triangle
// (setup, binning) rather than per texel: Nanite rasterizes its small triangles in compute for
// that reason. On lavapipe the hardware path's triangle setup runs on one CPU thread; this
// dispatch runs on all of them (BENCHMARKS.md, issue 18).
//
// Two dispatches, this file's two variants. The first (one invocation a triangle) rasterizes
// every triangle whose box holds at most SMALL_TEXELS texel centres itself, and appends each
// bigger one to a list, counting the second dispatch's workgroups into the list's head (its
// VkDispatchIndirectCommand). The second (`big`, vkCmdDispatchIndirect) gives each listed
// triangle one workgroup per STRIP of its rows, its 64 invocations taking a column each.
// Why not one loop per triangle, however big: on a GPU one invocation looping over a
// million texels stalls its whole subgroup; and llvmpipe (lavapipe) stops any loop nest after
// 65,535 iterations, which cut a 512 × 128 texel corner off a big triangle's depths here. So no
// invocation of either dispatch iterates more than 4,096 times.
//
// variant: big -DBIG_TRIANGLES
//
// Inputs:  set 0 binding 2, the skinned positions (3 floats a vertex); binding 3, the indices
//          (3 a counter-clockwise triangle): the skin cache's set, as in face_normals.comp;
//          binding 8, the list of big triangles (the first dispatch writes it, after the host
//          zeroed its 16-byte head; the second reads it).
//          push constants `Raster`: the light's clip_from_world (orthographic, or any matrix
//          whose w stays positive over the figure: a triangle with a corner at w <= 0 is left
//          out, where the hardware would clip it), the triangle count, the map's side, which
//          faces to cull, the bias.
// Outputs: set 1 binding 0, the map: size * size uints, row-major, y down as a viewport of
//          height +size lays it out; each the bits of a float depth in [0, 1]. The host clears
//          it to the bits of 1.0 before the dispatch and copies it into the D32_SFLOAT map after
//          (a buffer-to-image copy of the depth aspect reads exactly these bits).
#version 450

layout(local_size_x = 64) in;

layout(std430, set = 0, binding = 2) readonly buffer Positions {
    float skinned[];
};
layout(std430, set = 0, binding = 3) readonly buffer Indices {
    uint indices[];
};
// The big triangles: the head is the second dispatch's VkDispatchIndirectCommand (x: the
// listed triangles up to 65,535, y: the strips of the tallest, z: how many times 65,535),
// then the count, then the triangles' indices.
layout(std430, set = 0, binding = 8) buffer Big {
    uint groups_x;
    uint groups_y;
    uint groups_z;
    uint big_count;
    uint big[];
};
layout(std430, set = 1, binding = 0) buffer Map {
    uint depth_bits[];
};

layout(push_constant) uniform Raster {
    mat4 light_from_world;
    uint triangle_count;
    uint size;
    // +1: cull a triangle whose area s (below) is positive (Vulkan's clockwise, its BACK face
    // with the pipelines' COUNTER_CLOCKWISE front), -1: negative (FRONT), 0: none.
    float cull_sign;
    // The rasterizer's depth bias (VkPipelineRasterizationStateCreateInfo's): the slope
    // factor times the triangle's largest depth slope per texel, plus the constant factor
    // times the float format's step at the triangle's largest depth.
    float bias_slope;
    float bias_constant;
} r;

// The most texel centres a triangle's box may hold for the first dispatch to rasterize it.
const int SMALL_TEXELS = 4096;
// Rows of the map per workgroup of the second dispatch (64 columns at a time: at most
// STRIP * 4096 / 64 = 1024 iterations an invocation on the largest map).
const int STRIP = 16;
// The largest corner coordinate, in texels, the first dispatch takes (2^20: a thousand maps
// of 1024 texels away, and still 1/8 texel of float precision).
const float GUARD_BAND = 1048576.0;
// maxComputeWorkGroupCount[0] is at least 65,535 on every device.
const uint MAX_GROUPS_X = 65535u;

// A corner in the map's texel coordinates (x right, y down, texel centres at +0.5) and its
// depth: the viewport transform of a (0, 0, size, size) viewport with depths 0 to 1.
// Returns w <= 0 in .w for a corner the rasterizer would have to clip. `precise`: both
// dispatches (two pipelines) must compute a shared corner bit for bit the same (edge()).
vec4 corner(uint v) {
    vec4 world = vec4(skinned[3 * v], skinned[3 * v + 1], skinned[3 * v + 2], 1.0);
    precise vec4 clip = r.light_from_world * world;
    precise vec3 ndc = clip.xyz / clip.w;
    float side = float(r.size);
    precise vec2 texel = (ndc.xy * 0.5 + 0.5) * side;
    return vec4(texel, ndc.z, clip.w);
}

// POI 38: the edge function: twice the signed area of (a, b, p), positive on one side of the
// line ab, zero on it. Evaluated the same way, with the same operands in the same order, by both
// triangles that share an edge (the caller orders the edge's ends by their place in the map and
// flips the sign: canonical()), and `precise` forbids the compiler to fuse or reorder it differently in the two: the
// two values are exact negatives, so a texel centre on the shared edge is inside one of them or
// both, never neither. That is the rasterizer's watertightness, which hardware gets from
// snapping corners to fixed point; an inclusive test (>= 0) is enough here, because drawing a
// texel twice keeps the nearer depth, which is the one the map wants anyway.
float edge(vec2 a, vec2 b, vec2 p) {
    precise float e = (b.x - a.x) * (p.y - a.y) - (b.y - a.y) * (p.x - a.x);
    return e;
}

// An edge as both triangles that share it evaluate it: from the end that comes first in the
// map (the smaller x, then the smaller y) to the other (see edge()), and the sign that orients it
// like its triangle's own i → j. Ordered by position rather than by vertex index, so that a seam
// (the same corner twice in the vertex buffer, under two indices, as OBJ and glTF split
// vertices by their texture coordinates) is watertight too.
struct Edge {
    vec2 a, b;
    float sign;
};

Edge canonical(vec2 pi, vec2 pj) {
    Edge e;
    bool forward = pi.x < pj.x || (pi.x == pj.x && pi.y < pj.y);
    e.a = forward ? pi : pj;
    e.b = forward ? pj : pi;
    e.sign = forward ? 1.0 : -1.0;
    return e;
}

// One triangle, set up for its texels.
struct Triangle {
    Edge e01, e12, e20; // oriented 0 → 1, 1 → 2, 2 → 0
    vec3 z;       // the corners' depths
    float inv;    // 1 / s
    float side;   // the sign of s
    float bias;
    ivec2 lo, hi; // the texel centres inside its box, clipped to the map (empty: lo > hi)
};

// Sets triangle t up; false when it draws nothing (a corner to clip, zero area, culled, or
// its box outside the map).
bool set_up(uint t, out Triangle tri) {
    uint i0 = indices[3 * t], i1 = indices[3 * t + 1], i2 = indices[3 * t + 2];
    vec4 c0 = corner(i0), c1 = corner(i1), c2 = corner(i2);
    if (c0.w <= 0.0 || c1.w <= 0.0 || c2.w <= 0.0) {
        return false;
    }
    // Outside the guard band, where a float no longer places a texel centre within a small
    // fraction of a texel (and 1 / s may flush to zero), the hardware would clip; this leaves
    // the triangle out. A light fitted to the figure (shadow::fit_light) puts every corner in
    // the map.
    vec2 far = max(max(abs(c0.xy), abs(c1.xy)), abs(c2.xy));
    if (any(greaterThan(far, vec2(GUARD_BAND)))) {
        return false;
    }
    // Twice the signed area in texels (the edge function of edge 0 → 1 at corner 2): zero
    // draws nothing, and its sign is the face the light sees.
    float s = edge(c0.xy, c1.xy, c2.xy);
    if (s == 0.0 || s * r.cull_sign > 0.0 || isnan(s) || isinf(s)) {
        return false;
    }
    tri.e01 = canonical(c0.xy, c1.xy);
    tri.e12 = canonical(c1.xy, c2.xy);
    tri.e20 = canonical(c2.xy, c0.xy);
    tri.z = vec3(c0.z, c1.z, c2.z);
    tri.inv = 1.0 / s;
    tri.side = sign(s);
    vec2 lo = min(min(c0.xy, c1.xy), c2.xy);
    vec2 hi = max(max(c0.xy, c1.xy), c2.xy);
    float last = float(r.size) - 1.0;
    tri.lo = ivec2(clamp(ceil(lo - 0.5), vec2(0.0), vec2(last + 1.0)));
    tri.hi = ivec2(clamp(floor(hi - 0.5), vec2(-1.0), vec2(last)));
    // The depth's plane, for the slope: z = z0 + dzdx (x - x0) + dzdy (y - y0).
    vec3 d1 = c1.xyz - c0.xyz, d2 = c2.xyz - c0.xyz;
    float dzdx = (d1.z * d2.y - d2.z * d1.y) / s;
    float dzdy = (d2.z * d1.x - d1.z * d2.x) / s;
    // Vulkan's depth bias for a float depth format: m · slope + r · constant, with m the
    // largest depth slope (the max of the two, which the spec allows and lavapipe uses) and
    // r = 2^(e − 23), e the exponent of the largest depth of the triangle as the hardware
    // draws it, clipped to 0..1.
    float zmax = clamp(max(max(c0.z, c1.z), c2.z), 0.0, 1.0);
    int e;
    frexp(zmax, e); // zmax = m · 2^e with m in [0.5, 1): its exponent is e − 1
    tri.bias = max(abs(dzdx), abs(dzdy)) * r.bias_slope
             + (zmax > 0.0 ? ldexp(1.0, e - 24) : 0.0) * r.bias_constant;
    return all(lessThanEqual(tri.lo, tri.hi));
}

// The triangle's depth at texel (x, y), into the map where it is inside and nearer.
void texel(Triangle tri, int x, int y) {
    vec2 p = vec2(float(x) + 0.5, float(y) + 0.5);
    // Each edge's function, oriented like s: all three share s's sign inside (tested on the
    // functions themselves, so that no rounding of 1 / s decides it).
    float e2 = tri.e01.sign * edge(tri.e01.a, tri.e01.b, p);
    float e0 = tri.e12.sign * edge(tri.e12.a, tri.e12.b, p);
    float e1 = tri.e20.sign * edge(tri.e20.a, tri.e20.b, p);
    if (e0 * tri.side < 0.0 || e1 * tri.side < 0.0 || e2 * tri.side < 0.0) {
        return;
    }
    // Over s, each is the barycentric weight of the corner opposite. The depth at the texel
    // centre, interpolated across the triangle (linear in the map for an orthographic light, as
    // z/w is for any), then where the hardware would clip it (outside 0..1 before the bias, or
    // not a number: the hardware's LESS test would reject a NaN), biased and clamped to the
    // viewport's depth range.
    float z = (e0 * tri.z.x + e1 * tri.z.y + e2 * tri.z.z) * tri.inv;
    if (!(z >= 0.0 && z <= 1.0)) {
        return;
    }
    float d = z + tri.bias;
    if (isnan(d)) {
        return;
    }
    d = min(d, 1.0);
    // Not max(): -0.0 would come back as the largest uint of all.
    if (!(d > 0.0)) {
        d = 0.0;
    }
    // Positive floats order as their bits do: the smallest uint is the nearest depth.
    atomicMin(depth_bits[uint(y) * r.size + uint(x)], floatBitsToUint(d));
}

void main() {
#ifndef BIG_TRIANGLES
    uint t = gl_GlobalInvocationID.y * gl_NumWorkGroups.x * gl_WorkGroupSize.x
           + gl_GlobalInvocationID.x;
    if (t >= r.triangle_count) {
        return;
    }
    Triangle tri;
    if (!set_up(t, tri)) {
        return;
    }
    ivec2 extent = tri.hi - tri.lo + 1;
    if (extent.x * extent.y > SMALL_TEXELS) {
        // Too big for one invocation: to the list, and one more workgroup row for the second
        // dispatch (atomicMax, so that the head holds the largest of every writer's counts).
        uint k = atomicAdd(big_count, 1u);
        big[k] = t;
        atomicMax(groups_x, min(k + 1u, MAX_GROUPS_X));
        atomicMax(groups_y, uint(extent.y + STRIP - 1) / uint(STRIP));
        atomicMax(groups_z, k / MAX_GROUPS_X + 1u);
        return;
    }
    for (int y = tri.lo.y; y <= tri.hi.y; ++y) {
        for (int x = tri.lo.x; x <= tri.hi.x; ++x) {
            texel(tri, x, y);
        }
    }
#else
    // One listed triangle, STRIP rows of the map, 64 columns at a time.
    uint k = gl_WorkGroupID.z * MAX_GROUPS_X + gl_WorkGroupID.x;
    if (k >= big_count) {
        return;
    }
    Triangle tri;
    if (!set_up(big[k], tri)) {
        return; // never: the first dispatch listed it after the same set-up
    }
    // Strips of the triangle's own rows: the head's y is the tallest listed triangle's count.
    int y0 = tri.lo.y + int(gl_WorkGroupID.y) * STRIP;
    int y1 = min(tri.hi.y, y0 + STRIP - 1);
    for (int y = y0; y <= y1; ++y) {
        for (int x = tri.lo.x + int(gl_LocalInvocationID.x); x <= tri.hi.x; x += 64) {
            texel(tri, x, y);
        }
    }
#endif
}
