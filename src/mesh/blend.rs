//! Several joints per vertex: the weights, the vertex the GPU stores for the blended modes, and
//! **linear blend skinning** (LBS), the CPU reference the blended vertex shader mirrors.
//!
//! The rigid path ([`super::cpu_skin`]) is the first lesson: each vertex follows one joint, so it
//! is stored in that joint's space and one matrix product poses it. Real characters blend up to
//! four joints per vertex. This file is the second lesson, and [`super::dualquat`] the third.
//!
//! | here                  | on the GPU (the blended vertex shader)                              |
//! |-----------------------|---------------------------------------------------------------------|
//! | [`BlendVertex`]       | its vertex input: bind-space position, 4 joints, 4 weights           |
//! | [`linear_palette`]    | (per frame, on the CPU: the palette it reads)                        |
//! | `skin_linear_vertex`| `world = (w.x·joints[j.x] + … + w.w·joints[j.w]) * vec4(position, 1)`|

use glam::{Mat4, Vec3, Vec4};

use super::bind::VertexWeights;
use super::{MeshError, Result};

/// The three ways to skin (`--blend`): one joint per vertex, or up to four blended linearly or
/// as dual quaternions.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum BlendMode {
    /// One joint per vertex, joint-space vertices ([`super::cpu_skin`]): the first lesson.
    Rigid,
    /// Linear blend skinning of up to four joints ([`skin_linear`]).
    Linear,
    /// Dual quaternion skinning of up to four joints ([`super::dualquat`]).
    DualQuat,
}

impl BlendMode {
    /// Every mode, in the order of their cost.
    pub const ALL: [BlendMode; 3] = [BlendMode::Rigid, BlendMode::Linear, BlendMode::DualQuat];

    /// `"rigid"`, `"linear"` or `"dualquat"`, as the command line spells it.
    pub fn name(self) -> &'static str {
        match self {
            BlendMode::Rigid => "rigid",
            BlendMode::Linear => "linear",
            BlendMode::DualQuat => "dualquat",
        }
    }
}

impl std::str::FromStr for BlendMode {
    type Err = String;
    fn from_str(s: &str) -> std::result::Result<Self, String> {
        BlendMode::ALL
            .into_iter()
            .find(|m| m.name() == s)
            .ok_or_else(|| format!("expected rigid, linear or dualquat, found \"{s}\""))
    }
}

impl VertexWeights {
    /// One joint with weight 1: a vertex bound rigidly. With such weights every blended mode
    /// poses the vertex exactly as the rigid path does.
    pub fn rigid(joint: u32) -> Self {
        VertexWeights {
            joints: [joint; 4],
            weights: [1.0, 0.0, 0.0, 0.0],
        }
    }

    /// The four strongest of `influences` (joint, weight), renormalised to sum to 1.
    ///
    /// The rules, in order: weights that are not finite or not above 0 are dropped; a joint
    /// listed twice has its weights added; equal weights are broken by the lower joint index
    /// (MakeHuman's files have many ties at the cut, and the result must not depend on the
    /// order the file lists bones in); the kept influences are sorted strongest first. Unused
    /// slots get weight 0 and repeat the strongest joint, so a shader reads all four slots
    /// unconditionally and a zero weight adds nothing. `None` when no weight is left.
    pub fn from_influences(influences: &[(u32, f32)]) -> Option<Self> {
        VertexWeights::strongest_four(&mut merged_influences(influences))
    }

    /// The last steps of [`VertexWeights::from_influences`], for a list of distinct joints with
    /// weights above 0 (in `f64`), in any order: sorted strongest first (among equals the lower
    /// joint index first), cut to four, renormalised. `None` for an empty list. (The glTF
    /// reader calls it on a list of its own, kept on the stack.)
    pub fn strongest_four(list: &mut [(u32, f64)]) -> Option<Self> {
        list.sort_by(|a, b| b.1.total_cmp(&a.1).then(a.0.cmp(&b.0)));
        let list = &list[..list.len().min(4)];
        // In f64: four weights near f32::MAX must not overflow to an infinite total.
        let total: f64 = list.iter().map(|(_, w)| w).sum();
        let &(strongest, _) = list.first()?;
        let mut vw = VertexWeights {
            joints: [strongest; 4],
            weights: [0.0; 4],
        };
        for (k, &(j, w)) in list.iter().enumerate() {
            vw.joints[k] = j;
            vw.weights[k] = (w / total) as f32;
        }
        Some(vw)
    }

    /// The strongest joint: the one the rigid path binds the vertex to.
    pub fn strongest(&self) -> u32 {
        self.joints[0]
    }

