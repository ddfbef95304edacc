//! What the viewer shows: one figure (a [`Rig`]) or a crowd of them, and the clip length and
//! frame count the clock plays.
//!
//! Read next: `app.rs`, the viewer that holds it.

use vkskin::crowd::CrowdRig;
use vkskin::gpu::crowd::{CrowdPath, CrowdScratch};
use vkskin::rig::Rig;

/// What the window shows: the one figure, or a crowd of them.
pub(super) enum Shown {
    Figure(Box<Rig>),
    Crowd(Box<CrowdView>),
}

/// A crowd in the viewer: the scene made from the flags and the per-frame scratch of
/// [`write_crowd`](vkskin::gpu::crowd::write_crowd).
pub(super) struct CrowdView {
    pub(super) scene: CrowdRig,
    pub(super) scratch: CrowdScratch,
    pub(super) path: CrowdPath,
}

impl Shown {
    /// The one figure's rig, or the crowd's rig at full detail (whose clip is FILE's).
    pub(super) fn rig(&self) -> &Rig {
        match self {
            Shown::Figure(rig) => rig,
            Shown::Crowd(c) => c.scene.rig(),
        }
    }

    pub(super) fn crowd(&self) -> Option<&CrowdView> {
        match self {
            Shown::Figure(_) => None,
            Shown::Crowd(c) => Some(c),
        }
    }

    /// How long the player runs before it loops: the clip's duration, or a crowd's longest
    /// clip's.
    pub(super) fn duration(&self) -> f64 {
        match self {
            Shown::Figure(rig) => rig.clip().duration(),
            Shown::Crowd(c) => c.scene.duration(),
        }
    }

    /// The frame shown at `seconds` (of [`Shown::frames`]).
    pub(super) fn frame_at(&self, seconds: f64) -> usize {
        let (step, frames) = self.frames();
        ((seconds / step).round() as usize).min(frames.saturating_sub(1))
    }

    /// The step of ←/→ and the frames the title counts: FILE's frame time, and the frames of
    /// [`Shown::duration`] at that rate.
    pub(super) fn frames(&self) -> (f64, usize) {
        let clip = self.rig().clip();
        let step = clip.frame_time();
        let step = if step.is_finite() && step > 0.0 {
            step
        } else {
            1.0 / 30.0
        };
        match self {
            Shown::Figure(_) => (step, clip.frame_count().max(1)),
            Shown::Crowd(c) => {
                let frames = (c.scene.duration() / step).round();
                let frames = if frames.is_finite() && frames >= 0.0 {
                    frames as usize
                } else {
                    0
                };
                (step, frames.saturating_add(1))
            }
        }
    }
}
