//! A crowd with library calls only: BVH → a hundred characters → one PNG.
//!
//! ```text
//! cargo run --release --example crowd -- [FILE.bvh] [OUT.png] [N]
//! ```
//!
//! (defaults: `examples/walk.bvh`, `crowd.png`, 100). Read `examples/offscreen.rs` first: this
//! is the same program one level up. The character is loaded and bound once ([`Rig`]); the
//! crowd is laid out and its clip baked once ([`CrowdRig`]); the levels of detail and the baked
//! clip are uploaded once; a frame is then 32 bytes per character (its clip, time and place),
//! a culling dispatch and one indirect draw per level of detail. `VKSKIN_VALIDATION=1` turns
//! the validation layer on; any message it prints fails the run.

use std::ffi::OsString;
use std::path::PathBuf;
use std::process::ExitCode;

use vkskin::crowd::{CrowdOptions, CrowdPath, CrowdRig};
use vkskin::gpu::crowd::{upload_crowd, write_crowd, CrowdScratch};
use vkskin::gpu::{Camera, Ground, Renderer, RendererOptions};
use vkskin::mesh::blend::BlendMode;
use vkskin::rig::{Rig, RigOptions, UP};

const WIDTH: u32 = 960;
const HEIGHT: u32 = 540;
/// The moment drawn, in seconds from the crowd's start.
const SECONDS: f64 = 0.5;

fn main() -> ExitCode {
    log::set_logger(&StderrLogger).expect("no other logger in this program");
    log::set_max_level(log::LevelFilter::Warn);
    match run(std::env::args_os().skip(1)) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("crowd: {e}");
            ExitCode::from(2)
        }
    }
}

pub fn run(mut args: impl Iterator<Item = OsString>) -> Result<(), Box<dyn std::error::Error>> {
    let bvh = PathBuf::from(args.next().unwrap_or_else(|| "examples/walk.bvh".into()));
    let png = PathBuf::from(args.next().unwrap_or_else(|| "crowd.png".into()));
    let count: usize = match args.next() {
        Some(n) => n.to_string_lossy().parse()?,
        None => 100,
    };

    // 1. The character, once (as examples/offscreen.rs).
    let options = RigOptions::default();
    let rig = Rig::load(&bvh, &options)?;

    // 2. The crowd, once: where everybody stands, which clip each plays from when, facing
    //    where (a seed makes it the same every run); the mannequin's coarser levels of detail;
    //    the clip baked at every frame for the GPU.
    let crowd = CrowdOptions {
        count,
        spread: None,
        seed: 1,
    };
    let scene = CrowdRig::new(
        rig,
        Vec::new(),
        &options,
        &crowd,
        true,
        BlendMode::Rigid,
        CrowdPath::Baked,
    )
    .map_err(|e| e.to_string())?;

    // 3. A camera over everybody, and the ground.
    let (min, max) = scene.box_over(&[SECONDS]);
    let camera = Camera::frame_box(min, max, UP, WIDTH as f32 / HEIGHT as f32);
    let ground = Ground::under_box(min, max, UP);

    // 4. The GPU: the uploads once, then one frame: the 32-byte instances written, culled and
    //    drawn, read back. The renderer is destroyed on every path.
    let mut renderer = Renderer::new(&RendererOptions {
        width: WIDTH,
        height: HEIGHT,
        // VKSKIN_VALIDATION=1 turns the validation layer on: the program reads it, not the library.
        validation: vkskin::gpu::testing::validation_from_env(),
        ..RendererOptions::default()
    })?;
    let mut scratch = CrowdScratch::default();
    let drawn = renderer
        .set_ground(Some(&ground))
        .and_then(|()| upload_crowd(&mut renderer, &scene, CrowdPath::Baked))
        .and_then(|()| {
            renderer.crowd_frame(
                |pass, slot| write_crowd(pass, slot, &scene, SECONDS, &mut scratch),
                &camera,
                true,
                None,
            )
        })
        .and_then(|_| renderer.finish());
    let messages = renderer.validation_messages();
    renderer.destroy();
    let frame = drawn?.pop().ok_or("no frame came back")?;
    let seen = messages.load(std::sync::atomic::Ordering::SeqCst);
    if seen > 0 {
        return Err(format!("the validation layer reported {seen} problem(s)").into());
    }

    // 5. The picture, and what the culling pass counted.
    frame.image.ok_or("no picture came back")?.save(&png)?;
    let counts = frame.stats.crowd.unwrap_or_default();
    println!(
        "{}: {count} characters of {}, {} bytes written, drawn {:?} by level of detail, {} culled",
        png.display(),
        bvh.display(),
        frame.stats.bytes_written,
        counts.drawn,
        counts.culled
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
