//! Characters made in the tests, and the retargeting measures (shared by
//! `tests/retarget_apose.rs`, `tests/cli_retarget.rs` and, later, `tests/retarget_pairs.rs`,
//! whose measuring code this is, moved here).
//!
//! - [`apose_walk`]: the built-in walk's skeleton in an A-pose (each arm chain turned 57° down
//!   about its shoulder), with other proportions and other joint names ([`Naming`]): the kind
//!   of character the T-pose walk must retarget onto.
//! - [`apose_character`]: a mannequin around it, with smooth weights, as a `Character`.
//! - [`skinned_glb`]: any such character written as a skinned binary glTF (through
//!   `tests/common/gltf.rs`'s builder), so that the command line can be tested on it.
//! - [`measure`] / [`Measures::check`]: a clip retargeted onto a skeleton, judged from the two
//!   clips' joint positions only (the written BVH read back), never from the retargeter's own
//!   numbers.

use glam::{DMat3, DVec3, Mat4, Quat, Vec3};
use serde_json::json;
use vkskin::anim::{bvh, Clip, Skeleton, TranslationMode};
use vkskin::character::{BindJoint, Character};
use vkskin::mesh::VertexWeights;

use super::gltf::{Gltf, FLOAT, UNSIGNED_INT, UNSIGNED_SHORT};

/// The bones measured, as (from, to) joint names, in the order: left upper arm, left forearm,
/// right upper arm, right forearm, left thigh, left shin, right thigh, right shin, hips → head.
pub type Bones = [(&'static str, &'static str); 9];

/// The walk's (and CMU's) names.
pub const CMU: Bones = [
    ("LeftArm", "LeftForeArm"),
    ("LeftForeArm", "LeftHand"),
    ("RightArm", "RightForeArm"),
    ("RightForeArm", "RightHand"),
    ("LeftUpLeg", "LeftLeg"),
    ("LeftLeg", "LeftFoot"),
    ("RightUpLeg", "RightLeg"),
    ("RightLeg", "RightFoot"),
    ("Hips", "Head"),
];

/// How [`apose_walk`] names its joints.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Naming {
    /// The walk's own names (`LeftArm`).
    Walk,
    /// Mixamo's (`mixamorig:LeftArm`, `mixamorig:Spine1`, `mixamorig:LeftToeBase`).
    Mixamo,
    /// Blender Rigify's (`upper_arm.L`, `spine.003`, `thigh.L`).
    Rigify,
}

/// The walk's joint names and their Mixamo and Rigify equivalents.
const NAMES: [(&str, &str, &str); 21] = [
    ("Hips", "mixamorig:Hips", "spine"),
    ("Spine", "mixamorig:Spine", "spine.001"),
    ("Chest", "mixamorig:Spine1", "spine.003"),
    ("Neck", "mixamorig:Neck", "spine.004"),
    ("Head", "mixamorig:Head", "spine.006"),
    ("LeftShoulder", "mixamorig:LeftShoulder", "shoulder.L"),
    ("LeftArm", "mixamorig:LeftArm", "upper_arm.L"),
    ("LeftForeArm", "mixamorig:LeftForeArm", "forearm.L"),
    ("LeftHand", "mixamorig:LeftHand", "hand.L"),
    ("RightShoulder", "mixamorig:RightShoulder", "shoulder.R"),
    ("RightArm", "mixamorig:RightArm", "upper_arm.R"),
    ("RightForeArm", "mixamorig:RightForeArm", "forearm.R"),
    ("RightHand", "mixamorig:RightHand", "hand.R"),
    ("LeftUpLeg", "mixamorig:LeftUpLeg", "thigh.L"),
    ("LeftLeg", "mixamorig:LeftLeg", "shin.L"),
    ("LeftFoot", "mixamorig:LeftFoot", "foot.L"),
    ("LeftToe", "mixamorig:LeftToeBase", "toe.L"),
    ("RightUpLeg", "mixamorig:RightUpLeg", "thigh.R"),
    ("RightLeg", "mixamorig:RightLeg", "shin.R"),
    ("RightFoot", "mixamorig:RightFoot", "foot.R"),
    ("RightToe", "mixamorig:RightToeBase", "toe.R"),
];

