//! **Dual quaternion skinning** (DQS; Kavan, Collins, Žára, O'Sullivan, "Skinning with Dual
//! Quaternions", 2007, its DLB: dual quaternion linear blending): the CPU reference the dual
//! quaternion vertex shader mirrors.
//!
//! Linear blend skinning ([`super::blend`]) averages matrices, and an average of rotations is not
//! a rotation: twisted 180°, two rotations average to a flat matrix (the "candy wrapper").
//! A *unit dual quaternion* `q̂ = q + ε·½ t q` stands for a rotation `q` followed by a
//! translation `t`; blending unit dual quaternions and normalising the result gives again a
//! rotation plus a translation, so the skin keeps its thickness.
//!
//! | here                    | on the GPU                                                     |
//! |-------------------------|----------------------------------------------------------------|
//! | [`dualquat_palette`]    | (per frame, on the CPU: the palette, 8 floats per joint)       |
//! | `skin_dualquat_vertex`| flip, blend, normalise, transform (the GLSL is next to it)      |
//!
//! The vertices are the blended modes' [`BlendVertex`]: the same upload as linear blending;
//! only the palette differs, and it is half the bytes (32 per joint instead of 64).

use glam::{Mat3, Mat4, Quat, Vec3, Vec4};

use super::blend::BlendVertex;

/// A unit dual quaternion: rotation `real`, then translation `t`, stored as
/// `dual = ½ · (t, 0) · real`. 32 bytes, as the shader reads it:
///
/// ```glsl
/// struct DualQuat { vec4 real; vec4 dual; };          // (x, y, z, w) each
/// layout(std430, set = 0, binding = 0) readonly buffer Joints { DualQuat joints[]; };
/// ```
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DualQuat {
    /// The rotation quaternion (x, y, z, w).
    pub real: [f32; 4],
    /// Half the translation times the rotation, as a quaternion (x, y, z, w).
    pub dual: [f32; 4],
}

const _: () = assert!(std::mem::size_of::<DualQuat>() == 32);

impl DualQuat {
    /// The identity: no rotation, no translation.
    pub const IDENTITY: DualQuat = DualQuat {
        real: [0.0, 0.0, 0.0, 1.0],
        dual: [0.0; 4],
    };

    /// Rotation `rotation` (a unit quaternion) followed by translation `translation`.
    pub fn from_rotation_translation(rotation: Quat, translation: Vec3) -> Self {
        let t = Quat::from_xyzw(translation.x, translation.y, translation.z, 0.0);
        let dual = (t * rotation) * 0.5;
        DualQuat {
            real: rotation.to_array(),
            dual: dual.to_array(),
        }
    }

    /// The dual quaternion of a rigid matrix (rotation + translation, no scale): the rotation
    /// from its upper 3×3, the translation from its last column. The caller guarantees the
    /// matrix is rigid; `skin_transform_is_rigid` tells how far from rigid one is.
    pub fn from_rigid(m: &Mat4) -> Self {
        let rotation = Quat::from_mat3(&Mat3::from_mat4(*m)).normalize();
        Self::from_rotation_translation(rotation, m.w_axis.truncate())
    }

    /// The rotation part.
    pub fn rotation(&self) -> Quat {
        Quat::from_array(self.real)
    }

    /// The translation part, `t = 2 · dual · real*` (for a unit `real`).
    pub fn translation(&self) -> Vec3 {
        let t = Quat::from_array(self.dual) * Quat::from_array(self.real).conjugate() * 2.0;
        Vec3::new(t.x, t.y, t.z)
    }

    /// The point `p` moved by this (unit) dual quaternion.
    pub fn transform_point3(&self, p: Vec3) -> Vec3 {
        transform(Vec4::from_array(self.real), Vec4::from_array(self.dual), p)
    }
}

crate::testing_pub! {
/// How far a matrix is from a rotation plus a translation: the largest deviation of its upper
/// 3×3 from orthonormal with determinant +1 (`|MᵀM − I|` entries and `|det − 1|`).
fn skin_transform_is_rigid(m: &Mat4) -> f32 {
    let r = Mat3::from_mat4(*m);
    let g = r.transpose() * r - Mat3::IDENTITY;
    let worst = g
        .to_cols_array()
        .iter()
        .fold(0.0f32, |a, &x| a.max(x.abs()));
    worst.max((r.determinant() - 1.0).abs())
}
}

/// Per frame: the dual quaternion palette, from the linear blend palette
/// ([`super::blend::linear_palette`]).
///
/// **Why the alignment does not break rigidity.** Each palette matrix is the skin transform
/// `mesh_from_joint(t) · joint_from_mesh(rest)`, with both matrices in the mesh's frame:
/// `mesh_from_bvh · world_from_joint(t) · joint_from_rest · bvh_from_mesh`. The BVH part
/// `world_from_joint(t) · joint_from_rest` is rigid (BVH joints rotate and translate, never
/// scale), and conjugating a rigid motion by `mesh_from_bvh` (a turn, a uniform scale and a
/// translation) gives a rigid motion again: the scale `s` on the left and `1/s` on the right
/// cancel in the 3×3 and only scale the translation. So the palette matrix, not
/// `mesh_from_bvh · world_from_joint(t)` (which carries the scale), is what becomes a dual
/// quaternion; tests/mesh_blend.rs checks it for a scaled alignment.
pub fn dualquat_palette(linear_palette: &[Mat4]) -> Vec<DualQuat> {
    let mut out = Vec::with_capacity(linear_palette.len());
    dualquat_palette_into(linear_palette, &mut out);
    out
}

