// normal.glsl: the flat normal of a triangle from two of its edges, the one function that
// flat.geom and lit.frag's `derivatives` variant share with the CPU reference
// (src/mesh/cpu_skin.rs, face_normal).
//
// The plain formula is normalize(cross(e1, e2)). Two things make it safe for any float:
// - The edges are first scaled by a power of two that brings the longest component to
//   [0.5, 1). That is exact (only the exponent changes), so not one bit of an ordinary normal
//   changes, but the products inside cross and dot no longer overflow for legs of 1e20 (whose
//   squares, 1e40, are past the largest float) nor underflow for legs of 1e-20.
// - A zero-area triangle has no direction: it gets the zero normal, never NaN.
//   1.17549435e-38 is FLT_MIN.

vec3 flat_normal(vec3 e1, vec3 e2) {
    vec3 a = max(abs(e1), abs(e2));
    float largest = max(a.x, max(a.y, a.z));
    if (isinf(largest) || isnan(largest)) {
        return vec3(0.0);
    }
    int e;
    frexp(largest, e); // largest = m * 2^e, m in [0.5, 1)
    vec3 n = cross(ldexp(e1, ivec3(-e)), ldexp(e2, ivec3(-e)));
    float l2 = dot(n, n);
    return l2 > 1.17549435e-38 ? n * inversesqrt(l2) : vec3(0.0);
}
