//! `vkskin view FILE.bvh [--mesh M.obj]`: the figure in a window, playing at the clip's real
//! speed, to turn around with the mouse. `vkskin view FILE.bvh [MORE.bvh ...] --crowd N`: a
//! crowd of N characters instead (as `render --crowd` draws it, see `super::crowd`), drawn with
//! [`Renderer::crowd_frame`] onto the window.
//!
//! The same flow as `render`: bind, prepare and upload once; per frame compute the joint
//! matrices, write them, draw. The window adds winit's event loop (input, resizes) and the
//! swapchain of `vkskin::gpu::window` (acquire, blit, present). Owns no Vulkan objects itself:
//! the [`Renderer`] and the [`Swapchain`] do, and are destroyed here in reverse order (the
//! swapchain, then the renderer with its context and surface) before the window is dropped.
//!
//! Keys: Space play/pause, ←/→ one frame back/forward (pauses), +/− speed, R restart, B bones,
//! J joint colours, M blend mode (rigid → linear → dualquat), F follow, C culling (crowd), S
//! screenshot, Esc quit. Mouse: drag orbits, right-drag pans, wheel zooms. With a crowd, J
//! toggles the joint colours as for one figure, and B, M and F do nothing (the title says so):
//! the crowd's blend mode is baked when it is uploaded, and there is no one figure to follow.

use std::collections::VecDeque;
use std::path::{Path, PathBuf};
use std::sync::atomic::Ordering;
use std::time::{Duration, Instant};

use glam::{Mat4, Vec2, Vec3};
use vkskin::anim::Wrap;
use vkskin::crowd::CrowdRig;
use vkskin::gpu::camera::{Camera, Ground, FOV_Y_DEGREES};
use vkskin::gpu::crowd::{upload_crowd, write_crowd, CrowdPath, CrowdScratch};
use vkskin::gpu::{ColorMode, FinishedFrame, Renderer, Skinning, Swapchain};
use vkskin::mesh::blend::BlendMode;
use vkskin::rig::{Rig, UP};
use winit::application::ApplicationHandler;
use winit::dpi::PhysicalSize;
use winit::event::{ElementState, KeyEvent, MouseButton, MouseScrollDelta, WindowEvent};
use winit::event_loop::{ActiveEventLoop, ControlFlow, EventLoop};
use winit::keyboard::{Key, NamedKey};
use winit::window::{Window, WindowId};

use super::bind::{load_rig, RigArgs};
use vkskin::options::Size;

use super::render::{CrowdArgs, GpuArgs};

#[derive(clap::Args, Clone, Debug)]
pub struct Args {
    #[command(flatten)]
    pub rig: RigArgs,
    /// More BVH files for the crowd to play (--crowd; on FILE's skeleton).
    #[arg(value_name = "MORE", requires = "crowd")]
    pub more: Vec<PathBuf>,
    #[command(flatten)]
    pub crowd: CrowdArgs,
    /// Initial window size, each side 16 to 8192.
    #[arg(long, value_name = "WxH", default_value = "1280x720")]
    pub size: Size,
    #[command(flatten)]
    pub gpu: GpuArgs,
    /// Start with the bones overlay on (B toggles; not with --crowd).
    #[arg(long, conflicts_with = "crowd")]
    pub bones: bool,
    #[arg(long, default_value = "auto", value_name = "MODE", help = format!("{} M cycles the modes while viewing.", super::BLEND_HELP))]
    pub blend: vkskin::options::BlendChoice,
    /// Start with the camera following the figure (F toggles; not with --crowd).
    #[arg(long, conflicts_with = "crowd")]
    pub follow: bool,
    /// Playback speed, 0.01 to 100 (+/− change it).
    #[arg(long, default_value_t = 1.0)]
    pub speed: f64,
    /// No ground plane.
    #[arg(long)]
    pub no_ground: bool,
    /// For tests and scripts: present this many frames (1 to 1,000,000), then quit.
    #[arg(long, value_name = "N")]
    pub exit_after_frames: Option<u64>,
    /// With --exit-after-frames: save the last presented picture to this PNG.
    #[arg(long, value_name = "PNG", requires = "exit_after_frames")]
    pub screenshot: Option<PathBuf>,
    /// Test hook: ask the window manager for this size halfway through --exit-after-frames,
    /// which makes the swapchain be recreated.
    #[arg(long, value_name = "WxH", hide = true)]
    pub resize_to: Option<Size>,
    /// Test hook: take a screenshot as the S key does (into the current folder) when this many
    /// frames have been presented.
    #[arg(long, value_name = "FRAMES", hide = true)]
    pub screenshot_at: Option<u64>,
    /// Test hook: when FRAMES frames have been presented, act as if KEY had been pressed (Esc,
    /// Space, Left, Right, or a key's character, e.g. `c`); may be given more than once.
    #[arg(long, value_name = "FRAMES:KEY", hide = true)]
    pub press_at: Vec<PressAt>,
}

/// `--press-at FRAMES:KEY`.
#[derive(Clone, Debug)]
pub struct PressAt {
    pub frames: u64,
    pub key: String,
}

