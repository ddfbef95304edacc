//! Which joint of a skeleton is which humanoid bone (the VRM 1.0 set).
//!
//! A retargeter needs to know that `LeftArm` in one file and `upperarm01.L` in another are the
//! same bone, the left upper arm. The canonical set is VRM 1.0's humanoid bones (its 15 required
//! ones, plus chest, upper chest, neck, shoulders and toes; fingers are not mapped yet).
//!
//! # Names propose, structure decides
//!
//! Names alone are ambiguous: `LeftShoulder` is the clavicle in the cgspeed/Rokoko/Mixamo files
//! and the upper arm in the anatomically named ones (`LeftCollar`, `LeftShoulder`, `LeftElbow`,
//! `LeftWrist`). Structure alone is ambiguous too: a twist joint (MakeHuman's `upperarm02.L`) is a
//! bone like any other, and a mirror-symmetric skeleton does not say which side is its left. So
//! [`find`] uses both, in this order:
//!
//! 1. **Hips** is where the legs and the spine meet: walking down from the root (the one with the
//!    most joints) through joints with a single *substantial* branch (one that reaches at least
//!    15 % of the figure's size away), the first joint with two or more. A handle root above the
//!    hips (mh2bot's `root`) is walked through; a pelvis named `pelvis`/`hips` right above that
//!    joint, at the same place and with no other child (3ds Max Biped's `Bip01 Pelvis` above
//!    `Bip01 Spine`, which carries the thighs), is taken instead.
//! 2. Of the hips' substantial branches, the one with the most joints is the **spine** (it holds
//!    the arms and the head); the others hold the **legs** (one branch holding both is split at
//!    its first fork). *Up* is the opposite of the mean direction from the hips to the farthest
//!    joint of each leg.
//! 3. Up the spine, the first joint with two branches long enough to be arms (reaching 20 % of
//!    the size: MakeHuman's breasts on `spine02` are not) is where the arms and the neck leave
//!    (the *branch joint*). Of its branches reaching 4 %, the one going most up (its joints'
//!    mean) is the neck; the two longest others are the arms.
//! 4. Each limb is a *chain*: the path from the branch joint to the arm's joint farthest along
//!    the bones (a fingertip; with the arms hanging, the elbow may be farther from the chest in a
//!    straight line), or from where the leg hangs to its lowest joint. Its joints' names propose
//!    roles (`shoulder` proposes the clavicle strongly and the upper arm weakly, `shldr` the upper
//!    arm, `wrist` and `hand` the hand, ...), and the roles shoulder → upper arm → lower arm →
//!    hand (upper leg → lower leg → foot) are given to joints *in that order along the chain*:
//!    the most required ones, then the most, then the strongest names, then the earliest joints.
//!    So `LeftCollar,
//!    LeftShoulder, LeftElbow` makes `LeftShoulder` the upper arm (the clavicle is taken), while
//!    `LeftShoulder, LeftArm` makes it the clavicle; twist joints after the bone they twist
//!    (`upperarm02.L`, Rigify's `upper_arm.L.001`) stay unmapped, and a finger on the chain past
//!    the hand never becomes the hand. A chain with no name known at all (an unknown rig) falls
//!    back to the shape: its two longest segments start at the upper and lower arm (leg), the
//!    hand (foot) is where the second ends, and the chain's first joint is the shoulder when it
//!    comes before the upper arm. The toes are the foot's child named like a toe (the smallest
//!    name when there are several, `toe1-1.L` being the big toe), or its only child in an
//!    unknown rig.
//! 5. The spine chain is structural: from the hips to the branch joint, its first joint is the
//!    spine, the branch joint the upper chest and the one before it the chest (two joints: spine
//!    and chest; one: spine). A branch joint named `neck` (Biped) is the neck and is left out of
//!    the spine. The head is the first joint named `head` walking up the neck branch, else where
//!    that walk ends (a leaf, or a fork such as the face); the neck is the walk's first joint when
//!    it is not the head.
//! 6. **Sides by position.** The feet's toes give *forward*; the character's left is
//!    `up × forward` (VRM: facing +Z, up +Y, left is +X). When there are toes, the arm and leg on
//!    that side are the left ones *whatever their names say*: a file whose `Left*` joints are on
//!    the character's right is mapped by where the limbs are, so the motion is not mirrored.
//!    Without toes, the arm on the side of a leg is paired with it, and the names (`Left*`, `l*`,
//!    `*.L`, `Bip01 L *` ...) vote which pair is left; no votes either way gives left to +X.
//!
//! When the structure is not humanoid enough for steps 1-3 (no fork, no arms), or the skeleton
//! has more than `STRUCTURE_MAX_JOINTS` joints, every bone is taken from the names alone: the
//! first joint, in file order, whose name proposes it strongly. `require` then names what is
//! still missing.
//!
//! No Vulkan here.
#![forbid(unsafe_code)]

use crate::anim::Skeleton;
use glam::Vec3;

