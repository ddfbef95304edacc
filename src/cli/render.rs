//! `vkskin render FILE.bvh [--mesh M.obj] ... -o out.png | out.gif | DIR/`: the figure drawn
//! offscreen by the Vulkan renderer, one frame to a PNG or a whole clip to a GIF or PNG
//! sequence.
//!
//! The flow is the project's in miniature: bind once, prepare once (vertices into their joints'
//! spaces), upload once; then per picture only the joint matrices are computed and written.

use std::path::PathBuf;
use std::sync::mpsc;
use std::time::Instant;

use glam::{Mat4, Vec3};
use vkskin::anim::{pose::sample_times, Wrap};
use vkskin::gpu::camera::{Camera, Ground};
use vkskin::gpu::{ColorMode, NormalMode, Renderer, RendererOptions, Skinning};
use vkskin::mesh::bounds::SupportPoints;
use vkskin::mesh::{cpu_skin, SkinVertex};
use vkskin::output::{self, ClipWriter, Target};

use super::bind::{load_rig, Rig, RigArgs};

#[derive(clap::Args, Clone, Debug)]
pub struct Args {
    #[command(flatten)]
    pub rig: RigArgs,
    /// Where to write: a .png (one frame), a .gif, or a folder (ending in /) for a PNG sequence.
    #[arg(short, long)]
    pub output: PathBuf,
    /// The frame to draw (one picture; default 0).
    #[arg(long, conflicts_with_all = ["time", "all", "frames", "from"])]
    pub frame: Option<usize>,
    /// The time to draw, in seconds (one picture, sampled between frames).
    #[arg(long, allow_negative_numbers = true, conflicts_with_all = ["all", "frames", "from"])]
    pub time: Option<f64>,
    /// Draw the whole clip.
    #[arg(long, conflicts_with_all = ["frames", "from"])]
    pub all: bool,
    /// Draw the clip from frame A to frame B (inclusive), e.g. 0..120.
    #[arg(long, value_name = "A..B", value_parser = parse_range)]
    pub frames: Option<(usize, usize)>,
    /// Draw the clip from this time (seconds)...
    #[arg(long, value_name = "T0", allow_negative_numbers = true)]
    pub from: Option<f64>,
    /// ... to this time (default: the end).
    #[arg(
        long,
        value_name = "T1",
        requires = "from",
        allow_negative_numbers = true
    )]
    pub to: Option<f64>,
    /// Pictures per second of output; the clip is sampled at these times, blending frames.
    #[arg(long, default_value_t = 30.0)]
    pub fps: f64,
    /// Playback speed: 0.5 is slow motion, 2 twice as fast.
    #[arg(long, default_value_t = 1.0)]
    pub speed: f64,
    /// Make the GIF loop forever (and leave out a last picture equal to the first).
    #[arg(long = "loop")]
    pub looping: bool,
    /// Let the camera follow the figure over the ground instead of framing its whole path.
    #[arg(long)]
    pub follow: bool,
    /// Picture size (default 1280x720 for a PNG, 640x360 for a clip).
    #[arg(long, value_name = "WxH", value_parser = parse_size)]
    pub size: Option<(u32, u32)>,
    #[command(flatten)]
    pub gpu: GpuArgs,
    /// Who skins: gpu (the vertex shader), or cpu (the CPU skins and uploads every vertex every
    /// frame, for comparison).
    #[arg(long, default_value = "gpu", value_parser = parse_skinning)]
    pub skinning: Skinning,
    /// No ground plane.
    #[arg(long)]
    pub no_ground: bool,
    /// Print, per picture, the bytes written to GPU memory, draw calls and GPU time.
    #[arg(long)]
    pub stats: bool,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
    /// Draw, read back and encode one picture at a time on one thread, with no frame in
    /// flight: only for measuring what the overlap gains (BENCHMARKS.md).
    #[arg(long, hide = true)]
    pub serial: bool,
}

fn parse_range(s: &str) -> Result<(usize, usize), String> {
    let (a, b) = s
        .split_once("..")
        .ok_or_else(|| format!("expected A..B, found \"{s}\""))?;
    let a = a
        .trim()
        .parse()
        .map_err(|_| format!("\"{a}\" is not a frame number"))?;
    let b = b
        .trim()
        .parse()
        .map_err(|_| format!("\"{b}\" is not a frame number"))?;
    if b < a {
        return Err(format!("{a}..{b}: the last frame comes before the first"));
    }
    Ok((a, b))
}

pub use vkskin::bench::{parse_msaa, parse_size};