impl std::str::FromStr for PressAt {
    type Err = String;
    fn from_str(s: &str) -> Result<PressAt, String> {
        let (n, key) = s
            .split_once(':')
            .ok_or_else(|| format!("expected FRAMES:KEY, found \"{s}\""))?;
        let frames = n
            .trim()
            .parse()
            .map_err(|e| format!("\"{n}\" is not a frame count: {e}"))?;
        let key = match key.trim() {
            k @ ("Esc" | "Space" | "Left" | "Right") => k.to_string(),
            k if k.chars().count() == 1 => k.to_lowercase(),
            k => {
                return Err(format!(
                    "\"{k}\" is not a key: Esc, Space, Left, Right or one character"
                ))
            }
        };
        Ok(PressAt { frames, key })
    }
}

/// A crowd's box (the camera's framing and the ground) is taken at this many intervals over the
/// loop (every member's sphere at each of those times).
const CROWD_BOX_SAMPLES: usize = 8;

/// The most frames `--exit-after-frames` takes.
const MAX_FRAMES: u64 = 1_000_000;

pub fn run(args: Args) -> Result<(), super::Error> {
    super::check_range("--speed", args.speed, super::SPEEDS)?;
    if let Some(n) = args.exit_after_frames {
        super::check_range("--exit-after-frames", n, 1..=MAX_FRAMES)?;
    }
    // The screenshot's name is checked before anything is played, not when it is saved.
    if let Some(path) = &args.screenshot {
        let png = path
            .extension()
            .is_some_and(|e| e.eq_ignore_ascii_case("png"));
        if !png {
            return Err(format!(
                "{}: --screenshot writes PNG: name a .png file",
                vkskin::input::shown_path(path)
            )
            .into());
        }
        super::check_output_file(path, "a .png file")?;
    }
    let shown = if args.crowd.crowd.is_some() {
        let scene = super::crowd::scene(&args.rig, &args.more, &args.crowd, args.blend)?;
        Shown::Crowd(Box::new(CrowdView {
            scene,
            scratch: CrowdScratch::default(),
            path: args.crowd.crowd_path,
        }))
    } else {
        let rig = load_rig(&args.rig)?;
        if args.gpu.verbose {
            for note in rig.notes() {
                eprintln!("vkskin: info: {note}");
            }
        }
        // The player may show any frame: all are checked first, as `render` checks its own.
        rig.check_every_frame()?;
        Shown::Figure(Box::new(rig))
    };
    let event_loop = EventLoop::new().map_err(no_window)?;
    // Xlib ends the process with exit 1 and its own text when the X server goes away; make
    // that one vkskin line and exit 2, as a lost surface is.
    super::lost_x::exit_on_lost_x_connection();
    let mut app = App::new(args, shown);
    let ran = event_loop.run_app(&mut app);
    // GPU objects go first (swapchain, then renderer), the window after them.
    let clean = app.teardown();
    ran.map_err(|e| format!("the window's event loop failed: {e}"))?;
    if let Some(e) = app.error.take() {
        return Err(e);
    }
    // The layer's messages were printed as they came (through `log`, see main.rs); any at all
    // is a failure, as it is for `render`.
    let clean = clean?;
    if clean.validated && clean.messages > 0 {
        return Err(format!(
            "the validation layer reported {} problem(s); see the log above",
            clean.messages
        )
        .into());
    }
    Ok(())
}

/// Where the clip is: time, play/pause, speed.
struct Player {
    seconds: f64,
    playing: bool,
    speed: f64,
    /// When `seconds` was last advanced.
    last: Instant,
}

impl Player {
    /// Advances by the wall-clock time since the last call (a stall of more than a quarter of a
    /// second, such as a window being dragged, counts as a quarter), looping over the clip.
    fn tick(&mut self, duration: f64) {
        let now = Instant::now();
        let dt = now.duration_since(self.last).as_secs_f64().min(0.25);
        self.last = now;
        if self.playing {
            self.seconds += dt * self.speed;
        }
        if duration > 0.0 {
            self.seconds = self.seconds.rem_euclid(duration);
        } else {
            self.seconds = 0.0;
        }
    }
}

/// A turntable camera around a target point: azimuth round the up axis, elevation above the
/// ground plane, distance from the target.
#[derive(Clone, Copy, Debug)]
struct Orbit {
    azimuth: f32,
    elevation: f32,
    distance: f32,
    target: Vec3,
    /// Added to the target by right-drag panning (kept while following).
    pan: Vec3,
}

impl Orbit {
    /// The orbit that gives `Camera::frame_box`'s view.
    fn from_camera(camera: &Camera) -> Orbit {
        let offset = camera.eye - camera.target;
        let dir = offset.normalize_or(Vec3::Z);
        Orbit {
            // Y-up: front is +Z, right is +X (see camera.rs).
            azimuth: dir.x.atan2(dir.z),
            elevation: dir.y.clamp(-1.0, 1.0).asin(),
            distance: offset.length(),
            target: camera.target,
            pan: Vec3::ZERO,
        }
    }

    fn direction(&self) -> Vec3 {
        let (e, a) = (self.elevation, self.azimuth);
        e.cos() * (a.cos() * Vec3::Z + a.sin() * Vec3::X) + e.sin() * UP
    }

