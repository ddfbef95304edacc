//! Renderer benchmarks: the one implementation behind `cargo bench --bench render` and
//! `vkskin bench`, so that both print figures from the same code.
//!
//! For each mannequin size, four renderers draw the same clip at the same camera, with no
//! ground plane and **validation off** (`RendererOptions::validation = false`):
//!
//! - `gpu`: [`Skinning::Gpu`], joint-space vertices uploaded once, joints × 64 bytes per frame;
//! - `cpu`: [`Skinning::Cpu`], CPU skinning as in the original article: the CPU skins every
//!   vertex and writes all of them (16 bytes each) every frame, and the same pipeline draws them;
//! - `static`: [`Skinning::Static`], the mesh skinned once on the CPU at the first pose and
//!   uploaded as world positions; nothing is posed or written per frame (no palette);
//! - `gpu, static's pose`: [`Skinning::Gpu`] again, but every frame given the first pose, so
//!   that it draws exactly the triangles and pixels `static` draws. The frame time of the
//!   animated figure varies with the pose (how much of the picture it covers), so this pair,
//!   not `gpu` against `static`, isolates the cost of the palette;
//! - `gpu, linear` and `gpu, dualquat`: GPU skinning of the mannequin's own smooth weights (up
//!   to four joints per vertex, `shaders/blend.vert`), the palette made from the same pose as
//!   `gpu`'s: joints × 64 bytes per frame for linear blending, joints × 32 for dual quaternions.
//!   `gpu` is the rigid mode of the same mesh.
//!
//! Each frame is posed by the hierarchy walk (60 pictures per second of clip time, blending
//! between mocap frames) and submitted with two frames in flight, as the render loop does.
//! After `warmup` frames, every frame records:
//!
//! - **frame time**: the wall time between two `submit_frame` returns; in steady state each one
//!   waits for the frame two back, so this is the frame period the loop sustains;
//! - **GPU time**: the renderer's timestamp queries around the frame's commands;
//! - **CPU work**: the process's CPU time over the same interval, all threads together
//!   (`CLOCK_PROCESS_CPUTIME_ID`). On lavapipe the "GPU" is threads of this process, so this is
//!   the frame's whole cost in CPU time; unlike the frame time it hardly grows when other
//!   programs share the cores, which makes it the steadier figure on a busy machine;
//! - **pose**: wall time of the hierarchy walk (`Clip::world_at_time` and `mesh_from_bvh`);
//! - **app CPU**: pose + the application thread's CPU time (`CLOCK_THREAD_CPUTIME_ID`) inside
//!   `submit_frame`: writing the joints (or skinning and writing the vertices), recording and
//!   submitting. Waiting on the fence sleeps, so it costs no CPU time and is left out.
//!
//! Recording and submitting cost the same for every path, and their CPU time varies from frame
//! to frame by tens of µs on lavapipe — far more than writing a few dozen joint matrices. So the
//! **animation step** (pose + skinning + write) is also timed on its own, outside the loop:
//! the same hierarchy walk, the same skinning expression as `submit_frame`'s CPU arm, and the
//! renderer's own [`Buffer::write`] into a `CpuToGpu` buffer of the frame's size and usage.
//!
//! Paths take turns (`rounds` rounds of `frames / rounds` frames each), so a slow patch on a
//! shared machine falls on all of them. Time to first frame is measured per path from
//! `Renderer::new` to the first frame collected; the very first renderer of the process is
//! timed on its own ("cold"), because it alone pays for loading the driver.

use std::time::{Duration, Instant};

use ash::vk;
use glam::{Mat4, Vec3};
use gpu_allocator::MemoryLocation;

use crate::anim::{Clip, Wrap};
use crate::crowd::{Crowd, CrowdRig, INSTANCE_BYTES};
use crate::gpu::buffer::Buffer;
use crate::gpu::context::Context;
use crate::gpu::crowd::{upload_crowd, write_crowd, CrowdPath, CrowdScratch, DEFAULT_LOD_PIXELS};
use crate::gpu::{self, Camera, Renderer, RendererOptions, Skinning};
use crate::mesh::blend::BlendMode;
use crate::mesh::{mannequin, SkinVertex};
use crate::rig::{
    Rig, RigError, RigOptions, JOINT_MATRIX_BYTES, MIN_DETAIL, SKIN_VERTEX_BYTES, UP,
};

/// Vertex counts `cargo bench --bench render` measures.
pub const FULL_SIZES: [usize; 4] = [10_000, 50_000, 100_000, 1_000_000];
/// `--quick`: stop at 100k vertices (the 1M-vertex mannequin takes seconds to build).
pub const QUICK_SIZES: [usize; 3] = [10_000, 50_000, 100_000];
/// Pictures per second of clip time.
pub const FPS: f64 = 60.0;

/// A renderer for measuring: validation off (it would measure the layer, not the renderer),
/// clay, the automatic normal path.
fn bench_renderer(
    device: &Option<String>,
    width: u32,
    height: u32,
    msaa: u32,
    skinning: Skinning,
) -> Result<Renderer> {
    Ok(Renderer::new(&RendererOptions {
        device: device.clone(),
        validation: false,
        width,
        height,
        msaa,
        normals: None,
        color: gpu::ColorMode::Clay,
        skinning,
    })?)
}

/// What to measure.
#[derive(Clone, Debug)]
pub struct Options {
    /// `--device INDEX|NAME`.
    pub device: Option<String>,
    pub width: u32,
    pub height: u32,
    /// 1 or 4.
    pub msaa: u32,
    /// Measured frames per path and size (split over `rounds`).
    pub frames: usize,
    /// Frames dropped at the start of every round (at least 3: the first interval measured is
    /// then one where both frames were already in flight).
    pub warmup: usize,
    pub rounds: usize,
    /// Target vertex counts; the mannequin is asked for twice as many triangles.
    pub sizes: Vec<usize>,
    /// The blend modes the GPU path is measured in (`gpu` is rigid; linear and dualquat add
    /// `gpu, linear` and `gpu, dualquat`).
    pub blends: Vec<BlendMode>,
}

impl Default for Options {
    /// 1280×720, 4× MSAA (the renderer's default), 30 frames in 5 rounds after 3 warm-up
    /// frames, [`FULL_SIZES`].
    fn default() -> Self {
        Options {
            device: None,
            width: 1280,
            height: 720,
            msaa: 4,
            frames: 30,
            warmup: 3,
            rounds: 5,
            sizes: FULL_SIZES.to_vec(),
            blends: BlendMode::ALL.to_vec(),
        }
    }
}

