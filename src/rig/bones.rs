//! The bones overlay (each bone's two ends as points in a joint's space, so the palette skins
//! them like the mesh) and what is bound to each joint: vertex counts and vertices far from
//! their joint's bones.
//!
//! Read next: [`super::error`].

use glam::{Mat4, Vec3};

use super::parts::Rig;
use crate::anim::Skeleton;
use crate::mesh::bind;
use crate::mesh::{obj, SkinVertex};

impl Rig {
    /// The bones overlay, skinned by the same palette as the mesh: see [`bone_lines`].
    pub fn bone_lines(&self) -> Vec<SkinVertex> {
        bone_lines(&self.clip.skeleton)
    }

    /// Vertices bound to each joint.
    pub fn vertices_per_joint(&self) -> Vec<usize> {
        let mut count = vec![0usize; self.joint_count()];
        for &j in &self.binding.vertex_joint {
            count[j as usize] += 1;
        }
        count
    }

    /// Vertices further than a quarter of the skeleton's size from every bone of their joint
    /// (a sign of a wrong binding or alignment), and that distance.
    pub fn far_vertices(&self) -> (usize, f32) {
        let skeleton = &self.clip.skeleton;
        // The skeleton's size in the pose the mesh is bound in (already in the mesh's frame).
        let (lo, hi) = obj::bounds(&bind::pose_points(
            skeleton,
            &self.rest_world,
            Mat4::IDENTITY,
        ));
        let limit = 0.25 * (hi - lo).max_element();
        let segments = bind::segments(skeleton, &self.rest_world);
        let far = self
            .mesh
            .positions
            .iter()
            .zip(&self.binding.vertex_joint)
            .filter(|(&p, &j)| {
                let d2 = segments
                    .iter()
                    .filter(|s| s.joint == j)
                    .map(|s| s.distance_squared(p))
                    .fold(f32::INFINITY, f32::min);
                d2 > limit * limit
            })
            .count();
        (far, limit)
    }
}

/// The bones overlay as a line list: for each bone, its two ends as points in the space of a
/// joint, so the joint palette skins them like the mesh. A joint → child bone runs from the
/// joint's origin to the child's origin; an End Site's from the joint's origin to its offset.
pub fn bone_lines(skeleton: &Skeleton) -> Vec<SkinVertex> {
    let at = |joint: usize, position: Vec3| SkinVertex {
        position: position.to_array(),
        joint: joint as u32,
    };
    let mut lines = Vec::new();
    for (c, j) in skeleton.joints.iter().enumerate() {
        if let Some(p) = j.parent {
            lines.extend([at(p, Vec3::ZERO), at(c, Vec3::ZERO)]);
        }
    }
    for e in &skeleton.end_sites {
        lines.extend([at(e.parent, Vec3::ZERO), at(e.parent, e.offset)]);
    }
    lines
}