    /// The camera for a picture of `aspect`; `reach` is how far past the target the scene (the
    /// ground) goes, which sets the far plane.
    fn camera(&self, aspect: f32, reach: f32) -> Camera {
        let z = self.direction();
        let target = self.target + self.pan;
        let eye = target + z * self.distance;
        let x = UP.cross(z).normalize();
        let near = (self.distance * 0.01).max(1e-4);
        let far = self.distance + reach;
        let view = Mat4::look_at_rh(eye, target, UP);
        let mut proj = Mat4::perspective_rh(FOV_Y_DEGREES.to_radians(), aspect, near, far);
        proj.y_axis.y = -proj.y_axis.y; // Vulkan's y points down
        Camera {
            view,
            proj,
            eye,
            target,
            up: UP,
            // The lights of Camera::frame_box, which move with the camera.
            key_light: (UP * 0.8 - x * 0.9 + z * 0.35).normalize(),
            fill_light: (x * 0.8 + z * 0.5 - UP * 0.2).normalize(),
        }
    }

    /// Drag by `delta` pixels: orbit (left button) or pan (right).
    fn drag(&mut self, delta: Vec2, pan: bool, window_height: f32) {
        if pan {
            // Move the target so the point under the cursor follows it.
            let z = self.direction();
            let x = UP.cross(z).normalize();
            let y = z.cross(x);
            let per_pixel =
                2.0 * (FOV_Y_DEGREES.to_radians() * 0.5).tan() * self.distance / window_height;
            self.pan += (-x * delta.x + y * delta.y) * per_pixel;
        } else {
            self.azimuth -= delta.x * 0.008;
            self.elevation =
                (self.elevation + delta.y * 0.008).clamp(-85f32.to_radians(), 85f32.to_radians());
        }
    }
}

/// What the window shows: the one figure, or a crowd of them.
enum Shown {
    Figure(Box<Rig>),
    Crowd(Box<CrowdView>),
}

/// A crowd in the viewer: the scene made from the flags and the per-frame scratch of
/// [`write_crowd`].
struct CrowdView {
    scene: CrowdRig,
    scratch: CrowdScratch,
    path: CrowdPath,
}

impl Shown {
    /// The one figure's rig, or the crowd's rig at full detail (whose clip is FILE's).
    fn rig(&self) -> &Rig {
        match self {
            Shown::Figure(rig) => rig,
            Shown::Crowd(c) => c.scene.rig(),
        }
    }

    fn crowd(&self) -> Option<&CrowdView> {
        match self {
            Shown::Figure(_) => None,
            Shown::Crowd(c) => Some(c),
        }
    }

    /// How long the player runs before it loops: the clip's duration, or a crowd's longest
    /// clip's.
    fn duration(&self) -> f64 {
        match self {
            Shown::Figure(rig) => rig.clip().duration(),
            Shown::Crowd(c) => c.scene.duration(),
        }
    }

    /// The frame shown at `seconds` (of [`Shown::frames`]).
    fn frame_at(&self, seconds: f64) -> usize {
        let (step, frames) = self.frames();
        ((seconds / step).round() as usize).min(frames.saturating_sub(1))
    }

    /// The step of ←/→ and the frames the title counts: FILE's frame time, and the frames of
    /// [`Shown::duration`] at that rate.
    fn frames(&self) -> (f64, usize) {
        let clip = self.rig().clip();
        let step = clip.frame_time();
        let step = if step.is_finite() && step > 0.0 {
            step
        } else {
            1.0 / 30.0
        };
        match self {
            Shown::Figure(_) => (step, clip.frame_count().max(1)),
            Shown::Crowd(c) => {
                let frames = (c.scene.duration() / step).round();
                let frames = if frames.is_finite() && frames >= 0.0 {
                    frames as usize
                } else {
                    0
                };
                (step, frames.saturating_add(1))
            }
        }
    }
}

/// What exists once the window is open.
struct Running {
    renderer: Renderer,
    /// `None` while the window has no area (minimised).
    swapchain: Option<Swapchain>,
    /// Set by a resize or a suboptimal present: recreate before the next frame.
    stale: bool,
    /// Last in the struct: dropped after the GPU objects (which are destroyed explicitly).
    window: Window,
}

/// The result of the teardown.
struct Clean {
    validated: bool,
    messages: usize,
}