/// What a benchmark can fail with.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    #[error(transparent)]
    Rig(#[from] RigError),
    #[error(transparent)]
    Gpu(#[from] gpu::Error),
    /// Fewer measured frames than two per round.
    #[error("--frames {frames}: need at least {needed} (two per round)")]
    TooFewFrames { frames: usize, needed: usize },
    /// The mannequin came out without a triangle (a skeleton too small to skin).
    #[error("{name}: the mannequin has no triangles")]
    NoTriangles { name: String },
    /// An invariant of the measurement broke: every frame of a path writes the same bytes.
    #[error("{path:?}: frame {frame} wrote {bytes} bytes, an earlier one {earlier}")]
    BytesChanged {
        path: &'static str,
        frame: u64,
        bytes: u64,
        earlier: u64,
    },
    /// The crowd could not be made (a count out of range, a clip that does not bind).
    #[error("crowd: {0}")]
    Crowd(String),
    /// A sample came out empty.
    #[error("no {what} was measured; raise --frames")]
    NothingMeasured { what: &'static str },
}

/// `Result` with [`Error`] as the default error type.
pub type Result<T, E = Error> = std::result::Result<T, E>;

/// The clip time of picture `i`.
pub fn time_of(i: u64) -> f64 {
    i as f64 / FPS
}

/// One mannequin ready to upload: the clip's [`Rig`] at one size, plus the static path's mesh.
pub struct Scene {
    /// The clip on a mannequin of about the size asked for, bound and prepared (the GPU and
    /// CPU paths upload its joint-space vertices).
    pub rig: Rig,
    /// World-space vertices at the first pose (the static path).
    pub world_vertices: Vec<SkinVertex>,
    /// The skinned mesh's box over the whole clip.
    pub bounds: (Vec3, Vec3),
    /// Building, binding and preparing it.
    pub build: Duration,
}

impl Scene {
    /// The mannequin with about `2 × vertices` triangles around `clip`, brought Y-up as
    /// `vkskin render` does for a mannequin (up axis guessed, no scale, no offset).
    pub fn new(clip: Clip, name: &str, vertices: usize) -> Result<Scene> {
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
        // The camera frames the figure over the whole clip, as `vkskin render` does.
        let bounds = rig.bounds();
        Ok(Scene {
            rig,
            world_vertices,
            bounds: (bounds.min, bounds.max),
            build: started.elapsed(),
        })
    }

    pub fn triangles(&self) -> usize {
        self.rig.indices().len() / 3
    }

    /// Joint-space vertices.
    pub fn vertices(&self) -> &[SkinVertex] {
        self.rig.vertices()
    }

    /// world_from_joint of every joint at `seconds` (looping), in the mesh's frame: the whole
    /// per-frame CPU work of GPU skinning before the write.
    pub fn joints_at(&self, seconds: f64, out: &mut Vec<Mat4>) {
        self.rig.palette_at_time(seconds, Wrap::Loop, out);
    }

    fn camera(&self, aspect: f32) -> Camera {
        Camera::frame_box(self.bounds.0, self.bounds.1, UP, aspect)
    }
}

/// Time to first frame, split into its steps.
#[derive(Clone, Copy, Debug, Default)]
pub struct FirstFrame {
    /// `Renderer::new`: instance, device, pipelines (lavapipe compiles shaders later).
    pub create: Duration,
    /// `upload_mesh`: the one-time staged upload.
    pub upload: Duration,
    /// Pose, `submit_frame` and `finish` of the first frame (lavapipe compiles the shaders
    /// here, at the first draw).
    pub first_frame: Duration,
}

impl FirstFrame {
    pub fn total(&self) -> Duration {
        self.create + self.upload + self.first_frame
    }
}

/// The median and quartiles of a sample.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Summary {
    pub median: f64,
    pub q1: f64,
    pub q3: f64,
    pub samples: usize,
}

impl Summary {
    /// `None` for an empty sample.
    pub fn of(values: &[f64]) -> Option<Summary> {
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

/// A way of drawing the figure; see the module documentation.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Path {
    Gpu,
    Cpu,
    Static,
    /// GPU skinning posed at the static mesh's pose every frame.
    GpuStaticPose,
    /// GPU linear blend skinning of the mannequin's smooth weights.
    Linear,
    /// GPU dual quaternion skinning of the same weights.
    DualQuat,
}

impl Path {
    /// The paths, in the order they are created and reported.
    pub const ALL: [Path; 6] = [
        Path::Gpu,
        Path::Cpu,
        Path::Static,
        Path::GpuStaticPose,
        Path::Linear,
        Path::DualQuat,
    ];

    pub fn skinning(self) -> Skinning {
        match self {
            Path::Gpu | Path::GpuStaticPose | Path::Linear | Path::DualQuat => Skinning::Gpu,
            Path::Cpu => Skinning::Cpu,
            Path::Static => Skinning::Static,
        }
    }

    /// How the GPU path blends joints.
    pub fn blend(self) -> BlendMode {
        match self {
            Path::Linear => BlendMode::Linear,
            Path::DualQuat => BlendMode::DualQuat,
            _ => BlendMode::Rigid,
        }
    }

    /// The report's name.
    pub fn name(self) -> &'static str {
        match self {
            Path::Gpu => "gpu",
            Path::Cpu => "cpu",
            Path::Static => "static",
            Path::GpuStaticPose => "gpu, static's pose",
            Path::Linear => "gpu, linear",
            Path::DualQuat => "gpu, dualquat",
        }
    }
}

/// One path at one size.
#[derive(Clone, Debug)]
pub struct PathResult {
    pub path: Path,
    pub first: FirstFrame,
    /// `FrameStats::bytes_written`, the same every frame (checked).
    pub bytes_per_frame: u64,
    /// Milliseconds between `submit_frame` returns.
    pub frame_ms: Summary,
    /// Milliseconds of the process's CPU time (all threads, lavapipe's included) between the
    /// same returns: the work a frame costs, whatever else the machine is running.
    pub work_ms: Summary,
    /// Milliseconds, from timestamp queries; `None` without timestamps.
    pub gpu_ms: Option<Summary>,
    /// Microseconds of hierarchy walk (zero for the static path, which poses nothing).
    pub pose_us: Summary,
    /// Microseconds of the application thread's CPU time inside `submit_frame`.
    pub submit_cpu_us: Summary,
}

/// The per-frame animation work of each skinned path timed on its own, outside the render
/// loop, with the renderer's own [`Buffer::write`] into a `CpuToGpu` buffer like the frame's.
/// Microseconds per frame.
#[derive(Clone, Copy, Debug)]
pub struct AnimationStep {
    /// The hierarchy walk alone.
    pub pose_us: Summary,
    /// Pose, then the joint matrices written (joints × 64 bytes).
    pub gpu_us: Summary,
    /// Pose, every vertex skinned, then all of them written (vertices × 16 bytes).
    pub cpu_us: Summary,
}

/// Every path at one size.
#[derive(Clone, Debug)]
pub struct SizeResult {
    /// The vertex count asked for.
    pub target: usize,
    pub vertices: usize,
    pub triangles: usize,
    pub joints: usize,
    pub build: Duration,
    /// gpu, cpu, static.
    pub paths: Vec<PathResult>,
    pub step: AnimationStep,
}

impl SizeResult {
    pub fn path(&self, path: Path) -> Option<&PathResult> {
        self.paths.iter().find(|p| p.path == path)
    }

    /// Microseconds of application CPU time per frame in the render loop: pose +
    /// `submit_frame` (write, record, submit; not the fence wait).
    pub fn app_cpu_us(&self, path: Path) -> Option<f64> {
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
    pub fn in_loop_animation_us(&self, path: Path) -> Option<f64> {
        Some(self.app_cpu_us(path)? - self.app_cpu_us(Path::Static)?)
    }
}

/// The whole run.
#[derive(Clone, Debug)]
pub struct Report {
    pub figure: String,
    pub joints: usize,
    pub device: String,
    pub options: Options,
    /// The first renderer of the process (GPU path, smallest size): driver loading included.
    pub cold: FirstFrame,
    pub sizes: Vec<SizeResult>,
    pub total: Duration,
}

/// The application thread's CPU time (user + system) so far. Sleeping in a fence wait does not
/// advance it. Elsewhere than Unix, wall time (which does include waits).
fn thread_cpu_time() -> Duration {
    cpu_time(
        #[cfg(unix)]
        libc::CLOCK_THREAD_CPUTIME_ID,
    )
}

/// The whole process's CPU time so far, every thread's: on a CPU driver such as lavapipe this
/// includes the "GPU"'s work, and unlike wall time it does not grow when other programs take
/// the cores. Elsewhere than Unix, wall time.
fn process_cpu_time() -> Duration {
    cpu_time(
        #[cfg(unix)]
        libc::CLOCK_PROCESS_CPUTIME_ID,
    )
}

fn cpu_time(#[cfg(unix)] clock: libc::clockid_t) -> Duration {
    #[cfg(unix)]
    {
        let mut ts = libc::timespec {
            tv_sec: 0,
            tv_nsec: 0,
        };
        // SAFETY: clock_gettime writes one timespec into `ts`, which outlives the call.
        let rc = unsafe { libc::clock_gettime(clock, &mut ts) };
        if rc == 0 {
            return Duration::new(ts.tv_sec as u64, ts.tv_nsec as u32);
        }
    }
    use std::sync::OnceLock;
    static START: OnceLock<Instant> = OnceLock::new();
    START.get_or_init(Instant::now).elapsed()
}

/// One renderer being measured, with what it has recorded so far.
struct PathRun {
    path: Path,
    renderer: Renderer,
    first: FirstFrame,
    /// Pictures submitted, for the clip time.
    picture: u64,
    bytes: Option<u64>,
    frame_ms: Vec<f64>,
    work_ms: Vec<f64>,
    gpu_ms: Vec<f64>,
    pose_us: Vec<f64>,
    submit_cpu_us: Vec<f64>,
}

impl PathRun {
    /// Creates the renderer, uploads, and draws the first frame, timing each step.
    fn start(scene: &Scene, options: &Options, path: Path) -> Result<PathRun> {
        let t = Instant::now();
        let renderer = bench_renderer(
            &options.device,
            options.width,
            options.height,
            options.msaa,
            path.skinning(),
        )?;
        let create = t.elapsed();
        let mut run = PathRun {
            path,
            renderer,
            first: FirstFrame {
                create,
                ..FirstFrame::default()
            },
            picture: 0,
            bytes: None,
            frame_ms: Vec::new(),
            work_ms: Vec::new(),
            gpu_ms: Vec::new(),
            pose_us: Vec::new(),
            submit_cpu_us: Vec::new(),
        };
        match run.first_frame(scene, options) {
            Ok(()) => Ok(run),
            Err(e) => {
                run.renderer.destroy();
                Err(e)
            }
        }
    }

    fn first_frame(&mut self, scene: &Scene, options: &Options) -> Result<()> {
        let vertices = match self.path.skinning() {
            Skinning::Static => &scene.world_vertices,
            Skinning::Gpu | Skinning::Cpu => scene.vertices(),
        };
        let t = Instant::now();
        self.renderer
            .upload_mesh(vertices, scene.rig.indices(), scene.rig.joint_count())?;
        let blend = self.path.blend();
        if blend != BlendMode::Rigid {
            let blended = scene.rig.blend_vertices(blend)?;
            self.renderer
                .upload_blend(&blended, scene.rig.joint_from_bind())?;
        }
        self.renderer.set_blend(blend)?;
        self.first.upload = t.elapsed();
        let camera = scene.camera(options.width as f32 / options.height as f32);
        let t = Instant::now();
        let mut joints = Vec::new();
        scene.joints_at(self.time(), &mut joints);
        self.renderer.submit_frame(&joints, &camera, false)?;
        self.renderer.finish()?;
        self.first.first_frame = t.elapsed();
        self.picture += 1;
        Ok(())
    }

    /// `warmup + frames` frames with two in flight; records the last `frames`.
    fn measure(
        &mut self,
        scene: &Scene,
        camera: &Camera,
        warmup: usize,
        frames: usize,
    ) -> Result<()> {
        self.renderer.finish()?;
        let mut joints = Vec::new();
        // The renderer's own frame numbers of the measured frames start here.
        let first_measured = self.renderer.stats().frames_submitted + warmup as u64;
        let mut last_return: Option<(Instant, Duration)> = None;
        let mut finished = Vec::new();
        for k in 0..warmup + frames {
            let pose_start = Instant::now();
            if self.path != Path::Static {
                scene.joints_at(self.time(), &mut joints);
            }
            let pose = pose_start.elapsed();
            let cpu_start = thread_cpu_time();
            let done = self.renderer.submit_frame(&joints, camera, false)?;
            let submit_cpu = thread_cpu_time().saturating_sub(cpu_start);
            let returned = (Instant::now(), process_cpu_time());
            self.picture += 1;
            if k >= warmup {
                if let Some((wall, work)) = last_return {
                    self.frame_ms
                        .push(returned.0.duration_since(wall).as_secs_f64() * 1e3);
                    self.work_ms
                        .push(returned.1.saturating_sub(work).as_secs_f64() * 1e3);
                }
                self.pose_us.push(pose.as_secs_f64() * 1e6);
                self.submit_cpu_us.push(submit_cpu.as_secs_f64() * 1e6);
            }
            last_return = Some(returned);
            finished.extend(done);
        }
        finished.extend(self.renderer.finish()?);
        for f in finished {
            if f.stats.frame < first_measured {
                continue;
            }
            if let Some(ms) = f.stats.gpu_ms {
                self.gpu_ms.push(ms);
            }
            match self.bytes {
                None => self.bytes = Some(f.stats.bytes_written),
                Some(b) if b != f.stats.bytes_written => {
                    return Err(Error::BytesChanged {
                        path: self.path.name(),
                        frame: f.stats.frame,
                        bytes: f.stats.bytes_written,
                        earlier: b,
                    })
                }
                Some(_) => {}
            }
        }
        Ok(())
    }

    /// The clip time of the next picture: moving on, or held at the static mesh's pose.
    fn time(&self) -> f64 {
        match self.path {
            Path::GpuStaticPose => time_of(0),
            _ => time_of(self.picture),
        }
    }

    fn result(&self) -> Result<PathResult> {
        let empty = || Error::NothingMeasured { what: "frame" };
        Ok(PathResult {
            path: self.path,
            first: self.first,
            bytes_per_frame: self.bytes.unwrap_or(0),
            frame_ms: Summary::of(&self.frame_ms).ok_or_else(empty)?,
            work_ms: Summary::of(&self.work_ms).ok_or_else(empty)?,
            gpu_ms: Summary::of(&self.gpu_ms),
            pose_us: Summary::of(&self.pose_us).ok_or_else(empty)?,
            submit_cpu_us: Summary::of(&self.submit_cpu_us).ok_or_else(empty)?,
        })
    }
}

/// Measures every size of `options` for `clip` on the mannequin (`name` names it in the
/// report); `progress` gets a line now and then (for stderr: a 1M-vertex run takes a minute on
/// lavapipe).
pub fn run(
    clip: Clip,
    name: &str,
    options: &Options,
    mut progress: impl FnMut(&str),
) -> Result<Report> {
    if options.frames < options.rounds.max(1) * 2 {
        return Err(Error::TooFewFrames {
            frames: options.frames,
            needed: options.rounds.max(1) * 2,
        });
    }
    let started = Instant::now();
    let mut options = options.clone();
    options.warmup = options.warmup.max(3);
    options.rounds = options.rounds.max(1);
    let mut sizes = Vec::new();
    let mut cold = None;
    let mut device = String::new();
    let joints = clip.skeleton.len();
    // Each size's rig takes the clip and gives it back: one parse for every size.
    let mut clip = Some(clip);
    for &target in &options.sizes {
        progress(&format!("{target} vertices: building the mannequin"));
        let Some(this_clip) = clip.take() else {
            break;
        };
        let scene = Scene::new(this_clip, name, target)?;
        progress(&format!(
            "{target} vertices: {} vertices, {} triangles, built in {:.2} s",
            scene.vertices().len(),
            scene.triangles(),
            scene.build.as_secs_f64()
        ));
        if cold.is_none() {
            // The process's first renderer pays for loading the loader, the driver and LLVM.
            let run = PathRun::start(&scene, &options, Path::Gpu)?;
            device = run.renderer.device_info().name.clone();
            cold = Some(run.first);
            run.renderer.destroy();
        }
        sizes.push(measure_size(&scene, &options, target, &mut progress)?);
        clip = Some(scene.rig.into_clip());
    }
    Ok(Report {
        figure: name.to_string(),
        joints,
        device,
        cold: cold.unwrap_or_default(),
        sizes,
        total: started.elapsed(),
        options,
    })
}

fn measure_size(
    scene: &Scene,
    options: &Options,
    target: usize,
    progress: &mut impl FnMut(&str),
) -> Result<SizeResult> {
    let mut runs = Vec::new();
    let result = (|| {
        let paths = Path::ALL
            .into_iter()
            .filter(|p| p.blend() == BlendMode::Rigid || options.blends.contains(&p.blend()));
        for path in paths {
            let run = PathRun::start(scene, options, path)?;
            progress(&format!(
                "{target} vertices: {}: first frame after {:.0} ms",
                path.name(),
                run.first.total().as_secs_f64() * 1e3
            ));
            runs.push(run);
        }
        let camera = scene.camera(options.width as f32 / options.height as f32);
        for round in 0..options.rounds {
            // Rounds share the frames out; the first ones take the remainder.
            let frames = options.frames / options.rounds
                + usize::from(round < options.frames % options.rounds);
            for run in &mut runs {
                run.measure(scene, &camera, options.warmup, frames)?;
            }
            progress(&format!(
                "{target} vertices: round {} of {} done",
                round + 1,
                options.rounds
            ));
        }
        runs.iter().map(PathRun::result).collect::<Result<Vec<_>>>()
    })();
    for run in runs {
        run.renderer.destroy();
    }
    let paths = result?;
    progress(&format!(
        "{target} vertices: timing the animation step alone"
    ));
    let step = animation_step(scene, options)?;
    Ok(SizeResult {
        target,
        vertices: scene.vertices().len(),
        triangles: scene.triangles(),
        joints: scene.rig.joint_count(),
        build: scene.build,
        paths,
        step,
    })
}

/// Iterations of each skinned path's animation step, in [`STEP_ROUNDS`] blocks that take turns.
const STEP_ITERATIONS: usize = 100;
const STEP_ROUNDS: usize = 4;

/// Times [`AnimationStep`]: the same pose, skinning and write the renderer's `submit_frame`
/// does, without the recording, submission and fence wait around it (whose CPU time varies by
/// tens of µs on lavapipe, far more than a joint write costs).
fn animation_step(scene: &Scene, options: &Options) -> Result<AnimationStep> {
    let mut ctx = Context::new(options.device.as_deref(), false)?;
    let joint_count = scene.rig.joint_count();
    let joints_buf = Buffer::new(
        &ctx.device,
        &mut ctx.allocator,
        "bench joints",
        (joint_count.max(1) * JOINT_MATRIX_BYTES) as u64,
        vk::BufferUsageFlags::STORAGE_BUFFER,
        MemoryLocation::CpuToGpu,
    );
    let vertices_buf = Buffer::new(
        &ctx.device,
        &mut ctx.allocator,
        "bench CPU-skinned vertices",
        (scene.vertices().len().max(1) * SKIN_VERTEX_BYTES) as u64,
        vk::BufferUsageFlags::VERTEX_BUFFER,
        MemoryLocation::CpuToGpu,
    );
    let result = match (joints_buf, vertices_buf) {
        (Ok(mut j), Ok(mut v)) => {
            let r = time_steps(scene, &mut j, &mut v);
            j.destroy(&ctx.device, &mut ctx.allocator);
            v.destroy(&ctx.device, &mut ctx.allocator);
            r
        }
        (Ok(b), Err(e)) | (Err(e), Ok(b)) => {
            b.destroy(&ctx.device, &mut ctx.allocator);
            Err(e.into())
        }
        (Err(e), Err(_)) => Err(e.into()),
    };
    ctx.destroy();
    result
}

fn time_steps(
    scene: &Scene,
    joints_buf: &mut Buffer,
    vertices_buf: &mut Buffer,
) -> Result<AnimationStep> {
    let (mut pose, mut gpu, mut cpu) = (Vec::new(), Vec::new(), Vec::new());
    let mut joints = Vec::new();
    let mut world: Vec<SkinVertex> = Vec::with_capacity(scene.vertices().len());
    // Blocks of one kind at a time, so each runs with its own data in cache (the CPU path's
    // megabytes would otherwise evict the walk's few kilobytes); the blocks take turns.
    let block = STEP_ITERATIONS / STEP_ROUNDS;
    for round in 0..STEP_ROUNDS {
        let times = (round * block..(round + 1) * block).map(|i| time_of(i as u64));
        for t in times.clone() {
            let start = Instant::now();
            scene.joints_at(t, &mut joints);
            pose.push(start.elapsed().as_secs_f64() * 1e6);
        }
        // GPU skinning: pose, then joints × 64 bytes (SkinPass::write_palette in Renderer::frame).
        for t in times.clone() {
            let start = Instant::now();
            scene.joints_at(t, &mut joints);
            joints_buf.write(&joints)?;
            gpu.push(start.elapsed().as_secs_f64() * 1e6);
        }
        // CPU skinning: pose, every vertex moved, all written (submit_frame's Skinning::Cpu
        // arm, the same expression).
        for t in times {
            let start = Instant::now();
            scene.joints_at(t, &mut joints);
            world.clear();
            world.extend(scene.vertices().iter().map(|v| SkinVertex {
                position: crate::mesh::cpu_skin::skin_vertex(v, &joints).to_array(),
                joint: v.joint,
            }));
            vertices_buf.write(&world)?;
            cpu.push(start.elapsed().as_secs_f64() * 1e6);
        }
        std::hint::black_box((joints_buf.mapped()?, vertices_buf.mapped()?));
    }
    let none = || Error::NothingMeasured {
        what: "animation step",
    };
    Ok(AnimationStep {
        pose_us: Summary::of(&pose).ok_or_else(none)?,
        gpu_us: Summary::of(&gpu).ok_or_else(none)?,
        cpu_us: Summary::of(&cpu).ok_or_else(none)?,
    })
}

/// A mannequin size in vertices, 100 to 2m: `10k`, `100k`, `1m`, `2500` (an optional k for
/// thousand or m for million).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct VertexCount(pub usize);

impl std::str::FromStr for VertexCount {
    type Err = String;
    fn from_str(s: &str) -> std::result::Result<VertexCount, String> {
        let t = s.trim().to_ascii_lowercase();
        let (digits, scale) = match t.strip_suffix('k') {
            Some(d) => (d, 1_000.0),
            None => match t.strip_suffix('m') {
                Some(d) => (d, 1_000_000.0),
                None => (t.as_str(), 1.0),
            },
        };
        match digits.parse::<f64>() {
            Ok(v) if v.is_finite() && v * scale >= 100.0 && v * scale <= 2_000_000.0 => {
                Ok(VertexCount((v * scale).round() as usize))
            }
            _ => Err(format!(
                "expected a vertex count from 100 to 2m such as 10k, 100k or 1m, found \"{s}\""
            )),
        }
    }
}

fn count_name(n: usize) -> String {
    if n >= 1_000_000 && n % 100_000 == 0 {
        format!("{}M", n as f64 / 1e6)
    } else if n >= 1_000 && n % 1_000 == 0 {
        format!("{}k", n / 1_000)
    } else {
        n.to_string()
    }
}

fn ratio(a: f64, b: f64) -> String {
    if b > 0.0 && a.is_finite() {
        format!("{:.2}×", a / b)
    } else {
        "n/a".into()
    }
}

impl Report {
    /// The report as Markdown tables, ready to paste into BENCHMARKS.md.
    pub fn to_markdown(&self) -> String {
        use std::fmt::Write as _;
        let o = &self.options;
        let mut s = String::new();
        let _ = writeln!(
            s,
            "device: {}; {}×{}, {}× MSAA, validation off, no ground plane; clip: {} ({} joints), \
             {FPS} pictures per clip second; medians of {} frames per path and size after {} \
             warm-up frames, two frames in flight, paths taking turns in {} rounds; {:.0} s in all{}",
            self.device,
            o.width,
            o.height,
            o.msaa,
            self.figure,
            self.joints,
            o.frames,
            o.warmup,
            o.rounds,
            self.total.as_secs_f64(),
            if cfg!(debug_assertions) {
                " — DEBUG BUILD, figures not representative"
            } else {
                ""
            }
        );
        s += "\nThe render loop, per frame (median [first–third quartile]); app CPU = pose + `submit_frame` \
              (write, record, submit; the fence wait sleeps and is not counted):\n\n";
        s += "| vertices | triangles | path | frame ms | GPU ms (timestamps) | CPU work ms (all threads) | app CPU µs | bytes written |\n";
        s += "|---:|---:|---|---:|---:|---:|---:|---:|\n";
        for z in &self.sizes {
            for p in &z.paths {
                let gpu = p
                    .gpu_ms
                    .map_or("n/a".to_string(), |g| format!("{:.1}", g.median));
                let app = z
                    .app_cpu_us(p.path)
                    .map_or("n/a".into(), |a| format!("{a:.0}"));
                let _ = writeln!(
                    s,
                    "| {} | {} | {} | {:.1} [{:.1}–{:.1}] | {gpu} | {:.1} [{:.1}–{:.1}] | {app} [{:.0}–{:.0}] | {} |",
                    z.vertices,
                    z.triangles,
                    p.path.name(),
                    p.frame_ms.median,
                    p.frame_ms.q1,
                    p.frame_ms.q3,
                    p.work_ms.median,
                    p.work_ms.q1,
                    p.work_ms.q3,
                    p.submit_cpu_us.q1,
                    p.submit_cpu_us.q3,
                    p.bytes_per_frame
                );
            }
        }
        s += "\n(the quartiles of app CPU are those of `submit_frame` alone)\n";
        s += "\nThe animation step alone, hot (pose + skinning + write into a `CpuToGpu` buffer \
              with the renderer's `Buffer::write`), µs per frame, median of 100; then, from the \
              render loop, the walk's time there (after the fence wait, caches cold) and the CPU \
              path's share of the loop's app CPU (its app CPU − static's; the GPU path's share is \
              below the spread of `submit_frame`):\n\n";
        s += "| vertices | pose | GPU path: pose + joints write | CPU path: pose + skin + vertices write | CPU ÷ GPU | in the loop: pose | in the loop: CPU path − static |\n";
        s += "|---:|---:|---:|---:|---:|---:|---:|\n";
        for z in &self.sizes {
            let st = &z.step;
            let in_loop = z
                .in_loop_animation_us(Path::Cpu)
                .map_or("n/a".into(), |a| format!("{a:.0}"));
            let loop_pose = z
                .path(Path::Gpu)
                .map_or("n/a".into(), |p| format!("{:.1}", p.pose_us.median));
            let _ = writeln!(
                s,
                "| {} | {:.2} | {:.2} | {:.1} | {} | {loop_pose} | {in_loop} |",
                z.vertices,
                st.pose_us.median,
                st.gpu_us.median,
                st.cpu_us.median,
                ratio(st.cpu_us.median, st.gpu_us.median),
            );
        }
        s += "\nRatios, from the medians above (same run):\n\n";
        s += "| vertices | triangles | skinned ÷ static, same pose: frame | same: CPU work | animated skinned ÷ static frame | CPU ÷ GPU path: animation step | CPU ÷ GPU path: app CPU in the loop | CPU ÷ GPU path: frame | same: CPU work | CPU ÷ GPU path: bytes |\n";
        s += "|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n";
        for z in &self.sizes {
            let (Some(g), Some(gs), Some(c), Some(st)) = (
                z.path(Path::Gpu),
                z.path(Path::GpuStaticPose),
                z.path(Path::Cpu),
                z.path(Path::Static),
            ) else {
                continue;
            };
            let app = match (z.app_cpu_us(Path::Cpu), z.app_cpu_us(Path::Gpu)) {
                (Some(a), Some(b)) => ratio(a, b),
                _ => "n/a".into(),
            };
            let _ = writeln!(
                s,
                "| {} | {} | {} | {} | {} | {} | {app} | {} | {} | {} |",
                z.vertices,
                z.triangles,
                ratio(gs.frame_ms.median, st.frame_ms.median),
                ratio(gs.work_ms.median, st.work_ms.median),
                ratio(g.frame_ms.median, st.frame_ms.median),
                ratio(z.step.cpu_us.median, z.step.gpu_us.median),
                ratio(c.frame_ms.median, g.frame_ms.median),
                ratio(c.work_ms.median, g.work_ms.median),
                ratio(c.bytes_per_frame as f64, g.bytes_per_frame as f64),
            );
        }
        if self
            .sizes
            .iter()
            .any(|z| z.path(Path::Linear).is_some() || z.path(Path::DualQuat).is_some())
        {
            s += "\nThe three blend modes on the GPU (same mesh, same poses; `gpu` is rigid), CPU work per \
                  frame (all threads: on lavapipe the GPU's work too) and bytes written per frame, \
                  with the ratios the issue bounds (linear ≤ 1.05× rigid, dualquat ≤ 1.10× linear):\n\n";
            s += "| vertices | rigid CPU work ms | linear | dualquat | linear ÷ rigid | dualquat ÷ linear | GPU ms rigid / linear / dualquat | bytes rigid / linear / dualquat |\n";
            s += "|---:|---:|---:|---:|---:|---:|---:|---:|\n";
            for z in &self.sizes {
                let Some(g) = z.path(Path::Gpu) else {
                    continue;
                };
                let (l, d) = (z.path(Path::Linear), z.path(Path::DualQuat));
                let work = |p: Option<&PathResult>| {
                    p.map_or("n/a".to_string(), |p| format!("{:.2}", p.work_ms.median))
                };
                let gpu_ms = |p: Option<&PathResult>| {
                    p.and_then(|p| p.gpu_ms)
                        .map_or("n/a".to_string(), |g| format!("{:.2}", g.median))
                };
                let bytes = |p: Option<&PathResult>| {
                    p.map_or("n/a".to_string(), |p| p.bytes_per_frame.to_string())
                };
                let _ = writeln!(
                    s,
                    "| {} | {:.2} | {} | {} | {} | {} | {} / {} / {} | {} / {} / {} |",
                    z.vertices,
                    g.work_ms.median,
                    work(l),
                    work(d),
                    l.map_or("n/a".into(), |l| ratio(l.work_ms.median, g.work_ms.median)),
                    match (l, d) {
                        (Some(l), Some(d)) => ratio(d.work_ms.median, l.work_ms.median),
                        _ => "n/a".into(),
                    },
                    gpu_ms(Some(g)),
                    gpu_ms(l),
                    gpu_ms(d),
                    g.bytes_per_frame,
                    bytes(l),
                    bytes(d),
                );
            }
        }
        s += "\nTime to first frame (ms): `Renderer::new`, `upload_mesh`, first frame submitted and collected:\n\n";
        s += "| vertices | path | create | upload | first frame | total |\n";
        s += "|---:|---|---:|---:|---:|---:|\n";
        let ms = |d: Duration| d.as_secs_f64() * 1e3;
        if let Some(z) = self.sizes.first() {
            let c = &self.cold;
            let _ = writeln!(
                s,
                "| {} | gpu, first renderer of the process (cold) | {:.0} | {:.1} | {:.0} | {:.0} |",
                z.vertices,
                ms(c.create),
                ms(c.upload),
                ms(c.first_frame),
                ms(c.total())
            );
        }
        for z in &self.sizes {
            for p in &z.paths {
                let f = &p.first;
                let _ = writeln!(
                    s,
                    "| {} | {} | {:.0} | {:.1} | {:.0} | {:.0} |",
                    z.vertices,
                    p.path.name(),
                    ms(f.create),
                    ms(f.upload),
                    ms(f.first_frame),
                    ms(f.total())
                );
            }
        }
        s += "\nMannequins (build + bind + prepare, once, not part of any figure above):";
        for z in &self.sizes {
            let _ = write!(
                s,
                " {} asked → {} vertices / {} triangles in {:.2} s;",
                count_name(z.target),
                z.vertices,
                z.triangles,
                z.build.as_secs_f64()
            );
        }
        s.pop();
        s += ".\n";
        s
    }
}

// ---------------------------------------------------------------------------------------------
// Crowds: `vkskin bench --crowd`.
// ---------------------------------------------------------------------------------------------

/// The crowd sizes `vkskin bench --crowd` measures by default.
pub const CROWD_COUNTS: [usize; 5] = [1, 10, 100, 1_000, 10_000];
/// A row stops measuring after this many seconds (once it has [`CROWD_MIN_FRAMES`] frames):
/// at 10,000 members a lavapipe frame takes up to a second.
pub const CROWD_ROW_SECONDS: f64 = 8.0;
/// The fewest measured frames of a row.
pub const CROWD_MIN_FRAMES: usize = 3;
/// The frame time that keeps 30 frames per second.
pub const FRAME_MS_30FPS: f64 = 1e3 / 30.0;
/// The bound on the baked path's bytes per frame, per member.
pub const BAKED_BYTES_BOUND_PER_MEMBER: u64 = 64;
/// The bound on the baked path's CPU time per frame at 10,000 members, µs.
pub const BAKED_CPU_BOUND_US: f64 = 1_000.0;
/// Probes of the bisection for the largest N at 30 fps, per path.
const BISECT_PROBES: usize = 6;
/// Measured frames per probe of the bisection (at most; the row time limit also applies).
const BISECT_FRAMES: usize = 10;
/// Members of the second skeleton's crowd (the bytes per member do not depend on it).
const SECOND_SKELETON_MEMBERS: usize = 1_000;
/// Measured frames of each of the second skeleton's rows.
const SECOND_SKELETON_FRAMES: usize = 5;

/// What `vkskin bench --crowd` measures.
#[derive(Clone, Debug)]
pub struct CrowdBenchOptions {
    pub device: Option<String>,
    pub width: u32,
    pub height: u32,
    pub msaa: u32,
    /// Crowd sizes, each 1 to [`crate::crowd::MAX_MEMBERS`].
    pub counts: Vec<usize>,
    /// Measured frames per row at most (rows also stop after `row_seconds`).
    pub frames: usize,
    /// Frames dropped before each row (at least 3).
    pub warmup: usize,
    pub row_seconds: f64,
    /// Also measure the largest size with a camera on part of the crowd.
    pub part: bool,
    /// Bisect for the largest N that keeps 30 fps, per path.
    pub bisect: bool,
}

impl Default for CrowdBenchOptions {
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
        }
    }
}

