//! The programs in `examples/` run, under validation, and succeed. `cargo test` builds the
//! examples (without running them) next to the test binaries, in `target/<profile>/examples/`.

use std::path::PathBuf;
use std::process::Command;

/// The built example `name`: `target/<profile>/examples/<name>`, beside this test's own
/// `target/<profile>/deps/` folder.
fn example(name: &str) -> PathBuf {
    let me = std::env::current_exe().expect("the test binary's path");
    let profile_dir = me
        .parent()
        .and_then(|deps| deps.parent())
        .expect("the test binary lives in target/<profile>/deps");
    let path = profile_dir
        .join("examples")
        .join(format!("{name}{}", std::env::consts::EXE_SUFFIX));
    assert!(
        path.is_file(),
        "{} is missing: cargo test builds examples, so run this through cargo test",
        path.display()
    );
    path
}

#[test]
fn own_device_renders_into_its_own_frame_under_validation() {
    let out = std::env::temp_dir().join(format!("vkskin-own-device-{}.png", std::process::id()));
    let run = Command::new(example("own_device"))
        .arg(&out)
        .env("VKSKIN_VALIDATION", "1")
        .output()
        .expect("run examples/own_device");
    let stdout = String::from_utf8_lossy(&run.stdout);
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert!(
        run.status.success(),
        "own_device failed ({}):\n{stdout}\n{stderr}",
        run.status
    );
    assert!(
        stdout.contains("validation on, silent"),
        "validation was not on: {stdout}"
    );
    assert!(
        !stderr.contains("validation:"),
        "validation messages:\n{stderr}"
    );
    let picture = image::open(&out).expect("the picture it wrote").to_rgba8();
    assert_eq!(picture.dimensions(), (256, 192));
    let _ = std::fs::remove_file(&out);
}

#[test]
fn the_crowd_example_draws_a_crowd_under_validation() {
    let out = std::env::temp_dir().join(format!("vkskin-crowd-{}.png", std::process::id()));
    let walk = format!("{}/examples/walk.bvh", env!("CARGO_MANIFEST_DIR"));
    let run = Command::new(example("crowd"))
        .args([walk.as_str(), out.to_str().unwrap(), "40"])
        .env("VKSKIN_VALIDATION", "1")
        .output()
        .expect("run examples/crowd");
    let stdout = String::from_utf8_lossy(&run.stdout);
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert!(
        run.status.success(),
        "crowd failed ({}):\n{stdout}\n{stderr}",
        run.status
    );
    assert!(stderr.is_empty(), "{stderr}");
    assert!(
        stdout.contains("40 characters") && stdout.contains("1280 bytes written"),
        "{stdout}"
    );
    let picture = image::open(&out).expect("the picture it wrote").to_rgba8();
    assert_eq!(picture.dimensions(), (960, 540));
    let _ = std::fs::remove_file(&out);
}