struct App {
    args: Args,
    shown: Shown,
    /// FILE's name (and how many MORE a crowd plays).
    file_name: String,
    running: Option<Running>,
    error: Option<super::Error>,
    player: Player,
    orbit: Orbit,
    /// The orbit that frames the whole path, and the one that frames the figure (follow).
    whole: Orbit,
    follow_distance: f32,
    follow: bool,
    bones: bool,
    /// Rigid, linear or dual quaternion skinning (M cycles).
    blend: BlendMode,
    ground: Option<Ground>,
    /// How far the ground reaches from the figure's centre (for the far plane).
    reach: f32,
    joints: Vec<Mat4>,
    cursor: Option<Vec2>,
    orbiting: bool,
    panning: bool,
    /// Frames presented so far.
    presented: u64,
    /// Present times within the last second, for the title's fps.
    recent: VecDeque<Instant>,
    last_title: Instant,
    /// Frame number → where its picture goes (S, and --screenshot).
    screenshots: Vec<Shot>,
    /// Frames skipped because the window had no area (minimised).
    minimised: bool,
    /// A key's one-line note for the title (a key that does nothing here), and when it came.
    note: Option<(&'static str, Instant)>,
    /// `--press-at`: 1 + the frame count whose keys were last pressed (a frame that is not
    /// drawn, the swapchain being out of date, comes round again: its keys are pressed once).
    pressed: u64,
}

/// How long a key's note stays in the title.
const NOTE_SECONDS: u64 = 3;

impl App {
    fn new(args: Args, shown: Shown) -> App {
        // The camera frames the whole path; the ground lies under all of it (as `render` does).
        // A crowd: everybody over the whole of the longest clip (the player's loop).
        let aspect = args.size.aspect();
        let (min, max, whole, follow_distance) = match &shown {
            Shown::Figure(rig) => {
                let bounds = rig.bounds();
                let (min, max) = (bounds.min, bounds.max);
                let whole = Orbit::from_camera(&Camera::frame_box(min, max, UP, aspect));
                let size = bounds.figure_size;
                let centre = (min + max) * 0.5;
                let follow_distance = Orbit::from_camera(&Camera::frame_box(
                    centre - size * 0.5,
                    centre + size * 0.5,
                    UP,
                    aspect,
                ))
                .distance;
                (min, max, whole, follow_distance)
            }
            Shown::Crowd(c) => {
                let duration = c.scene.duration();
                let times: Vec<f64> = (0..=CROWD_BOX_SAMPLES)
                    .map(|i| duration * i as f64 / CROWD_BOX_SAMPLES as f64)
                    .collect();
                let (min, max) = c.scene.box_over(&times);
                let whole = Orbit::from_camera(&Camera::frame_box(min, max, UP, aspect));
                (min, max, whole, whole.distance)
            }
        };
        let ground = Ground::under_box(min, max, UP);
        let reach = ground.half_extent * 1.5 + (max - min).length();
        let mut file_name = args.rig.file.file_name().map_or_else(
            || args.rig.file.display().to_string(),
            |n| n.to_string_lossy().into_owned(),
        );
        if !args.more.is_empty() {
            file_name.push_str(&format!(" + {} more", args.more.len()));
        }
        let blend = match &shown {
            Shown::Figure(rig) => super::blend_mode(args.blend, rig),
            Shown::Crowd(c) => c.scene.baked.mode,
        };
        let mut app = App {
            blend,
            player: Player {
                seconds: 0.0,
                playing: true,
                speed: args.speed,
                last: Instant::now(),
            },
            orbit: whole,
            whole,
            follow_distance,
            follow: false,
            bones: args.bones,
            ground: (!args.no_ground).then_some(ground),
            reach,
            joints: Vec::new(),
            cursor: None,
            orbiting: false,
            panning: false,
            presented: 0,
            recent: VecDeque::new(),
            last_title: Instant::now(),
            screenshots: Vec::new(),
            minimised: false,
            note: None,
            pressed: 0,
            running: None,
            error: None,
            file_name,
            shown,
            args,
        };
        if app.args.follow {
            app.toggle_follow();
        }
        app
    }

    /// Opens the window and builds everything the GPU needs, once.
    fn open(&mut self, event_loop: &ActiveEventLoop) -> Result<(), super::Error> {
        let Size { width, height } = self.args.size;
        let attributes = Window::default_attributes()
            .with_title(format!("vkskin — {}", self.file_name))
            .with_inner_size(PhysicalSize::new(width, height));
        let window = event_loop
            .create_window(attributes)
            .map_err(|e| format!("cannot open a window: {e}"))?;
        let size = window.inner_size();
        let options = self
            .args
            .gpu
            .options(size.width.max(1), size.height.max(1), Skinning::Gpu);
        // SAFETY: the window outlives the renderer: `Running` keeps it, and `teardown` destroys
        // the renderer before the window is dropped.
        let mut renderer = unsafe { Renderer::new_for_window(&options, &window) }?;
        let setup = (|| -> Result<Option<Swapchain>, super::Error> {
            let rig = match &self.shown {
                Shown::Figure(rig) => rig,
                Shown::Crowd(c) => {
                    // POI: a crowd's one-time uploads: the ground, every level of detail, the
                    // baked clips (as `render --crowd`).
                    renderer.set_ground(self.ground.as_ref())?;
                    upload_crowd(&mut renderer, &c.scene, c.path)?;
                    if let Some(pass) = renderer.crowd_mut() {
                        pass.culling = !self.args.crowd.no_cull;
                    }
                    return Ok(Swapchain::new(renderer.context(), size.width, size.height)?);
                }
            };
            // POI: the one-time upload of the joint-space vertices, the triangles and the bones.
            renderer.upload_mesh(rig.vertices(), rig.indices(), rig.joint_count())?;
            renderer.set_ground(self.ground.as_ref())?;
            renderer.set_bones(Some(&rig.bone_lines()))?;
            renderer.show_bones(self.bones);
            // The blended vertices go up whatever the first mode, so that M can switch modes
            // without a new upload.
            // (A rig the blended format cannot hold, past 65,536 joints, stays rigid.)
            let uploaded = match rig.blend_vertices(self.blend) {
                Ok(v) => renderer
                    .upload_blend(&v, rig.joint_from_bind())
                    .map_err(super::Error::from),
                Err(e) => Err(e.into()),
            };
            match uploaded {
                Err(e) if self.blend != BlendMode::Rigid => return Err(e),
                Err(e) => eprintln!("warning: {e}; the viewer stays rigid (M cannot switch)"),
                Ok(()) => {}
            }
            renderer.set_blend(self.blend)?;
            Ok(Swapchain::new(renderer.context(), size.width, size.height)?)
        })();
        let swapchain = match setup {
            Ok(s) => s,
            Err(e) => {
                renderer.destroy();
                return Err(e);
            }
        };
        if let Some(s) = &swapchain {
            // On failure, tear down what was made (swapchain before the renderer that owns the
            // surface) instead of leaking it.
            if let Err(e) = renderer.resize(s.extent().width, s.extent().height) {
                if let Some(s) = swapchain {
                    s.destroy(renderer.context());
                }
                renderer.destroy();
                return Err(e.into());
            }
        }
        let validation = if renderer.validation_active() {
            ", validation on"
        } else {
            ""
        };
        match &self.shown {
            Shown::Figure(rig) => outln!(
                "viewing {} on `{}`{validation} ({} vertices, {} triangles, {} joints)\n  Space \
                 play/pause, ←/→ step, +/− speed, R restart, B bones, J joint colours, M blend \
                 mode, F follow, S screenshot, Esc quit; drag orbits, right-drag pans, wheel zooms",
                vkskin::input::shown_path(&self.args.rig.file),
                renderer.device_info().name,
                rig.vertices().len(),
                rig.indices().len() / 3,
                rig.joint_count()
            )?,
            Shown::Crowd(c) => {
                let levels: Vec<String> = c
                    .scene
                    .levels
                    .iter()
                    .map(|r| (r.indices().len() / 3).to_string())
                    .collect();
                outln!(
                    "viewing a crowd of {} playing {} on `{}`{validation} ({} triangles each by \
                     level of detail, {} joints, {} path, {}, culling {})\n  Space play/pause, \
                     ←/→ step, +/− speed, R restart, J joint colours, C culling, S screenshot, Esc quit; drag \
                     orbits, right-drag pans, wheel zooms",
                    c.scene.crowd.len(),
                    self.file_name,
                    renderer.device_info().name,
                    levels.join("/"),
                    c.scene.rig().joint_count(),
                    c.path.name(),
                    self.blend.name(),
                    if self.args.crowd.no_cull { "off" } else { "on" },
                )?
            }
        }
        self.player.last = Instant::now();
        self.running = Some(Running {
            renderer,
            stale: swapchain.is_none(),
            swapchain,
            window,
        });
        Ok(())
    }

