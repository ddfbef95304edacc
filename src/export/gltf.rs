//! A rig as glTF 2.0: the skeleton as nodes, the mesh skinned to them, the clip as one animation.
//!
//! glTF's skinning is this project's linear blend, written down as a file format:
//!
//! ```text
//! vertex = Σ wᵢ · jointWorldᵢ(t) · inverseBindMatrixᵢ · v        (i over JOINTS_0, WEIGHTS_0)
//! ```
//!
//! so the export is a matter of naming what vkskin already holds:
//!
//! | glTF                        | vkskin                                                        |
//! |-----------------------------|---------------------------------------------------------------|
//! | a node per joint            | [`Skeleton::joints`](crate::anim::Skeleton), parents kept      |
//! | the node's rest T and R     | the joint's local transform in the bind pose                  |
//! | `inverseBindMatrices`       | [`Rig::joint_from_bind`]: the inverse of each bind-pose matrix |
//! | `POSITION`                  | [`Rig::mesh`]: the bind-space vertices, in the mesh's frame   |
//! | `JOINTS_0`, `WEIGHTS_0`     | [`Rig::weights`] (linear) or the one joint of the binding (rigid) |
//! | a rotation channel per joint, a translation channel where the clip moves one | the clip's local transforms, key by key |
//! | the `Armature` node above the root | [`Rig::mesh_from_bvh`]: how the BVH sits in the mesh's frame |
//!
//! Why the nodes' rest transforms are the **bind pose** (not the BVH's zero-rotation rest pose,
//! when the rig was bound at a frame): a glTF viewer that shows the file without its animation
//! (and Blender, which takes the node transforms as the bones' rest) then shows the mesh as it
//! was modelled, and `jointWorld · inverseBindMatrix` is exactly the identity there.
//!
//! **No NORMAL attribute.** The specification says that without one, "client implementations
//! MUST calculate flat normals": this project's shading (one normal per triangle, recomputed
//! from the posed corners every frame, as `flat.geom` does) is then what every viewer draws,
//! with no data for it in the file.
//!
//! **Memory.** The layout of the binary buffer is known before any of it is written (every
//! accessor's count follows from the vertex, joint and key counts), so the JSON is written
//! first and the buffer goes straight into the one output allocation: an export holds the
//! output once, whatever the clip's length, plus one frame of local transforms at a time.

use std::borrow::Cow;

use glam::{Mat4, Quat, Vec3};
use serde_json::{json, Map, Value};

use crate::anim::pose::LocalTransform;
use crate::anim::{Clip, Wrap};
use crate::mesh::blend::BlendMode;
use crate::rig::Rig;

/// Which poses become the animation's keys.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Keys {
    /// The clip's own frames `first..=last`, a key each, `frame time` apart: exact, no blending.
    Frames {
        /// The first frame, 0-based.
        first: usize,
        /// The last frame, included.
        last: usize,
    },
    /// Every `1/fps` seconds from `start`, and `end` itself, blending the clip's frames as
    /// [`Clip::world_at_time`] does (the times in seconds of the clip, 0 to its duration).
    Times {
        /// The first key's time, seconds.
        start: f64,
        /// The last key's time, seconds.
        end: f64,
        /// Keys per second.
        fps: f64,
    },
}

/// What [`export_glb`] and [`export_gltf`] write.
#[derive(Clone, Debug)]
pub struct ExportOptions {
    /// Which frames or times become the animation's keys.
    pub keys: Keys,
    /// [`BlendMode::Rigid`] (each vertex follows one joint with weight 1) or
    /// [`BlendMode::Linear`] (the rig's four strongest weights). glTF has no dual quaternion
    /// skinning: [`BlendMode::DualQuat`] is refused.
    pub blend: BlendMode,
    /// No mesh and no skin: the joints and the animation alone (what Blender writes for a BVH).
    pub skeleton_only: bool,
    /// No animation: the character in its bind pose.
    pub rest: bool,
    /// The scene's and the animation's name (the clip's file stem, say).
    pub name: String,
}

impl ExportOptions {
    /// Every frame of `clip`, rigid or linear as the rig would draw by default.
    pub fn all_frames(clip: &Clip, blend: BlendMode, name: &str) -> ExportOptions {
        ExportOptions {
            keys: Keys::Frames {
                first: 0,
                last: clip.frame_count().saturating_sub(1),
            },
            blend,
            skeleton_only: false,
            rest: false,
            name: name.to_string(),
        }
    }
}

/// An export that cannot be written. Displays as one line naming the clip, and no command-line
/// flag (the program puts `--blend`, `--frames`, `--fps` into the advice).
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ExportError {
    /// More than a glTF file (or this program's budget) holds.
    #[error("{0}")]
    TooLarge(String),
    /// Options or data the format cannot express.
    #[error("{0}")]
    Invalid(String),
    /// Dual quaternion blending, which glTF skins cannot express (they blend linearly).
    #[error(
        "{file}: glTF skins blend linearly (the specification has no dual quaternion skinning); \
         export with linear or rigid blending"
    )]
    DualQuat {
        /// The character's name ([`crate::rig::Rig::name`]).
        file: String,
    },
    /// The character and the clip could not be bound ([`export_character_glb`]).
    #[error(transparent)]
    Rig(#[from] crate::rig::RigError),
}

