//! Keys and the mouse: what each key toggles or steps, `--press-at`'s keys, orbit and zoom;
//! and the window's title, which shows the state they change.
//!
//! Read next: `player.rs`.

use std::path::Path;
use std::time::{Duration, Instant};

use glam::{Vec2, Vec3};
use vkskin::gpu::{ColorMode, Renderer};
use vkskin::mesh::blend::BlendMode;
use winit::event::{ElementState, KeyEvent, MouseButton, MouseScrollDelta, WindowEvent};
use winit::event_loop::ActiveEventLoop;
use winit::keyboard::{Key, NamedKey};

use super::app::{App, NOTE_SECONDS};
use super::player::Player;
use super::shots::{next_screenshot_path, Shot};
use super::shown::Shown;

impl App {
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

    pub(super) fn toggle_follow(&mut self) {
        self.follow = !self.follow;
        self.orbit.pan = Vec3::ZERO;
        if self.follow {
            self.orbit.distance = self.follow_distance;
        } else {
            self.orbit.distance = self.whole.distance;
            self.orbit.target = self.whole.target;
        }
    }

    pub(super) fn key(
        &mut self,
        event: &KeyEvent,
        event_loop: &ActiveEventLoop,
    ) -> Result<(), crate::cli::Error> {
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
    pub(super) fn press(&mut self, name: &str, event_loop: &ActiveEventLoop) {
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
                            Ok(()) => {
                                self.blend = next;
                                // The shadow map holds the figure as the new mode skins it.
                                if let Shown::Figure(rig) = &self.shown {
                                    let b = rig.bounds(&[next]);
                                    run.renderer.set_shadow_casters(b.min, b.max);
                                }
                            }
                            // Not a reason to stop viewing: say so and stay in this mode.
                            Err(e) => {
                                eprintln!("warning: {}", crate::cli::hint::message(&e))
                            }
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

    pub(super) fn handle(
        &mut self,
        event_loop: &ActiveEventLoop,
        event: WindowEvent,
    ) -> Result<(), crate::cli::Error> {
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
}

/// "vkskin — walk.bvh — frame 12/239 — 0.40 s — 60 fps — paused — ×0.5 — linear"; a crowd adds
/// its size, path, culling and the last finished frame's drawn and culled counts; a key's note
/// stays for [`NOTE_SECONDS`].
pub(super) fn title(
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
