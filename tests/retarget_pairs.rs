//! The measured pairs: a real clip retargeted onto a real character's skeleton, judged
//! from the two files' joint positions only (the written BVH read back), never from the
//! retargeter's own numbers:
//! - every limb bone's world direction (upper arm, forearm, thigh, shin, both sides; hips →
//!   head) against the source's, after one global rotation fitted over the whole clip: median
//!   ≤ 1°, 95th percentile ≤ 3°, max ≤ 10°;
//! - every bone's length constant over the clip to 1e-4 (relative);
//! - the hips' path the source's times one scale (fitted) within 15 % of the legs' ratio, off
//!   by at most 5 % of the character's height.

mod common;

use std::path::Path;

use glam::{DMat3, DVec3, Mat4, Vec3};
use vkskin::anim::{bvh, Clip, Skeleton, TranslationMode};
use vkskin::retarget::{self, RetargetOptions};

/// The bones measured, as (from, to) joint names, in the order: left upper arm, left forearm,
/// right upper arm, right forearm, left thigh, left shin, right thigh, right shin, hips → head.
type Bones = [(&'static str, &'static str); 9];

const CMU: Bones = [
    ("LeftArm", "LeftForeArm"),
    ("LeftForeArm", "LeftHand"),
    ("RightArm", "RightForeArm"),
    ("RightForeArm", "RightHand"),
    ("LeftUpLeg", "LeftLeg"),
    ("LeftLeg", "LeftFoot"),
    ("RightUpLeg", "RightLeg"),
    ("RightLeg", "RightFoot"),
    ("Hips", "Head"),
];
const DAZ: Bones = [
    ("lShldr", "lForeArm"),
    ("lForeArm", "lHand"),
    ("rShldr", "rForeArm"),
    ("rForeArm", "rHand"),
    ("lThigh", "lShin"),
    ("lShin", "lFoot"),
    ("rThigh", "rShin"),
    ("rShin", "rFoot"),
    ("hip", "head"),
];
const GODOT: Bones = [
    ("upper_arm.L", "forearm.L"),
    ("forearm.L", "hand.L"),
    ("upper_arm.R", "forearm.R"),
    ("forearm.R", "hand.R"),
    ("thigh.L", "shin.L"),
    ("shin.L", "foot.L"),
    ("thigh.R", "shin.R"),
    ("shin.R", "foot.R"),
    ("spine", "spine.005"),
];
const MH2BOT: Bones = [
    ("upperarm.L", "forearm.L"),
    ("forearm.L", "hand.L"),
    ("upperarm.R", "forearm.R"),
    ("forearm.R", "hand.R"),
    ("upperleg.L", "lowerleg.L"),
    ("lowerleg.L", "foot.L"),
    ("upperleg.R", "lowerleg.R"),
    ("lowerleg.R", "foot.R"),
    ("lowerbody", "head"),
];
const HM08: Bones = [
    ("upperarm01.L", "lowerarm01.L"),
    ("lowerarm01.L", "wrist.L"),
    ("upperarm01.R", "lowerarm01.R"),
    ("lowerarm01.R", "wrist.R"),
    ("upperleg01.L", "lowerleg01.L"),
    ("lowerleg01.L", "foot.L"),
    ("upperleg01.R", "lowerleg01.R"),
    ("lowerleg01.R", "foot.R"),
    ("root", "head"),
];
const ANATOMICAL: Bones = [
    ("LeftShoulder", "LeftElbow"),
    ("LeftElbow", "LeftWrist"),
    ("RightShoulder", "RightElbow"),
    ("RightElbow", "RightWrist"),
    ("LeftHip", "LeftKnee"),
    ("LeftKnee", "LeftAnkle"),
    ("RightHip", "RightKnee"),
    ("RightKnee", "RightAnkle"),
    ("Hips", "Head"),
];

/// Every frame's joint positions of a BVH text, as any reader would place them.
fn positions(text: &str, file: &str) -> (Skeleton, Vec<Vec<Vec3>>) {
    let clip = Clip::new(
        bvh::parse(text.as_bytes(), file).expect("parse"),
        TranslationMode::Auto,
    );
    let mut world: Vec<Mat4> = Vec::new();
    let frames = (0..clip.frame_count())
        .map(|f| {
            clip.world_at_frame(f, &mut world);
            world.iter().map(|m| m.w_axis.truncate()).collect()
        })
        .collect();
    (clip.skeleton.clone(), frames)
}

fn find(skeleton: &Skeleton, name: &str) -> usize {
    skeleton
        .find(name)
        .unwrap_or_else(|| panic!("no joint {name}"))
}

