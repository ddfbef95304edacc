//! The BVH parser, and everything a parsed file goes through next: a clip, a pose at the first
//! and last frames and between them, and the coarsest mannequin of a small skeleton. Any input
//! must parse or give an error, never panic, hang or fill memory.
#![no_main]

use libfuzzer_sys::fuzz_target;
use glam::Mat4;
use vkskin::anim::{bvh, Clip, TranslationMode, Wrap};
use vkskin::mesh::mannequin;
use vkskin::rig;

fuzz_target!(|data: &[u8]| {
    let Ok(parsed) = bvh::parse(data, "fuzz.bvh") else {
        return;
    };
    // A huge skeleton or clip is legal but slow to pose; the parser's own limits are what is
    // fuzzed here, not the posing of a million joints.
    if parsed.skeleton.len() > 10_000 {
        return;
    }
    // What the parser promises (issue 19): at least one frame, a frame time in range.
    assert!(parsed.motion.frame_count >= 1, "a clip without frames parsed");
    assert!(bvh::FRAME_TIMES.contains(&parsed.motion.frame_time));
    let clip = Clip::new(parsed, TranslationMode::Auto);
    let mut world = Vec::new();
    let n = clip.frame_count();
    clip.world_at_frame(0, &mut world);
    clip.world_at_frame(n.saturating_sub(1), &mut world);
    clip.world_at_time(0.37, Wrap::Loop, &mut world);
    let _ = clip.skeleton.guess_up();
    // The coarsest smooth mannequin around the rest pose, for small skeletons: whatever the
    // OFFSETs (1e-20, 3e19, 3e38), it is made at once, from a grid sized by the detail, never
    // by the extent (it grew memory without bound on some), and holds no NaN.
    if clip.skeleton.len() <= 64 {
        let rest = clip.skeleton.rest_world();
        let mesh = mannequin::build_in_pose(&clip.skeleton, &rest, Mat4::IDENTITY, 64);
        assert!(mesh.triangles.len() <= 200_000, "{} triangles", mesh.triangles.len());
        // Finite wherever the rig would build it (a size it accepts, every joint finite).
        if rig::check_mannequin_size(&clip.skeleton, &rest, Mat4::IDENTITY, 1.0, "fuzz").is_ok() {
            assert!(mesh.positions.iter().all(|p| p.is_finite()), "a NaN vertex");
        }
    }
});
