//! `vkskin render FILE.bvh [--mesh M.obj] ... -o out.png | out.gif | DIR/`: the figure drawn
//! offscreen by the Vulkan renderer, one frame to a PNG or a whole clip to a GIF or PNG
//! sequence.
//!
//! The flow is the project's in miniature: bind once, prepare once (vertices into their joints'
//! spaces), upload once; then per picture only the joint matrices are computed and written.

use std::path::{Path, PathBuf};
use std::time::Instant;

use vkskin::anim::{pose::sample_times, Clip, Wrap};
use vkskin::gpu::camera::{Camera, Ground};
use vkskin::gpu::clip::{self, CameraRule, ClipError};
use vkskin::gpu::{ColorMode, NormalMode, Renderer, RendererOptions, Skinning};
use vkskin::mesh::blend::BlendMode;
use vkskin::options::{Msaa, Size};
use vkskin::output::{self, ClipWriter, OutputPath};
use vkskin::rig::{Rig, UP};

use super::bind::{load_rig, RigArgs};

#[derive(clap::Args, Clone, Debug)]
pub struct Args {
    #[command(flatten)]
    pub rig: RigArgs,
    /// More BVH files for the crowd to play (--crowd; on FILE's skeleton).
    #[arg(value_name = "MORE", requires = "crowd")]
    pub more: Vec<PathBuf>,
    #[command(flatten)]
    pub crowd: CrowdArgs,
    /// Where to write: a .png (one frame), a .gif, or a folder (ending in /) for a PNG sequence.
    #[arg(short, long)]
    pub output: PathBuf,
    /// The frame to draw (one picture; default 0).
    #[arg(long, conflicts_with_all = ["time", "all", "frames", "from"])]
    pub frame: Option<usize>,
    /// The time to draw, in seconds (one picture, sampled between frames). Every time (--time,
    /// --from, --to) must lie in the clip, 0 to its duration, as a frame must: outside is an error.
    #[arg(long, allow_negative_numbers = true, conflicts_with_all = ["all", "frames", "from"])]
    pub time: Option<f64>,
    /// Draw the whole clip.
    #[arg(long, conflicts_with_all = ["frames", "from"])]
    pub all: bool,
    /// Draw the clip from frame A to frame B (inclusive), e.g. 0..120.
    #[arg(long, value_name = "A..B")]
    pub frames: Option<FrameRange>,
    /// Draw the clip from this time (seconds, 0 to the clip's duration)...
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
    /// Pictures per second of output, above 0 and at most 100 (50 for a GIF); the clip is
    /// sampled at these times, blending frames. A clip is at most 100,000 pictures.
    #[arg(long, default_value_t = 30.0)]
    pub fps: f64,
    /// Playback speed: 0.5 is slow motion, 2 twice as fast (0.01 to 100).
    #[arg(long, default_value_t = 1.0)]
    pub speed: f64,
    /// Make the GIF loop forever (and leave out a last picture equal to the first).
    #[arg(long = "loop")]
    pub looping: bool,
    /// Let the camera follow the figure over the ground, smoothly (the default for a clip
    /// whose figure travels further than it is tall).
    #[arg(long, conflicts_with = "fixed_camera")]
    pub follow: bool,
    /// Keep the camera fixed, framing the figure's whole path over the clip (for one picture
    /// too), instead of framing one picture's pose or following a travelling figure.
    #[arg(long)]
    pub fixed_camera: bool,
    /// Picture size, each side 16 to 8192 (default 1280x720 for a PNG, 640x360 for a clip).
    #[arg(long, value_name = "WxH")]
    pub size: Option<Size>,
    #[command(flatten)]
    pub gpu: GpuArgs,
    /// Who skins: gpu (the vertex shader), compute (a compute pass skins every vertex once per
    /// frame and a plain vertex shader draws it: no geometry stage), or cpu (the CPU skins and
    /// uploads every vertex every frame, for comparison).
    #[arg(long, default_value = "gpu")]
    pub skinning: Skinning,
    #[arg(long, default_value = "auto", value_name = "MODE", help = super::BLEND_HELP)]
    pub blend: vkskin::options::BlendChoice,
    /// No ground plane.
    #[arg(long)]
    pub no_ground: bool,
    /// Beside each frame_NNNN.png of a PNG sequence (-o DIR/), write motion_NNNN.png: every
    /// pixel's screen-space velocity since the picture before, direction as hue, speed as
    /// brightness (its square root, full at 8 pixels per picture; zero motion is black). GPU
    /// skinning only.
    #[arg(long)]
    pub motion_vectors: bool,
    /// Print, per picture, the bytes written to GPU memory, draw calls and GPU time, and the
    /// skinned box that holds every vertex (from the palette alone).
    #[arg(long)]
    pub stats: bool,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
    /// Draw, read back and encode one picture at a time on one thread, with no frame in
    /// flight: only for measuring what the overlap gains (BENCHMARKS.md).
    #[cfg(feature = "bench")]
    #[arg(long, hide = true)]
    pub serial: bool,
}

