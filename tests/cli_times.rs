//! Times on the command line against the clip's duration as vkskin prints it.

use std::process::Command;

fn walk() -> String {
    format!("{}/examples/walk.bvh", env!("CARGO_MANIFEST_DIR"))
}

fn vkskin(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_vkskin"))
        .args(args)
        .output()
        .expect("run vkskin")
}

fn scratch(name: &str) -> String {
    let dir = std::env::temp_dir().join(format!("vkskin-times-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("scratch folder");
    dir.join(name).display().to_string()
}

/// The walk has 73 frames at 0.0333333 s: it lasts 2.3999976 s, and `info` and the range
/// message both print 2.4. `--time 2.4` was refused with "the clip's times are 0 to 2.4 s": the
/// limit as printed must be accepted, and it is the last frame.
#[test]
fn the_duration_as_printed_is_a_valid_time_and_the_last_frame() {
    let walk = walk();
    let info = String::from_utf8_lossy(&vkskin(&["info", &walk]).stdout).to_string();
    assert!(info.contains("duration 2.400 s"), "{info}");
    let (at_time, at_frame) = (scratch("t.obj"), scratch("f.obj"));
    let run = vkskin(&["skin", &walk, "--time", "2.4", "-o", &at_time]);
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let run = vkskin(&["skin", &walk, "--frame", "72", "-o", &at_frame]);
    assert!(run.status.success());
    assert_eq!(
        std::fs::read(&at_time).expect("t.obj"),
        std::fs::read(&at_frame).expect("f.obj"),
        "--time 2.4 is the last frame"
    );
    let run = vkskin(&["pose", &walk, "--time", "2.4"]);
    assert!(run.status.success());
    // Half a frame past the end is past the end.
    let run = vkskin(&["skin", &walk, "--time", "2.42", "-o", &at_time]);
    let err = String::from_utf8_lossy(&run.stderr);
    assert_eq!(run.status.code(), Some(2), "{err}");
    assert!(err.contains("the clip's times are 0 to 2.4 s"), "{err}");
}

/// A clip of 1e-6 s frames lasts 7.2e-5 s: the message said "0 to 0.0001 s", a limit that the
/// same message then refused.
#[test]
fn a_short_clip_s_range_is_printed_with_its_digits() {
    let bvh = std::fs::read_to_string(walk())
        .expect("walk.bvh")
        .replace("Frame Time: 0.0333333", "Frame Time: 0.000001");
    let path = scratch("fast.bvh");
    std::fs::write(&path, bvh).expect("fast.bvh");
    let run = vkskin(&["pose", &path, "--time", "0.00009"]);
    let err = String::from_utf8_lossy(&run.stderr);
    assert_eq!(run.status.code(), Some(2), "{err}");
    assert!(err.contains("0 to 7.2e-5 s"), "{err}");
    let run = vkskin(&["pose", &path, "--time", "7.2e-5"]);
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
}
