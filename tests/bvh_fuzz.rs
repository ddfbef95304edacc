//! Malformed input never panics: thousands of random corruptions of a real-shaped file (bytes
//! flipped, deleted, duplicated, truncated) must each parse or give an error, and whatever
//! parses must pose.

mod common;

use common::Rng;
use vkskin::anim::{bvh, Clip, TranslationMode, Wrap};

const INTERESTING: &[&[u8]] = &[
    b"{",
    b"}",
    b" ",
    b"\n",
    b"\r",
    b"\0",
    b"\xff",
    b"-",
    b".",
    b"e",
    b"9",
    b"1e99",
    b"nan",
    b"JOINT",
    b"End Site",
    b"CHANNELS 6",
    b"OFFSET",
    b"MOTION",
    b"Frames: 0",
    b"ROOT X",
];

fn mutate(rng: &mut Rng, base: &[u8]) -> Vec<u8> {
    let mut v = base.to_vec();
    for _ in 0..1 + rng.below(4) {
        let at = rng.below(v.len() + 1);
        match rng.below(5) {
            0 if !v.is_empty() => {
                let at = at.min(v.len() - 1);
                v[at] = rng.next() as u8;
            }
            1 if !v.is_empty() => {
                let end = (at + rng.below(20)).min(v.len());
                v.drain(at.min(end)..end);
            }
            2 => {
                let piece = INTERESTING[rng.below(INTERESTING.len())];
                v.splice(at..at, piece.iter().copied());
            }
            3 => v.truncate(at),
            _ => {
                let end = (at + rng.below(40)).min(v.len());
                let copy = v[at.min(end)..end].to_vec();
                v.splice(at..at, copy);
            }
        }
    }
    v
}

#[test]
fn random_corruption_never_panics() {
    let base = vkskin::anim::demo::walk_bvh(1);
    // Keep the motion short so each case is cheap; the hierarchy is where the variety is.
    let cut = base.find("MOTION").unwrap();
    let short = format!(
        "{}MOTION\nFrames: 3\nFrame Time: 0.0333\n{}",
        &base[..cut],
        {
            let rows: Vec<&str> = base[cut..].lines().skip(3).take(3).collect();
            rows.join("\n")
        }
    );
    let mut rng = Rng(0x2545F4914F6CDD1D);
    let (mut ok, mut errors) = (0, 0);
    for _ in 0..3000 {
        let text = mutate(&mut rng, short.as_bytes());
        match bvh::parse(&text, "fuzz.bvh") {
            Ok(b) => {
                ok += 1;
                let clip = Clip::new(b, TranslationMode::Auto);
                let mut world = Vec::new();
                clip.world_at_frame(0, &mut world);
                clip.world_at_time(0.05, Wrap::Loop, &mut world);
                let _ = clip.bounds();
                let _ = clip.skeleton.guess_up();
            }
            Err(e) => {
                errors += 1;
                let message = e.to_string();
                assert!(message.starts_with("fuzz.bvh:"), "{message}");
                assert!(!message.contains('\n'), "one line: {message}");
                assert!(e.line >= 1, "{message}");
            }
        }
    }
    assert!(ok > 100 && errors > 100, "ok {ok}, errors {errors}");
}
