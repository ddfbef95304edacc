//! Vertex → joint: the BVH brought into the mesh's frame, then every vertex given one joint.
//!
//! The mesh is never moved. A BVH may be Z-up, in other units, or off to one side of its mesh;
//! [`Alignment`] builds one matrix `mesh_from_bvh` (rotate the BVH's up axis onto +Y, scale,
//! translate) that is premultiplied onto every joint world matrix, rest pose and frames alike:
//! `mesh_from_joint = mesh_from_bvh * bvh_from_joint`.
//!
//! Binding then gives each vertex (never each triangle) one joint, from one of three sources:
//! OBJ groups named after joints, the nearest rest-pose bone, or a MakeHuman `.mhw` weight file
//! (the strongest weight wins; the four strongest are kept, normalized, for later skinning modes).

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use glam::{Mat4, Vec3};

use super::blend8::Influences8;
use super::obj::{bounds, Mesh};
use super::{MeshError, Result};
use crate::anim::{Skeleton, UpAxis};

/// The rotation that turns `up` into +Y, the up axis of OBJ meshes. `+Z` → a −90° turn about X
/// (`(x, y, z)` → `(x, z, −y)`), which is how MakeHuman's Z-up BVHs meet their Y-up meshes.
pub(crate) fn y_up_from(up: UpAxis) -> Mat4 {
    use std::f32::consts::{FRAC_PI_2, PI};
    match (up.axis, up.negative) {
        (0, false) => Mat4::from_rotation_z(FRAC_PI_2),
        (0, true) => Mat4::from_rotation_z(-FRAC_PI_2),
        (1, false) => Mat4::IDENTITY,
        (1, true) => Mat4::from_rotation_x(PI),
        (_, false) => Mat4::from_rotation_x(-FRAC_PI_2),
        (_, true) => Mat4::from_rotation_x(FRAC_PI_2),
    }
}

/// Where the skeleton goes after it is turned Y-up and scaled.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub enum Offset {
    /// Centre the rest skeleton on the mesh along the mesh's left–right axis, and leave the
    /// other two axes alone. The left–right axis is the horizontal one (X or Z) along which
    /// the rest skeleton is widest (arms out in a T- or A-pose). A body and its skeleton are
    /// both symmetric left to right, so their bounding boxes share that centre; they are not
    /// symmetric front to back or top to bottom (heels, soles, the skull above the head joint),
    /// so those are not touched. For `mh2bot` this finds the 0.155 shift the files need; for
    /// MakeHuman's hm08 mesh and the mannequin it finds (almost) nothing.
    #[default]
    Auto,
    /// This translation, in mesh units (`--offset 0,0,0` or `none` for no move).
    Fixed(Vec3),
}

impl std::str::FromStr for Offset {
    type Err = String;
    fn from_str(s: &str) -> std::result::Result<Self, String> {
        match s {
            "auto" => return Ok(Offset::Auto),
            "none" => return Ok(Offset::Fixed(Vec3::ZERO)),
            _ => {}
        }
        let v: Vec<f32> = s
            .split(',')
            .map(|w| w.trim().parse::<f32>())
            .collect::<std::result::Result<_, _>>()
            .map_err(|_| format!("expected auto, none or X,Y,Z, found \"{s}\""))?;
        match v[..] {
            [x, y, z] if v.iter().all(|c| c.is_finite()) => Ok(Offset::Fixed(Vec3::new(x, y, z))),
            _ => Err(format!("expected auto, none or X,Y,Z, found \"{s}\"")),
        }
    }
}

/// How a BVH is brought into its mesh's frame (`--up`, `--scale`, `--offset`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Alignment {
    /// The BVH's up axis; `None` guesses it from the rest pose ([`UpAxis::guess`]).
    pub up: Option<UpAxis>,
    /// Mesh units per BVH unit.
    pub scale: f32,
    /// Where the skeleton goes in the mesh's frame.
    pub offset: Offset,
}

impl Default for Alignment {
    fn default() -> Self {
        Alignment {
            up: None,
            scale: 1.0,
            offset: Offset::Auto,
        }
    }
}

