//! `vkskin render FILE.bvh [MORE.bvh ...] --crowd N -o out.png|out.gif|DIR/`: a crowd of N
//! characters drawn offscreen. The flags map to [`vkskin::crowd::CrowdRig`] and
//! [`vkskin::gpu::crowd`]; per picture only the members' 32-byte instances are written (on the
//! baked path), culled and drawn on the GPU.

use std::time::Instant;

use vkskin::crowd::{CrowdOptions, CrowdRig};
use vkskin::gpu::camera::{Camera, Ground};
use vkskin::gpu::clip;
use vkskin::gpu::crowd::{upload_crowd, write_crowd, CrowdPath, CrowdScratch};
use vkskin::gpu::{FrameStats, Renderer, Skinning};
use vkskin::mesh::blend::BlendMode;
use vkskin::options::Size;
use vkskin::output::{self, ClipWriter, OutputPath};
use vkskin::rig::UP;

use super::bind::load_rig;
use super::render::{output_kind, picture_times, Args, CrowdArgs, Job, Pictures};

/// The crowd made from the flags: the rig, the clips, the layout, the baking.
pub fn scene(
    args: &super::bind::RigArgs,
    more: &[std::path::PathBuf],
    crowd: &CrowdArgs,
    blend: vkskin::options::BlendChoice,
) -> Result<CrowdRig, super::Error> {
    let count = crowd.crowd.unwrap_or(1);
    // What needs no file first: a bad --crowd is reported before a slow load.
    if count == 0 || count > vkskin::crowd::MAX_MEMBERS {
        return Err(vkskin::crowd::CrowdError::Count(count).into());
    }
    let rig = load_rig(args)?;
    // Every member may show any frame of any clip: a frame whose values overflow (a rotation
    // of 3e38) is one line naming its file, frame and joint, before any bake or device work,
    // as in `render` and `view` without a crowd.
    rig.check_every_frame()?;
    let mut clips = Vec::with_capacity(more.len());
    for path in more {
        let name = vkskin::input::shown_path(path);
        let clip = super::load_clip(path, args.translation)?;
        clip.check_every_frame()
            .map_err(|e| format!("{name}: {e}"))?;
        clips.push((name, clip));
    }
    let mode = super::blend_mode(blend, &rig);
    let options = CrowdOptions {
        count,
        spread: crowd.spread,
        seed: crowd.seed.unwrap_or(1),
    };
    CrowdRig::new(
        rig,
        clips,
        &args.options(),
        &options,
        !crowd.no_lod,
        mode,
        crowd.crowd_path,
    )
    // Kept as the error it is (not flattened to its text), so that `hint` finds the
    // `CrowdError` in it and names the flags.
    .map_err(|e| -> super::Error { e })
}

pub fn render(args: Args) -> Result<(), super::Error> {
    let job = args.job();
    let target = output_kind(&job)?;
    if job.skinning != Skinning::Gpu {
        return Err(format!(
            "--crowd skins in its own vertex shader: leave out --skinning {}",
            match job.skinning {
                Skinning::Cpu => "cpu",
                _ => "compute",
            }
        )
        .into());
    }
    if job.follow {
        return Err("--follow: a crowd's camera is fixed, framing everybody; leave it out".into());
    }
    let started = Instant::now();
    let scene = scene(&args.rig, &args.more, &args.crowd, args.blend)?;
    // Times (`--all`, and the range `--time` and `--from` may take) span the longest clip,
    // named in messages as such; frames (`--frame`, `--frames`) are FILE's, at its frame rate.
    let clips = scene.clips();
    let by_time = !matches!(job.pictures, Pictures::Frame(_) | Pictures::Frames(..));
    let clip = if by_time { scene.longest_clip() } else { 0 };
    let job = Job {
        file: if clip == 0 {
            scene.names[0].clone()
        } else {
            format!("{} (the longest clip)", scene.names[clip])
        },
        ..job
    };
    let times = picture_times(&job, clips[clip])?;
    let is_clip = job.pictures.is_clip();
    let Size { width, height } = job.size.unwrap_or(if is_clip {
        Size::new(640, 360)
    } else {
        Size::new(1280, 720)
    });
    // one fixed camera over everybody's whole path, and the ground under it.
    let (lo, hi) = scene.box_over(&times);
    let camera = Camera::frame_box(lo, hi, UP, width as f32 / height as f32);
    let ground = job.ground.then(|| Ground::under_box(lo, hi, UP));

    // A PNG sequence is written into a staging folder and moved into place only below, once
    // complete and accepted: an older sequence stays whole until then (see `Staging`). Begun
    // before the renderer: a folder that cannot be made is one line before any GPU work, and
    // an error here drops no renderer undestroyed.
    let staging = output::Staging::begin(&target)?;
    let mut renderer = Renderer::new(&job.gpu.options(width, height, Skinning::Gpu))?;
    if (job.gpu.verbose || job.stats) && !job.quiet {
        eprintln!(
            "vkskin: {}",
            super::render::device_line(renderer.device_info())
        );
    }
    super::render::shadows_note(&renderer, job.quiet);
    // The shadow map holds everybody's whole path (and its shadow on the ground).
    renderer.set_shadow_casters(lo, hi);
    let result = draw(
        &job,
        &args.crowd,
        &scene,
        &mut renderer,
        &times,
        staging.target(),
        &camera,
        ground,
    );
    let messages = renderer.validation_messages();
    let validated = renderer.validation_active();
    renderer.destroy();
    let count = result?;
    let seen = messages.load(std::sync::atomic::Ordering::SeqCst);
    if validated && seen > 0 {
        return Err(
            format!("the validation layer reported {seen} problem(s); see the log above").into(),
        );
    }
    // Only now, the new sequence complete and accepted, do its frames move into place and an
    // older one's tail go.
    let removed = staging.commit(count)?;
    let levels: Vec<String> = scene
        .levels
        .iter()
        .map(|r| (r.indices().len() / 3).to_string())
        .collect();
    outln!(
        "wrote {} ({count} picture{}, {width}x{height}, {} character{}, {} triangles each{}, {} \
         path, in {:.2} s{})",
        vkskin::input::shown_path(&job.output),
        if count == 1 { "" } else { "s" },
        scene.crowd.len(),
        if scene.crowd.len() == 1 { "" } else { "s" },
        levels.first().map_or("0", |s| s.as_str()),
        if levels.len() > 1 {
            format!(" at full detail (levels of detail: {})", levels.join(", "))
        } else {
            String::new()
        },
        args.crowd.crowd_path.name(),
        started.elapsed().as_secs_f64(),
        super::render::removed_note(removed)
    )?;
    Ok(())
}