/// `walk_name` (one of the walk's joints) as `naming` names it.
pub fn renamed(walk_name: &str, naming: Naming) -> &'static str {
    let row = NAMES
        .iter()
        .find(|r| r.0 == walk_name)
        .unwrap_or_else(|| panic!("no walk joint {walk_name}"));
    match naming {
        Naming::Walk => row.0,
        Naming::Mixamo => row.1,
        Naming::Rigify => row.2,
    }
}

/// [`CMU`] as `naming` names the bones.
pub fn bones(naming: Naming) -> Bones {
    CMU.map(|(a, b)| (renamed(a, naming), renamed(b, naming)))
}

/// The built-in walk (one cycle) and its text.
pub fn walk() -> (String, Clip) {
    let text = vkskin::anim::demo::walk_bvh(1);
    let clip = Clip::new(
        bvh::parse(text.as_bytes(), "walk.bvh").expect("the walk parses"),
        TranslationMode::Auto,
    );
    (text, clip)
}

/// How [`apose_walk`] changes the walk's skeleton.
#[derive(Clone, Copy, Debug)]
pub struct APose {
    /// Degrees each arm chain (the upper arm and everything below it) is turned down about its
    /// shoulder (the upper arm's joint), in the figure's left-up plane.
    pub arms_down: f32,
    /// Bone lengths below the hips' legs (thigh, shin, foot) times this; the hips are raised by
    /// the legs' extra length, so that the feet stay on the ground.
    pub legs: f32,
    /// Upper arm, forearm and hand lengths times this.
    pub arms: f32,
    pub naming: Naming,
}

impl Default for APose {
    /// The case: arms 57° down, legs 20 % longer, arms 10 % shorter, Mixamo names.
    fn default() -> Self {
        APose {
            arms_down: 57.0,
            legs: 1.2,
            arms: 0.9,
            naming: Naming::Mixamo,
        }
    }
}

/// The joints of a walk joint's arm chain: `Some(+1)` for the left arm (at +X: the figure faces
/// +Z, Y up), `Some(-1)` for the right, `None` for the rest. The upper arm joint itself is not
/// in it: its offset (from the clavicle) does not turn; everything below it does.
fn arm_side(skeleton: &Skeleton, j: usize) -> Option<f32> {
    let mut k = skeleton.joints[j].parent;
    while let Some(p) = k {
        match skeleton.joints[p].name.as_str() {
            "LeftArm" => return Some(1.0),
            "RightArm" => return Some(-1.0),
            _ => k = skeleton.joints[p].parent,
        }
    }
    None
}

fn in_leg(skeleton: &Skeleton, j: usize) -> bool {
    let mut k = skeleton.joints[j].parent;
    while let Some(p) = k {
        if matches!(skeleton.joints[p].name.as_str(), "LeftUpLeg" | "RightUpLeg") {
            return true;
        }
        k = skeleton.joints[p].parent;
    }
    false
}

