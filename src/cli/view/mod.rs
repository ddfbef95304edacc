//! `vkskin view FILE.bvh [--mesh M.obj]`: the figure in a window, playing at the clip's real
//! speed, to turn around with the mouse. `vkskin view FILE.bvh [MORE.bvh ...] --crowd N`: a
//! crowd of N characters instead (as `render --crowd` draws it, see `crate::cli::crowd`), drawn with
//! [`Renderer::crowd_frame`](vkskin::gpu::Renderer::crowd_frame) onto the window.
//!
//! The same flow as `render`: bind, prepare and upload once; per frame compute the joint
//! matrices, write them, draw. The window adds winit's event loop (input, resizes) and the
//! swapchain of `vkskin::gpu::window` (acquire, blit, present). Owns no Vulkan objects itself:
//! the [`Renderer`](vkskin::gpu::Renderer) and the [`Swapchain`](vkskin::gpu::Swapchain) do, and are destroyed here in reverse order (the
//! swapchain, then the renderer with its context and surface) before the window is dropped.
//!
//! Keys: Space play/pause, ←/→ one frame back/forward (pauses), +/− speed, R restart, B bones,
//! J joint colours, M blend mode (rigid → linear → dualquat), F follow, C culling (crowd), S
//! screenshot, Esc quit. Mouse: drag orbits, right-drag pans, wheel zooms. With a crowd, J
//! toggles the joint colours as for one figure, and B, M and F do nothing (the title says so):
//! the crowd's blend mode is baked when it is uploaded, and there is no one figure to follow.
//!
//! Read in this order:
//!
//! - this file: [`run`], the command: load, check, open the event loop, tear down.
//! - `args.rs`: the flags ([`Args`]) and the test hook `--press-at`.
//! - `shown.rs`: what is shown, one figure or a crowd, and its clip's length and frames.
//! - `app.rs`: the viewer's state, how winit drives it (resumed, window events, redraw), and
//!   the teardown in reverse order.
//! - `open.rs`: the window, the renderer and the swapchain, made once the loop runs.
//! - `frame.rs`: **one frame**: the clock, the palette, the draw, the present, the screenshots.
//! - `input.rs`: keys and the mouse; the window's title.
//! - `player.rs`: the playback clock (speed, pause, a frame back or forward).
//! - `orbit.rs`: the camera on a sphere around the figure, dragged and zoomed.
//! - `shots.rs`: screenshots: where each goes, saved when its frame is read back.

use vkskin::gpu::crowd::CrowdScratch;
use winit::event_loop::EventLoop;

use crate::cli::bind::load_rig;

mod app;
mod args;
mod frame;
mod input;
mod open;
mod orbit;
mod player;
mod shots;
mod shown;

use app::App;
pub use args::Args;
use open::no_window;
use shown::{CrowdView, Shown};

/// A crowd's box (the camera's framing and the ground) is taken at this many intervals over the
/// loop (every member's sphere at each of those times).
const CROWD_BOX_SAMPLES: usize = 8;

/// The most frames `--exit-after-frames` takes.
const MAX_FRAMES: u64 = 1_000_000;

pub fn run(args: Args) -> Result<(), crate::cli::Error> {
    crate::cli::check_range("--speed", args.speed, crate::cli::SPEEDS)?;
    if let Some(n) = args.exit_after_frames {
        crate::cli::check_range("--exit-after-frames", n, 1..=MAX_FRAMES)?;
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
        crate::cli::check_output_file(path, "a .png file")?;
    }
    if args.crowd.crowd.is_some() {
        args.gpu.crowd_shadow_raster()?;
    } else {
        args.gpu.shadow_raster(args.skinning)?;
    }
    let shown = if args.crowd.crowd.is_some() {
        let scene = crate::cli::crowd::scene(&args.rig, &args.more, &args.crowd, args.blend)?;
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
    crate::cli::lost_x::exit_on_lost_x_connection();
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

#[cfg(test)]
mod tests;
