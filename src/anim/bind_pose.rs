//! Which pose the mesh is bound in, per clip.
//!
//! The usual answer is the rest pose: every joint at its OFFSET, no rotation. Most exporters
//! write a T-pose there. Some (Rokoko, Maya-style rigs with joint orients) write every OFFSET
//! along the joint's local +X axis instead: in the zero-rotation pose every local frame is the
//! world's, so every chain runs straight along world X — one line, or a broom of parallel
//! chains where the branches off the hips and the chest keep their offsets — and it is the
//! frames' large constant rotations that stand the figure up. Bound in that star, a mesh (or
//! the mannequin, built around the bones) lies on the ground, torn, without head or legs.
//!
//! A rest pose can also be a figure and still a poor one to build the mannequin in: arms hanging
//! straight down with the hands against the thighs (CMU's conversions) put a hand inside a thigh,
//! and the mannequin's wall between parts that touch only by accident cuts that hand off.
//!
//! [`Clip::bind_pose`] chooses: with [`BindPose::Auto`],
//! 1. the rest pose when it is a plausible figure ([`plausible`]) with its limbs apart
//!    (`touching`);
//! 2. else the first frame tried (at most `AUTO_FRAMES_TRIED`, evenly spaced, so that a long
//!    clip costs no more than a short one) that is both;
//! 3. else, the rest pose being a figure whose limbs only touch, the rest pose (a frame whose
//!    limbs touch too is no better, and the rest pose is what exporters meant);
//! 4. else the first frame tried that is a plausible figure at all;
//! 5. else the rest pose, with the doubt said ([`ChosenPose::doubt`]): the programs warn,
//!    naming `--up` and a concrete `--bind-pose frame:N` ([`Clip::suggested_bind_frame`]).
//!
//! The first, not the best, frame: the first frame of a capture is usually its calibration
//! pose, and a choice that does not depend on the rest of the clip is one a user can predict
//! and repeat (`info` prints it, `--bind-pose frame:N` gives it back). It returns the world
//! matrices of the chosen pose (BVH space) and one line saying why.

use glam::Mat4;

use super::pose::Clip;
use super::skeleton::{Skeleton, UpAxis};

/// `--bind-pose rest|frame:N|auto`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum BindPose {
    /// The zero-rotation pose (every joint at its OFFSET).
    Rest,
    /// Frame `N` of the clip.
    Frame(usize),
    /// The rest pose when it is a plausible figure with its limbs apart, else the first frame
    /// that is (see the module documentation for the whole order).
    #[default]
    Auto,
}

impl std::str::FromStr for BindPose {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "rest" => Ok(BindPose::Rest),
            "auto" => Ok(BindPose::Auto),
            _ => match s.strip_prefix("frame:").map(str::parse::<usize>) {
                Some(Ok(n)) => Ok(BindPose::Frame(n)),
                _ => Err(format!(
                    "expected rest, frame:N (a frame number) or auto, found \"{}\"",
                    crate::input::shown(s)
                )),
            },
        }
    }
}

impl std::fmt::Display for BindPose {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            BindPose::Rest => write!(f, "rest"),
            BindPose::Frame(n) => write!(f, "frame:{n}"),
            BindPose::Auto => write!(f, "auto"),
        }
    }
}

/// The pose [`Clip::bind_pose`] chose.
#[derive(Clone, Debug, PartialEq)]
pub struct ChosenPose {
    /// Every joint's world matrix in that pose, BVH space.
    pub world: Vec<Mat4>,
    /// `None` for the rest pose, else the frame.
    pub frame: Option<usize>,
    /// One line: why this pose (`the rest pose is a plausible figure`, ...).
    pub reason: String,
    /// Why the pose is no plausible figure ([`plausible`]): a pose asked for that is none, or
    /// the rest pose [`BindPose::Auto`] kept because no frame it tried was one either. The
    /// programs warn, naming `--bind-pose frame:N`. `None` when the pose is a plausible figure.
    pub doubt: Option<String>,
}

impl ChosenPose {
    /// `rest` or `frame N`, for messages.
    pub fn name(&self) -> String {
        match self.frame {
            None => "rest".to_string(),
            Some(f) => format!("frame {f}"),
        }
    }
}

/// How many frames [`BindPose::Auto`] looks at, at most, before giving up on finding a
/// plausible one (evenly spaced over the clip when it is longer).
pub(crate) const AUTO_FRAMES_TRIED: usize = 200;