    /// One frame: wait for a free slot, acquire, pose, submit, present.
    fn frame(&mut self, event_loop: &ActiveEventLoop) -> Result<(), super::Error> {
        if self.running.is_none() {
            return Ok(());
        }
        let presses: Vec<String> = self
            .args
            .press_at
            .iter()
            .filter(|p| p.frames == self.presented && self.pressed < self.presented + 1)
            .map(|p| p.key.clone())
            .collect();
        if !presses.is_empty() {
            self.pressed = self.presented + 1;
            for key in &presses {
                self.press(key, event_loop);
            }
            if presses.iter().any(|k| k == "Esc") {
                return Ok(());
            }
        }
        let Some(run) = self.running.as_mut() else {
            return Ok(());
        };
        if run.stale {
            // A screenshot still in flight would be dropped by the resize: collect it first.
            for f in run.renderer.finish()? {
                deliver(&mut self.screenshots, f)?;
            }
            let size = run.window.inner_size();
            let ctx = run.renderer.context();
            let ready = match &mut run.swapchain {
                Some(s) => s.recreate(ctx, size.width, size.height)?,
                None => match Swapchain::new(ctx, size.width, size.height)? {
                    Some(s) => {
                        run.swapchain = Some(s);
                        true
                    }
                    None => false,
                },
            };
            self.minimised = !ready;
            if !ready {
                return Ok(()); // no area: nothing to draw until the window is restored
            }
            let extent = run
                .swapchain
                .as_ref()
                .map(|s| s.extent())
                .unwrap_or_default();
            run.renderer.resize(extent.width, extent.height)?;
            run.stale = false;
        }
        let Some(swapchain) = run.swapchain.as_mut() else {
            return Ok(());
        };

        // 1. The slot of the frame FRAMES_IN_FLIGHT back: its fence, so its semaphore is free.
        if let Some(f) = run.renderer.wait_for_free_frame()? {
            deliver(&mut self.screenshots, f)?;
        }
        // 2. An image to draw onto.
        let frame_number = run.renderer.stats().frames_submitted;
        let Some((index, image)) = swapchain.acquire(frame_number)? else {
            run.stale = true;
            run.window.request_redraw();
            return Ok(());
        };
        // 3. The pose at this wall-clock time, and the camera.
        self.player.tick(self.shown.duration());
        if let Shown::Figure(rig) = &self.shown {
            // POI: per frame, only the joint matrices are computed (and written by the renderer).
            rig.palette_at_time(self.player.seconds, Wrap::Clamp, &mut self.joints);
            if self.follow {
                if let Some((a, b)) = rig.box_at(&self.joints) {
                    let c = (a + b) * 0.5;
                    self.orbit.target = Vec3::new(c.x, self.whole.target.y, c.z);
                }
            }
        }
        let extent = swapchain.extent();
        let camera = self
            .orbit
            .camera(extent.width as f32 / extent.height as f32, self.reach);
        let last = self.args.exit_after_frames == Some(self.presented + 1);
        if last {
            if let Some(path) = &self.args.screenshot {
                self.screenshots.push(Shot {
                    frame: frame_number,
                    path: path.clone(),
                    asked: true,
                });
            }
        }
        if self.args.screenshot_at == Some(self.presented) {
            self.screenshots.push(Shot {
                frame: frame_number,
                path: next_screenshot_path(Path::new(".")),
                asked: false,
            });
        }
        let read_back = self.screenshots.iter().any(|s| s.frame == frame_number);
        let finished = match &mut self.shown {
            Shown::Figure(_) => {
                run.renderer
                    .submit_frame_to(&self.joints, &camera, read_back, &image)?
            }
            Shown::Crowd(c) => {
                // POI: per frame, per member, 32 bytes (baked path): its clip, its time, its
                // placement; the GPU culls and draws.
                let seconds = self.player.seconds;
                let CrowdView { scene, scratch, .. } = &mut **c;
                run.renderer.crowd_frame(
                    |pass, slot| write_crowd(pass, slot, scene, seconds, scratch),
                    &camera,
                    read_back,
                    Some(&image),
                )?
            }
        };
        if let Some(f) = finished {
            deliver(&mut self.screenshots, f)?;
        }
        // 4. Show it.
        if swapchain.present(run.renderer.context(), index)? {
            run.stale = true;
        }
        self.presented += 1;

        // The title, a few times a second.
        let now = Instant::now();
        self.recent.push_back(now);
        while self
            .recent
            .front()
            .is_some_and(|t| now.duration_since(*t) > Duration::from_secs(1))
        {
            self.recent.pop_front();
        }
        if now.duration_since(self.last_title) > Duration::from_millis(250) || !self.player.playing
        {
            self.last_title = now;
            let text = title(
                &self.shown,
                &self.file_name,
                &self.player,
                self.recent.len(),
                self.blend,
                self.note,
                &run.renderer,
            );
            run.window.set_title(&text);
        }

        if let Some(n) = self.args.exit_after_frames {
            if let (Some(size), true) = (self.args.resize_to, self.presented == n.div_ceil(2)) {
                let _ = run
                    .window
                    .request_inner_size(PhysicalSize::new(size.width, size.height));
            }
            if self.presented >= n {
                for f in run.renderer.finish()? {
                    deliver(&mut self.screenshots, f)?;
                }
                event_loop.exit();
            }
        }
        Ok(())
    }