/// A VRM 1.0 humanoid bone (the body; fingers, eyes and jaw are not mapped).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Bone {
    /// VRM's `hips`: the hips.
    Hips,
    /// VRM's `spine`: the spine.
    Spine,
    /// VRM's `chest`: the chest.
    Chest,
    /// VRM's `upperChest`: the upper chest.
    UpperChest,
    /// VRM's `neck`: the neck.
    Neck,
    /// VRM's `head`: the head.
    Head,
    /// VRM's `leftShoulder`: the left shoulder.
    LeftShoulder,
    /// VRM's `leftUpperArm`: the left upper arm.
    LeftUpperArm,
    /// VRM's `leftLowerArm`: the left lower arm.
    LeftLowerArm,
    /// VRM's `leftHand`: the left hand.
    LeftHand,
    /// VRM's `rightShoulder`: the right shoulder.
    RightShoulder,
    /// VRM's `rightUpperArm`: the right upper arm.
    RightUpperArm,
    /// VRM's `rightLowerArm`: the right lower arm.
    RightLowerArm,
    /// VRM's `rightHand`: the right hand.
    RightHand,
    /// VRM's `leftUpperLeg`: the left upper leg.
    LeftUpperLeg,
    /// VRM's `leftLowerLeg`: the left lower leg.
    LeftLowerLeg,
    /// VRM's `leftFoot`: the left foot.
    LeftFoot,
    /// VRM's `leftToes`: the left toes.
    LeftToes,
    /// VRM's `rightUpperLeg`: the right upper leg.
    RightUpperLeg,
    /// VRM's `rightLowerLeg`: the right lower leg.
    RightLowerLeg,
    /// VRM's `rightFoot`: the right foot.
    RightFoot,
    /// VRM's `rightToes`: the right toes.
    RightToes,
}

impl Bone {
    /// Every bone, parents before children.
    pub const ALL: &'static [Bone] = &[
        Bone::Hips,
        Bone::Spine,
        Bone::Chest,
        Bone::UpperChest,
        Bone::Neck,
        Bone::Head,
        Bone::LeftShoulder,
        Bone::LeftUpperArm,
        Bone::LeftLowerArm,
        Bone::LeftHand,
        Bone::RightShoulder,
        Bone::RightUpperArm,
        Bone::RightLowerArm,
        Bone::RightHand,
        Bone::LeftUpperLeg,
        Bone::LeftLowerLeg,
        Bone::LeftFoot,
        Bone::LeftToes,
        Bone::RightUpperLeg,
        Bone::RightLowerLeg,
        Bone::RightFoot,
        Bone::RightToes,
    ];

    /// The 15 bones VRM 1.0 requires of every humanoid.
    pub const REQUIRED: [Bone; 15] = [
        Bone::Hips,
        Bone::Spine,
        Bone::Head,
        Bone::LeftUpperLeg,
        Bone::LeftLowerLeg,
        Bone::LeftFoot,
        Bone::RightUpperLeg,
        Bone::RightLowerLeg,
        Bone::RightFoot,
        Bone::LeftUpperArm,
        Bone::LeftLowerArm,
        Bone::LeftHand,
        Bone::RightUpperArm,
        Bone::RightLowerArm,
        Bone::RightHand,
    ];

    /// The VRM name (camelCase: `"leftUpperArm"`).
    pub fn name(self) -> &'static str {
        match self {
            Bone::Hips => "hips",
            Bone::Spine => "spine",
            Bone::Chest => "chest",
            Bone::UpperChest => "upperChest",
            Bone::Neck => "neck",
            Bone::Head => "head",
            Bone::LeftShoulder => "leftShoulder",
            Bone::LeftUpperArm => "leftUpperArm",
            Bone::LeftLowerArm => "leftLowerArm",
            Bone::LeftHand => "leftHand",
            Bone::RightShoulder => "rightShoulder",
            Bone::RightUpperArm => "rightUpperArm",
            Bone::RightLowerArm => "rightLowerArm",
            Bone::RightHand => "rightHand",
            Bone::LeftUpperLeg => "leftUpperLeg",
            Bone::LeftLowerLeg => "leftLowerLeg",
            Bone::LeftFoot => "leftFoot",
            Bone::LeftToes => "leftToes",
            Bone::RightUpperLeg => "rightUpperLeg",
            Bone::RightLowerLeg => "rightLowerLeg",
            Bone::RightFoot => "rightFoot",
            Bone::RightToes => "rightToes",
        }
    }

    /// The bone with this VRM name, ignoring ASCII case (`"leftupperarm"` too).
    pub fn from_name(s: &str) -> Option<Bone> {
        Bone::ALL
            .iter()
            .copied()
            .find(|b| b.name().eq_ignore_ascii_case(s))
    }

    /// The VRM humanoid parent (`UpperChest` for the neck and the shoulders, `Hips` for the upper
    /// legs). The parent may be an optional bone a map lacks: [`HumanoidMap::present_parent`]
    /// walks on to the nearest one present.
    pub fn parent(self) -> Option<Bone> {
        use Bone::*;
        Some(match self {
            Hips => return None,
            Spine => Hips,
            Chest => Spine,
            UpperChest => Chest,
            Neck => UpperChest,
            Head => Neck,
            LeftShoulder | RightShoulder => UpperChest,
            LeftUpperArm => LeftShoulder,
            RightUpperArm => RightShoulder,
            LeftLowerArm => LeftUpperArm,
            RightLowerArm => RightUpperArm,
            LeftHand => LeftLowerArm,
            RightHand => RightLowerArm,
            LeftUpperLeg | RightUpperLeg => Hips,
            LeftLowerLeg => LeftUpperLeg,
            RightLowerLeg => RightUpperLeg,
            LeftFoot => LeftLowerLeg,
            RightFoot => RightLowerLeg,
            LeftToes => LeftFoot,
            RightToes => RightFoot,
        })
    }

    /// The bone's role without its side, and its side.
    fn kind(self) -> (Kind, Option<Side>) {
        use Bone::*;
        let l = Some(Side::Left);
        let r = Some(Side::Right);
        match self {
            Hips => (Kind::Hips, None),
            Spine => (Kind::Spine, None),
            Chest => (Kind::Chest, None),
            UpperChest => (Kind::UpperChest, None),
            Neck => (Kind::Neck, None),
            Head => (Kind::Head, None),
            LeftShoulder => (Kind::Shoulder, l),
            LeftUpperArm => (Kind::UpperArm, l),
            LeftLowerArm => (Kind::LowerArm, l),
            LeftHand => (Kind::Hand, l),
            RightShoulder => (Kind::Shoulder, r),
            RightUpperArm => (Kind::UpperArm, r),
            RightLowerArm => (Kind::LowerArm, r),
            RightHand => (Kind::Hand, r),
            LeftUpperLeg => (Kind::UpperLeg, l),
            LeftLowerLeg => (Kind::LowerLeg, l),
            LeftFoot => (Kind::Foot, l),
            LeftToes => (Kind::Toes, l),
            RightUpperLeg => (Kind::UpperLeg, r),
            RightLowerLeg => (Kind::LowerLeg, r),
            RightFoot => (Kind::Foot, r),
            RightToes => (Kind::Toes, r),
        }
    }

    /// The bone of a role on a side (`None` for a sided role without a side and the reverse).
    fn of(kind: Kind, side: Option<Side>) -> Option<Bone> {
        Bone::ALL.iter().copied().find(|b| b.kind() == (kind, side))
    }
}

