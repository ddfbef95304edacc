//! The bone structure: joints in a flat array, parents before children, and the rest pose.
//!
//! A BVH hierarchy is a tree. Storing it flat, with each joint's parent index pointing *backwards*
//! into the array, turns the recursive push/pop walk of the classic renderers into one loop: by
//! the time joint `i` is reached, its parent's world matrix is already known.
//!
//! No Vulkan here: engines can take this module alone.

use glam::{Mat4, Vec3};

/// One of the six BVH channel kinds.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Channel {
    /// Translation along the joint's parent's X axis.
    Xposition,
    /// Translation along Y.
    Yposition,
    /// Translation along Z.
    Zposition,
    /// Rotation about X, in degrees.
    Xrotation,
    /// Rotation about Y, in degrees.
    Yrotation,
    /// Rotation about Z, in degrees.
    Zrotation,
}

impl Channel {
    /// The name as BVH files spell it.
    pub fn name(self) -> &'static str {
        match self {
            Channel::Xposition => "Xposition",
            Channel::Yposition => "Yposition",
            Channel::Zposition => "Zposition",
            Channel::Xrotation => "Xrotation",
            Channel::Yrotation => "Yrotation",
            Channel::Zrotation => "Zrotation",
        }
    }

    /// Parses a channel name, ignoring ASCII case.
    pub fn parse(s: &str) -> Option<Channel> {
        const ALL: [Channel; 6] = [
            Channel::Xposition,
            Channel::Yposition,
            Channel::Zposition,
            Channel::Xrotation,
            Channel::Yrotation,
            Channel::Zrotation,
        ];
        ALL.into_iter().find(|c| c.name().eq_ignore_ascii_case(s))
    }

    /// The axis (0 = X, 1 = Y, 2 = Z).
    pub fn axis(self) -> usize {
        match self {
            Channel::Xposition | Channel::Xrotation => 0,
            Channel::Yposition | Channel::Yrotation => 1,
            Channel::Zposition | Channel::Zrotation => 2,
        }
    }

    /// True for the rotation channels.
    pub fn is_rotation(self) -> bool {
        matches!(
            self,
            Channel::Xrotation | Channel::Yrotation | Channel::Zrotation
        )
    }
}

/// How a joint's position channels combine with its OFFSET.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum TranslationRule {
    /// The channels are a delta: local translation = OFFSET + channels.
    Add,
    /// The channels are the whole local translation: they replace OFFSET (per channel present).
    Replace,
}

impl TranslationRule {
    /// `"add"` or `"replace"`, as the CLI and JSON spell it.
    pub fn name(self) -> &'static str {
        match self {
            TranslationRule::Add => "add",
            TranslationRule::Replace => "replace",
        }
    }
}

/// One animated joint (a BVH `ROOT` or `JOINT`).
#[derive(Clone, Debug, PartialEq)]
pub struct Joint {
    /// The whole name as written, inner spaces kept ("Bip01 L Thigh").
    pub name: String,
    /// Index of the parent in [`Skeleton::joints`]; always smaller than this joint's own index.
    /// `None` for a root (a skeleton may have several).
    pub parent: Option<usize>,
    /// Rest-pose translation from the parent (`OFFSET`).
    pub offset: Vec3,
    /// The channels in the order the file lists them (0 to 6).
    pub channels: Vec<Channel>,
    /// Where this joint's channels start in a motion row.
    pub channel_start: usize,
    /// 1-based line of the `ROOT`/`JOINT` keyword, for messages.
    pub line: usize,
}

impl Joint {
    /// True when the joint has at least one position channel.
    pub fn has_position_channels(&self) -> bool {
        self.channels.iter().any(|c| !c.is_rotation())
    }
}

/// An `End Site`: a bone tip with no channels of its own. It is not an animated joint, but it is
/// needed to draw (and bind vertices to) the last bone of a chain.
#[derive(Clone, Debug, PartialEq)]
pub struct EndSite {
    /// The joint this tip hangs from.
    pub parent: usize,
    /// Offset from that joint, in its space.
    pub offset: Vec3,
}

/// A bone of the rest pose: a segment from a joint to one of its children or End Sites. It belongs
/// to `joint`, because that joint's rotation is what moves it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Bone {
    /// The joint whose rotation moves the bone.
    pub joint: usize,
    /// The joint's rest position, world space.
    pub head: Vec3,
    /// The child's (or End Site's) rest position, world space.
    pub tail: Vec3,
}

