//! A whole clip, drawn and written: the harness behind `vkskin render --all -o walk.gif`, for
//! any program that wants a rig's clip as a GIF or a PNG folder.
//!
//! Two pieces, both with no command line in them:
//!
//! - [`cameras`]: the camera of every picture, by one rule (a fixed camera over the whole
//!   path, one pose framed, or a camera that follows a travelling figure, smoothly);
//! - [`draw_clip`]: the render loop. Per picture only the palette is computed and written
//!   ([`Renderer::submit_frame`], two frames in flight); the pictures go to a
//!   [`ClipWriter`] on another thread, so GIF quantisation (the slowest step) overlaps
//!   rendering; the writer's first failure (a full disk) stops the loop at once.

use std::sync::mpsc;

use glam::{Mat4, Vec3};
use image::RgbaImage;

use super::camera::Camera;
use super::frame::FrameStats;
use super::renderer::Renderer;
use crate::anim::Wrap;
use crate::mesh::blend::BlendMode;
use crate::output::{ClipWriter, OutputError};
use crate::rig::{ClipBounds, Rig, UP};

/// How the camera frames the pictures ([`cameras`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct CameraRule {
    /// The figure's whole path over the clip, the same camera for every picture
    /// (`--fixed-camera`).
    pub fixed: bool,
    /// Follow the figure even if it does not travel (`--follow`).
    pub follow: bool,
}

/// The camera of every picture at `times` (seconds) of `rig` skinned in `mode`, by one rule:
///
/// - `rule.fixed`: the figure's whole path over the clip, the same for every picture;
/// - one picture (`clip` false): the figure in that pose — a walk's figure fills the picture,
///   rather than the 1% of it that its whole path left; with `rule.follow`, the follow framing;
/// - a clip whose figure travels further than it is tall ([`travels`]), or `rule.follow`: the
///   camera follows the figure over the ground, at the size of the largest figure box and the
///   clip's height, its centre averaged over `smoothing` pictures either side (about half a
///   second of the clip reads well) so it glides instead of jittering with every step;
/// - any other clip: the whole path, fixed.
///
/// Every box framed is the skinned box in `mode` ([`Rig::figure_box`]): it holds every vertex
/// as `mode` skins it (a dual quaternion knee bulges where a linear one does not), so no hand
/// or foot leaves the picture. `frame`: the one picture is this frame, not a time (no
/// blending). Returns one camera per time (one camera for one picture).
#[allow(clippy::too_many_arguments)]
pub fn cameras(
    rig: &Rig,
    mode: BlendMode,
    times: &[f64],
    frame: Option<usize>,
    clip: bool,
    rule: CameraRule,
    smoothing: usize,
    aspect: f32,
) -> Vec<Camera> {
    let modes = [mode];
    let bounds = rig.bounds(&modes);
    let whole = Camera::frame_box(bounds.min, bounds.max, UP, aspect);
    let mut palette = Vec::new();
    let pose_at = |i: usize, palette: &mut Vec<Mat4>| match frame {
        Some(f) => rig.palette_at_frame(f, palette),
        None => rig.palette_at_time(times[i], Wrap::Clamp, palette),
    };
    if rule.fixed {
        return vec![whole; times.len().max(1)];
    }
    if !clip && !rule.follow {
        pose_at(0, &mut palette);
        let (a, b) = rig
            .figure_box(&palette, &modes)
            .unwrap_or((bounds.min, bounds.max));
        return vec![Camera::frame_box(a, b, UP, aspect)];
    }
    if !(rule.follow || travels(&bounds)) {
        return vec![whole; times.len().max(1)];
    }
    // Follow: the follow box at every picture, then its centre averaged over a window.
    let boxes: Vec<(Vec3, Vec3)> = (0..times.len())
        .map(|i| {
            pose_at(i, &mut palette);
            rig.follow_box(&palette, &modes, &bounds)
        })
        .collect();
    let half = smoothing.min(boxes.len());
    let centres: Vec<Vec3> = boxes.iter().map(|(a, b)| (*a + *b) * 0.5).collect();
    let half_size = bounds.figure_size * 0.5;
    (0..boxes.len())
        .map(|i| {
            let window = &centres[i.saturating_sub(half)..(i + half + 1).min(centres.len())];
            let centre = window.iter().copied().sum::<Vec3>() / window.len() as f32;
            Camera::frame_box(centre - half_size, centre + half_size, UP, aspect)
        })
        .collect()
}

/// Whether the figure travels further over the ground (its path's horizontal extent beyond
/// its own) than it is tall: then a fixed camera would show it small, and a clip follows it.
pub fn travels(bounds: &ClipBounds) -> bool {
    let travel = (bounds.max - bounds.min) - bounds.figure_size;
    travel.x.max(travel.z) > bounds.figure_size.y
}