    fn current_frame(&self) -> usize {
        self.shown.frame_at(self.player.seconds)
    }

    fn step(&mut self, forward: bool) {
        let (step, frames) = self.shown.frames();
        let n = frames.max(1);
        let f = self.current_frame();
        let f = if forward {
            (f + 1) % n
        } else {
            (f + n - 1) % n
        };
        self.player.playing = false;
        self.player.seconds = f as f64 * step;
    }

    /// "vkskin — walk.bvh — frame 12/239 — 0.40 s — 60 fps — paused — ×0.5 — linear"; a crowd
    /// adds its size, path, culling and the last finished frame's drawn and culled counts.
    fn title(&self, renderer: &Renderer) -> String {
        title(
            &self.shown,
            &self.file_name,
            &self.player,
            self.recent.len(),
            self.blend,
            self.note,
            renderer,
        )
    }

    fn toggle_follow(&mut self) {
        self.follow = !self.follow;
        self.orbit.pan = Vec3::ZERO;
        if self.follow {
            self.orbit.distance = self.follow_distance;
        } else {
            self.orbit.distance = self.whole.distance;
            self.orbit.target = self.whole.target;
        }
    }

    fn key(&mut self, event: &KeyEvent, event_loop: &ActiveEventLoop) -> Result<(), super::Error> {
        if event.state != ElementState::Pressed {
            return Ok(());
        }
        let arrows = matches!(
            event.logical_key,
            Key::Named(NamedKey::ArrowLeft | NamedKey::ArrowRight)
        );
        if event.repeat && !arrows {
            return Ok(());
        }
        let name = match &event.logical_key {
            Key::Named(NamedKey::Escape) => "Esc".to_string(),
            Key::Named(NamedKey::Space) => "Space".to_string(),
            Key::Named(NamedKey::ArrowLeft) => "Left".to_string(),
            Key::Named(NamedKey::ArrowRight) => "Right".to_string(),
            Key::Character(c) => c.to_lowercase(),
            _ => return Ok(()),
        };
        self.press(&name, event_loop);
        Ok(())
    }

