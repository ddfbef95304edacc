//! Retargeting: a clip made for one skeleton played on another, with other names, proportions
//! and rest poses.
//!
//! Read in this order: [`humanoid`] (which joint of a skeleton is which humanoid bone), then
//! [`Retarget`] here (the rest-pose alignment, computed once, and the per-frame step), then
//! [`Retarget::clip`] (a whole clip, as a new clip on the target's skeleton).
//!
//! ## The algebra
//! Both skeletons are in BVH form: a joint's rest pose is a position with no rotation (a
//! character's loaders make theirs so, see [`crate::character`]). Then VRM 1.0's formula,
//! `local_B = L_B · W_B⁻¹ · (W_A · L_A⁻¹ · local_A · W_A⁻¹) · W_B`, has every rest rotation `W`,
//! `L` equal to the identity, and says: give the target the source's *world* rotations. That
//! holds only when the two rest poses are the same posture, and they are not (the CMU clips
//! stand in a T-pose, MakeHuman's body and many characters in an A-pose). So, for the limbs'
//! long bones (upper and lower arms and legs: their rest directions *are* the posture), first the
//! rest-pose difference:
//!
//! ```text
//! S_b = the shortest rotation taking the target's rest bone direction d_B onto the source's,
//!       G · d_A ("bend, not twist": a swing, no turn about the bone)
//! W_b(t) = G · W_a(t) · G⁻¹ · S_b        the target bone's world rotation at frame t
//! local_b(t) = W_parent(b)(t)⁻¹ · W_b(t)
//! ```
//!
//! where `G` is one rotation from the source's frame to the target's (its up and left axes onto
//! the target's). Why it works, in one line: `S_b · d_B` points along `G · d_A`, so
//! `W_b(t) · d_B = G · W_a(t) · G⁻¹ · G · d_A = G · W_a(t) · d_A`: each limb bone points where the
//! source's points, whatever the two rest postures, and only rotations are written, so every
//! target bone keeps its length. The twist about the bone is the source's, carried on from the
//! shortest swing at rest (a swing of nearly 180°, a bone pointing the other way at rest, has no
//! one shortest axis; glam picks one). The bone direction is measured from a joint to its next
//! mapped joint (upper arm → lower arm), so a twist joint between them on either side
//! (MakeHuman's `upperarm02`) changes nothing; a last correction per frame swings the bone onto
//! the source's actual joint-to-joint direction, which a rotated twist joint of the source would
//! otherwise bend.
//!
//! Every other mapped joint (hips, spine, neck, head, clavicles, hands, feet, and joints matched
//! by name: fingers, the face) takes the swing of its nearest mapped ancestor instead of one of
//! its own: it keeps its own rest angle to that ancestor and turns as the source's joint turns
//! from its rest. A MakeHuman jaw whose rest points elsewhere than the clip's keeps its own, and
//! a clavicle resting 8° down is not lifted to a CMU clavicle's 12° up.
//!
//! The spine then gets one turn about its first joint above the hips, which puts the head on
//! the source's hips → head direction (`Retarget::spine_turn`): two spines cut into segments
//! at different places bend differently as a whole.
//!
//! Source joints with no target (CMU's `Neck1`, `LeftHipJoint`) are folded in for free: world
//! rotations already contain them. Target joints with no source keep their rest rotation (they
//! turn with their parent). The hips move by the source's hips' path times the legs' length
//! ratio, turned by `G`, and the whole clip is lifted so that the character's lowest foot over the
//! clip comes down to its feet in its bind pose (its ground).
//!
//! A clip made for the target's own rig (the same names under the same parents) is not
//! retargeted but copied ([`Retarget::copy`]): no swing, no lift, so its rest is the rig's rest.
//!
//! No Vulkan here.
#![forbid(unsafe_code)]

pub mod humanoid;

use glam::{DQuat, Mat3, Mat4, Quat, Vec3};

use crate::anim::pose::LocalTransform;
use crate::anim::{Bvh, Clip, Motion, Skeleton, TranslationMode};

/// The joints of one skeleton that [`Retarget`] measures it by: where the legs and spine meet,
/// the head, and each leg's three joints (left first).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct Landmarks {
    pub hips: usize,
    pub head: usize,
    /// Upper leg, lower leg, foot; `[0]` left, `[1]` right.
    pub legs: [[usize; 3]; 2],
    /// The toes, where mapped (the lowest point of a foot in most poses).
    pub toes: [Option<usize>; 2],
}

/// Why two skeletons cannot be matched: one line naming the files, and no command-line flag
/// (the program says `--map`, `--retarget` where the line speaks of a humanoid map or of
/// retargeting off).
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("{0}")]
pub struct RetargetError(pub String);

/// The rest-pose alignment of a source skeleton onto a target skeleton, computed once
/// ([`between`], [`onto`]); [`Retarget::pose`] then retargets one frame, [`Retarget::clip`] a clip.
#[derive(Clone, Debug)]
pub struct Retarget {
    target: Skeleton,
    /// The same rig on both sides ([`Retarget::copy`]): every joint's motion copied.
    copy: bool,
    /// Per target joint: its source joint.
    source_of: Vec<Option<usize>>,
    /// Per target joint: (target joint, source joint) its bone direction is measured to.
    toward: Vec<Option<(usize, usize)>>,
    /// Per target joint: `G⁻¹ · S_b`, the rest swing (for an unmapped joint, unused) after the
    /// turn back into the source's frame.
    unturn_swing: Vec<Quat>,
    /// Per target joint: whether the per-frame swing onto the source's actual direction can
    /// change anything. It cannot when the source's end of the bone is a direct child with no
    /// position channels: then its direction *is* `W_a · d_A`, which the target bone already
    /// follows exactly, and the correction (two square roots, an arc) is skipped.
    correct: Vec<bool>,
    /// Source frame → target frame.
    g: Quat,
    /// Target lengths per source length (the legs' ratio).
    scale: f32,
    /// The target's up axis (unit, one of ±X, ±Y, ±Z).
    up: Vec3,
    source_hips: usize,
    source_hips_rest: Vec3,
    target_hips_rest: Vec3,
    /// The target's hips, head, legs and toes (the feet for [`Retarget::onto_ground`]).
    target_landmarks: Landmarks,
    /// The target's rest world positions.
    target_rest: Vec<Vec3>,
    /// The target's joints from just below the hips to the head, and (with the hips) which
    /// joints the spine's turn applies to.
    spine_chain: Vec<usize>,
    in_spine: Vec<bool>,
    source_head: usize,
    /// Per target joint: whether it is an ancestor of the hips.
    above_hips: Vec<bool>,
    /// The root above the target's hips (or the hips), and the rest offsets from it to them.
    root: usize,
    root_to_hips: Vec3,
}