/// What [`draw_clip`] can fail with: the GPU, the writer, or the caller's own `on_frame`.
#[derive(Debug, thiserror::Error)]
pub enum ClipError<E: std::fmt::Display> {
    /// The GPU half failed.
    #[error(transparent)]
    Gpu(#[from] super::Error),
    /// The picture writer failed.
    #[error(transparent)]
    Output(#[from] OutputError),
    /// The caller's `on_frame` returned this error.
    #[error("{0}")]
    Caller(E),
    /// The thread writing the pictures panicked.
    #[error("the picture writer panicked")]
    WriterPanicked,
}

/// Draws `rig` at every time of `times` with `cameras[i]` (one per time, or one for all) into
/// `writer`, two frames in flight, and returns the pictures written. `on_frame` sees every
/// finished frame's stats (progress, `--stats`); an error from it stops the loop. The mesh (and
/// for a blended mode its blended vertices) must be uploaded. The writer is finished here, and
/// its first failure (a full disk) stops the drawing; the error returned is the GPU's if the
/// GPU failed, else the writer's, else the caller's.
pub fn draw_clip<E: std::fmt::Display>(
    renderer: &mut Renderer,
    rig: &Rig,
    times: &[f64],
    cameras: &[Camera],
    writer: ClipWriter,
    on_frame: impl FnMut(&FrameStats) -> Result<(), E>,
) -> Result<usize, ClipError<E>> {
    if cameras.is_empty() || (cameras.len() != 1 && cameras.len() != times.len()) {
        return Err(ClipError::Gpu(super::Error::Usage(format!(
            "draw_clip: {} cameras for {} pictures (give one, or one per picture)",
            cameras.len(),
            times.len()
        ))));
    }
    let camera_of = |i: usize| &cameras[i.min(cameras.len() - 1)];
    let mut joints = Vec::new();
    draw_frames(renderer, times.len(), writer, on_frame, |renderer, i| {
        // per picture, only the joint matrices are computed (and written by submit_frame).
        rig.palette_at_time(times[i], Wrap::Clamp, &mut joints);
        renderer.submit_frame(&joints, camera_of(i), true)
    })
}

/// The render loop of [`draw_clip`] for any frames: `submit(renderer, i)` submits picture `i`
/// (of `count`) with read-back ([`Renderer::submit_frame`], [`Renderer::crowd_frame`]) and
/// returns the frame it collected; the pictures go to `writer` on another thread, in order.
pub fn draw_frames<E: std::fmt::Display>(
    renderer: &mut Renderer,
    count: usize,
    mut writer: ClipWriter,
    mut on_frame: impl FnMut(&FrameStats) -> Result<(), E>,
    mut submit: impl FnMut(&mut Renderer, usize) -> super::Result<Option<super::FinishedFrame>>,
) -> Result<usize, ClipError<E>> {
    // The encoder thread: GIF quantisation is the slowest step, so it runs beside rendering.
    let (send, receive) = mpsc::sync_channel::<RgbaImage>(4);
    let encoder = std::thread::spawn(move || -> Result<usize, OutputError> {
        for image in receive {
            writer.push(image)?;
        }
        writer.finish()
    });
    let mut stopped: Option<ClipError<E>> = None;
    let mut deliver = |f: super::FinishedFrame, stopped: &mut Option<ClipError<E>>| {
        if let Err(e) = on_frame(&f.stats) {
            stopped.get_or_insert(ClipError::Caller(e));
        }
        if let Some(image) = f.image {
            // The encoder thread hangs up only when its writer failed: its error is the one
            // reported, below.
            if send.send(image).is_err() {
                stopped.get_or_insert(ClipError::WriterPanicked);
            }
        }
        stopped.is_none()
    };
    let mut drawn: Result<(), super::Error> = Ok(());
    for i in 0..count {
        match submit(renderer, i) {
            Ok(Some(done)) => {
                // The writer's first failure stops the render at once.
                if !deliver(done, &mut stopped) {
                    break;
                }
            }
            Ok(None) => {}
            Err(e) => {
                drawn = Err(e);
                break;
            }
        }
    }
    // The frames still in flight are collected in any case (the GPU is done with them before
    // teardown), and delivered only while the writer still takes pictures.
    match renderer.finish() {
        Ok(frames) => {
            for done in frames {
                if stopped.is_none() {
                    deliver(done, &mut stopped);
                }
            }
        }
        Err(e) => {
            if drawn.is_ok() {
                drawn = Err(e);
            }
        }
    }
    drop(send);
    let written = encoder.join().map_err(|_| ClipError::WriterPanicked);
    drawn?;
    // A failed writer explains a hang-up: its error comes before the hang-up's.
    let written = written??;
    match stopped {
        Some(ClipError::WriterPanicked) => Err(ClipError::WriterPanicked),
        Some(e) => Err(e),
        None => Ok(written),
    }
}
