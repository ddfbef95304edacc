//! A glTF character's own animation, as a [`Clip`] on its BVH-form skeleton.
//!
//! glTF animates *nodes*: each channel of `animations[i]` drives one property (translation,
//! rotation or scale) of one node through a sampler (key times, values, an interpolation). The
//! skin then deforms the mesh by `jointWorld_j · IBM_j`. A [`Clip`] is the other way round:
//! uniform frames of channel values (Euler angles, positions) on a BVH skeleton whose rest pose
//! has no rotations. This module turns the one into the other, frame by frame:
//!
//! ```text
//! every node TRS at time t (the samplers)   → every node's world matrix (its ancestors')
//! S_j = jointWorld_j · IBM_j · A⁻¹          the skinning matrix, in the character's frame
//! W_j = S_j · T(p_j)                        the BVH-form joint's world matrix (rest: T(p_j))
//! ```
//!
//! `A` is the matrix that brought the mesh space into the character's frame when it was read
//! ([`super`]: `vertex = A · v`), `p_j` the joint's bind position. The clip's skinning matrix
//! `W_j · T(p_j)⁻¹` is then `S_j` itself, the very matrix glTF skins the vertex with (moved into
//! the character's frame), so the pose vkskin draws is the file's. `W_j`'s position,
//! `S_j · p_j`, is the joint node's own world position (`p_j = A · IBM_j⁻¹ · 0`), and its
//! rotation is `S_j`'s. Local rotations are then `R_parent⁻¹ · R_j`, written as Euler angles in
//! the joint's `Zrotation Yrotation Xrotation` order; the roots' positions are their world
//! positions. All of it in `f64`: only the channel values are stored as `f32`.
//!
//! ## Choices made here
//!
//! - **Frames.** When every key time of every channel lies on one grid `k · dt` (within 1% of
//!   a frame), `dt` the smallest gap between two key times, the clip's frames are that grid: a
//!   file exported from a clip (`vkskin export`) comes back with its own frames, each key a
//!   frame (or a grid a few times finer that every key lies on). Otherwise (keys at uneven
//!   times, a grid finer than `MAX_GRID_FPS`) the animation is resampled at
//!   `RESAMPLE_FPS_FINE` (lower, down to `RESAMPLE_FPS`, when the clip is too long for that),
//!   the frame time stretched a little so that the last frame falls on the last key. Frame 0 is time 0, the last frame the last key time of any channel.
//! - **Before the first key** a channel holds its first key's value, **after the last** its
//!   last (the specification's rule; three.js does the same). A node no channel moves keeps its
//!   TRS (or `matrix`) from the file.
//! - **Interpolation**: `STEP`, `LINEAR` (rotations by shortest-path slerp) and `CUBICSPLINE`
//!   (Hermite, the tangents scaled by the gap between the two keys; rotations normalised
//!   after), as the specification's appendix writes them.
//! - **Translated joints.** A joint whose local translation departs from its OFFSET (the
//!   animation moves it, or its rest length differs from the bind pose's) gets position
//!   channels that *replace* the OFFSET ([`TranslationMode::Replace`]); the others only
//!   rotate. The roots always have positions.
//! - **Scale** cannot be held by a clip of rotations and positions: a skinning matrix that
//!   scales (an animated scale that differs from the bind pose's) gives its rotation (the
//!   orthogonal factor of its polar decomposition) and the joints keep the file's positions, so
//!   the skeleton is exact and only the mesh around a scaled joint keeps its size. One warning
//!   names the animation, the joint and the largest scale factor seen.
//! - **Channels on other nodes**: a node that is an ancestor of a joint (an `Armature`) moves
//!   every joint below it; a node outside the skin and above none of its joints (a camera, a
//!   prop) is ignored, and so are morph-target `weights` channels: one `-v` note each.
//! - **No animation**: the file's node pose as a one-frame clip (one `-v` note).
//!
//! Refusals (one line naming the file and the glTF object, `animations[0].samplers[2].input:
//! ...`): key times that are not finite, negative or decreasing, a sampler with no key, an
//! output whose count is not the input's (three times it for `CUBICSPLINE`), an accessor of the
//! wrong type, a channel naming a node or sampler that does not exist, and an animation that
//! would sample more than `MAX_JOINT_POSES` joint poses (checked before anything is
//! allocated by it: a `max` time of 1e9 s is one line, not 60 billion frames).
#![forbid(unsafe_code)]

use std::path::Path;

use glam::{DMat3, DMat4, DQuat, DVec3, EulerRot};
use gltf::json::accessor::{ComponentType, Type};
use gltf::json::animation::{Interpolation, Property};
use gltf::json::validation::Checked;

use super::{node_label, read_root, to_f32, with_doc, Doc, Skin};

use crate::anim::{Bvh, Channel, Clip, Motion, Skeleton, TranslationMode};
use crate::character::{Character, CharacterError};
use crate::input::shown;

/// The most joint poses (frames × joints) one animation is sampled into: 4 Mi, a 65-joint
/// Mixamo rig for 18 minutes at 60 fps. The channel values then take at most 100 MB, and the
/// sampling a few seconds at worst (a 4 KB file whose keys are a millisecond apart over half an
/// hour, with scaled joints, took 12 s at twice this).
pub(crate) const MAX_JOINT_POSES: usize = 1 << 22;