/// What an export holds, for the command's summary line.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Written {
    /// Joints written as nodes.
    pub joints: usize,
    /// Vertices of the mesh (0 for a skeleton only).
    pub vertices: usize,
    /// Triangles of the mesh.
    pub triangles: usize,
    /// Keys of the animation (0 with [`ExportOptions::rest`]).
    pub keys: usize,
    /// Rotation and translation channels.
    pub channels: usize,
}

/// The largest binary buffer written: a GLB's total length is a 32-bit number, and the
/// JavaScript and 32-bit readers most engines' importers sit on index buffers with 32 bits
/// too. The same limit holds for `.gltf` + `.bin`, so a file does not become unreadable
/// because of the container it was asked in.
pub(crate) const MAX_BUFFER_BYTES: u64 = u32::MAX as u64 - 64 * 1024 * 1024;

/// The most keys an animation gets: f32 key times one frame apart must stay strictly
/// increasing (glTF stores times as 32-bit floats), and this is far beyond any real clip.
pub(crate) const MAX_KEYS: u64 = 1 << 26;

/// glTF's component type codes.
const FLOAT: u32 = 5126;
const UNSIGNED_BYTE: u32 = 5121;
const UNSIGNED_SHORT: u32 = 5123;
const UNSIGNED_INT: u32 = 5125;
/// bufferView targets: vertex attributes, and indices.
const ARRAY_BUFFER: u32 = 34962;
const ELEMENT_ARRAY_BUFFER: u32 = 34963;

/// The rig as a binary glTF (`.glb`): the 12-byte header, the JSON chunk, the BIN chunk.
pub fn export_glb(rig: &Rig, options: &ExportOptions) -> Result<(Vec<u8>, Written), ExportError> {
    let plan = Plan::new(rig, options)?;
    let mut json = serde_json::to_vec(&plan.document(None)).map_err(json_error)?;
    // Chunks are 4-byte aligned: JSON is padded with spaces, BIN with zeros.
    json.resize(json.len().next_multiple_of(4), b' ');
    // The BIN chunk is padded to 4 bytes too; the buffer's byteLength (in the JSON) is the
    // data's own length, which the chunk may exceed by up to 3 bytes.
    let bin_len = plan.layout.len.next_multiple_of(4);
    let total = 12 + 8 + json.len() + 8 + bin_len;
    if total as u64 > u32::MAX as u64 {
        return Err(plan.too_large(total as u64));
    }
    let mut out = Vec::with_capacity(total);
    out.extend_from_slice(b"glTF");
    out.extend_from_slice(&2u32.to_le_bytes());
    out.extend_from_slice(&(total as u32).to_le_bytes());
    out.extend_from_slice(&(json.len() as u32).to_le_bytes());
    out.extend_from_slice(b"JSON");
    out.extend_from_slice(&json);
    drop(json);
    out.extend_from_slice(&(bin_len as u32).to_le_bytes());
    out.extend_from_slice(b"BIN\0");
    let start = out.len();
    out.resize(total, 0);
    plan.fill(rig, &mut out[start..start + plan.layout.len])?;
    Ok((out, plan.written))
}

/// `clip` on `character` as a binary glTF: the clip retargeted onto the character's skeleton
/// (unless it was made for it), bound with the character's own weights, and exported — what
/// `vkskin export CLIP.bvh --mesh CHARACTER` does, for a program that holds both already.
/// `name` names the clip in messages.
pub fn export_character_glb(
    clip: Clip,
    name: &str,
    character: crate::character::Character,
    options: &ExportOptions,
) -> Result<(Vec<u8>, Written), ExportError> {
    let rig = Rig::from_character(clip, name, character, &crate::rig::RigOptions::default())?;
    export_glb(&rig, options)
}

/// The rig as `.gltf` JSON and the `.bin` it names (`bin_uri`, relative to the JSON file; the
/// caller writes the two side by side).
pub fn export_gltf(
    rig: &Rig,
    options: &ExportOptions,
    bin_uri: &str,
) -> Result<(Vec<u8>, Vec<u8>, Written), ExportError> {
    let plan = Plan::new(rig, options)?;
    let mut json = serde_json::to_vec_pretty(&plan.document(Some(bin_uri))).map_err(json_error)?;
    json.push(b'\n');
    let mut bin = vec![0u8; plan.layout.len];
    plan.fill(rig, &mut bin)?;
    Ok((json, bin, plan.written))
}

fn json_error(e: serde_json::Error) -> ExportError {
    ExportError::Invalid(format!("cannot write the glTF JSON: {e}"))
}

/// The binary buffer's layout: one bufferView per accessor, each 4-byte aligned (glTF wants
/// every accessor aligned to its component size, and vertex attributes to 4 bytes).
#[derive(Default)]
struct Layout {
    /// (byte offset, byte length, target) of every view.
    views: Vec<(usize, usize, Option<u32>)>,
    len: usize,
}

impl Layout {
    fn view(&mut self, bytes: usize, target: Option<u32>) -> usize {
        let offset = self.len.next_multiple_of(4);
        self.views.push((offset, bytes, target));
        self.len = offset + bytes;
        self.views.len() - 1
    }
}