/// The crowd's flags, for `render` and `view`.
#[derive(clap::Args, Clone, Debug, Default)]
pub struct CrowdArgs {
    /// Draw a crowd of N characters (1 to 100,000), each playing FILE or one of MORE from its
    /// own start time, facing its own way, in one instanced draw per level of detail. --all
    /// and the times of --time and --from span the longest of the clips; --frame and --frames
    /// are FILE's.
    #[arg(long, value_name = "N")]
    pub crowd: Option<usize>,
    /// The side of the square the crowd stands in, in metres, above 0 and at most 100,000 (a
    /// figure is taken to be 1.75 m tall); default 1.6 m per member (1.6 × √N).
    #[arg(
        long,
        value_name = "METRES",
        requires = "crowd",
        allow_negative_numbers = true
    )]
    pub spread: Option<f32>,
    /// The crowd's seed: the same seed, the same crowd (default 1).
    #[arg(long, value_name = "S", requires = "crowd")]
    pub seed: Option<u64>,
    /// baked (the clips baked on the GPU once; 32 bytes a member per frame) or palettes (every
    /// member's joint palette written by the CPU each frame, for comparison).
    #[arg(long, value_name = "PATH", default_value = "baked", requires = "crowd")]
    pub crowd_path: vkskin::gpu::crowd::CrowdPath,
    /// Draw every member, even those outside the view (no frustum culling).
    #[arg(long, requires = "crowd")]
    pub no_cull: bool,
    /// One level of detail: the full mannequin for every member, whatever its size on screen.
    #[arg(long, requires = "crowd")]
    pub no_lod: bool,
}

/// `--frames A..B`: frames A to B, inclusive.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct FrameRange {
    pub first: usize,
    pub last: usize,
}

impl std::str::FromStr for FrameRange {
    type Err = String;
    fn from_str(s: &str) -> Result<FrameRange, String> {
        let (a, b) = s
            .split_once("..")
            .ok_or_else(|| format!("expected A..B, whole frame numbers, found \"{s}\""))?;
        let a = a
            .trim()
            .parse()
            .map_err(|_| format!("\"{a}\" is not a whole frame number (A..B)"))?;
        let b = b
            .trim()
            .parse()
            .map_err(|_| format!("\"{b}\" is not a whole frame number (A..B)"))?;
        if b < a {
            return Err(format!("{a}..{b}: the last frame comes before the first"));
        }
        Ok(FrameRange { first: a, last: b })
    }
}

/// How to draw, for `render` and `view` alike.
#[derive(clap::Args, Clone, Debug)]
pub struct GpuArgs {
    /// Multisampling: 1 or 4.
    #[arg(long, default_value = "4")]
    pub msaa: Msaa,
    /// The Vulkan device: an index or part of a name, as `vkskin devices` lists them.
    #[arg(long)]
    pub device: Option<String>,
    /// Flat normals from the geometry shader or from screen-space derivatives (default: the
    /// geometry shader where the device has one).
    #[arg(long)]
    pub normals: Option<NormalMode>,
    /// clay, or joints (each joint's vertices tinted by its index: a binding debugger; J toggles
    /// it in `view`).
    #[arg(long, default_value = "clay")]
    pub color: ColorMode,
    /// Shadows from the key light: on (where the device can draw them; one line on stderr
    /// says so where it cannot) or off.
    #[arg(long, default_value = "on", value_name = "on|off")]
    pub shadows: vkskin::options::Shadows,
    /// Who draws the figure's shadow map: hardware (a depth-only draw in a rendering scope of
    /// its own, on every path) or compute (`--skinning compute` only: a compute shader
    /// rasterizes the skin cache's triangles into the map, the same depths without the
    /// rasterizer's triangle setup). Default: compute on the compute path, else hardware.
    #[arg(long, value_name = "hardware|compute")]
    pub shadow_raster: Option<vkskin::gpu::shadow::ShadowRaster>,
    /// Say which Vulkan device is used (one line on stderr; `render --stats` says it too,
    /// `--quiet` never). Without it an error is its one line, with no device line before it.
    #[arg(short, long)]
    pub verbose: bool,
}