/// The nearest of the six signed axes to `v`.
fn snap(v: Vec3) -> Vec3 {
    let a = v.abs();
    if a.x >= a.y && a.x >= a.z {
        Vec3::X * v.x.signum()
    } else if a.y >= a.z {
        Vec3::Y * v.y.signum()
    } else {
        Vec3::Z * v.z.signum()
    }
}

/// The frame (left, up, forward) of a figure from its landmarks, each axis snapped to the
/// nearest signed axis: real rigs stand axis-aligned, and snapping keeps a slightly leaning rest
/// spine from tilting the whole clip.
fn figure_frame(rest: &[Vec3], l: &Landmarks) -> Result<Mat3, RetargetError> {
    let rise = rest[l.head] - rest[l.hips];
    if rise.length_squared() == 0.0 || !rise.is_finite() {
        return Err(RetargetError(
            "the head sits on the hips in the rest pose: cannot tell up (is the rest pose a \
             standing figure? `vkskin info` says)"
                .into(),
        ));
    }
    let up = snap(rise);
    let side = rest[l.legs[0][0]] - rest[l.legs[1][0]];
    let side = side - up * side.dot(up);
    if side.length_squared() == 0.0 || !side.is_finite() {
        return Err(RetargetError(
            "the hips are not wider than a point in the rest pose: cannot tell left from \
             right (is the rest pose a standing figure? `vkskin info` says)"
                .into(),
        ));
    }
    let left = snap(side);
    let forward = left.cross(up);
    Ok(Mat3::from_cols(left, up, forward))
}

/// Sum of the leg bones' lengths, averaged over both legs.
fn leg_length(rest: &[Vec3], l: &Landmarks) -> f32 {
    l.legs
        .iter()
        .map(|[a, b, c]| rest[*a].distance(rest[*b]) + rest[*b].distance(rest[*c]))
        .sum::<f32>()
        / 2.0
}

fn is_ancestor(skeleton: &Skeleton, ancestor: usize, mut j: usize) -> bool {
    while let Some(p) = skeleton.joints[j].parent {
        if p == ancestor {
            return true;
        }
        j = p;
    }
    false
}

impl Retarget {
    /// The alignment of `source` (at its rest positions `source_rest`) onto `target` (at
    /// `target_rest`). `pairs` are (target joint, source joint); `prefer(target joint)` ranks
    /// the candidates for a bone's direction (lower first: the spine before the legs at the
    /// hips); `own_swing(target joint)` says which joints get a rest swing of their own (the
    /// limbs' long bones; the others keep their rest angle to their nearest mapped ancestor).
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn new(
        source: &Skeleton,
        source_rest: &[Vec3],
        source_landmarks: Landmarks,
        target: &Skeleton,
        target_rest: &[Vec3],
        target_landmarks: Landmarks,
        pairs: &[(usize, usize)],
        prefer: impl Fn(usize) -> u32,
        own_swing: impl Fn(usize) -> bool,
    ) -> Result<Retarget, RetargetError> {
        let n = target.len();
        let mut source_of = vec![None; n];
        for &(t, s) in pairs {
            source_of[t] = Some(s);
        }
        let fs = figure_frame(source_rest, &source_landmarks)?;
        let ft = figure_frame(target_rest, &target_landmarks)?;
        let g = Quat::from_mat3(&(ft * fs.transpose())).normalize();
        let (ls, lt) = (
            leg_length(source_rest, &source_landmarks),
            leg_length(target_rest, &target_landmarks),
        );
        if !(ls > 0.0 && lt > 0.0 && (lt / ls).is_finite()) {
            return Err(RetargetError("a skeleton's legs have no length".into()));
        }
        // Each mapped joint's direction: toward its nearest mapped descendant whose source is
        // a descendant of its own source (the preferred one where there are several).
        // Children before parents, so that a joint can borrow its candidate's own direction
        // where its source segment has no length: CMU's `LowerBack` sits exactly on `Hips`, so
        // the hips' direction is measured on to the source's next joint up the spine.
        let mut toward: Vec<Option<(usize, usize)>> = vec![None; n];
        let mut swing = vec![Quat::IDENTITY; n];
        for t in (0..n).rev() {
            let Some(s) = source_of[t] else { continue };
            let mut best: Option<(u32, usize, usize)> = None;
            for c in t + 1..n {
                let Some(sc) = source_of[c] else { continue };
                if !is_ancestor(target, t, c) || !is_ancestor(source, s, sc) {
                    continue;
                }
                // Nearest: no mapped joint between t and c.
                let mut k = target.joints[c].parent;
                let mut nearest = true;
                while let Some(p) = k {
                    if p == t {
                        break;
                    }
                    if source_of[p].is_some() {
                        nearest = false;
                        break;
                    }
                    k = target.joints[p].parent;
                }
                if !nearest || target_rest[c] == target_rest[t] {
                    continue;
                }
                // The source point: sc, or on along sc's own direction while it is still at s.
                let mut to = Some(sc);
                let mut via = c;
                while let Some(p) = to {
                    if source_rest[p] != source_rest[s] {
                        break;
                    }
                    to = toward[via].map(|(c2, p2)| {
                        via = c2;
                        p2
                    });
                }
                let Some(to) = to else { continue };
                let rank = prefer(c);
                if best.is_none_or(|(r, _, _)| rank < r) {
                    best = Some((rank, c, to));
                }
            }
            toward[t] = best.map(|(_, c, sc)| (c, sc));
        }
        // The swings, parents first. Only the limbs' long bones get one of their own
        // (`own_swing`): their rest directions are the posture (T against A). Every other joint
        // (the hips, the spine, the clavicles, hands, feet, fingers, the face) takes its nearest
        // mapped ancestor's, so it keeps its own rest angle to it and turns as the source's turns
        // from its rest: a MakeHuman jaw whose rest points another way than the clip's keeps its
        // own, and the character's face at the clip's rest is its own face.
        for t in 0..n {
            swing[t] = match (source_of[t], toward[t]) {
                (Some(s), Some((c, sc))) if own_swing(t) => {
                    let dt = (target_rest[c] - target_rest[t]).normalize();
                    let ds = (g * (source_rest[sc] - source_rest[s])).normalize();
                    Quat::from_rotation_arc(dt, ds)
                }
                _ => {
                    let mut k = target.joints[t].parent;
                    let mut found = Quat::IDENTITY;
                    while let Some(p) = k {
                        if source_of[p].is_some() {
                            found = swing[p];
                            break;
                        }
                        k = target.joints[p].parent;
                    }
                    found
                }
            };
        }
        let mut above_hips = vec![false; n];
        let (mut root, mut root_to_hips) = (target_landmarks.hips, Vec3::ZERO);
        while let Some(p) = target.joints[root].parent {
            root_to_hips += target.joints[root].offset;
            above_hips[p] = true;
            root = p;
        }
        let mut spine_chain = Vec::new();
        let mut j = target_landmarks.head;
        while j != target_landmarks.hips {
            spine_chain.push(j);
            match target.joints[j].parent {
                Some(p) => j = p,
                None => {
                    return Err(RetargetError(
                        "the head does not hang from the hips".to_string(),
                    ))
                }
            }
        }
        spine_chain.reverse();
        // The joints the spine's turn applies to: from the first above the hips to the one
        // below the head (the hips keep theirs, or the thighs would shear against the pelvis;
        // the head keeps its own, which is the source's).
        let mut in_spine = vec![false; n];
        for &j in spine_chain.iter().take(spine_chain.len().saturating_sub(1)) {
            in_spine[j] = true;
        }
        let unturn_swing = swing.iter().map(|&sw| g.conjugate() * sw).collect();
        let correct = (0..n)
            .map(|t| match (source_of[t], toward[t]) {
                (Some(s), Some((_, sc))) if own_swing(t) => {
                    source.joints[sc].parent != Some(s) || source.joints[sc].has_position_channels()
                }
                _ => false,
            })
            .collect();
        Ok(Retarget {
            copy: false,
            unturn_swing,
            correct,
            spine_chain,
            in_spine,
            source_head: source_landmarks.head,
            above_hips,
            root,
            root_to_hips,
            target: target.clone(),
            source_of,
            toward,
            g,
            scale: lt / ls,
            up: ft.y_axis,
            source_hips: source_landmarks.hips,
            source_hips_rest: source_rest[source_landmarks.hips],
            target_hips_rest: target_rest[target_landmarks.hips],
            target_landmarks,
            target_rest: target_rest.to_vec(),
        })
    }