/// Which joint is each humanoid bone.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct HumanoidMap {
    /// Indexed by the bone's position in [`Bone::ALL`].
    joints: [Option<usize>; 22],
}

impl HumanoidMap {
    /// The joint of bone `b`, if mapped.
    pub fn get(&self, b: Bone) -> Option<usize> {
        self.joints[b as usize]
    }

    /// Maps `b` to joint `j` (or unmaps it).
    pub fn set(&mut self, b: Bone, j: Option<usize>) {
        self.joints[b as usize] = j;
    }

    /// The mapped bones and their joints, in [`Bone::ALL`] order.
    pub fn bones(&self) -> impl Iterator<Item = (Bone, usize)> + '_ {
        Bone::ALL
            .iter()
            .filter_map(|&b| self.get(b).map(|j| (b, j)))
    }

    /// The required bones that have no joint, in [`Bone::REQUIRED`] order.
    pub fn missing_required(&self) -> Vec<Bone> {
        Bone::REQUIRED
            .iter()
            .copied()
            .filter(|&b| self.get(b).is_none())
            .collect()
    }

    /// The bone that joint `joint` is, if any.
    pub fn bone_of(&self, joint: usize) -> Option<Bone> {
        self.bones().find(|&(_, j)| j == joint).map(|(b, _)| b)
    }

    /// The nearest VRM ancestor of `b` that this map has (the neck's is the upper chest, else the
    /// chest, else the spine), as the retargeter walks chains.
    pub fn present_parent(&self, b: Bone) -> Option<Bone> {
        let mut p = b.parent();
        while let Some(q) = p {
            if self.get(q).is_some() {
                return Some(q);
            }
            p = q.parent();
        }
        None
    }
}

/// Left or right, the character's own.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
enum Side {
    Left,
    Right,
}

/// A bone's role without its side.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
enum Kind {
    Hips,
    Spine,
    Chest,
    UpperChest,
    Neck,
    Head,
    Shoulder,
    UpperArm,
    LowerArm,
    Hand,
    UpperLeg,
    LowerLeg,
    Foot,
    Toes,
}

/// How strongly a name proposes a role.
const STRONG: u32 = 2;
const WEAK: u32 = 1;

/// The name table: a name's stem (lower-case, no separators, no side, no trailing digits) and
/// the roles it proposes. Sided stems need a side in the name (`LeftHip` is an upper leg, `hip`
/// alone the hips), unsided ones must have none.
///
/// Where the spellings come from: CMU cgspeed, Rokoko and Mixamo (`LeftArm`, `LeftForeArm`,
/// `LeftUpLeg`, `LeftLeg`, `LeftToeBase`); CMU ASF (`lhumerus`, `lradius`, `lwrist`, `lfemur`,
/// `ltibia`, `lowerback`); Daz/Poser (`lCollar`, `lShldr`, `lThigh`, `lShin`, `hip`, `abdomen`);
/// MakeHuman (`clavicle.L`, `upperarm01.L`, `lowerarm01.L`, `wrist.L`, `upperleg01.L`, `forearm.L`);
/// Rigify and the Godot mesh (`upper_arm.L`, `thigh.L`, `shin.L`); 3ds Max Biped (`Bip01 L
/// Clavicle`, `UpperArm`, `Forearm`, `Calf`, `Toe0`, `Pelvis`); the anatomical ones (`LeftCollar`,
/// `LeftShoulder`, `LeftElbow`, `LeftWrist`, `LeftHip`, `LeftKnee`, `LeftAnkle`); Unity and VRM
/// (`LeftUpperArm`, `leftLowerLeg`, `UpperChest`).
const SIDED: &[(&str, &[(Kind, u32)])] = &[
    // `LeftShoulder` is the clavicle in most files and the upper arm in anatomical ones: the
    // chain decides (module doc, step 4).
    (
        "shoulder",
        &[(Kind::Shoulder, STRONG), (Kind::UpperArm, WEAK)],
    ),
    ("collar", &[(Kind::Shoulder, STRONG)]),
    ("collarbone", &[(Kind::Shoulder, STRONG)]),
    ("clavicle", &[(Kind::Shoulder, STRONG)]),
    ("clav", &[(Kind::Shoulder, STRONG)]),
    ("arm", &[(Kind::UpperArm, STRONG)]),
    ("upperarm", &[(Kind::UpperArm, STRONG)]),
    ("uparm", &[(Kind::UpperArm, STRONG)]),
    ("humerus", &[(Kind::UpperArm, STRONG)]),
    ("shldr", &[(Kind::UpperArm, STRONG)]),
    ("forearm", &[(Kind::LowerArm, STRONG)]),
    ("lowerarm", &[(Kind::LowerArm, STRONG)]),
    ("lowarm", &[(Kind::LowerArm, STRONG)]),
    ("elbow", &[(Kind::LowerArm, STRONG)]),
    ("radius", &[(Kind::LowerArm, STRONG)]),
    ("ulna", &[(Kind::LowerArm, STRONG)]),
    ("hand", &[(Kind::Hand, STRONG)]),
    ("wrist", &[(Kind::Hand, STRONG)]),
    ("hip", &[(Kind::UpperLeg, STRONG)]),
    ("upleg", &[(Kind::UpperLeg, STRONG)]),
    ("upperleg", &[(Kind::UpperLeg, STRONG)]),
    ("thigh", &[(Kind::UpperLeg, STRONG)]),
    ("femur", &[(Kind::UpperLeg, STRONG)]),
    ("leg", &[(Kind::LowerLeg, STRONG)]),
    ("lowerleg", &[(Kind::LowerLeg, STRONG)]),
    ("lowleg", &[(Kind::LowerLeg, STRONG)]),
    ("shin", &[(Kind::LowerLeg, STRONG)]),
    ("calf", &[(Kind::LowerLeg, STRONG)]),
    ("knee", &[(Kind::LowerLeg, STRONG)]),
    ("tibia", &[(Kind::LowerLeg, STRONG)]),
    ("foot", &[(Kind::Foot, STRONG)]),
    ("ankle", &[(Kind::Foot, STRONG)]),
    ("toe", &[(Kind::Toes, STRONG)]),
    ("toes", &[(Kind::Toes, STRONG)]),
    ("toebase", &[(Kind::Toes, STRONG)]),
    ("ball", &[(Kind::Toes, STRONG)]),
];