impl Default for GpuArgs {
    /// What the flags default to: 4× MSAA, the automatic device and normals, clay, quiet about
    /// the device.
    fn default() -> Self {
        GpuArgs {
            msaa: Msaa::default(),
            device: None,
            normals: None,
            color: ColorMode::Clay,
            shadows: vkskin::options::Shadows::default(),
            shadow_raster: None,
            verbose: false,
        }
    }
}

impl GpuArgs {
    /// Who draws the figure's shadow map on `skinning`'s path: `--shadow-raster`, or its
    /// default (the compute rasterizer on the compute path). `--shadow-raster compute` on
    /// another path is one line.
    pub fn shadow_raster(
        &self,
        skinning: Skinning,
    ) -> Result<vkskin::gpu::shadow::ShadowRaster, super::Error> {
        use vkskin::gpu::shadow::ShadowRaster;
        match (self.shadow_raster, skinning) {
            (Some(ShadowRaster::Compute), Skinning::Compute) | (None, Skinning::Compute) => {
                Ok(ShadowRaster::Compute)
            }
            (Some(ShadowRaster::Compute), _) => Err("--shadow-raster compute: the compute \
                 rasterizer reads the compute path's skin cache; add --skinning compute, or \
                 leave it out"
                .into()),
            (_, _) => Ok(ShadowRaster::Hardware),
        }
    }

    /// For a crowd, whose shadow map is always the depth-only draw's (its members are not in a
    /// skin cache): `--shadow-raster compute` is one line.
    pub fn crowd_shadow_raster(&self) -> Result<(), super::Error> {
        match self.shadow_raster {
            Some(vkskin::gpu::shadow::ShadowRaster::Compute) => Err("--shadow-raster compute: \
                 the crowd's shadow map is always drawn by the depth-only pass (its members are \
                 not in a skin cache); leave it out"
                .into()),
            _ => Ok(()),
        }
    }

    /// Renderer options for a picture of `width`×`height`, validation as the environment says.
    pub fn options(&self, width: u32, height: u32, skinning: Skinning) -> RendererOptions {
        RendererOptions {
            device: self.device.clone(),
            validation: validation_from_env(),
            width,
            height,
            msaa: self.msaa.0,
            normals: self.normals,
            color: self.color,
            skinning,
            timestamps: true,
            shadows: self.shadows.0,
        }
    }
}

/// The most pictures one `render` makes.
pub const MAX_PICTURES: usize = 100_000;

/// Which pictures to draw.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Pictures {
    /// One picture of this frame.
    Frame(usize),
    /// One picture at this time, blending frames.
    Time(f64),
    /// The whole clip.
    All,
    /// Frames A to B, inclusive.
    Frames(usize, usize),
    /// From this time to the other (default: the end).
    Times(f64, Option<f64>),
}

impl Pictures {
    pub fn is_clip(self) -> bool {
        !matches!(self, Pictures::Frame(_) | Pictures::Time(_))
    }
}

/// A render, in plain values: what `render`'s flags say, and what `demo` asks for directly.
#[derive(Clone, Debug)]
pub struct Job {
    /// The BVH's name in messages.
    pub file: String,
    pub output: PathBuf,
    pub pictures: Pictures,
    /// Pictures per second of output.
    pub fps: f64,
    /// Playback speed.
    pub speed: f64,
    /// A looping GIF (without a last picture equal to the first).
    pub looping: bool,
    /// The camera follows the figure.
    pub follow: bool,
    /// The camera frames the whole clip's path, fixed (today's rule before the camera
    /// framed one pose and followed a travelling figure).
    pub fixed_camera: bool,
    /// Picture size; `None`: 1280x720 for a PNG, 640x360 for a clip.
    pub size: Option<Size>,
    pub gpu: GpuArgs,
    pub skinning: Skinning,
    pub blend: vkskin::options::BlendChoice,
    pub ground: bool,
    pub stats: bool,
    pub quiet: bool,
    /// One picture at a time, nothing in flight (measuring only).
    pub serial: bool,
    /// `--motion-vectors`: a motion PNG beside each frame of a PNG sequence.
    pub motion_vectors: bool,
}