    /// The same rig on both sides (`same_structure`): every joint's motion copied, turned
    /// into the target's frame by the rotation that best takes the source's rest joints onto
    /// the target's (a Z-up MakeHuman BVH onto its Y-up `.mhskel`), `local_b = G · local_a ·
    /// G⁻¹`, and the roots' places the source's turned and scaled by the skeletons' size ratio.
    /// No rest-pose swing, no lift: the rig's own posture is the clip's, and a clip for this
    /// very skeleton comes back unchanged.
    pub fn copy(
        source_rest: &[Vec3],
        target: &Skeleton,
        target_rest: &[Vec3],
        pairs: &[(usize, usize)],
    ) -> Retarget {
        let n = target.len();
        let mut source_of = vec![None; n];
        for &(t, s) in pairs {
            source_of[t] = Some(s);
        }
        let centre = |points: &mut dyn Iterator<Item = Vec3>| {
            let (sum, count) = points.fold((Vec3::ZERO, 0usize), |(s, c), p| (s + p, c + 1));
            sum / count.max(1) as f32
        };
        let cs = centre(&mut pairs.iter().map(|&(_, s)| source_rest[s]));
        let ct = centre(&mut pairs.iter().map(|&(t, _)| target_rest[t]));
        let g = fitted_rotation(source_rest, target_rest, pairs);
        let spread = |points: &mut dyn Iterator<Item = f32>| points.sum::<f32>();
        let (ss, st) = (
            spread(
                &mut pairs
                    .iter()
                    .map(|&(_, s)| source_rest[s].distance_squared(cs)),
            ),
            spread(
                &mut pairs
                    .iter()
                    .map(|&(t, _)| target_rest[t].distance_squared(ct)),
            ),
        );
        let scale = if ss > 0.0 && st > 0.0 {
            (st / ss).sqrt()
        } else {
            1.0
        };
        let landmarks = Landmarks {
            hips: 0,
            head: 0,
            legs: [[0; 3]; 2],
            toes: [None; 2],
        };
        Retarget {
            copy: true,
            unturn_swing: vec![g.conjugate(); n],
            correct: vec![false; n],
            spine_chain: Vec::new(),
            in_spine: vec![false; n],
            source_head: 0,
            above_hips: vec![false; n],
            root: 0,
            root_to_hips: Vec3::ZERO,
            target: target.clone(),
            source_of,
            toward: vec![None; n],
            g,
            scale,
            up: Vec3::Y,
            source_hips: 0,
            source_hips_rest: Vec3::ZERO,
            target_hips_rest: Vec3::ZERO,
            target_landmarks: landmarks,
            target_rest: target_rest.to_vec(),
        }
    }

    /// The target skeleton.
    pub fn target(&self) -> &Skeleton {
        &self.target
    }

    /// Target lengths per source length (the legs' ratio), which scales the hips' path.
    pub fn scale(&self) -> f32 {
        self.scale
    }

    /// The rotation from the source's frame to the target's.
    pub fn global_rotation(&self) -> Quat {
        self.g
    }

    /// The source joint of every target joint.
    pub fn sources(&self) -> &[Option<usize>] {
        &self.source_of
    }