/// How to draw, for `render` and `view` alike.
#[derive(clap::Args, Clone, Debug)]
pub struct GpuArgs {
    /// Multisampling: 1 or 4.
    #[arg(long, default_value_t = 4, value_parser = parse_msaa)]
    pub msaa: u32,
    /// The Vulkan device: an index or part of a name, as `vkskin devices` lists them.
    #[arg(long)]
    pub device: Option<String>,
    /// Flat normals from the geometry shader or from screen-space derivatives (default: the
    /// geometry shader where the device has one).
    #[arg(long, value_parser = parse_normals)]
    pub normals: Option<NormalMode>,
    /// clay, or joints (each joint's vertices tinted by its index: a binding debugger; J toggles
    /// it in `view`).
    #[arg(long, default_value = "clay", value_parser = parse_color)]
    pub color: ColorMode,
}

impl GpuArgs {
    /// Renderer options for a picture of `width`×`height`, validation as the environment says.
    pub fn options(&self, width: u32, height: u32, skinning: Skinning) -> RendererOptions {
        RendererOptions {
            device: self.device.clone(),
            validation: vkskin::gpu::renderer::validation_default(),
            width,
            height,
            msaa: self.msaa,
            normals: self.normals,
            color: self.color,
            skinning,
        }
    }
}

pub fn parse_normals(s: &str) -> Result<NormalMode, String> {
    match s {
        "geometry" => Ok(NormalMode::Geometry),
        "derivatives" => Ok(NormalMode::Derivatives),
        _ => Err(format!("expected geometry or derivatives, found \"{s}\"")),
    }
}

pub fn parse_color(s: &str) -> Result<ColorMode, String> {
    match s {
        "clay" => Ok(ColorMode::Clay),
        "joints" => Ok(ColorMode::Joints),
        _ => Err(format!("expected clay or joints, found \"{s}\"")),
    }
}

pub fn parse_skinning(s: &str) -> Result<Skinning, String> {
    match s {
        "gpu" => Ok(Skinning::Gpu),
        "cpu" => Ok(Skinning::Cpu),
        _ => Err(format!("expected gpu or cpu, found \"{s}\"")),
    }
}

/// The figure ready to draw: joint-space vertices, triangles, and how to pose it.
pub struct Scene {
    pub rig: Rig,
    pub vertices: Vec<SkinVertex>,
    pub indices: Vec<u32>,
    pub support: SupportPoints,
}

impl Scene {
    /// The preparation step, once: every vertex into its joint's space.
    pub fn new(rig: Rig) -> Scene {
        // POI: preparation — joint-space vertices, computed once and uploaded once.
        let vertices = cpu_skin::prepare(&rig.mesh, &rig.binding.vertex_joint, &rig.rest_world);
        let indices = rig.mesh.triangles.iter().flatten().copied().collect();
        let support = SupportPoints::new(&vertices, rig.clip.skeleton.len());
        Scene {
            rig,
            vertices,
            indices,
            support,
        }
    }

    /// world_from_joint of every joint at `seconds`, in the mesh's frame.
    pub fn joints_at(&self, seconds: f64, out: &mut Vec<Mat4>) {
        self.rig.clip.world_at_time(seconds, Wrap::Clamp, out);
        for m in out.iter_mut() {
            *m = self.rig.mesh_from_bvh * *m;
        }
    }

    /// world_from_joint of every joint at frame `frame`, in the mesh's frame.
    pub fn joints_at_frame(&self, frame: usize, out: &mut Vec<Mat4>) {
        self.rig.clip.world_at_frame(frame, out);
        for m in out.iter_mut() {
            *m = self.rig.mesh_from_bvh * *m;
        }
    }

    /// The skinned mesh's box at every frame of the clip (the rest pose for a clip without
    /// frames).
    pub fn frame_boxes(&self) -> Vec<(Vec3, Vec3)> {
        let mut joints = Vec::new();
        let n = self.rig.clip.frame_count().max(1);
        (0..n)
            .filter_map(|f| {
                self.joints_at_frame(f, &mut joints);
                self.support.world_box(&joints)
            })
            .collect()
    }
}

/// The union of boxes.
pub fn union(boxes: &[(Vec3, Vec3)]) -> (Vec3, Vec3) {
    boxes.iter().fold(
        (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY)),
        |(a, b), (c, d)| (a.min(*c), b.max(*d)),
    )
}

/// The most pictures one `render` makes.
pub const MAX_PICTURES: usize = 100_000;

/// The mesh's frame is Y-up (the BVH is turned into it).
pub const UP: Vec3 = Vec3::Y;

