//! Per frame: the palette. The hierarchy walk gives every joint's BVH world matrix; one
//! premultiply by `mesh_from_bvh` ([`premultiply`], here and nowhere else) puts it in the
//! mesh's frame, which is what the vertex shader multiplies the joint-space vertices by. And
//! the checks that stop a pose that is not finite before it reaches a picture.
//!
//! Read next: [`super::blend`], the palettes of the blended modes made from this one.

use glam::{Mat4, Vec3};

use super::error::RigError;
use super::parts::Rig;
use crate::anim::{Clip, PoseAt, Wrap};
use crate::mesh::cpu_skin;

impl Rig {
    /// The palette at `seconds` (blending frames; `wrap` says what happens past the end):
    /// mesh_from_joint of every joint, what the vertex shader multiplies the joint-space
    /// vertices by.
    pub fn palette_at_time(&self, seconds: f64, wrap: Wrap, out: &mut Vec<Mat4>) {
        self.clip.world_at_time(seconds, wrap, out);
        premultiply(self.mesh_from_bvh, out);
    }

    /// The palette at frame `frame` (clamped to the clip).
    pub fn palette_at_frame(&self, frame: usize, out: &mut Vec<Mat4>) {
        self.clip.world_at_frame(frame, out);
        premultiply(self.mesh_from_bvh, out);
    }

    /// [`Rig::palette_at_time`] for another clip on the same skeleton (a crowd's other clips):
    /// the clip's pose in this rig's mesh frame.
    pub fn clip_palette_at_time(&self, clip: &Clip, seconds: f64, wrap: Wrap, out: &mut Vec<Mat4>) {
        clip.world_at_time(seconds, wrap, out);
        premultiply(self.mesh_from_bvh, out);
    }

    /// [`Rig::palette_at_frame`] for another clip on the same skeleton.
    pub fn clip_palette_at_frame(&self, clip: &Clip, frame: usize, out: &mut Vec<Mat4>) {
        clip.world_at_frame(frame, out);
        premultiply(self.mesh_from_bvh, out);
    }

    /// Refuses a palette (of this rig's clip, at `at`) whose matrices are not finite, naming
    /// the file, the frame or time and the first such joint: a channel value that parses but
    /// overflows (a rotation of 3e38 degrees) must stop a command in one line, not reach an
    /// OBJ or a picture as NaN.
    pub fn check_palette(&self, at: PoseAt, palette: &[Mat4]) -> Result<(), RigError> {
        self.clip
            .check_finite(at, palette)
            .map_err(|source| RigError::Pose {
                file: self.name.clone(),
                source,
            })
    }

    /// [`Rig::palette_at_frame`], checked by [`Rig::check_palette`].
    pub fn checked_palette_at_frame(
        &self,
        frame: usize,
        out: &mut Vec<Mat4>,
    ) -> Result<(), RigError> {
        self.palette_at_frame(frame, out);
        self.check_palette(PoseAt::Frame(frame), out)
    }

    /// [`Rig::palette_at_time`] (clamped to the clip, as the commands pose), checked by
    /// [`Rig::check_palette`].
    pub fn checked_palette_at_time(
        &self,
        seconds: f64,
        out: &mut Vec<Mat4>,
    ) -> Result<(), RigError> {
        self.palette_at_time(seconds, Wrap::Clamp, out);
        self.check_palette(PoseAt::Time(seconds), out)
    }

    /// Checks every frame's palette ([`Rig::check_palette`]): for a player, which may show any
    /// of them (and the times between, whose matrices blend two checked frames' transforms).
    pub fn check_every_frame(&self) -> Result<(), RigError> {
        let mut palette = Vec::new();
        for f in 0..self.clip.frame_count() {
            self.checked_palette_at_frame(f, &mut palette)?;
        }
        Ok(())
    }

    /// The mesh posed by `palette` on the CPU (the reference the GPU is tested against).
    pub fn skin_on_cpu(&self, palette: &[Mat4]) -> Vec<Vec3> {
        cpu_skin::skin(&self.vertices, palette)
    }
}

/// `m * w` for every matrix: BVH world → mesh frame. The one place `mesh_from_bvh` meets the
/// joint matrices: `mesh_from_joint = mesh_from_bvh * bvh_from_joint`.
pub(super) fn premultiply(mesh_from_bvh: Mat4, world: &mut [Mat4]) {
    for w in world.iter_mut() {
        // POI 4: the palette in the mesh's frame — every joint matrix, rest pose and frames alike.
        *w = mesh_from_bvh * *w;
    }
}
