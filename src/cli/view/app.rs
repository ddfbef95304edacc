//! The viewer's state ([`App`]) and how winit drives it: `resumed` opens the window,
//! window events go to the input, every redraw is a frame; the teardown destroys the GPU
//! objects in reverse order before the window is dropped.
//!
//! Read next: `open.rs`, what `resumed` makes.

use std::collections::VecDeque;
use std::sync::atomic::Ordering;
use std::time::{Duration, Instant};

use glam::{Mat4, Vec2};
use vkskin::gpu::camera::{Camera, Ground};
use vkskin::gpu::{Renderer, Swapchain};
use vkskin::mesh::blend::BlendMode;
use vkskin::rig::UP;
use winit::application::ApplicationHandler;
use winit::event::WindowEvent;
use winit::event_loop::{ActiveEventLoop, ControlFlow};
use winit::window::{Window, WindowId};

use super::args::Args;
use super::orbit::Orbit;
use super::player::Player;
use super::shots::{deliver, Shot};
use super::shown::Shown;
use super::CROWD_BOX_SAMPLES;

/// What exists once the window is open.
pub(super) struct Running {
    pub(super) renderer: Renderer,
    /// `None` while the window has no area (minimised).
    pub(super) swapchain: Option<Swapchain>,
    /// Set by a resize or a suboptimal present: recreate before the next frame.
    pub(super) stale: bool,
    /// Last in the struct: dropped after the GPU objects (which are destroyed explicitly).
    pub(super) window: Window,
}

/// The result of the teardown.
pub(super) struct Clean {
    pub(super) validated: bool,
    pub(super) messages: usize,
}

pub(super) struct App {
    pub(super) args: Args,
    pub(super) shown: Shown,
    /// FILE's name (and how many MORE a crowd plays).
    pub(super) file_name: String,
    pub(super) running: Option<Running>,
    pub(super) error: Option<crate::cli::Error>,
    pub(super) player: Player,
    pub(super) orbit: Orbit,
    /// The orbit that frames the whole path, and the one that frames the figure (follow).
    pub(super) whole: Orbit,
    pub(super) follow_distance: f32,
    pub(super) follow: bool,
    pub(super) bones: bool,
    /// Rigid, linear or dual quaternion skinning (M cycles).
    pub(super) blend: BlendMode,
    pub(super) ground: Option<Ground>,
    /// How far the ground reaches from the figure's centre (for the far plane).
    pub(super) reach: f32,
    pub(super) joints: Vec<Mat4>,
    pub(super) cursor: Option<Vec2>,
    pub(super) orbiting: bool,
    pub(super) panning: bool,
    /// Frames presented so far.
    pub(super) presented: u64,
    /// Present times within the last second, for the title's fps.
    pub(super) recent: VecDeque<Instant>,
    pub(super) last_title: Instant,
    /// Frame number → where its picture goes (S, and --screenshot).
    pub(super) screenshots: Vec<Shot>,
    /// Frames skipped because the window had no area (minimised).
    pub(super) minimised: bool,
    /// A key's one-line note for the title (a key that does nothing here), and when it came.
    pub(super) note: Option<(&'static str, Instant)>,
    /// `--press-at`: 1 + the frame count whose keys were last pressed (a frame that is not
    /// drawn, the swapchain being out of date, comes round again: its keys are pressed once).
    pub(super) pressed: u64,
}

/// How long a key's note stays in the title.
pub(super) const NOTE_SECONDS: u64 = 3;

impl App {
    pub(super) fn new(args: Args, shown: Shown) -> App {
        // The camera frames the whole path; the ground lies under all of it (as `render` does).
        // A crowd: everybody over the whole of the longest clip (the player's loop).
        let aspect = args.size.aspect();
        let blend = match &shown {
            Shown::Figure(rig) => crate::cli::blend_mode(args.blend, rig),
            Shown::Crowd(c) => c.scene.baked.mode,
        };
        let (min, max, whole, follow_distance) = match &shown {
            Shown::Figure(rig) => {
                // The box that holds every vertex in the first mode shown (as `render`); M
                // switches modes without moving the camera, whose margin takes the difference.
                let bounds = rig.bounds(&[blend]);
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
}

impl App {
    /// Destroys the swapchain, then the renderer (context and surface last). The window is
    /// dropped after this.
    pub(super) fn teardown(&mut self) -> Result<Clean, crate::cli::Error> {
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
