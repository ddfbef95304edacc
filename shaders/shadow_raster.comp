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
// dispatch runs on all of them (BENCHMARKS.md, issue 18). A big triangle is one invocation's
// loop over its box: correct, and slow on a GPU for a mesh of a few huge triangles (say so).
//
// Inputs:  set 0 binding 2, the skinned positions (3 floats a vertex); binding 3, the indices
//          (3 a counter-clockwise triangle): the skin cache's set, as in face_normals.comp.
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

// A corner in the map's texel coordinates (x right, y down, texel centres at +0.5) and its
// depth: the viewport transform of a (0, 0, size, size) viewport with depths 0 to 1.
// Returns w <= 0 in .w for a corner the rasterizer would have to clip.
vec4 corner(uint v) {
    vec4 world = vec4(skinned[3 * v], skinned[3 * v + 1], skinned[3 * v + 2], 1.0);
    vec4 clip = r.light_from_world * world;
    vec3 ndc = clip.xyz / clip.w;
    float side = float(r.size);
    return vec4((ndc.xy * 0.5 + 0.5) * side, ndc.z, clip.w);
}

// POI 38: the edge function: twice the signed area of (a, b, p), positive on one side of the
// line ab, zero on it. Evaluated the same way, with the same operands in the same order, by both
// triangles that share an edge (the caller orders the edge's ends by vertex index and flips the
// sign), and `precise` forbids the compiler to fuse or reorder it differently in the two: the
// two values are exact negatives, so a texel centre on the shared edge is inside one of them or
// both, never neither. That is the rasterizer's watertightness, which hardware gets from
// snapping corners to fixed point; an inclusive test (>= 0) is enough here, because drawing a
// texel twice keeps the nearer depth, which is the one the map wants anyway.
float edge(vec2 a, vec2 b, vec2 p) {
    precise float e = (b.x - a.x) * (p.y - a.y) - (b.y - a.y) * (p.x - a.x);
    return e;
}

// The edge from corner i to corner j, oriented i → j, evaluated canonically (see edge()).
float oriented(uint vi, vec2 pi, uint vj, vec2 pj, vec2 p) {
    return vi < vj ? edge(pi, pj, p) : -edge(pj, pi, p);
}

void main() {
    uint t = gl_GlobalInvocationID.y * gl_NumWorkGroups.x * gl_WorkGroupSize.x
           + gl_GlobalInvocationID.x;
    if (t >= r.triangle_count) {
        return;
    }
    uint i0 = indices[3 * t], i1 = indices[3 * t + 1], i2 = indices[3 * t + 2];
    vec4 c0 = corner(i0), c1 = corner(i1), c2 = corner(i2);
    if (c0.w <= 0.0 || c1.w <= 0.0 || c2.w <= 0.0) {
        return;
    }
    // Twice the signed area in texels (the edge function of edge 0 → 1 at corner 2): zero
    // draws nothing, and its sign is the face the light sees.
    float s = edge(c0.xy, c1.xy, c2.xy);
    if (s == 0.0 || s * r.cull_sign > 0.0 || isnan(s) || isinf(s)) {
        return;
    }
    // The texel centres inside the triangle's box, clipped to the map.
    vec2 lo = min(min(c0.xy, c1.xy), c2.xy);
    vec2 hi = max(max(c0.xy, c1.xy), c2.xy);
    float last = float(r.size) - 1.0;
    int x0 = int(clamp(ceil(lo.x - 0.5), 0.0, last + 1.0));
    int y0 = int(clamp(ceil(lo.y - 0.5), 0.0, last + 1.0));
    int x1 = int(clamp(floor(hi.x - 0.5), -1.0, last));
    int y1 = int(clamp(floor(hi.y - 0.5), -1.0, last));
    // The depth's plane, for the slope: z = z0 + dzdx (x - x0) + dzdy (y - y0).
    vec3 d1 = c1.xyz - c0.xyz, d2 = c2.xyz - c0.xyz;
    float dzdx = (d1.z * d2.y - d2.z * d1.y) / s;
    float dzdy = (d2.z * d1.x - d1.z * d2.x) / s;
    // Vulkan's depth bias for a float depth format: m · slope + r · constant, with m the
    // largest depth slope (the max of the two, which the spec allows and lavapipe uses) and
    // r = 2^(e − 23), e the exponent of the triangle's largest depth.
    float zmax = max(max(abs(c0.z), abs(c1.z)), abs(c2.z));
    int e;
    frexp(zmax, e); // zmax = m · 2^e with m in [0.5, 1): its exponent is e − 1
    float bias = max(abs(dzdx), abs(dzdy)) * r.bias_slope
               + (zmax > 0.0 ? ldexp(1.0, e - 24) : 0.0) * r.bias_constant;
    float inv = 1.0 / s;
    for (int y = y0; y <= y1; ++y) {
        for (int x = x0; x <= x1; ++x) {
            vec2 p = vec2(float(x) + 0.5, float(y) + 0.5);
            // Each edge's function, oriented like s: all three share s's sign inside.
            float w2 = oriented(i0, c0.xy, i1, c1.xy, p) * inv;
            float w0 = oriented(i1, c1.xy, i2, c2.xy, p) * inv;
            float w1 = oriented(i2, c2.xy, i0, c0.xy, p) * inv;
            if (w0 < 0.0 || w1 < 0.0 || w2 < 0.0) {
                continue;
            }
            // The depth at the texel centre, interpolated across the triangle (linear in the
            // map for an orthographic light, as z/w is for any), then where the hardware
            // would clip it (outside 0..1 before the bias), biased and clamped to the
            // viewport's depth range.
            float z = w0 * c0.z + w1 * c1.z + w2 * c2.z;
            if (z < 0.0 || z > 1.0) {
                continue;
            }
            float d = min(z + bias, 1.0);
            // Not max(): -0.0 would come back as the largest uint of all.
            if (!(d > 0.0)) {
                d = 0.0;
            }
            // Positive floats order as their bits do: the smallest uint is the nearest depth.
            atomicMin(depth_bits[uint(y) * r.size + uint(x)], floatBitsToUint(d));
        }
    }
}
