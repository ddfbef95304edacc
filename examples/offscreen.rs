//! BVH → mannequin → one PNG, with library calls only: the smallest whole program vkskin makes.
//!
//! ```text
//! cargo run --release --example offscreen -- [FILE.bvh] [OUT.png] [FRAME]
//! ```
//!
//! (defaults: `examples/walk.bvh`, `offscreen.png`, frame 0). The steps are the whole method:
//! the character is loaded, bound and prepared once ([`Rig`]); its joint-space vertices are
//! uploaded once; a frame is then only a palette — one matrix per joint — and a draw.
//! `VKSKIN_VALIDATION=1` turns the validation layer on; any message it prints fails the run.

use std::ffi::OsString;
use std::path::PathBuf;
use std::process::ExitCode;

use vkskin::anim::Wrap;
use vkskin::gpu::{Camera, Ground, Renderer, RendererOptions};
use vkskin::mesh::blend::BlendMode;
use vkskin::rig::{Rig, RigOptions, UP};

const WIDTH: u32 = 640;
const HEIGHT: u32 = 480;

fn main() -> ExitCode {
    // The validation layer reports through `log`: show warnings and errors on stderr.
    log::set_logger(&StderrLogger).expect("no other logger in this program");
    log::set_max_level(log::LevelFilter::Warn);
    match run(std::env::args_os().skip(1)) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("offscreen: {e}");
            ExitCode::from(2)
        }
    }
}

/// The program, given its arguments (after the program's name).
pub fn run(mut args: impl Iterator<Item = OsString>) -> Result<(), Box<dyn std::error::Error>> {
    let bvh = PathBuf::from(args.next().unwrap_or_else(|| "examples/walk.bvh".into()));
    let png = PathBuf::from(args.next().unwrap_or_else(|| "offscreen.png".into()));
    let frame: usize = match args.next() {
        Some(f) => f.to_string_lossy().parse()?,
        None => 0,
    };

    // 1. The character, once: parse the BVH, turn it Y-up, build the mannequin around its
    //    rest pose, bind every vertex to a joint, move every vertex into its joint's space.
    let rig = Rig::load(&bvh, &RigOptions::default())?;
    for warning in rig.warnings() {
        eprintln!("warning: {warning}");
    }

    // 2. The pose: the palette at that frame, in the mesh's frame (mesh_from_joint per joint).
    let mut palette = Vec::new();
    let seconds = frame as f64 * rig.clip().frame_time();
    rig.palette_at_time(seconds, Wrap::Clamp, &mut palette);

    // 3. A camera that frames the posed figure, and the ground under it.
    //    The box holds every skinned vertex (rigid, as drawn here), from the palette alone:
    //    no vertex is skinned on the CPU to find it (mesh::bounds says how).
    let (min, max) = rig
        .skinned_box(&palette, BlendMode::Rigid)
        .ok_or("the mesh has no vertices")?;
    let camera = Camera::frame_box(min, max, UP, WIDTH as f32 / HEIGHT as f32);
    let ground = Ground::under_box(min, max, UP);

    // 4. The GPU: a device and an offscreen target, the mesh uploaded once, one frame drawn
    //    and read back. The renderer is destroyed on every path, errors included.
    let mut renderer = Renderer::new(&RendererOptions {
        width: WIDTH,
        height: HEIGHT,
        // VKSKIN_VALIDATION=1 turns the validation layer on: the program reads it, not the library.
        validation: vkskin::gpu::testing::validation_from_env(),
        ..RendererOptions::default()
    })?;
    let drawn = renderer
        .upload_mesh(rig.vertices(), rig.indices(), rig.joint_count())
        .and_then(|()| renderer.set_ground(Some(&ground)))
        .and_then(|()| renderer.render_frame(&palette, &camera));
    let messages = renderer.validation_messages();
    renderer.destroy();
    let image = drawn?;
    let seen = messages.load(std::sync::atomic::Ordering::SeqCst);
    if seen > 0 {
        return Err(format!("the validation layer reported {seen} problem(s)").into());
    }

    // 5. The picture.
    image.save(&png)?;
    println!(
        "{}: frame {frame} of {}, {} vertices, {} joints",
        png.display(),
        bvh.display(),
        rig.vertices().len(),
        rig.joint_count()
    );
    Ok(())
}

/// Prints `log` warnings and errors to stderr.
struct StderrLogger;

impl log::Log for StderrLogger {
    fn enabled(&self, metadata: &log::Metadata) -> bool {
        metadata.level() <= log::Level::Warn
    }
    fn log(&self, record: &log::Record) {
        if self.enabled(record.metadata()) {
            eprintln!("{}: {}", record.level(), record.args());
        }
    }
    fn flush(&self) {}
}