/// The lowest frame rate of a resampled animation (keys off one grid): one that would take more
/// than [`MAX_JOINT_POSES`] even at this rate is refused.
pub(crate) const RESAMPLE_FPS: f64 = 60.0;

crate::testing_pub! {
/// The frame rate a resampled animation gets when the budget allows (else half, a quarter, …,
/// down to `RESAMPLE_FPS`). A clip's frames are blended linearly, so near a key of the file
/// that falls between two frames the pose is off by about the change of velocity at the key
/// times a quarter of a frame: at 60 fps a fast run (Khronos' Fox) was 2 % of its height away
/// from the file at its keys, at 480 fps a quarter of a percent.
const RESAMPLE_FPS_FINE: f64 = 480.0;
}

/// The finest key grid taken as the clip's frames: a smallest gap between keys below
/// a thousandth of a second is exporter jitter, not a frame rate.
pub(crate) const MAX_GRID_FPS: f64 = 1000.0;

/// Which of the file's animations to play (`--animation NAME|INDEX`).
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub enum AnimationChoice {
    /// The first (`animations[0]`).
    #[default]
    First,
    /// By name, or else by index when the text is a number.
    Named(String),
}

impl std::str::FromStr for AnimationChoice {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        Ok(AnimationChoice::Named(s.to_string()))
    }
}

/// A character and the clip of its own animation, on its skeleton.
#[derive(Clone, Debug)]
pub struct Animated {
    /// The character, with the animation's warnings (scale) among its own and its notes
    /// (frames, what was ignored) among its notes.
    pub character: Character,
    /// The clip: the character's skeleton (position channels added where the animation
    /// translates a joint), [`TranslationMode::Replace`].
    pub clip: Clip,
    /// The animation played (`animations[0] "Walk"`), `None` when the file has none.
    pub animation: Option<String>,
    /// A skeleton-only file (no skinned mesh, see [`parse`]): the character is its node tree
    /// alone, with an empty mesh and no weights, for a program to dress (the mannequin).
    pub skeleton_only: bool,
}

/// Reads the character of `path` (the skinned mesh of `node`, as [`super::load`] does) and the
/// animation `choice` names as a clip on its skeleton.
pub fn load(
    path: &Path,
    node: Option<&str>,
    choice: &AnimationChoice,
) -> Result<Animated, CharacterError> {
    let file = crate::input::shown_path(path);
    let bytes = crate::input::read(path)?;
    let dir = path.parent().unwrap_or(Path::new(""));
    parse(&bytes, &file, Some(dir), node, choice)
}

/// [`load`] from bytes (`file` names it; `dir` as in [`super::parse`]).
pub fn parse(
    bytes: &[u8],
    file: &str,
    dir: Option<&Path>,
    node: Option<&str>,
    choice: &AnimationChoice,
) -> Result<Animated, CharacterError> {
    let (root, blob) = read_root(bytes, file)?;
    with_doc(bytes, &root, blob, file, dir, |doc| {
        let index = choose(doc, choice)?;
        // A skeleton-only file (Blender's export of a BVH, `vkskin export --skeleton-only`):
        // animations but no node with a skinned mesh.
        let skinned = root
            .nodes
            .iter()
            .any(|n| n.mesh.is_some() && n.skin.is_some());
        let skeleton_only = !skinned && node.is_none() && index.is_some();
        let (mut character, skin) = match (skeleton_only, index) {
            (true, Some(ai)) => node_tree(doc, ai)?,
            _ => doc.character_and_skin(node, true)?,
        };
        let (clip, label) = sample(doc, index, &mut character, &skin)?;
        Ok(Animated {
            character,
            clip,
            animation: label,
            skeleton_only,
        })
    })
}