/// One animated property of one joint.
struct Channel {
    joint: usize,
    translation: bool,
    view: usize,
}

/// Everything decided before a byte is written: counts, the layout, which joints get channels.
struct Plan<'a> {
    clip: &'a Clip,
    /// The clip's file, for messages.
    file: String,
    /// The scene's and the animation's name.
    name: String,
    /// The mesh's (and its node's) name: the mesh file's stem, or `mannequin`.
    mesh_name: String,
    blend: BlendMode,
    /// Every joint's node transform: its local transform in the bind pose.
    rest: Vec<LocalTransform>,
    armature: Option<(Vec3, Quat, Vec3)>,
    /// The clip-relative second of every key (empty: no animation).
    key_times: KeyTimes,
    channels: Vec<Channel>,
    layout: Layout,
    /// Views of the mesh data (positions, joints, weights, indices); `None` for a skeleton
    /// alone.
    mesh_views: Option<[usize; 4]>,
    /// The view of the inverse bind matrices: the skin is written with or without a mesh
    /// (Blender makes an armature of a skin; of bare nodes, empties).
    ibm_view: usize,
    joint_component: u32,
    index_component: u32,
    times_view: Option<usize>,
    position_bounds: (Vec3, Vec3),
    written: Written,
}

/// The keys' times, without storing one per key.
#[derive(Clone, Copy)]
enum KeyTimes {
    None,
    Frames {
        first: usize,
        count: usize,
    },
    Times {
        start: f64,
        fps: f64,
        count: usize,
        end: f64,
    },
}

impl KeyTimes {
    fn count(self) -> usize {
        match self {
            KeyTimes::None => 0,
            KeyTimes::Frames { count, .. } | KeyTimes::Times { count, .. } => count,
        }
    }

    /// Seconds of key `k` from the first key (what the file stores).
    fn relative(self, k: usize, frame_time: f64) -> f64 {
        match self {
            KeyTimes::None => 0.0,
            KeyTimes::Frames { .. } => k as f64 * frame_time,
            KeyTimes::Times {
                start,
                fps,
                count,
                end,
            } => {
                if k + 1 == count {
                    end - start
                } else {
                    k as f64 / fps
                }
            }
        }
    }
}