    /// The influences with a weight above 0, strongest first.
    pub fn influences(&self) -> impl Iterator<Item = (u32, f32)> + '_ {
        self.joints
            .iter()
            .zip(&self.weights)
            .filter(|(_, &w)| w > 0.0)
            .map(|(&j, &w)| (j, w))
    }
}

/// The largest value of a `unorm16` weight: 1.0 (Vulkan reads `c` as `c / 65535`).
pub const UNORM16_ONE: u16 = u16::MAX;

/// Distinct joints with weights above 0, in `f64`, in the order first listed: weights that are
/// not finite or not above 0 are dropped, and a joint listed twice has its weights added. The
/// first step of [`VertexWeights::from_influences`] and of the eight-influence path's
/// ([`super::blend8::Influences8::from_influences`]).
pub(crate) fn merged_influences(influences: &[(u32, f32)]) -> Vec<(u32, f64)> {
    let mut list: Vec<(u32, f64)> = Vec::with_capacity(influences.len());
    for &(j, w) in influences {
        if !(w.is_finite() && w > 0.0) {
            continue;
        }
        match list.iter_mut().find(|(jj, _)| *jj == j) {
            Some(entry) => entry.1 += w as f64,
            None => list.push((j, w as f64)),
        }
    }
    list
}

/// The joint indices as the blended vertex formats store them (`u16`); fails for one past it.
pub(crate) fn joint_indices<const N: usize>(
    joints: &[u32; N],
) -> std::result::Result<[u16; N], String> {
    let mut out = [0u16; N];
    for (k, &j) in joints.iter().enumerate() {
        out[k] = u16::try_from(j).map_err(|_| {
            format!(
                "joint index {j} does not fit the blended vertex format (at most {} joints)",
                u16::MAX as u32 + 1
            )
        })?;
    }
    Ok(out)
}

/// Weights (summing to 1, strongest first) as `unorm16` codes: the others rounded down, the
/// strongest what is left, so the codes sum to exactly [`UNORM16_ONE`] and the first stays the
/// largest. Rounded down, so that what is left for the strongest is never less than any other's
/// code (rounding to nearest would give 0.5/0.5 as 32767/32768): the shaders rely on the first
/// weight being the largest.
pub(crate) fn unorm16_codes<const N: usize>(weights: &[f32; N]) -> [u16; N] {
    let mut codes = [0u16; N];
    let mut rest = UNORM16_ONE as i32;
    for (code, &weight) in codes.iter_mut().zip(weights).skip(1) {
        let c = (weight.clamp(0.0, 1.0) * UNORM16_ONE as f32).floor() as i32;
        let c = c.min(rest);
        *code = c as u16;
        rest -= c;
    }
    if let Some(first) = codes.first_mut() {
        *first = rest as u16;
    }
    codes
}

/// A vertex as the GPU stores it for the blended modes (linear and dual quaternion): its
/// position in **bind space** (the mesh's own frame, not a joint's: see [`linear_palette`] for
/// why), four joint indices and four weights. Uploaded once, 28 bytes a vertex.
///
/// ```glsl
/// layout(location = 0) in vec3  position; // VK_FORMAT_R32G32B32_SFLOAT,     offset 0
/// layout(location = 1) in uvec4 joints;   // VK_FORMAT_R16G16B16A16_UINT,    offset 12
/// layout(location = 2) in vec4  weights;  // VK_FORMAT_R16G16B16A16_UNORM,   offset 20
/// // stride 28
/// ```
///
/// Why these formats: `u16` joints because rigs pass 255 joints (MakeHuman's has 163 with the
/// face, and a `u8` would already be full at 256), and nobody skins past 65,536; `unorm16`
/// weights because a weight lies in 0..=1, where 16 bits give steps of 1.5e-5 (a vertex 1 m
/// from its joint moves by at most 15 µm for it), at half the bytes of `f32`. The weights are
/// quantised so that their codes sum to exactly 65535 ([`BlendVertex::new`]): the shader's
/// weights sum to 1 up to the float division, so a vertex never shrinks toward the origin.
/// The CPU reference reads this struct too (not [`VertexWeights`]), so it blends with the
/// very weights the GPU sees.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct BlendVertex {
    /// Bind-space position.
    pub position: [f32; 3],
    /// The four joint indices (`uint16`), strongest first.
    pub joints: [u16; 4],
    /// `unorm16`: weight = code / 65535.
    pub weights: [u16; 4],
}

const _: () = assert!(std::mem::size_of::<BlendVertex>() == 28);
const _: () = assert!(std::mem::align_of::<BlendVertex>() == 4);