/// The skeleton of a skeleton-only file: the animated nodes' common root and its descendants,
/// in the file's node pose (their world positions are the rest positions), as if skinned there:
/// each joint's IBM the inverse of its world matrix, the character's frame the scene's. A
/// descendant that is a leaf no channel moves is an End Site, not a joint (an exporter's bone
/// tip); the root's ancestors still move it, as over a skin.
fn node_tree(doc: &Doc, ai: usize) -> Result<(Character, Skin), CharacterError> {
    let root = doc.root;
    let parent = doc.parents()?;
    let anim = &root.animations[ai];
    let label = animation_label(doc, ai);
    let mut animated = vec![false; root.nodes.len()];
    for (ci, ch) in anim.channels.iter().enumerate() {
        let n = ch.target.node.value();
        if n >= root.nodes.len() {
            return Err(doc.fail(format!(
                "animations[{ai}].channels[{ci}].target.node is {n}, but the file has {} nodes",
                root.nodes.len()
            )));
        }
        if !matches!(ch.target.path, Checked::Valid(Property::MorphTargetWeights)) {
            animated[n] = true;
        }
    }
    // The common root: the deepest node whose subtree holds every animated node. Each node's
    // count of animated nodes below it (itself included), deepest nodes first, in one pass.
    let depth = depths(&parent);
    let total = animated.iter().filter(|&&a| a).count();
    let mut by_depth: Vec<usize> = (0..root.nodes.len()).collect();
    by_depth.sort_unstable_by_key(|&n| std::cmp::Reverse(depth[n]));
    let mut below: Vec<usize> = animated.iter().map(|&a| a as usize).collect();
    for &n in &by_depth {
        if let Some(p) = parent[n] {
            below[p] += below[n];
        }
    }
    let top = (0..root.nodes.len())
        .filter(|&n| total > 0 && below[n] == total)
        .max_by_key(|&n| depth[n]);
    let Some(top) = top else {
        if total == 0 {
            return Err(doc.fail(format!(
                "{label} moves no node, and the file has no skinned mesh: nothing to play"
            )));
        }
        // Two animated nodes under different roots.
        let tree = |mut n: usize| {
            while let Some(p) = parent[n] {
                n = p;
            }
            n
        };
        let mut moved = (0..root.nodes.len()).filter(|&n| animated[n]);
        let a = moved.next().unwrap_or(0);
        let b = moved.find(|&n| tree(n) != tree(a)).unwrap_or(a);
        return Err(doc.fail(format!(
            "{label} moves {} and {}, which share no ancestor, and the file has no skinned \
             mesh: no one skeleton to play it on",
            node_label(root, a),
            node_label(root, b)
        )));
    };
    // Parents first, depth first, in children order; unanimated leaves are End Sites.
    let children = |n: usize| -> Vec<usize> {
        root.nodes[n]
            .children
            .iter()
            .flatten()
            .map(|c| c.value())
            .collect()
    };
    let (mut order, mut tips_of) = (Vec::new(), Vec::new());
    let mut stack = vec![top];
    while let Some(n) = stack.pop() {
        let kids = children(n);
        if n != top && kids.is_empty() && !animated[n] {
            tips_of.push(n);
            continue;
        }
        if order.len() >= super::MAX_JOINTS {
            return Err(doc.fail(format!(
                "{label}: the skeleton below {} has more than {} joints",
                node_label(root, top),
                super::MAX_JOINTS
            )));
        }
        order.push(n);
        stack.extend(kids.into_iter().rev());
    }
    let mut index_of = vec![None; root.nodes.len()];
    for (j, &n) in order.iter().enumerate() {
        index_of[n] = Some(j);
    }
    // World matrices down the tree from `top`'s (one walk up from it, then one product per
    // node: a walk up from every joint would be quadratic in a deep chain).
    let mut world_of: Vec<Option<glam::Mat4>> = vec![None; root.nodes.len()];
    let top_world = doc.world(top, &parent)?;
    let mut world_at = |n: usize| -> Result<glam::Mat4, CharacterError> {
        let w = match (n == top, parent[n].and_then(|p| world_of[p])) {
            (false, Some(pw)) => {
                pw * super::local_transform(&root.nodes[n], n).map_err(|e| doc.fail(e))?
            }
            _ => top_world,
        };
        if !w.is_finite() {
            return Err(doc.fail(format!(
                "{}: its world transform is not finite",
                node_label(root, n)
            )));
        }
        world_of[n] = Some(w);
        Ok(w)
    };
    let mut seen = std::collections::HashSet::new();
    let (mut joints, mut ibm) = (Vec::with_capacity(order.len()), Vec::new());
    for &n in &order {
        let world = world_at(n)?;
        let inverse = world.inverse();
        if world.determinant() == 0.0 || !inverse.is_finite() {
            return Err(doc.fail(format!(
                "{}: its world transform is singular (a scale of 0): no rest pose to play from",
                node_label(root, n)
            )));
        }
        ibm.push(inverse);
        joints.push(super::BindJoint {
            name: super::joint_name(root, n, &mut seen),
            parent: parent[n].and_then(|p| index_of[p]).filter(|_| n != top),
            position: world.w_axis.truncate(),
        });
    }
    let mut tips = Vec::new();
    for &n in &tips_of {
        if let Some(j) = parent[n].and_then(|p| index_of[p]) {
            tips.push((j, world_at(n)?.w_axis.truncate()));
        }
    }
    let character = Character {
        name: doc.file.to_string(),
        skeleton: super::bvh_skeleton(&joints, &tips),
        mesh: crate::mesh::Mesh::default(),
        weights: Vec::new(),
        eight: None,
        warnings: Vec::new(),
        notes: vec![format!(
            "{}: no skinned mesh: {label} played on the node tree below {} ({} joints)",
            doc.file,
            node_label(root, top),
            order.len()
        )],
    };
    let skin = Skin {
        joint_nodes: order,
        ibm,
        a: glam::Mat4::IDENTITY,
        parent,
    };
    Ok((character, skin))
}

/// `animations[i] "Name"` (or without the name).
fn animation_label(doc: &Doc, i: usize) -> String {
    match doc.root.animations.get(i).and_then(|a| a.name.as_deref()) {
        Some(name) => format!("animations[{i}] \"{}\"", shown(name)),
        None => format!("animations[{i}]"),
    }
}

