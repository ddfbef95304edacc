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

use common::character::{self as ch, Bones, CMU};
use vkskin::anim::{bvh, Clip, Skeleton, TranslationMode};
use vkskin::retarget::humanoid::{self, Bone};
use vkskin::retarget::{self, RetargetOptions};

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

/// Retargets the clip at `source_path` onto `target`, writes it as BVH, reads it back and
/// checks the measures ([`ch::measure`]: from the two files' joint positions only).
fn check_pair(
    source_path: &Path,
    source_bones: &Bones,
    target: &Skeleton,
    target_name: &str,
    target_bones: &Bones,
) {
    // The target's feet and toes as the retargeter finds them: its ground is their rest height.
    let map = humanoid::find(target, &target.rest_positions());
    let feet: Vec<&str> = [
        Bone::LeftFoot,
        Bone::LeftToes,
        Bone::RightFoot,
        Bone::RightToes,
    ]
    .iter()
    .filter_map(|&b| map.get(b))
    .map(|j| target.joints[j].name.as_str())
    .collect();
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
    assert_eq!(out.frame_time(), clip.frame_time(), "same frame time");
    let written = bvh::write::write(&out.skeleton, &out.motion);
    let m = ch::measure(
        &source_text,
        source_bones,
        target,
        &written,
        target_bones,
        &feet,
        &format!("{source_name} -> {target_name}"),
    );
    eprintln!(
        "{}: directions median {:.3}°, p95 {:.3}°, max {:.3}°; legs' ratio {:.3}",
        m.name, m.median, m.p95, m.max, m.legs_ratio
    );
    m.check();
    // The character's lowest foot over the clip comes down to its feet in its bind pose.
    assert!(
        (m.lowest_foot - m.rest_foot).abs() <= 1e-3 * m.height,
        "{}: the lowest foot {} against the rest feet {}",
        m.name,
        m.lowest_foot,
        m.rest_foot
    );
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

/// A clip made for the character's own rig is copied, not retargeted: MakeHuman's
/// `face-poseunits.bvh` (Z-up, its joints listed in another order than the `.mhskel`'s) at its
/// first frame, which is its rest pose, puts the hm08 body in its own rest pose, face and all,
/// up to one shift of the whole (the two files' origins). The first version swung every bone to
/// the clip's rest directions and tore the jaw.
#[test]
fn a_makehuman_clip_on_its_own_rig_keeps_the_rest_mesh() {
    use vkskin::mesh::blend::BlendMode;
    use vkskin::rig::{Rig, RigOptions};
    let Some(a) = common::assets("face-poseunits on hm08") else {
        return;
    };
    let options = RigOptions {
        mesh: Some(a.join("mesh/makehuman-hm08/default.mhskel")),
        ..RigOptions::default()
    };
    let rig = Rig::load(&a.join("bvh/makehuman__face-poseunits.bvh"), &options)
        .unwrap_or_else(|e| panic!("{e}"));
    let mut palette = Vec::new();
    rig.palette_at_frame(0, &mut palette);
    let posed = rig
        .skin_on_cpu_as(BlendMode::Linear, &palette)
        .unwrap_or_else(|e| panic!("{e}"));
    let rest = &rig.mesh().positions;
    let shift = posed
        .iter()
        .zip(rest)
        .map(|(p, r)| *p - *r)
        .sum::<glam::Vec3>()
        / rest.len() as f32;
    let worst = posed
        .iter()
        .zip(rest)
        .map(|(p, r)| (*p - *r - shift).length())
        .fold(0.0f32, f32::max);
    let size = rig.mesh().size();
    assert!(
        worst <= 1e-3 * size,
        "a vertex moves {worst} besides the shift {shift} (mesh size {size})"
    );
}
