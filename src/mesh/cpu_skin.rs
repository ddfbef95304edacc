//! The skinning and the flat normals on the CPU: the reference the GPU path is tested against.
//!
//! Each function mirrors a shader line for line, so that a difference between the two is a bug
//! in one of them, not a different formula:
//!
//! | here            | on the GPU                                                      |
//! |-----------------|-----------------------------------------------------------------|
//! | [`prepare`]     | (once, on the CPU: the joint-space vertices the GPU uploads)    |
//! | [`skin`]        | `shaders/skin.vert`: `world = joints[joint] * vec4(position, 1)` |
//! | [`flat_normals`]| `shaders/flat.geom`: `normalize(cross(p1 - p0, p2 - p0))`        |
//!
//! A degenerate triangle (zero area, or so thin that the cross product of its edges, scaled
//! so that their largest component is in [0.5, 1), has a squared length below
//! `f32::MIN_POSITIVE`, where GPUs flush to zero) gets the **zero normal**, never NaN: it is
//! lit by the ambient term only. The scaling ([`face_normal`]) keeps huge and tiny triangles
//! from overflowing or underflowing. The shader must do the same:
//! `int e; frexp(max(max3(abs(e1)), max3(abs(e2))), e); n = cross(ldexp(e1, ivec3(-e)),
//! ldexp(e2, ivec3(-e))); float l2 = dot(n, n); n = l2 > 1.17549435e-38 ? n * inversesqrt(l2)
//! : vec3(0.0);`

use glam::{Mat4, Vec3, Vec4};

use super::obj::Mesh;
use super::SkinVertex;

/// The preparation step, once per mesh: each vertex into its joint's space, by the inverse of
/// that joint's rest-pose world matrix (`joint_from_mesh = mesh_from_joint⁻¹` at rest).
///
/// `rest_world` is the rest pose in the mesh's frame (see [`super::bind::Alignment`]); the
/// same `mesh_from_bvh` must then premultiply every frame's matrices given to [`skin`].
///
/// # Panics
/// When `vertex_joint` does not have one entry per vertex, or names a joint `rest_world`
/// lacks ([`super::bind::bind`] never gives such a binding).
pub fn prepare(mesh: &Mesh, vertex_joint: &[u32], rest_world: &[Mat4]) -> Vec<SkinVertex> {
    assert_eq!(
        mesh.positions.len(),
        vertex_joint.len(),
        "one joint per vertex"
    );
    // POI 2: preparation. Inverting once per joint, not once per vertex.
    let joint_from_mesh: Vec<Mat4> = rest_world.iter().map(|m| m.inverse()).collect();
    mesh.positions
        .iter()
        .zip(vertex_joint)
        .map(|(&p, &j)| SkinVertex {
            position: joint_from_mesh[j as usize].transform_point3(p).to_array(),
            joint: j,
        })
        .collect()
}

/// Per frame: every vertex from its joint's space to the mesh's (world) frame, by that joint's
/// world matrix for this pose. Mirrors `shaders/skin.vert`.
pub fn skin(vertices: &[SkinVertex], world: &[Mat4]) -> Vec<Vec3> {
    let mut out = Vec::with_capacity(vertices.len());
    skin_into(vertices, world, &mut out);
    out
}

/// [`skin`] into a reused buffer.
pub fn skin_into(vertices: &[SkinVertex], world: &[Mat4], out: &mut Vec<Vec3>) {
    out.clear();
    out.extend(vertices.iter().map(|v| skin_vertex(v, world)));
}

/// One vertex's world position: its joint's world matrix times its joint-space position.
#[inline]
pub fn skin_vertex(v: &SkinVertex, world: &[Mat4]) -> Vec3 {
    // POI 14: skinning, `world = joints[joint] * vec4(position, 1.0)` in the vertex shader.
    let p = Vec4::new(v.position[0], v.position[1], v.position[2], 1.0);
    (world[v.joint as usize] * p).truncate()
}