/// Byte offsets of [`BlendVertex`]'s fields, for the vertex input description.
pub(crate) const BLEND_VERTEX_JOINTS_OFFSET: u32 = 12;
pub(crate) const BLEND_VERTEX_WEIGHTS_OFFSET: u32 = 20;
const _: () =
    assert!(std::mem::offset_of!(BlendVertex, joints) == BLEND_VERTEX_JOINTS_OFFSET as usize);
const _: () =
    assert!(std::mem::offset_of!(BlendVertex, weights) == BLEND_VERTEX_WEIGHTS_OFFSET as usize);

impl BlendVertex {
    /// Packs one vertex. The weights (summing to 1, as [`VertexWeights`] holds them, strongest
    /// first) become `unorm16` codes: the others rounded down, the strongest what is left, so
    /// the codes sum to exactly [`UNORM16_ONE`] and the first stays the largest. Fails for a joint index past `u16`.
    pub fn new(position: Vec3, w: &VertexWeights) -> std::result::Result<Self, String> {
        Ok(BlendVertex {
            position: position.to_array(),
            joints: joint_indices(&w.joints)?,
            weights: unorm16_codes(&w.weights),
        })
    }

    /// The bind-space position.
    #[inline]
    pub fn position(&self) -> Vec3 {
        Vec3::from_array(self.position)
    }

    /// The four weights as the shader reads them (`unorm16`: code / 65535).
    #[inline]
    pub fn weights(&self) -> [f32; 4] {
        self.weights.map(|c| c as f32 / UNORM16_ONE as f32)
    }
}

/// Once per mesh: every vertex with its weights, in the blended modes' vertex format. Unlike
/// the rigid path's [`super::cpu_skin::prepare`] nothing is transformed: the vertex stays in
/// bind space. Fails (naming the vertex) for a joint index past `u16`.
///
/// # Panics
/// When `weights` does not have one entry per vertex.
pub fn prepare_blend(positions: &[Vec3], weights: &[VertexWeights]) -> Result<Vec<BlendVertex>> {
    assert_eq!(positions.len(), weights.len(), "one weight set per vertex");
    positions
        .iter()
        .zip(weights)
        .enumerate()
        .map(|(v, (&p, w))| {
            BlendVertex::new(p, w).map_err(|e| MeshError::Bind(format!("vertex {v}: {e}")))
        })
        .collect()
}

/// Once per rest pose: `joint_from_bind[j]`, the inverse of joint `j`'s rest-pose world matrix
/// in the mesh's frame. The rigid path applies these to the vertices ([`super::cpu_skin::prepare`]);
/// the blended modes fold them into the palette instead.
pub fn joint_from_bind(rest_world: &[Mat4]) -> Vec<Mat4> {
    rest_world.iter().map(|m| m.inverse()).collect()
}

/// Per frame: the linear blend palette, `palette[j] = world_from_joint(t)[j] × joint_from_bind[j]`:
/// the matrix that takes a bind-space point to where joint `j` carries it in this pose. Only the
/// palette is written per frame (J matrices, 64 bytes each), whatever the vertex count.
///
/// **Why the vertex is not stored in its joint's space, as the rigid path does.** The rigid path
/// (the original article's preparation) stores `joint_from_bind[j] · v` once, so that each frame
/// needs only `world_from_joint[j]`. That point belongs to one joint: with several influences
/// the vertex would need a different joint-space point per influence (`joint_from_bind[j_i] · v`
/// for each `i`: four positions a vertex, four times the upload). Keeping `v` in bind space and
/// moving `joint_from_bind` into the palette costs one matrix product per *joint* per frame and
/// nothing per vertex. With one weight of 1 the two are the same product, grouped differently:
/// `(world_from_joint · joint_from_bind) · v = world_from_joint · (joint_from_bind · v)`
/// (tests/mesh_blend.rs checks rigid = linear with one-hot weights).
///
/// # Panics
/// When `world` and `joint_from_bind` differ in length.
pub fn linear_palette(world: &[Mat4], joint_from_bind: &[Mat4]) -> Vec<Mat4> {
    let mut out = Vec::with_capacity(world.len());
    linear_palette_into(world, joint_from_bind, &mut out);
    out
}

/// [`linear_palette`] into a reused buffer.
pub fn linear_palette_into(world: &[Mat4], joint_from_bind: &[Mat4], out: &mut Vec<Mat4>) {
    assert_eq!(world.len(), joint_from_bind.len(), "one matrix per joint");
    out.clear();
    // POI 19: the blended palette, world_from_joint(t) × joint_from_bind: the inverse rest matrix
    // moves from the vertices into the palette.
    out.extend(world.iter().zip(joint_from_bind).map(|(w, b)| *w * *b));
}