/// Which camera a crowd row is drawn with.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CrowdCamera {
    /// Framing the box around every member over the row's pictures (culling culls little).
    Whole,
    /// Framing a corner of it, 30 % of its width and depth: most members are culled.
    Part,
}

impl CrowdCamera {
    pub fn name(self) -> &'static str {
        match self {
            CrowdCamera::Whole => "whole crowd",
            CrowdCamera::Part => "a corner (30 %)",
        }
    }
}

/// One crowd size on one path with one camera.
#[derive(Clone, Debug)]
pub struct CrowdRow {
    pub members: usize,
    pub path: CrowdPath,
    pub camera: CrowdCamera,
    /// Frames measured (after the warm-up).
    pub frames: usize,
    pub frame_ms: Summary,
    pub work_ms: Summary,
    pub gpu_ms: Option<Summary>,
    /// Thread CPU time of `write_crowd` (instances; on the palettes path also every member's
    /// hierarchy walk and palette write).
    pub write_us: Summary,
    /// Thread CPU time of the whole `crowd_frame` call (collect, write, record, submit; the
    /// fence wait sleeps and is not counted).
    pub frame_cpu_us: Summary,
    pub bytes_per_frame: u64,
    /// Medians over the measured frames.
    pub drawn: [f64; crate::gpu::crowd::MAX_LODS],
    pub culled: f64,
}