impl Args {
    /// The flags as a [`Job`].
    pub fn job(&self) -> Job {
        let pictures = match (self.frames, self.from, self.all, self.time) {
            (Some(r), _, _, _) => Pictures::Frames(r.first, r.last),
            (None, Some(t0), _, _) => Pictures::Times(t0, self.to),
            (None, None, true, _) => Pictures::All,
            (None, None, false, Some(t)) => Pictures::Time(t),
            (None, None, false, None) => Pictures::Frame(self.frame.unwrap_or(0)),
        };
        Job {
            file: vkskin::input::shown_path(&self.rig.file),
            output: self.output.clone(),
            pictures,
            fps: self.fps,
            speed: self.speed,
            looping: self.looping,
            follow: self.follow,
            fixed_camera: self.fixed_camera,
            size: self.size,
            gpu: self.gpu.clone(),
            skinning: self.skinning,
            blend: self.blend,
            ground: !self.no_ground,
            stats: self.stats,
            quiet: self.quiet,
            motion_vectors: self.motion_vectors,
            // Benchmark scaffolding: only in a build with the `bench` feature.
            #[cfg(feature = "bench")]
            serial: self.serial,
            #[cfg(not(feature = "bench"))]
            serial: false,
        }
    }
}

pub fn run(args: Args) -> Result<(), super::Error> {
    // Before anything is read: `-o` naming one of the inputs would replace it.
    let mut inputs = super::rig_inputs(&args.rig);
    inputs.extend(args.more.iter().map(PathBuf::as_path));
    super::check_not_an_input(&args.output, &inputs)?;
    if args.crowd.crowd.is_some() {
        args.gpu.crowd_shadow_raster()?;
        if args.motion_vectors {
            return Err("--motion-vectors: the crowd draws no motion vectors; leave it out".into());
        }
        return super::crowd::render(args);
    }
    let job = args.job();
    // Arguments are checked before the (possibly slow) loading and binding.
    output_kind(&job)?;
    let started = Instant::now();
    let rig = load_rig(&args.rig)?;
    if args.gpu.verbose && !args.quiet {
        // What a character file held that vkskin ignores (textures, materials, ...).
        for note in rig.notes() {
            eprintln!("vkskin: info: {note}");
        }
    }
    render_rig(&job, &rig, started)
}

/// Checks the arguments that need no file, and says where the pictures go.
pub(super) fn output_kind(job: &Job) -> Result<OutputPath, super::Error> {
    if !(job.fps > 0.0 && job.fps <= 100.0) {
        return Err(format!("--fps {}: must be above 0 and at most 100", job.fps).into());
    }
    super::check_range("--speed", job.speed, super::SPEEDS)?;
    job.gpu.shadow_raster(job.skinning)?;
    // An existing folder named like a file (`-o isdir.png`) is a mistake, not a PNG sequence;
    // a folder is written into only when the name ends in / or has no extension.
    let text = job.output.to_string_lossy();
    let extension = job
        .output
        .extension()
        .map(|e| e.to_string_lossy().to_ascii_lowercase());
    if job.output.is_dir() && !text.ends_with('/') {
        if let Some(e) = extension.as_deref().filter(|e| ["png", "gif"].contains(e)) {
            return Err(format!(
                "{}: is a folder, not a .{e} file; name another file, or end the name with / \
                 for a PNG sequence in that folder",
                vkskin::input::shown_path(&job.output)
            )
            .into());
        }
    }
    let target = OutputPath::from_path(&job.output)?;
    if let OutputPath::Png(path) | OutputPath::Gif(path) = &target {
        super::check_output_file(path, "a .png or .gif file")?;
    }
    super::motion::check(job, &target)?;
    if matches!(target, OutputPath::Gif(_)) && job.fps > 50.0 {
        return Err(format!(
            "--fps {}: browsers play GIF frames shorter than 2/100 s at 1/10 s, so a GIF above \
             50 fps would play slower than real time; use --fps 50 or less, or a PNG folder",
            job.fps
        )
        .into());
    }
    let is_clip = job.pictures.is_clip();
    if is_clip == matches!(target, OutputPath::Png(_)) {
        return Err(if is_clip {
            format!(
                "{}: a clip (--all, --frames, --from) needs -o out.gif or a folder (ending in /)",
                vkskin::input::shown_path(&job.output)
            )
        } else {
            format!(
                "{}: one picture goes to a .png; for a clip add --all, --frames A..B or --from T0",
                vkskin::input::shown_path(&job.output)
            )
        }
        .into());
    }
    Ok(target)
}

