//! Opening the window once the event loop runs: the window, the renderer on its surface, the
//! upload of the mesh (or the crowd), the swapchain; and the one line for a window that
//! cannot be opened.
//!
//! Read next: `frame.rs`, what each redraw does with them.

use std::time::Instant;

use vkskin::gpu::crowd::upload_crowd;
use vkskin::gpu::{Renderer, Swapchain};
use vkskin::mesh::blend::BlendMode;
use winit::dpi::PhysicalSize;
use winit::event_loop::ActiveEventLoop;
use winit::window::Window;

use vkskin::options::Size;

use super::app::{App, Running};
use super::shown::Shown;

impl App {
    /// Opens the window and builds everything the GPU needs, once.
    pub(super) fn open(&mut self, event_loop: &ActiveEventLoop) -> Result<(), crate::cli::Error> {
        let Size { width, height } = self.args.size;
        let attributes = Window::default_attributes()
            .with_title(format!("vkskin — {}", self.file_name))
            .with_inner_size(PhysicalSize::new(width, height));
        let window = event_loop
            .create_window(attributes)
            .map_err(|e| format!("cannot open a window: {e}"))?;
        let size = window.inner_size();
        let options =
            self.args
                .gpu
                .options(size.width.max(1), size.height.max(1), self.args.skinning);
        // SAFETY: the window outlives the renderer: `Running` keeps it, and `teardown` destroys
        // the renderer before the window is dropped.
        let mut renderer = unsafe { Renderer::new_for_window(&options, &window) }?;
        crate::cli::render::shadows_note(&renderer, false);
        let setup = (|| -> Result<Option<Swapchain>, crate::cli::Error> {
            let rig = match &self.shown {
                Shown::Figure(rig) => rig,
                Shown::Crowd(c) => {
                    // a crowd's one-time uploads: the ground, every level of detail, the
                    // baked clips (as `render --crowd`).
                    renderer.set_ground(self.ground.as_ref())?;
                    upload_crowd(&mut renderer, &c.scene, c.path)?;
                    if let Some(pass) = renderer.crowd_mut() {
                        pass.culling = !self.args.crowd.no_cull;
                    }
                    return Ok(Swapchain::new(renderer.context(), size.width, size.height)?);
                }
            };
            // Who draws the shadow map (checked in `run`, before the window opened).
            renderer.set_shadow_raster(self.args.gpu.shadow_raster(self.args.skinning)?)?;
            // the one-time upload of the joint-space vertices, the triangles and the bones.
            renderer.upload_mesh(rig.vertices(), rig.indices(), rig.joint_count())?;
            renderer.set_ground(self.ground.as_ref())?;
            // The shadow map is fitted to the whole clip in the mode shown (M fits it again).
            let bounds = rig.bounds(&[self.blend]);
            renderer.set_shadow_casters(bounds.min, bounds.max);
            renderer.set_bones(Some(&rig.bone_lines()))?;
            renderer.show_bones(self.bones);
            // The blended vertices go up whatever the first mode, so that M can switch modes
            // without a new upload.
            // (A rig the blended format cannot hold, past 65,536 joints, stays rigid.)
            // On the compute path, a rig with more than four influences on some vertex uploads
            // its eight strongest (as `render`): the vertex path keeps four.
            let compute = renderer.pass().skinning() == vkskin::gpu::Skinning::Compute;
            let uploaded = match (compute, rig.blend8_vertices(self.blend)) {
                (true, Ok(Some((first, second)))) => renderer
                    .upload_blend8(&first, &second, rig.joint_from_bind())
                    .map_err(crate::cli::Error::from),
                (_, Err(e)) => Err(e.into()),
                _ => match rig.blend_vertices(self.blend) {
                    Ok(v) => renderer
                        .upload_blend(&v, rig.joint_from_bind())
                        .map_err(crate::cli::Error::from),
                    Err(e) => Err(e.into()),
                },
            };
            match uploaded {
                Err(e) if self.blend != BlendMode::Rigid => return Err(e),
                Err(e) => eprintln!(
                    "warning: {}; the viewer stays rigid (M cannot switch)",
                    crate::cli::hint::message(&*e)
                ),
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
}

/// The one line for a window that cannot be opened: no display at all (say `xvfb-run`), or
/// winit's reason without the source path it carries.
pub(super) fn no_window(e: winit::error::EventLoopError) -> crate::cli::Error {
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