impl Alignment {
    /// `mesh_from_bvh = T(offset) · S(scale) · R(up → +Y)`. `mesh` is needed only by
    /// [`Offset::Auto`]; without one (the mannequin, built around the skeleton) nothing moves.
    pub fn mesh_from_bvh(&self, skeleton: &Skeleton, mesh: Option<&Mesh>) -> Mat4 {
        self.mesh_from_bvh_in(skeleton, &skeleton.rest_world(), mesh)
    }

    /// [`Self::mesh_from_bvh`] for the skeleton in the pose `bvh_world` (the bind pose): the up
    /// axis is guessed, and the skeleton centred, in that pose.
    pub fn mesh_from_bvh_in(
        &self,
        skeleton: &Skeleton,
        bvh_world: &[Mat4],
        mesh: Option<&Mesh>,
    ) -> Mat4 {
        let up = self
            .up
            .unwrap_or_else(|| UpAxis::guess_in(skeleton, bvh_world).up);
        let turned = Mat4::from_scale(Vec3::splat(self.scale)) * y_up_from(up);
        let offset = match (self.offset, mesh) {
            (Offset::Fixed(v), _) => v,
            (Offset::Auto, None) => Vec3::ZERO,
            (Offset::Auto, Some(mesh)) => {
                let (smin, smax) = bounds(&pose_points(skeleton, bvh_world, turned));
                let (mmin, mmax) = mesh.bounds();
                let axis = if smax.x - smin.x >= smax.z - smin.z {
                    0
                } else {
                    2
                };
                let mut v = Vec3::ZERO;
                v[axis] = (mmin[axis] + mmax[axis] - smin[axis] - smax[axis]) * 0.5;
                v
            }
        };
        Mat4::from_translation(offset) * turned
    }
}

/// The joints and End Sites of `skeleton` in the pose `bvh_world`, premultiplied by `m`.
pub fn pose_points(skeleton: &Skeleton, bvh_world: &[Mat4], m: Mat4) -> Vec<Vec3> {
    let world: Vec<Mat4> = bvh_world.iter().map(|w| m * *w).collect();
    let mut points: Vec<Vec3> = world.iter().map(|w| w.w_axis.truncate()).collect();
    points.extend(skeleton.end_site_positions(&world));
    points
}

/// Where the vertex → joint map comes from (`--bind`).
#[derive(Clone, Debug, PartialEq, Eq, Default)]
#[non_exhaustive]
pub enum BindSource {
    /// `groups` when every vertex lies in a group named after a joint, else `nearest`.
    #[default]
    Auto,
    /// Each vertex takes the joint its OBJ group (`g`) is named after.
    Groups,
    /// Each vertex takes the joint of the rest-pose bone nearest to it.
    Nearest,
    /// A MakeHuman `.mhw` file.
    Weights(PathBuf),
    /// Automatic smooth weights by bone heat ([`super::heat::weights`]), for any mesh: the way
    /// Blender's "With Automatic Weights" binds.
    Smooth,
}

impl BindSource {
    /// Whether this source gives several weighted joints per vertex (`weights=FILE`, `smooth`):
    /// then `--blend auto` blends linearly.
    pub fn is_weighted(&self) -> bool {
        matches!(self, BindSource::Weights(_) | BindSource::Smooth)
    }
}

impl std::str::FromStr for BindSource {
    type Err = String;
    fn from_str(s: &str) -> std::result::Result<Self, String> {
        match s {
            "auto" => Ok(BindSource::Auto),
            "groups" => Ok(BindSource::Groups),
            "nearest" => Ok(BindSource::Nearest),
            "smooth" => Ok(BindSource::Smooth),
            _ => match s.strip_prefix("weights=") {
                Some(f) if !f.is_empty() => Ok(BindSource::Weights(PathBuf::from(f))),
                _ => Err(format!(
                    "expected auto, groups, nearest, smooth or weights=FILE, found \"{s}\""
                )),
            },
        }
    }
}

