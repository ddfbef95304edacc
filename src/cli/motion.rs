//! `vkskin render ... --motion-vectors -o DIR/`: beside each `DIR/frame_NNNN.png`, its motion
//! picture `DIR/motion_NNNN.png` (`vkskin::output::motion`: direction as hue, brightness the
//! square root of the speed, full at 8 pixels per picture; zero motion black). The velocities
//! are read back from the renderer's second colour target (`vkskin::gpu::motion`, RG16F) with
//! each picture.
//!
//! Both kinds of PNG go into the sequence's staging folder, each written atomically, and move
//! into place together when the sequence is complete (`output::Staging::commit`). Only a PNG
//! sequence has somewhere to put them: with a .png or .gif the flag is one line and exit 2, as
//! it is with `--skinning cpu` (the previous pose is skinned on the GPU) and `--crowd`.
//! Picture 1 has no picture before it: its motion picture is black.

use vkskin::anim::Wrap;
use vkskin::gpu::camera::Camera;
use vkskin::gpu::{FinishedFrame, Renderer, Skinning};
use vkskin::output::motion::{motion_name, FULL_BRIGHTNESS_PIXELS};
use vkskin::output::{self, ClipWriter, OutputPath};
use vkskin::rig::Rig;

use super::render::Job;

/// Refuses `--motion-vectors` where there is nothing to write it beside, or no GPU pose.
pub(super) fn check(job: &Job, target: &OutputPath) -> Result<(), super::Error> {
    if !job.motion_vectors {
        return Ok(());
    }
    if !matches!(target, OutputPath::Folder(_)) {
        return Err(format!(
            "{}: --motion-vectors writes motion_NNNN.png beside each frame_NNNN.png of a PNG \
             sequence: name a folder (ending in /) and draw a clip (--all, --frames, --from)",
            vkskin::input::shown_path(&job.output)
        )
        .into());
    }
    if !matches!(job.skinning, Skinning::Gpu | Skinning::Compute) {
        return Err(
            "--motion-vectors: the previous pose is skinned on the GPU; leave out --skinning cpu"
                .into(),
        );
    }
    Ok(())
}

/// Draws every picture with two frames in flight and writes each frame and its motion picture
/// as it comes back; returns the pictures written.
pub(super) fn draw(
    job: &Job,
    rig: &Rig,
    renderer: &mut Renderer,
    times: &[f64],
    target: &OutputPath,
    cameras: &[Camera],
) -> Result<usize, super::Error> {
    let OutputPath::Folder(dir) = target else {
        return Err("--motion-vectors needs a folder".into());
    };
    if cameras.is_empty() {
        return Err("no camera to draw with".into());
    }
    let mut writer = ClipWriter::create(target, job.fps, job.looping)?;
    let progress = super::render::progress_bar(times.len(), job.quiet);
    let first = renderer.stats().frames_submitted;
    let stats = job.stats;
    let deliver = |f: FinishedFrame, writer: &mut ClipWriter| -> Result<(), super::Error> {
        // Frame n (from 1) of this sequence, named as ClipWriter names its frame.
        let n = (f.stats.frame - first) as usize + 1;
        if let Some(motion) = &f.motion {
            let picture = motion.to_image(FULL_BRIGHTNESS_PIXELS);
            output::save_png(&dir.join(motion_name(n)), &picture)?;
        }
        if let Some(image) = f.image {
            writer.push(image)?;
        }
        progress.inc(1);
        if stats {
            let s = f.stats;
            let fastest = f.motion.as_ref().map_or(0.0, |m| m.max_speed());
            progress.suspend(|| {
                outln!(
                    "picture {}: {} bytes written, {} draw call(s), GPU {}, fastest pixel \
                     {fastest:.2} px",
                    s.frame,
                    s.bytes_written,
                    s.draw_calls,
                    s.gpu_ms
                        .map_or("n/a".to_string(), |ms| format!("{ms:.3} ms"))
                )
            })?;
        }
        Ok(())
    };
    let mut joints = Vec::new();
    for (i, &t) in times.iter().enumerate() {
        rig.palette_at_time(t, Wrap::Clamp, &mut joints);
        let camera = &cameras[i.min(cameras.len() - 1)];
        if let Some(f) = renderer.submit_frame(&joints, camera, true)? {
            deliver(f, &mut writer)?;
        }
    }
    for f in renderer.finish()? {
        deliver(f, &mut writer)?;
    }
    progress.finish_and_clear();
    Ok(writer.finish()?)
}