impl<'a> Plan<'a> {
    fn new(rig: &'a Rig, options: &ExportOptions) -> Result<Plan<'a>, ExportError> {
        let clip = rig.clip();
        let skeleton = &clip.skeleton;
        let file = rig.name();
        if options.blend == BlendMode::DualQuat {
            return Err(ExportError::DualQuat {
                file: file.to_string(),
            });
        }
        let joints = skeleton.len();
        if joints == 0 {
            return Err(ExportError::Invalid(format!(
                "{file}: the clip has no joints"
            )));
        }
        if joints > u16::MAX as usize + 1 {
            return Err(ExportError::TooLarge(format!(
                "{file}: {joints} joints; glTF's JOINTS_0 holds joint indices of at most 16 bits \
                 (65,536 joints)"
            )));
        }
        // The rest transforms of the nodes: the bind pose's local transforms.
        let rest: Vec<LocalTransform> = match rig.bind_pose().0 {
            Some(frame) => clip.locals_at_frame(frame).into_owned(),
            None => skeleton
                .joints
                .iter()
                .map(|j| LocalTransform {
                    translation: j.offset,
                    rotation: Quat::IDENTITY,
                })
                .collect(),
        };
        let armature = armature_trs(rig.mesh_from_bvh()).ok_or_else(|| {
            ExportError::Invalid(format!(
                "{file}: the BVH's placement in the mesh's frame ({:?}) is not a translation, \
                 rotation and scale, which a glTF node needs",
                rig.mesh_from_bvh()
            ))
        })?;
        let key_times = if options.rest {
            KeyTimes::None
        } else {
            key_times(clip, options.keys, file)?
        };
        let count = key_times.count();

        // Which joints the animation moves: a rotation channel for every joint whose BVH
        // channels turn it, a translation channel where some key puts the joint somewhere
        // else than its rest translation (the root's path; a constant translation is the
        // node's own). Only joints with position channels can move.
        let rotates: Vec<bool> = skeleton
            .joints
            .iter()
            .map(|j| count > 0 && j.channels.iter().any(|c| c.is_rotation()))
            .collect();
        let candidates: Vec<usize> = (0..joints)
            .filter(|&j| count > 0 && clip.rules[j].is_some())
            .collect();

        // The budget, before any allocation and before the keys are visited: every byte the
        // buffer can hold (a translation channel counted for every joint that may move).
        let vertices = if options.skeleton_only {
            0
        } else {
            rig.mesh().positions.len()
        };
        let triangles = if options.skeleton_only {
            0
        } else {
            rig.mesh().triangles.len()
        };
        let joint_component = if joints <= 256 {
            UNSIGNED_BYTE
        } else {
            UNSIGNED_SHORT
        };
        // 65,535 is the restart value a u16 index must not hold.
        let index_component = if vertices <= u16::MAX as usize {
            UNSIGNED_SHORT
        } else {
            UNSIGNED_INT
        };
        let channel_count = rotates.iter().filter(|&&r| r).count() + candidates.len();
        let joint_bytes = if joint_component == UNSIGNED_BYTE {
            4
        } else {
            8
        };
        let index_bytes = if index_component == UNSIGNED_SHORT {
            2
        } else {
            4
        };
        let mesh_bytes = if options.skeleton_only {
            0
        } else {
            vertices as u64 * (12 + joint_bytes + 16) + triangles as u64 * 3 * index_bytes
        } + joints as u64 * 64;
        let key_bytes = count as u64 * (4 + 16 * channel_count as u64);
        let total = mesh_bytes + key_bytes + 4 * 8;
        if total > MAX_BUFFER_BYTES {
            return Err(ExportError::TooLarge(format!(
                "{file}: {count} keys × {channel_count} channels and {vertices} vertices make a \
                 {} buffer; a glTF file holds at most 4 GiB: export fewer frames \
                 or fewer keys (a lower key rate)",
                bytes_text(total)
            )));
        }
        if index_component == UNSIGNED_INT && vertices >= u32::MAX as usize {
            return Err(ExportError::TooLarge(format!(
                "{file}: {vertices} vertices; glTF indices are 32-bit"
            )));
        }
        check_key_times(key_times, clip.frame_time(), file)?;
        let mut moves = vec![false; joints];
        if !candidates.is_empty() {
            let mut scratch = Vec::new();
            for k in 0..count {
                let locals = locals_at_key(clip, key_times, k, &mut scratch);
                for &j in &candidates {
                    moves[j] |= locals[j].translation != rest[j].translation;
                }
            }
        }

        let mut layout = Layout::default();
        let mesh_views = (!options.skeleton_only).then(|| {
            [
                layout.view(vertices * 12, Some(ARRAY_BUFFER)),
                layout.view(vertices * joint_bytes as usize, Some(ARRAY_BUFFER)),
                layout.view(vertices * 16, Some(ARRAY_BUFFER)),
                layout.view(
                    triangles * 3 * index_bytes as usize,
                    Some(ELEMENT_ARRAY_BUFFER),
                ),
            ]
        });
        let ibm_view = layout.view(joints * 64, None);
        let times_view = (count > 0).then(|| layout.view(count * 4, None));
        let mut channels = Vec::with_capacity(channel_count);
        for j in 0..joints {
            if rotates[j] {
                let view = layout.view(count * 16, None);
                channels.push(Channel {
                    joint: j,
                    translation: false,
                    view,
                });
            }
            if moves[j] {
                let view = layout.view(count * 12, None);
                channels.push(Channel {
                    joint: j,
                    translation: true,
                    view,
                });
            }
        }
        let position_bounds = if vertices > 0 {
            crate::mesh::obj::bounds(&rig.mesh().positions)
        } else {
            (Vec3::ZERO, Vec3::ZERO)
        };
        if !(position_bounds.0.is_finite() && position_bounds.1.is_finite()) {
            return Err(ExportError::Invalid(format!(
                "{}: a vertex is not finite",
                rig.mesh_name()
            )));
        }
        Ok(Plan {
            clip,
            file: file.to_string(),
            name: options.name.clone(),
            mesh_name: std::path::Path::new(rig.mesh_name())
                .file_stem()
                .map_or_else(|| "mesh".to_string(), |s| s.to_string_lossy().into_owned()),
            blend: options.blend,
            rest,
            armature,
            key_times,
            written: Written {
                joints,
                vertices,
                triangles,
                keys: count,
                channels: channels.len(),
            },
            channels,
            layout,
            mesh_views,
            ibm_view,
            joint_component,
            index_component,
            times_view,
            position_bounds,
        })
    }

    fn too_large(&self, bytes: u64) -> ExportError {
        ExportError::TooLarge(format!(
            "{}: the export would be {}; a .glb holds at most 4 GiB: export fewer frames \
             or fewer keys (a lower key rate)",
            self.clip_name(),
            bytes_text(bytes)
        ))
    }

    fn clip_name(&self) -> &str {
        &self.file
    }

    /// The glTF JSON. `bin_uri`: the `.bin` file's name, or `None` for a GLB's own BIN chunk.
    fn document(&self, bin_uri: Option<&str>) -> Value {
        let skeleton = &self.clip.skeleton;
        let mut accessors: Vec<Value> = Vec::new();
        let mut accessor = |view: usize, component: u32, count: usize, ty: &str, extra: Value| {
            let mut a = json!({
                "bufferView": view,
                "componentType": component,
                "count": count,
                "type": ty,
            });
            if let (Value::Object(a), Value::Object(extra)) = (&mut a, extra) {
                a.extend(extra);
            }
            accessors.push(a);
            accessors.len() - 1
        };

        // Nodes: the Armature first, then the joints in the skeleton's order (parents first,
        // node j + 1 for joint j), then the End Sites, then the mesh's node. Every name is
        // unique (glTF allows two nodes one name, but an engine that binds an animation by
        // name or path would mix them up): the joints keep theirs, first come first, and a
        // later one that is taken gets `.1`, `.2`, … as Blender does.
        let mut names = Names::default();
        let joint_names: Vec<String> = skeleton
            .joints
            .iter()
            .map(|j| names.claim(&j.name))
            .collect();
        let mut nodes: Vec<Value> = Vec::with_capacity(skeleton.len() + 2);
        let mut armature = json!({ "name": names.claim("Armature") });
        if let Some((t, r, s)) = self.armature {
            trs_into(&mut armature, t, r, s);
        }
        nodes.push(armature);
        let mut children: Vec<Vec<usize>> = vec![Vec::new(); skeleton.len()];
        let mut roots = Vec::new();
        for (j, joint) in skeleton.joints.iter().enumerate() {
            match joint.parent {
                Some(p) => children[p].push(j + 1),
                None => roots.push(j + 1),
            }
        }
        // The End Sites, after the joints: nodes of their own under their joint, not joints
        // of the skin (nothing is bound to them), so that the last bone of every chain keeps
        // its length — a skeleton-only export is the whole BVH, head tops and toe tips
        // included, and a viewer that draws bones can draw the last ones.
        let mut end_nodes = Vec::with_capacity(skeleton.end_sites.len());
        for (e, end) in skeleton.end_sites.iter().enumerate() {
            let index = skeleton.len() + 1 + e;
            children[end.parent].push(index);
            let name = names.claim(&format!("{}_end", joint_names[end.parent]));
            let mut node = json!({ "name": name });
            trs_into(&mut node, end.offset, Quat::IDENTITY, Vec3::ONE);
            end_nodes.push(node);
        }
        for (j, name) in joint_names.iter().enumerate() {
            let mut node = json!({ "name": name });
            let rest = self.rest[j];
            trs_into(&mut node, rest.translation, rest.rotation, Vec3::ONE);
            if !children[j].is_empty() {
                node["children"] = json!(children[j]);
            }
            nodes.push(node);
        }
        nodes.extend(end_nodes);
        nodes[0]["children"] = json!(roots);
        let mut scene_nodes = vec![0];

        let mut document = Map::new();
        document.insert(
            "asset".into(),
            json!({
                "version": "2.0",
                "generator": concat!("vkskin ", env!("CARGO_PKG_VERSION")),
            }),
        );

        // The skin: the joints (nodes 1..=J, in the skeleton's order, so JOINTS_0's index is
        // the joint's index) and their inverse bind matrices.
        let ibm_acc = accessor(self.ibm_view, FLOAT, skeleton.len(), "MAT4", json!({}));
        let skeleton_root = if roots.len() == 1 { roots[0] } else { 0 };
        document.insert(
            "skins".into(),
            json!([{
                "name": self.name,
                "inverseBindMatrices": ibm_acc,
                "joints": (1..=skeleton.len()).collect::<Vec<_>>(),
                "skeleton": skeleton_root,
            }]),
        );

        if let Some([positions, joints, weights, indices]) = self.mesh_views {
            let (lo, hi) = self.position_bounds;
            let w = &self.written;
            let position = accessor(
                positions,
                FLOAT,
                w.vertices,
                "VEC3",
                json!({ "min": exact(lo), "max": exact(hi) }),
            );
            let joint_acc = accessor(joints, self.joint_component, w.vertices, "VEC4", json!({}));
            let weight_acc = accessor(weights, FLOAT, w.vertices, "VEC4", json!({}));
            let index_acc = accessor(
                indices,
                self.index_component,
                w.triangles * 3,
                "SCALAR",
                json!({}),
            );
            let mesh_node = nodes.len();
            let mesh_name = names.claim(&self.mesh_name);
            nodes.push(json!({ "name": mesh_name, "mesh": 0, "skin": 0 }));
            // A skinned mesh's node is a root of the scene: the specification ignores its
            // transform and the validator warns when it has a parent.
            scene_nodes.push(mesh_node);
            document.insert(
                "meshes".into(),
                json!([{
                    "name": mesh_name,
                    "primitives": [{
                        "attributes": {
                            "POSITION": position,
                            "JOINTS_0": joint_acc,
                            "WEIGHTS_0": weight_acc,
                        },
                        "indices": index_acc,
                        "material": 0,
                        "mode": 4,
                    }],
                }]),
            );
            // vkskin's clay (shaders/lit.frag), as linear RGB: glTF's base colour factor is
            // linear, the shader's constant is the sRGB colour seen on screen.
            document.insert(
                "materials".into(),
                json!([{
                    "name": "clay",
                    "pbrMetallicRoughness": {
                        "baseColorFactor": [0.604, 0.342, 0.196, 1.0],
                        "metallicFactor": 0.0,
                        "roughnessFactor": 0.8,
                    },
                }]),
            );
        }

        if let Some(times) = self.times_view {
            let count = self.key_times.count();
            let last = self.key_times.relative(count - 1, self.clip.frame_time()) as f32;
            let input = accessor(
                times,
                FLOAT,
                count,
                "SCALAR",
                json!({ "min": [0.0], "max": [f64::from(last)] }),
            );
            let mut samplers = Vec::with_capacity(self.channels.len());
            let mut channels = Vec::with_capacity(self.channels.len());
            for c in &self.channels {
                let (ty, path) = if c.translation {
                    ("VEC3", "translation")
                } else {
                    ("VEC4", "rotation")
                };
                let output = accessor(c.view, FLOAT, count, ty, json!({}));
                channels.push(json!({
                    "sampler": samplers.len(),
                    "target": { "node": c.joint + 1, "path": path },
                }));
                samplers.push(json!({
                    "input": input,
                    "output": output,
                    "interpolation": "LINEAR",
                }));
            }
            document.insert(
                "animations".into(),
                json!([{ "name": self.name, "channels": channels, "samplers": samplers }]),
            );
        }

        document.insert(
            "scenes".into(),
            json!([{ "name": self.name, "nodes": scene_nodes }]),
        );
        document.insert("scene".into(), json!(0));
        document.insert("nodes".into(), Value::Array(nodes));
        if !accessors.is_empty() {
            document.insert("accessors".into(), Value::Array(accessors));
            let views: Vec<Value> = self
                .layout
                .views
                .iter()
                .map(|&(offset, length, target)| {
                    let mut v = json!({ "buffer": 0, "byteOffset": offset, "byteLength": length });
                    if let Some(t) = target {
                        v["target"] = json!(t);
                    }
                    v
                })
                .collect();
            document.insert("bufferViews".into(), Value::Array(views));
            let mut buffer = json!({ "byteLength": self.layout.len });
            if let Some(uri) = bin_uri {
                buffer["uri"] = json!(uri);
            }
            document.insert("buffers".into(), json!([buffer]));
        }
        Value::Object(document)
    }

    /// Writes every view's bytes into `bin` (which is `layout.len` long).
    fn fill(&self, rig: &Rig, bin: &mut [u8]) -> Result<(), ExportError> {
        let view = |v: usize| -> std::ops::Range<usize> {
            let (offset, len, _) = self.layout.views[v];
            offset..offset + len
        };
        if let Some([positions, joints, weights, indices]) = self.mesh_views {
            let mesh = rig.mesh();
            let r = view(positions);
            put_f32s(
                &mut bin[r],
                mesh.positions.iter().flat_map(|p| p.to_array()),
            );
            let (joint_ids, joint_weights) = self.influences(rig);
            let r = view(joints);
            let out = &mut bin[r];
            if self.joint_component == UNSIGNED_BYTE {
                for (o, &j) in out.iter_mut().zip(joint_ids.iter().flatten()) {
                    *o = j as u8;
                }
            } else {
                for (o, &j) in out.chunks_exact_mut(2).zip(joint_ids.iter().flatten()) {
                    o.copy_from_slice(&(j as u16).to_le_bytes());
                }
            }
            let r = view(weights);
            put_f32s(&mut bin[r], joint_weights.iter().flatten().copied());
            let r = view(indices);
            let out = &mut bin[r];
            let all = mesh.triangles.iter().flatten();
            if self.index_component == UNSIGNED_SHORT {
                for (o, &i) in out.chunks_exact_mut(2).zip(all) {
                    o.copy_from_slice(&(i as u16).to_le_bytes());
                }
            } else {
                for (o, &i) in out.chunks_exact_mut(4).zip(all) {
                    o.copy_from_slice(&i.to_le_bytes());
                }
            }
        }
        // POI 33: glTF's skin is this project's linear blend written down: the inverse bind
        // matrices are `joint_from_bind` (the preparation's inverse of each bind-pose matrix),
        // the joints' animated world matrices the palette, so a viewer's `Σ w · jointWorld ·
        // IBM · v` is `Σ w · palette · joint_from_bind · v`, vertex for vertex.
        let r = view(self.ibm_view);
        put_f32s(
            &mut bin[r],
            rig.joint_from_bind()
                .iter()
                .flat_map(|m| inverse_bind_matrix(*m).to_cols_array()),
        );
        if let Some(times) = self.times_view {
            let count = self.key_times.count();
            let frame_time = self.clip.frame_time();
            let r = view(times);
            let out = &mut bin[r];
            let mut previous = f32::NEG_INFINITY;
            for (k, o) in out.chunks_exact_mut(4).enumerate() {
                let t = self.key_times.relative(k, frame_time) as f32;
                // glTF stores key times as f32, strictly increasing: a clip so long that two
                // keys round to the same f32 second cannot be written as it is.
                if t <= previous {
                    return Err(ExportError::TooLarge(format!(
                        "{}: keys {} and {} both fall at {t} s in 32-bit float seconds: the clip \
                         is too long for glTF's key times at this rate; export fewer frames or \
                         at a lower key rate",
                        self.clip_name(),
                        k - 1,
                        k
                    )));
                }
                previous = t;
                o.copy_from_slice(&t.to_le_bytes());
            }
            // Key by key: one frame of local transforms at a time, scattered into the channels.
            let mut scratch = Vec::new();
            let mut previous_rotation: Vec<Quat> = self
                .channels
                .iter()
                .map(|c| self.rest[c.joint].rotation)
                .collect();
            for k in 0..count {
                let locals = locals_at_key(self.clip, self.key_times, k, &mut scratch);
                for (c, prev) in self.channels.iter().zip(previous_rotation.iter_mut()) {
                    let (offset, _, _) = self.layout.views[c.view];
                    let local = locals[c.joint];
                    if c.translation {
                        let at = offset + k * 12;
                        put_f32s(&mut bin[at..at + 12], local.translation.to_array());
                    } else {
                        // Unit quaternions (the validator checks), and the hemisphere kept
                        // from key to key: q and −q are the same rotation, but a LINEAR
                        // sampler between q and −q' would take the long way round.
                        let mut q = local.rotation.normalize();
                        if q.dot(*prev) < 0.0 {
                            q = -q;
                        }
                        *prev = q;
                        let at = offset + k * 16;
                        put_f32s(&mut bin[at..at + 16], q.to_array());
                    }
                }
            }
        }
        Ok(())
    }

    /// JOINTS_0 and WEIGHTS_0 of every vertex. Weights are normalised as the validator counts
    /// it: the f32 weights' sum, in double precision, within 2e-7 per weight of 1 (the
    /// strongest weight takes what the others leave, so the sum is 1 to its last bit).
    fn influences(&self, rig: &Rig) -> (Vec<[u32; 4]>, Vec<[f32; 4]>) {
        let n = self.written.vertices;
        let mut joints = Vec::with_capacity(n);
        let mut weights = Vec::with_capacity(n);
        match self.blend {
            BlendMode::Rigid => {
                for &j in rig.binding().vertex_joint.iter().take(n) {
                    joints.push([j, 0, 0, 0]);
                    weights.push([1.0, 0.0, 0.0, 0.0]);
                }
            }
            _ => {
                for vw in rig.weights().iter().take(n) {
                    let mut js = [0u32; 4];
                    let mut ws = [0f32; 4];
                    for (k, (j, w)) in vw.influences().take(4).enumerate() {
                        js[k] = j;
                        ws[k] = w;
                    }
                    let others: f64 = ws[1..].iter().map(|&w| f64::from(w)).sum();
                    ws[0] = (1.0 - others) as f32;
                    joints.push(js);
                    weights.push(ws);
                }
            }
        }
        (joints, weights)
    }
}

/// The local transforms at key `k`: a frame's own (borrowed when the clip keeps them), or the
/// blend at the key's time.
fn locals_at_key<'c>(
    clip: &'c Clip,
    keys: KeyTimes,
    k: usize,
    scratch: &'c mut Vec<LocalTransform>,
) -> Cow<'c, [LocalTransform]> {
    match keys {
        KeyTimes::Frames { first, .. } => clip.locals_at_frame(first + k),
        KeyTimes::Times { start, .. } => {
            let t = start + keys.relative(k, clip.frame_time());
            clip.locals_at_time(t, Wrap::Clamp, scratch);
            Cow::Borrowed(scratch.as_slice())
        }
        KeyTimes::None => Cow::Owned(Vec::new()),
    }
}

