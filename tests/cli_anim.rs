//! The `info`, `pose` and `demo-bvh` commands as a user runs them: exit codes, one-line errors,
//! and the JSON shape other tools rely on.

mod common;

use std::process::Command;

fn vkskin(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_vkskin"))
        .args(args)
        .output()
        .expect("run vkskin")
}

fn walk() -> String {
    format!("{}/examples/walk.bvh", env!("CARGO_MANIFEST_DIR"))
}

#[test]
fn the_shipped_demo_clip_is_what_the_generator_makes() {
    let shipped = std::fs::read_to_string(walk()).unwrap();
    assert_eq!(
        shipped,
        vkskin::anim::demo::walk_bvh(2),
        "examples/walk.bvh is stale: run `cargo run -- demo-bvh -o examples/walk.bvh`"
    );
}

#[test]
fn the_demo_clip_loops_and_stands_upright() {
    let bvh = vkskin::anim::bvh::parse(vkskin::anim::demo::walk_bvh(1).as_bytes(), "demo").unwrap();
    assert!(bvh.warnings.is_empty());
    let clip = vkskin::anim::Clip::new(bvh, vkskin::anim::TranslationMode::Auto);
    assert_eq!(clip.skeleton.guess_up(), vkskin::anim::UpAxis::Y);
    let n = clip.frame_count();
    assert_eq!(clip.motion.row(0), clip.motion.row(n - 1));
    let (min, max) = clip.bounds();
    assert!(max.y - min.y > 150.0 && min.y > -10.0, "{min} {max}");
}

#[test]
fn info_describes_a_file() {
    let out = vkskin(&["info", &walk()]);
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    for needle in [
        "21 (1 root",
        "73 at",
        "up axis:     +Y",
        "LeftForeArm",
        "rotation order ZXY",
        "translation add",
        "bounds:",
    ] {
        assert!(text.contains(needle), "info lacks {needle:?}:\n{text}");
    }
}

#[test]
fn a_bad_file_is_one_line_on_stderr_and_exit_2() {
    let dir = std::env::temp_dir().join(format!("vkskin-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let bad = dir.join("bad.bvh");
    std::fs::write(
        &bad,
        "HIERARCHY\nROOT A\n{\n  OFFSET 0 0\n  CHANNELS 0\n}\n",
    )
    .unwrap();
    for args in [
        vec!["info", bad.to_str().unwrap()],
        vec!["pose", bad.to_str().unwrap(), "--json"],
        vec!["info", "/nonexistent.bvh"],
    ] {
        let out = vkskin(&args);
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(err.trim_end().lines().count(), 1, "{err}");
        assert!(out.stdout.is_empty());
    }
    let err = String::from_utf8_lossy(&vkskin(&["info", bad.to_str().unwrap()]).stderr).to_string();
    assert!(
        err.contains("bad.bvh:5:3: expected 3 numbers after OFFSET, found \"CHANNELS\""),
        "{err}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn pose_json_has_the_documented_shape() {
    let out = vkskin(&[
        "pose",
        &walk(),
        "--frame",
        "0",
        "--frame",
        "10",
        "--time",
        "0.5",
        "--json",
        "--matrices",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let joints = v["joints"].as_array().unwrap();
    assert_eq!(joints.len(), 21);
    assert_eq!(joints[0], "Hips");
    assert_eq!(v["frame_count"], 73);
    assert_eq!(v["translation"]["Hips"], "add");
    let frames = v["frames"].as_object().unwrap();
    assert_eq!(frames.keys().collect::<Vec<_>>(), ["0", "10"]);
    let f0 = frames["0"].as_array().unwrap();
    assert_eq!(f0.len(), 21);
    assert_eq!(f0[0].as_array().unwrap().len(), 3);
    assert!((f0[0][1].as_f64().unwrap() - 95.0).abs() < 1e-4);
    let m = v["matrices"]["10"].as_array().unwrap();
    assert_eq!(m.len(), 21);
    let m0 = m[0].as_array().unwrap();
    assert_eq!(m0.len(), 16);
    // Column-major: the translation is elements 12..15 and equals the position.
    for k in 0..3 {
        assert_eq!(m0[12 + k], v["frames"]["10"][0][k]);
    }
    assert_eq!(m0[15].as_f64(), Some(1.0));
    assert!(v["times"]["0.5"].is_array());
}

#[test]
fn pose_refuses_a_frame_out_of_range() {
    let out = vkskin(&["pose", &walk(), "--frame", "73", "--json"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("frame 73 is out of range"));
}

#[test]
fn pose_on_real_files_matches_the_reference() {
    let Some(assets) = common::assets("pose --json on the real files") else {
        return;
    };
    for path in common::asset_bvhs(&assets) {
        let stem = path.file_stem().unwrap().to_string_lossy().to_string();
        let reference: serde_json::Value = serde_json::from_str(
            &std::fs::read_to_string(assets.join("reference").join(format!("{stem}.json")))
                .unwrap(),
        )
        .unwrap();
        // With no --frame, pose prints the reference's frames: 0, n/3, 2n/3, n-1.
        let out = vkskin(&["pose", path.to_str().unwrap(), "--json"]);
        assert!(out.status.success(), "{stem}");
        let ours: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        assert_eq!(ours["joints"], reference["joints"], "{stem}");
        assert_eq!(ours["translation"], reference["translation"], "{stem}");
        let rf = reference["frames"].as_object().unwrap();
        let of = ours["frames"].as_object().unwrap();
        assert_eq!(
            of.keys().collect::<Vec<_>>(),
            rf.keys().collect::<Vec<_>>(),
            "{stem}"
        );
        let mut scale = 0.0f64;
        for p in rf.values().flat_map(|f| f.as_array().unwrap()) {
            for k in 0..3 {
                scale = scale.max(p[k].as_f64().unwrap().abs());
            }
        }
        for (key, frame) in rf {
            for (j, p) in frame.as_array().unwrap().iter().enumerate() {
                for k in 0..3 {
                    let d = (p[k].as_f64().unwrap() - of[key][j][k].as_f64().unwrap()).abs();
                    assert!(d <= 2e-4 * scale, "{stem} frame {key} joint {j}: {d}");
                }
            }
        }
    }
}
