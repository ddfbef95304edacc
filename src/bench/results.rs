//! What a run measured: a sample's median and quartiles ([`Summary`]), the time to the first
//! frame ([`FirstFrame`]), each path at each size, the animation step, the whole [`Report`].
//!
//! Read next: `markdown.rs`, the report as tables.

use std::time::Duration;

use super::options::Options;
use super::paths::Path;

/// Time to first frame, split into its steps.
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct FirstFrame {
    /// `Renderer::new`: instance, device, pipelines (lavapipe compiles shaders later).
    pub(crate) create: Duration,
    /// `upload_mesh`: the one-time staged upload.
    pub(crate) upload: Duration,
    /// Pose, `submit_frame` and `finish` of the first frame (lavapipe compiles the shaders
    /// here, at the first draw).
    pub(crate) first_frame: Duration,
}

impl FirstFrame {
    pub(crate) fn total(&self) -> Duration {
        self.create + self.upload + self.first_frame
    }
}

/// The median and quartiles of a sample.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(crate) struct Summary {
    pub(crate) median: f64,
    pub(crate) q1: f64,
    pub(crate) q3: f64,
    pub(crate) samples: usize,
}

impl Summary {
    /// `None` for an empty sample.
    pub(crate) fn of(values: &[f64]) -> Option<Summary> {
        if values.is_empty() {
            return None;
        }
        let mut v = values.to_vec();
        v.sort_by(f64::total_cmp);
        let at = |q: f64| {
            let x = q * (v.len() - 1) as f64;
            let (lo, hi) = (x.floor() as usize, x.ceil() as usize);
            v[lo] + (v[hi] - v[lo]) * (x - lo as f64)
        };
        Some(Summary {
            median: at(0.5),
            q1: at(0.25),
            q3: at(0.75),
            samples: v.len(),
        })
    }
}

/// One path at one size.
#[derive(Clone, Debug)]
pub(crate) struct PathResult {
    pub(crate) path: Path,
    /// Drawn with the key light's shadow map.
    pub(crate) shadows: bool,
    pub(crate) first: FirstFrame,
    /// `FrameStats::bytes_written`, the same every frame (checked).
    pub(crate) bytes_per_frame: u64,
    /// Milliseconds between `submit_frame` returns.
    pub(crate) frame_ms: Summary,
    /// Milliseconds of the process's CPU time (all threads, lavapipe's included) between the
    /// same returns: the work a frame costs, whatever else the machine is running.
    pub(crate) work_ms: Summary,
    /// Milliseconds, from timestamp queries; `None` without timestamps.
    pub(crate) gpu_ms: Option<Summary>,
    /// Microseconds of hierarchy walk (zero for the static path, which poses nothing).
    pub(crate) pose_us: Summary,
    /// Microseconds of the application thread's CPU time inside `submit_frame`.
    pub(crate) submit_cpu_us: Summary,
    /// The compute path's skin cache, bytes per frame slot (`SkinPass::skin_cache_bytes`; 0
    /// on the other paths).
    pub(crate) skin_cache_bytes: u64,
}

/// The per-frame animation work of each skinned path timed on its own, outside the render
/// loop, with the renderer's own [`Buffer::write`](crate::gpu::buffer::Buffer::write) into a `CpuToGpu` buffer like the frame's.
/// Microseconds per frame.
#[derive(Clone, Copy, Debug)]
pub(crate) struct AnimationStep {
    /// The hierarchy walk alone.
    pub(crate) pose_us: Summary,
    /// Pose, then the joint matrices written (joints × 64 bytes).
    pub(crate) gpu_us: Summary,
    /// Pose, every vertex skinned, then all of them written (vertices × 16 bytes).
    pub(crate) cpu_us: Summary,
}

/// Every path at one size.
#[derive(Clone, Debug)]
pub(crate) struct SizeResult {
    /// The vertex count asked for.
    pub(crate) target: usize,
    pub(crate) vertices: usize,
    pub(crate) triangles: usize,
    pub(crate) build: Duration,
    /// gpu, cpu, static.
    pub(crate) paths: Vec<PathResult>,
    /// With [`Options::shadow_cost`]: each of `paths` again, drawn with shadows, measured
    /// in the same rounds (empty otherwise).
    pub(crate) shadowed: Vec<PathResult>,
    pub(crate) step: AnimationStep,
}

impl SizeResult {
    pub(crate) fn path(&self, path: Path) -> Option<&PathResult> {
        self.paths.iter().find(|p| p.path == path)
    }

    /// The shadowed twin of `path` ([`Options::shadow_cost`]).
    pub(crate) fn shadowed(&self, path: Path) -> Option<&PathResult> {
        self.shadowed.iter().find(|p| p.path == path)
    }

    /// Microseconds of application CPU time per frame in the render loop: pose +
    /// `submit_frame` (write, record, submit; not the fence wait).
    pub(crate) fn app_cpu_us(&self, path: Path) -> Option<f64> {
        let p = self.path(path)?;
        let pose = if path == Path::Static {
            0.0
        } else {
            p.pose_us.median
        };
        Some(pose + p.submit_cpu_us.median)
    }

    /// [`SizeResult::app_cpu_us`] beyond the static path's: the animation's share of the
    /// loop's CPU time. Only meaningful where it stands well above the spread of
    /// `submit_frame`'s CPU time (tens of µs on lavapipe), that is for the CPU path.
    pub(crate) fn in_loop_animation_us(&self, path: Path) -> Option<f64> {
        Some(self.app_cpu_us(path)? - self.app_cpu_us(Path::Static)?)
    }
}

/// The whole run.
#[derive(Clone, Debug)]
pub struct Report {
    pub(crate) figure: String,
    pub(crate) joints: usize,
    pub(crate) device: String,
    pub(crate) options: Options,
    /// The first renderer of the process (GPU path, smallest size): driver loading included.
    pub(crate) cold: FirstFrame,
    pub(crate) sizes: Vec<SizeResult>,
    pub(crate) total: Duration,
    /// Whether the validation layer was loaded (the first renderer's
    /// `Renderer::validation_active`): asked for by [`Options::validation`], and present.
    pub(crate) validation: bool,
    /// The shadow map's side in texels when frames were drawn with shadows (`None`: off);
    /// with [`Options::shadow_cost`], the shadowed twins' map.
    pub(crate) shadow_map: Option<u32>,
    /// Why shadows were asked for and are off (the device cannot draw them).
    pub(crate) shadows_off: Option<String>,
}
