//! The round trip: a clip exported with `vkskin export` and played back from the file alone
//! (`vkskin render OUT.glb`, `vkskin pose OUT.glb`) is the clip. The pose at a frame and between
//! frames equals the BVH's within 1e-4 of the figure's height, and the picture of `render
//! CLIP.bvh --frame N` equals that of `render OUT.glb` at the same time within the golden
//! pictures' tolerance (`tests/gpu_clips.rs`). Under the validation layer.
//!
//! The built-in walk always; the CMU walk, and the walk retargeted onto the Godot man, when the
//! shared assets are there.

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;

use glam::Vec3;
use vkskin::anim::Wrap;
use vkskin::rig::{Rig, RigOptions};

fn scratch(name: &str) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(format!("export_roundtrip-{name}"));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("scratch dir");
    dir
}

fn vkskin(dir: &Path, args: &[&str]) -> String {
    let out = Command::new(env!("CARGO_BIN_EXE_vkskin"))
        .current_dir(dir)
        .env("VKSKIN_VALIDATION", "1")
        .args(args)
        .output()
        .expect("run vkskin");
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(0), "{args:?}: {err}");
    assert!(!err.contains("validation"), "{args:?}: {err}");
    String::from_utf8_lossy(&out.stdout).into_owned()
}

/// The golden pictures' tolerance: at most 0.25 % of the pixels more than 48 (of 255) apart in
/// some channel, and a mean difference under 1.0.
fn assert_same_picture(a: &Path, b: &Path) {
    let a_img = image::open(a).expect("picture").to_rgba8();
    let b_img = image::open(b).expect("picture").to_rgba8();
    assert_eq!(a_img.dimensions(), b_img.dimensions());
    let (mut sum, mut far) = (0u64, 0usize);
    for (p, q) in a_img.pixels().zip(b_img.pixels()) {
        let d = (0..3)
            .map(|k| (p[k] as i32 - q[k] as i32).unsigned_abs())
            .max()
            .unwrap_or(0);
        sum += d as u64;
        far += (d > 48) as usize;
    }
    let n = (a_img.width() * a_img.height()) as usize;
    let mean = sum as f64 / n as f64;
    assert!(
        far as f64 <= 0.0025 * n as f64 && mean <= 1.0,
        "{} and {} differ: mean {mean:.2}, {far} of {n} pixels far off",
        a.display(),
        b.display()
    );
    eprintln!(
        "{} = {}: mean {mean:.3}, {far} pixels far off",
        a.display(),
        b.display()
    );
}

/// `vkskin pose FILE --time t --json`'s positions at its first time.
fn pose_json(dir: &Path, file: &str, time: f64) -> Vec<Vec3> {
    let text = vkskin(dir, &["pose", file, "--time", &time.to_string(), "--json"]);
    let v: serde_json::Value = serde_json::from_str(&text).expect("pose --json");
    let frames = v["times"]
        .as_object()
        .or_else(|| v["frames"].as_object())
        .expect("times");
    let (_, positions) = frames.iter().next().expect("one time");
    positions
        .as_array()
        .expect("positions")
        .iter()
        .map(|p| {
            let p: Vec<f32> = p
                .as_array()
                .expect("xyz")
                .iter()
                .map(|x| x.as_f64().expect("number") as f32)
                .collect();
            Vec3::new(p[0], p[1], p[2])
        })
        .collect()
}

/// Exports `clip` (a file in `dir`) with `extra` flags, then compares the file's pose and
/// pictures with the clip's at `frames` and between two of them.
fn round_trip(dir: &Path, clip: &str, extra: &[&str], rig: &Rig, frames: &[usize]) {
    let mut args = vec!["export", clip, "-o", "out.glb"];
    args.extend_from_slice(extra);
    vkskin(dir, &args);
    let ft = rig.clip().frame_time();
    let (lo, hi) = rig.mesh().bounds();
    let height = hi.y - lo.y;
    let mut palette = Vec::new();
    let mut times: Vec<f64> = frames.iter().map(|&f| f as f64 * ft).collect();
    times.push((frames[0] as f64 + 0.5) * ft);
    for &t in &times {
        rig.palette_at_time(t, Wrap::Clamp, &mut palette);
        let back = pose_json(dir, "out.glb", t);
        assert_eq!(back.len(), palette.len(), "joints");
        for (j, (p, m)) in back.iter().zip(&palette).enumerate() {
            let d = (*p - m.w_axis.truncate()).length() / height;
            assert!(
                d <= 1e-4,
                "{clip}: t = {t}: joint {j} read back {d:.2e} of the height away ({p} vs {})",
                m.w_axis.truncate()
            );
        }
    }
    let mesh: Vec<&str> = extra
        .windows(2)
        .find(|w| w[0] == "--mesh")
        .map(|w| vec!["--mesh", w[1]])
        .unwrap_or_default();
    for &f in frames {
        let t = f as f64 * ft;
        let mut bvh_args = vec!["render", clip, "--frame"];
        let frame = f.to_string();
        bvh_args.push(&frame);
        bvh_args.extend_from_slice(&mesh);
        bvh_args.extend_from_slice(&["--blend", "linear", "--size", "320x180", "-o", "bvh.png"]);
        vkskin(dir, &bvh_args);
        let time = t.to_string();
        vkskin(
            dir,
            &[
                "render", "out.glb", "--time", &time, "--size", "320x180", "-o", "glb.png",
            ],
        );
        assert_same_picture(&dir.join("bvh.png"), &dir.join("glb.png"));
    }
}

#[test]
fn the_walk_comes_back_from_its_export() {
    let dir = scratch("walk");
    let text = vkskin::anim::demo::walk_bvh(2);
    std::fs::write(dir.join("walk.bvh"), &text).expect("write");
    let rig = Rig::load(&dir.join("walk.bvh"), &RigOptions::default()).expect("rig");
    round_trip(&dir, "walk.bvh", &[], &rig, &[0, 27]);
}

#[test]
fn real_clips_come_back_from_their_export() {
    let Some(assets) = common::assets("real_clips_come_back_from_their_export") else {
        return;
    };
    let dir = scratch("real");
    let walk = assets.join("bvh/pybvh__cmu_12_01_walk.bvh");
    std::fs::copy(&walk, dir.join("walk.bvh")).expect("copy");
    let rig = Rig::load(&walk, &RigOptions::default()).expect("rig");
    round_trip(&dir, "walk.bvh", &[], &rig, &[100, 300]);
    let godot = assets.join("mesh/godot-male-base-mesh/male_base_mesh.glb");
    std::fs::copy(&godot, dir.join("godot.glb")).expect("copy");
    let rig = Rig::load(
        &walk,
        &RigOptions {
            mesh: Some(dir.join("godot.glb")),
            ..RigOptions::default()
        },
    )
    .expect("rig");
    round_trip(&dir, "walk.bvh", &["--mesh", "godot.glb"], &rig, &[200]);
}
