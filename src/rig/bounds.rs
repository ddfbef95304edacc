//! Where the figure is: its box at one pose, over the whole clip, and the box a camera that
//! follows it frames. Every one of them is [`Rig::skinned_box`], a box that provably holds
//! every skinned vertex in the mode drawn, from the palette alone (see
//! [`crate::mesh::bounds`]): what the camera frames ([`Rig::figure_box`], [`Rig::bounds`],
//! [`Rig::follow_box`]: the golden pictures are framed by it), what the crowd culls by and
//! what `render --stats` prints.
//!
//! Why the box that holds and not the figure's own: a camera framed by an estimate from inside
//! (the support points, [`Rig::box_at`]) can leave a hand or a foot a few pixels outside the
//! picture, and a crowd culled by one can drop a member whose hand shows. The box that holds
//! is a few per cent larger than the exact one: the figure is framed a hair smaller, never cut.
//! Which mode: the box of the mode *drawn* (a dual quaternion knee bulges where the linear one
//! does not), or of every mode that a viewer can switch to without a new framing.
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
    /// The skinned mesh's box at the pose `palette` from its support points, without skinning
    /// every vertex: within a few per cent of the rigid mesh's exact box, *from inside* (a
    /// vertex may lie a little outside it), in no blend mode in particular; `None` for a mesh
    /// without vertices. Not what vkskin frames or culls by (see [`Rig::figure_box`]); kept
    /// for programs that want the figure's own size.
    pub fn box_at(&self, palette: &[Mat4]) -> Option<(Vec3, Vec3)> {
        self.support.world_box(palette)
    }

    /// A box that holds every vertex of the mesh at the pose `palette` skinned in each of
    /// `modes` (the union of their [`Rig::skinned_box`]es): the mode drawn, or every mode a
    /// viewer may switch to. What the camera frames. `None` for a mesh without vertices or no
    /// mode.
    pub fn figure_box(&self, palette: &[Mat4], modes: &[BlendMode]) -> Option<(Vec3, Vec3)> {
        let boxes: Vec<(Vec3, Vec3)> = modes
            .iter()
            .filter_map(|&mode| self.skinned_box(palette, mode))
            .collect();
        (!boxes.is_empty()).then(|| union(&boxes))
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

    /// [`Rig::figure_box`] at every frame of the clip in `modes` (the rest pose for a clip
    /// without frames).
    pub fn frame_boxes(&self, modes: &[BlendMode]) -> Vec<(Vec3, Vec3)> {
        let mut palette = Vec::new();
        let n = self.clip.frame_count().max(1);
        (0..n)
            .filter_map(|f| {
                self.palette_at_frame(f, &mut palette);
                self.figure_box(&palette, modes)
            })
            .collect()
    }

    /// The figure's box over the whole clip skinned in `modes`, and the largest it is in one
    /// frame: every vertex of every frame lies inside `min..max`. (Between two frames a joint
    /// turns a fraction of a frame's turn; a picture at such a time is framed by the frames
    /// around it, which at capture rates holds it to a hair.)
    pub fn bounds(&self, modes: &[BlendMode]) -> ClipBounds {
        let boxes = self.frame_boxes(modes);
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
    /// figure box of the clip (`bounds`, made for the same `modes`), centred on the figure's
    /// box in `modes` over the ground, at the clip's height.
    pub fn follow_box(
        &self,
        palette: &[Mat4],
        modes: &[BlendMode],
        bounds: &ClipBounds,
    ) -> (Vec3, Vec3) {
        let (a, b) = self
            .figure_box(palette, modes)
            .unwrap_or((bounds.min, bounds.max));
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