pub fn run(args: Args) -> Result<(), super::Error> {
    // Arguments are checked before the (possibly slow) loading and binding.
    output_kind(&args)?;
    let started = Instant::now();
    let rig = load_rig(&args.rig)?;
    render_rig(&args, rig, started)
}

/// Checks the arguments that need no file, and says where the pictures go and whether they are
/// a clip.
fn output_kind(args: &Args) -> Result<(Target, bool), super::Error> {
    if !(args.fps > 0.0 && args.fps <= 100.0) {
        return Err(format!("--fps {}: must be above 0 and at most 100", args.fps).into());
    }
    if !(args.speed > 0.0 && args.speed.is_finite()) {
        return Err(format!("--speed {}: must be a positive number", args.speed).into());
    }
    let target = Target::from_path(&args.output)?;
    if matches!(target, Target::Gif(_)) && args.fps > 50.0 {
        return Err(format!(
            "--fps {}: browsers play GIF frames shorter than 2/100 s at 1/10 s, so a GIF above \
             50 fps would play slower than real time; use --fps 50 or less, or a PNG folder",
            args.fps
        )
        .into());
    }
    let is_clip = args.all || args.frames.is_some() || args.from.is_some();
    if is_clip == matches!(target, Target::Png(_)) {
        return Err(if is_clip {
            format!(
                "{}: a clip (--all, --frames, --from) needs -o out.gif or a folder (ending in /)",
                args.output.display()
            )
        } else {
            format!(
                "{}: one picture goes to a .png; for a clip add --all, --frames A..B or --from T0",
                args.output.display()
            )
        }
        .into());
    }
    Ok((target, is_clip))
}

