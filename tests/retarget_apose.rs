//! The measures on a pair that needs no shared assets: the built-in T-pose walk
//! retargeted onto the same skeleton in an A-pose (arms 57° down), with longer legs, shorter
//! arms and other names (Mixamo's, Rigify's), made here in memory
//! (`tests/common/character.rs`). Judged from the written BVH read back:
//! - limb bone directions (upper arm, forearm, thigh, shin, both sides; hips → head) against
//!   the walk's after one fitted global rotation: median ≤ 1°, p95 ≤ 3°, max ≤ 10°;
//! - every bone's length constant to 1e-4;
//! - the hips' path the walk's times one scale within 15 % of the legs' ratio, off by ≤ 5 % of
//!   the height;
//! - the lowest foot over the clip at the character's rest foot height (its ground).
//!
//! Then the same character with a mannequin on it, bound as a `Character` and skinned on the
//! CPU; and the walk onto its own skeleton, which must give the walk back.

mod common;

use common::character::{self as ch, APose, Naming};
use glam::Vec3;
use vkskin::anim::bvh;
use vkskin::mesh::blend::BlendMode;
use vkskin::retarget::{self, RetargetOptions};
use vkskin::rig::{Rig, RigOptions};

/// The walk retargeted onto `pose`'s skeleton, written and measured.
fn retarget_walk(pose: &APose) -> ch::Measures {
    let (text, clip) = ch::walk();
    let target = ch::apose_walk(pose);
    let (out, matching) = retarget::onto(
        &clip,
        "walk.bvh",
        &target,
        "apose.glb",
        &RetargetOptions::default(),
    )
    .unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(out.frame_count(), clip.frame_count(), "same frames");
    assert_eq!(out.frame_time(), clip.frame_time(), "same frame time");
    // Every target joint is driven: the two skeletons have the same joints.
    assert_eq!(matching.pairs.len(), target.len(), "{:?}", matching.pairs);
    let written = bvh::write::write(&out.skeleton, &out.motion);
    let feet =
        ["LeftFoot", "LeftToe", "RightFoot", "RightToe"].map(|j| ch::renamed(j, pose.naming));
    ch::measure(
        &text,
        &ch::CMU,
        &target,
        &written,
        &ch::bones(pose.naming),
        &feet,
        &format!("walk -> {pose:?}"),
    )
}

fn check_ground(m: &ch::Measures) {
    assert!(
        (m.lowest_foot - m.rest_foot).abs() <= 1e-3 * m.height,
        "{}: the lowest foot over the clip is at {}, the character's rest feet at {}",
        m.name,
        m.lowest_foot,
        m.rest_foot
    );
}

#[test]
fn the_t_pose_walk_onto_a_mixamo_named_a_pose_character() {
    let m = retarget_walk(&APose::default());
    m.check();
    check_ground(&m);
    // The legs' ratio is the one made (1.2 over 1.0, the hip width aside).
    assert!((m.legs_ratio - 1.2).abs() < 0.01, "{m:?}");
}

#[test]
fn the_t_pose_walk_onto_a_rigify_named_a_pose_character() {
    let m = retarget_walk(&APose {
        naming: Naming::Rigify,
        ..APose::default()
    });
    m.check();
    check_ground(&m);
}

/// The arms alone down (same proportions, same names): the rest-pose swing is the whole
/// difference, and a retargeter that copied world rotations would put the arms 57° off.
#[test]
fn arms_down_alone_still_point_where_the_walks_do() {
    let m = retarget_walk(&APose {
        legs: 1.0,
        arms: 1.0,
        naming: Naming::Walk,
        ..APose::default()
    });
    m.check();
    check_ground(&m);
    assert!((m.legs_ratio - 1.0).abs() < 1e-4, "{m:?}");
}

/// The measures can fail: the walk "retargeted" by copying its channels onto the A-pose
/// skeleton (what `--retarget off` would do if it let a different rest pose through) puts the
/// upper arms 57° away from the walk's.
#[test]
fn the_measures_see_a_copied_clip_on_an_a_pose() {
    let (text, clip) = ch::walk();
    let pose = APose {
        legs: 1.0,
        arms: 1.0,
        naming: Naming::Walk,
        ..APose::default()
    };
    let mut target = ch::apose_walk(&pose);
    // The walk's own channels on the A-pose offsets: a plain copy of the motion.
    for (t, s) in target.joints.iter_mut().zip(&clip.skeleton.joints) {
        t.channels = s.channels.clone();
        t.channel_start = s.channel_start;
    }
    let written = bvh::write::write(&target, &clip.motion);
    let m = ch::measure(
        &text,
        &ch::CMU,
        &target,
        &written,
        &ch::CMU,
        &["LeftFoot", "LeftToe", "RightFoot", "RightToe"],
        "copied",
    );
    assert!(m.max > 10.0, "{m:?}");
}

