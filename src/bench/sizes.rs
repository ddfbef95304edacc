//! [`run`]: every size of the options, and at each size every path, in rounds that take
//! turns so that a slow patch of a shared machine falls on all of them.
//!
//! Read next: `path_run.rs`, one path's renderer being measured.

use std::time::Instant;

use super::options::{Error, Options, Result};
use super::path_run::PathRun;
use super::paths::Path;
use super::results::{Report, SizeResult};
use super::scene::Scene;
use super::step::animation_step;
use crate::anim::Clip;
use crate::mesh::blend::BlendMode;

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
    // What the renderers were really made with, for the report's first line.
    let (mut validation, mut shadow_map, mut shadows_off) = (false, None, None);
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
            // With --shadow-cost it is a shadowed twin, so that the first line can say the
            // twins' map.
            let run = PathRun::start(&scene, &options, Path::Gpu, options.shadow_cost)?;
            device = run.renderer.device_info().name.clone();
            validation = run.renderer.validation_active();
            shadow_map = run.renderer.shadow_map_size();
            shadows_off = run.renderer.shadows_off_reason().map(str::to_string);
            cold = Some(run.first);
            run.renderer.destroy();
            // A twin that cannot draw the map would measure the picture twice, not a shadow.
            if options.shadow_cost && shadow_map.is_none() {
                let why = shadows_off
                    .clone()
                    .unwrap_or_else(|| "no shadow map".into());
                return Err(Error::NoShadows { why });
            }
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
        validation,
        shadow_map,
        shadows_off,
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
            .filter(|p| p.blend() == BlendMode::Rigid || options.blends.contains(&p.blend()))
            // The compute rasterizer only differs from `compute` when there is a map to draw.
            .filter(|p| *p != Path::ComputeRaster || options.draws_shadows());
        // --shadow-cost: each path's shadowed twin right after it, so that the two take
        // their turns side by side.
        let twins: &[bool] = if options.shadow_cost {
            &[false, true]
        } else {
            &[false]
        };
        for path in paths {
            for &twin in twins {
                let run = PathRun::start(scene, options, path, twin)?;
                progress(&format!(
                    "{target} vertices: {}{}: first frame after {:.0} ms",
                    path.name(),
                    if twin { ", shadows" } else { "" },
                    run.first.total().as_secs_f64() * 1e3
                ));
                runs.push(run);
            }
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
    let (shadowed, paths) = result?
        .into_iter()
        .partition(|p| p.shadows && options.shadow_cost);
    progress(&format!(
        "{target} vertices: timing the animation step alone"
    ));
    let step = animation_step(scene, options)?;
    Ok(SizeResult {
        target,
        vertices: scene.vertices().len(),
        triangles: scene.triangles(),
        build: scene.build,
        paths,
        shadowed,
        step,
    })
}
