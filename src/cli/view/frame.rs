//! One frame of the viewer, top to bottom: advance the clock, pose (the palette at the clip
//! time), write and draw through the renderer, blit onto the swapchain image and present,
//! recreate the swapchain when it went stale, save the screenshots whose frame came back.
//!
//! Read next: `input.rs`, what changes between frames.

use std::path::Path;
use std::time::{Duration, Instant};

use glam::Vec3;
use vkskin::anim::Wrap;
use vkskin::gpu::crowd::write_crowd;
use vkskin::gpu::Swapchain;
use winit::dpi::PhysicalSize;
use winit::event_loop::ActiveEventLoop;

use super::app::App;
use super::input::title;
use super::shots::{deliver, next_screenshot_path, Shot};
use super::shown::{CrowdView, Shown};

impl App {
    /// One frame: wait for a free slot, acquire, pose, submit, present.
    pub(super) fn frame(&mut self, event_loop: &ActiveEventLoop) -> Result<(), crate::cli::Error> {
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
            // POI 17: per frame, only the joint matrices are computed (and written by the renderer).
            rig.palette_at_time(self.player.seconds, Wrap::Clamp, &mut self.joints);
            if self.follow {
                // The box that holds the figure as the mode shown skins it, as `render` follows.
                if let Some((a, b)) = rig.figure_box(&self.joints, &[self.blend]) {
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
                // per frame, per member, 32 bytes (baked path): its clip, its time, its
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
}