/// The walk's skeleton changed as `pose` says, as bind joints (parents first, the walk's
/// order) and End Site tips (joint index, world position): the input of
/// `vkskin::character::bvh_skeleton`, and of [`skinned_glb`].
pub fn apose_joints(pose: &APose) -> (Vec<BindJoint>, Vec<(usize, Vec3)>) {
    let (_, clip) = walk();
    let s = &clip.skeleton;
    let leg_extra = {
        // The walk's leg: thigh + shin + the foot's drop, all along -Y.
        let up = s.find("LeftUpLeg").expect("LeftUpLeg");
        let rest = s.rest_positions();
        let foot = s.find("LeftFoot").expect("LeftFoot");
        (rest[up].y - rest[foot].y) * (pose.legs - 1.0)
    };
    // A joint's new offset from its parent: the old one, scaled as its limb is, and turned
    // down with its arm.
    let changed = |j: usize, offset: Vec3| -> Vec3 {
        if let Some(side) = arm_side(s, j) {
            // Left arm along +X turned down to -Y: a turn of -angle about +Z; the right arm
            // (along -X) by +angle.
            let turn = Quat::from_rotation_z(-side * pose.arms_down.to_radians());
            turn * (offset * pose.arms)
        } else if in_leg(s, j) {
            offset * pose.legs
        } else {
            offset
        }
    };
    let mut joints: Vec<BindJoint> = Vec::with_capacity(s.len());
    for (j, joint) in s.joints.iter().enumerate() {
        let position = match joint.parent {
            None => joint.offset + Vec3::Y * leg_extra,
            Some(p) => joints[p].position + changed(j, joint.offset),
        };
        joints.push(BindJoint {
            name: renamed(&joint.name, pose.naming).to_string(),
            parent: joint.parent,
            position,
        });
    }
    // An End Site turns and scales with its joint's limb, as a child joint would.
    let tips = s
        .end_sites
        .iter()
        .map(|e| {
            let offset = if let Some(side) =
                arm_side(s, e.parent).or_else(|| match s.joints[e.parent].name.as_str() {
                    "LeftArm" => Some(1.0),
                    "RightArm" => Some(-1.0),
                    _ => None,
                }) {
                Quat::from_rotation_z(-side * pose.arms_down.to_radians()) * (e.offset * pose.arms)
            } else if in_leg(s, e.parent) {
                e.offset * pose.legs
            } else {
                e.offset
            };
            (e.parent, joints[e.parent].position + offset)
        })
        .collect();
    (joints, tips)
}

/// [`apose_joints`] as a BVH-form skeleton (`vkskin::character::bvh_skeleton`).
pub fn apose_walk(pose: &APose) -> Skeleton {
    let (joints, tips) = apose_joints(pose);
    vkskin::character::bvh_skeleton(&joints, &tips)
}

/// A mannequin around `skeleton` (about `triangles` triangles, smooth weights) as a
/// `Character` named `name`.
pub fn mannequin_character(skeleton: &Skeleton, name: &str, triangles: usize) -> Character {
    let (mesh, weights) =
        vkskin::mesh::mannequin::build_weighted(skeleton, Mat4::IDENTITY, triangles);
    Character {
        name: name.to_string(),
        skeleton: skeleton.clone(),
        mesh,
        weights,
        eight: None,
        warnings: Vec::new(),
        notes: Vec::new(),
    }
}

/// The A-pose walk skeleton of `pose` with a mannequin on it.
pub fn apose_character(pose: &APose, triangles: usize) -> Character {
    mannequin_character(&apose_walk(pose), "apose.glb", triangles)
}

