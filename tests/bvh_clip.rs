//! What a clip does after parsing: the parallel decode in `Clip::new` and the parallel bounds
//! against the plain per-joint decode and walk, and the finite-matrix check.

mod common;

use glam::{Mat4, Vec3};
use vkskin::anim::pose::{local_from_channels, walk};
use vkskin::anim::{bvh, Clip, TranslationMode};

/// A CMU-like clip of `frames` frames (31 joints), varied enough that every frame differs.
fn long_clip(frames: usize) -> Clip {
    use std::fmt::Write;
    let mut s = String::from("HIERARCHY\nROOT Hips\n{\nOFFSET 0 90 0\nCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n");
    for k in 0..30 {
        let _ = writeln!(
            s,
            "JOINT j{k}\n{{\nOFFSET 0.{k} 3 -0.2\nCHANNELS 3 Zrotation Yrotation Xrotation"
        );
    }
    s += "End Site\n{\nOFFSET 0 1 0\n}\n";
    s += &"}\n".repeat(31);
    let _ = write!(s, "MOTION\nFrames: {frames}\nFrame Time: 0.01\n");
    for f in 0..frames {
        for c in 0..96 {
            let _ = write!(s, "{:.4} ", ((f * 7 + c * 13) % 360) as f32 - 180.0);
        }
        s += "\n";
    }
    Clip::new(
        bvh::parse(s.as_bytes(), "long").expect("parses"),
        TranslationMode::Auto,
    )
}

#[test]
fn the_parallel_decode_is_the_plain_decode() {
    // 10,000 frames × 31 joints: several pieces, so several threads, and pieces that end
    // mid-clip.
    let clip = long_clip(10_000);
    let (mut ours, mut plain) = (Vec::new(), Vec::new());
    for f in (0..clip.frame_count())
        .step_by(97)
        .chain([2113, 2114, 2115, 9_999])
    {
        clip.world_at_frame(f, &mut ours);
        let row = clip.motion.row(f);
        let locals = clip
            .skeleton
            .joints
            .iter()
            .zip(&clip.rules)
            .map(|(j, &rule)| local_from_channels(j, rule, row).matrix());
        walk(&clip.skeleton, locals, &mut plain);
        let bits = |m: &[Mat4]| -> Vec<u32> {
            m.iter()
                .flat_map(|m| m.to_cols_array())
                .map(f32::to_bits)
                .collect()
        };
        assert_eq!(bits(&ours), bits(&plain), "frame {f}");
    }
}

#[test]
fn the_parallel_bounds_are_the_plain_bounds() {
    let clip = long_clip(10_000);
    let mut min = Vec3::splat(f32::INFINITY);
    let mut max = Vec3::splat(f32::NEG_INFINITY);
    let mut world = Vec::new();
    for f in 0..clip.frame_count() {
        clip.world_at_frame(f, &mut world);
        let points = world
            .iter()
            .map(|m| m.w_axis.truncate())
            .chain(clip.skeleton.end_site_positions(&world));
        for p in points {
            min = min.min(p);
            max = max.max(p);
        }
    }
    assert_eq!(clip.bounds(), (min, max));
}
