//! One mannequin ready to upload: the clip's [`crate::rig::Rig`] at about the size asked for,
//! the static path's mesh skinned once at the first pose, and the box the camera frames.
//!
//! Read next: `paths.rs`, the ways it is drawn.

use std::time::{Duration, Instant};

use glam::{Mat4, Vec3};

use super::options::{Error, Result};
use super::FPS;
use crate::anim::{Clip, Wrap};
use crate::gpu::Camera;
use crate::mesh::blend::BlendMode;
use crate::mesh::{mannequin, SkinVertex};
use crate::rig::{Rig, RigOptions, MIN_DETAIL, UP};

/// The clip time of picture `i`.
pub(crate) fn time_of(i: u64) -> f64 {
    i as f64 / FPS
}

/// One mannequin ready to upload: the clip's [`Rig`] at one size, plus the static path's mesh.
pub(crate) struct Scene {
    /// The clip on a mannequin of about the size asked for, bound and prepared (the GPU and
    /// CPU paths upload its joint-space vertices).
    pub(crate) rig: Rig,
    /// World-space vertices at the first pose (the static path).
    pub(crate) world_vertices: Vec<SkinVertex>,
    /// The skinned mesh's box over the whole clip.
    pub(crate) bounds: (Vec3, Vec3),
    /// Building, binding and preparing it.
    pub(crate) build: Duration,
}

impl Scene {
    /// The mannequin with about `2 × vertices` triangles around `clip`, brought Y-up as
    /// `vkskin render` does for a mannequin (up axis guessed, no scale, no offset).
    pub(crate) fn new(clip: Clip, name: &str, vertices: usize) -> Result<Scene> {
        let started = Instant::now();
        let options = RigOptions {
            detail: (vertices * 2).clamp(MIN_DETAIL, mannequin::MAX_TRIANGLES),
            ..RigOptions::default()
        };
        let rig = Rig::from_clip(clip, name, &options)?;
        if rig.indices().is_empty() {
            return Err(Error::NoTriangles {
                name: name.to_string(),
            });
        }
        // The static path's mesh: skinned once, at the first picture's pose.
        let mut joints = Vec::new();
        rig.palette_at_time(time_of(0), Wrap::Loop, &mut joints);
        let world_vertices = rig
            .skin_on_cpu(&joints)
            .iter()
            .zip(rig.vertices())
            .map(|(p, v)| SkinVertex {
                position: p.to_array(),
                joint: v.joint,
            })
            .collect();
        // The camera frames the figure over the whole clip, as `vkskin render` does, by the box
        // that holds it in every blend mode: one camera for every path measured (rigid, linear,
        // dual quaternions), so that their pictures, and their pixel work, are alike.
        let bounds = rig.bounds(&BlendMode::ALL);
        Ok(Scene {
            rig,
            world_vertices,
            bounds: (bounds.min, bounds.max),
            build: started.elapsed(),
        })
    }

    pub(crate) fn triangles(&self) -> usize {
        self.rig.indices().len() / 3
    }

    /// Joint-space vertices.
    pub(crate) fn vertices(&self) -> &[SkinVertex] {
        self.rig.vertices()
    }

    /// world_from_joint of every joint at `seconds` (looping), in the mesh's frame: the whole
    /// per-frame CPU work of GPU skinning before the write.
    pub(crate) fn joints_at(&self, seconds: f64, out: &mut Vec<Mat4>) {
        self.rig.palette_at_time(seconds, Wrap::Loop, out);
    }

    pub(super) fn camera(&self, aspect: f32) -> Camera {
        Camera::frame_box(self.bounds.0, self.bounds.1, UP, aspect)
    }
}