/// A skinned binary glTF of `joints` (parents first, bind positions in world space),
/// `positions`, `triangles` and per-vertex `weights` (indices into `joints`), all multiplied by
/// `scale` (glTF is in metres: a character in centimetres is written with `scale` 0.01).
///
/// The nodes: 0 the skinned mesh `Body`, 1.. the joints in order, each with `translation` its
/// offset from its parent (the root's, its position) and no rotation; the skin's inverse bind
/// matrices are the inverses of the bind translations, so the file's node pose is its bind
/// pose, as exporters write it.
pub fn skinned_glb(
    joints: &[BindJoint],
    positions: &[Vec3],
    triangles: &[[u32; 3]],
    weights: &[VertexWeights],
    scale: f32,
) -> Vec<u8> {
    assert_eq!(positions.len(), weights.len(), "one weight set a vertex");
    let mut g = Gltf::new();
    let pos: Vec<[f32; 3]> = positions.iter().map(|p| (*p * scale).to_array()).collect();
    let p = g.positions(&pos);
    let mut j = Vec::with_capacity(4 * weights.len());
    let mut w = Vec::with_capacity(4 * weights.len());
    for vw in weights {
        j.extend_from_slice(&vw.joints);
        w.extend_from_slice(&vw.weights);
    }
    let ja = g.uints(&j, UNSIGNED_SHORT, "VEC4");
    let wa = g.weights(&w, FLOAT);
    let flat: Vec<u32> = triangles.iter().flatten().copied().collect();
    let ia = g.uints(&flat, UNSIGNED_INT, "SCALAR");
    g.json["meshes"] = json!([{"name": "body", "primitives": [
        {"attributes": {"POSITION": p, "JOINTS_0": ja, "WEIGHTS_0": wa}, "indices": ia}]}]);
    g.node(json!({"name": "Body", "mesh": 0, "skin": 0}));
    let mut children: Vec<Vec<usize>> = vec![Vec::new(); joints.len()];
    for (i, b) in joints.iter().enumerate() {
        if let Some(parent) = b.parent {
            assert!(parent < i, "joints parents first");
            children[parent].push(i + 1);
        }
    }
    let mut ibms = Vec::with_capacity(16 * joints.len());
    let mut roots = vec![0];
    for (i, b) in joints.iter().enumerate() {
        let offset = match b.parent {
            Some(parent) => b.position - joints[parent].position,
            None => {
                roots.push(i + 1);
                b.position
            }
        } * scale;
        let mut node = json!({"name": b.name, "translation": offset.to_array()});
        if !children[i].is_empty() {
            node["children"] = json!(children[i]);
        }
        g.node(node);
        ibms.extend_from_slice(&Mat4::from_translation(-b.position * scale).to_cols_array());
    }
    let ibm = g.f32s(&ibms, "MAT4");
    g.json["skins"] = json!([{"name": "Armature", "joints": (1..=joints.len()).collect::<Vec<_>>(),
        "inverseBindMatrices": ibm}]);
    g.json["scenes"][0]["nodes"] = json!(roots);
    g.glb()
}

/// `character` as a skinned binary glTF ([`skinned_glb`]).
pub fn character_glb(character: &Character, scale: f32) -> Vec<u8> {
    let rest = character.skeleton.rest_positions();
    let joints: Vec<BindJoint> = character
        .skeleton
        .joints
        .iter()
        .zip(&rest)
        .map(|(j, &p)| BindJoint {
            name: j.name.clone(),
            parent: j.parent,
            position: p,
        })
        .collect();
    skinned_glb(
        &joints,
        &character.mesh.positions,
        &character.mesh.triangles,
        &character.weights,
        scale,
    )
}

// ---- The measures ------------------------------------------------------------------------

/// Every frame's joint positions of a BVH text, as any reader would place them.
pub fn positions(text: &str, file: &str) -> (Skeleton, Vec<Vec<Vec3>>) {
    let clip = Clip::new(
        bvh::parse(text.as_bytes(), file).expect("parse"),
        TranslationMode::Auto,
    );
    clip_positions(&clip)
}

/// Every frame's joint positions of a clip.
pub fn clip_positions(clip: &Clip) -> (Skeleton, Vec<Vec<Vec3>>) {
    let mut world: Vec<Mat4> = Vec::new();
    let frames = (0..clip.frame_count())
        .map(|f| {
            clip.world_at_frame(f, &mut world);
            world.iter().map(|m| m.w_axis.truncate()).collect()
        })
        .collect();
    (clip.skeleton.clone(), frames)
}

pub fn find(skeleton: &Skeleton, name: &str) -> usize {
    skeleton
        .find(name)
        .unwrap_or_else(|| panic!("no joint {name}"))
}