/// [`dualquat_palette`] into a reused buffer.
pub fn dualquat_palette_into(linear_palette: &[Mat4], out: &mut Vec<DualQuat>) {
    out.clear();
    // the dual quaternion palette: per joint the unit dual quaternion of the same skin
    // transform, 8 floats (half a mat4).
    out.extend(linear_palette.iter().map(DualQuat::from_rigid));
}

/// Per frame, dual quaternion skinning of every vertex. Mirrors the dual quaternion shader.
pub fn skin_dualquat(vertices: &[BlendVertex], palette: &[DualQuat]) -> Vec<Vec3> {
    let mut out = Vec::with_capacity(vertices.len());
    skin_dualquat_into(vertices, palette, &mut out);
    out
}

/// [`skin_dualquat`] into a reused buffer.
pub fn skin_dualquat_into(vertices: &[BlendVertex], palette: &[DualQuat], out: &mut Vec<Vec3>) {
    out.clear();
    out.extend(vertices.iter().map(|v| skin_dualquat_vertex(v, palette)));
}

/// One vertex, Kavan's DLB: flip each influence into the hemisphere of the strongest, blend,
/// normalise, transform.
///
/// ```glsl
/// DualQuat d0 = joints[j.x], d1 = joints[j.y], d2 = joints[j.z], d3 = joints[j.w];
/// // q and −q are the same rotation; blend them as neighbours, not opposites.
/// float s1 = dot(d0.real, d1.real) < 0.0 ? -1.0 : 1.0;   // likewise s2, s3
/// vec4 real = w.x * d0.real + w.y * s1 * d1.real + w.z * s2 * d2.real + w.w * s3 * d3.real;
/// vec4 dual = w.x * d0.dual + w.y * s1 * d1.dual + w.z * s2 * d2.dual + w.w * s3 * d3.dual;
/// float len = length(real);   // ≥ w.x ≥ 1/4: every term leans toward d0.real
/// real /= len; dual /= len;
/// vec3 world = position + 2.0 * cross(real.xyz, cross(real.xyz, position) + real.w * position)
///            + 2.0 * (real.w * dual.xyz - dual.w * real.xyz + cross(real.xyz, dual.xyz));
/// ```
///
/// The length cannot be zero: after the flips every real part has a non-negative dot product
/// with the strongest one, so `dot(real, d0.real) ≥ w.x · 1`, and the strongest weight of four
/// that sum to 1 is at least 1/4.
#[inline]
pub(crate) fn skin_dualquat_vertex(v: &BlendVertex, palette: &[DualQuat]) -> Vec3 {
    let w = v.weights();
    let j = v.joints;
    let d0 = &palette[j[0] as usize];
    let r0 = Vec4::from_array(d0.real);
    // POI 20: dual quaternion skinning: flip into the strongest influence's hemisphere, blend.
    let mut real = r0 * w[0];
    let mut dual = Vec4::from_array(d0.dual) * w[0];
    for k in 1..4 {
        let d = &palette[j[k] as usize];
        let r = Vec4::from_array(d.real);
        let s = if r0.dot(r) < 0.0 { -w[k] } else { w[k] };
        real += r * s;
        dual += Vec4::from_array(d.dual) * s;
    }
    // normalise the blend (both parts by the real part's length), then transform.
    let len = real.length();
    transform(real / len, dual / len, v.position())
}

/// `p` moved by the unit dual quaternion (real, dual): rotate by `real`, then translate by
/// `2 · (real.w · dual.xyz − dual.w · real.xyz + real.xyz × dual.xyz)`.
#[inline]
fn transform(real: Vec4, dual: Vec4, p: Vec3) -> Vec3 {
    let (r, rw) = (real.truncate(), real.w);
    let (d, dw) = (dual.truncate(), dual.w);
    let rotated = p + 2.0 * r.cross(r.cross(p) + rw * p);
    rotated + 2.0 * (rw * d - dw * r + r.cross(d))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_dual_quaternion_moves_points_as_its_matrix() {
        let m = Mat4::from_rotation_translation(
            Quat::from_euler(glam::EulerRot::ZXY, 0.3, -1.2, 2.9),
            Vec3::new(3.0, -4.0, 0.5),
        );
        assert!(skin_transform_is_rigid(&m) < 1e-6);
        let dq = DualQuat::from_rigid(&m);
        assert!(dq
            .translation()
            .abs_diff_eq(Vec3::new(3.0, -4.0, 0.5), 1e-5));
        for p in [Vec3::ZERO, Vec3::X, Vec3::new(-2.0, 7.0, 1.5)] {
            assert!(
                dq.transform_point3(p)
                    .abs_diff_eq(m.transform_point3(p), 1e-5),
                "{p}"
            );
        }
        assert_eq!(
            DualQuat::IDENTITY.transform_point3(Vec3::new(1.0, 2.0, 3.0)),
            Vec3::new(1.0, 2.0, 3.0)
        );
        assert!(skin_transform_is_rigid(&Mat4::from_scale(Vec3::splat(2.0))) > 1.0);
    }
}
