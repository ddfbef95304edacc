// octahedral.glsl: a unit vector in two floats (Cigolle et al. 2014, "A Survey of Efficient
// Representations for Independent Unit Vectors"), for the skin cache's facet normals
// (face_normals.comp encodes, cache.vert decodes; the Rust twin, for the capture, is
// src/gpu/pass/compute.rs's `oct_decode`). Not compiled alone.
//
// The unit sphere is projected onto the octahedron |x| + |y| + |z| = 1, whose lower half is
// folded over the upper one onto the square [-1, 1]²: 8 bytes instead of 12, so a triangle's
// normal costs 8 bytes and the cache stays under 32 bytes a vertex (about two triangles a
// vertex). In f32 the round trip is exact to about 1e-7, far below a pixel's shade.
// The zero normal (a zero-area triangle, normal.glsl) has no direction: it is (2, 2), outside
// the square, and decodes to zero again.

vec2 oct_encode(vec3 n) {
    float l1 = abs(n.x) + abs(n.y) + abs(n.z);
    if (l1 == 0.0) {
        return vec2(2.0);
    }
    vec2 p = n.xy / l1;
    if (n.z < 0.0) {
        vec2 s = vec2(p.x >= 0.0 ? 1.0 : -1.0, p.y >= 0.0 ? 1.0 : -1.0);
        p = (1.0 - abs(p.yx)) * s;
    }
    return p;
}

vec3 oct_decode(vec2 p) {
    if (p.x > 1.5) {
        return vec3(0.0);
    }
    vec3 v = vec3(p, 1.0 - abs(p.x) - abs(p.y));
    float t = max(-v.z, 0.0);
    v.x += v.x >= 0.0 ? -t : t;
    v.y += v.y >= 0.0 ? -t : t;
    return normalize(v);
}