    /// One frame: the target's local transforms (into `out`, one per target joint) from the
    /// source's world matrices `source_world` at that frame. Per target joint a few quaternion
    /// products; nothing per vertex.
    pub fn pose(&self, source_world: &[Mat4], out: &mut Vec<LocalTransform>) {
        // POI 32: retargeting one frame — the source's world rotations, turned into the target's
        // frame and swung by the rest-pose difference, become the target's world rotations.
        let n = self.target.len();
        out.clear();
        let mut world_rot: Vec<Quat> = Vec::with_capacity(n);
        // A world matrix of a BVH pose is a rotation and a translation: its 3×3 part is
        // orthonormal, so the quaternion is unit to rounding (the locals are normalised once,
        // at the end, rather than every product on the way).
        let rot = |m: &Mat4| Quat::from_mat3(&Mat3::from_mat4(*m));
        let pos = |m: &Mat4| m.w_axis.truncate();
        for t in 0..n {
            let parent = self.target.joints[t].parent;
            let parent_rot = parent.map_or(Quat::IDENTITY, |p| world_rot[p]);
            let w = match self.source_of[t] {
                // The hips' ancestors (a handle root above them) keep the rest rotation.
                _ if self.above_hips[t] => Quat::IDENTITY,
                Some(s) => {
                    // G · W_a · G⁻¹ · S_b, with G⁻¹ · S_b computed once.
                    let mut q = self.g * rot(&source_world[s]) * self.unturn_swing[t];
                    if let (Some((c, sc)), true) = (self.toward[t], self.correct[t]) {
                        // Onto the source's actual direction (a rotated twist joint between s
                        // and sc bends it away from W_a · d_A).
                        let want = self.g * (pos(&source_world[sc]) - pos(&source_world[s]));
                        let have = q * (self.target_rest[c] - self.target_rest[t]);
                        if want.length_squared() > 0.0 && have.length_squared() > 0.0 {
                            q = (Quat::from_rotation_arc(have.normalize(), want.normalize()) * q)
                                .normalize();
                        }
                    }
                    q
                }
                None => parent_rot,
            };
            world_rot.push(w);
        }
        // The spine as a whole: each mapped segment points where the source's does, but two
        // spines cut into segments at different places bend differently as a whole (MakeHuman's
        // five vertebrae and three neck joints against CMU's three and two): the hips → head
        // direction of a bowed fighting stance came out 15° off. One turn of the whole chain
        // (hips to head, and what hangs from it unmapped) puts the head where the source's is,
        // seen from the hips; the arms' and legs' own rotations are kept, so their directions
        // stay exact.
        if let Some(turn) = self.spine_turn(source_world, &world_rot) {
            for t in 0..n {
                if self.in_spine[t] {
                    world_rot[t] = (turn * world_rot[t]).normalize();
                } else if self.source_of[t].is_none() && !self.above_hips[t] {
                    if let Some(parent) = self.target.joints[t].parent {
                        world_rot[t] = world_rot[parent];
                    }
                }
            }
        }
        for t in 0..n {
            // A joint with no source turns with its parent: its local rotation is exactly the
            // rest's, the identity (no product to round, nothing to normalise).
            let rotation = if self.source_of[t].is_none() || self.above_hips[t] {
                Quat::IDENTITY
            } else {
                let parent_rot = self.target.joints[t]
                    .parent
                    .map_or(Quat::IDENTITY, |p| world_rot[p]);
                (parent_rot.conjugate() * world_rot[t]).normalize()
            };
            out.push(LocalTransform {
                translation: self.target.joints[t].offset,
                rotation,
            });
        }
        // The hips' place: the source's, relative to its rest, scaled and turned, from the
        // target's rest, then lifted onto the ground. The joints above the hips keep their
        // rest rotation (identity), so the root goes where the hips must be minus the rest
        // offsets in between (any rotation of the source's joints above its hips is already in
        // the hips' own world rotation).
        if self.copy {
            // Each root where the source's is, turned and scaled.
            for (t, joint) in self.target.joints.iter().enumerate() {
                if let (None, Some(s)) = (joint.parent, self.source_of[t]) {
                    out[t].translation = self.g * pos(&source_world[s]) * self.scale;
                }
            }
            return;
        }
        let moved = self.g * (pos(&source_world[self.source_hips]) - self.source_hips_rest);
        let hips = self.target_hips_rest + moved * self.scale;
        out[self.root].translation = hips - self.root_to_hips;
    }

    /// The one turn of the spine (about its first joint above the hips) that puts the head on
    /// the source's hips → head direction, seen from the hips. With `a` the hips → first spine
    /// joint (fixed: the hips keep their rotation) and `b` the first spine joint → head, the
    /// head must land at `t·ŵ` for the unit direction `ŵ` wanted: `|t·ŵ − a| = |b|` gives `t`
    /// (the far root of the quadratic), and the turn is the arc from `b` to `t·ŵ − a`. `None`
    /// where there is nothing to turn or no such point (a head nearer the hips than the spine
    /// allows).
    fn spine_turn(&self, source_world: &[Mat4], world_rot: &[Quat]) -> Option<Quat> {
        let chain = &self.spine_chain;
        let (&first, rest) = chain.split_first()?;
        if rest.is_empty() {
            return None;
        }
        let offset = |j: usize| {
            let parent = self.target.joints[j].parent.unwrap_or(j);
            world_rot[parent] * self.target.joints[j].offset
        };
        let a = offset(first);
        let b: Vec3 = rest.iter().map(|&j| offset(j)).sum();
        let pos = |m: &Mat4| m.w_axis.truncate();
        let want = (self.g
            * (pos(&source_world[self.source_head]) - pos(&source_world[self.source_hips])))
        .try_normalize()?;
        let ab = a.dot(want);
        let disc = ab * ab - a.length_squared() + b.length_squared();
        if disc < 0.0 || b.length_squared() == 0.0 {
            return None;
        }
        let c = want * (ab + disc.sqrt()) - a;
        Some(Quat::from_rotation_arc(
            b.try_normalize()?,
            c.try_normalize()?,
        ))
    }

    /// The height along `up` of the lowest foot or toe joint at a pose.
    fn lowest_foot(world: &[Mat4], l: &Landmarks, up: Vec3) -> f32 {
        let mut low = f32::INFINITY;
        for side in 0..2 {
            for j in [Some(l.legs[side][2]), l.toes[side]].into_iter().flatten() {
                low = low.min(world[j].w_axis.truncate().dot(up));
            }
        }
        low
    }

    /// `out` (what [`Retarget::clip`] made) lifted along the target's up axis so that over the
    /// clip its lowest foot comes down exactly to the height of its feet in its bind pose (the
    /// character's ground): a clip whose feet touch the ground touches it on the character, and
    /// every height above it is the clip's times the scale (the hips' path is scaled, so a jump
    /// is as high, in leg lengths). Only the root's position channels change; the poses are not
    /// computed again.
    pub fn onto_ground(&self, out: Clip) -> Clip {
        let up = self.up;
        let rest: Vec<Mat4> = self
            .target_rest
            .iter()
            .map(|&p| Mat4::from_translation(p))
            .collect();
        let rest_low = Retarget::lowest_foot(&rest, &self.target_landmarks, up);
        // Every frame: a foot that touches the ground once must not be missed.
        let mut world = Vec::new();
        let mut low = f32::INFINITY;
        for f in 0..out.frame_count() {
            out.world_at_frame(f, &mut world);
            low = low.min(Retarget::lowest_foot(&world, &self.target_landmarks, up));
        }
        // A BVH's rest pose stands wherever its root's OFFSET puts it (the CMU files have the
        // hips at the origin and the feet below it), so the clip's ground is taken to be its
        // lowest foot over the clip, and the character's its feet in its bind pose.
        let lift = up * (rest_low - low);
        if !lift.is_finite() || lift == Vec3::ZERO {
            return out;
        }
        let Clip {
            skeleton,
            mut motion,
            ..
        } = out;
        let root = &skeleton.joints[self.root];
        for f in 0..motion.frame_count {
            let row = f * motion.channels + root.channel_start;
            for (k, c) in root.channels.iter().enumerate() {
                if !c.is_rotation() {
                    motion.values[row + k] += lift[c.axis()];
                }
            }
        }
        let frames = motion.frame_count;
        Clip::new(
            Bvh {
                skeleton,
                motion,
                declared_frames: frames as u64,
                warnings: Vec::new(),
            },
            TranslationMode::Replace,
        )
    }