impl CrowdRow {
    pub fn bytes_per_member(&self) -> f64 {
        self.bytes_per_frame as f64 / self.members.max(1) as f64
    }
}

/// The same crowd bench on a second skeleton (another joint count).
#[derive(Clone, Debug)]
pub struct SecondSkeleton {
    pub name: String,
    pub joints: usize,
    /// Its rows, or why it could not be measured (it did not bind, ...).
    pub rows: std::result::Result<Vec<CrowdRow>, String>,
}

/// One probe of the bisection for 30 fps.
#[derive(Clone, Debug)]
pub struct Probe {
    pub members: usize,
    pub frames: usize,
    pub frame_ms: f64,
}

/// The bisection's answer for one path.
#[derive(Clone, Debug)]
pub struct Bisection {
    pub path: CrowdPath,
    /// The largest N measured at ≤ 33.3 ms per frame (None: not even the smallest).
    pub largest_ok: Option<usize>,
    /// The smallest N measured above it (None: every N measured kept 30 fps).
    pub smallest_slow: Option<usize>,
    pub probes: Vec<Probe>,
}

/// The whole `bench --crowd` run.
#[derive(Clone, Debug)]
pub struct CrowdReport {
    pub figure: String,
    pub joints: usize,
    pub device: String,
    pub options: CrowdBenchOptions,
    /// (vertices, triangles) of each level of detail, finest first.
    pub lods: Vec<(usize, usize)>,
    pub lod_pixels: [f32; 2],
    pub rows: Vec<CrowdRow>,
    pub part_rows: Vec<CrowdRow>,
    pub bisections: Vec<Bisection>,
    pub second: Option<SecondSkeleton>,
    pub build: Duration,
    pub total: Duration,
}