/// The rotation R minimising Σ |R·a − b|² over the pairs (Kabsch, by the polar decomposition
/// of the correlation matrix, computed by iteration: no SVD dependency).
fn fit_rotation(pairs: &[(DVec3, DVec3)]) -> DMat3 {
    let mut m = DMat3::ZERO;
    for (a, b) in pairs {
        m += DMat3::from_cols(*b * a.x, *b * a.y, *b * a.z);
    }
    // Polar decomposition: R = M (MᵀM)^(-1/2), by Newton's iteration R ← (R + R⁻ᵀ)/2.
    let mut r = m;
    for _ in 0..100 {
        let inv_t = r.inverse().transpose();
        r = (r + inv_t) * 0.5;
    }
    r
}

fn percentile(sorted: &[f64], p: f64) -> f64 {
    let k = ((sorted.len() - 1) as f64 * p).round() as usize;
    sorted[k]
}

/// Retargets `clip_file` onto `target` and checks the three measures; returns the direction
/// errors' (median, p95, max) in degrees.
fn check_pair(
    source_path: &Path,
    source_bones: &Bones,
    target: &Skeleton,
    target_name: &str,
    target_bones: &Bones,
) -> (f64, f64, f64) {
    let source_text = std::fs::read_to_string(source_path).expect("read");
    let source_name = source_path.display().to_string();
    let clip = Clip::new(
        bvh::parse(source_text.as_bytes(), &source_name).expect("parse"),
        TranslationMode::Auto,
    );
    let (out, _) = retarget::onto(
        &clip,
        &source_name,
        target,
        target_name,
        &RetargetOptions::default(),
    )
    .unwrap_or_else(|e| panic!("{e}"));
    let written = bvh::write::write(&out.skeleton, &out.motion);
    let (ss, sp) = positions(&source_text, &source_name);
    let (ts, tp) = positions(&written, "retargeted.bvh");
    assert_eq!(sp.len(), tp.len(), "same frames");
    assert_eq!(out.frame_time(), clip.frame_time(), "same frame time");

    let dirs = |s: &Skeleton, p: &[Vec3], bones: &Bones| -> Vec<DVec3> {
        bones
            .iter()
            .map(|(a, b)| (p[find(s, b)] - p[find(s, a)]).as_dvec3().normalize())
            .collect()
    };
    let mut pairs = Vec::new();
    for f in 0..sp.len() {
        let (a, b) = (
            dirs(&ss, &sp[f], source_bones),
            dirs(&ts, &tp[f], target_bones),
        );
        pairs.extend(a.into_iter().zip(b));
    }
    let r = fit_rotation(&pairs);
    let mut errors: Vec<f64> = pairs
        .iter()
        .map(|(a, b)| (r * *a).dot(*b).clamp(-1.0, 1.0).acos().to_degrees())
        .collect();
    for k in 0..9 {
        let mut e: Vec<f64> = pairs
            .iter()
            .skip(k)
            .step_by(9)
            .map(|(a, b)| (r * *a).dot(*b).clamp(-1.0, 1.0).acos().to_degrees())
            .collect();
        e.sort_by(f64::total_cmp);
        eprintln!(
            "  {:?}: median {:.3}° max {:.3}°",
            target_bones[k],
            percentile(&e, 0.5),
            e[e.len() - 1]
        );
    }
    errors.sort_by(f64::total_cmp);
    let (median, p95, max) = (
        percentile(&errors, 0.5),
        percentile(&errors, 0.95),
        errors[errors.len() - 1],
    );

    // Bone lengths: every joint's distance to its parent, over the frames.
    for j in 0..ts.len() {
        let Some(p) = ts.joints[j].parent else {
            continue;
        };
        let rest = tp[0][j].distance(tp[0][p]);
        for frame in &tp {
            let l = frame[j].distance(frame[p]);
            assert!(
                (l - rest).abs() <= 1e-4 * rest.max(1e-3) + 1e-5,
                "{source_name} -> {target_name}: bone {} changes length: {rest} -> {l}",
                ts.joints[j].name
            );
        }
    }

    // The hips' path: target − its start = k · R · (source − its start), k fitted.
    let (sh, th) = (find(&ss, source_bones[8].0), find(&ts, target_bones[8].0));
    let (s0, t0) = (sp[0][sh].as_dvec3(), tp[0][th].as_dvec3());
    let (mut num, mut den) = (0.0, 0.0);
    for f in 0..sp.len() {
        let a = r * (sp[f][sh].as_dvec3() - s0);
        let b = tp[f][th].as_dvec3() - t0;
        num += a.dot(b);
        den += a.dot(a);
    }
    let leg = |s: &Skeleton, p: &[Vec3], bones: &Bones| -> f64 {
        [4, 5, 6, 7]
            .iter()
            .map(|&k| {
                let (a, b) = bones[k];
                p[find(s, a)].distance(p[find(s, b)]) as f64
            })
            .sum::<f64>()
            / 2.0
    };
    let ratio = leg(&ts, &tp[0], target_bones) / leg(&ss, &sp[0], source_bones);
    let height = {
        let (lo, hi) = tp[0].iter().fold((Vec3::MAX, Vec3::MIN), |(lo, hi), &p| {
            (lo.min(p), hi.max(p))
        });
        (hi - lo).max_element() as f64
    };
    if den > 1e-12 {
        let k = num / den;
        assert!(
            (k / ratio - 1.0).abs() <= 0.15,
            "{source_name} -> {target_name}: the hips' path is scaled {k}, the legs' ratio is {ratio}"
        );
        let worst = (0..sp.len())
            .map(|f| {
                let a = r * (sp[f][sh].as_dvec3() - s0) * k;
                let b = tp[f][th].as_dvec3() - t0;
                (a - b).length()
            })
            .fold(0.0, f64::max);
        assert!(
            worst <= 0.05 * height,
            "{source_name} -> {target_name}: the hips' path is off by {worst} (height {height})"
        );
    }
    eprintln!(
        "{source_name} -> {target_name}: directions median {median:.3}°, p95 {p95:.3}°, max \
         {max:.3}°; legs' ratio {ratio:.3}; {} frames",
        sp.len()
    );
    assert!(
        median <= 1.0 && p95 <= 3.0 && max <= 10.0,
        "{source_name} -> {target_name}: directions median {median}°, p95 {p95}°, max {max}°"
    );
    (median, p95, max)
}