/// The source a binding actually used (`auto` resolved).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum Source {
    /// By the OBJ's groups ([`BindSource::Groups`]).
    Groups,
    /// By the nearest bone ([`BindSource::Nearest`]).
    Nearest,
    /// By a weight file ([`BindSource::Weights`]).
    Weights,
    /// Bone heat (`--bind smooth`).
    Smooth,
}

impl Source {
    /// `"groups"`, `"nearest"`, `"weights"` or `"smooth"`, as the JSON spells it.
    pub fn name(self) -> &'static str {
        match self {
            Source::Groups => "groups",
            Source::Nearest => "nearest",
            Source::Weights => "weights",
            Source::Smooth => "smooth",
        }
    }
}

/// Up to four influences of one vertex (joint index, weight), strongest first (ties: the lower
/// joint index first), summing to 1. Unused slots have weight 0 and repeat the strongest joint,
/// so a shader can read all four unconditionally. Build one with
/// [`VertexWeights::from_influences`] or [`VertexWeights::rigid`] (in [`super::blend`], with the
/// GPU's packed form of it, [`super::blend::BlendVertex`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct VertexWeights {
    /// Joint indices, strongest first.
    pub joints: [u32; 4],
    /// Their weights, summing to 1.
    pub weights: [f32; 4],
}

/// Every vertex's joint, and where it came from.
#[derive(Clone, Debug, PartialEq)]
pub struct Binding {
    /// One joint index per vertex, in the mesh's `v` order.
    pub vertex_joint: Vec<u32>,
    /// How the joints were chosen.
    pub source: Source,
    /// With [`Source::Weights`] and [`Source::Smooth`]: each vertex's four strongest weights,
    /// normalized.
    pub weights: Option<Vec<VertexWeights>>,
    /// With [`Source::Weights`], when some vertex of the file has more than four influences:
    /// each vertex's eight strongest, renormalised over eight (one per vertex; a vertex with
    /// four or fewer as its four). Only the compute path reads them
    /// ([`crate::mesh::blend8`]); `None` when four say everything the file says.
    pub eight: Option<Vec<Influences8>>,
    /// With [`Source::Weights`]: vertices the file gives no weight on any joint of this
    /// skeleton; with [`Source::Smooth`]: vertices in no triangle with an area, where heat
    /// cannot spread. Both fell back to the nearest bone.
    pub unweighted: usize,
    /// With [`Source::Weights`]: bones of the file that the skeleton lacks (ignored).
    pub unknown_bones: Vec<String>,
}

/// Binds every vertex of `mesh` to a joint of `skeleton`. `rest_world` is the skeleton's rest
/// pose **in the mesh's frame** (`mesh_from_bvh * skeleton.rest_world()[j]`).
pub fn bind(
    mesh: &Mesh,
    skeleton: &Skeleton,
    rest_world: &[Mat4],
    source: &BindSource,
) -> Result<Binding> {
    if skeleton.is_empty() {
        return Err(BindError::NoJoints.into());
    }
    let plain = |vertex_joint, source| Binding {
        vertex_joint,
        source,
        weights: None,
        eight: None,
        unweighted: 0,
        unknown_bones: Vec::new(),
    };
    match source {
        BindSource::Auto => match by_groups(mesh, skeleton) {
            Ok(v) => Ok(plain(v, Source::Groups)),
            Err(_) => Ok(plain(
                by_nearest(&mesh.positions, skeleton, rest_world),
                Source::Nearest,
            )),
        },
        BindSource::Groups => by_groups(mesh, skeleton)
            .map(|v| plain(v, Source::Groups))
            .map_err(MeshError::from),
        BindSource::Nearest => Ok(plain(
            by_nearest(&mesh.positions, skeleton, rest_world),
            Source::Nearest,
        )),
        BindSource::Weights(path) => {
            let file = load_mhw(path)?;
            by_weights(
                mesh,
                skeleton,
                rest_world,
                &file,
                &crate::input::shown_path(path),
            )
        }
        BindSource::Smooth => {
            let heat = super::heat::weights(mesh, skeleton, rest_world)?;
            Ok(Binding {
                vertex_joint: heat.weights.iter().map(VertexWeights::strongest).collect(),
                source: Source::Smooth,
                weights: Some(heat.weights),
                eight: None,
                unweighted: heat.isolated,
                unknown_bones: Vec::new(),
            })
        }
    }
}