    /// What a key does, by its name: "Esc", "Space", "Left", "Right", or the character in lower
    /// case ([`App::key`], and the `--press-at` test hook).
    fn press(&mut self, name: &str, event_loop: &ActiveEventLoop) {
        match name {
            "Esc" => event_loop.exit(),
            "Space" => self.player.playing = !self.player.playing,
            "Left" => self.step(false),
            "Right" => self.step(true),
            c => match c {
                "+" | "=" => self.player.speed = (self.player.speed * 2.0).min(16.0),
                "-" | "_" => self.player.speed = (self.player.speed * 0.5).max(1.0 / 16.0),
                "r" => self.player.seconds = 0.0,
                // A crowd has no bones overlay, one blend mode (baked at start), the colours it
                // was uploaded with and no one figure to follow: say so instead.
                "b" if self.shown.crowd().is_some() => {
                    self.note = Some(("B: no bones overlay for a crowd", Instant::now()));
                }
                "j" if self.shown.crowd().is_some() => {
                    if let Some(pass) = self.running.as_mut().and_then(|r| r.renderer.crowd_mut()) {
                        let next = match pass.color_mode() {
                            ColorMode::Clay => ColorMode::Joints,
                            ColorMode::Joints => ColorMode::Clay,
                        };
                        pass.set_color_mode(next);
                    }
                }
                "m" if self.shown.crowd().is_some() => {
                    self.note = Some(("M: a crowd keeps its blend mode (--blend)", Instant::now()));
                }
                "f" if self.shown.crowd().is_some() => {
                    self.note = Some(("F: no one figure to follow in a crowd", Instant::now()));
                }
                "c" => match self.running.as_mut().and_then(|r| r.renderer.crowd_mut()) {
                    Some(pass) => pass.culling = !pass.culling,
                    None => {
                        self.note = Some(("C: culling is for a crowd (--crowd N)", Instant::now()))
                    }
                },
                "b" => {
                    self.bones = !self.bones;
                    if let Some(run) = &mut self.running {
                        run.renderer.show_bones(self.bones);
                    }
                }
                "j" => {
                    if let Some(run) = &mut self.running {
                        let next = match run.renderer.color_mode() {
                            ColorMode::Clay => ColorMode::Joints,
                            ColorMode::Joints => ColorMode::Clay,
                        };
                        run.renderer.set_color_mode(next);
                    }
                }
                "m" => {
                    let next = match self.blend {
                        BlendMode::Rigid => BlendMode::Linear,
                        BlendMode::Linear => BlendMode::DualQuat,
                        BlendMode::DualQuat => BlendMode::Rigid,
                    };
                    if let Some(run) = &mut self.running {
                        match run.renderer.set_blend(next) {
                            Ok(()) => self.blend = next,
                            // Not a reason to stop viewing: say so and stay in this mode.
                            Err(e) => eprintln!("warning: {e}"),
                        }
                    }
                }
                "f" => self.toggle_follow(),
                "s" => {
                    let path = next_screenshot_path(Path::new("."));
                    let frame = self
                        .running
                        .as_ref()
                        .map_or(0, |r| r.renderer.stats().frames_submitted);
                    self.screenshots.push(Shot {
                        frame,
                        path,
                        asked: false,
                    });
                }
                _ => {}
            },
        }
        if let Some(run) = &self.running {
            let text = self.title(&run.renderer);
            run.window.set_title(&text);
        }
    }

    fn handle(
        &mut self,
        event_loop: &ActiveEventLoop,
        event: WindowEvent,
    ) -> Result<(), super::Error> {
        match event {
            WindowEvent::CloseRequested => event_loop.exit(),
            WindowEvent::Resized(_) => {
                if let Some(run) = &mut self.running {
                    run.stale = true;
                    run.window.request_redraw();
                }
            }
            WindowEvent::RedrawRequested => self.frame(event_loop)?,
            WindowEvent::KeyboardInput { event, .. } => self.key(&event, event_loop)?,
            WindowEvent::MouseInput { state, button, .. } => {
                let down = state == ElementState::Pressed;
                match button {
                    MouseButton::Left => self.orbiting = down,
                    MouseButton::Right | MouseButton::Middle => self.panning = down,
                    _ => {}
                }
            }
            WindowEvent::CursorMoved { position, .. } => {
                let p = Vec2::new(position.x as f32, position.y as f32);
                if let (Some(last), Some(run)) = (self.cursor, &self.running) {
                    if self.orbiting || self.panning {
                        let height = run.window.inner_size().height.max(1) as f32;
                        self.orbit
                            .drag(p - last, self.panning && !self.orbiting, height);
                    }
                }
                self.cursor = Some(p);
            }
            WindowEvent::CursorLeft { .. } => self.cursor = None,
            WindowEvent::MouseWheel { delta, .. } => {
                let steps = match delta {
                    MouseScrollDelta::LineDelta(_, y) => y,
                    MouseScrollDelta::PixelDelta(p) => p.y as f32 / 40.0,
                };
                let d = self.orbit.distance * 0.88f32.powf(steps);
                self.orbit.distance =
                    d.clamp(self.whole.distance * 0.02, self.whole.distance * 20.0);
            }
            _ => {}
        }
        Ok(())
    }