impl Clip {
    /// The bind pose for this clip; see [`BindPose`]. `Err` only for a frame out of range.
    pub fn bind_pose(&self, choice: BindPose) -> Result<ChosenPose, String> {
        let rest = || self.skeleton.rest_world();
        match choice {
            BindPose::Rest => {
                let world = rest();
                let doubt = plausible(&self.skeleton, &world).err();
                Ok(ChosenPose {
                    world,
                    frame: None,
                    reason: "the rest pose, as asked".to_string(),
                    doubt,
                })
            }
            BindPose::Frame(f) => {
                if f >= self.frame_count() {
                    return Err(format!(
                        "bind pose frame {f} is out of range: the clip has {} frames",
                        self.frame_count()
                    ));
                }
                let mut world = Vec::new();
                self.world_at_frame_once(f, &mut Vec::new(), &mut world);
                let doubt = plausible(&self.skeleton, &world).err();
                Ok(ChosenPose {
                    world,
                    frame: Some(f),
                    reason: format!("frame {f}, as asked"),
                    doubt,
                })
            }
            BindPose::Auto => {
                let world = rest();
                // The rest pose when it is a figure with its limbs apart; else the first frame
                // tried that is; else the rest pose when it is a figure whose limbs only touch
                // (better than a frame where they touch too); else the first frame that is a
                // figure at all; else the rest pose, with the doubt said.
                let sk = &self.skeleton;
                let apart = |pose: &[Mat4]| touching(sk, pose).is_none();
                let why_not = match plausible(sk, &world) {
                    Ok(()) => match touching(sk, &world) {
                        None => {
                            return Ok(ChosenPose {
                                world,
                                frame: None,
                                reason: "the rest pose is a plausible figure".to_string(),
                                doubt: None,
                            })
                        }
                        Some(contact) => {
                            if let Some((f, pose)) = self.first_frame_where(apart) {
                                return Ok(ChosenPose {
                                    world: pose,
                                    frame: Some(f),
                                    reason: format!(
                                        "the rest pose has limbs against the body ({contact}); \
                                         frame {f} is a plausible figure with them apart"
                                    ),
                                    doubt: None,
                                });
                            }
                            return Ok(ChosenPose {
                                world,
                                frame: None,
                                reason: format!(
                                    "the rest pose is a plausible figure, its limbs against the \
                                     body ({contact}) as in every frame tried"
                                ),
                                doubt: None,
                            });
                        }
                    },
                    Err(why) => why,
                };
                let found = self
                    .first_frame_where(apart)
                    .or_else(|| self.first_frame_where(|_| true));
                if let Some((f, pose)) = found {
                    return Ok(ChosenPose {
                        world: pose,
                        frame: Some(f),
                        reason: format!(
                            "the rest pose is not a plausible figure ({why_not}); frame {f} is"
                        ),
                        doubt: None,
                    });
                }
                Ok(ChosenPose {
                    world,
                    frame: None,
                    reason: format!(
                        "the rest pose is not a plausible figure ({why_not}), but no frame is either; kept the rest pose"
                    ),
                    doubt: Some(why_not),
                })
            }
        }
    }
}

impl Clip {
    /// The first of the frames [`BindPose::Auto`] tries (at most [`AUTO_FRAMES_TRIED`], evenly
    /// spaced) that is a [`plausible`] figure and passes `also`, with its pose. Each frame is
    /// decoded on its own, not the whole clip with it, so `info` on a long clip stays fast.
    fn first_frame_where(&self, also: impl Fn(&[Mat4]) -> bool) -> Option<(usize, Vec<Mat4>)> {
        let n = self.frame_count();
        let step = n.div_ceil(AUTO_FRAMES_TRIED).max(1);
        let (mut scratch, mut pose) = (Vec::new(), Vec::new());
        for f in (0..n).step_by(step) {
            self.world_at_frame_once(f, &mut scratch, &mut pose);
            if plausible(&self.skeleton, &pose).is_ok() && also(&pose) {
                return Some((f, pose));
            }
        }
        None
    }