/// Why a mesh and a skeleton could not be bound (the structured part of [`MeshError::Bind`]).
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub(crate) enum BindError {
    #[error("the skeleton has no joints")]
    NoJoints,
    /// `groups`: vertex `vertex` (0-based) is in no group named after a joint; `groups` lists
    /// the first few group names the mesh has.
    #[error(
        "vertex {vertex} (OBJ index {}) lies in no group named after a joint (groups: {groups})",
        vertex + 1
    )]
    VertexInNoGroup { vertex: usize, groups: String },
}

impl From<BindError> for MeshError {
    fn from(e: BindError) -> MeshError {
        MeshError::Bind(e.to_string())
    }
}

/// `groups`: each vertex takes the joint named by the groups of the triangles around it; where
/// they disagree (a vertex on a seam between two groups) the group of most of its triangles
/// wins, ties to the first such triangle in the file. Groups not named after a joint do not
/// vote. Fails, naming the first such vertex, when a vertex has no vote at all.
pub(crate) fn by_groups(
    mesh: &Mesh,
    skeleton: &Skeleton,
) -> std::result::Result<Vec<u32>, BindError> {
    let group_joint: Vec<Option<u32>> = mesh
        .groups
        .iter()
        .map(|g| skeleton.find(g).map(|j| j as u32))
        .collect();
    // Per vertex: (joint, votes) pairs, first vote first. Most vertices see one or two groups.
    let mut votes: Vec<Vec<(u32, u32)>> = vec![Vec::new(); mesh.positions.len()];
    for (t, tri) in mesh.triangles.iter().enumerate() {
        let Some(j) = group_joint[mesh.triangle_group[t] as usize] else {
            continue;
        };
        for &v in tri {
            let list = &mut votes[v as usize];
            match list.iter_mut().find(|(jj, _)| *jj == j) {
                Some(entry) => entry.1 += 1,
                None => list.push((j, 1)),
            }
        }
    }
    let mut out = Vec::with_capacity(votes.len());
    for (v, list) in votes.iter().enumerate() {
        // max_by_key keeps the last of equal maxima; reverse so the first vote wins ties.
        match list.iter().rev().max_by_key(|(_, n)| *n) {
            Some(&(j, _)) => out.push(j),
            None => {
                return Err(BindError::VertexInNoGroup {
                    vertex: v,
                    groups: summary_of_names(&mesh.groups),
                })
            }
        }
    }
    Ok(out)
}

fn summary_of_names(names: &[String]) -> String {
    let shown: Vec<String> = names
        .iter()
        .take(5)
        .map(|n| format!("\"{}\"", crate::input::shown(n)))
        .collect();
    let more = names.len().saturating_sub(5);
    if more > 0 {
        format!("{} and {more} more", shown.join(", "))
    } else {
        shown.join(", ")
    }
}

/// A bone as a segment for the nearest-bone search: a joint's bones to each child and End
/// Site, or a single point for a joint that has neither.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Segment {
    /// The joint the bone belongs to.
    pub joint: u32,
    /// The segment's start (the joint).
    pub head: Vec3,
    /// Its end (a child or End Site; the head again for a point).
    pub tail: Vec3,
}

impl Segment {
    /// Squared distance from `p` to the segment.
    pub fn distance_squared(&self, p: Vec3) -> f32 {
        let d = self.tail - self.head;
        let len2 = d.length_squared();
        let t = if len2 > 0.0 {
            ((p - self.head).dot(d) / len2).clamp(0.0, 1.0)
        } else {
            0.0
        };
        (p - (self.head + d * t)).length_squared()
    }
}

