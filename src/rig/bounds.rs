//! Where the figure is: its box at one pose, over the whole clip, and the box a camera that
//! follows it frames. Two boxes, neither skinning a vertex: [`Rig::box_at`], the figure's own
//! box from support points (what the camera frames: the golden pictures are framed by it), and
//! [`Rig::skinned_box`], a box that provably holds every skinned vertex in the mode drawn (what
//! culling and `render --stats` use). See [`crate::mesh::bounds`] for why there are two.
//!
//! Read next: [`super::bones`], the bones overlay and what is bound to each joint.

use glam::{Mat4, Vec3};

use super::parts::Rig;
use crate::mesh::blend::BlendMode;

/// The clip's framing: the skinned figure's box over every frame, and the largest box the
/// figure fills in any one frame (what a camera that follows it frames).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ClipBounds {
    /// The low corner of the box over every frame (mesh frame).
    pub min: Vec3,
    /// Its high corner.
    pub max: Vec3,
    /// The largest extent of the figure's box, per axis, over the frames.
    pub figure_size: Vec3,
}

impl Rig {
    /// The skinned mesh's box at the pose `palette`, without skinning every vertex, as the
    /// camera frames it: within a few per cent of the rigid mesh's exact box, from inside;
    /// `None` for a mesh without vertices. For a box that holds every vertex, see
    /// [`Rig::skinned_box`].
    pub fn box_at(&self, palette: &[Mat4]) -> Option<(Vec3, Vec3)> {
        self.support.world_box(palette)
    }

    /// A box that holds every vertex of the mesh skinned in `mode` at the pose `palette` (a
    /// [`Rig::palette_at_time`]), from the palette alone: each joint's bind-time box of the
    /// vertices it moves, posed by its matrix ([`SkinBounds`](crate::mesh::bounds::SkinBounds)).
    /// `None` for a mesh without vertices.
    pub fn skinned_box(&self, palette: &[Mat4], mode: BlendMode) -> Option<(Vec3, Vec3)> {
        self.skin_bounds.world_box(mode, palette)
    }

    /// The per-joint boxes [`Rig::skinned_box`] poses.
    pub fn skin_bounds(&self) -> &crate::mesh::bounds::SkinBounds {
        &self.skin_bounds
    }

    /// The skinned mesh's box at every frame of the clip (the rest pose for a clip without
    /// frames).
    pub fn frame_boxes(&self) -> Vec<(Vec3, Vec3)> {
        let mut palette = Vec::new();
        let n = self.clip.frame_count().max(1);
        (0..n)
            .filter_map(|f| {
                self.palette_at_frame(f, &mut palette);
                self.box_at(&palette)
            })
            .collect()
    }

    /// The figure's box over the whole clip, and the largest it is in one frame.
    pub fn bounds(&self) -> ClipBounds {
        let boxes = self.frame_boxes();
        let (min, max) = union(&boxes);
        let figure_size = boxes
            .iter()
            .map(|(a, b)| *b - *a)
            .fold(Vec3::ZERO, Vec3::max);
        ClipBounds {
            min,
            max,
            figure_size,
        }
    }

    /// The box a camera that follows the figure frames at the pose `palette`: the largest
    /// figure box of the clip, centred on the figure over the ground, at the clip's height.
    pub fn follow_box(&self, palette: &[Mat4], bounds: &ClipBounds) -> (Vec3, Vec3) {
        let (a, b) = self.box_at(palette).unwrap_or((bounds.min, bounds.max));
        let mut center = (a + b) * 0.5;
        center.y = (bounds.min.y + bounds.max.y) * 0.5;
        (
            center - bounds.figure_size * 0.5,
            center + bounds.figure_size * 0.5,
        )
    }
}

/// The union of boxes (an empty box, +∞ to −∞, for none).
pub(crate) fn union(boxes: &[(Vec3, Vec3)]) -> (Vec3, Vec3) {
    boxes.iter().fold(
        (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY)),
        |(a, b), (c, d)| (a.min(*c), b.max(*d)),
    )
}