/// The walk onto its own skeleton (in BVH form: other channel orders): every joint, every
/// frame, where the walk has it.
fn walk_onto_itself() {
    let (_, clip) = ch::walk();
    let target = retarget::bvh_form(&clip.skeleton);
    let (out, _) = retarget::onto(
        &clip,
        "walk.bvh",
        &target,
        "walk-form.bvh",
        &RetargetOptions::default(),
    )
    .unwrap_or_else(|e| panic!("{e}"));
    let written = bvh::write::write(&out.skeleton, &out.motion);
    let (_, want) = ch::clip_positions(&clip);
    let (s, got) = ch::positions(&written, "out.bvh");
    assert_eq!(s.len(), clip.skeleton.len());
    assert_eq!(want.len(), got.len());
    let height = {
        let (lo, hi) = clip
            .skeleton
            .rest_positions()
            .iter()
            .fold((Vec3::MAX, Vec3::MIN), |(a, b), &p| (a.min(p), b.max(p)));
        (hi - lo).max_element()
    };
    let mut worst = (0.0f32, 0, 0);
    for (f, (a, b)) in want.iter().zip(&got).enumerate() {
        for (j, (p, q)) in a.iter().zip(b).enumerate() {
            let d = p.distance(*q);
            if d > worst.0 {
                worst = (d, f, j);
            }
        }
    }
    assert!(
        worst.0 <= 1e-3 * height,
        "the walk onto itself moves joint {} at frame {} by {} ({} there, the \
         walk's {})",
        s.joints[worst.2].name,
        worst.1,
        worst.0,
        got[worst.1][worst.2],
        want[worst.1][worst.2]
    );
}

/// The walk onto its own skeleton gives the walk back exactly: no lift onto the rest feet,
/// although the walk's toes dip 2.58 below their rest height at frame 0 (the first version
/// lifted the whole clip by that much).
#[test]
fn the_walk_onto_its_own_skeleton_is_the_walk() {
    walk_onto_itself();
}

/// A mannequin on the A-pose skeleton as a `Character` (mesh + smooth weights), and the walk
/// bound to it through `Rig::from_character`: every frame skins to a finite figure as tall as
/// the character, standing on its ground, walking where the retargeted hips go.
#[test]
fn a_mannequin_character_in_an_a_pose_walks() {
    let pose = APose::default();
    let character = ch::apose_character(&pose, 4000);
    let vertices = character.mesh.positions.len();
    let (lo, hi) = character.mesh.bounds();
    let height = hi.y - lo.y;
    assert!(height > 150.0, "the mannequin is a figure: {lo} {hi}");
    let (_, clip) = ch::walk();
    let frames = clip.frame_count();
    let rig = Rig::from_character(clip, "walk.bvh", character, &RigOptions::default())
        .unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(rig.clip().frame_count(), frames);
    assert_eq!(rig.mesh().positions.len(), vertices);
    let hips = rig
        .skeleton()
        .find(ch::renamed("Hips", pose.naming))
        .expect("hips");
    let mut palette = Vec::new();
    for frame in [0, 10, frames / 2, frames - 1] {
        rig.palette_at_frame(frame, &mut palette);
        for mode in [BlendMode::Rigid, BlendMode::Linear, BlendMode::DualQuat] {
            let skinned = rig
                .skin_on_cpu_as(mode, &palette)
                .unwrap_or_else(|e| panic!("{e}"));
            assert_eq!(skinned.len(), vertices);
            assert!(
                skinned.iter().all(|p| p.is_finite()),
                "frame {frame} {mode:?}: not finite"
            );
            let (a, b) = skinned
                .iter()
                .fold((Vec3::MAX, Vec3::MIN), |(a, b), &p| (a.min(p), b.max(p)));
            let h = b.y - a.y;
            assert!(
                (h / height - 1.0).abs() < 0.15,
                "frame {frame} {mode:?}: the skinned figure is {h} tall, the character {height}"
            );
            // On its ground: the soles within a few % of the rest mesh's lowest point.
            assert!(
                (a.y - lo.y).abs() < 0.05 * height,
                "frame {frame} {mode:?}: lowest point {} against the rest's {}",
                a.y,
                lo.y
            );
            // Around the hips: the box holds the retargeted hips, not left at the origin.
            let h_at = palette[hips].w_axis.truncate();
            assert!(
                h_at.cmpge(a).all() && h_at.cmple(b).all(),
                "frame {frame} {mode:?}: the hips at {h_at} are outside the figure {a} {b}"
            );
            // Not wider than a figure with its arms out: the A-pose arms hang down.
            let w = b - a;
            assert!(
                w.x < 1.2 * height && w.z < 1.2 * height,
                "frame {frame} {mode:?}: box {w}"
            );
        }
    }
}

/// The A-pose character turned: facing +X (a quarter turn about Y), and Z-up (as many BVH
/// files and 3ds Max rigs are). The fitted global rotation takes the turn out of the
/// directions; the retargeter must find it itself (its frame from the landmarks).
#[test]
fn a_turned_and_a_z_up_character_still_match() {
    let (text, clip) = ch::walk();
    for (what, turn) in [
        (
            "facing +X",
            glam::Quat::from_rotation_y(std::f32::consts::FRAC_PI_2),
        ),
        (
            "Z up",
            glam::Quat::from_rotation_x(std::f32::consts::FRAC_PI_2),
        ),
    ] {
        let pose = APose::default();
        let (mut joints, mut tips) = ch::apose_joints(&pose);
        for j in &mut joints {
            j.position = turn * j.position;
        }
        for t in &mut tips {
            t.1 = turn * t.1;
        }
        let target = vkskin::character::bvh_skeleton(&joints, &tips);
        let (out, _) = retarget::onto(
            &clip,
            "walk.bvh",
            &target,
            what,
            &RetargetOptions::default(),
        )
        .unwrap_or_else(|e| panic!("{what}: {e}"));
        let written = bvh::write::write(&out.skeleton, &out.motion);
        let m = ch::measure(
            &text,
            &ch::CMU,
            &target,
            &written,
            &ch::bones(pose.naming),
            &[],
            what,
        );
        m.check();
    }
}