/// The rotation R minimising Σ |R·a − b|² over the pairs (Kabsch, by the polar decomposition
/// of the correlation matrix, computed by iteration: no SVD dependency).
pub fn fit_rotation(pairs: &[(DVec3, DVec3)]) -> DMat3 {
    let mut m = DMat3::ZERO;
    for (a, b) in pairs {
        m += DMat3::from_cols(*b * a.x, *b * a.y, *b * a.z);
    }
    // Polar decomposition: R = M (MᵀM)^(-1/2), by Newton's iteration R ← (R + R⁻ᵀ)/2.
    let mut r = m;
    for _ in 0..100 {
        let inv_t = r.inverse().transpose();
        r = (r + inv_t) * 0.5;
    }
    r
}

pub fn percentile(sorted: &[f64], p: f64) -> f64 {
    let k = ((sorted.len() - 1) as f64 * p).round() as usize;
    sorted[k]
}

/// What [`measure`] found.
#[derive(Clone, Debug)]
pub struct Measures {
    pub name: String,
    /// Direction errors after the fitted global rotation, degrees.
    pub median: f64,
    pub p95: f64,
    pub max: f64,
    /// The largest relative change of a bone's length over the clip.
    pub worst_length: f64,
    pub worst_length_bone: String,
    /// The hips' path's fitted scale, and the legs' ratio (target / source).
    pub path_scale: Option<f64>,
    pub legs_ratio: f64,
    /// The hips' path's largest distance from the scaled source path, and the target's height.
    pub path_off: f64,
    pub height: f64,
    /// The lowest foot or toe joint over the clip, and in the target's rest pose (along +Y).
    pub lowest_foot: f64,
    pub rest_foot: f64,
}

impl Measures {
    /// The limits: directions median ≤ 1°, p95 ≤ 3°, max ≤ 10°; lengths constant to
    /// 1e-4; the hips' path scaled within 15 % of the legs' ratio and off by ≤ 5 % of the
    /// height.
    pub fn check(&self) {
        let n = &self.name;
        assert!(
            self.median <= 1.0 && self.p95 <= 3.0 && self.max <= 10.0,
            "{n}: directions median {}°, p95 {}°, max {}°",
            self.median,
            self.p95,
            self.max
        );
        assert!(
            self.worst_length <= 1e-4,
            "{n}: bone {} changes length by {} of itself",
            self.worst_length_bone,
            self.worst_length
        );
        if let Some(k) = self.path_scale {
            assert!(
                (k / self.legs_ratio - 1.0).abs() <= 0.15,
                "{n}: the hips' path is scaled {k}, the legs' ratio is {}",
                self.legs_ratio
            );
            assert!(
                self.path_off <= 0.05 * self.height,
                "{n}: the hips' path is off by {} (height {})",
                self.path_off,
                self.height
            );
        }
    }
}