/// Everything after loading: prepare, frame, upload once, draw every picture, write.
pub fn render_rig(args: &Args, rig: Rig, started: Instant) -> Result<(), super::Error> {
    let (target, is_clip) = output_kind(args)?;
    let scene = Scene::new(rig);
    let clip = &scene.rig.clip;

    // Which clip times become pictures.
    let times: Vec<f64> = if is_clip {
        let ft = clip.frame_time();
        let (start, end) = match (args.frames, args.from) {
            (Some((a, b)), _) => {
                let last = clip.frame_count().saturating_sub(1);
                if b > last {
                    return Err(format!(
                        "{}: --frames {a}..{b} is out of range: the clip has {} frames (0 to {last})",
                        args.rig.file.display(),
                        clip.frame_count()
                    )
                    .into());
                }
                (a as f64 * ft, b as f64 * ft)
            }
            // Past either end the clip holds its first or last frame: nothing to draw there.
            (None, Some(t0)) => (
                t0.clamp(0.0, clip.duration()),
                args.to.unwrap_or(clip.duration()).min(clip.duration()),
            ),
            (None, None) => (0.0, clip.duration()),
        };
        let pictures = (end - start) * args.fps / args.speed;
        if pictures.is_nan() || pictures > MAX_PICTURES as f64 {
            return Err(format!(
                "that is {pictures:.0} pictures, more than {MAX_PICTURES}: draw a shorter part, \
                 or raise --speed or lower --fps"
            )
            .into());
        }
        let times = sample_times(start, end, args.fps, args.speed, !args.looping);
        if times.is_empty() {
            return Err(format!("--from {start} --to {end}: nothing to draw").into());
        }
        times
    } else if let Some(t) = args.time {
        super::check_time(t)?;
        vec![t]
    } else {
        let frame = args.frame.unwrap_or(0);
        super::check_frame(&args.rig.file, clip, frame)?;
        vec![frame as f64 * clip.frame_time()]
    };

    // The camera frames the figure over the whole clip; the ground lies under all of it.
    let boxes = scene.frame_boxes();
    let (min, max) = union(&boxes);
    let (width, height) = args
        .size
        .unwrap_or(if is_clip { (640, 360) } else { (1280, 720) });
    let aspect = width as f32 / height as f32;
    let whole = Camera::frame_box(min, max, UP, aspect);
    let follow_size = boxes
        .iter()
        .map(|(a, b)| *b - *a)
        .fold(Vec3::ZERO, Vec3::max);

    let mut renderer = Renderer::new(&args.gpu.options(width, height, args.skinning))?;
    let result = draw(
        args,
        &scene,
        &mut renderer,
        &times,
        &target,
        |joints| {
            if !args.follow {
                return whole;
            }
            // Follow: the same framing size, centred on the figure, height fixed.
            let (a, b) = scene.support.world_box(joints).unwrap_or((min, max));
            let mut center = (a + b) * 0.5;
            center.y = (min.y + max.y) * 0.5;
            Camera::frame_box(
                center - follow_size * 0.5,
                center + follow_size * 0.5,
                UP,
                aspect,
            )
        },
        (!args.no_ground).then(|| Ground::under_box(min, max, UP)),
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
    println!(
        "wrote {} ({count} picture{}, {width}x{height}, {} vertices, {} triangles, in {:.2} s)",
        args.output.display(),
        if count == 1 { "" } else { "s" },
        scene.vertices.len(),
        scene.indices.len() / 3,
        started.elapsed().as_secs_f64()
    );
    Ok(())
}

/// Uploads once, then draws every time with two frames in flight; pictures are written by
/// another thread, so encoding overlaps rendering.
fn draw(
    args: &Args,
    scene: &Scene,
    renderer: &mut Renderer,
    times: &[f64],
    target: &Target,
    camera_for: impl Fn(&[Mat4]) -> Camera,
    ground: Option<Ground>,
) -> Result<usize, super::Error> {
    // POI: the one-time upload of the joint-space vertices and the triangles.
    renderer.upload_mesh(
        &scene.vertices,
        &scene.indices,
        scene.rig.clip.skeleton.len(),
    )?;
    renderer.set_ground(ground.as_ref())?;

    if let Target::Png(path) = target {
        let mut joints = Vec::new();
        match (args.time, args.frame) {
            (Some(t), _) => scene.joints_at(t, &mut joints),
            (None, f) => scene.joints_at_frame(f.unwrap_or(0), &mut joints),
        }
        let image = renderer.render_frame(&joints, &camera_for(&joints))?;
        if args.stats {
            print_stats(renderer);
        }
        output::save_png(path, &image)?;
        return Ok(1);
    }

    let mut writer = ClipWriter::create(target, args.fps, args.looping)?;
    let mut joints = Vec::new();
    if args.serial {
        for &t in times {
            scene.joints_at(t, &mut joints);
            let image = renderer.render_frame(&joints, &camera_for(&joints))?;
            writer.push(image)?;
        }
        return Ok(writer.finish()?);
    }
    let progress = if args.quiet {
        indicatif::ProgressBar::hidden()
    } else {
        indicatif::ProgressBar::new(times.len() as u64)
    };
    progress.set_style(
        indicatif::ProgressStyle::with_template(
            "{bar:40} {pos}/{len} pictures  {per_sec}  {eta} left",
        )
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    // The encoder thread: GIF quantisation is the slowest step, so it runs beside rendering.
    let (send, receive) = mpsc::sync_channel::<image::RgbaImage>(4);
    let encoder = std::thread::spawn(move || -> Result<usize, vkskin::output::OutputError> {
        for image in receive {
            writer.push(image)?;
        }
        writer.finish()
    });
    let mut send_result: Result<(), super::Error> = Ok(());
    let mut deliver = |f: vkskin::gpu::FinishedFrame| {
        if args.stats {
            let s = f.stats;
            progress.suspend(|| {
                println!(
                    "picture {}: {} bytes written, {} draw call(s), GPU {}",
                    s.frame,
                    s.bytes_written,
                    s.draw_calls,
                    s.gpu_ms
                        .map_or("n/a".to_string(), |ms| format!("{ms:.3} ms"))
                )
            });
        }
        if let Some(image) = f.image {
            if send.send(image).is_err() && send_result.is_ok() {
                send_result = Err("the picture writer stopped".into());
            }
        }
        progress.inc(1);
    };
    for &t in times {
        // POI: per picture, only the joint matrices are computed (and written by submit_frame).
        scene.joints_at(t, &mut joints);
        let camera = camera_for(&joints);
        if let Some(done) = renderer.submit_frame(&joints, &camera, true)? {
            deliver(done);
        }
    }
    for done in renderer.finish()? {
        deliver(done);
    }
    drop(send);
    progress.finish_and_clear();
    let written = encoder
        .join()
        .map_err(|_| "the picture writer panicked".to_string())??;
    send_result?;
    Ok(written)
}

fn print_stats(renderer: &Renderer) {
    let stats = renderer.stats();
    if let Some(s) = stats.last {
        println!(
            "picture {}: {} bytes written to GPU memory ({} joints × 64 = {}), {} draw call(s), GPU {}",
            s.frame,
            s.bytes_written,
            stats.joints,
            stats.joints * 64,
            s.draw_calls,
            s.gpu_ms.map_or("n/a".to_string(), |ms| format!("{ms:.3} ms"))
        );
    }
}