/// One normal per triangle, from the posed positions. Mirrors `shaders/flat.geom`.
pub fn flat_normals(positions: &[Vec3], triangles: &[[u32; 3]]) -> Vec<Vec3> {
    let mut out = Vec::with_capacity(triangles.len());
    flat_normals_into(positions, triangles, &mut out);
    out
}

/// [`flat_normals`] into a reused buffer.
pub fn flat_normals_into(positions: &[Vec3], triangles: &[[u32; 3]], out: &mut Vec<Vec3>) {
    out.clear();
    out.extend(triangles.iter().map(|&[a, b, c]| {
        let (p0, p1, p2) = (
            positions[a as usize],
            positions[b as usize],
            positions[c as usize],
        );
        face_normal(p0, p1, p2)
    }));
}

/// `normalize(cross(p1 − p0, p2 − p0))`, or zero for a degenerate triangle.
///
/// The two edges are first scaled by the power of two that brings their largest component
/// to [0.5, 1) (`frexp`'s convention). The cross product multiplies two lengths and its
/// squared length four, so in `f32` a triangle with legs of 1e20 overflowed (`inf / inf`:
/// a NaN normal) and one with legs of 1e-10 underflowed (the zero normal of a degenerate one).
/// Scaling by a power of two is exact, so wherever the plain formula neither overflows nor
/// underflows the result is the same, bit for bit; only the triangles it broke change. A
/// triangle with an infinite or NaN corner (which no checked input gives) gets zero.
pub fn face_normal(p0: Vec3, p1: Vec3, p2: Vec3) -> Vec3 {
    // the flat normal, recomputed every frame from the skinned corners (the GPU's is
    // `flat_normal` in shaders/normal.glsl, line for line).
    let (e1, e2) = (p1 - p0, p2 - p0);
    let largest = e1.abs().max(e2.abs()).max_element();
    if !largest.is_finite() {
        return Vec3::ZERO;
    }
    let e = frexp_exponent(largest); // largest = m · 2^e, m in [0.5, 1)
    let n = ldexp(e1, -e).cross(ldexp(e2, -e));
    let l2 = n.dot(n);
    if l2 > f32::MIN_POSITIVE {
        n * (1.0 / l2.sqrt())
    } else {
        Vec3::ZERO
    }
}

/// GLSL's `frexp` exponent of a finite `x`: the `e` with `x = m · 2^e`, `|m|` in [0.5, 1).
/// Read from the float's exponent bits; zero and subnormals count as the smallest normal
/// exponent (they are then scaled up as far as one power of two allows, which is enough to
/// tell a tiny triangle from a degenerate one).
fn frexp_exponent(x: f32) -> i32 {
    let biased = ((x.to_bits() >> 23) & 0xff).max(1) as i32;
    biased - 126
}

/// GLSL's `ldexp(v, e)`: `v · 2^e`, exact (only the exponent changes) while the result stays
/// a normal float. `e` is clamped so that the factor itself is one.
fn ldexp(v: Vec3, e: i32) -> Vec3 {
    v * f32::from_bits(((e + 127).clamp(1, 254) as u32) << 23)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn degenerate_triangles_get_the_zero_normal() {
        let p = Vec3::new(1.0, 2.0, 3.0);
        assert_eq!(face_normal(p, p, p), Vec3::ZERO);
        assert_eq!(face_normal(p, p + Vec3::X, p + 2.0 * Vec3::X), Vec3::ZERO);
        let tiny = Vec3::splat(1e-30);
        assert!(face_normal(Vec3::ZERO, tiny * Vec3::X, tiny * Vec3::Y).is_finite());
        assert_eq!(
            face_normal(Vec3::ZERO, Vec3::X, Vec3::Y),
            Vec3::Z,
            "counter-clockwise seen from +Z faces +Z"
        );
    }
}