    /// The frame to name in a warning about a doubtful figure (`--bind-pose frame:N`): the
    /// first frame `auto` tries that is a plausible figure whose up axis is guessed with
    /// confidence ([`UpAxis::guess_in`]), else the first plausible one, else frame 0. `None`
    /// for a clip without frames. Bounded work, as `auto`'s search.
    pub fn suggested_bind_frame(&self) -> Option<usize> {
        if self.frame_count() == 0 {
            return None;
        }
        let sure = |pose: &[Mat4]| UpAxis::guess_in(&self.skeleton, pose).confident;
        self.first_frame_where(sure)
            .or_else(|| self.first_frame_where(|_| true))
            .map_or(Some(0), |(f, _)| Some(f))
    }
}

/// Whether a pose looks like a figure one can bind a mesh in, or why not (one phrase):
///
/// - it is no star: less than `STAR_SHARE` of its bone length runs exactly (within 1°) along
///   the X axis (`share_along_x`) — the rest pose of an exporter that writes every OFFSET
///   along the joint's local +X does, whatever the checks below see;
/// - its bones spread in 3D: the points (joints and End Sites) span a second axis at least a
///   tenth as far as the first — a star of branch joints spans one line;
/// - no two bones that do not share a joint lie on top of each other (both ends within a
///   half-percent of the figure's size) — left and right legs folded onto one line do;
/// - a clear vertical extent: along the up axis guessed in this pose, at least half the
///   figure's largest extent.
///
/// Limbs against the body are not judged here (`touching`): such a pose is a figure, only a
/// poorer one to build the mannequin in.
///
/// A skeleton with no bones (or all of length zero) passes: there is nothing to judge.
pub fn plausible(skeleton: &Skeleton, world: &[Mat4]) -> Result<(), String> {
    let bones = skeleton.bones(world);
    let (min, max) = super::skeleton::bones_box(&bones);
    let range = max - min;
    let size = range.max_element();
    if bones.is_empty() || size.is_nan() || size <= f32::EPSILON {
        return Ok(());
    }
    let along_x = share_along_x(&bones);
    if along_x >= STAR_SHARE {
        return Err(format!(
            "{:.0}% of its bone length runs exactly along X: a star, every OFFSET written along \
             the joint's local +X",
            along_x * 100.0
        ));
    }
    let mut sorted = range.to_array();
    sorted.sort_by(f32::total_cmp);
    if sorted[1] < 0.1 * size {
        return Err(format!(
            "its bones lie along one line: extent {:.3} against {:.3}",
            sorted[1], size
        ));
    }
    // Pairs of bones, both longer than the tolerance, that do not share a joint. Quadratic:
    // checked for skeletons of up to 2,000 bones (real rigs have a few hundred).
    let eps = 0.005 * size;
    let long: Vec<_> = bones
        .iter()
        .enumerate()
        .filter(|(_, b)| b.head.distance(b.tail) > 2.0 * eps)
        .collect();
    if long.len() <= 2000 {
        // A joint at the very place of its parent (a zero-length bone: CMU's hip joints, a
        // branch joint that only turns) stands for that parent here, so that two bones out of
        // one place count as siblings however many such joints are strung between.
        let pos: Vec<_> = world.iter().map(|m| m.w_axis.truncate()).collect();
        let place = |mut j: usize| {
            while let Some(p) = skeleton.joints[j].parent {
                if pos[p].distance(pos[j]) > 1e-6 * size {
                    break;
                }
                j = p;
            }
            j
        };
        let parent = |i: usize| bone_parent_joint(skeleton, &bones, i).map(place);
        for (a, (ia, ba)) in long.iter().enumerate() {
            for (ib, bb) in &long[a + 1..] {
                let (ja, jb) = (place(ba.joint), place(bb.joint));
                if ja == jb || parent(*ia) == Some(jb) || parent(*ib) == Some(ja) {
                    continue; // siblings, or one continues the other
                }
                let same = ba.head.distance(bb.head) < eps && ba.tail.distance(bb.tail) < eps;
                let flipped = ba.head.distance(bb.tail) < eps && ba.tail.distance(bb.head) < eps;
                if same || flipped {
                    return Err(format!(
                        "bones of \"{}\" and \"{}\" lie on top of each other",
                        short_name(&skeleton.joints[ba.joint].name),
                        short_name(&skeleton.joints[bb.joint].name)
                    ));
                }
            }
        }
    }
    let up = UpAxis::guess_in(skeleton, world).up;
    if range[up.axis] < 0.5 * size {
        return Err(format!(
            "no clear vertical extent: {:.3} along {} against {:.3}",
            range[up.axis],
            up.name(),
            size
        ));
    }
    Ok(())
}

