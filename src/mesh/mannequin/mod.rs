//! A skin for any BVH: smooth, closed surfaces around the rest-pose bones.
//!
//! 1. **Radii.** A joint's thickness follows how much body hangs below it: `D`, the longest chain
//!    of bones from the joint to a tip. The torso carries arms and head (large `D`), a fingertip
//!    nothing, so `r = 0.063 · size · (D / size)^(2/3)` (a human's thigh, forearm and finger
//!    come out at about 8, 4.5 and 1 cm on 1.75 m), clamped to `[0.004, 0.08] · size`, where
//!    `size` is the largest extent of the rest skeleton. Down a limb a joint keeps at least 0.6
//!    of its parent's radius, so hands and feet do not end in spikes. Every bone is a rounded
//!    cone from its joint's radius to its child's. A bone that ends in an End Site keeps its
//!    radius to a rounded end, pulled in so that the surface ends at the End Site.
//! 2. **What is left out.** Small bones that would poke out as sticks or lumps get no cone:
//!    - the head is one ball (`head_ball` in `body.rs`) on a neck at least half as thick; the bones of the head
//!      joint and below (MakeHuman's face, eyes, tongue; mh2bot's eyebrows) lie in it and are
//!      left out; a joint of theirs that stands out of the ball (lips, eyes, brows: a face is
//!      not round) gets a short cone out to it from the ball's centre, so that the mannequin
//!      still holds every joint it is bound to;
//!    - a side branch far shorter than its siblings (MakeHuman's breasts beside the spine, under
//!      30% of the longest sibling chain) keeps the bone that leads to it but not its own bones;
//!    - a root whose children all sit at one point away from it is a handle, not body
//!      (MakeHuman's and mh2bot's, behind the pelvis): its bones are left out.
//! 3. **Blended, but not welded.** The signed distance to each cone is blended with a polynomial
//!    smooth-min whose width is half the cone's radius, so joints merge softly (shoulders, hips,
//!    elbows, knees). Parts that touch only by accident of the rest pose (a hand against a
//!    thigh, arms hanging down, knees together) must not: for the cone nearest a point and each
//!    other cone near it, the way from one to the other along the bones is compared with the
//!    straight distance between them. Where it is more than 3 to 5 times
//!    longer, and longer than 15–30% of the skeleton's size (so not between the fingers of a
//!    hand), the two are unrelated there — unless both lie within a fifth of the size of the
//!    joint where their bones meet (`COMPACT` in `related.rs`: the toes of a foot, strung from the ankle on
//!    long metatarsals, are far apart along the bones but one foot) — and are not blended: an empty wall of about two
//!    grid cells (less for thin parts) is kept between them. Bones whose ends are at most two
//!    joints apart (a bone and its child, a neck and a collar bone) are always related. So a rest
//!    pose with limbs against the body may give several closed pieces (a hand sunk into a
//!    thigh is cut off: the figure needs a bind pose with the limbs apart, which
//!    `--bind-pose auto` looks for, `anim::bind_pose::touching`); one whose limbs are apart
//!    (T-pose) gives one.
//! 4. **Meshing.** Marching cubes on a grid whose spacing is chosen for the requested triangle
//!    count, one z-slab at a time (memory grows with a few slabs, not the volume, so a million
//!    triangles are cheap; the slabs' fields are made on all cores). Each cell's surface is read from its faces, and the one ambiguous
//!    face (two inside corners diagonally opposite) is always read the same way, inside corners
//!    joined, so neighbouring cells agree (`Contour::cell` in `cells.rs`). The grid is padded with outside
//!    samples, so the surface is a true 2-manifold: every edge in exactly two triangles, wound
//!    consistently (counter-clockwise seen from outside), each piece closed. It is centred on
//!    the skeleton, so a left–right symmetric skeleton gives a symmetric mesh.
//! 5. **Groups.** Each vertex belongs to the bone whose cone surface is nearest; each triangle
//!    to the joint most of its corners belong to. Groups are named after joints, so `groups`
//!    binding reads them back. Joints whose bones were left out have no group.
//! 6. **Smooth weights** ([`build_weighted`]), from the same cones: a vertex near a joint is
//!    shared by the bones that meet there, with a smooth falloff, so any BVH can bend smoothly
//!    with linear or dual-quaternion blending; the strongest joint is always the vertex's group,
//!    so the rigid binding is the same as without weights.

//!
//! Read in this order:
//!
//! - `make.rs`: the entry points ([`build`], [`build_in_pose`], [`build_weighted`], ...), the
//!   unit frame every size is made in, and `make`, the steps below in order.
//! - `cone.rs`: `Cone`, one rounded cone: its distance, its radius along the bone.
//! - `body.rs`: step 1 and 2, the cones of a skeleton: radii, the bones left out, the head ball.
//! - `head.rs`: the head ball, the one part not made of bone cones.
//! - `tree.rs`: the joint tree, the way along the bones between two joints (binary lifting).
//! - `related.rs`: step 3, which cones may blend and which keep a wall between them.
//! - `contour.rs`: step 4, the blended distance field, one z-slab at a time.
//! - `cells.rs`: marching cubes inside one cell: its faces, the ambiguous face, the polygons.
//! - `groups.rs`: step 5, each vertex to the nearest cone's joint (a grid of cones).
//! - `weights.rs`: step 6, the smooth weights.
//! - `prisms.rs`: the low-poly alternative, one prism per bone, for a crowd's far levels.
#![warn(missing_docs)]

mod body;
mod cells;
mod cone;
mod contour;
mod groups;
mod head;
mod make;
mod prisms;
mod related;
mod tree;
mod weights;

pub use make::{build, build_in, build_in_pose, build_weighted, build_weighted_in_pose};
pub use prisms::build_prisms_in_pose;

/// Triangles of the default mannequin.
pub const DEFAULT_TRIANGLES: usize = 20_000;
/// The most triangles [`build`] makes, whatever is asked.
pub const MAX_TRIANGLES: usize = 4_000_000;
/// The most joints the command line (through [`crate::rig::mannequin_for`]) builds a mannequin
/// for; a bigger skeleton needs a mesh of its own (`--mesh`). Work grows about linearly with
/// the joints, but a long chain is the worst case (every bone's cone overlaps hundreds of
/// others): 10,000 joints in a coil take about 7 s on one core. [`build`] itself has no limit.
pub const MAX_JOINTS: usize = 10_000;

#[cfg(test)]
mod tests;
