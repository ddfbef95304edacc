//! The mannequin's entry points, and `make`: the steps of the module documentation in order
//! (the cones, the grid spacing for the triangle count, the contour, the groups, the weights),
//! in a unit frame so that any size gets the same mesh for the same detail.
//!
//! Read next: `cone.rs`, the one shape everything is made of.

use glam::{Mat4, Vec3};

use super::body::{body, Body};
use super::cone::cone_area;
use super::contour::contour;
use super::groups::{assign_groups, near_margin, ConeIndex};
use super::weights::smooth_weights;
use super::MAX_TRIANGLES;
use crate::anim::Skeleton;
use crate::mesh::bind::VertexWeights;
use crate::mesh::obj::Mesh;

/// A mannequin for `skeleton` in its own frame with about `triangles` triangles; see the module
/// documentation. Groups are named after joints.
pub fn build(skeleton: &Skeleton, triangles: usize) -> Mesh {
    build_in(skeleton, Mat4::IDENTITY, triangles)
}

/// [`build`] around the rest skeleton premultiplied by `mesh_from_bvh` (for example turned
/// Y-up with [`Alignment::mesh_from_bvh`](crate::mesh::bind::Alignment::mesh_from_bvh)), so that the mesh is written in the
/// frame a mesh is expected in.
pub fn build_in(skeleton: &Skeleton, mesh_from_bvh: Mat4, triangles: usize) -> Mesh {
    build_in_pose(skeleton, &skeleton.rest_world(), mesh_from_bvh, triangles)
}

/// [`build_in`] around the skeleton in the pose `bvh_world` (every joint's world matrix in the
/// BVH's frame, e.g. a frame chosen as the bind pose by [`crate::anim::Clip::bind_pose`]) rather
/// than in its rest pose: a clip whose rest pose is a flat star gets a figure built around the
/// frame where it stands.
pub fn build_in_pose(
    skeleton: &Skeleton,
    bvh_world: &[Mat4],
    mesh_from_bvh: Mat4,
    triangles: usize,
) -> Mesh {
    if bvh_world.len() != skeleton.len() {
        log::warn!(
            "mannequin: a pose of {} matrices for {} joints; built in the rest pose instead",
            bvh_world.len(),
            skeleton.len()
        );
        return build_in(skeleton, mesh_from_bvh, triangles);
    }
    let (mut mesh, _, _, unit) = make(skeleton, bvh_world, mesh_from_bvh, triangles);
    unit.restore(&mut mesh);
    mesh
}

/// [`build_in`], and smooth weights for every vertex from the same cones (`smooth_weights` in `weights.rs`):
/// up to four joints per vertex, strongest first, summing to 1, the strongest always the
/// vertex's group (so rigid binding through `groups` is unchanged). For linear-blend and
/// dual-quaternion skinning of a BVH that came without a mesh.
pub fn build_weighted(
    skeleton: &Skeleton,
    mesh_from_bvh: Mat4,
    triangles: usize,
) -> (Mesh, Vec<VertexWeights>) {
    build_weighted_in_pose(skeleton, &skeleton.rest_world(), mesh_from_bvh, triangles)
}

/// [`build_weighted`] around the pose `bvh_world` (as [`build_in_pose`]).
pub fn build_weighted_in_pose(
    skeleton: &Skeleton,
    bvh_world: &[Mat4],
    mesh_from_bvh: Mat4,
    triangles: usize,
) -> (Mesh, Vec<VertexWeights>) {
    if bvh_world.len() != skeleton.len() {
        log::warn!(
            "mannequin: a pose of {} matrices for {} joints; built in the rest pose instead",
            bvh_world.len(),
            skeleton.len()
        );
        return build_weighted(skeleton, mesh_from_bvh, triangles);
    }
    let (mut mesh, body, index, unit) = make(skeleton, bvh_world, mesh_from_bvh, triangles);
    // The weights are made where the cones are, in the unit frame ([`UnitFrame`]).
    let weights = smooth_weights(&body, &index, &mesh.positions);
    unit.restore(&mut mesh);
    (mesh, weights)
}

