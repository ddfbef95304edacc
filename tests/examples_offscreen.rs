//! `examples/offscreen.rs` as a reader runs it: under the validation layer, BVH → mannequin →
//! one PNG; the picture shows a figure, and the figure moves with the frame asked for.
//!
//! The example's `run` is compiled into this test (so `cargo test --test examples_offscreen`
//! alone checks it), and its program, which a whole `cargo test` builds next to the test
//! programs, is run as a user would.

use std::ffi::OsString;
use std::path::{Path, PathBuf};
use std::process::Command;

use vkskin::gpu::testing::CountingLogger;

#[allow(dead_code)]
#[path = "../examples/offscreen.rs"]
mod offscreen;

fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("vkskin-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("a temporary folder");
    dir
}

fn walk() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/walk.bvh")
}

/// The example's `run` on examples/walk.bvh at `frame`, under validation; gives the picture.
fn draw(frame: &str, out: &Path) -> image::RgbaImage {
    std::env::set_var("VKSKIN_VALIDATION", "1");
    let logger = CountingLogger::install();
    let before = logger.warnings();
    let args: Vec<OsString> = vec![walk().into(), out.into(), frame.into()];
    offscreen::run(args.into_iter()).expect("the example runs");
    assert_eq!(
        logger.warnings(),
        before,
        "warnings were logged (see stderr)"
    );
    image::open(out).expect("the PNG decodes").to_rgba8()
}

/// Pixels that differ clearly from the top-left corner (the background above the ground).
fn figure_pixels(image: &image::RgbaImage) -> usize {
    let background = image.get_pixel(0, 0).0;
    image
        .pixels()
        .filter(|p| {
            p.0.iter()
                .zip(&background)
                .map(|(a, b)| (*a as i32 - *b as i32).abs())
                .sum::<i32>()
                > 60
        })
        .count()
}

#[test]
fn the_offscreen_example_draws_the_walk_under_validation() {
    let dir = temp_dir("example");
    let first = draw("0", &dir.join("frame0.png"));
    assert_eq!(first.dimensions(), (640, 480));
    // The figure (and the ground under it) fills a fair part of a picture framed on it, and
    // not all of it.
    let shown = figure_pixels(&first) as f64 / (640.0 * 480.0);
    assert!(
        (0.02..0.9).contains(&shown),
        "{:.1}% of the picture",
        shown * 100.0
    );
    // Another frame is another pose: the pictures differ.
    let later = draw("20", &dir.join("frame20.png"));
    let changed = first
        .pixels()
        .zip(later.pixels())
        .filter(|(a, b)| a != b)
        .count();
    assert!(
        changed > 500,
        "only {changed} pixels changed between frames 0 and 20"
    );
    std::fs::remove_dir_all(&dir).ok();
}

/// The example's program, `target/<profile>/examples/offscreen`, or `None` where this run of
/// cargo did not build the examples (`cargo test --test examples_offscreen`).
fn example_program() -> Option<PathBuf> {
    let exe = std::env::current_exe().expect("the test knows its own path");
    let profile_dir = exe.parent()?.parent()?;
    let path = profile_dir
        .join("examples")
        .join(format!("offscreen{}", std::env::consts::EXE_SUFFIX));
    path.is_file().then_some(path)
}

#[test]
fn the_offscreen_program_writes_a_png_and_reports_errors_in_one_line() {
    let Some(program) = example_program() else {
        eprintln!("skipped: the example's program was not built (a whole `cargo test` builds it)");
        return;
    };
    let dir = temp_dir("example-program");
    let out = dir.join("walk.png");
    let result = Command::new(&program)
        .args([walk().as_os_str(), out.as_os_str()])
        .env("VKSKIN_VALIDATION", "1")
        .output()
        .expect("the example starts");
    let stderr = String::from_utf8_lossy(&result.stderr);
    assert!(
        result.status.success(),
        "exit {:?}: {stderr}",
        result.status
    );
    // Validation messages would come through the example's logger, on stderr.
    assert!(stderr.trim().is_empty(), "stderr: {stderr}");
    let image = image::open(&out).expect("the PNG decodes");
    assert_eq!((image.width(), image.height()), (640, 480));

    let result = Command::new(&program)
        .args(["no-such-file.bvh", "never.png"])
        .output()
        .expect("the example starts");
    assert_eq!(result.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&result.stderr);
    assert_eq!(stderr.lines().count(), 1, "{stderr}");
    assert!(stderr.contains("no-such-file.bvh"), "{stderr}");
    std::fs::remove_dir_all(&dir).ok();
}