/// The animation `choice` names; `None` for a file with none (and no choice made).
fn choose(doc: &Doc, choice: &AnimationChoice) -> Result<Option<usize>, CharacterError> {
    let anims = &doc.root.animations;
    let text = match choice {
        AnimationChoice::First => return Ok((!anims.is_empty()).then_some(0)),
        AnimationChoice::Named(text) => text,
    };
    // The program names its flag (`--animation`) in front of these; the library says what was
    // asked for and what is there.
    let refuse = |choice: String, problem: String| CharacterError::Animation {
        file: doc.file.to_string(),
        choice,
        problem,
    };
    if anims.is_empty() {
        return Err(refuse(shown(text), "the file has no animations".into()));
    }
    if let Some(i) = anims
        .iter()
        .position(|a| a.name.as_deref() == Some(text.as_str()))
    {
        return Ok(Some(i));
    }
    if let Ok(i) = text.parse::<usize>() {
        if i < anims.len() {
            return Ok(Some(i));
        }
        return Err(refuse(
            i.to_string(),
            format!(
                "the file has {} animation{} (0 to {})",
                anims.len(),
                if anims.len() == 1 { "" } else { "s" },
                anims.len() - 1
            ),
        ));
    }
    let names: Vec<String> = (0..anims.len().min(12))
        .map(|i| animation_label(doc, i))
        .collect();
    let more = if anims.len() > 12 {
        format!(", and {} more", anims.len() - 12)
    } else {
        String::new()
    };
    Err(refuse(
        shown(text),
        format!(
            "no animation has that name; the animations are: {}{more}",
            names.join(", ")
        ),
    ))
}

/// Which property a track drives.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Path3 {
    Translation,
    Rotation,
    Scale,
}

impl Path3 {
    fn name(self) -> &'static str {
        match self {
            Path3::Translation => "translation",
            Path3::Rotation => "rotation",
            Path3::Scale => "scale",
        }
    }
}

/// One channel's sampler, read and checked.
struct Track {
    path: Path3,
    interpolation: Interpolation,
    times: Vec<f32>,
    /// `width` components per element (3, or 4 for rotations, `x y z w`); `CUBICSPLINE` has
    /// three elements per key (in-tangent, value, out-tangent).
    values: Vec<f32>,
}

impl Track {
    fn width(&self) -> usize {
        if self.path == Path3::Rotation {
            4
        } else {
            3
        }
    }

    /// Element `e` as four `f64` (the fourth 0 for a vector).
    fn element(&self, e: usize) -> [f64; 4] {
        let w = self.width();
        let mut out = [0.0; 4];
        for (c, o) in out.iter_mut().enumerate().take(w) {
            *o = self.values[e * w + c] as f64;
        }
        out
    }

    /// Key `k`'s value.
    fn value(&self, k: usize) -> [f64; 4] {
        match self.interpolation {
            Interpolation::CubicSpline => self.element(3 * k + 1),
            _ => self.element(k),
        }
    }

    /// The value at `t` seconds (see the module's notes).
    fn at(&self, t: f64) -> [f64; 4] {
        let n = self.times.len();
        let first = self.times[0] as f64;
        let last = self.times[n - 1] as f64;
        let v = if t <= first {
            self.value(0)
        } else if t >= last {
            self.value(n - 1)
        } else {
            // t_k <= t < t_k+1; k + 1 < n since t < last.
            let k = self.times.partition_point(|&x| (x as f64) <= t) - 1;
            let (t0, t1) = (self.times[k] as f64, self.times[k + 1] as f64);
            let gap = t1 - t0;
            let u = (t - t0) / gap;
            match self.interpolation {
                Interpolation::Step => self.value(k),
                Interpolation::Linear => {
                    let (a, b) = (self.value(k), self.value(k + 1));
                    if self.path == Path3::Rotation {
                        let qa = DQuat::from_array(a).normalize();
                        let qb = DQuat::from_array(b).normalize();
                        // glam's slerp takes the shorter arc (negates `b` when the dot is
                        // negative), as three.js and the specification's appendix do.
                        qa.slerp(qb, u).to_array()
                    } else {
                        std::array::from_fn(|c| a[c] + (b[c] - a[c]) * u)
                    }
                }
                Interpolation::CubicSpline => {
                    // p(u) = (2u³−3u²+1)·v_k + (u³−2u²+u)·gap·b_k + (−2u³+3u²)·v_k+1
                    //        + (u³−u²)·gap·a_k+1, b the out-tangent, a the in-tangent.
                    let (vk, bk) = (self.element(3 * k + 1), self.element(3 * k + 2));
                    let (vn, an) = (self.element(3 * k + 4), self.element(3 * k + 3));
                    let (u2, u3) = (u * u, u * u * u);
                    let h = [
                        2.0 * u3 - 3.0 * u2 + 1.0,
                        (u3 - 2.0 * u2 + u) * gap,
                        -2.0 * u3 + 3.0 * u2,
                        (u3 - u2) * gap,
                    ];
                    std::array::from_fn(|c| {
                        h[0] * vk[c] + h[1] * bk[c] + h[2] * vn[c] + h[3] * an[c]
                    })
                }
            }
        };
        if self.path == Path3::Rotation {
            DQuat::from_array(v).normalize().to_array()
        } else {
            v
        }
    }
}

