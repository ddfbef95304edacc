//! The playback clock: clip time advanced by the wall time between frames, times the speed;
//! paused, it stands still. Frames are the clip's, so stepping moves one mocap frame.
//!
//! Read next: `orbit.rs`.

use std::time::Instant;

/// Where the clip is: time, play/pause, speed.
pub(super) struct Player {
    pub(super) seconds: f64,
    pub(super) playing: bool,
    pub(super) speed: f64,
    /// When `seconds` was last advanced.
    pub(super) last: Instant,
}

impl Player {
    /// Advances by the wall-clock time since the last call (a stall of more than a quarter of a
    /// second, such as a window being dragged, counts as a quarter), looping over the clip.
    pub(super) fn tick(&mut self, duration: f64) {
        let now = Instant::now();
        let dt = now.duration_since(self.last).as_secs_f64().min(0.25);
        self.last = now;
        if self.playing {
            self.seconds += dt * self.speed;
        }
        if duration > 0.0 {
            self.seconds = self.seconds.rem_euclid(duration);
        } else {
            self.seconds = 0.0;
        }
    }
}