fn character(assets: &Path, file: &str) -> (Skeleton, String) {
    let path = assets.join("mesh").join(file);
    let c = vkskin::character::load(&path, &Default::default()).unwrap_or_else(|e| panic!("{e}"));
    (c.skeleton, path.display().to_string())
}

fn bvh_target(assets: &Path, file: &str) -> (Skeleton, String) {
    let path = assets.join("bvh").join(file);
    let b = bvh::load(&path).expect("load");
    (retarget::bvh_form(&b.skeleton), path.display().to_string())
}

#[test]
fn cmu_walk_onto_the_godot_man() {
    let Some(a) = common::assets("cmu walk -> godot") else {
        return;
    };
    let (t, n) = character(&a, "godot-male-base-mesh/male_base_mesh.glb");
    check_pair(
        &a.join("bvh/pybvh__cmu_12_01_walk.bvh"),
        &CMU,
        &t,
        &n,
        &GODOT,
    );
}

#[test]
fn daz_named_cmu_clip_onto_the_godot_man() {
    let Some(a) = common::assets("daz cmu -> godot") else {
        return;
    };
    let (t, n) = character(&a, "godot-male-base-mesh/male_base_mesh.glb");
    check_pair(
        &a.join("bvh/makehuman-hist__cmu_03_03_daz.bvh"),
        &DAZ,
        &t,
        &n,
        &GODOT,
    );
}

#[test]
fn mh2bot_idle_onto_the_godot_man() {
    let Some(a) = common::assets("mh2bot idle -> godot") else {
        return;
    };
    let (t, n) = character(&a, "godot-male-base-mesh/male_base_mesh.glb");
    check_pair(&a.join("bvh/mh2bot__idle1.bvh"), &MH2BOT, &t, &n, &GODOT);
}

#[test]
fn cmu_walk_onto_the_makehuman_body() {
    let Some(a) = common::assets("cmu walk -> hm08") else {
        return;
    };
    let (t, n) = character(&a, "makehuman-hm08/default.mhskel");
    check_pair(
        &a.join("bvh/pybvh__cmu_12_01_walk.bvh"),
        &CMU,
        &t,
        &n,
        &HM08,
    );
}

#[test]
fn anatomically_named_jumping_jacks_onto_mh2bot() {
    let Some(a) = common::assets("jumping jacks -> mh2bot") else {
        return;
    };
    let (t, n) = character(&a, "makehuman2-mh2bot/default.mhskel");
    check_pair(
        &a.join("bvh/animateddrawings__cmu1_jumping_jacks.bvh"),
        &ANATOMICAL,
        &t,
        &n,
        &MH2BOT,
    );
}

#[test]
fn fight02_onto_the_cmu_walks_skeleton() {
    let Some(a) = common::assets("fight02 -> cmu walk") else {
        return;
    };
    let (t, n) = bvh_target(&a, "pybvh__cmu_12_01_walk.bvh");
    check_pair(
        &a.join("bvh/makehuman-assets__fight02.bvh"),
        &HM08,
        &t,
        &n,
        &CMU,
    );
}