/// The clip times that become pictures.
pub(super) fn picture_times(job: &Job, clip: &Clip) -> Result<Vec<f64>, super::Error> {
    let ft = clip.frame_time();
    let (start, end) = match job.pictures {
        Pictures::Time(t) => {
            super::check_clip_time(Path::new(&job.file), clip, "--time", t)?;
            return Ok(vec![t]);
        }
        Pictures::Frame(frame) => {
            super::check_frame(Path::new(&job.file), clip, frame)?;
            return Ok(vec![frame as f64 * ft]);
        }
        Pictures::Frames(a, b) => {
            let last = clip.frame_count().saturating_sub(1);
            if b > last {
                return Err(format!(
                    "{}: --frames {a}..{b} is out of range: the clip has {} frames (0 to {last})",
                    job.file,
                    clip.frame_count()
                )
                .into());
            }
            (a as f64 * ft, b as f64 * ft)
        }
        // Past either end the clip holds its first or last frame: a time there is an error,
        // as a frame past the end is, not quietly clamped.
        Pictures::Times(t0, t1) => {
            let file = Path::new(&job.file);
            super::check_clip_time(file, clip, "--from", t0)?;
            let t1 = t1.unwrap_or(clip.duration());
            super::check_clip_time(file, clip, "--to", t1)?;
            if t1 < t0 {
                return Err(format!("--from {t0} --to {t1}: --to comes before --from").into());
            }
            (
                t0.clamp(0.0, clip.duration()),
                t1.clamp(0.0, clip.duration()),
            )
        }
        Pictures::All => (0.0, clip.duration()),
    };
    let pictures = (end - start) * job.fps / job.speed;
    if pictures.is_nan() || pictures > MAX_PICTURES as f64 {
        return Err(format!(
            "that is {pictures:.0} pictures, more than {MAX_PICTURES}: draw a shorter part, \
             or raise --speed or lower --fps"
        )
        .into());
    }
    let times = sample_times(start, end, job.fps, job.speed, !job.looping);
    if times.is_empty() {
        return Err(format!("--from {start} --to {end}: nothing to draw").into());
    }
    Ok(times)
}

