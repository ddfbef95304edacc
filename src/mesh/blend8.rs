//! Eight influences per vertex: the first four in the [`BlendVertex`] as always, the next four
//! beside it ([`SecondInfluences`], glTF's `JOINTS_1`/`WEIGHTS_1`), read by the compute skinning
//! path (`shaders/skin.comp`'s `EIGHT` variants), and the CPU references they are tested
//! against.
//!
//! Why: MakeHuman's hm08 weights give a vertex up to 12 influences, and the vertex path keeps
//! the four strongest renormalised ([`VertexWeights::from_influences`]); eight keep most of
//! what the file says. [`skin_linear_all`] skins with every influence, to measure what four
//! lose (tests/gpu_compute.rs prints it).
//!
//! The `unorm16` codes of all eight sum to exactly [`UNORM16_ONE`] and the first is the
//! largest, so the four in the [`BlendVertex`] alone do *not* sum to 1: such a vertex is for
//! the eight-influence path only (`SkinPass::upload_blend8` refuses the others).

use glam::{Mat4, Vec3, Vec4};

use super::bind::VertexWeights;
use super::blend::{joint_indices, merged_influences, unorm16_codes, BlendVertex, UNORM16_ONE};
use super::dualquat::DualQuat;

/// Influences 4..7 of a vertex: four joints and their `unorm16` weights (code / 65535), in the
/// order of strength after the [`BlendVertex`]'s four. 16 bytes a vertex, `#[repr(C)]`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct SecondInfluences {
    /// Joint indices 4..7 (`uint16`).
    pub joints: [u16; 4],
    /// `unorm16` weights 4..7.
    pub weights: [u16; 4],
}
const _: () = assert!(std::mem::size_of::<SecondInfluences>() == 16);

/// Up to eight influences of a vertex, strongest first, summing to 1; unused slots repeat the
/// strongest joint with weight 0 (as [`VertexWeights`] does for four).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Influences8 {
    /// Joint indices, strongest first.
    pub joints: [u32; 8],
    /// Their weights, summing to 1.
    pub weights: [f32; 8],
}

impl Influences8 {
    /// The eight strongest of `influences` (joint, weight), renormalised to sum to 1, with
    /// [`VertexWeights::from_influences`]'s rules: weights not finite or not above 0 dropped,
    /// a joint listed twice added up, ties to the lower joint index. `None` when nothing is
    /// left.
    pub fn from_influences(influences: &[(u32, f32)]) -> Option<Self> {
        let list = merged(influences);
        let &(strongest, _) = list.first()?;
        let list = &list[..list.len().min(8)];
        let total: f64 = list.iter().map(|(_, w)| w).sum();
        let mut out = Influences8 {
            joints: [strongest; 8],
            weights: [0.0; 8],
        };
        for (k, &(j, w)) in list.iter().enumerate() {
            out.joints[k] = j;
            out.weights[k] = (w / total) as f32;
        }
        Some(out)
    }

    /// Four influences as eight (the last four with weight 0).
    pub fn from_four(w: &VertexWeights) -> Self {
        let mut out = Influences8 {
            joints: [w.joints[0]; 8],
            weights: [0.0; 8],
        };
        out.joints[..4].copy_from_slice(&w.joints);
        out.weights[..4].copy_from_slice(&w.weights);
        out
    }

    /// Packs the vertex for the eight-influence path: the first four into a [`BlendVertex`],
    /// the next four into [`SecondInfluences`]. Codes as [`BlendVertex::new`] makes them, over
    /// all eight: every weight but the strongest rounded down, the strongest what is left, so
    /// the eight codes sum to [`UNORM16_ONE`] and the first is the largest. Fails for a joint
    /// index past `u16`.
    pub fn pack(
        &self,
        position: Vec3,
    ) -> std::result::Result<(BlendVertex, SecondInfluences), String> {
        let joints = joint_indices(&self.joints)?;
        let codes = unorm16_codes(&self.weights);
        let first = BlendVertex {
            position: position.to_array(),
            joints: [joints[0], joints[1], joints[2], joints[3]],
            weights: [codes[0], codes[1], codes[2], codes[3]],
        };
        let second = SecondInfluences {
            joints: [joints[4], joints[5], joints[6], joints[7]],
            weights: [codes[4], codes[5], codes[6], codes[7]],
        };
        Ok((first, second))
    }
}

/// Distinct joints with weights above 0, in f64, strongest first (ties: lower joint first).
fn merged(influences: &[(u32, f32)]) -> Vec<(u32, f64)> {
    let mut list = merged_influences(influences);
    list.sort_by(|a, b| b.1.total_cmp(&a.1).then(a.0.cmp(&b.0)));
    list
}

/// The eight (joint, weight) pairs as the shader reads them (`unorm16`: code / 65535).
fn eight(v: &BlendVertex, s: &SecondInfluences) -> [(usize, f32); 8] {
    let mut out = [(0usize, 0.0f32); 8];
    for k in 0..4 {
        out[k] = (
            v.joints[k] as usize,
            v.weights[k] as f32 / UNORM16_ONE as f32,
        );
        out[k + 4] = (
            s.joints[k] as usize,
            s.weights[k] as f32 / UNORM16_ONE as f32,
        );
    }
    out
}