/// Joints in a flat array, parents before children, plus the End Sites.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Skeleton {
    /// Parents before children: `joints[i].parent < i`.
    pub joints: Vec<Joint>,
    /// The leaf ends (`End Site` blocks), each hanging from a joint.
    pub end_sites: Vec<EndSite>,
}

impl Skeleton {
    /// Number of animated joints (End Sites not counted).
    pub fn len(&self) -> usize {
        self.joints.len()
    }

    /// True when the skeleton has no joints.
    pub fn is_empty(&self) -> bool {
        self.joints.is_empty()
    }

    /// Total channels in one motion row.
    pub fn channel_count(&self) -> usize {
        self.joints.iter().map(|j| j.channels.len()).sum()
    }

    /// Index of the first joint with this exact name.
    pub fn find(&self, name: &str) -> Option<usize> {
        self.joints.iter().position(|j| j.name == name)
    }

    /// Indices of the joints without a parent.
    pub fn roots(&self) -> impl Iterator<Item = usize> + '_ {
        self.joints
            .iter()
            .enumerate()
            .filter(|(_, j)| j.parent.is_none())
            .map(|(i, _)| i)
    }

    /// Direct children of joint `i`, in file order.
    pub fn children(&self, i: usize) -> impl Iterator<Item = usize> + '_ {
        self.joints
            .iter()
            .enumerate()
            .skip(i + 1)
            .filter(move |(_, j)| j.parent == Some(i))
            .map(|(c, _)| c)
    }

    /// Depth of each joint in the tree (roots are 0).
    pub fn depths(&self) -> Vec<usize> {
        let mut depth = vec![0usize; self.joints.len()];
        for (i, j) in self.joints.iter().enumerate() {
            if let Some(p) = j.parent {
                depth[i] = depth[p] + 1;
            }
        }
        depth
    }

    /// Rest-pose world matrix of every joint: each joint at its OFFSET, no rotation, no channels.
    /// The rest pose is where the mesh is bound (the preparation step inverts these).
    pub fn rest_world(&self) -> Vec<Mat4> {
        let mut world = Vec::new();
        let locals = self.joints.iter().map(|j| Mat4::from_translation(j.offset));
        super::pose::walk(self, locals, &mut world);
        world
    }

    /// Rest-pose world positions of the joints.
    pub fn rest_positions(&self) -> Vec<Vec3> {
        self.rest_world()
            .iter()
            .map(|m| m.w_axis.truncate())
            .collect()
    }

    /// World position of every End Site, given the joints' world matrices.
    pub fn end_site_positions(&self, world: &[Mat4]) -> Vec<Vec3> {
        self.end_sites
            .iter()
            .map(|e| world[e.parent].transform_point3(e.offset))
            .collect()
    }

    /// The bones of a pose given by its joint world matrices: joint → each child, joint → each End
    /// Site. A joint with neither gets no bone.
    pub fn bones(&self, world: &[Mat4]) -> Vec<Bone> {
        let mut bones = Vec::new();
        for (c, j) in self.joints.iter().enumerate() {
            if let Some(p) = j.parent {
                bones.push(Bone {
                    joint: p,
                    head: world[p].w_axis.truncate(),
                    tail: world[c].w_axis.truncate(),
                });
            }
        }
        for e in &self.end_sites {
            bones.push(Bone {
                joint: e.parent,
                head: world[e.parent].w_axis.truncate(),
                tail: world[e.parent].transform_point3(e.offset),
            });
        }
        bones
    }

    /// The rest-pose bones.
    pub fn rest_bones(&self) -> Vec<Bone> {
        self.bones(&self.rest_world())
    }

    /// The up axis guessed from the rest pose; see [`UpAxis::guess`].
    pub fn guess_up(&self) -> UpAxis {
        UpAxis::guess(self)
    }
}

/// What [`UpAxis::guess_in`] found.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct UpGuess {
    /// The axis guessed.
    pub up: UpAxis,
    /// False when the guess is weak: the CLI then warns and names `--up`.
    pub confident: bool,
    /// Why it is not confident (empty when it is), one phrase.
    pub doubt: String,
}

/// A signed principal axis, such as `+Y`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct UpAxis {
    /// 0 = X, 1 = Y, 2 = Z.
    pub axis: usize,
    /// True when up is the negative direction of `axis`.
    pub negative: bool,
}