/// The frame the smooth mannequin is made in: the mesh's frame scaled by a power of two, so
/// that the skeleton is 1 to 2 units across, whatever its size.
///
/// Why: the meshing has a few absolute floors (a blend width of at least 1e-6, a distance of
/// at least 1e-12, so that nothing divides by zero), harmless on a figure 1.8 m tall but the
/// whole figure on one of 1e-9 m, where the grid then spanned the floors, not the figure:
/// billions of samples, memory without bound. A skeleton of 1e-20 made the spacing underflow
/// to zero (a grid of `usize::MAX` samples: `capacity overflow`), and one of 3e19 overflowed
/// the area (`inf`). In the unit frame every size is relative to the skeleton's own, so a
/// skeleton of 1e-9 m, 1.8 m or 1e9 m gets the same grid for the same `--detail`.
///
/// A power of two, because scaling by one is exact in floating point (only the exponent
/// changes): for a skeleton of ordinary size the mesh is the same, bit for bit, as one made
/// without it, and scaling back gives the positions exactly.
#[derive(Clone, Copy, Debug)]
struct UnitFrame {
    /// 2^-e: mesh units → unit frame.
    to_unit: f32,
    /// 2^e: back.
    back: f32,
}

impl UnitFrame {
    /// The power of two that brings `size` to [1, 2) (as near as a normal `f32` power of two
    /// can: between 2^-126 and 2^126).
    fn for_size(size: f32) -> UnitFrame {
        let e = if size.is_finite() && size > 0.0 {
            size.log2().floor() as i32
        } else {
            0
        }
        .clamp(-126, 126);
        let power = |p: i32| f32::from_bits(((127 + p) as u32) << 23);
        UnitFrame {
            to_unit: power(-e),
            back: power(e),
        }
    }

    /// The mesh made in the unit frame, back in the mesh's frame.
    fn restore(self, mesh: &mut Mesh) {
        if self.back != 1.0 {
            for p in &mut mesh.positions {
                *p *= self.back;
            }
        }
    }
}

/// The mesh, with the cones and their index for [`smooth_weights`], all in the unit frame
/// ([`UnitFrame`]; [`UnitFrame::restore`] brings the mesh back).
fn make(
    skeleton: &Skeleton,
    bvh_world: &[Mat4],
    mesh_from_bvh: Mat4,
    triangles: usize,
) -> (Mesh, Body, ConeIndex, UnitFrame) {
    let mut body = body(skeleton, bvh_world, mesh_from_bvh);
    let unit = UnitFrame::for_size(body.size);
    if unit.to_unit != 1.0 {
        body = self::body(
            skeleton,
            bvh_world,
            Mat4::from_scale(Vec3::splat(unit.to_unit)) * mesh_from_bvh,
        );
    }
    // A non-finite joint (a pose that overflowed) would size the grid from infinities: no
    // figure. Callers check poses first ([`crate::rig`] refuses them in one line).
    let (lo, hi) = body.cones.iter().fold(
        (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY)),
        |(lo, hi), c| (lo.min(c.a.min(c.b)), hi.max(c.a.max(c.b))),
    );
    let finite = (hi - lo).is_finite()
        && body
            .cones
            .iter()
            .all(|c| c.a.is_finite() && c.b.is_finite() && c.r0.is_finite() && c.r1.is_finite());
    if body.cones.is_empty() || !finite {
        if !body.cones.is_empty() {
            log::warn!("mannequin: the skeleton has a joint that is not finite; no mesh made");
        }
        body.cones.clear();
        let index = ConeIndex::new(&[], 1.0);
        return (Mesh::default(), body, index, unit);
    }
    let target = triangles.clamp(64, MAX_TRIANGLES) as f32;
    // The mesher gives about three triangles per h² of surface; a coarse first pass measures
    // the real constant for this figure, then the spacing is set for the target.
    let area: f32 = body.cones.iter().map(cone_area).sum();
    let probe_target = (target / 4.0).clamp(64.0, 5_000.0);
    let h_probe = (3.0 * area / probe_target).sqrt();
    let probe = contour(&body, h_probe, false);
    let per_h2 = probe.triangles.len().max(1) as f32 * h_probe * h_probe;
    let mut h = (per_h2 / target).sqrt();
    let mut mesh = contour(&body, h, true);
    // Thin parts thicken less at the finer spacing, so the count can fall short: up to two more
    // tries (a long thin chain needs both).
    for _ in 0..2 {
        let ratio = mesh.triangles.len() as f32 / target;
        if (ratio - 1.0).abs() <= 0.1 {
            break;
        }
        h *= ratio.sqrt();
        mesh = contour(&body, h, true);
    }
    let index = ConeIndex::new(&body.cones, near_margin(&body.cones, h));
    assign_groups(skeleton, &body.cones, &index, &mut mesh);
    (mesh, body, index, unit)
}
