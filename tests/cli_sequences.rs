//! What a user met trying issue 18's outputs (a fresh-eyes trial), kept from coming back:
//!
//! - `-o DIR/` that cannot be a folder (a file in the way, a place nothing can be made) is one
//!   line, exit 2, before any GPU work: no renderer is made and dropped (which logged every
//!   buffer as leaked, a hundred lines before the real one).
//! - `--motion-vectors` sequences leave no motion picture of an older sequence beside a frame
//!   it was not made for: a shorter one removes the older tail, one without motion vectors all
//!   of them (their own manifest, `.vkskin-motion`, like the frames').
//! - `render --stats` on a clip prints each picture's skinned box, and on `--skinning cpu` says
//!   the bytes are the skinned vertices.
//!
//! Every render runs under the validation layer (`VKSKIN_VALIDATION=1`).

use std::path::PathBuf;
use std::process::{Command, Output};

fn walk() -> String {
    format!("{}/examples/walk.bvh", env!("CARGO_MANIFEST_DIR"))
}

fn scratch(name: &str) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(format!("cli_sequences-{name}"));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("scratch dir");
    dir
}

fn vkskin(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_vkskin"))
        .args(args)
        .env("VKSKIN_VALIDATION", "1")
        .env("VKSKIN_LOG", "warn")
        .output()
        .expect("run vkskin")
}

fn names(dir: &std::path::Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .expect("read dir")
        .map(|e| e.expect("entry").file_name().to_string_lossy().into_owned())
        .filter(|n| !n.starts_with('.'))
        .collect();
    v.sort();
    v
}

#[test]
fn a_folder_that_cannot_be_made_is_one_line_before_any_gpu_work() {
    let dir = scratch("folders");
    let file = dir.join("afile");
    std::fs::write(&file, b"not a folder").expect("write");
    let walk = walk();
    for (out, says) in [
        (format!("{}/", file.display()), "it is a file, not a folder"),
        (
            format!("{}/sub/", file.display()),
            "cannot create the folder",
        ),
        ("/proc/vkskin-nope/".to_string(), "cannot create the folder"),
    ] {
        let o = vkskin(&["render", &walk, "--frames", "0..1", "-o", &out]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{out}: {err}");
        assert_eq!(err.trim_end().lines().count(), 1, "{out}: {err}");
        assert!(
            err.contains(says) && err.contains(out.as_str()),
            "{out}: {err}"
        );
        assert!(!String::from_utf8_lossy(&o.stdout).contains("wrote"));
        // With --crowd too (its own path to the same staging).
        let o = vkskin(&[
            "render", &walk, "--crowd", "2", "--frames", "0..1", "-o", &out,
        ]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{out}: {err}");
        assert_eq!(err.trim_end().lines().count(), 1, "crowd {out}: {err}");
    }
    assert_eq!(std::fs::read(&file).expect("read"), b"not a folder");
}

#[test]
fn no_older_motion_picture_stays_beside_a_newer_frame() {
    let dir = scratch("motion");
    let out = format!("{}/", dir.join("seq").display());
    let walk = walk();
    let small = ["--size", "96x54", "--msaa", "1"];
    let render = |frames: &str, motion: bool| {
        let mut args = vec![
            "render",
            walk.as_str(),
            "--frames",
            frames,
            "-o",
            out.as_str(),
        ];
        args.extend(small);
        if motion {
            args.push("--motion-vectors");
        }
        let o = vkskin(&args);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        names(&dir.join("seq"))
    };
    let five = render("0..4", true);
    assert_eq!(five.len(), 10, "{five:?}");
    // Shorter, with motion vectors: the older tail goes, motion pictures too.
    let two = render("0..1", true);
    assert_eq!(
        two,
        [
            "frame_0001.png",
            "frame_0002.png",
            "motion_0001.png",
            "motion_0002.png"
        ]
    );
    // The same length without them: no motion picture is left beside the new frames.
    let plain = render("0..1", false);
    assert_eq!(plain, ["frame_0001.png", "frame_0002.png"]);
    // A user's own motion_0001.png (no manifest lists it as ours) is left alone.
    std::fs::write(dir.join("seq/motion_0009.png"), b"mine").expect("write");
    let again = render("0..1", false);
    assert!(again.contains(&"motion_0009.png".to_string()), "{again:?}");
}

#[test]
fn stats_on_a_clip_print_each_pictures_skinned_box_and_cpu_bytes_add_up() {
    let dir = scratch("stats");
    let walk = walk();
    let gif = dir.join("s.gif");
    let o = vkskin(&[
        "render",
        &walk,
        "--frames",
        "0..2",
        "--size",
        "96x54",
        "--stats",
        "-o",
        gif.to_str().expect("utf-8"),
    ]);
    let said = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(said.matches("skinned box (").count(), 3, "{said}");
    let png = dir.join("c.png");
    let o = vkskin(&[
        "render",
        &walk,
        "--frame",
        "1",
        "--size",
        "96x54",
        "--stats",
        "--skinning",
        "cpu",
        "--shadows",
        "off",
        "-o",
        png.to_str().expect("utf-8"),
    ]);
    let said = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    // "N bytes written to GPU memory (V skinned vertices × 16 = N, ...": the sum is the total.
    let line = said
        .lines()
        .find(|l| l.contains("bytes written to GPU memory"))
        .unwrap_or_else(|| panic!("{said}"));
    let total: u64 = line
        .split_whitespace()
        .nth(2)
        .and_then(|w| w.parse().ok())
        .unwrap_or_else(|| panic!("{line}"));
    assert!(line.contains("skinned vertices × 16"), "{line}");
    assert!(line.contains(&format!("= {total},")), "{line}");
}