/// The segments `by_nearest` searches: [`Skeleton::bones`] of the pose `world`, plus a point
/// at every joint that has no bone of its own.
pub fn segments(skeleton: &Skeleton, world: &[Mat4]) -> Vec<Segment> {
    let mut has_bone = vec![false; skeleton.len()];
    let mut out: Vec<Segment> = skeleton
        .bones(world)
        .into_iter()
        .map(|b| {
            has_bone[b.joint] = true;
            Segment {
                joint: b.joint as u32,
                head: b.head,
                tail: b.tail,
            }
        })
        .collect();
    for (j, has) in has_bone.iter().enumerate() {
        if !has {
            let p = world[j].w_axis.truncate();
            out.push(Segment {
                joint: j as u32,
                head: p,
                tail: p,
            });
        }
    }
    out
}

crate::testing_pub! {
/// Index into `segments` of the segment nearest `p` (the first of equals), and its squared
/// distance. `segments` must not be empty.
fn nearest_segment(segments: &[Segment], p: Vec3) -> (usize, f32) {
    let mut best = (0, f32::INFINITY);
    for (i, s) in segments.iter().enumerate() {
        let d = s.distance_squared(p);
        if d < best.1 {
            best = (i, d);
        }
    }
    best
}
}

/// `nearest`: each vertex takes the joint of the rest-pose bone segment nearest to it.
pub(crate) fn by_nearest(positions: &[Vec3], skeleton: &Skeleton, rest_world: &[Mat4]) -> Vec<u32> {
    let segs = segments(skeleton, rest_world);
    positions
        .iter()
        .map(|&p| segs[nearest_segment(&segs, p).0].joint)
        .collect()
}

crate::testing_pub! {
/// A parsed `.mhw` file: bone name → (vertex, weight) pairs.
#[derive(Clone, Debug, Default, PartialEq, serde::Deserialize)]
struct WeightFile {
    /// Bone name → (vertex index, weight) pairs.
    pub weights: HashMap<String, Vec<(u64, f32)>>,
}
}

crate::testing_pub! {
/// Reads a MakeHuman `.mhw` weight file (`{"weights": {bone: [[vertex, weight], ...]}}`).
fn load_mhw(path: &Path) -> Result<WeightFile> {
    let file = crate::input::shown_path(path);
    let text =
        crate::input::read_text(path, crate::input::TextKind::Weights).map_err(MeshError::Input)?;
    parse_mhw(&text, &file)
}
}

crate::testing_pub! {
/// Parses `.mhw` JSON; `file` names it in errors.
///
/// serde_json's messages quote the value they stumbled on (`invalid type: string "..."`), which
/// may be a megabyte-long bone name: every quoted part is shortened to
/// `crate::input::ECHO_CHARS` characters, so the error stays one short line.
fn parse_mhw(text: &[u8], file: &str) -> Result<WeightFile> {
    // A UTF-8 byte order mark (Windows editors write one) is not JSON: serde_json stops at it
    // ("expected value at line 1 column 1"). Skip it, as the BVH and OBJ readers do.
    let text = text.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(text);
    serde_json::from_slice(text).map_err(|e| MeshError::Weights {
        file: file.to_string(),
        line: e.line(),
        column: e.column(),
        message: format!(
            "not a MakeHuman weight file ({{\"weights\": {{bone: [[vertex, weight], ...]}}}}): {}",
            shorten_quoted(&e.to_string())
        ),
    })
}
}

/// `message` with every `"..."` part shortened by [`crate::input::shown`].
fn shorten_quoted(message: &str) -> String {
    message
        .split('"')
        .enumerate()
        .map(|(i, part)| {
            if i % 2 == 1 {
                crate::input::shown(part)
            } else {
                part.to_string()
            }
        })
        .collect::<Vec<_>>()
        .join("\"")
}