/// Per frame, linear blend skinning with eight influences (`skin.comp`'s `linear8`):
/// `Σ wᵢ · palette[jᵢ]` over all eight, then one product with the bind-space vertex.
///
/// # Panics
/// When `second` does not have one entry per vertex, or a joint is past the palette.
pub fn skin_linear8(
    vertices: &[BlendVertex],
    second: &[SecondInfluences],
    palette: &[Mat4],
) -> Vec<Vec3> {
    assert_eq!(vertices.len(), second.len(), "one second set per vertex");
    vertices
        .iter()
        .zip(second)
        .map(|(v, s)| {
            let skin = eight(v, s)
                .iter()
                .fold(Mat4::ZERO, |m, &(j, w)| m + palette[j] * w);
            skin.transform_point3(v.position())
        })
        .collect()
}

/// Per frame, dual quaternion skinning with eight influences (`skin.comp`'s `dualquat8`):
/// every influence flipped into the strongest's hemisphere, blended, normalised.
///
/// # Panics
/// As [`skin_linear8`].
pub fn skin_dualquat8(
    vertices: &[BlendVertex],
    second: &[SecondInfluences],
    palette: &[DualQuat],
) -> Vec<Vec3> {
    assert_eq!(vertices.len(), second.len(), "one second set per vertex");
    vertices
        .iter()
        .zip(second)
        .map(|(v, s)| {
            let influences = eight(v, s);
            let r0 = Vec4::from_array(palette[influences[0].0].real);
            let (mut real, mut dual) = (Vec4::ZERO, Vec4::ZERO);
            for &(j, w) in &influences {
                let d = &palette[j];
                let r = Vec4::from_array(d.real);
                let w = if r0.dot(r) < 0.0 { -w } else { w };
                real += r * w;
                dual += Vec4::from_array(d.dual) * w;
            }
            let len = real.length();
            DualQuat {
                real: (real / len).to_array(),
                dual: (dual / len).to_array(),
            }
            .transform_point3(v.position())
        })
        .collect()
}

/// Linear blend skinning with **every** influence the weights give (renormalised to sum to 1,
/// in f64 before the product): the reference that four and eight influences are measured
/// against. `influences[v]` are vertex `v`'s (joint, weight) pairs; a vertex with none takes
/// `fallback[v]` (the rigid joint the binding gave it).
///
/// # Panics
/// When the lengths differ or a joint is past the palette.
pub fn skin_linear_all(
    positions: &[Vec3],
    influences: &[Vec<(u32, f32)>],
    fallback: &[u32],
    palette: &[Mat4],
) -> Vec<Vec3> {
    assert_eq!(positions.len(), influences.len());
    assert_eq!(positions.len(), fallback.len());
    positions
        .iter()
        .zip(influences)
        .zip(fallback)
        .map(|((&p, list), &rigid)| {
            let list = merged(list);
            if list.is_empty() {
                return palette[rigid as usize].transform_point3(p);
            }
            let total: f64 = list.iter().map(|(_, w)| w).sum();
            let mut world = glam::DVec3::ZERO;
            for &(j, w) in &list {
                let q = palette[j as usize].transform_point3(p).as_dvec3();
                world += q * (w / total);
            }
            world.as_vec3()
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn eight_strongest_renormalised_and_packed_to_one() {
        let list: Vec<(u32, f32)> = (0..12).map(|j| (j, 1.0 + j as f32)).collect();
        let w = Influences8::from_influences(&list).expect("weights");
        assert_eq!(w.joints, [11, 10, 9, 8, 7, 6, 5, 4]);
        let total: f32 = w.weights.iter().sum();
        assert!((total - 1.0).abs() < 1e-6);
        let (first, second) = w.pack(Vec3::ONE).expect("u16 joints");
        let sum: u32 = first
            .weights
            .iter()
            .chain(&second.weights)
            .map(|&c| c as u32)
            .sum();
        assert_eq!(sum, UNORM16_ONE as u32);
        assert!(second.weights.iter().all(|&c| c <= first.weights[0]));
        // Four influences as eight skin exactly as four.
        let four = VertexWeights::from_influences(&list[8..]).expect("four");
        let (a, b) = Influences8::from_four(&four)
            .pack(Vec3::new(0.5, 1.0, -2.0))
            .expect("pack");
        assert_eq!(b.weights, [0; 4]);
        let palette: Vec<Mat4> = (0..12)
            .map(|j| Mat4::from_translation(Vec3::splat(j as f32)))
            .collect();
        let eight = skin_linear8(&[a], &[b], &palette)[0];
        let plain = crate::mesh::blend::skin_linear(&[a], &palette)[0];
        assert!((eight - plain).length() < 1e-6, "{eight} vs {plain}");
    }
}