fn crowd_error(e: impl std::fmt::Display) -> Error {
    Error::Crowd(e.to_string())
}

/// A crowd of `n` on `scene`'s rig and clips (the same seed for every n).
fn set_members(scene: &mut CrowdRig, n: usize) -> Result<()> {
    let crowd = Crowd::new(
        scene.rig(),
        &scene.clips(),
        &scene.names,
        &crate::crowd::CrowdOptions {
            count: n,
            spread: None,
            seed: 1,
        },
    )
    .map_err(crowd_error)?;
    scene.crowd = crowd;
    Ok(())
}

/// The mannequin (levels of detail on, rigid) around `clip`, a crowd of `n`.
fn crowd_scene(clip: Clip, name: &str, n: usize) -> Result<CrowdRig> {
    let rig_options = RigOptions::default();
    let rig = Rig::from_clip(clip, name, &rig_options)?;
    if rig.indices().is_empty() {
        return Err(Error::NoTriangles {
            name: name.to_string(),
        });
    }
    CrowdRig::new(
        rig,
        Vec::new(),
        &rig_options,
        &crate::crowd::CrowdOptions {
            count: n,
            spread: None,
            seed: 1,
        },
        true,
        BlendMode::Rigid,
        // Keys baked: the one scene is drawn on both paths.
        CrowdPath::Baked,
    )
    .map_err(crowd_error)
}

