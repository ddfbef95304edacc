//! One renderer being measured: made (validation off unless asked for), its mesh uploaded and its first
//! frame drawn (each step timed), then frames posed and submitted with two in flight, each
//! interval's frame, GPU, CPU-work, pose and submit times recorded.
//!
//! Read next: `clocks.rs`, the CPU clocks it reads.

use std::time::{Duration, Instant};

use super::clocks::{process_cpu_time, thread_cpu_time};
use super::options::{Error, Options, Result};
use super::paths::Path;
use super::results::{FirstFrame, PathResult, Summary};
use super::scene::{time_of, Scene};
use crate::gpu::{self, Camera, Renderer, RendererOptions, Skinning};
use crate::mesh::blend::BlendMode;

/// A renderer for measuring: validation off (it would measure the layer, not the renderer),
/// clay, the automatic normal path.
pub(super) fn bench_renderer(
    device: &Option<String>,
    width: u32,
    height: u32,
    msaa: u32,
    skinning: Skinning,
    shadows: bool,
) -> Result<Renderer> {
    Ok(Renderer::new(&renderer_options(
        device, width, height, msaa, skinning, shadows,
    ))?)
}

fn renderer_options(
    device: &Option<String>,
    width: u32,
    height: u32,
    msaa: u32,
    skinning: Skinning,
    shadows: bool,
) -> RendererOptions {
    RendererOptions {
        device: device.clone(),
        validation: false,
        width,
        height,
        msaa,
        normals: None,
        color: gpu::ColorMode::Clay,
        skinning,
        timestamps: true,
        shadows,
    }
}

/// The renderer of one path of `options`: [`bench_renderer`] with the path's normals (`None`:
/// the device's choice), and the validation layer when [`Options::validation`] asks for it.
fn path_renderer(
    options: &Options,
    skinning: Skinning,
    normals: Option<gpu::NormalMode>,
    shadows: bool,
) -> Result<Renderer> {
    let (w, h) = (options.width, options.height);
    Ok(Renderer::new(&RendererOptions {
        normals,
        validation: options.validation,
        ..renderer_options(&options.device, w, h, options.msaa, skinning, shadows)
    })?)
}

/// One renderer being measured, with what it has recorded so far.
pub(super) struct PathRun {
    pub(super) path: Path,
    /// Drawn with the key light's shadow map.
    pub(super) shadows: bool,
    pub(super) renderer: Renderer,
    pub(super) first: FirstFrame,
    /// Pictures submitted, for the clip time.
    picture: u64,
    pub(super) bytes: Option<u64>,
    pub(super) frame_ms: Vec<f64>,
    pub(super) work_ms: Vec<f64>,
    pub(super) gpu_ms: Vec<f64>,
    pub(super) pose_us: Vec<f64>,
    pub(super) submit_cpu_us: Vec<f64>,
}

impl PathRun {
    /// Creates the renderer, uploads, and draws the first frame, timing each step. `twin`:
    /// the shadowed twin of `--shadow-cost` (shadows on, the picture and the map: 2 passes);
    /// otherwise shadows and passes as `options` asks.
    pub(super) fn start(
        scene: &Scene,
        options: &Options,
        path: Path,
        twin: bool,
    ) -> Result<PathRun> {
        let (shadows, passes) = match (twin, options.shadow_cost) {
            (true, _) => (true, 2),
            (false, true) => (false, 1),
            (false, false) => (options.shadows, options.passes),
        };
        let t = Instant::now();
        let renderer = path_renderer(options, path.skinning(), path.normals(), shadows)?;
        let create = t.elapsed();
        let mut renderer = renderer;
        renderer.set_passes(passes);
        if let Err(e) = renderer.set_shadow_raster(path.shadow_raster()) {
            renderer.destroy();
            return Err(e.into());
        }
        // --shadow-map N: the map at that side instead of the one fitted to the picture (a
        // one-time remake before the first frame; nothing to do without shadows).
        if let Some(size) = options.shadow_map.filter(|_| shadows) {
            if let Err(e) = renderer.set_shadow_map_size(size) {
                renderer.destroy();
                return Err(e.into());
            }
        }
        let mut run = PathRun {
            path,
            shadows,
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

    pub(super) fn first_frame(&mut self, scene: &Scene, options: &Options) -> Result<()> {
        let vertices = match self.path.skinning() {
            Skinning::Static => &scene.world_vertices,
            Skinning::Gpu | Skinning::Cpu | Skinning::Compute => scene.vertices(),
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
        // With --shadows on, the map is fitted to the clip's box (there is no ground here).
        self.renderer
            .set_shadow_casters(scene.bounds.0, scene.bounds.1);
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
    pub(super) fn measure(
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

    pub(super) fn result(&self) -> Result<PathResult> {
        let empty = || Error::NothingMeasured { what: "frame" };
        Ok(PathResult {
            path: self.path,
            shadows: self.shadows,
            first: self.first,
            bytes_per_frame: self.bytes.unwrap_or(0),
            frame_ms: Summary::of(&self.frame_ms).ok_or_else(empty)?,
            work_ms: Summary::of(&self.work_ms).ok_or_else(empty)?,
            gpu_ms: Summary::of(&self.gpu_ms),
            pose_us: Summary::of(&self.pose_us).ok_or_else(empty)?,
            submit_cpu_us: Summary::of(&self.submit_cpu_us).ok_or_else(empty)?,
            skin_cache_bytes: self.renderer.pass().skin_cache_bytes(),
        })
    }
}