/// The keys `keys` asks for, checked against the clip (the command checks the flags first with
/// messages naming them; these are the library's own guards).
fn key_times(clip: &Clip, keys: Keys, file: &str) -> Result<KeyTimes, ExportError> {
    let frames = clip.frame_count();
    if frames == 0 {
        return Ok(KeyTimes::None);
    }
    match keys {
        Keys::Frames { first, last } => {
            if first > last || last >= frames {
                return Err(ExportError::Invalid(format!(
                    "{file}: frames {first}..{last} are not in the clip (0 to {})",
                    frames - 1
                )));
            }
            let count = last - first + 1;
            if count as u64 > MAX_KEYS {
                return Err(too_many_keys(file, count as f64));
            }
            Ok(KeyTimes::Frames { first, count })
        }
        Keys::Times { start, end, fps } => {
            let duration = clip.duration();
            let ok = start.is_finite()
                && end.is_finite()
                && fps.is_finite()
                && fps > 0.0
                && 0.0 <= start
                && start <= end
                && end <= duration + clip.frame_time() * 1e-6;
            if !ok {
                return Err(ExportError::Invalid(format!(
                    "{file}: times {start} to {end} s at {fps} fps are not in the clip (0 to \
                     {duration} s)"
                )));
            }
            // Keys every 1/fps s from the start; the end gets a key of its own unless the last
            // of those falls within a thousandth of a key of it (that key then moves onto the
            // end: two keys so close would be one in f32 seconds).
            let span = (end - start) * fps;
            if span + 2.0 > MAX_KEYS as f64 {
                return Err(too_many_keys(file, span));
            }
            let whole = (span + 1e-3).floor();
            let lands = (span - whole).abs() <= 1e-3;
            let count = whole as usize + if lands { 1 } else { 2 };
            Ok(KeyTimes::Times {
                start,
                fps,
                count,
                end,
            })
        }
    }
}

