//! One crowd row: the crowd made at a count, framed by a camera, posed and drawn frame after
//! frame until it has enough of them, each frame's times and bytes recorded.
//!
//! Read next: `crowd_run.rs`.

use std::time::{Duration, Instant};

use glam::Vec3;

use super::clocks::{process_cpu_time, thread_cpu_time};
use super::crowd::{CrowdCamera, CrowdRow, CROWD_MIN_FRAMES};
use super::options::{Error, Result};
use super::results::Summary;
use super::scene::time_of;
use crate::anim::Clip;
use crate::crowd::{Crowd, CrowdRig};
use crate::gpu::crowd::{upload_crowd, write_crowd, CrowdPath, CrowdScratch};
use crate::gpu::{Camera, Renderer};
use crate::mesh::blend::BlendMode;
use crate::rig::{Rig, RigOptions, UP};

pub(super) fn crowd_error(e: impl std::fmt::Display) -> Error {
    Error::Crowd(e.to_string())
}

/// A crowd of `n` on `scene`'s rig and clips (the same seed for every n).
pub(super) fn set_members(scene: &mut CrowdRig, n: usize) -> Result<()> {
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
pub(super) fn crowd_scene(clip: Clip, name: &str, n: usize) -> Result<CrowdRig> {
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

/// The camera of a row that draws pictures `0..pictures`, and the box of every member over
/// them.
fn crowd_camera(
    scene: &CrowdRig,
    which: CrowdCamera,
    pictures: usize,
    aspect: f32,
) -> (Camera, (Vec3, Vec3)) {
    let times: Vec<f64> = (0..=pictures as u64).map(time_of).collect();
    let (lo, hi) = scene.box_over(&times);
    let camera = match which {
        CrowdCamera::Whole => Camera::frame_box(lo, hi, UP, aspect),
        CrowdCamera::Part => {
            let part = lo + (hi - lo) * 0.3;
            Camera::frame_box(lo, Vec3::new(part.x, hi.y, part.z), UP, aspect)
        }
    };
    (camera, (lo, hi))
}

/// Uploads `scene` on `path` and measures up to `frames` frames after `warmup` (stopping after
/// `row_seconds` of measuring once [`CROWD_MIN_FRAMES`] are in), LOD and culling on.
#[allow(clippy::too_many_arguments)]
pub(super) fn measure_crowd(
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
    let light_bytes = renderer.shadow_map_size().map_or(0, |_| {
        std::mem::size_of::<crate::gpu::shadow::ShadowLight>() as u64
    });
    // Levels of detail at their defaults (DEFAULT_LOD_PIXELS), culling on.
    match renderer.crowd_mut() {
        Some(pass) => pass.culling = true,
        None => return Err(Error::Crowd("set_crowd made no crowd pass".into())),
    }
    let (camera, (lo, hi)) = crowd_camera(scene, which, warmup + frames, aspect);
    // With shadows, the map holds every member over the row's pictures (a member outside a
    // corner camera's view still casts its shadow into it), as `vkskin render --crowd` fits it.
    renderer.set_shadow_casters(lo, hi);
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
        // The members' bytes: with shadows the frame also writes the light's block, which is
        // the same whatever the crowd (the first line says the map is on), and would make the
        // bytes per member of a small crowd look like more than its instances.
        bytes_per_frame: bytes.unwrap_or(0).saturating_sub(light_bytes),
        drawn: [median(&drawn[0]), median(&drawn[1]), median(&drawn[2])],
        culled: median(&culled),
    })
}