/// Every node's depth (0 for a root), in one pass: a walk up from each node stops at the first
/// node already known, so a chain of 65,536 nodes costs 65,536 steps, not their square.
fn depths(parent: &[Option<usize>]) -> Vec<usize> {
    let mut depth: Vec<Option<usize>> = vec![None; parent.len()];
    let mut walk = Vec::new();
    for start in 0..parent.len() {
        let mut at = start;
        walk.clear();
        // `parents` refused cycles, so this ends.
        let base = loop {
            if let Some(d) = depth[at] {
                break d;
            }
            walk.push(at);
            match parent[at] {
                Some(p) => at = p,
                None => break usize::MAX,
            }
        };
        // `base` is the depth of the node the walk stopped at; usize::MAX: it went past a root.
        for (d, &n) in (base.wrapping_add(1)..).zip(walk.iter().rev()) {
            depth[n] = Some(d);
        }
    }
    depth.into_iter().map(|d| d.unwrap_or(0)).collect()
}

/// A node's local transform as the animation sees it: TRS (animated or not), or the file's
/// fixed `matrix`.
#[derive(Clone, Copy)]
enum Local {
    Trs(DVec3, DQuat, DVec3),
    Matrix(DMat4),
}

fn dvec3(v: glam::Vec3) -> DVec3 {
    v.as_dvec3()
}

fn dmat4(m: glam::Mat4) -> DMat4 {
    m.as_dmat4()
}

/// Reads the tracks of `animations[ai]` that move `needed` nodes: (node, track) pairs, and
/// notes for what was ignored.
fn read_tracks(
    doc: &Doc,
    ai: usize,
    needed: &[bool],
    notes: &mut Vec<String>,
) -> Result<Vec<(usize, Track)>, CharacterError> {
    use ComponentType::*;
    let root = doc.root;
    let anim = &root.animations[ai];
    let mut tracks = Vec::new();
    let (mut weights, mut outside) = (0usize, Vec::new());
    for (ci, ch) in anim.channels.iter().enumerate() {
        let at = format!("animations[{ai}].channels[{ci}]");
        let node = ch.target.node.value();
        if node >= root.nodes.len() {
            return Err(doc.fail(format!(
                "{at}.target.node is {node}, but the file has {} nodes",
                root.nodes.len()
            )));
        }
        let path = match ch.target.path {
            Checked::Valid(Property::Translation) => Path3::Translation,
            Checked::Valid(Property::Rotation) => Path3::Rotation,
            Checked::Valid(Property::Scale) => Path3::Scale,
            Checked::Valid(Property::MorphTargetWeights) => {
                weights += 1;
                continue;
            }
            Checked::Invalid => {
                return Err(doc.fail(format!("{at}.target.path is not one glTF defines")))
            }
        };
        let si = ch.sampler.value();
        let Some(sampler) = anim.samplers.get(si) else {
            return Err(doc.fail(format!(
                "{at}.sampler is {si}, but animations[{ai}] has {} samplers",
                anim.samplers.len()
            )));
        };
        if !needed[node] {
            outside.push(node);
            continue;
        }
        let sat = format!("animations[{ai}].samplers[{si}]");
        let interpolation = match sampler.interpolation {
            Checked::Valid(i) => i,
            Checked::Invalid => {
                return Err(doc.fail(format!(
                    "{sat}.interpolation is not one glTF defines (LINEAR, STEP or CUBICSPLINE)"
                )))
            }
        };
        let input = format!("{sat}.input");
        let times = doc.components(sampler.input.value(), &input, Type::Scalar, &[F32], to_f32)?;
        if times.is_empty() {
            return Err(doc.fail(format!(
                "{input}: accessors[{}] has no keys",
                sampler.input.value()
            )));
        }
        for (k, &t) in times.iter().enumerate() {
            if !t.is_finite() || t < 0.0 {
                return Err(doc.fail(format!(
                    "{input}: key {k} is at {t} s; key times are finite and at least 0"
                )));
            }
            if k > 0 && t < times[k - 1] {
                return Err(doc.fail(format!(
                    "{input}: key {k} at {t} s comes before key {} at {} s; key times must \
                     increase",
                    k - 1,
                    times[k - 1]
                )));
            }
        }
        let (ty, allowed): (Type, &[ComponentType]) = match path {
            // Rotations may be normalized integers (the specification allows them).
            Path3::Rotation => (Type::Vec4, &[F32, I8, U8, I16, U16]),
            _ => (Type::Vec3, &[F32]),
        };
        let output = format!("{sat}.output ({})", path.name());
        let values = doc.components(sampler.output.value(), &output, ty, allowed, |c, _, b| {
            to_f32(c, true, b)
        })?;
        let width = if path == Path3::Rotation { 4 } else { 3 };
        let elements = values.len() / width;
        let cubic = interpolation == Interpolation::CubicSpline;
        let want = times.len() * if cubic { 3 } else { 1 };
        if elements != want {
            let how = if cubic {
                "CUBICSPLINE wants three per key (in-tangent, value, out-tangent)"
            } else {
                "one per key"
            };
            return Err(doc.fail(format!(
                "{output} has {elements} elements for {} keys; {how}",
                times.len()
            )));
        }
        if let Some(e) = values.iter().position(|v| !v.is_finite()) {
            return Err(doc.fail(format!("{output}: element {} is not finite", e / width)));
        }
        let track = Track {
            path,
            interpolation,
            times,
            values,
        };
        if path == Path3::Rotation {
            for k in 0..track.times.len() {
                let q = track.value(k);
                if q.iter().map(|x| x * x).sum::<f64>() < 1e-12 {
                    return Err(doc.fail(format!(
                        "{output}: the rotation of key {k} has length 0: not a rotation"
                    )));
                }
            }
        }
        tracks.push((node, track));
    }
    let label = animation_label(doc, ai);
    if weights > 0 {
        notes.push(format!(
            "{}: {label}: {weights} morph-target weights channel{} ignored",
            doc.file,
            if weights == 1 { "" } else { "s" }
        ));
    }
    if !outside.is_empty() {
        outside.sort_unstable();
        outside.dedup();
        let names: Vec<String> = outside
            .iter()
            .take(5)
            .map(|&n| node_label(root, n))
            .collect();
        notes.push(format!(
            "{}: {label}: channels on nodes outside the skin and above none of its joints \
             ignored: {}{}",
            doc.file,
            names.join(", "),
            if outside.len() > 5 { ", ..." } else { "" }
        ));
    }
    Ok(tracks)
}

