//! The head as one ball: its joint, and a ball from it up to the crown, sized from the
//! skeleton's height (chains of bones do not say how big a head is). The bones of the head
//! joint and below lie in it and get no cone of their own (see `body.rs`).
//!
//! Read next: `tree.rs`.

use glam::Vec3;

use super::cone::Cone;
use crate::anim::Skeleton;

/// The head: its joint and a ball from it to the top of the skeleton. Chains of bones do not
/// say how big a head is (CMU's head is one short bone, MakeHuman's a fan of tiny face bones),
/// so the topmost point (joint or End Site) is taken as the crown, the head joint is its first
/// ancestor at least 7% of the height below it, and the ball spans the two, its radius held to
/// 5.5–6.5% of the height (a person's head is about 6.5%, crown to chin 13%: a larger ball
/// swallows the neck). It is centred across on the head
/// joint and everything below it (so a left–right symmetric head gives a centred ball) and its
/// top is at the crown. Face joints then lie inside it.
pub(super) fn head_ball(
    skeleton: &Skeleton,
    pos: &[Vec3],
    ends: &[Vec3],
    up: Vec3,
) -> Option<(usize, Cone)> {
    let height_of = |p: Vec3| p.dot(up);
    // (point, owning joint) of every joint and End Site.
    let points = || {
        pos.iter().enumerate().map(|(j, &p)| (p, j)).chain(
            ends.iter()
                .zip(&skeleton.end_sites)
                .map(|(&p, e)| (p, e.parent)),
        )
    };
    let (mut top, mut owner, mut lowest) = (Vec3::ZERO, 0usize, f32::INFINITY);
    let mut highest = f32::NEG_INFINITY;
    for (p, j) in points() {
        let h = height_of(p);
        lowest = lowest.min(h);
        if h > highest {
            (highest, top, owner) = (h, p, j);
        }
    }
    let height = highest - lowest;
    if height.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater) {
        return None;
    }
    let mut head = owner;
    while highest - height_of(pos[head]) < 0.07 * height {
        head = skeleton.joints[head].parent?;
    }
    let r = ((top - pos[head]).length() * 0.6).clamp(0.055 * height, 0.065 * height);
    // The joints (and End Sites) of the head, for its middle across.
    let mut below = vec![false; pos.len()];
    below[head] = true;
    for (j, joint) in skeleton.joints.iter().enumerate() {
        if let Some(p) = joint.parent {
            below[j] |= below[p];
        }
    }
    let (mut lo, mut hi) = (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY));
    for (p, j) in points() {
        if below[j] {
            (lo, hi) = (lo.min(p), hi.max(p));
        }
    }
    let mid = (lo + hi) * 0.5;
    let centre = mid + up * (height_of(top) - r - height_of(mid));
    Some((
        head,
        Cone {
            joint: head as u32,
            a: centre,
            b: centre,
            r0: r,
            r1: r,
        },
    ))
}