/// Refuses keys that 32-bit float seconds cannot keep apart: glTF stores key times as f32,
/// strictly increasing, and near the last key two keys one step apart must still round to two
/// different f32 values (the step there is `ulp`, which grows with the time).
fn check_key_times(keys: KeyTimes, frame_time: f64, file: &str) -> Result<(), ExportError> {
    let (step, count) = match keys {
        KeyTimes::None => return Ok(()),
        KeyTimes::Frames { count, .. } => (frame_time, count),
        KeyTimes::Times { fps, count, .. } => (1.0 / fps, count),
    };
    if count < 2 {
        return Ok(());
    }
    let last = keys.relative(count - 1, frame_time) as f32;
    let ulp = f64::from(f32::from_bits(last.to_bits() + 1) - last);
    if ulp * 2.0 > step {
        return Err(ExportError::TooLarge(format!(
            "{file}: {count} keys {step} s apart: past {last} s, 32-bit float seconds (glTF's \
             key times) are {ulp} s apart and cannot keep the keys apart: export fewer frames \
             over a shorter time, or at a lower key rate"
        )));
    }
    // Then every key, exactly as `fill` will write them (a few nanoseconds a key).
    let mut previous = f32::NEG_INFINITY;
    for k in 0..count {
        let t = keys.relative(k, frame_time) as f32;
        if t <= previous {
            return Err(ExportError::TooLarge(format!(
                "{file}: keys {} and {k} both fall at {t} s in 32-bit float seconds (glTF's key \
                 times): export fewer frames or at a lower key rate",
                k - 1
            )));
        }
        previous = t;
    }
    Ok(())
}