/// The share of the bone length, at and above which a pose whose bones run along the X axis is
/// a star, not a figure ([`share_along_x`]).
pub(crate) const STAR_SHARE: f32 = 0.6;

/// How close to the X axis a bone must run to count as along it: the cosine of 1°.
const ALONG_X_COS: f32 = 0.99985;

/// The share of the bones' total length that runs along the X axis (either way, within 1°).
///
/// Why this finds a star: an exporter that writes every OFFSET along the joint's local +X
/// (Rokoko; Maya's joint orients, where a mirrored side may run along −X) puts, in the
/// zero-rotation pose where every local frame is the world's, every bone of a chain on the
/// world X axis: most of the length, whatever the other checks see (the branches off the spine
/// and the hips still spread the chains apart, so the pose is no line, and it can be as tall as
/// it is long). A real figure never has most of its length exactly on one horizontal axis: in a
/// T-pose with X across, the arms, a third of it; the legs hang along up. Exactly: a mocap
/// frame's bones are never within 1° of an axis all at once.
pub(crate) fn share_along_x(bones: &[super::skeleton::Bone]) -> f32 {
    let (mut along, mut total) = (0.0f32, 0.0f32);
    for b in bones {
        let d = b.tail - b.head;
        let len = d.length();
        if !len.is_finite() || len <= 0.0 {
            continue;
        }
        total += len;
        if d.x.abs() >= ALONG_X_COS * len {
            along += len;
        }
    }
    if total > 0.0 {
        along / total
    } else {
        0.0
    }
}

/// How close (against the figure's size) a joint or End Site may come to the axis of a bone far
/// from it along the bones before the two count as against each other ([`touching`]): a
/// thigh's radius (8 cm on 1.75 m, 4.5%) and a little.
pub(crate) const CONTACT: f32 = 0.06;

/// The shortest bone, against the figure's size, that [`touching`] takes as a part a limb can
/// lie against.
const LONG_BONE: f32 = 0.08;

/// Above this many bones [`touching`] does not look: it compares every point with every bone,
/// for each frame `auto` tries (500 bones: at most 50 million comparisons over 200 frames, a
/// fraction of a second; real rigs have a few hundred bones at most, MakeHuman's 212).
const CONTACT_MAX_BONES: usize = 500;

