//! The low-poly mannequin: one closed prism per bone, grouped and weighted by its joint, for
//! the far levels of detail of a crowd.
//!
//! The last file of the module.

use glam::{Mat4, Vec3};

use super::body::body;
use crate::anim::Skeleton;
use crate::mesh::bind::VertexWeights;
use crate::mesh::obj::Mesh;

/// The coarsest mannequin: one closed, low-poly prism per cone of the smooth one ([`build`](fn@crate::mesh::mannequin::build)),
/// each a ring of `k` sides at either end of the cone's axis (radius `r0` and `r1`) and a point
/// beyond each end, about `triangles` triangles in all (4k a cone, k from 3 to 24), every
/// vertex in its cone's joint's group, with weight 1 on that joint. For the far levels of detail
/// of a crowd (`vkskin::crowd::CrowdRig`): a figure a few dozen pixels tall, where the smooth
/// surface's marching cubes, at a spacing that coarse, would lose the thin limbs (a
/// 300-triangle smooth mannequin falls apart into blobs) while prisms keep every bone.
pub fn build_prisms_in_pose(
    skeleton: &Skeleton,
    bvh_world: &[Mat4],
    mesh_from_bvh: Mat4,
    triangles: usize,
) -> (Mesh, Vec<VertexWeights>) {
    let rest;
    let world = if bvh_world.len() == skeleton.len() {
        bvh_world
    } else {
        log::warn!(
            "mannequin: a pose of {} matrices for {} joints; built in the rest pose instead",
            bvh_world.len(),
            skeleton.len()
        );
        rest = skeleton.rest_world();
        &rest
    };
    let body = body(skeleton, world, mesh_from_bvh);
    let cones = &body.cones;
    if cones.is_empty() {
        return (Mesh::default(), Vec::new());
    }
    let k = (triangles / (4 * cones.len())).clamp(3, 24);
    // Grouped by joint: a group is a run of triangles.
    let mut order: Vec<usize> = (0..cones.len()).collect();
    order.sort_by_key(|&c| cones[c].joint);
    let mut mesh = Mesh::default();
    let mut weights = Vec::new();
    let mut last_joint = None;
    for c in order {
        let cone = &cones[c];
        let axis = cone.b - cone.a;
        let dir = axis.try_normalize().unwrap_or(Vec3::Y);
        // u, v and dir right-handed (u × v = dir), so rings turn counter-clockwise about dir.
        let u = dir.any_orthonormal_vector();
        let v = dir.cross(u);
        let base = mesh.positions.len() as u32;
        // A ball (the head: a cone shorter than half its radius) gets two rings across it, as a
        // sphere's slices, so it is as tall as it is wide; a bone gets a ring at either end.
        let r = cone.r0.max(cone.r1);
        let ball = axis.length() < 0.5 * r;
        let mid = (cone.a + cone.b) * 0.5;
        let rings = if ball {
            [
                (mid - dir * 0.5 * r, 0.87 * r),
                (mid + dir * 0.5 * r, 0.87 * r),
            ]
        } else {
            [(cone.a, cone.r0), (cone.b, cone.r1)]
        };
        for (centre, radius) in rings {
            for i in 0..k {
                let t = i as f32 / k as f32 * std::f32::consts::TAU;
                mesh.positions
                    .push(centre + (u * t.cos() + v * t.sin()) * radius);
            }
        }
        // Rounded-off ends: a point beyond each ring, so bones overlap at their joints.
        if ball {
            mesh.positions.push(mid - dir * r);
            mesh.positions.push(mid + dir * r);
        } else {
            mesh.positions.push(cone.a - dir * cone.r0 * 0.8);
            mesh.positions.push(cone.b + dir * cone.r1 * 0.8);
        }
        let (ring0, ring1) = (base, base + k as u32);
        let (tip0, tip1) = (base + 2 * k as u32, base + 2 * k as u32 + 1);
        // A new group for each joint (by index: two joints may share a name).
        if last_joint != Some(cone.joint) {
            mesh.groups
                .push(skeleton.joints[cone.joint as usize].name.clone());
            last_joint = Some(cone.joint);
        }
        let group = mesh.groups.len() as u32 - 1;
        for i in 0..k as u32 {
            let j = (i + 1) % k as u32;
            // Counter-clockwise seen from outside: the sides, the far cap, the near cap.
            for t in [
                [ring0 + i, ring0 + j, ring1 + j],
                [ring0 + i, ring1 + j, ring1 + i],
                [ring1 + i, ring1 + j, tip1],
                [ring0 + j, ring0 + i, tip0],
            ] {
                mesh.triangles.push(t);
                mesh.triangle_group.push(group);
            }
        }
        weights.extend(std::iter::repeat_n(
            VertexWeights::rigid(cone.joint),
            2 * k + 2,
        ));
    }
    (mesh, weights)
}