    /// The whole clip on the target's skeleton: the same frames and frame time, each frame's
    /// channels the Euler angles (in the target's `Zrotation Yrotation Xrotation` order) of
    /// [`Retarget::pose`], the root's position channels its place. [`Retarget::onto_ground`]
    /// then puts its feet on the character's ground.
    pub fn clip(&self, clip: &Clip) -> Clip {
        let frames = clip.frame_count();
        let channels = self.target.channel_count();
        let mut values = Vec::with_capacity(frames * channels);
        let (mut world, mut locals) = (Vec::new(), Vec::new());
        for f in 0..frames {
            clip.world_at_frame(f, &mut world);
            self.pose(&world, &mut locals);
            push_channels(&self.target, &locals, &mut values);
        }
        let bvh = Bvh {
            skeleton: self.target.clone(),
            motion: Motion {
                frame_time: clip.frame_time(),
                frame_count: frames,
                channels,
                values,
            },
            declared_frames: frames as u64,
            warnings: Vec::new(),
        };
        Clip::new(bvh, TranslationMode::Replace)
    }
}

/// One frame's channel values for a BVH-form skeleton (position channels: the local
/// translation, replacing OFFSET; rotation channels: the Euler angles of the local rotation in
/// the order the joint lists them), appended to `out`.
pub(crate) fn push_channels(skeleton: &Skeleton, locals: &[LocalTransform], out: &mut Vec<f32>) {
    use crate::anim::Channel::*;
    for (joint, local) in skeleton.joints.iter().zip(locals) {
        let rotations: Vec<_> = joint
            .channels
            .iter()
            .filter(|c| c.is_rotation())
            .copied()
            .collect();
        let angles = euler_degrees(local.rotation, &rotations);
        let mut r = angles.iter();
        for c in &joint.channels {
            match c {
                Xposition => out.push(local.translation.x),
                Yposition => out.push(local.translation.y),
                Zposition => out.push(local.translation.z),
                _ => out.push(r.next().copied().unwrap_or(0.0)),
            }
        }
    }
}

/// The angles, in degrees, of `q` as the product of rotations about the axes `order` lists
/// (`[Zrotation, Yrotation, Xrotation]`: q = Rz · Ry · Rx, as the BVH reader composes them).
/// Three distinct axes only (what every BVH-form skeleton here has); anything else gives zeros.
/// In f64, so that a rotation near the gimbal lock keeps its precision.
pub(crate) fn euler_degrees(q: Quat, order: &[crate::anim::Channel]) -> [f32; 3] {
    use crate::anim::Channel::*;
    use glam::EulerRot;
    let rot = match order {
        [Xrotation, Yrotation, Zrotation] => EulerRot::XYZ,
        [Xrotation, Zrotation, Yrotation] => EulerRot::XZY,
        [Yrotation, Xrotation, Zrotation] => EulerRot::YXZ,
        [Yrotation, Zrotation, Xrotation] => EulerRot::YZX,
        [Zrotation, Xrotation, Yrotation] => EulerRot::ZXY,
        [Zrotation, Yrotation, Xrotation] => EulerRot::ZYX,
        _ => return [0.0; 3],
    };
    let q = DQuat::from_xyzw(q.x as f64, q.y as f64, q.z as f64, q.w as f64).normalize();
    let (a, b, c) = q.to_euler(rot);
    [
        a.to_degrees() as f32,
        b.to_degrees() as f32,
        c.to_degrees() as f32,
    ]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::anim::Channel::*;

    /// glam's `EulerRot::ZYX` is `Rz(a) · Ry(b) · Rx(c)`, the BVH reader's order for
    /// `Zrotation Yrotation Xrotation`: the angles read back give the rotation.
    #[test]
    fn euler_angles_read_back_through_the_bvh_decode() {
        let orders = [
            [Zrotation, Yrotation, Xrotation],
            [Zrotation, Xrotation, Yrotation],
            [Xrotation, Yrotation, Zrotation],
            [Yrotation, Xrotation, Zrotation],
        ];
        for (i, order) in orders.iter().enumerate() {
            for k in 0..50 {
                let t = (i * 50 + k) as f32;
                let q = Quat::from_euler(
                    glam::EulerRot::XYZ,
                    (t * 0.37).sin() * 3.0,
                    (t * 0.71).cos() * 1.5,
                    (t * 1.3).sin() * 3.0,
                )
                .normalize();
                let angles = euler_degrees(q, order);
                let joint = crate::anim::Joint {
                    name: "j".into(),
                    parent: None,
                    offset: Vec3::ZERO,
                    channels: order.to_vec(),
                    channel_start: 0,
                    line: 0,
                };
                let back = crate::anim::pose::local_from_channels(&joint, None, &angles).rotation;
                assert!(
                    back.dot(q).abs() > 1.0 - 1e-6,
                    "{order:?} {q:?} -> {angles:?} -> {back:?}"
                );
            }
        }
    }
}

/// The most joints a skeleton may have to be retargeted (from or onto): far more than any
/// character (MakeHuman's default rig has 163), few enough that the matching, which looks at
/// pairs of joints along their chains, stays well under a second.
pub const MAX_JOINTS: usize = 10_000;

/// The most channel values a retargeted clip may hold (frames × the target's channels): 512 MiB
/// of `f32`, more than an hour at 120 fps of a 163-joint rig; a bigger one is refused in one
/// line rather than allocated.
pub(crate) const MAX_VALUES: usize = 1 << 27;

/// `--retarget`: whether a clip for another skeleton is retargeted.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Retargeting {
    /// Humanoid bones matched by name and structure ([`humanoid::find`]), the rest by name.
    #[default]
    Auto,
    /// No matching: the clip's skeleton must be the character's, joint for joint (by name and
    /// parent); the first joint that differs is named.
    Off,
}

impl std::str::FromStr for Retargeting {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "auto" => Ok(Retargeting::Auto),
            "off" => Ok(Retargeting::Off),
            _ => Err(format!("expected auto or off, found \"{s}\"")),
        }
    }
}