crate::testing_pub! {
/// Whether a limb lies against an unrelated part of the body, and where (one phrase), or
/// `None`: a joint or End Site within `CONTACT` of the figure's size from the axis of a bone
/// that is far from it along the bones — the way from one to the other along the bones more
/// than five times the straight distance and more than 30% of the size, the mannequin's own
/// test for parts that touch only by accident of the pose (`mesh::mannequin`, "Blended, but
/// not welded") — and the point hanging more than 30% of the size below the joint where the
/// two ways meet. Only bones of at least `LONG_BONE` of the size count, and two joints at
/// most two bones apart are always related. A hand hanging against a thigh is one (CMU's
/// jumping jacks at rest); the fingers of one hand, a knee against its own hip, a face's fan
/// of bones, siblings that start at one place (mh2bot's shoulders and neck) are not.
///
/// Why the bind pose cares: the mannequin keeps such parts apart by a wall, and a hand sunk
/// into a thigh is cut off by it; bound with the limbs apart, every part gets its own body.
fn touching(skeleton: &Skeleton, world: &[Mat4]) -> Option<String> {
    let bones = skeleton.bones(world);
    if bones.is_empty() || bones.len() > CONTACT_MAX_BONES || world.len() != skeleton.len() {
        return None;
    }
    let (min, max) = super::skeleton::bones_box(&bones);
    let size = (max - min).max_element();
    if !size.is_finite() || size <= f32::EPSILON {
        return None;
    }
    let n = skeleton.len();
    let pos: Vec<_> = world.iter().map(|m| m.w_axis.truncate()).collect();
    // The way along the bones from each joint to its root, and its depth: the way between two
    // joints is theirs less twice their common ancestor's.
    let (mut from_root, mut depth) = (vec![0.0f32; n], vec![0usize; n]);
    for (j, joint) in skeleton.joints.iter().enumerate() {
        if let Some(p) = joint.parent {
            from_root[j] = from_root[p] + pos[j].distance(pos[p]);
            depth[j] = depth[p] + 1;
        }
    }
    // The way between two joints along the bones, or `None` when they are in different trees
    // or at most two joints apart (a joint and its grandchild, two siblings: always related, as
    // in the mannequin, however long their bones).
    let between = |mut a: usize, mut b: usize| -> Option<(f32, usize)> {
        let (fa, fb) = (from_root[a], from_root[b]);
        let (da, db) = (depth[a], depth[b]);
        while depth[a] > depth[b] {
            a = skeleton.joints[a].parent?;
        }
        while depth[b] > depth[a] {
            b = skeleton.joints[b].parent?;
        }
        while a != b {
            a = skeleton.joints[a].parent?;
            b = skeleton.joints[b].parent?;
        }
        (da + db - 2 * depth[a] > 2).then(|| (fa + fb - 2.0 * from_root[a], a))
    };
    // Every point: (where, the joint it is or hangs from, the way from that joint to it, and
    // for an End Site its own bone, which it is the end of).
    let joint_bones = bones.len() - skeleton.end_sites.len();
    let points = pos
        .iter()
        .enumerate()
        .map(|(j, &p)| (p, j, 0.0, None))
        .chain(skeleton.end_sites.iter().enumerate().map(|(e, site)| {
            let p = world[site.parent].transform_point3(site.offset);
            (
                p,
                site.parent,
                p.distance(pos[site.parent]),
                Some(joint_bones + e),
            )
        }));
    // The bone's far end as a joint, when it is one (an End Site's bone has none).
    let mut child_of_bone = Vec::with_capacity(bones.len());
    for (c, joint) in skeleton.joints.iter().enumerate() {
        if joint.parent.is_some() {
            child_of_bone.push(Some(c));
        }
    }
    child_of_bone.resize(bones.len(), None);
    let reach = CONTACT * size;
    for (p, k, extra, own) in points {
        for (b, bone) in bones.iter().enumerate() {
            if own == Some(b) {
                continue;
            }
            // Only a long bone is a part a limb can lie against (a thigh, a shin, an arm, a
            // long spine bone): the short bones of a face or a hand, all within a few percent
            // of each other, are the mannequin's head ball or one hand.
            let axis = bone.tail - bone.head;
            let len2 = axis.length_squared();
            if len2 < (LONG_BONE * size).powi(2) {
                continue;
            }
            let t = ((p - bone.head).dot(axis) / len2).clamp(0.0, 1.0);
            let straight = p.distance(bone.head + axis * t);
            if straight >= reach {
                continue;
            }
            let len = len2.sqrt();
            let Some((to_head, common)) = between(k, bone.joint) else {
                continue; // related, or another tree
            };
            // An End Site's bone has no joint at its tail: the way is through its head.
            let to_tail = match child_of_bone[b] {
                Some(c) => match between(k, c) {
                    Some((w, _)) => w + (1.0 - t) * len,
                    None => continue,
                },
                None => f32::INFINITY,
            };
            let way = (to_head + t * len).min(to_tail) + extra;
            // The point must hang a long way below the joint where its way meets the bone's
            // (a hand, down its arm from the spine): a face's joints, a fan of bones from the
            // head, are near each other along the bones however they are strung.
            let hang = from_root[k] - from_root[common] + extra;
            if way > 5.0 * straight && way > 0.3 * size && hang > 0.3 * size {
                let what = |j: usize| short_name(&skeleton.joints[j].name);
                let point = if extra > 0.0 {
                    format!("the End Site of \"{}\"", what(k))
                } else {
                    format!("\"{}\"", what(k))
                };
                return Some(format!(
                    "{point} against the bone of \"{}\"",
                    what(bone.joint)
                ));
            }
        }
    }
    None
}
}

/// The joint whose bone ends where bone `i` starts (the parent of `bones[i].joint`).
fn bone_parent_joint(
    skeleton: &Skeleton,
    bones: &[super::skeleton::Bone],
    i: usize,
) -> Option<usize> {
    skeleton.joints[bones[i].joint].parent
}

/// A joint's name for a message: [`crate::input::shown`] (shortened, control characters
/// escaped: it is the file's text, and goes to a terminal).
fn short_name(name: &str) -> String {
    crate::input::shown(name)
}