crate::testing_pub! {
/// `weights=FILE`: each vertex keeps the four largest weights of joints the skeleton has,
/// renormalised to sum to 1 ([`VertexWeights::from_influences`]: MakeHuman's sums run from 0.3
/// to 1.7 and a vertex has up to 12 influences; equal weights at the cut go to the lower joint
/// index in the skeleton's order), strongest first; `vertex_joint` is the strongest. A vertex
/// with no weight on any of the skeleton's joints is bound rigidly to the nearest bone (counted
/// in [`Binding::unweighted`]). Bones the skeleton lacks are ignored (listed in
/// [`Binding::unknown_bones`]).
fn by_weights(
    mesh: &Mesh,
    skeleton: &Skeleton,
    rest_world: &[Mat4],
    weights: &WeightFile,
    file: &str,
) -> Result<Binding> {
    let n = mesh.positions.len();
    let bad = |message: String| MeshError::Weights {
        file: file.to_string(),
        line: 0,
        column: 0,
        message,
    };
    // Bones in joint order, so that the result does not depend on the JSON map's order.
    let mut bones: Vec<(usize, &Vec<(u64, f32)>)> = Vec::new();
    let mut unknown_bones: Vec<String> = Vec::new();
    for (bone, list) in &weights.weights {
        match skeleton.find(bone) {
            Some(j) => bones.push((j, list)),
            None => unknown_bones.push(bone.clone()),
        }
    }
    bones.sort_by_key(|(j, _)| *j);
    unknown_bones.sort();
    if bones.is_empty() {
        let mut some: Vec<String> = weights
            .weights
            .keys()
            .take(5)
            .map(|b| crate::input::shown(b))
            .collect();
        some.sort();
        return Err(MeshError::Bind(format!(
            "{file}: none of its {} bones ({}{}) is a joint of the skeleton; is it the weight \
             file of another rig?",
            weights.weights.len(),
            some.join(", "),
            if weights.weights.len() > 5 {
                ", ..."
            } else {
                ""
            }
        )));
    }

    let mut influences: Vec<Vec<(u32, f32)>> = vec![Vec::new(); n];
    for (j, list) in bones {
        let name = crate::input::shown(&skeleton.joints[j].name);
        for &(v, w) in list {
            if v as usize >= n {
                return Err(bad(format!(
                    "bone \"{name}\" weights vertex {v}, but the mesh has {n} vertices (0 to {})",
                    n.saturating_sub(1)
                )));
            }
            if !w.is_finite() || w < 0.0 {
                return Err(bad(format!(
                    "bone \"{name}\" gives vertex {v} the weight {w}; weights must be finite \
                     and not negative"
                )));
            }
            if w > 0.0 {
                influences[v as usize].push((j as u32, w));
            }
        }
    }

    let segs = segments(skeleton, rest_world);
    let mut vertex_joint = Vec::with_capacity(n);
    let mut kept = Vec::with_capacity(n);
    let mut unweighted = 0;
    for (v, list) in influences.iter().enumerate() {
        let vw = match VertexWeights::from_influences(list) {
            Some(vw) => vw,
            None => {
                unweighted += 1;
                VertexWeights::rigid(segs[nearest_segment(&segs, mesh.positions[v]).0].joint)
            }
        };
        vertex_joint.push(vw.strongest());
        kept.push(vw);
    }
    let eight = eight_influences(&influences, &kept);
    Ok(Binding {
        vertex_joint,
        source: Source::Weights,
        weights: Some(kept),
        eight,
        unweighted,
        unknown_bones,
    })
}
}

/// The eight strongest influences of every vertex, when some vertex has more than four (else
/// `None`: the four in `four` are all there is). `influences[v]` is what the file gives vertex
/// `v`; `four[v]` the four kept for the vertex path, which a vertex with no influence (bound
/// rigidly to its nearest bone) keeps as its eight too.
///
/// Why keep both: the vertex shaders and the CPU path read four; only the compute path reads
/// eight (`shaders/skin.comp`'s `EIGHT` variants). Eight renormalised over eight are *not* the
/// four renormalised over four plus four more, so the two sets are made apart from the same
/// list.
pub fn eight_influences(
    influences: &[Vec<(u32, f32)>],
    four: &[VertexWeights],
) -> Option<Vec<Influences8>> {
    let eights: Vec<Influences8> = influences
        .iter()
        .zip(four)
        .map(|(list, vw)| {
            Influences8::from_influences(list).unwrap_or_else(|| Influences8::from_four(vw))
        })
        .collect();
    // A fifth weight above 0 somewhere: eight say more than four.
    eights.iter().any(|e| e.weights[4] > 0.0).then_some(eights)
}