/// Unsided stems (see [`SIDED`]). `root` is not here: it is the hips in CMU ASF and MakeHuman
/// files but a handle above them in mh2bot's, and structure finds the hips anyway.
const UNSIDED: &[(&str, &[(Kind, u32)])] = &[
    ("hips", &[(Kind::Hips, STRONG)]),
    ("hip", &[(Kind::Hips, STRONG)]),
    ("pelvis", &[(Kind::Hips, STRONG)]),
    ("spine", &[(Kind::Spine, STRONG)]),
    ("lowerback", &[(Kind::Spine, STRONG)]),
    ("abdomen", &[(Kind::Spine, STRONG)]),
    ("chest", &[(Kind::Chest, STRONG)]),
    ("upperback", &[(Kind::Chest, STRONG)]),
    ("upperchest", &[(Kind::UpperChest, STRONG)]),
    ("neck", &[(Kind::Neck, STRONG)]),
    ("lowerneck", &[(Kind::Neck, STRONG)]),
    ("head", &[(Kind::Head, STRONG)]),
];

/// Prefixes that say nothing about the bone: Rigify's layers (`DEF-`, `ORG-`, `MCH-`), Biped's
/// `Bip01`, VRoid's `J_Bip_`, Mixamo's namespace when a loader dropped its colon
/// (`mixamorigHips`). Namespaces with a colon (`mixamorig:`, `Armature|`) go whole.
const PREFIXES: &[&str] = &[
    "mixamorig",
    "def-",
    "def_",
    "org-",
    "org_",
    "mch-",
    "bip001",
    "bip01",
    "j_bip_c_",
    "j_bip_",
    "j_adj_",
];

/// A name as the tables compare it: lower-case; a namespace before the last `:` or `|` and the
/// `PREFIXES` dropped; separators (`. _ : -` and spaces) dropped. `"mixamorig:LeftArm"` →
/// `"leftarm"`, `"DEF-upper_arm.L"` → `"upperarml"`, `"Bip01 L Thigh"` → `"lthigh"`.
pub fn normalized(name: &str) -> String {
    tokens(name).concat()
}

/// The name's lower-case tokens (split at separators) after the namespace and the prefixes.
fn tokens(name: &str) -> Vec<String> {
    let lower = name.to_lowercase();
    let mut s = lower.as_str();
    if let Some(i) = s.rfind([':', '|']) {
        s = &s[i + 1..];
    }
    // Prefixes may stack (`DEF-` before a Biped name is not seen, but cheap to allow).
    loop {
        let t = s.trim_start_matches([' ', '_', '-', '.']);
        match PREFIXES.iter().find(|p| t.starts_with(*p)) {
            Some(p) => s = &t[p.len()..],
            None => {
                s = t;
                break;
            }
        }
    }
    s.split(['.', '_', ':', '-', ' ', '\t'])
        .filter(|t| !t.is_empty())
        .map(str::to_owned)
        .collect()
}

/// `s` without its trailing digits (`upperarm01` → `upperarm`, `spine001` → `spine`).
fn undigit(s: &str) -> &str {
    s.trim_end_matches(|c: char| c.is_ascii_digit())
}