/// The frames: (frame time, frame count, whether the keys' own grid). `t_max` is the last key
/// time of all; `times` every track's keys.
fn frame_plan(tracks: &[(usize, Track)], t_max: f64, posed: usize) -> (f64, f64, bool) {
    if t_max <= 0.0 {
        return (1.0 / RESAMPLE_FPS, 1.0, true);
    }
    // Every key time (and 0, frame 0's), sorted; times closer than a microsecond are one.
    let mut all: Vec<f64> = std::iter::once(0.0)
        .chain(
            tracks
                .iter()
                .flat_map(|(_, t)| t.times.iter().map(|&x| x as f64)),
        )
        .collect();
    all.sort_by(f64::total_cmp);
    all.dedup_by(|a, b| (*a - *b).abs() < 1e-6);
    let gap = all
        .windows(2)
        .map(|w| w[1] - w[0])
        .fold(f64::INFINITY, f64::min);
    // The grid of the smallest gap, or a finer one it divides into (two channels keyed at 24
    // fps, one a fifth of a frame after the other, lie on one grid of 120 fps).
    for k in 1..=8 {
        let step = gap / k as f64;
        if !(step.is_finite() && step >= 1.0 / MAX_GRID_FPS) {
            break;
        }
        let n = (t_max / step).round().max(1.0);
        let dt = t_max / n;
        let on_grid = all.iter().all(|&t| {
            let f = t / dt;
            (f - f.round()).abs() <= 0.01
        });
        if on_grid {
            return (dt, n + 1.0, true);
        }
    }
    // Off every grid: as fine as the budget allows, from RESAMPLE_FPS_FINE down.
    let mut fps = RESAMPLE_FPS_FINE;
    while fps > RESAMPLE_FPS && (t_max * fps + 1.0) * posed.max(1) as f64 > MAX_JOINT_POSES as f64 {
        fps /= 2.0;
    }
    let n = (t_max * fps.max(RESAMPLE_FPS) - 1e-9).ceil().max(1.0);
    (t_max / n, n + 1.0, false)
}

/// The rotation of `m` (orthonormal up to rounding, or scaled): the orthogonal factor of its
/// polar decomposition, by Newton's iteration `R ← (R + R⁻ᵀ)/2`, and the largest factor by
/// which `m` stretches or shrinks an axis (1 for a rotation).
fn rotation_of(m: DMat3) -> (DQuat, f64) {
    let g = m.transpose() * m;
    let off = (g - DMat3::IDENTITY)
        .to_cols_array()
        .iter()
        .fold(0.0f64, |a, x| a.max(x.abs()));
    let mut r = m;
    let mut factor = 1.0;
    if off > 1e-5 {
        // Scaled (or sheared): the axes' stretch factors, as the column lengths of M show.
        for c in 0..3 {
            let len = m.col(c).length();
            let f = if len >= 1.0 {
                len
            } else {
                1.0 / len.max(1e-300)
            };
            if f > factor {
                factor = f;
            }
        }
        if m.determinant().abs() > 1e-300 {
            for _ in 0..30 {
                r = (r + r.inverse().transpose()) * 0.5;
            }
        }
    }
    (DQuat::from_mat3(&r).normalize(), factor)
}

