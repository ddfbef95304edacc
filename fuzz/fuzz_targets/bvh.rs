//! The BVH parser, and everything a parsed file goes through next: a clip, a pose at the first
//! and last frames and between them. Any input must parse or give an error, never panic.
#![no_main]

use libfuzzer_sys::fuzz_target;
use vkskin::anim::{bvh, Clip, TranslationMode, Wrap};

fuzz_target!(|data: &[u8]| {
    let Ok(parsed) = bvh::parse(data, "fuzz.bvh") else {
        return;
    };
    // A huge skeleton or clip is legal but slow to pose; the parser's own limits are what is
    // fuzzed here, not the posing of a million joints.
    if parsed.skeleton.len() > 10_000 {
        return;
    }
    let clip = Clip::new(parsed, TranslationMode::Auto);
    let mut world = Vec::new();
    let n = clip.frame_count();
    clip.world_at_frame(0, &mut world);
    clip.world_at_frame(n.saturating_sub(1), &mut world);
    clip.world_at_time(0.37, Wrap::Loop, &mut world);
    let _ = clip.skeleton.guess_up();
});