/// Per frame, linear blend skinning of every vertex. Mirrors the blended vertex shader.
pub fn skin_linear(vertices: &[BlendVertex], palette: &[Mat4]) -> Vec<Vec3> {
    let mut out = Vec::with_capacity(vertices.len());
    skin_linear_into(vertices, palette, &mut out);
    out
}

/// [`skin_linear`] into a reused buffer.
pub fn skin_linear_into(vertices: &[BlendVertex], palette: &[Mat4], out: &mut Vec<Vec3>) {
    out.clear();
    out.extend(vertices.iter().map(|v| skin_linear_vertex(v, palette)));
}

/// One vertex: the weighted sum of its joints' palette matrices, times its bind-space position.
///
/// ```glsl
/// mat4 skin = weights.x * joints[j.x] + weights.y * joints[j.y]
///           + weights.z * joints[j.z] + weights.w * joints[j.w];
/// vec3 world = (skin * vec4(position, 1.0)).xyz;
/// ```
///
/// Blending the matrices first and transforming once is the same sum as `Σ wᵢ · (Mᵢ · v)` and is
/// what engines' shaders do (one matrix–vector product instead of four). The blend of rotations
/// is not a rotation: that is where LBS loses volume ("candy wrapper" under twist, a collapsed
/// elbow under bend; tests/mesh_blend.rs measures both).
#[inline]
pub(crate) fn skin_linear_vertex(v: &BlendVertex, palette: &[Mat4]) -> Vec3 {
    let w = v.weights();
    let j = v.joints;
    // linear blend skinning, Σ wᵢ · palette[jᵢ], then one product with the bind-space vertex.
    let skin = palette[j[0] as usize] * w[0]
        + palette[j[1] as usize] * w[1]
        + palette[j[2] as usize] * w[2]
        + palette[j[3] as usize] * w[3];
    let p = v.position();
    (skin * Vec4::new(p.x, p.y, p.z, 1.0)).truncate()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn influences_keep_the_four_strongest_with_ties_to_the_lower_joint() {
        let w = VertexWeights::from_influences(&[
            (7, 0.2),
            (3, 0.6),
            (5, 0.2),
            (1, 0.2),
            (9, 0.4),
            (2, f32::NAN),
            (4, -1.0),
            (6, 0.0),
        ])
        .expect("weights");
        assert_eq!(w.joints, [3, 9, 1, 5]);
        let total = 0.6 + 0.4 + 0.2 + 0.2;
        for (k, expected) in [0.6, 0.4, 0.2, 0.2].iter().enumerate() {
            assert!((w.weights[k] - expected / total).abs() < 1e-6, "{w:?}");
        }
        assert_eq!(VertexWeights::from_influences(&[(1, 0.0)]), None);
        let summed = VertexWeights::from_influences(&[(2, 0.25), (1, 0.5), (2, 0.5)]).unwrap();
        assert_eq!(summed.joints, [2, 1, 2, 2]);
        assert_eq!(summed.weights, [0.6, 0.4, 0.0, 0.0]);
        let huge = VertexWeights::from_influences(&[(0, f32::MAX), (1, f32::MAX)]).unwrap();
        assert_eq!(huge.weights, [0.5, 0.5, 0.0, 0.0]);
    }

    #[test]
    fn unorm16_codes_sum_to_one_and_joints_past_u8_fit() {
        let w = VertexWeights::from_influences(&[(300, 1.0), (162, 1.0), (7, 1.0)]).unwrap();
        let v = BlendVertex::new(Vec3::new(1.0, -2.0, 3.5), &w).unwrap();
        assert_eq!(v.joints, [7, 162, 300, 7]);
        assert_eq!(v.weights.iter().map(|&c| c as u32).sum::<u32>(), 65535);
        assert_eq!(v.position(), Vec3::new(1.0, -2.0, 3.5));
        for (a, b) in v.weights().iter().zip(&w.weights) {
            assert!((a - b).abs() <= 1.0 / 65535.0);
        }
        assert!(BlendVertex::new(Vec3::ZERO, &VertexWeights::rigid(70_000)).is_err());
        // An even split stays strongest first (rounding to nearest gave 32767, 32768).
        let half = VertexWeights::from_influences(&[(4, 1.0), (2, 1.0)]).unwrap();
        let v = BlendVertex::new(Vec3::ZERO, &half).unwrap();
        assert_eq!((v.joints[0], v.weights), (2, [32768, 32767, 0, 0]));
        assert_eq!(
            BlendVertex::new(Vec3::ZERO, &VertexWeights::rigid(65_535))
                .unwrap()
                .weights,
            [65535, 0, 0, 0]
        );
    }
}