/// The animation `index` (`None`: the node pose) sampled into a clip on `character`'s skeleton.
fn sample(
    doc: &Doc,
    index: Option<usize>,
    character: &mut Character,
    skin: &Skin,
) -> Result<(Clip, Option<String>), CharacterError> {
    let root = doc.root;
    let nodes = root.nodes.len();
    // The nodes whose transforms reach a joint: the joints and their ancestors.
    let mut needed = vec![false; nodes];
    for &n in &skin.joint_nodes {
        let mut at = Some(n);
        while let Some(k) = at {
            if needed[k] {
                break;
            }
            needed[k] = true;
            at = skin.parent[k];
        }
    }
    // Parents first: by depth.
    let depth = depths(&skin.parent);
    let mut order: Vec<(usize, usize)> = (0..nodes)
        .filter(|&k| needed[k])
        .map(|k| (depth[k], k))
        .collect();
    order.sort_unstable();
    let order: Vec<usize> = order.into_iter().map(|(_, k)| k).collect();

    let mut notes = Vec::new();
    let tracks = match index {
        Some(ai) => read_tracks(doc, ai, &needed, &mut notes)?,
        None => Vec::new(),
    };
    // Each needed node's tracks (translation, rotation, scale; the last channel wins).
    let mut of_node: Vec<[Option<usize>; 3]> = vec![[None; 3]; nodes];
    for (i, (n, t)) in tracks.iter().enumerate() {
        let slot = match t.path {
            Path3::Translation => 0,
            Path3::Rotation => 1,
            Path3::Scale => 2,
        };
        of_node[*n][slot] = Some(i);
    }
    // The base local transforms (checked finite as the character's loader checks them).
    let mut base: Vec<Local> = vec![Local::Matrix(DMat4::IDENTITY); nodes];
    for &k in &order {
        let node = &root.nodes[k];
        let m = super::local_transform(node, k).map_err(|e| doc.fail(e))?;
        base[k] = match node.matrix {
            // A node with a matrix "will not be the target of an animation" (the
            // specification); one that is anyway is split into TRS.
            Some(_) if of_node[k] == [None; 3] => Local::Matrix(dmat4(m)),
            Some(_) => {
                let (s, r, t) = m.to_scale_rotation_translation();
                Local::Trs(dvec3(t), r.as_dquat(), dvec3(s))
            }
            // TRS read as written (checked above), not back from the matrix.
            None => {
                let t = node.translation.unwrap_or([0.0; 3]);
                let s = node.scale.unwrap_or([1.0; 3]);
                let r = node.rotation.as_ref().map_or([0.0, 0.0, 0.0, 1.0], |q| q.0);
                Local::Trs(
                    dvec3(glam::Vec3::from_array(t)),
                    glam::Quat::from_array(r).as_dquat().normalize(),
                    dvec3(glam::Vec3::from_array(s)),
                )
            }
        };
    }

    let skeleton = &character.skeleton;
    let joints = skeleton.len();
    let t_max = tracks
        .iter()
        .map(|(_, t)| t.times[t.times.len() - 1] as f64)
        .fold(0.0f64, f64::max);
    // The work per frame is one pose of every node that moves the skeleton (the joints and
    // their ancestors): that is what the budget counts.
    let posed = order.len().max(joints);
    let (dt, frames_f, on_grid) = frame_plan(&tracks, t_max, posed);
    let label = index.map(|i| animation_label(doc, i));
    if frames_f * posed as f64 > MAX_JOINT_POSES as f64 {
        // Name the sampler whose last key is the latest.
        let ai = index.unwrap_or(0);
        let which = tracks
            .iter()
            .position(|(_, t)| t.times[t.times.len() - 1] as f64 == t_max)
            .and_then(|i| sampler_of_track(doc, ai, &needed, i))
            .map_or(format!("animations[{ai}]"), |s| {
                format!("animations[{ai}].samplers[{s}].input")
            });
        return Err(doc.fail(format!(
            "{which}: the last key at {t_max} s makes {frames_f:.0} frames at {:.4} fps of {posed} \
             nodes; vkskin samples at most {MAX_JOINT_POSES} joint poses (frames × the joints \
             and the nodes above them) from one animation",
            1.0 / dt
        )));
    }
    let frames = frames_f as usize;

    let a_inv = dmat4(skin.a).inverse();
    let ibm: Vec<DMat4> = skin.ibm.iter().map(|m| dmat4(*m)).collect();
    let mut world = vec![DMat4::IDENTITY; nodes];
    // One frame: every joint's (world position, world rotation), and the largest scale factor
    // of each joint's skinning matrix.
    let mut pose = |t: f64, out: &mut Vec<(DVec3, DQuat)>, scale: &mut [f64]| {
        for &k in &order {
            let local = match base[k] {
                Local::Matrix(m) => m,
                Local::Trs(mut tr, mut r, mut s) => {
                    let [ti, ri, si] = of_node[k];
                    if let Some(i) = ti {
                        let v = tracks[i].1.at(t);
                        tr = DVec3::new(v[0], v[1], v[2]);
                    }
                    if let Some(i) = ri {
                        r = DQuat::from_array(tracks[i].1.at(t));
                    }
                    if let Some(i) = si {
                        let v = tracks[i].1.at(t);
                        s = DVec3::new(v[0], v[1], v[2]);
                    }
                    DMat4::from_scale_rotation_translation(s, r, tr)
                }
            };
            world[k] = match skin.parent[k] {
                Some(p) => world[p] * local,
                None => local,
            };
        }
        out.clear();
        for (j, &n) in skin.joint_nodes.iter().enumerate() {
            let s = world[n] * ibm[j] * a_inv;
            let (q, f) = rotation_of(DMat3::from_mat4(s));
            scale[j] = scale[j].max(f);
            out.push((world[n].w_axis.truncate(), q));
        }
    };
    // The local transform of joint `j` in a pose.
    let local = |p: &[(DVec3, DQuat)], j: usize| -> (DVec3, DQuat) {
        let (pos, q) = p[j];
        match skeleton.joints[j].parent {
            None => (pos, q),
            Some(par) => {
                let (pp, pq) = p[par];
                let inv = pq.conjugate();
                (inv * (pos - pp), (inv * q).normalize())
            }
        }
    };

    // Pass 1: which joints are translated (their local translation departs from the OFFSET
    // by more than rounding: a millionth of the figure's size), and the scale seen.
    let rest = skeleton.rest_positions();
    let size = rest
        .iter()
        .fold(0.0f64, |a, p| a.max(p.as_dvec3().abs().max_element()))
        .max({
            let (lo, hi) = crate::mesh::obj::bounds(&rest);
            (hi - lo).max_element() as f64
        });
    let tolerance = 1e-6 * size.max(f64::MIN_POSITIVE);
    let mut translated = vec![false; joints];
    let mut scale = vec![1.0f64; joints];
    let mut p = Vec::with_capacity(joints);
    for f in 0..frames {
        pose(f as f64 * dt, &mut p, &mut scale);
        for (j, joint) in skeleton.joints.iter().enumerate() {
            if joint.parent.is_some() && !translated[j] {
                let (t, _) = local(&p, j);
                if (t - dvec3(joint.offset)).abs().max_element() > tolerance {
                    translated[j] = true;
                }
            }
        }
    }
    // The clip's skeleton: the character's, with position channels where translated.
    let mut clip_skeleton: Skeleton = skeleton.clone();
    let mut start = 0;
    for (j, joint) in clip_skeleton.joints.iter_mut().enumerate() {
        if translated[j] {
            use Channel::*;
            joint.channels = vec![
                Xposition, Yposition, Zposition, Zrotation, Yrotation, Xrotation,
            ];
        }
        joint.channel_start = start;
        start += joint.channels.len();
    }
    let channels = start;
    // Pass 2: the channel values.
    let mut values = Vec::with_capacity(frames * channels);
    for f in 0..frames {
        pose(f as f64 * dt, &mut p, &mut scale);
        for (j, joint) in clip_skeleton.joints.iter().enumerate() {
            let (t, q) = local(&p, j);
            let (z, y, x) = q.to_euler(EulerRot::ZYX);
            let mut angles = [z, y, x].into_iter();
            for c in &joint.channels {
                values.push(match c {
                    Channel::Xposition => t.x as f32,
                    Channel::Yposition => t.y as f32,
                    Channel::Zposition => t.z as f32,
                    _ => angles.next().unwrap_or(0.0).to_degrees() as f32,
                });
            }
            // Finite keys can still overflow, in the products or as `f32` (a translation of
            // 3e38 under a scale of 10): one line, not infinite channels.
            if !values[values.len() - joint.channels.len()..]
                .iter()
                .all(|v| v.is_finite())
            {
                return Err(doc.fail(format!(
                    "{}: joint \"{}\" is not finite at frame {f} ({} s): the animation's \
                     values overflow 32-bit floats",
                    label.as_deref().unwrap_or("the node pose"),
                    shown(&joint.name),
                    short_seconds(f as f64 * dt)
                )));
            }
        }
    }

    // The scale warning: one, for the joint scaled most.
    // The first joint (parents first) of the largest factor: a scaled joint's children
    // inherit its scale, and the one to name is the one the animation scales.
    let largest = scale.iter().copied().fold(1.0f64, f64::max);
    if let Some((j, &f)) = scale
        .iter()
        .enumerate()
        .find(|(_, &f)| f >= largest * (1.0 - 1e-9))
        .filter(|(_, &f)| f > 1.0 + 1e-4)
    {
        character.warnings.push(format!(
            "{}: {} scales joint \"{}\" (by a factor of up to {}); vkskin plays rotations \
             and positions only: the joints keep the file's places, the mesh around them its \
             size",
            doc.file,
            label.as_deref().unwrap_or("the node pose"),
            shown(&skeleton.joints[j].name),
            // Compact: a scale of 0 makes a factor of 1e300, not 300 digits.
            crate::input::compact(f)
        ));
    }
    let count = translated.iter().filter(|&&t| t).count();
    notes.push(match &label {
        Some(l) => format!(
            "{}: {l}: {frames} frames at {:.4} fps ({}), {} s; {count} joint{} translated",
            doc.file,
            1.0 / dt,
            if on_grid {
                "the keys' own frames"
            } else {
                "keys off one grid: resampled"
            },
            short_seconds(t_max),
            if count == 1 { "" } else { "s" }
        ),
        None => format!(
            "{}: no animation: the file's node pose as a one-frame clip",
            doc.file
        ),
    });
    character.notes.extend(notes);
    let bvh = Bvh {
        skeleton: clip_skeleton,
        motion: Motion {
            frame_time: dt,
            frame_count: frames,
            channels,
            values,
        },
        declared_frames: frames as u64,
        warnings: Vec::new(),
    };
    Ok((Clip::new(bvh, TranslationMode::Replace), label))
}

/// The sampler index of the `i`-th track [`read_tracks`] kept (the channels it skipped are
/// skipped the same way here).
fn sampler_of_track(doc: &Doc, ai: usize, needed: &[bool], i: usize) -> Option<usize> {
    let anim = &doc.root.animations[ai];
    anim.channels
        .iter()
        .filter(|ch| {
            !matches!(ch.target.path, Checked::Valid(Property::MorphTargetWeights))
                && needed.get(ch.target.node.value()) == Some(&true)
        })
        .nth(i)
        .map(|ch| ch.sampler.value())
}

/// Seconds with at most four decimals, trailing zeros dropped (`4.3583`, `1`).
fn short_seconds(s: f64) -> String {
    let t = format!("{s:.4}");
    t.trim_end_matches('0').trim_end_matches('.').to_string()
}