/// The camera of a row that draws pictures `0..pictures`.
fn crowd_camera(scene: &CrowdRig, which: CrowdCamera, pictures: usize, aspect: f32) -> Camera {
    let times: Vec<f64> = (0..=pictures as u64).map(time_of).collect();
    let (lo, hi) = scene.box_over(&times);
    match which {
        CrowdCamera::Whole => Camera::frame_box(lo, hi, UP, aspect),
        CrowdCamera::Part => {
            let part = lo + (hi - lo) * 0.3;
            Camera::frame_box(lo, Vec3::new(part.x, hi.y, part.z), UP, aspect)
        }
    }
}

/// Uploads `scene` on `path` and measures up to `frames` frames after `warmup` (stopping after
/// `row_seconds` of measuring once [`CROWD_MIN_FRAMES`] are in), LOD and culling on.
#[allow(clippy::too_many_arguments)]
fn measure_crowd(
    renderer: &mut Renderer,
    scene: &CrowdRig,
    path: CrowdPath,
    which: CrowdCamera,
    warmup: usize,
    frames: usize,
    row_seconds: f64,
    aspect: f32,
) -> Result<CrowdRow> {
    upload_crowd(renderer, scene, path)?;
    // Levels of detail at their defaults (DEFAULT_LOD_PIXELS), culling on.
    match renderer.crowd_mut() {
        Some(pass) => pass.culling = true,
        None => return Err(Error::Crowd("set_crowd made no crowd pass".into())),
    }
    let camera = crowd_camera(scene, which, warmup + frames, aspect);
    let mut scratch = CrowdScratch::default();
    renderer.finish()?;
    let first_measured = renderer.stats().frames_submitted + warmup as u64;
    let (mut frame_ms, mut work_ms, mut write_us, mut frame_cpu_us) =
        (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    let mut last_return: Option<(Instant, Duration)> = None;
    let mut finished = Vec::new();
    let mut measuring_since: Option<Instant> = None;
    let mut measured = 0;
    for k in 0..warmup + frames {
        if k >= warmup {
            let since = *measuring_since.get_or_insert_with(Instant::now);
            if measured >= CROWD_MIN_FRAMES && since.elapsed().as_secs_f64() > row_seconds {
                break;
            }
        }
        let seconds = time_of(k as u64);
        let mut write_cpu = Duration::ZERO;
        let cpu_start = thread_cpu_time();
        let done = renderer.crowd_frame(
            |pass, slot| {
                let start = thread_cpu_time();
                let bytes = write_crowd(pass, slot, scene, seconds, &mut scratch);
                write_cpu = thread_cpu_time().saturating_sub(start);
                bytes
            },
            &camera,
            false,
            None,
        )?;
        let frame_cpu = thread_cpu_time().saturating_sub(cpu_start);
        let returned = (Instant::now(), process_cpu_time());
        if k >= warmup {
            if let Some((wall, work)) = last_return {
                frame_ms.push(returned.0.duration_since(wall).as_secs_f64() * 1e3);
                work_ms.push(returned.1.saturating_sub(work).as_secs_f64() * 1e3);
            }
            write_us.push(write_cpu.as_secs_f64() * 1e6);
            frame_cpu_us.push(frame_cpu.as_secs_f64() * 1e6);
            measured += 1;
        }
        last_return = Some(returned);
        finished.extend(done);
    }
    finished.extend(renderer.finish()?);
    let mut gpu_ms = Vec::new();
    let mut drawn: [Vec<f64>; crate::gpu::crowd::MAX_LODS] = Default::default();
    let mut culled = Vec::new();
    let mut bytes = None;
    for f in finished {
        if f.stats.frame < first_measured {
            continue;
        }
        if let Some(ms) = f.stats.gpu_ms {
            gpu_ms.push(ms);
        }
        if let Some(c) = f.stats.crowd {
            for (d, &n) in drawn.iter_mut().zip(&c.drawn) {
                d.push(n as f64);
            }
            culled.push(c.culled as f64);
        }
        match bytes {
            None => bytes = Some(f.stats.bytes_written),
            Some(b) if b != f.stats.bytes_written => {
                return Err(Error::BytesChanged {
                    path: path.name(),
                    frame: f.stats.frame,
                    bytes: f.stats.bytes_written,
                    earlier: b,
                })
            }
            Some(_) => {}
        }
    }
    let empty = || Error::NothingMeasured {
        what: "crowd frame",
    };
    let median = |v: &[f64]| Summary::of(v).map_or(0.0, |s| s.median);
    Ok(CrowdRow {
        members: scene.crowd.len(),
        path,
        camera: which,
        frames: measured,
        frame_ms: Summary::of(&frame_ms).ok_or_else(empty)?,
        work_ms: Summary::of(&work_ms).ok_or_else(empty)?,
        gpu_ms: Summary::of(&gpu_ms),
        write_us: Summary::of(&write_us).ok_or_else(empty)?,
        frame_cpu_us: Summary::of(&frame_cpu_us).ok_or_else(empty)?,
        bytes_per_frame: bytes.unwrap_or(0),
        drawn: [median(&drawn[0]), median(&drawn[1]), median(&drawn[2])],
        culled: median(&culled),
    })
}

/// Measures `options.counts` members on both crowd paths with the mannequin around `clip`
/// (`name` names it), and optionally a crowd on `second`'s skeleton; `progress` gets a line
/// now and then.
pub fn run_crowd(
    clip: Clip,
    name: &str,
    second: Option<(Clip, String)>,
    options: &CrowdBenchOptions,
    mut progress: impl FnMut(&str),
) -> Result<CrowdReport> {
    let started = Instant::now();
    let mut options = options.clone();
    options.warmup = options.warmup.max(3);
    options.frames = options.frames.max(2);
    if let Some(&n) = options
        .counts
        .iter()
        .find(|&&n| n == 0 || n > crate::crowd::MAX_MEMBERS)
    {
        return Err(crowd_error(crate::crowd::CrowdError::Count(n)));
    }
    let mut counts = options.counts.clone();
    counts.sort_unstable();
    counts.dedup();
    progress("building the mannequin and its levels of detail");
    let first = counts.first().copied().unwrap_or(1);
    let mut scene = crowd_scene(clip, name, first)?;
    let build = started.elapsed();
    let joints = scene.rig().joint_count();
    let mut renderer = bench_renderer(
        &options.device,
        options.width,
        options.height,
        options.msaa,
        Skinning::Gpu,
    )?;
    let device = renderer.device_info().name.clone();
    let result = crowd_rows(&mut renderer, &mut scene, &counts, &options, &mut progress);
    let (lods, lod_pixels) = renderer
        .crowd()
        .map_or((Vec::new(), DEFAULT_LOD_PIXELS), |c| {
            (c.lod_sizes(), c.lod_pixels)
        });
    let second = match (&result, second) {
        (Ok(_), Some((clip, second_name))) => Some(second_skeleton(
            &mut renderer,
            clip,
            &second_name,
            &options,
            &mut progress,
        )),
        _ => None,
    };
    renderer.destroy();
    let (rows, part_rows, bisections) = result?;
    Ok(CrowdReport {
        figure: name.to_string(),
        joints,
        device,
        options,
        lods,
        lod_pixels,
        rows,
        part_rows,
        bisections,
        second,
        build,
        total: started.elapsed(),
    })
}

type Rows = (Vec<CrowdRow>, Vec<CrowdRow>, Vec<Bisection>);

fn crowd_rows(
    renderer: &mut Renderer,
    scene: &mut CrowdRig,
    counts: &[usize],
    options: &CrowdBenchOptions,
    progress: &mut impl FnMut(&str),
) -> Result<Rows> {
    let aspect = options.width as f32 / options.height as f32;
    let paths = [CrowdPath::Baked, CrowdPath::Palettes];
    let mut rows = Vec::new();
    for &n in counts {
        set_members(scene, n)?;
        for path in paths {
            let row = measure_crowd(
                renderer,
                scene,
                path,
                CrowdCamera::Whole,
                options.warmup,
                options.frames,
                options.row_seconds,
                aspect,
            )?;
            progress(&format!(
                "{n} members, {}: {:.1} ms per frame ({} frames)",
                path.name(),
                row.frame_ms.median,
                row.frames
            ));
            rows.push(row);
        }
    }
    let mut part_rows = Vec::new();
    if let (true, Some(&n)) = (options.part, counts.last()) {
        set_members(scene, n)?;
        for path in paths {
            let row = measure_crowd(
                renderer,
                scene,
                path,
                CrowdCamera::Part,
                options.warmup,
                options.frames,
                options.row_seconds,
                aspect,
            )?;
            progress(&format!(
                "{n} members, {}, part of the crowd: {:.1} ms per frame, {} culled",
                path.name(),
                row.frame_ms.median,
                row.culled
            ));
            part_rows.push(row);
        }
    }
    let mut bisections = Vec::new();
    if options.bisect {
        for path in paths {
            let mine: Vec<&CrowdRow> = rows.iter().filter(|r| r.path == path).collect();
            let mut ok = mine
                .iter()
                .filter(|r| r.frame_ms.median <= FRAME_MS_30FPS)
                .map(|r| r.members)
                .max();
            let mut slow = mine
                .iter()
                .filter(|r| r.frame_ms.median > FRAME_MS_30FPS && ok.is_none_or(|o| r.members > o))
                .map(|r| r.members)
                .min();
            let mut probes = Vec::new();
            while probes.len() < BISECT_PROBES {
                let (lo, hi) = match (ok, slow) {
                    (Some(lo), Some(hi)) => (lo, hi),
                    (None, Some(hi)) if hi > 1 => (0, hi),
                    _ => break,
                };
                // Geometric midpoint; stop within 10 %.
                if hi - lo <= 1 || (lo > 0 && hi as f64 / lo as f64 <= 1.1) {
                    break;
                }
                let mid = if lo == 0 {
                    hi / 2
                } else {
                    ((lo as f64 * hi as f64).sqrt().round() as usize).clamp(lo + 1, hi - 1)
                };
                set_members(scene, mid)?;
                let row = measure_crowd(
                    renderer,
                    scene,
                    path,
                    CrowdCamera::Whole,
                    options.warmup,
                    options.frames.min(BISECT_FRAMES),
                    options.row_seconds,
                    aspect,
                )?;
                progress(&format!(
                    "30 fps bisection, {}: {mid} members, {:.1} ms per frame",
                    path.name(),
                    row.frame_ms.median
                ));
                if row.frame_ms.median <= FRAME_MS_30FPS {
                    ok = Some(mid);
                } else {
                    slow = Some(mid);
                }
                probes.push(Probe {
                    members: mid,
                    frames: row.frames,
                    frame_ms: row.frame_ms.median,
                });
            }
            bisections.push(Bisection {
                path,
                largest_ok: ok,
                smallest_slow: slow,
                probes,
            });
        }
    }
    Ok((rows, part_rows, bisections))
}

fn second_skeleton(
    renderer: &mut Renderer,
    clip: Clip,
    name: &str,
    options: &CrowdBenchOptions,
    progress: &mut impl FnMut(&str),
) -> SecondSkeleton {
    let joints = clip.skeleton.len();
    progress(&format!("{name}: building its mannequin and crowd"));
    let rows = (|| {
        let scene = crowd_scene(clip, name, SECOND_SKELETON_MEMBERS)?;
        let aspect = options.width as f32 / options.height as f32;
        let mut rows = Vec::new();
        for path in [CrowdPath::Baked, CrowdPath::Palettes] {
            let row = measure_crowd(
                renderer,
                &scene,
                path,
                CrowdCamera::Whole,
                options.warmup,
                options.frames.min(SECOND_SKELETON_FRAMES),
                options.row_seconds,
                aspect,
            )?;
            progress(&format!(
                "{name}, {} members, {}: {} bytes per frame",
                row.members,
                path.name(),
                row.bytes_per_frame
            ));
            rows.push(row);
        }
        Ok::<_, Error>((rows, scene.rig().joint_count()))
    })();
    match rows {
        Ok((rows, joints)) => SecondSkeleton {
            name: name.to_string(),
            joints,
            rows: Ok(rows),
        },
        Err(e) => SecondSkeleton {
            name: name.to_string(),
            joints,
            rows: Err(e.to_string()),
        },
    }
}

fn drawn_cell(r: &CrowdRow) -> String {
    r.drawn
        .iter()
        .map(|d| format!("{d:.0}"))
        .collect::<Vec<_>>()
        .join(" / ")
}

fn crowd_row_md(r: &CrowdRow) -> String {
    let gpu = r
        .gpu_ms
        .map_or("n/a".to_string(), |g| format!("{:.1}", g.median));
    format!(
        "| {} | {} | {} | {} | {:.1} [{:.1}–{:.1}] | {:.1} | {gpu} | {:.1} [{:.1}–{:.1}] | {:.0} [{:.0}–{:.0}] | {:.0} | {} | {:.0} | {} | {:.0} |",
        r.members,
        r.path.name(),
        r.camera.name(),
        r.frames,
        r.frame_ms.median,
        r.frame_ms.q1,
        r.frame_ms.q3,
        if r.frame_ms.median > 0.0 { 1e3 / r.frame_ms.median } else { f64::NAN },
        r.work_ms.median,
        r.work_ms.q1,
        r.work_ms.q3,
        r.write_us.median,
        r.write_us.q1,
        r.write_us.q3,
        r.frame_cpu_us.median,
        r.bytes_per_frame,
        r.bytes_per_member(),
        drawn_cell(r),
        r.culled
    )
}

const CROWD_TABLE_HEAD: &str = "| members | path | camera | frames | frame ms [q1–q3] | fps | GPU ms (timestamps) | CPU work ms (all threads) [q1–q3] | app CPU µs: write_crowd [q1–q3] | app CPU µs: crowd_frame | bytes written | bytes / member | drawn by LOD 0 / 1 / 2 | culled |\n\
|---:|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n";

fn met(ok: bool) -> &'static str {
    if ok {
        "**met**"
    } else {
        "**not met**"
    }
}