    /// Destroys the swapchain, then the renderer (context and surface last). The window is
    /// dropped after this.
    fn teardown(&mut self) -> Result<Clean, super::Error> {
        let Some(run) = self.running.take() else {
            return Ok(Clean {
                validated: false,
                messages: 0,
            });
        };
        let Running {
            mut renderer,
            swapchain,
            window,
            ..
        } = run;
        let finished = renderer.finish();
        if let Some(s) = swapchain {
            s.destroy(renderer.context());
        }
        let messages = renderer.validation_messages();
        let validated = renderer.validation_active();
        renderer.destroy();
        drop(window);
        for f in finished? {
            deliver(&mut self.screenshots, f)?;
        }
        Ok(Clean {
            validated,
            messages: messages.load(Ordering::SeqCst),
        })
    }
}

/// "vkskin — walk.bvh — frame 12/239 — 0.40 s — 60 fps — paused — ×0.5 — linear"; a crowd adds
/// its size, path, culling and the last finished frame's drawn and culled counts; a key's note
/// stays for [`NOTE_SECONDS`].
fn title(
    shown: &Shown,
    name: &str,
    player: &Player,
    fps: usize,
    blend: BlendMode,
    note: Option<(&str, Instant)>,
    renderer: &Renderer,
) -> String {
    let (_, frames) = shown.frames();
    let frame = shown.frame_at(player.seconds);
    let mut title = match shown.crowd() {
        None => format!("vkskin — {name}"),
        Some(c) => format!("vkskin — crowd of {} — {name}", c.scene.crowd.len()),
    };
    title.push_str(&format!(
        " — frame {frame}/{} — {:.2} s — {} fps",
        frames.saturating_sub(1),
        player.seconds,
        fps,
    ));
    if !player.playing {
        title.push_str(" — paused");
    }
    if player.speed != 1.0 {
        title.push_str(&format!(" — ×{}", player.speed));
    }
    title.push_str(&format!(" — {}", blend.name()));
    if let Some(c) = shown.crowd() {
        let culling = renderer.crowd().is_some_and(|p| p.culling);
        title.push_str(&format!(
            " — {} path — culling {}",
            c.path.name(),
            if culling { "on" } else { "off" }
        ));
        if let Some(counts) = renderer.stats().last.and_then(|s| s.crowd) {
            let drawn: Vec<String> = counts.drawn.iter().map(|d| d.to_string()).collect();
            title.push_str(&format!(
                " — drawn {} ({}) — culled {}",
                counts.total_drawn(),
                drawn.join("+"),
                counts.culled
            ));
        }
    }
    if let Some((note, at)) = note {
        if at.elapsed() < Duration::from_secs(NOTE_SECONDS) {
            title.push_str(" — ");
            title.push_str(note);
        }
    }
    title
}

/// A screenshot to take: the frame whose picture it is and where it goes.
struct Shot {
    frame: u64,
    path: PathBuf,
    /// `--screenshot`, the output the command was asked for: failing to write it is an error.
    /// Otherwise (the S key) a failure is one warning and the viewer goes on.
    asked: bool,
}

/// Saves a finished frame's picture where a screenshot asked for it.
fn deliver(screenshots: &mut Vec<Shot>, frame: FinishedFrame) -> Result<(), super::Error> {
    let Some(image) = frame.image else {
        return Ok(());
    };
    let mut i = 0;
    while i < screenshots.len() {
        if screenshots[i].frame == frame.stats.frame {
            let Shot { path, asked, .. } = screenshots.remove(i);
            if let Err(e) = vkskin::output::save_png(&path, &image) {
                if asked {
                    return Err(e.into());
                }
                eprintln!("warning: {e}; no screenshot taken, the viewer goes on");
                continue;
            }
            let shown = std::fs::canonicalize(&path).unwrap_or(path);
            outln!(
                "screenshot: {} ({}x{})",
                vkskin::input::shown_path(&shown),
                image.width(),
                image.height()
            )?;
        } else {
            i += 1;
        }
    }
    Ok(())
}

/// The one line for a window that cannot be opened: no display at all (say `xvfb-run`), or
/// winit's reason without the source path it carries.
fn no_window(e: winit::error::EventLoopError) -> super::Error {
    let set = |name: &str| std::env::var_os(name).is_some_and(|v| !v.is_empty());
    if !set("DISPLAY") && !set("WAYLAND_DISPLAY") && !set("WAYLAND_SOCKET") {
        return "no display to open a window on (neither DISPLAY nor WAYLAND_DISPLAY is set); \
                for headless use run it under a virtual X server: xvfb-run vkskin view ..."
            .into();
    }
    // winit writes "os error at /path/to/winit/src/...rs:LINE: the reason".
    let text = e.to_string();
    let reason = match text.find(".rs:") {
        Some(at) if text.starts_with("os error at ") => text[at + 4..]
            .split_once(": ")
            .map_or(text.as_str(), |(_, r)| r),
        _ => text.as_str(),
    };
    let display = std::env::var("DISPLAY").unwrap_or_default();
    format!(
        "cannot open a window ({reason}; DISPLAY={display:?}); is the display's server running? \
         For headless use: xvfb-run vkskin view ..."
    )
    .into()
}

/// `vkskin-screenshot-0001.png`, or the first number not yet taken, in `dir`.
fn next_screenshot_path(dir: &Path) -> PathBuf {
    (1..)
        .map(|n| dir.join(format!("vkskin-screenshot-{n:04}.png")))
        .find(|p| !p.exists())
        .expect("some number is free")
}

impl ApplicationHandler for App {
    fn resumed(&mut self, event_loop: &ActiveEventLoop) {
        if self.running.is_some() || self.error.is_some() {
            return;
        }
        if let Err(e) = self.open(event_loop) {
            self.error = Some(e);
            event_loop.exit();
        }
    }

    fn window_event(&mut self, event_loop: &ActiveEventLoop, _id: WindowId, event: WindowEvent) {
        if self.error.is_some() {
            return;
        }
        if let Err(e) = self.handle(event_loop, event) {
            self.error = Some(e);
            event_loop.exit();
        }
    }

    fn about_to_wait(&mut self, event_loop: &ActiveEventLoop) {
        // Draw continuously; FIFO presentation paces the loop to the display. Minimised, poll
        // slowly for the window to come back.
        let Some(run) = &self.running else { return };
        if self.minimised {
            event_loop.set_control_flow(ControlFlow::WaitUntil(
                Instant::now() + Duration::from_millis(100),
            ));
        } else {
            event_loop.set_control_flow(ControlFlow::Poll);
        }
        run.window.request_redraw();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn orbit_reproduces_the_framing_camera() {
        let framed = Camera::frame_box(
            Vec3::new(-1.0, 0.0, -0.5),
            Vec3::new(1.0, 1.8, 0.5),
            UP,
            1.5,
        );
        let orbit = Orbit::from_camera(&framed);
        let camera = orbit.camera(1.5, 10.0);
        assert!(camera.eye.abs_diff_eq(framed.eye, 1e-4));
        assert!(camera.view.abs_diff_eq(framed.view, 1e-4));
    }
}