fn lookup(table: &[(&str, &'static [(Kind, u32)])], stem: &str) -> Option<&'static [(Kind, u32)]> {
    let stem = undigit(stem);
    table.iter().find(|(s, _)| *s == stem).map(|(_, r)| *r)
}

/// What a joint's name says: its side and the roles it proposes.
#[derive(Clone, Debug, Default)]
struct NameGuess {
    side: Option<Side>,
    roles: Vec<(Kind, u32)>,
}

impl NameGuess {
    fn strength(&self, k: Kind) -> u32 {
        self.roles
            .iter()
            .filter(|(r, _)| *r == k)
            .map(|(_, s)| *s)
            .max()
            .unwrap_or(0)
    }
}

fn side_word(t: &str) -> Option<Side> {
    match t {
        "l" | "left" | "lt" => Some(Side::Left),
        "r" | "right" | "rt" => Some(Side::Right),
        _ => None,
    }
}

/// Reads a name: left/right in every usual spelling (`Left*`, `*Left`, `l*` before a known stem
/// as in `lShldr` and `lfemur`, `*.L`, `*_L`, `L_*`, `Bip01 L *`, three.js's `upper_armL`), then
/// the stem in the tables.
fn guess(name: &str) -> NameGuess {
    let mut toks = tokens(name);
    // A trailing number token is a segment count (Rigify's twist `upper_arm.L.001`, Godot's
    // `spine.001`): it comes after the side, so it goes first.
    while toks.len() > 1
        && toks
            .last()
            .is_some_and(|t| t.bytes().all(|b| b.is_ascii_digit()))
    {
        toks.pop();
    }
    let mut side = None;
    if let Some(s) = toks.last().and_then(|t| side_word(t)) {
        if toks.len() > 1 {
            side = Some(s);
            toks.pop();
        }
    }
    if side.is_none() {
        if let Some(s) = toks.first().and_then(|t| side_word(t)) {
            if toks.len() > 1 {
                side = Some(s);
                toks.remove(0);
            }
        }
    }
    let mut stem = toks.concat();
    if side.is_none() {
        for (word, s) in [("left", Side::Left), ("right", Side::Right)] {
            if let Some(rest) = stem.strip_prefix(word) {
                if !rest.is_empty() {
                    side = Some(s);
                    stem = rest.to_owned();
                    break;
                }
            }
            if let Some(rest) = stem.strip_suffix(word) {
                if !rest.is_empty() {
                    side = Some(s);
                    stem = rest.to_owned();
                    break;
                }
            }
        }
    }
    if side.is_none() && lookup(UNSIDED, &stem).is_none() && lookup(SIDED, &stem).is_none() {
        // One letter glued on: `lhumerus`, `rShldr`, `upper_armL` (three.js dropped the dot).
        let first = stem.get(..1).and_then(side_word);
        let last = stem.get(stem.len().saturating_sub(1)..).and_then(side_word);
        if let (Some(s), Some(rest)) = (first, stem.get(1..)) {
            if lookup(SIDED, rest).is_some() {
                side = Some(s);
                stem = rest.to_owned();
            }
        }
        if side.is_none() {
            if let (Some(s), Some(rest)) = (last, stem.get(..stem.len().saturating_sub(1))) {
                if lookup(SIDED, rest).is_some() {
                    side = Some(s);
                    stem = rest.to_owned();
                }
            }
        }
    }
    let table = if side.is_some() { SIDED } else { UNSIDED };
    NameGuess {
        side,
        roles: lookup(table, &stem).map(<[_]>::to_vec).unwrap_or_default(),
    }
}

/// The skeleton's tree and rest geometry, as the structural steps need it.
struct Tree<'a> {
    kids: Vec<Vec<usize>>,
    pos: &'a [Vec3],
    parent: Vec<Option<usize>>,
}

impl Tree<'_> {
    /// `j` and every joint below it.
    fn subtree(&self, j: usize) -> Vec<usize> {
        let mut out = Vec::new();
        let mut stack = vec![j];
        while let Some(k) = stack.pop() {
            out.push(k);
            stack.extend(self.kids[k].iter().rev());
        }
        out
    }

    /// How far branch `c` (a child of `j`) reaches from `j`.
    fn reach(&self, j: usize, c: usize) -> f32 {
        self.subtree(c)
            .iter()
            .map(|&k| self.pos[k].distance(self.pos[j]))
            .fold(0.0, f32::max)
    }

    /// The children of `j` whose branches reach at least `min` from it.
    fn substantial(&self, j: usize, min: f32) -> Vec<usize> {
        self.kids[j]
            .iter()
            .copied()
            .filter(|&c| self.reach(j, c) >= min)
            .collect()
    }

    /// The joints from just below `top` down to `end` (which must be below `top`).
    fn path(&self, top: usize, end: usize) -> Vec<usize> {
        let mut v = Vec::new();
        let mut k = Some(end);
        while let Some(j) = k {
            if j == top {
                break;
            }
            v.push(j);
            k = self.parent[j];
        }
        v.reverse();
        v
    }
}

/// Gives `roles` to joints of `chain`, in order along it (module doc, step 4): the most required
/// roles (an arm without a clavicle named `LeftShoulder, LeftElbow` has its upper arm, not an
/// optional shoulder, at `LeftShoulder`), then the most roles, then the strongest names, then
/// the earliest joints. `None` where a role found no joint.
fn assign(chain: &[usize], names: &[NameGuess], roles: &[Kind]) -> Vec<Option<usize>> {
    // best[i][r] = the best score for chain[i..] and roles[r..], with the choice made.
    type Score = (usize, usize, u32, i64);
    let m = chain.len();
    let n = roles.len();
    let mut best = vec![vec![((0usize, 0usize, 0u32, 0i64), false); n + 1]; m + 1];
    for i in (0..m).rev() {
        for r in (0..n).rev() {
            // Skip this joint, or skip this role, or give the role to this joint.
            let skip_joint = best[i + 1][r].0;
            let skip_role = best[i][r + 1].0;
            let s = names[chain[i]].strength(roles[r]);
            let take: Option<Score> = (s > 0).then(|| {
                let t = best[i + 1][r + 1].0;
                let required = usize::from(!matches!(roles[r], Kind::Shoulder | Kind::Toes));
                (t.0 + required, t.1 + 1, t.2 + s, t.3 - i as i64)
            });
            let mut pick = (skip_joint, false);
            if skip_role > pick.0 {
                pick = (skip_role, false);
            }
            if let Some(t) = take {
                if t >= pick.0 {
                    pick = (t, true);
                }
            }
            best[i][r] = pick;
        }
    }
    // Walk the choices back.
    let mut out = vec![None; n];
    let (mut i, mut r) = (0, 0);
    while i < m && r < n {
        if best[i][r].1 {
            out[r] = Some(chain[i]);
            i += 1;
            r += 1;
        } else if best[i + 1][r].0 == best[i][r].0 {
            i += 1;
        } else {
            r += 1;
        }
    }
    out
}

/// The unknown-rig fallback for a limb chain (module doc, step 4): the two longest segments
/// start at the upper and lower bone, the end joint of the second is the hand or foot, and the
/// chain's first joint is the shoulder when it comes before the upper bone.
/// Returns `[shoulder, upper, lower, end]`.
fn by_shape(chain: &[usize], pos: &[Vec3]) -> [Option<usize>; 4] {
    if chain.len() < 3 {
        return [None; 4];
    }
    let mut seg: Vec<(usize, f32)> = (0..chain.len() - 1)
        .map(|i| (i, pos[chain[i]].distance(pos[chain[i + 1]])))
        .collect();
    seg.sort_by(|a, b| b.1.total_cmp(&a.1).then(a.0.cmp(&b.0)));
    let (a, b) = (seg[0].0.min(seg[1].0), seg[0].0.max(seg[1].0));
    [
        (a > 0).then(|| chain[0]),
        Some(chain[a]),
        Some(chain[b]),
        Some(chain[b + 1]),
    ]
}

/// The joint below `c` (or `c`) farthest from it along the bones, the sum of the segments: a
/// fingertip for an arm, whatever the pose. (Straight-line distance from the branch joint is not
/// enough: with the arms hanging down, the elbow can be farther from the chest than the hand.)
fn farthest_along(t: &Tree, c: usize) -> usize {
    let mut best = (c, 0.0f32);
    let mut stack = vec![(c, 0.0f32)];
    while let Some((j, d)) = stack.pop() {
        if d > best.1 {
            best = (j, d);
        }
        for &k in &t.kids[j] {
            stack.push((k, d + t.pos[k].distance(t.pos[j])));
        }
    }
    best.0
}

/// One limb found by structure: its chain, and the joint whose position says its side.
struct Limb {
    chain: Vec<usize>,
    end: usize,
}

crate::testing_pub! {
/// Above this many joints, [`find`] goes by names alone (see there).
const STRUCTURE_MAX_JOINTS: usize = 4096;
}

/// Finds the humanoid bones of `skeleton` (module doc): names propose, structure decides.
/// `positions` are world positions per joint in the rest pose (or a chosen bind pose); when
/// their count is not the skeleton's, the rest pose is used.
pub fn find(skeleton: &Skeleton, positions: &[Vec3]) -> HumanoidMap {
    let rest;
    let pos = if positions.len() == skeleton.len() {
        positions
    } else {
        rest = skeleton.rest_positions();
        &rest
    };
    let names: Vec<NameGuess> = skeleton.joints.iter().map(|j| guess(&j.name)).collect();
    // The structural steps measure branches by walking them, up to (joints)² steps on a long
    // chain; a humanoid has a few hundred joints at most, so a huge skeleton (the parser
    // accepts a million) is read by its names alone rather than taking minutes.
    if skeleton.len() > STRUCTURE_MAX_JOINTS {
        return by_names(&names);
    }
    structural(skeleton, pos, &names).unwrap_or_else(|| by_names(&names))
}

/// Every bone from names alone: the first joint naming it strongly (module doc, last part).
fn by_names(names: &[NameGuess]) -> HumanoidMap {
    let mut map = HumanoidMap::default();
    for &b in Bone::ALL {
        let (kind, side) = b.kind();
        map.set(
            b,
            names
                .iter()
                .position(|g| g.side == side && g.strength(kind) == STRONG),
        );
    }
    map
}

fn structural(skeleton: &Skeleton, pos: &[Vec3], names: &[NameGuess]) -> Option<HumanoidMap> {
    let n = skeleton.len();
    let mut kids = vec![Vec::new(); n];
    let parent: Vec<Option<usize>> = skeleton.joints.iter().map(|j| j.parent).collect();
    for (i, p) in parent.iter().enumerate() {
        if let Some(p) = *p {
            kids.get_mut(p)?.push(i);
        }
    }
    let t = Tree { kids, pos, parent };
    // The figure's size: the largest side of the box around the joints.
    let (lo, hi) = pos
        .iter()
        .fold((Vec3::INFINITY, Vec3::NEG_INFINITY), |(lo, hi), &p| {
            (lo.min(p), hi.max(p))
        });
    let size = (hi - lo).max_element();
    if !size.is_finite() || size <= 0.0 {
        return None;
    }

    // Step 1: the hips.
    let root = skeleton.roots().max_by_key(|&r| t.subtree(r).len())?;
    let mut hips = root;
    let branches = loop {
        let br = t.substantial(hips, 0.15 * size);
        match br.len() {
            0 => return None,
            1 => hips = br[0],
            _ => break br,
        }
    };
    // Step 2: spine and legs.
    let spine_root = *branches.iter().max_by_key(|&&c| t.subtree(c).len())?;
    let mut leg_roots: Vec<(usize, usize)> = branches
        .iter()
        .filter(|&&c| c != spine_root)
        .map(|&c| (hips, c))
        .collect();
    if leg_roots.len() == 1 {
        // Both legs in one branch (a pelvis joint): split it at its first fork.
        let mut j = leg_roots[0].1;
        loop {
            let br = t.substantial(j, 0.15 * size);
            match br.len() {
                0 => return None,
                1 => j = br[0],
                _ => {
                    leg_roots = br.iter().map(|&c| (j, c)).collect();
                    break;
                }
            }
        }
    }
    let farthest = |from: usize, c: usize| -> usize {
        t.subtree(c)
            .into_iter()
            .max_by(|&a, &b| {
                pos[a]
                    .distance(pos[from])
                    .total_cmp(&pos[b].distance(pos[from]))
            })
            .unwrap_or(c)
    };
    let down: Vec3 = leg_roots
        .iter()
        .map(|&(f, c)| (pos[farthest(f, c)] - pos[hips]).normalize_or_zero())
        .sum();
    let up = (-down).normalize_or_zero();
    if up == Vec3::ZERO {
        return None;
    }
    // The two legs: the two branches reaching lowest; each chain ends at its lowest joint.
    let lowest = |c: usize| -> usize {
        t.subtree(c)
            .into_iter()
            .min_by(|&a, &b| pos[a].dot(up).total_cmp(&pos[b].dot(up)))
            .unwrap_or(c)
    };
    // Each leg as (the joint it hangs from, its lowest joint): its chain starts below the fork,
    // so two legs split out of one pelvis branch share no joint.
    let mut legs: Vec<(usize, usize)> = leg_roots.iter().map(|&(f, c)| (f, lowest(c))).collect();
    legs.sort_by(|a, b| pos[a.1].dot(up).total_cmp(&pos[b.1].dot(up)));
    legs.truncate(2);
    if legs.len() < 2 {
        return None;
    }
    // A named pelvis right above, at the same place and alone there (Biped). The legs still
    // start at the fork.
    while let Some(p) = t.parent[hips] {
        if t.kids[p].len() == 1
            && names[p].strength(Kind::Hips) > 0
            && pos[p].distance(pos[hips]) < 0.05 * size
        {
            hips = p;
        } else {
            break;
        }
    }

    // Step 3: the branch joint: the first joint up the spine with two branches long enough to
    // be arms (20 % of the size; the breasts of MakeHuman's `spine02` are not).
    let mut branch = spine_root;
    let arms = loop {
        let mut br = t.substantial(branch, 0.2 * size);
        match br.len() {
            0 => return None,
            1 => branch = br[0],
            _ => {
                br.sort_by(|&a, &b| t.reach(branch, b).total_cmp(&t.reach(branch, a)));
                break br;
            }
        }
    };
    let centroid = |c: usize| -> Vec3 {
        let s = t.subtree(c);
        s.iter().map(|&k| pos[k]).sum::<Vec3>() / s.len() as f32
    };
    // The neck is the branch going most up; the arms the two longest of the others (a long neck
    // may reach as far as an arm, so the one going up is taken out first).
    let rises = |c: usize| (centroid(c) - pos[branch]).dot(up);
    let neck_root = t.kids[branch]
        .iter()
        .copied()
        .filter(|&c| t.reach(branch, c) >= 0.04 * size)
        .max_by(|&a, &b| rises(a).total_cmp(&rises(b)))
        .filter(|&c| arms.len() > 2 || !arms.contains(&c));
    let arms: Vec<usize> = arms
        .iter()
        .copied()
        .filter(|&c| Some(c) != neck_root)
        .take(2)
        .collect();
    if arms.len() < 2 {
        return None;
    }
    let arms: Vec<Limb> = arms
        .iter()
        .map(|&c| {
            let end = farthest_along(&t, c);
            Limb {
                chain: t.path(branch, end),
                end,
            }
        })
        .collect();
    let legs: Vec<Limb> = legs
        .iter()
        .map(|&(from, end)| Limb {
            chain: t.path(from, end),
            end,
        })
        .collect();

    let mut map = HumanoidMap::default();
    map.set(Bone::Hips, Some(hips));

    // Step 5: spine chain, neck, head.
    let mut spine = t.path(hips, branch);
    let mut neck = None;
    if names[branch].strength(Kind::Neck) > 0 && spine.len() > 1 {
        neck = spine.pop();
    }
    let k = spine.len();
    map.set(Bone::Spine, spine.first().copied());
    if k == 2 {
        map.set(Bone::Chest, Some(spine[1]));
    }
    if k >= 3 {
        map.set(Bone::Chest, Some(spine[k - 2]));
        map.set(Bone::UpperChest, Some(spine[k - 1]));
    }
    let mut walk: Vec<usize> = neck_root.into_iter().collect();
    let mut head = None;
    while let Some(&j) = walk.last() {
        if names[j].strength(Kind::Head) > 0 {
            head = Some(j);
            break;
        }
        let next: Vec<usize> = t.kids[j].clone();
        if next.len() != 1 {
            break;
        }
        walk.push(next[0]);
    }
    let head = head.or(walk.last().copied());
    if neck.is_none() && walk.first().copied() != head {
        neck = walk.first().copied();
    }
    map.set(Bone::Neck, neck);
    map.set(Bone::Head, head);

    // Step 4: the limbs, roles along each chain.
    const ARM: [Kind; 4] = [Kind::Shoulder, Kind::UpperArm, Kind::LowerArm, Kind::Hand];
    const LEG: [Kind; 3] = [Kind::UpperLeg, Kind::LowerLeg, Kind::Foot];
    let arm_roles: Vec<Vec<Option<usize>>> = arms
        .iter()
        .map(|l| {
            let a = assign(&l.chain, names, &ARM);
            if a.iter().all(Option::is_none) {
                by_shape(&l.chain, pos).to_vec()
            } else {
                a
            }
        })
        .collect();
    let mut leg_named = Vec::new();
    let leg_roles: Vec<Vec<Option<usize>>> = legs
        .iter()
        .map(|l| {
            let a = assign(&l.chain, names, &LEG);
            let named = a.iter().any(Option::is_some);
            leg_named.push(named);
            if named {
                a
            } else {
                by_shape(&l.chain, pos)[1..].to_vec()
            }
        })
        .collect();
    let toes = |foot: Option<usize>, known: bool| -> Option<usize> {
        let f = foot?;
        // Numbered toes count from the big toe (MakeHuman's `toe1-1.L`): the smallest name.
        let named = t.kids[f]
            .iter()
            .copied()
            .filter(|&c| names[c].strength(Kind::Toes) > 0)
            .min_by_key(|&c| normalized(&skeleton.joints[c].name));
        named.or_else(|| (!known && t.kids[f].len() == 1).then(|| t.kids[f][0]))
    };

    // Step 6: sides.
    let at = |l: &Limb, r: &[Option<usize>]| -> Vec3 {
        // The hand/foot if found, else the chain's end.
        pos[r.last().copied().flatten().unwrap_or(l.end)]
    };
    let toe_of: Vec<Option<usize>> = leg_roles
        .iter()
        .zip(&leg_named)
        .map(|(r, &named)| toes(r[2], named))
        .collect();
    let forward: Vec3 = leg_roles
        .iter()
        .zip(&toe_of)
        .filter_map(|(r, toe)| Some(pos[(*toe)?] - pos[r[2]?]))
        .sum();
    let forward = forward - up * forward.dot(up);
    let leg_len = pos[hips].distance(pos[legs[0].end]);
    let left_dir = (forward.length() > 0.02 * leg_len)
        .then(|| up.cross(forward).normalize_or_zero())
        .filter(|d| *d != Vec3::ZERO);
    let arm_x: Vec<Vec3> = arms
        .iter()
        .zip(&arm_roles)
        .map(|(l, r)| at(l, r) - pos[branch])
        .collect();
    let leg_x: Vec<Vec3> = legs
        .iter()
        .zip(&leg_roles)
        .map(|(l, r)| at(l, r) - pos[hips])
        .collect();
    if arm_x.len() < 2 {
        return None;
    }
    // Which arm and which leg are the left ones (index 0 or 1).
    let (left_arm, left_leg) = match left_dir {
        Some(d) => (
            usize::from(arm_x[1].dot(d) > arm_x[0].dot(d)),
            usize::from(leg_x[1].dot(d) > leg_x[0].dot(d)),
        ),
        None => {
            // Pair each arm with the leg on its side, then let the names vote.
            let across = leg_x[0] - leg_x[1];
            let arm_with_leg0 = usize::from(arm_x[1].dot(across) > arm_x[0].dot(across));
            let vote = |chain: &[usize]| -> i32 {
                chain
                    .iter()
                    .map(|&j| match names[j].side {
                        Some(Side::Left) => 1,
                        Some(Side::Right) => -1,
                        None => 0,
                    })
                    .sum()
            };
            let pair0 = vote(&legs[0].chain) + vote(&arms[arm_with_leg0].chain);
            let pair1 = vote(&legs[1].chain) + vote(&arms[1 - arm_with_leg0].chain);
            let pair0_left = match pair0.cmp(&pair1) {
                std::cmp::Ordering::Greater => true,
                std::cmp::Ordering::Less => false,
                std::cmp::Ordering::Equal => leg_x[0].x >= leg_x[1].x,
            };
            if pair0_left {
                (arm_with_leg0, 0)
            } else {
                (1 - arm_with_leg0, 1)
            }
        }
    };
    for (i, r) in arm_roles.iter().enumerate() {
        let side = Some(if i == left_arm {
            Side::Left
        } else {
            Side::Right
        });
        for (kind, j) in ARM.iter().zip(r) {
            map.set(Bone::of(*kind, side)?, *j);
        }
    }
    for (i, r) in leg_roles.iter().enumerate() {
        let side = Some(if i == left_leg {
            Side::Left
        } else {
            Side::Right
        });
        for (kind, j) in LEG.iter().zip(r) {
            map.set(Bone::of(*kind, side)?, *j);
        }
        map.set(Bone::of(Kind::Toes, side)?, toe_of[i]);
    }
    Some(map)
}

crate::testing_pub! {
/// `Ok` when every required bone is mapped, else the one line the CLI prints (the caller puts
/// the file first): `no humanoid skeleton: missing leftHand, rightHand (joints named Hips, Spine,
/// ...); give --map FILE.json`.
fn require(map: &HumanoidMap, skeleton: &Skeleton) -> Result<(), String> {
    let missing = map.missing_required();
    if missing.is_empty() {
        return Ok(());
    }
    // A few of the joints' names, so the user sees what the map file must name.
    const SHOWN: usize = 8;
    let mut named: Vec<String> = skeleton
        .joints
        .iter()
        .take(SHOWN)
        .map(|j| crate::input::shown(&j.name))
        .collect();
    if skeleton.len() > SHOWN {
        named.push(format!("{} more", skeleton.len() - SHOWN));
    }
    let missing: Vec<&str> = missing.iter().map(|b| b.name()).collect();
    Err(format!(
        "no humanoid skeleton: missing {} (joints named {}); give a map of its humanoid bones",
        missing.join(", "),
        if named.is_empty() {
            "none".to_owned()
        } else {
            named.join(", ")
        }
    ))
}
}

/// Every bone and the name of its joint (`None` when unmapped), in [`Bone::ALL`] order, as
/// `vkskin map` prints them.
pub fn describe(map: &HumanoidMap, skeleton: &Skeleton) -> Vec<(String, Option<String>)> {
    Bone::ALL
        .iter()
        .map(|&b| {
            (
                b.name().to_owned(),
                map.get(b)
                    .and_then(|j| skeleton.joints.get(j))
                    .map(|j| j.name.clone()),
            )
        })
        .collect()
}
