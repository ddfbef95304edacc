//! Which pose the mesh is bound in, per clip.
//!
//! The usual answer is the rest pose: every joint at its OFFSET, no rotation. Most exporters
//! write a T-pose there. Some (Rokoko, Maya-style rigs with joint orients) write every OFFSET
//! along the joint's local +X axis instead: the zero-rotation pose is then a flat star, every
//! bone on one line, and it is the frames' large constant rotations that stand the figure up.
//! Bound in that star, a mesh (or the mannequin, built around the bones) is nonsense.
//!
//! [`Clip::bind_pose`] chooses: with [`BindPose::Auto`], the rest pose when it is a plausible
//! figure ([`plausible`]), else the first frame that is. It returns the world matrices of the
//! chosen pose (BVH space) and one line saying why.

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
    /// The rest pose when it is a plausible figure, else the first frame that is.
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
                    s.chars().take(40).collect::<String>()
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
    /// Why the pose is no plausible figure, when [`BindPose::Auto`] kept the rest pose anyway
    /// (no frame it tried was one either): the programs warn, naming `--bind-pose frame:N`.
    /// `None` when the pose is plausible, or was asked for.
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
pub const AUTO_FRAMES_TRIED: usize = 200;

impl Clip {
    /// The bind pose for this clip; see [`BindPose`]. `Err` only for a frame out of range.
    pub fn bind_pose(&self, choice: BindPose) -> Result<ChosenPose, String> {
        let rest = || self.skeleton.rest_world();
        match choice {
            BindPose::Rest => Ok(ChosenPose {
                world: rest(),
                frame: None,
                reason: "the rest pose, as asked".to_string(),
                doubt: None,
            }),
            BindPose::Frame(f) => {
                if f >= self.frame_count() {
                    return Err(format!(
                        "bind pose frame {f} is out of range: the clip has {} frames",
                        self.frame_count()
                    ));
                }
                let mut world = Vec::new();
                self.world_at_frame_once(f, &mut Vec::new(), &mut world);
                Ok(ChosenPose {
                    world,
                    frame: Some(f),
                    reason: format!("frame {f}, as asked"),
                    doubt: None,
                })
            }
            BindPose::Auto => {
                let world = rest();
                let why_not = match plausible(&self.skeleton, &world) {
                    Ok(()) => {
                        return Ok(ChosenPose {
                            world,
                            frame: None,
                            reason: "the rest pose is a plausible figure".to_string(),
                            doubt: None,
                        })
                    }
                    Err(why) => why,
                };
                if let Some((f, pose)) = self.first_frame_where(|_| true) {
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
/// - its bones spread in 3D: the points (joints and End Sites) span a second axis at least a
///   tenth as far as the first — a flat star spans one line;
/// - no two bones that do not share a joint lie on top of each other (both ends within a
///   half-percent of the figure's size) — left and right legs folded onto one line do;
/// - a clear vertical extent: along the up axis guessed in this pose, at least half the
///   figure's largest extent.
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
        let parent = |i: usize| bone_parent_joint(skeleton, &bones, i);
        for (a, (ia, ba)) in long.iter().enumerate() {
            for (ib, bb) in &long[a + 1..] {
                if ba.joint == bb.joint
                    || parent(*ia) == Some(bb.joint)
                    || parent(*ib) == Some(ba.joint)
                {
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
pub const STAR_SHARE: f32 = 0.6;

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
pub fn share_along_x(bones: &[super::skeleton::Bone]) -> f32 {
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

/// The joint whose bone ends where bone `i` starts (the parent of `bones[i].joint`).
fn bone_parent_joint(
    skeleton: &Skeleton,
    bones: &[super::skeleton::Bone],
    i: usize,
) -> Option<usize> {
    skeleton.joints[bones[i].joint].parent
}

fn short_name(name: &str) -> String {
    name.chars().take(40).collect()
}