/// A `--map FILE.json`: source joint name → target joint name (`null`: leave that source joint
/// unmapped), overriding what the names and the structure found.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct UserMap {
    /// The file, as messages name it.
    pub file: String,
    /// (target joint, source joint) names; `None` leaves the target joint unmapped.
    pub pairs: Vec<(String, Option<String>)>,
}

impl UserMap {
    /// Reads a map file: one JSON object of strings (or `null`s).
    pub fn load(path: &std::path::Path) -> Result<UserMap, RetargetError> {
        let file = crate::input::shown_path(path);
        let text = crate::input::read_text(path, crate::input::TextKind::Json)
            .map_err(|e| RetargetError(e.to_string()))?;
        UserMap::parse(&text, &file)
    }

    /// [`UserMap::load`] for bytes in memory.
    pub fn parse(text: &[u8], file: &str) -> Result<UserMap, RetargetError> {
        let text = text.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(text);
        // Read as a list of entries, in order, so that a joint given twice is seen (a JSON
        // object read into a map keeps only the last).
        let entries: Entries = serde_json::from_slice(text).map_err(|e| {
            let what = match e.classify() {
                serde_json::error::Category::Data => {
                    "expected a JSON object of source joint \
                                                      → target joint names, such as \
                                                      {\"LeftArm\": \"upper_arm.L\"}"
                }
                _ => "not JSON",
            };
            RetargetError(format!(
                "{file}:{}:{}: {what}: {}",
                e.line(),
                e.column(),
                crate::input::shown(&e.to_string())
            ))
        })?;
        let mut seen = std::collections::HashSet::new();
        for (k, _) in &entries.0 {
            if !seen.insert(k.as_str()) {
                return Err(RetargetError(format!(
                    "{file}: \"{}\" is given twice; a clip joint maps to one joint",
                    crate::input::shown(k)
                )));
            }
        }
        let object = entries.0;
        let mut pairs = Vec::with_capacity(object.len());
        for (k, v) in &object {
            let to = match v {
                serde_json::Value::String(s) => Some(s.clone()),
                serde_json::Value::Null => None,
                other => {
                    return Err(RetargetError(format!(
                        "{file}: \"{}\" maps to {}, not a joint name (or null)",
                        crate::input::shown(k),
                        crate::input::shown(&other.to_string())
                    )))
                }
            };
            pairs.push((k.clone(), to));
        }
        Ok(UserMap {
            file: file.to_string(),
            pairs,
        })
    }
}

/// A JSON object's entries in order, duplicates kept.
struct Entries(Vec<(String, serde_json::Value)>);

impl<'de> serde::Deserialize<'de> for Entries {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct Visit;
        impl<'de> serde::de::Visitor<'de> for Visit {
            type Value = Entries;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("a JSON object of joint names")
            }
            fn visit_map<A: serde::de::MapAccess<'de>>(
                self,
                mut m: A,
            ) -> Result<Entries, A::Error> {
                let mut entries = Vec::new();
                while let Some(entry) = m.next_entry::<String, serde_json::Value>()? {
                    entries.push(entry);
                }
                Ok(Entries(entries))
            }
        }
        d.deserialize_map(Visit)
    }
}

/// How [`onto`] matches two skeletons.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct RetargetOptions {
    /// Retarget, or copy joint for joint.
    pub mode: Retargeting,
    /// Pairs given by hand, over the names' guesses.
    pub map: Option<UserMap>,
}

/// What [`between`] matched, for `vkskin map` and `-v`.
#[derive(Clone, Debug)]
pub struct Matching {
    /// The humanoid bones found in the clip's skeleton.
    pub source: humanoid::HumanoidMap,
    /// The humanoid bones found in the character's skeleton.
    pub target: humanoid::HumanoidMap,
    /// (target joint, source joint), every pair the retargeting uses.
    pub pairs: Vec<(usize, usize)>,
}

fn landmarks(map: &humanoid::HumanoidMap) -> Option<Landmarks> {
    use humanoid::Bone::*;
    Some(Landmarks {
        hips: map.get(Hips)?,
        head: map.get(Head)?,
        legs: [
            [
                map.get(LeftUpperLeg)?,
                map.get(LeftLowerLeg)?,
                map.get(LeftFoot)?,
            ],
            [
                map.get(RightUpperLeg)?,
                map.get(RightLowerLeg)?,
                map.get(RightFoot)?,
            ],
        ],
        toes: [map.get(LeftToes), map.get(RightToes)],
    })
}

/// The nearest ancestor of `j` (or `j`) for which `mapped` holds.
fn mapped_ancestor(
    skeleton: &Skeleton,
    mut j: usize,
    mapped: impl Fn(usize) -> bool,
) -> Option<usize> {
    loop {
        j = skeleton.joints[j].parent?;
        if mapped(j) {
            return Some(j);
        }
    }
}

