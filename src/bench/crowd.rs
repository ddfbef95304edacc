//! `vkskin bench --crowd`: what it measures ([`CrowdBenchOptions`], the counts, the cameras)
//! and what comes out ([`CrowdRow`], the bisection for 30 fps, a second skeleton,
//! [`CrowdReport`]).
//!
//! Read next: `crowd_measure.rs`.

use std::time::Duration;

use super::results::Summary;
use crate::gpu::crowd::CrowdPath;

/// The crowd sizes `vkskin bench --crowd` measures by default.
pub const CROWD_COUNTS: [usize; 5] = [1, 10, 100, 1_000, 10_000];
/// A row stops measuring after this many seconds (once it has [`CROWD_MIN_FRAMES`] frames):
/// at 10,000 members a lavapipe frame takes up to a second.
pub(crate) const CROWD_ROW_SECONDS: f64 = 8.0;
/// The fewest measured frames of a row.
pub(crate) const CROWD_MIN_FRAMES: usize = 3;
/// The frame time that keeps 30 frames per second.
pub(crate) const FRAME_MS_30FPS: f64 = 1e3 / 30.0;
/// The bound on the baked path's bytes per frame, per member.
pub(crate) const BAKED_BYTES_BOUND_PER_MEMBER: u64 = 64;
/// The bound on the baked path's CPU time per frame at 10,000 members, µs.
pub(crate) const BAKED_CPU_BOUND_US: f64 = 1_000.0;
/// Probes of the bisection for the largest N at 30 fps, per path.
pub(super) const BISECT_PROBES: usize = 6;
/// Measured frames per probe of the bisection (at most; the row time limit also applies).
pub(super) const BISECT_FRAMES: usize = 10;
/// Members of the second skeleton's crowd (the bytes per member do not depend on it).
pub(super) const SECOND_SKELETON_MEMBERS: usize = 1_000;
/// Measured frames of each of the second skeleton's rows.
pub(super) const SECOND_SKELETON_FRAMES: usize = 5;

/// What `vkskin bench --crowd` measures.
#[derive(Clone, Debug)]
pub struct CrowdBenchOptions {
    /// `--device INDEX|NAME`.
    pub device: Option<String>,
    /// The picture's width in pixels.
    pub width: u32,
    /// The picture's height in pixels.
    pub height: u32,
    /// 1 or 4.
    pub msaa: u32,
    /// Crowd sizes, each 1 to [`crate::crowd::MAX_MEMBERS`].
    pub counts: Vec<usize>,
    /// Measured frames per row at most (rows also stop after `row_seconds`).
    pub frames: usize,
    /// Frames dropped before each row (at least 3).
    pub warmup: usize,
    /// Seconds after which a row stops measuring (once it has a few frames).
    pub row_seconds: f64,
    /// Also measure the largest size with a camera on part of the crowd.
    pub part: bool,
    /// Bisect for the largest N that keeps 30 fps, per path.
    pub bisect: bool,
    /// Draw every frame with the key light's shadow map (`--crowd --shadows on`): the
    /// members' depth draws from `cull.comp`'s lists, fitted to the box of every member over
    /// the row. Off by default (the tables before shadows).
    pub shadows: bool,
    /// With shadows, the map's side in texels (`--shadow-map N`); `None`: fitted to the
    /// picture.
    pub shadow_map: Option<u32>,
}

impl Default for CrowdBenchOptions {
    /// 1280×720, 4× MSAA, [`CROWD_COUNTS`], 30 frames after 3 warm-up frames, the part camera and
    /// the bisection.
    fn default() -> Self {
        CrowdBenchOptions {
            device: None,
            width: 1280,
            height: 720,
            msaa: 4,
            counts: CROWD_COUNTS.to_vec(),
            frames: 30,
            warmup: 3,
            row_seconds: CROWD_ROW_SECONDS,
            part: true,
            bisect: true,
            shadows: false,
            shadow_map: None,
        }
    }
}

/// Which camera a crowd row is drawn with.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum CrowdCamera {
    /// Framing the box around every member over the row's pictures (culling culls little).
    Whole,
    /// Framing a corner of it, 30 % of its width and depth: most members are culled.
    Part,
}

impl CrowdCamera {
    pub(crate) fn name(self) -> &'static str {
        match self {
            CrowdCamera::Whole => "whole crowd",
            CrowdCamera::Part => "a corner (30 %)",
        }
    }
}

/// One crowd size on one path with one camera.
#[derive(Clone, Debug)]
pub(crate) struct CrowdRow {
    pub(crate) members: usize,
    pub(crate) path: CrowdPath,
    pub(crate) camera: CrowdCamera,
    /// Frames measured (after the warm-up).
    pub(crate) frames: usize,
    pub(crate) frame_ms: Summary,
    pub(crate) work_ms: Summary,
    pub(crate) gpu_ms: Option<Summary>,
    /// Thread CPU time of `write_crowd` (instances; on the palettes path also every member's
    /// hierarchy walk and palette write).
    pub(crate) write_us: Summary,
    /// Thread CPU time of the whole `crowd_frame` call (collect, write, record, submit; the
    /// fence wait sleeps and is not counted).
    pub(crate) frame_cpu_us: Summary,
    pub(crate) bytes_per_frame: u64,
    /// Medians over the measured frames.
    pub(crate) drawn: [f64; crate::gpu::crowd::MAX_LODS],
    pub(crate) culled: f64,
}

impl CrowdRow {
    pub(crate) fn bytes_per_member(&self) -> f64 {
        self.bytes_per_frame as f64 / self.members.max(1) as f64
    }
}

/// The same crowd bench on a second skeleton (another joint count).
#[derive(Clone, Debug)]
pub(crate) struct SecondSkeleton {
    pub(crate) name: String,
    pub(crate) joints: usize,
    /// Its rows, or why it could not be measured (it did not bind, ...).
    pub(crate) rows: std::result::Result<Vec<CrowdRow>, String>,
}

/// One probe of the bisection for 30 fps.
#[derive(Clone, Debug)]
pub(crate) struct Probe {
    pub(crate) members: usize,
    pub(crate) frames: usize,
    pub(crate) frame_ms: f64,
}

/// The bisection's answer for one path.
#[derive(Clone, Debug)]
pub(crate) struct Bisection {
    pub(crate) path: CrowdPath,
    /// The largest N measured at ≤ 33.3 ms per frame (None: not even the smallest).
    pub(crate) largest_ok: Option<usize>,
    /// The smallest N measured above it (None: every N measured kept 30 fps).
    pub(crate) smallest_slow: Option<usize>,
    pub(crate) probes: Vec<Probe>,
}

/// The whole `bench --crowd` run.
#[derive(Clone, Debug)]
pub struct CrowdReport {
    pub(crate) figure: String,
    pub(crate) joints: usize,
    pub(crate) device: String,
    pub(crate) options: CrowdBenchOptions,
    /// (vertices, triangles) of each level of detail, finest first.
    pub(crate) lods: Vec<(usize, usize)>,
    pub(crate) lod_pixels: [f32; 2],
    pub(crate) rows: Vec<CrowdRow>,
    pub(crate) part_rows: Vec<CrowdRow>,
    pub(crate) bisections: Vec<Bisection>,
    pub(crate) second: Option<SecondSkeleton>,
    pub(crate) build: Duration,
    pub(crate) total: Duration,
    /// The shadow map's side when the frames were drawn with shadows (`None`: off).
    pub(crate) shadow_map: Option<u32>,
    /// Why shadows were asked for and are off (the device cannot draw them).
    pub(crate) shadows_off: Option<String>,
}