impl UpAxis {
    /// +Y up (most BVH files).
    pub const Y: UpAxis = UpAxis {
        axis: 1,
        negative: false,
    };
    /// +Z up (some exporters, 3ds Max among them).
    pub const Z: UpAxis = UpAxis {
        axis: 2,
        negative: false,
    };

    /// The unit vector.
    pub fn vector(self) -> Vec3 {
        let mut v = Vec3::ZERO;
        v[self.axis] = if self.negative { -1.0 } else { 1.0 };
        v
    }

    /// Guesses which way is up from the rest pose, for a humanoid in any of the usual rest
    /// poses (T, A, arms down):
    /// - the *lateral* axis is the one the skeleton is mirrored across: its bones' signed
    ///   components cancel (left against right), so their sum is smallest against their size;
    /// - of the other two, *up* is the one the rest pose spans furthest (head to feet; the
    ///   forward axis only spans a foot's length);
    /// - its sign: two legs hang from the root and only one spine rises, so the bones summed
    ///   along up point down.
    ///
    /// A skeleton with no bones says +Y.
    pub fn guess(skeleton: &Skeleton) -> UpAxis {
        UpAxis::guess_in(skeleton, &skeleton.rest_world()).up
    }

    /// [`UpAxis::guess`] in a given pose (every joint's world matrix, such as the bind pose
    /// [`Clip::bind_pose`](crate::anim::Clip::bind_pose) chose), with how sure it is. It is
    /// not confident when the figure has hardly any width (a flat star, a lone chain), is not
    /// clearly mirrored across one axis, when up is hardly longer than forward, or when the
    /// bones along up do not clearly point one way.
    pub fn guess_in(skeleton: &Skeleton, world: &[Mat4]) -> UpGuess {
        let bones = skeleton.bones(world);
        let (mut size, mut signed) = (Vec3::ZERO, Vec3::ZERO);
        for b in &bones {
            let d = b.tail - b.head;
            size += d.abs();
            signed += d;
        }
        let longest = size.max_element();
        if longest.is_nan() || longest <= f32::EPSILON {
            return UpGuess {
                up: UpAxis::Y,
                confident: false,
                doubt: "the skeleton has no bones to judge by".to_string(),
            };
        }
        let symmetry = signed.abs() / size.max(Vec3::splat(f32::MIN_POSITIVE));
        let lateral = (0..3)
            .min_by(|&a, &b| symmetry[a].total_cmp(&symmetry[b]))
            .unwrap_or(0);
        let (min, max) = bones_box(&bones);
        let range = max - min;
        let axis = (0..3)
            .filter(|&a| a != lateral)
            .max_by(|&a, &b| range[a].total_cmp(&range[b]))
            .unwrap_or(1);
        let forward = 3 - lateral - axis;
        let up = UpAxis {
            axis,
            negative: signed[axis] > 0.0,
        };
        let names = ["X", "Y", "Z"];
        let next_symmetry = symmetry[axis].min(symmetry[forward]);
        let doubt = if range[lateral] < 0.1 * range[axis] {
            format!(
                "the figure has hardly any width across {} ({:.3} against {:.3} along {})",
                names[lateral], range[lateral], range[axis], names[axis]
            )
        } else if symmetry[lateral] > 0.5 * next_symmetry && symmetry[lateral] > 0.02 {
            format!(
                "the figure is not clearly mirrored across {} (left against right)",
                names[lateral]
            )
        } else if range[axis] < 1.5 * range[forward] {
            format!(
                "its extent along {} ({:.3}) is hardly more than along {} ({:.3})",
                names[axis], range[axis], names[forward], range[forward]
            )
        } else if signed[axis].abs() < 0.05 * size[axis] {
            format!(
                "its bones along {} do not clearly point one way",
                names[axis]
            )
        } else {
            String::new()
        };
        UpGuess {
            up,
            confident: doubt.is_empty(),
            doubt,
        }
    }

    /// `+X`, `-Y`, `+Z`, ...
    pub fn name(self) -> String {
        format!(
            "{}{}",
            if self.negative { '-' } else { '+' },
            ["X", "Y", "Z"][self.axis]
        )
    }
}

/// The box around every bone's head and tail (inverted, +∞ to −∞, when there are none).
pub(crate) fn bones_box(bones: &[Bone]) -> (Vec3, Vec3) {
    bones.iter().fold(
        (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY)),
        |(lo, hi), b| (lo.min(b.head).min(b.tail), hi.max(b.head).max(b.tail)),
    )
}