fn too_many_keys(file: &str, keys: f64) -> ExportError {
    ExportError::TooLarge(format!(
        "{file}: {keys:.0} keys; an export takes at most {MAX_KEYS} (glTF's key times are 32-bit \
         floats): export fewer frames or at a lower key rate"
    ))
}

/// The inverse bind matrix as glTF wants it: its last row exactly (0, 0, 0, 1). A joint's bind
/// matrix is rigid (a rotation and a translation, times the rig's scale), so its inverse's last
/// row is that up to rounding; the rounding is what the validator would report.
fn inverse_bind_matrix(m: Mat4) -> Mat4 {
    let mut m = m;
    m.x_axis.w = 0.0;
    m.y_axis.w = 0.0;
    m.z_axis.w = 0.0;
    m.w_axis.w = 1.0;
    m
}

/// `mesh_from_bvh` as the Armature node's translation, rotation and scale. It always is one
/// (`--up`, `--scale` and `--offset` make a turn, a uniform scale and a shift), but a node can
/// hold nothing else, so it is checked: `None` when it is not (an error). `Some(None)` for the
/// identity: the node then has no transform at all.
fn armature_trs(m: Mat4) -> Option<Option<(Vec3, Quat, Vec3)>> {
    if m == Mat4::IDENTITY {
        return Some(None);
    }
    let (s, r, t) = m.to_scale_rotation_translation();
    let back = Mat4::from_scale_rotation_translation(s, r, t);
    let size = m.abs().to_cols_array().into_iter().fold(0.0f32, f32::max);
    let off = (back - m)
        .to_cols_array()
        .into_iter()
        .fold(0.0f32, |a, d| a.max(d.abs()));
    (off <= 1e-5 * size.max(1.0) && s.is_finite() && r.is_finite() && t.is_finite())
        .then_some(Some((t, r.normalize(), s)))
}

