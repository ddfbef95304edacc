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

/// `vkskin ARGS > /dev/full`.
#[cfg(target_os = "linux")]
fn vkskin_to_dev_full(args: &[&str]) -> std::process::Output {
    let full = std::fs::OpenOptions::new()
        .write(true)
        .open("/dev/full")
        .expect("open /dev/full");
    Command::new(env!("CARGO_BIN_EXE_vkskin"))
        .args(args)
        .stdout(full)
        .output()
        .expect("run vkskin")
}

fn one_error_line(out: &std::process::Output, what: &str) -> String {
    let err = String::from_utf8_lossy(&out.stderr).to_string();
    assert_eq!(out.status.code(), Some(2), "{what}: {err}");
    assert_eq!(err.trim_end().lines().count(), 1, "{what}: {err}");
    assert!(err.starts_with("vkskin: "), "{what}: {err}");
    err
}

#[test]
#[cfg(target_os = "linux")]
fn info_on_a_device_that_never_ends_is_one_line() {
    let out = vkskin(&["info", "/dev/urandom"]);
    let err = one_error_line(&out, "info /dev/urandom");
    assert!(
        err.contains("/dev/urandom") && err.contains("not a regular file"),
        "{err}"
    );
    assert!(out.stdout.is_empty());
}

#[test]
#[cfg(target_os = "linux")]
fn a_full_stdout_is_one_error_line_not_a_panic() {
    let dir = std::env::temp_dir().join(format!("vkskin-full-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let out_bvh = dir.join("w.bvh");
    let w = walk();
    for args in [
        vec!["info", w.as_str()],
        vec!["pose", w.as_str()],
        vec!["pose", w.as_str(), "--json", "--matrices"],
        vec!["demo-bvh", "-o", out_bvh.to_str().unwrap()],
    ] {
        let out = vkskin_to_dev_full(&args);
        let err = one_error_line(&out, &format!("{args:?}"));
        assert!(
            err.contains("cannot write to standard output"),
            "{args:?}: {err}"
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn demo_bvh_refuses_cycle_counts_outside_its_limits() {
    let dir = std::env::temp_dir().join(format!("vkskin-cycles-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let out_bvh = dir.join("w.bvh");
    for cycles in ["0", "1001", "119304648", "99999999999"] {
        let out = vkskin(&[
            "demo-bvh",
            "--cycles",
            cycles,
            "-o",
            out_bvh.to_str().unwrap(),
        ]);
        let err = one_error_line(&out, cycles);
        assert!(err.contains("1 to 1000"), "{cycles}: {err}");
        assert!(!out_bvh.exists(), "{cycles}: a file was written");
    }
    // The largest allowed count is written whole: 1000 cycles of 36 frames, plus the first.
    let out = vkskin(&[
        "demo-bvh",
        "--cycles",
        "1000",
        "-o",
        out_bvh.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let bvh = vkskin::anim::bvh::load(&out_bvh).unwrap();
    assert_eq!(bvh.motion.frame_count, 36_001);
    let help = String::from_utf8_lossy(&vkskin(&["demo-bvh", "--help"]).stdout).to_string();
    assert!(help.contains("1 to 1000"), "{help}");
    let help = String::from_utf8_lossy(&vkskin(&["pose", "--help"]).stdout).to_string();
    assert!(help.contains("at most 100000"), "{help}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn pose_names_the_frame_and_joint_where_the_values_overflow() {
    let dir = std::env::temp_dir().join(format!("vkskin-huge-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    for (value, channel) in [("1e30", 7), ("3e38", 7), ("3e38", 0)] {
        let mut row = ["0"; 9];
        row[channel] = value;
        let text = format!(
            "HIERARCHY\nROOT Hips\n{{\n OFFSET 0 0 0\n CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n JOINT Leg\n {{\n  OFFSET 3e38 -1 0\n  CHANNELS 3 Zrotation Xrotation Yrotation\n  End Site\n  {{\n   OFFSET 0 -1 0\n  }}\n }}\n}}\nMOTION\nFrames: 3\nFrame Time: 0.1\n0 0 0 0 0 0 0 0 0\n0 0 0 0 0 0 0 0 0\n{}\n",
            row.join(" ")
        );
        let file = dir.join("huge.bvh");
        std::fs::write(&file, text).unwrap();
        for json in [true, false] {
            let mut args = vec!["pose", file.to_str().unwrap()];
            if json {
                args.push("--json");
            }
            let out = vkskin(&args);
            let err = one_error_line(&out, value);
            assert!(out.stdout.is_empty(), "{value}: output was printed");
            assert!(
                err.contains("huge.bvh: frame 2, joint \"Leg\""),
                "{value}: {err}"
            );
        }
        // The frames before are fine.
        let out = vkskin(&["pose", file.to_str().unwrap(), "--frame", "1", "--json"]);
        assert!(out.status.success(), "{value}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// `pose --json` as it was built before it streamed: a `serde_json` document in memory. The
/// streamed output must be these bytes.
fn pose_json_in_memory(file: &str, frames: &[usize], times: &[f64], with_matrices: bool) -> String {
    use serde_json::{json, Map, Value};
    use vkskin::anim::{Clip, TranslationMode, Wrap};
    let clip = Clip::new(
        vkskin::anim::bvh::load(std::path::Path::new(file)).unwrap(),
        TranslationMode::Auto,
    );
    let short = |x: f32| -> f64 { x.to_string().parse().unwrap() };
    let joints: Vec<&str> = clip
        .skeleton
        .joints
        .iter()
        .map(|j| j.name.as_str())
        .collect();
    let mut translation = Map::new();
    for (j, rule) in clip.skeleton.joints.iter().zip(&clip.rules) {
        if let Some(r) = rule {
            translation.insert(j.name.clone(), json!(r.name()));
        }
    }
    let (mut fm, mut tm, mut mm, mut tmm) = (Map::new(), Map::new(), Map::new(), Map::new());
    let mut world = Vec::new();
    for (key, is_frame, at) in frames
        .iter()
        .map(|&f| (f.to_string(), true, f as f64))
        .chain(times.iter().map(|&t| (t.to_string(), false, t)))
    {
        if is_frame {
            clip.world_at_frame(at as usize, &mut world);
        } else {
            clip.world_at_time(at, Wrap::Clamp, &mut world);
        }
        let p: Vec<[f64; 3]> = world
            .iter()
            .map(|m| m.w_axis.truncate().to_array().map(short))
            .collect();
        let m: Vec<[f64; 16]> = world.iter().map(|m| m.to_cols_array().map(short)).collect();
        if is_frame {
            fm.insert(key.clone(), json!(p));
            mm.insert(key, json!(m));
        } else {
            tm.insert(key.clone(), json!(p));
            tmm.insert(key, json!(m));
        }
    }
    let mut out = Map::new();
    out.insert("joints".into(), json!(joints));
    out.insert("frame_count".into(), json!(clip.frame_count()));
    out.insert("frame_time".into(), json!(clip.frame_time()));
    out.insert("translation".into(), Value::Object(translation));
    out.insert("frames".into(), Value::Object(fm));
    if !tm.is_empty() {
        out.insert("times".into(), Value::Object(tm));
    }
    if with_matrices {
        out.insert("matrices".into(), Value::Object(mm));
        if !tmm.is_empty() {
            out.insert("time_matrices".into(), Value::Object(tmm));
        }
    }
    format!("{}\n", Value::Object(out))
}

#[test]
fn streamed_pose_json_is_byte_for_byte_the_in_memory_document() {
    let w = walk();
    let mut files = vec![w.clone()];
    if let Some(assets) = common::assets("pose --json bytes on the real files") {
        files.extend(
            common::asset_bvhs(&assets)
                .into_iter()
                .map(|p| p.display().to_string()),
        );
    }
    for file in &files {
        let motion = vkskin::anim::bvh::load(std::path::Path::new(file))
            .unwrap()
            .motion;
        let n = motion.frame_count;
        let last = n.saturating_sub(1);
        // Times inside the clip (a time past the end is an error, as in render): a one-frame
        // clip has only time 0.
        let duration = last as f64 * motion.frame_time;
        let within = |ts: Vec<f64>| {
            ts.into_iter()
                .map(|t| t.min(duration))
                .collect::<Vec<f64>>()
        };
        for (frames, times, matrices) in [
            (
                vec![0usize, last, 0, last / 2],
                within(vec![0.05f64, 0.05, -0.0, 0.025]),
                true,
            ),
            (vec![last], vec![], false),
            (vec![0], within(vec![0.01]), false),
        ] {
            let mut args = vec!["pose".to_string(), file.clone(), "--json".into()];
            for f in &frames {
                args.extend(["--frame".into(), f.to_string()]);
            }
            for t in &times {
                args.extend(["--time".into(), t.to_string()]);
            }
            if matrices {
                args.push("--matrices".into());
            }
            let args: Vec<&str> = args.iter().map(String::as_str).collect();
            let out = vkskin(&args);
            assert!(out.status.success(), "{args:?}");
            let want = pose_json_in_memory(file, &frames, &times, matrices);
            assert!(
                out.stdout == want.as_bytes(),
                "{args:?}: the streamed JSON differs from the in-memory document"
            );
        }
    }
}

#[test]
fn a_pose_time_outside_the_clip_is_an_error_as_in_render() {
    let out = vkskin(&["pose", &walk(), "--time", "99"]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(err.contains("--time 99 is out of range"), "{err}");
    let ok = vkskin(&["pose", &walk(), "--time", "0.5"]);
    assert_eq!(ok.status.code(), Some(0));
}