/// Matches `source` onto `target` (each at its rest positions) and makes the alignment.
/// `source_file` and `target_file` name them in errors.
#[allow(clippy::too_many_arguments)]
pub fn between(
    source: &Skeleton,
    source_rest: &[Vec3],
    source_file: &str,
    target: &Skeleton,
    target_rest: &[Vec3],
    target_file: &str,
    options: &RetargetOptions,
) -> Result<(Retarget, Matching), RetargetError> {
    use humanoid::Bone;
    for (skeleton, file) in [(source, source_file), (target, target_file)] {
        if skeleton.len() > MAX_JOINTS {
            return Err(RetargetError(format!(
                "{file}: {} joints, more than the {MAX_JOINTS} vkskin retargets",
                skeleton.len()
            )));
        }
    }
    let mut hs = humanoid::find(source, source_rest);
    let mut ht = humanoid::find(target, target_rest);
    let mut source_used = vec![false; source.len()];
    let mut target_of_source: Vec<Option<usize>> = vec![None; source.len()];
    let mut pairs: Vec<(usize, usize)> = Vec::new();
    let mut target_taken = vec![false; target.len()];
    // The same rig on both sides (the same joint names under the same parents, in any order):
    // every joint is paired with its namesake and its motion copied (see `Retarget::copy`).
    let by_name = same_structure(source, target);
    // One rig in one posture: copied. One rig (the same names) in another posture (an A-pose
    // copy of a T-pose skeleton) is retargeted like any other pair.
    let same_posture = match &by_name {
        Ok(pairs) => same_posture(source_rest, target_rest, pairs, &hs, &ht),
        Err(_) => false,
    };
    if options.mode == Retargeting::Off || (same_posture && options.map.is_none()) {
        if options.map.is_some() {
            return Err(RetargetError(
                "a humanoid map has no use with retargeting off (the clip's joints are the \
                 character's, joint for joint)"
                    .into(),
            ));
        }
        let pairs = by_name.map_err(|joint| {
            RetargetError(format!(
                "with retargeting off, {source_file} is not made for {target_file}: its joint \
                 \"{}\" {}; retarget it instead",
                crate::input::shown(&target.joints[joint].name),
                match source.find(&target.joints[joint].name) {
                    None => "is not in the clip".to_string(),
                    Some(_) => "hangs from another parent in the clip".to_string(),
                }
            ))
        })?;
        let retarget = Retarget::copy(source_rest, target, target_rest, &pairs);
        return Ok((
            retarget,
            Matching {
                source: hs,
                target: ht,
                pairs,
            },
        ));
    }
    {
        // The user's pairs first: each fills the bone it is on the other side.
        let mut user_pairs = Vec::new();
        if let Some(map) = &options.map {
            let mut seen_target: std::collections::HashMap<usize, &str> = Default::default();
            for (from, to) in &map.pairs {
                let s = source.find(from).ok_or_else(|| {
                    RetargetError(format!(
                        "{}: \"{}\" is no joint of {source_file}",
                        map.file,
                        crate::input::shown(from)
                    ))
                })?;
                source_used[s] = true; // decided by the user, mapped or not
                let Some(to) = to else {
                    if let Some(b) = hs.bone_of(s) {
                        hs.set(b, None);
                    }
                    continue;
                };
                let t = target.find(to).ok_or_else(|| {
                    RetargetError(format!(
                        "{}: \"{}\" is no joint of {target_file}",
                        map.file,
                        crate::input::shown(to)
                    ))
                })?;
                if let Some(other) = seen_target.insert(t, from) {
                    return Err(RetargetError(format!(
                        "{}: \"{}\" and \"{}\" both map to \"{}\"; a target joint takes one source",
                        map.file,
                        crate::input::shown(other),
                        crate::input::shown(from),
                        crate::input::shown(to)
                    )));
                }
                match (hs.bone_of(s), ht.bone_of(t)) {
                    (Some(b), _) => {
                        if let Some(old) = ht.bone_of(t) {
                            ht.set(old, None);
                        }
                        ht.set(b, Some(t));
                    }
                    (None, Some(b)) => hs.set(b, Some(s)),
                    (None, None) => user_pairs.push((t, s)),
                }
            }
        }
        for (map, skeleton, file) in [(&hs, source, source_file), (&ht, target, target_file)] {
            humanoid::require(map, skeleton).map_err(|e| {
                RetargetError(match &options.map {
                    // The map's pairs made it so: say which file did.
                    Some(m) => format!(
                        "{file}: {} once {} is applied (its pairs take bones from where the \
                         names put them)",
                        e.trim_end_matches("; give a map of its humanoid bones"),
                        m.file
                    ),
                    None => format!("{file}: {e}"),
                })
            })?;
        }
        for &b in Bone::ALL {
            if let (Some(t), Some(s)) = (ht.get(b), hs.get(b)) {
                if !target_taken[t] {
                    pairs.push((t, s));
                    target_taken[t] = true;
                    source_used[s] = true;
                }
            }
        }
        for (t, s) in user_pairs {
            if !target_taken[t] {
                pairs.push((t, s));
                target_taken[t] = true;
            }
        }
        // Then the joints both skeletons name alike (fingers, face, twist joints of one rig
        // family), where they hang in the same place: below the same matched joint.
        for &(t, s) in &pairs {
            target_of_source[s] = Some(t);
        }
        for t in 0..target.len() {
            if target_taken[t] {
                continue;
            }
            let Some(s) = source.find(&target.joints[t].name) else {
                continue;
            };
            if source_used[s] {
                continue;
            }
            let ta = mapped_ancestor(target, t, |j| target_taken[j]);
            let sa = mapped_ancestor(source, s, |j| source_used[j]);
            let agree = match (ta, sa) {
                (Some(ta), Some(sa)) => target_of_source[sa] == Some(ta),
                (None, None) => true,
                _ => false,
            };
            if agree {
                pairs.push((t, s));
                target_taken[t] = true;
                source_used[s] = true;
                target_of_source[s] = Some(t);
            }
        }
    }
    let ls = landmarks(&hs).ok_or_else(|| {
        RetargetError(format!(
            "{source_file}: no hips, head and legs found to measure the skeleton by; give a map of its humanoid bones"
        ))
    })?;
    let lt = landmarks(&ht).ok_or_else(|| {
        RetargetError(format!(
            "{target_file}: no hips, head and legs found to measure the skeleton by; give a map of its humanoid bones"
        ))
    })?;
    // A bone's direction: up the spine first, then the other humanoid bones, then the rest.
    let prefer = |c: usize| match ht.bone_of(c) {
        Some(Bone::Spine | Bone::Chest | Bone::UpperChest | Bone::Neck | Bone::Head) => 0,
        Some(_) => 1,
        None => 2,
    };
    let retarget = Retarget::new(
        source,
        source_rest,
        ls,
        target,
        target_rest,
        lt,
        &pairs,
        prefer,
        // The limbs' long bones: their rest directions are the posture (T against A).
        |t| {
            matches!(
                ht.bone_of(t),
                Some(
                    Bone::LeftUpperArm
                        | Bone::LeftLowerArm
                        | Bone::RightUpperArm
                        | Bone::RightLowerArm
                        | Bone::LeftUpperLeg
                        | Bone::LeftLowerLeg
                        | Bone::RightUpperLeg
                        | Bone::RightLowerLeg
                )
            )
        },
    )
    .map_err(|e| RetargetError(format!("{source_file} onto {target_file}: {e}")))?;
    Ok((
        retarget,
        Matching {
            source: hs,
            target: ht,
            pairs,
        },
    ))
}

/// The BVH form of a skeleton: the same joints and rest positions, six channels on each root
/// and `Zrotation Yrotation Xrotation` on every other joint (so that every rotation can be
/// written), as [`crate::character::bvh_skeleton`] makes a character's.
pub fn bvh_form(skeleton: &Skeleton) -> Skeleton {
    let rest = skeleton.rest_positions();
    let joints: Vec<crate::character::BindJoint> = skeleton
        .joints
        .iter()
        .zip(&rest)
        .map(|(j, &p)| crate::character::BindJoint {
            name: j.name.clone(),
            parent: j.parent,
            position: p,
        })
        .collect();
    let world = skeleton.rest_world();
    let tips: Vec<(usize, Vec3)> = skeleton
        .end_sites
        .iter()
        .map(|e| (e.parent, world[e.parent].transform_point3(e.offset)))
        .collect();
    crate::character::bvh_skeleton(&joints, &tips)
}

