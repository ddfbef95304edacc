//! [`run_crowd`]: every count on every path and camera, the bisection for the most members
//! that keep 30 frames per second, and the crowd on a second skeleton.
//!
//! Read next: `crowd_markdown.rs`.

use std::time::Instant;

use super::crowd::{
    Bisection, CrowdBenchOptions, CrowdCamera, CrowdReport, CrowdRow, Probe, SecondSkeleton,
    BISECT_FRAMES, BISECT_PROBES, FRAME_MS_30FPS, SECOND_SKELETON_FRAMES, SECOND_SKELETON_MEMBERS,
};
use super::crowd_measure::{crowd_error, crowd_scene, measure_crowd, set_members};
use super::options::{Error, Result};
use super::path_run::bench_renderer;
use crate::anim::Clip;
use crate::crowd::CrowdRig;
use crate::gpu::crowd::{CrowdPath, DEFAULT_LOD_PIXELS};
use crate::gpu::{Renderer, Skinning};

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
        options.shadows,
    )?;
    if let Some(size) = options.shadow_map.filter(|_| options.shadows) {
        if let Err(e) = renderer.set_shadow_map_size(size) {
            renderer.destroy();
            return Err(e.into());
        }
    }
    let device = renderer.device_info().name.clone();
    let shadow_map = renderer.shadow_map_size();
    let shadows_off = renderer.shadows_off_reason().map(str::to_string);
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
        shadow_map,
        shadows_off,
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