impl CrowdReport {
    /// The report as Markdown, ready to paste into BENCHMARKS.md.
    pub fn to_markdown(&self) -> String {
        use std::fmt::Write as _;
        let o = &self.options;
        let mut s = String::new();
        let levels: Vec<String> = self
            .lods
            .iter()
            .map(|(v, t)| format!("{v} vertices / {t} triangles"))
            .collect();
        let _ = writeln!(
            s,
            "device: {}; {}×{}, {}× MSAA, validation off, no ground plane; clip: {} ({} joints) \
             on the mannequin, rigid skinning, {FPS} pictures per clip second; levels of detail \
             on ({}; level 0 from a {:.0}-pixel bounding sphere, level 1 from {:.0}), culling on; up to {} \
             measured frames per row after {} warm-up frames, a row stopping after {:.0} s of \
             measuring once it has {CROWD_MIN_FRAMES} (the frames column says how many), two \
             frames in flight; one renderer, the crowd pass remade per row; {:.0} s in all \
             (crowd rig built in {:.1} s){}",
            self.device,
            o.width,
            o.height,
            o.msaa,
            self.figure,
            self.joints,
            levels.join(", "),
            self.lod_pixels[0],
            self.lod_pixels[1],
            o.frames,
            o.warmup,
            o.row_seconds,
            self.total.as_secs_f64(),
            self.build.as_secs_f64(),
            if cfg!(debug_assertions) {
                " — DEBUG BUILD, figures not representative"
            } else {
                ""
            }
        );
        s += "\nPer frame, medians [first–third quartile]. Camera: `Camera::frame_box` over the \
              box of every member over the row's pictures (`CrowdRig::box_over`), so the whole \
              crowd is in view and culling culls little. CPU work = the process's CPU time, all \
              threads (on lavapipe the GPU's work is this process's threads). App CPU: \
              `write_crowd` = the per-frame CPU path (baked: every member's 32-byte instance; \
              palettes: that plus every member's hierarchy walk and palette write), thread CPU \
              time; `crowd_frame` = the whole call (write, record, submit; the fence wait sleeps \
              and is not counted). Drawn and culled: the GPU culling pass's counts, medians.\n\n";
        s += CROWD_TABLE_HEAD;
        for r in &self.rows {
            let _ = writeln!(s, "{}", crowd_row_md(r));
        }
        if !self.part_rows.is_empty() {
            s +=
                "\nThe same with a camera on part of the crowd (`Camera::frame_box` over a corner \
                  of the box, 30 % of its width and depth), to show the culling:\n\n";
            s += CROWD_TABLE_HEAD;
            for r in &self.part_rows {
                let _ = writeln!(s, "{}", crowd_row_md(r));
            }
        }
        if let Some(sec) = &self.second {
            let _ = writeln!(
                s,
                "\nA second skeleton: {} ({} joints on its mannequin) against {} joints above:\n",
                sec.name, sec.joints, self.joints
            );
            match &sec.rows {
                Ok(rows) => {
                    s += CROWD_TABLE_HEAD;
                    for r in rows {
                        let _ = writeln!(s, "{}", crowd_row_md(r));
                    }
                }
                Err(e) => {
                    let _ = writeln!(s, "not measured: {e}");
                }
            }
        }
        s += "\nThe issue's goals:\n\n";
        // 1. Baked bytes.
        let baked: Vec<&CrowdRow> = self
            .rows
            .iter()
            .filter(|r| r.path == CrowdPath::Baked)
            .collect();
        let bytes_ok = baked
            .iter()
            .all(|r| r.bytes_per_frame <= BAKED_BYTES_BOUND_PER_MEMBER * r.members as u64);
        let per_member: Vec<String> = baked
            .iter()
            .map(|r| {
                format!(
                    "{}: {} B ({:.0} B/member)",
                    r.members,
                    r.bytes_per_frame,
                    r.bytes_per_member()
                )
            })
            .collect();
        let _ = writeln!(
            s,
            "- baked bytes per frame ≤ 64 × N: {} — {} (bound 64 B/member)",
            met(bytes_ok),
            per_member.join(", ")
        );
        let pal_per_member = self
            .rows
            .iter()
            .find(|r| r.path == CrowdPath::Palettes)
            .map(|r| r.bytes_per_member());
        let second_baked = self.second.as_ref().and_then(|sec| {
            let rows = sec.rows.as_ref().ok()?;
            let b = rows.iter().find(|r| r.path == CrowdPath::Baked)?;
            let p = rows.iter().find(|r| r.path == CrowdPath::Palettes);
            Some((
                sec.joints,
                b.bytes_per_member(),
                p.map(|p| p.bytes_per_member()),
            ))
        });
        let first_baked = baked.first().map(|r| r.bytes_per_member());
        match (first_baked, second_baked) {
            (Some(a), Some((j2, b, p2))) => {
                let _ = writeln!(
                    s,
                    "- baked bytes independent of the joint count: {} — {a:.0} B/member with {} \
                     joints, {b:.0} B/member with {j2} (palettes: {} and {} B/member)",
                    met((a - b).abs() < 0.5),
                    self.joints,
                    pal_per_member.map_or("n/a".into(), |p| format!("{p:.0}")),
                    p2.map_or("n/a".into(), |p| format!("{p:.0}")),
                );
            }
            (Some(a), None) => {
                let _ = writeln!(
                    s,
                    "- baked bytes independent of the joint count: {a:.0} B/member with {} joints \
                     (the instance is {} bytes whatever the skeleton; palettes: 32 + joints × 64 = \
                     {} B/member); no second skeleton measured",
                    self.joints,
                    INSTANCE_BYTES,
                    pal_per_member.map_or("n/a".into(), |p| format!("{p:.0}")),
                );
            }
            _ => {}
        }
        // 2. CPU time at the largest N.
        if let Some(r) = baked.iter().max_by_key(|r| r.members) {
            let note = if r.members == 10_000 {
                String::new()
            } else {
                format!(" (measured at N = {}, not 10,000)", r.members)
            };
            let _ = writeln!(
                s,
                "- baked CPU time per frame at N = 10,000 ≤ 1 ms{note}: the app's per-frame CPU \
                 path (`write_crowd`) {} — {:.0} µs ({:.2}× the bound); the whole `crowd_frame` \
                 call {:.0} µs ({}); CPU work of the whole process, lavapipe's rasterizing \
                 included, {:.1} ms ({})",
                met(r.write_us.median <= BAKED_CPU_BOUND_US),
                r.write_us.median,
                r.write_us.median / BAKED_CPU_BOUND_US,
                r.frame_cpu_us.median,
                met(r.frame_cpu_us.median <= BAKED_CPU_BOUND_US),
                r.work_ms.median,
                met(r.work_ms.median * 1e3 <= BAKED_CPU_BOUND_US),
            );
        }
        // 3. 30 fps.
        for b in &self.bisections {
            let probes: Vec<String> = b
                .probes
                .iter()
                .map(|p| format!("{} → {:.1} ms ({} frames)", p.members, p.frame_ms, p.frames))
                .collect();
            let answer = match (b.largest_ok, b.smallest_slow) {
                (Some(ok), Some(slow)) => {
                    format!("largest N measured at ≤ 33.3 ms per frame: **{ok}** (N = {slow} was slower)")
                }
                (Some(ok), None) => {
                    format!("every N measured kept 30 fps: **≥ {ok}** (not searched beyond)")
                }
                (None, Some(slow)) => format!("**none**: even N = {slow} took over 33.3 ms"),
                (None, None) => "nothing measured".to_string(),
            };
            let _ = writeln!(
                s,
                "- largest N at 30 fps, {} path, whole crowd in view: {answer}; bisection probes \
                 (medians): {}",
                b.path.name(),
                if probes.is_empty() {
                    "none".to_string()
                } else {
                    probes.join(", ")
                }
            );
        }
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn counts_take_k_and_m() {
        let count = |s: &str| s.parse::<VertexCount>().map(|c| c.0);
        assert_eq!(count("10k"), Ok(10_000));
        assert_eq!(count("1M"), Ok(1_000_000));
        assert_eq!(count("2500"), Ok(2_500));
        assert_eq!(count("1.5k"), Ok(1_500));
        assert!(count("ten").is_err());
        assert!(count("5m").is_err());
    }

    /// `bench --crowd 1,2 --frames 3` on a small picture: every row measured, the baked path's
    /// 32 bytes a member, the goals stated.
    #[test]
    fn crowd_bench_runs_small() {
        let text = crate::anim::demo::walk_bvh(1);
        let parsed = crate::anim::bvh::parse(text.as_bytes(), "demo walk").expect("parses");
        let clip = Clip::new(parsed, crate::anim::TranslationMode::Auto);
        let options = CrowdBenchOptions {
            width: 64,
            height: 48,
            msaa: 1,
            counts: vec![2, 1],
            frames: 3,
            part: true,
            bisect: true,
            ..CrowdBenchOptions::default()
        };
        let report = run_crowd(clip, "demo walk", None, &options, |_| {}).expect("runs");
        assert_eq!(report.rows.len(), 4);
        assert_eq!(report.part_rows.len(), 2);
        for r in &report.rows {
            let per_member = match r.path {
                CrowdPath::Baked => INSTANCE_BYTES,
                CrowdPath::Palettes => INSTANCE_BYTES + report.joints as u64 * 64,
            };
            assert_eq!(r.bytes_per_frame, per_member * r.members as u64, "{r:?}");
            assert!(r.frames >= CROWD_MIN_FRAMES);
        }
        let md = report.to_markdown();
        assert!(
            md.contains("baked bytes per frame ≤ 64 × N: **met**"),
            "{md}"
        );
        assert!(md.contains("largest N at 30 fps, baked path"), "{md}");
    }

    #[test]
    fn summary_takes_quartiles() {
        let s = Summary::of(&[4.0, 1.0, 3.0, 2.0, 5.0]).expect("non-empty");
        assert_eq!((s.median, s.q1, s.q3, s.samples), (3.0, 2.0, 4.0, 5));
        assert!(Summary::of(&[]).is_none());
    }
}