/// Puts a node's `translation`, `rotation` and `scale` in, leaving out the identity ones (the
/// defaults).
fn trs_into(node: &mut Value, t: Vec3, r: Quat, s: Vec3) {
    if t != Vec3::ZERO {
        node["translation"] = json!(t.to_array().map(short));
    }
    if r != Quat::IDENTITY {
        node["rotation"] = json!(r.normalize().to_array().map(short));
    }
    if s != Vec3::ONE {
        node["scale"] = json!(s.to_array().map(short));
    }
}

/// An f32 as the shortest decimal that reads back as the same f32 (`0.1`, not the
/// `0.10000000149011612` its f64 value prints as): what every reader turns back into this f32.
fn short(x: f32) -> f64 {
    x.to_string().parse().unwrap_or(f64::from(x))
}

/// A vector's f32 components as their exact f64 values: accessor `min` and `max` are compared
/// with the data exactly, and the shortest decimal of an f32 is not always on the right side of
/// it once read as a double.
fn exact(v: Vec3) -> [f64; 3] {
    v.to_array().map(f64::from)
}

/// The node names given so far, so that each is given once: [`Names::claim`].
#[derive(Default)]
struct Names(std::collections::HashSet<String>);

impl Names {
    /// `base`, or `base.1`, `base.2`, … when `base` is taken.
    fn claim(&mut self, base: &str) -> String {
        let name = if self.0.contains(base) {
            (1..)
                .map(|k| format!("{base}.{k}"))
                .find(|n| !self.0.contains(n))
                .unwrap_or_else(|| base.to_string())
        } else {
            base.to_string()
        };
        self.0.insert(name.clone());
        name
    }
}

fn put_f32s(out: &mut [u8], values: impl IntoIterator<Item = f32>) {
    for (o, v) in out.chunks_exact_mut(4).zip(values) {
        o.copy_from_slice(&v.to_le_bytes());
    }
}

fn bytes_text(bytes: u64) -> String {
    if bytes >= 1 << 30 {
        format!("{:.1} GiB", bytes as f64 / (1u64 << 30) as f64)
    } else {
        format!("{:.1} MiB", bytes as f64 / (1u64 << 20) as f64)
    }
}