/// The source clip (its BVH text) against the retargeted one (its BVH text, as written), bone
/// directions, lengths, the hips' path and the feet. `target` is the skeleton retargeted onto,
/// for its rest pose (the written BVH's root OFFSET is not its rest place: the root's position
/// channels replace it); `feet` are its foot and toe joints (for the ground).
pub fn measure(
    source_text: &str,
    source_bones: &Bones,
    target: &Skeleton,
    target_text: &str,
    target_bones: &Bones,
    feet: &[&str],
    name: &str,
) -> Measures {
    let (ss, sp) = positions(source_text, "source.bvh");
    let (ts, tp) = positions(target_text, "retargeted.bvh");
    assert_eq!(sp.len(), tp.len(), "{name}: same frames");

    let dirs = |s: &Skeleton, p: &[Vec3], bones: &Bones| -> Vec<DVec3> {
        bones
            .iter()
            .map(|(a, b)| (p[find(s, b)] - p[find(s, a)]).as_dvec3().normalize())
            .collect()
    };
    let mut pairs = Vec::new();
    for f in 0..sp.len() {
        let (a, b) = (
            dirs(&ss, &sp[f], source_bones),
            dirs(&ts, &tp[f], target_bones),
        );
        pairs.extend(a.into_iter().zip(b));
    }
    let r = fit_rotation(&pairs);
    let angle = |(a, b): &(DVec3, DVec3)| (r * *a).dot(*b).clamp(-1.0, 1.0).acos().to_degrees();
    for (k, bone) in target_bones.iter().enumerate() {
        let mut e: Vec<f64> = pairs.iter().skip(k).step_by(9).map(angle).collect();
        e.sort_by(f64::total_cmp);
        eprintln!(
            "  {name} {bone:?}: median {:.3}° max {:.3}°",
            percentile(&e, 0.5),
            e[e.len() - 1]
        );
    }
    let mut errors: Vec<f64> = pairs.iter().map(angle).collect();
    errors.sort_by(f64::total_cmp);

    // Bone lengths: every joint's distance to its parent, over the frames.
    let (mut worst_length, mut worst_length_bone) = (0.0f64, String::new());
    for j in 0..ts.len() {
        let Some(p) = ts.joints[j].parent else {
            continue;
        };
        let rest = tp[0][j].distance(tp[0][p]) as f64;
        if rest < 1e-6 {
            continue;
        }
        for frame in &tp {
            let change = (frame[j].distance(frame[p]) as f64 - rest).abs() / rest;
            if change > worst_length {
                worst_length = change;
                worst_length_bone = ts.joints[j].name.clone();
            }
        }
    }

    // The hips' path: target − its start = k · R · (source − its start), k fitted.
    let (sh, th) = (find(&ss, source_bones[8].0), find(&ts, target_bones[8].0));
    let (s0, t0) = (sp[0][sh].as_dvec3(), tp[0][th].as_dvec3());
    let (mut num, mut den) = (0.0, 0.0);
    for f in 0..sp.len() {
        let a = r * (sp[f][sh].as_dvec3() - s0);
        let b = tp[f][th].as_dvec3() - t0;
        num += a.dot(b);
        den += a.dot(a);
    }
    let leg = |s: &Skeleton, p: &[Vec3], bones: &Bones| -> f64 {
        [4, 5, 6, 7]
            .iter()
            .map(|&k| {
                let (a, b) = bones[k];
                p[find(s, a)].distance(p[find(s, b)]) as f64
            })
            .sum::<f64>()
            / 2.0
    };
    let legs_ratio = leg(&ts, &tp[0], target_bones) / leg(&ss, &sp[0], source_bones);
    let target_rest = target.rest_positions();
    assert_eq!(target_rest.len(), ts.len(), "{name}: the target's joints");
    let height = {
        let (lo, hi) = target_rest
            .iter()
            .fold((Vec3::MAX, Vec3::MIN), |(lo, hi), &p| {
                (lo.min(p), hi.max(p))
            });
        (hi - lo).max_element() as f64
    };
    let path_scale = (den > 1e-12).then(|| num / den);
    let path_off = path_scale.map_or(0.0, |k| {
        (0..sp.len())
            .map(|f| {
                let a = r * (sp[f][sh].as_dvec3() - s0) * k;
                let b = tp[f][th].as_dvec3() - t0;
                (a - b).length()
            })
            .fold(0.0, f64::max)
    });
    let feet: Vec<usize> = feet.iter().map(|f| find(&ts, f)).collect();
    let lowest_foot = tp
        .iter()
        .flat_map(|frame| feet.iter().map(|&j| frame[j].y as f64))
        .fold(f64::INFINITY, f64::min);
    let rest_foot = feet
        .iter()
        .map(|&j| target_rest[j].y as f64)
        .fold(f64::INFINITY, f64::min);
    let m = Measures {
        name: name.to_string(),
        median: percentile(&errors, 0.5),
        p95: percentile(&errors, 0.95),
        max: errors[errors.len() - 1],
        worst_length,
        worst_length_bone,
        path_scale,
        legs_ratio,
        path_off,
        height,
        lowest_foot,
        rest_foot,
    };
    eprintln!("{m:?}");
    m
}