/// Everything after loading: frame, upload once, draw every picture, write.
pub fn render_rig(job: &Job, rig: &Rig, started: Instant) -> Result<(), super::Error> {
    let target = output_kind(job)?;
    let is_clip = job.pictures.is_clip();
    let times = picture_times(job, rig.clip())?;
    // Every picture's pose is checked before the device starts: a frame whose values overflow
    // is one line naming it, not a figure drawn with parts missing.
    let mut palette = Vec::new();
    match job.pictures {
        Pictures::Frame(f) => rig.checked_palette_at_frame(f, &mut palette)?,
        _ => {
            for &t in &times {
                rig.checked_palette_at_time(t, &mut palette)?;
            }
        }
    }

    // The ground lies under the whole clip; the camera follows the rule of `cameras`. Both are
    // the box that holds every vertex as the mode drawn skins it (`Rig::bounds`); the warning
    // `blend_mode` may print comes with the upload, once.
    let mode = job.blend.resolve(rig);
    let bounds = rig.bounds(&[mode]);
    let Size { width, height } = job.size.unwrap_or(if is_clip {
        Size::new(640, 360)
    } else {
        Size::new(1280, 720)
    });
    let aspect = width as f32 / height as f32;
    let cameras = cameras(job, rig, mode, &times, aspect);

    // A PNG sequence is written into a staging folder and moved into place only below, once
    // complete and accepted: an older sequence stays whole until then (see `Staging`). Begun
    // before the renderer: a folder that cannot be made is one line before any GPU work, and
    // an error here drops no renderer undestroyed.
    let staging = output::Staging::begin(&target)?;
    let options = job.gpu.options(width, height, job.skinning);
    let mut renderer = if job.motion_vectors {
        Renderer::new_with_motion(&options, vkskin::gpu::motion::MotionFormat::Rg16Float)?
    } else {
        Renderer::new(&options)?
    };
    if (job.gpu.verbose || job.stats) && !job.quiet {
        eprintln!("vkskin: {}", device_line(renderer.device_info()));
    }
    shadows_note(&renderer, job.quiet);
    // Checked before loading (output_kind): cannot fail here.
    if let Err(e) = job
        .gpu
        .shadow_raster(job.skinning)
        .and_then(|r| Ok(renderer.set_shadow_raster(r)?))
    {
        renderer.destroy();
        return Err(e);
    }
    // The shadow map is fitted to the whole clip's box (and its shadow on the ground).
    renderer.set_shadow_casters(bounds.min, bounds.max);
    let result = draw(
        job,
        rig,
        &mut renderer,
        &times,
        staging.target(),
        &cameras,
        job.ground
            .then(|| Ground::under_box(bounds.min, bounds.max, UP)),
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
    outln!(
        "wrote {} ({count} picture{}, {width}x{height}, {} vertices, {} triangles, in {:.2} s{})",
        vkskin::input::shown_path(&job.output),
        if count == 1 { "" } else { "s" },
        drawn_vertices(rig.indices(), rig.vertices().len()),
        rig.indices().len() / 3,
        started.elapsed().as_secs_f64(),
        removed_note(removed)
    )?;
    Ok(())
}

/// The vertices the drawn triangles use, of `count`: what the summary line says was drawn
/// (`--hide`'s groups drop their triangles, not their vertices, so the mesh's own count would
/// say more than was drawn, while the triangle count said less).
fn drawn_vertices(indices: &[u32], count: usize) -> usize {
    let mut used = vec![false; count];
    for &i in indices {
        if let Some(u) = used.get_mut(i as usize) {
            *u = true;
        }
    }
    used.into_iter().filter(|&u| u).count()
}

/// With shadows, the `--stats` note of the key light's block written every frame (its matrix
/// follows the camera's light): `" + 96 for the shadow light"`.
pub(super) fn shadow_bytes_note(renderer: &Renderer) -> String {
    if renderer.shadows() {
        let bytes = std::mem::size_of::<vkskin::gpu::shadow::ShadowLight>();
        format!(" + {bytes} for the shadow light")
    } else {
        String::new()
    }
}

/// The one stderr line of `--shadows on` on a device that cannot draw them (for `render`,
/// `view` and `crowd`).
pub(super) fn shadows_note(renderer: &Renderer, quiet: bool) {
    if let (Some(why), false) = (renderer.shadows_off_reason(), quiet) {
        eprintln!("vkskin: drawing without shadows: {why}");
    }
}

/// The end of a "wrote" line for a PNG sequence that replaced a longer one: how many of the
/// older one's frames were removed.
pub(super) fn removed_note(removed: usize) -> String {
    match removed {
        0 => String::new(),
        1 => "; removed 1 frame of an older, longer sequence".to_string(),
        n => format!("; removed {n} frames of an older, longer sequence"),
    }
}

/// The camera of every picture: [`vkskin::gpu::clip::cameras`]'s rule, with the flags'
/// settings and about half a second of the clip either side to smooth a following camera.
fn cameras(job: &Job, rig: &Rig, mode: BlendMode, times: &[f64], aspect: f32) -> Vec<Camera> {
    let frame = match job.pictures {
        Pictures::Frame(f) => Some(f),
        _ => None,
    };
    let rule = CameraRule {
        fixed: job.fixed_camera,
        follow: job.follow,
    };
    let smoothing = (0.5 * job.fps / job.speed).round() as usize;
    clip::cameras(
        rig,
        mode,
        times,
        frame,
        job.pictures.is_clip(),
        rule,
        smoothing,
        aspect,
    )
}

/// Uploads once, then draws every time with two frames in flight; pictures are written by
/// another thread, so encoding overlaps rendering.
fn draw(
    job: &Job,
    rig: &Rig,
    renderer: &mut Renderer,
    times: &[f64],
    target: &OutputPath,
    cameras: &[Camera],
    ground: Option<Ground>,
) -> Result<usize, super::Error> {
    // POI 5: the one-time upload of the joint-space vertices and the triangles.
    renderer.upload_mesh(rig.vertices(), rig.indices(), rig.joint_count())?;
    let eight = upload_blend(renderer, rig, super::blend_mode(job.blend, rig))?;
    renderer.set_ground(ground.as_ref())?;

    if let OutputPath::Png(path) = target {
        let mut joints = Vec::new();
        match job.pictures {
            Pictures::Frame(f) => rig.palette_at_frame(f, &mut joints),
            _ => {
                let t = times.first().copied().unwrap_or(0.0);
                rig.palette_at_time(t, Wrap::Clamp, &mut joints)
            }
        }
        let image = renderer.render_frame(&joints, &cameras[0])?;
        if job.stats {
            print_stats(renderer, eight)?;
            print_skinned_box(rig, &joints, super::blend_mode(job.blend, rig))?;
        }
        output::save_png(path, &image)?;
        return Ok(1);
    }

    if job.motion_vectors {
        return super::motion::draw(job, rig, renderer, times, target, cameras);
    }
    let mut writer = ClipWriter::create(target, job.fps, job.looping)?;
    let mut joints = Vec::new();
    if job.serial {
        for (&t, camera) in times.iter().zip(cameras) {
            rig.palette_at_time(t, Wrap::Clamp, &mut joints);
            let image = renderer.render_frame(&joints, camera)?;
            writer.push(image)?;
        }
        return Ok(writer.finish()?);
    }
    let progress = progress_bar(times.len(), job.quiet);
    let stats = job.stats;
    let mode = super::blend_mode(job.blend, rig);
    // The pictures come back in the order they were drawn: the k-th is at times[k].
    let (mut picture, mut palette) = (0usize, Vec::new());
    let written = clip::draw_clip(renderer, rig, times, cameras, writer, |s| {
        progress.inc(1);
        let t = times.get(picture).copied().unwrap_or(0.0);
        picture += 1;
        if !stats {
            return Ok(());
        }
        progress.suspend(|| {
            outln!(
                "picture {}: {} bytes written, {} draw call(s), GPU {}",
                s.frame,
                s.bytes_written,
                s.draw_calls,
                s.gpu_ms
                    .map_or("n/a".to_string(), |ms| format!("{ms:.3} ms"))
            )?;
            rig.palette_at_time(t, Wrap::Clamp, &mut palette);
            print_skinned_box(rig, &palette, mode)
        })
    });
    progress.finish_and_clear();
    written.map_err(clip_error)
}

/// The progress bar of a clip of `pictures` pictures (hidden with `--quiet`).
pub(super) fn progress_bar(pictures: usize, quiet: bool) -> indicatif::ProgressBar {
    let progress = if quiet {
        indicatif::ProgressBar::hidden()
    } else {
        indicatif::ProgressBar::new(pictures as u64)
    };
    progress.set_style(
        indicatif::ProgressStyle::with_template(
            "{bar:40} {pos}/{len} pictures  {per_sec}  {eta} left",
        )
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    progress
}

/// A clip's failure as the CLI's one line.
pub(super) fn clip_error(e: ClipError<super::Error>) -> super::Error {
    match e {
        ClipError::Gpu(e) => e.into(),
        ClipError::Output(e) => e.into(),
        ClipError::Caller(e) => e,
        ClipError::WriterPanicked => "the picture writer panicked (a bug: please report it)".into(),
    }
}

/// `using device 0 `llvmpipe ...` (cpu, Vulkan 1.3.230)`.
pub fn device_line(d: &vkskin::gpu::DeviceInfo) -> String {
    let (major, minor, patch) = d.api_version;
    format!(
        "using device {} `{}` ({}, Vulkan {major}.{minor}.{patch})",
        d.index,
        d.name,
        d.type_name()
    )
}

/// For a blended mode, the one-time upload of the blended vertices (bind space, four joints
/// and weights each) next to the rigid ones, and the switch to that mode.
/// Uploads the blended modes' vertices (nothing for rigid) and sets the mode. On the compute
/// path, a rig whose weights give some vertex more than four influences (MakeHuman's hm08: up
/// to 12) uploads its eight strongest ([`Rig::blend8_vertices`]): the compute shader blends
/// eight, while the vertex shaders and the CPU path keep the four strongest. Returns whether
/// eight went up (`--stats` says so).
pub(super) fn upload_blend(
    renderer: &mut Renderer,
    rig: &Rig,
    mode: BlendMode,
) -> Result<bool, super::Error> {
    let mut eight = false;
    if mode != BlendMode::Rigid {
        let compute = renderer.pass().skinning() == vkskin::gpu::Skinning::Compute;
        match rig.blend8_vertices(mode)? {
            Some((first, second)) if compute => {
                renderer.upload_blend8(&first, &second, rig.joint_from_bind())?;
                eight = true;
            }
            _ => renderer.upload_blend(&rig.blend_vertices(mode)?, rig.joint_from_bind())?,
        }
    }
    renderer.set_blend(mode)?;
    Ok(eight)
}

/// `render --stats`'s GPU line; `eight`: the compute path blends eight influences a vertex
/// ([`upload_blend`]), which the line says.
fn print_stats(renderer: &Renderer, eight: bool) -> Result<(), super::Error> {
    let stats = renderer.stats();
    if let Some(s) = stats.last {
        // Rigid and linear write a matrix per joint, dual quaternions half that; the CPU path
        // writes every skinned vertex instead (16 bytes each).
        let per_joint = vkskin::skin::SkinPalette::joint_bytes(stats.blend);
        let what = match renderer.pass().skinning() {
            vkskin::gpu::Skinning::Cpu => {
                let (vertices, _, _) = renderer.pass().mesh_size();
                format!("{vertices} skinned vertices × 16 = {}", vertices * 16)
            }
            _ => format!(
                "{} joints × {per_joint} = {}",
                stats.joints,
                stats.joints * per_joint
            ),
        };
        outln!(
            "picture {}: {} bytes written to GPU memory ({what}{}, {} skinning{}), {} draw \
             call(s), GPU {}",
            s.frame,
            s.bytes_written,
            shadow_bytes_note(renderer),
            stats.blend.name(),
            if eight { ", 8 influences a vertex" } else { "" },
            s.draw_calls,
            s.gpu_ms
                .map_or("n/a".to_string(), |ms| format!("{ms:.3} ms"))
        )?;
    }
    Ok(())
}

/// `render --stats`'s box line: the posed figure's box in the mode drawn, from the palette
/// alone (per-joint boxes, no vertex skinned: [`Rig::skinned_box`]), after the GPU line.
fn print_skinned_box(
    rig: &Rig,
    palette: &[glam::Mat4],
    mode: BlendMode,
) -> Result<(), super::Error> {
    if let Some((lo, hi)) = rig.skinned_box(palette, mode) {
        let (rigid, weighted) = rig.skin_bounds().joints_with_vertices();
        let boxes = if mode == BlendMode::Rigid {
            rigid
        } else {
            weighted
        };
        outln!(
            "skinned box ({:.3}, {:.3}, {:.3}) to ({:.3}, {:.3}, {:.3}) ({} skinning: {boxes} joint \
             boxes, {} influence sets, no vertex skinned)",
            lo.x,
            lo.y,
            lo.z,
            hi.x,
            hi.y,
            hi.z,
            mode.name(),
            if mode == BlendMode::Rigid { 0 } else { rig.skin_bounds().influence_sets() }
        )?;
    }
    Ok(())
}

/// Validation on in debug builds and whenever `VKSKIN_VALIDATION=1` (`=0` turns it off): the
/// program's reading of its environment (the library takes `RendererOptions::validation`).
pub fn validation_from_env() -> bool {
    match std::env::var("VKSKIN_VALIDATION").as_deref() {
        Ok("1") => true,
        Ok("0") => false,
        _ => cfg!(debug_assertions),
    }
}