#[allow(clippy::too_many_arguments)]
fn draw(
    job: &Job,
    flags: &CrowdArgs,
    scene: &CrowdRig,
    renderer: &mut Renderer,
    times: &[f64],
    target: &OutputPath,
    camera: &Camera,
    ground: Option<Ground>,
) -> Result<usize, super::Error> {
    // the one-time uploads: the ground, every level of detail, the baked clips.
    renderer.set_ground(ground.as_ref())?;
    upload_crowd(renderer, scene, flags.crowd_path)?;
    if let Some(pass) = renderer.crowd_mut() {
        pass.culling = !flags.no_cull;
    }
    let mut scratch = CrowdScratch::default();
    let members = scene.crowd.len();
    let joints = scene.rig().joint_count();
    let stats = job.stats;
    let path = flags.crowd_path;
    let mode = scene.baked.mode;
    let levels = scene.levels.len();
    // With shadows a frame also writes the key light's block: said after the path.
    let note = super::render::shadow_bytes_note(renderer);
    let print = move |s: &FrameStats| -> Result<(), super::Error> {
        if stats {
            let line = stats_line(s, members, joints, path, mode, levels);
            let line = line.replacen(" path)", &format!(" path{note})"), 1);
            outln!("{line}")?;
        }
        Ok(())
    };

    if let OutputPath::Png(path) = target {
        let t = times.first().copied().unwrap_or(0.0);
        renderer.crowd_frame(
            |pass, slot| write_crowd(pass, slot, scene, t, &mut scratch),
            camera,
            true,
            None,
        )?;
        let mut done = renderer.finish()?;
        let frame = done
            .pop()
            .ok_or("the crowd's picture did not come back (a bug: please report it)")?;
        print(&frame.stats)?;
        let image = frame
            .image
            .ok_or("the crowd's picture did not come back (a bug: please report it)")?;
        output::save_png(path, &image)?;
        return Ok(1);
    }

    let writer = ClipWriter::create(target, job.fps, job.looping)?;
    let progress = super::render::progress_bar(times.len(), job.quiet);
    let written = clip::draw_frames(
        renderer,
        times.len(),
        writer,
        |s| {
            progress.inc(1);
            progress.suspend(|| print(s))
        },
        |renderer, i| {
            // per picture, per member, 32 bytes: its clip, its time, its placement.
            renderer.crowd_frame(
                |pass, slot| write_crowd(pass, slot, scene, times[i], &mut scratch),
                camera,
                true,
                None,
            )
        },
    );
    progress.finish_and_clear();
    written.map_err(super::render::clip_error)
}

/// `picture 3: 32000 bytes written (1000 members × 32, baked path), drawn 12 + 340 + 590,
/// culled 58, 4 draw call(s), GPU 12.345 ms`.
pub fn stats_line(
    s: &FrameStats,
    members: usize,
    joints: usize,
    path: CrowdPath,
    mode: BlendMode,
    levels: usize,
) -> String {
    let per_joint = if mode == BlendMode::DualQuat { 32 } else { 64 };
    let per_member = match path {
        CrowdPath::Baked => "32".to_string(),
        CrowdPath::Palettes => format!("(32 + {joints} joints × {per_joint})"),
    };
    let counts = s.crowd.unwrap_or_default();
    let drawn: Vec<String> = counts
        .drawn
        .iter()
        .take(levels.max(1))
        .map(|d| d.to_string())
        .collect();
    format!(
        "picture {}: {} bytes written ({members} members × {per_member}, {} path), drawn {} \
         (by level of detail), culled {}, {} draw call(s), GPU {}",
        s.frame,
        s.bytes_written,
        path.name(),
        drawn.join(" + "),
        counts.culled,
        s.draw_calls,
        s.gpu_ms
            .map_or("n/a".to_string(), |ms| format!("{ms:.3} ms"))
    )
}