/// The (target joint, source joint) pairs when the two skeletons are one rig: as many joints,
/// each target joint's name in the source under a parent of the same name (in any order: a
/// MakeHuman BVH lists a joint's children in another order than its `.mhskel`). Else the first
/// target joint that is not so.
fn same_structure(source: &Skeleton, target: &Skeleton) -> Result<Vec<(usize, usize)>, usize> {
    let index: std::collections::HashMap<&str, usize> = source
        .joints
        .iter()
        .enumerate()
        .map(|(i, j)| (j.name.as_str(), i))
        .collect();
    fn parent_name(s: &Skeleton, p: Option<usize>) -> Option<&str> {
        p.map(|p| s.joints[p].name.as_str())
    }
    let mut pairs = Vec::with_capacity(target.len());
    for (t, joint) in target.joints.iter().enumerate() {
        match index.get(joint.name.as_str()) {
            Some(&s)
                if parent_name(source, source.joints[s].parent)
                    == parent_name(target, joint.parent) =>
            {
                pairs.push((t, s))
            }
            _ => return Err(t),
        }
    }
    if source.len() != target.len() || index.len() != source.len() {
        // A joint of the clip the character lacks (or a name used twice).
        return Err(target.len().saturating_sub(1));
    }
    Ok(pairs)
}

/// The most a limb bone's rest direction may differ between two skeletons of one rig for a
/// clip to be copied rather than retargeted.
pub(crate) const SAME_POSTURE_DEGREES: f32 = 10.0;

/// Whether two skeletons of one rig (`pairs` by name) stand in one posture: each of the limbs'
/// long bones (upper and lower arms and legs, as the humanoid maps find them) points the same
/// way at rest, within [`SAME_POSTURE_DEGREES`], once the source is turned by the rotation that
/// best fits its rest joints onto the target's. A rig with no humanoid limbs has nothing that
/// could be in another posture by design, and counts as the same.
fn same_posture(
    source_rest: &[Vec3],
    target_rest: &[Vec3],
    pairs: &[(usize, usize)],
    hs: &humanoid::HumanoidMap,
    ht: &humanoid::HumanoidMap,
) -> bool {
    use humanoid::Bone::*;
    let g = fitted_rotation(source_rest, target_rest, pairs);
    let limbs = [
        (LeftUpperArm, LeftLowerArm),
        (LeftLowerArm, LeftHand),
        (RightUpperArm, RightLowerArm),
        (RightLowerArm, RightHand),
        (LeftUpperLeg, LeftLowerLeg),
        (LeftLowerLeg, LeftFoot),
        (RightUpperLeg, RightLowerLeg),
        (RightLowerLeg, RightFoot),
    ];
    let cos = SAME_POSTURE_DEGREES.to_radians().cos();
    limbs.iter().all(
        |&(a, b)| match (ht.get(a), ht.get(b), hs.get(a), hs.get(b)) {
            (Some(ta), Some(tb), Some(sa), Some(sb)) => {
                let dt = (target_rest[tb] - target_rest[ta]).normalize_or_zero();
                let ds = (g * (source_rest[sb] - source_rest[sa])).normalize_or_zero();
                dt.dot(ds) >= cos
            }
            _ => true,
        },
    )
}

/// The rotation that best takes the source's rest joints (about their centre) onto the
/// target's, for pairs of one rig.
fn fitted_rotation(source_rest: &[Vec3], target_rest: &[Vec3], pairs: &[(usize, usize)]) -> Quat {
    let centre = |points: &mut dyn Iterator<Item = Vec3>| {
        let (sum, count) = points.fold((Vec3::ZERO, 0usize), |(s, c), p| (s + p, c + 1));
        sum / count.max(1) as f32
    };
    let cs = centre(&mut pairs.iter().map(|&(_, s)| source_rest[s]));
    let ct = centre(&mut pairs.iter().map(|&(t, _)| target_rest[t]));
    best_rotation(
        pairs
            .iter()
            .map(|&(t, s)| (source_rest[s] - cs, target_rest[t] - ct)),
    )
}

/// The rotation `R` that best takes each `a` onto its `b` (least squares: Kabsch's problem),
/// as the orthogonal factor of the polar decomposition of `Σ b·aᵀ`, by Newton's iteration
/// `R ← (R + R⁻ᵀ)/2`. The identity where the points do not pin a rotation down (all in a
/// line, or a mirror fits best).
fn best_rotation(pairs: impl Iterator<Item = (Vec3, Vec3)>) -> Quat {
    let mut m = glam::DMat3::ZERO;
    for (a, b) in pairs {
        let (a, b) = (a.as_dvec3(), b.as_dvec3());
        m += glam::DMat3::from_cols(b * a.x, b * a.y, b * a.z);
    }
    let size: f64 = m.to_cols_array().iter().map(|x| x * x).sum();
    let det = m.determinant();
    if det.is_nan() || det <= 1e-12 * size.powf(1.5) {
        return Quat::IDENTITY;
    }
    let mut r = m;
    for _ in 0..60 {
        r = (r + r.inverse().transpose()) * 0.5;
    }
    let q = glam::DQuat::from_mat3(&r).normalize();
    Quat::from_xyzw(q.x as f32, q.y as f32, q.z as f32, q.w as f32)
}

/// `clip` retargeted onto `target` (a BVH-form skeleton, [`bvh_form`]): the new clip, ready to
/// play on the target, and what was matched.
pub fn onto(
    clip: &Clip,
    clip_file: &str,
    target: &Skeleton,
    target_file: &str,
    options: &RetargetOptions,
) -> Result<(Clip, Matching), RetargetError> {
    let values = clip.frame_count().checked_mul(target.channel_count());
    if values.is_none_or(|v| v > MAX_VALUES) {
        return Err(RetargetError(format!(
            "{clip_file} onto {target_file}: {} frames of {} channels are more than the {} \
             values vkskin retargets at once; cut the clip",
            clip.frame_count(),
            target.channel_count(),
            MAX_VALUES
        )));
    }
    let source_rest = clip.skeleton.rest_positions();
    let target_rest = target.rest_positions();
    let (retarget, matching) = between(
        &clip.skeleton,
        &source_rest,
        clip_file,
        target,
        &target_rest,
        target_file,
        options,
    )?;
    // A clip made for this very rig plays as it is: its own feet are where its author put
    // them, even where they dip below the rest pose's.
    let out = retarget.clip(clip);
    if retarget.copy {
        return Ok((out, matching));
    }
    Ok((retarget.onto_ground(out), matching))
}
