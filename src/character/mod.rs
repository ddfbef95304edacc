//! A character: a mesh, the skeleton it was bound to (in its bind pose), and its skinning. It
//! is the library type of its own that a clip moves, separate from the clip: a clip made for
//! another skeleton reaches it through [`crate::retarget`].
//!
//! Read in this order: [`Character`] (what every loader makes), [`gltf`] (a skinned glTF 2.0
//! mesh, `.glb` or `.gltf`) and [`gltf::animation`] (its own animation, as a clip on its
//! skeleton), [`mhskel`] (a MakeHuman rig over its base mesh).
//!
//! One convention for every loader, the BVH's own: a joint's rest (bind) pose is its position
//! alone, with no rotation. A glTF joint's bind orientation is dropped — the skin deforms the
//! same whichever orientation each joint's frame is given in the bind pose, as long as the
//! vertices are prepared in that same pose (`cpu_skin::prepare` does this) — so that a
//! character's skeleton *is* a BVH skeleton: every clip, pose, palette and writer of the BVH
//! half works on it unchanged, and a clip retargeted onto it can be written out as BVH.
//!
//! No Vulkan here: engines can take this module alone.
#![forbid(unsafe_code)]

pub mod gltf;
pub mod mhskel;

use std::path::{Path, PathBuf};

use glam::Vec3;

use crate::anim::{Channel, Joint, Skeleton};
use crate::mesh::{Mesh, VertexWeights};

/// A mesh bound to a skeleton. The frame is the character's own: Y up, in its file's units
/// (metres for glTF, decimetres for MakeHuman).
#[derive(Clone, Debug, PartialEq)]
pub struct Character {
    /// The file it came from, as messages show it ([`crate::input::shown_path`]).
    pub name: String,
    /// The skeleton in its bind pose: each joint's `offset` is its bind position minus its
    /// parent's (the root's, its bind position), with no rest rotation. The root has six
    /// channels (`Xposition Yposition Zposition Zrotation Yrotation Xrotation`), every other
    /// joint three (`Zrotation Yrotation Xrotation`); [`bvh_skeleton`] makes such a skeleton.
    pub skeleton: Skeleton,
    /// The triangles, in the bind pose, in the same frame as the skeleton.
    pub mesh: Mesh,
    /// One entry per mesh vertex: its up to four joints (indices into `skeleton.joints`) and
    /// their weights, strongest first, summing to 1.
    pub weights: Vec<VertexWeights>,
    /// When the file gives some vertex more than four influences: every vertex's eight
    /// strongest, renormalised over eight, for the compute path
    /// ([`crate::mesh::bind::eight_influences`]); `None` when four say it all.
    pub eight: Option<Vec<crate::mesh::blend8::Influences8>>,
    /// Things accepted but worth telling the user (a fifth influence dropped, ...), each one
    /// line naming the file.
    pub warnings: Vec<String>,
    /// What was ignored and is only worth saying with `-v` (textures, materials, morph
    /// targets), each one line naming the file.
    pub notes: Vec<String>,
}

impl Character {
    /// The bind-pose world position of every joint.
    pub fn joint_positions(&self) -> Vec<Vec3> {
        self.skeleton.rest_positions()
    }
}

/// How a character file is read ([`load`]).
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct CharacterOptions {
    /// glTF: the node whose skinned mesh to take (by name); `None`: the first node with a
    /// mesh and a skin.
    pub node: Option<String>,
    /// MakeHuman: the base mesh; `None`: `base.obj` beside the `.mhskel`.
    pub mesh: Option<PathBuf>,
}

/// Why a character could not be read. Every message is one line naming the file (and, for
/// glTF, the object: `meshes[0].primitives[1]: ...`).
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum CharacterError {
    /// The file (or a buffer it names) could not be read.
    #[error("{0}")]
    Input(#[from] crate::input::InputError),
    /// The character's mesh could not be read (a MakeHuman rig's OBJ).
    #[error("{0}")]
    Mesh(#[from] crate::mesh::MeshError),
    /// A file that parsed but is not a character vkskin can use.
    #[error("{file}: {message}")]
    Invalid {
        /// The file, as [`crate::input::shown_path`] shows it.
        file: String,
        /// What is wrong with it.
        message: String,
    },
    /// A MakeHuman rig given without its mesh, and no `base.obj` beside it.
    #[error("{file}: its base mesh {mesh} is not there; give the mesh's path")]
    NoBaseMesh {
        /// The `.mhskel` file.
        file: String,
        /// Where its mesh was looked for.
        mesh: String,
    },
    /// The animation asked for ([`gltf::animation::AnimationChoice::Named`]) is not in the
    /// file.
    #[error("{file}: animation {choice}: {problem}")]
    Animation {
        /// The glTF file.
        file: String,
        /// The name or index asked for, control characters escaped.
        choice: String,
        /// Why it is not there (and what is).
        problem: String,
    },
}

impl CharacterError {
    /// A [`CharacterError::Invalid`] naming `file`.
    pub fn invalid(file: &str, message: impl Into<String>) -> CharacterError {
        CharacterError::Invalid {
            file: file.to_string(),
            message: message.into(),
        }
    }
}

/// Whether `path` names a character file by its extension: `.glb`, `.gltf` or `.mhskel`.
pub fn is_character_file(path: &Path) -> bool {
    matches!(extension(path).as_deref(), Some("glb" | "gltf" | "mhskel"))
}

/// The lower-cased extension.
pub fn extension(path: &Path) -> Option<String> {
    path.extension()
        .and_then(|e| e.to_str())
        .map(|e| e.to_ascii_lowercase())
}

/// Reads a character file: glTF by `.glb`/`.gltf`, MakeHuman by `.mhskel`.
pub fn load(path: &Path, options: &CharacterOptions) -> Result<Character, CharacterError> {
    match extension(path).as_deref() {
        Some("glb" | "gltf") => gltf::load(path, options.node.as_deref()),
        Some("mhskel") => mhskel::load(path, options.mesh.as_deref()),
        _ => Err(CharacterError::invalid(
            &crate::input::shown_path(path),
            "not a character file: give a .glb, .gltf or .mhskel",
        )),
    }
}

/// A joint of a character's skeleton as the loaders describe it: name, parent (an index into
/// the same list, smaller than its own) and bind-pose world position.
#[derive(Clone, Debug, PartialEq)]
pub struct BindJoint {
    /// The joint's name in the file.
    pub name: String,
    /// Its parent, an index into the same list smaller than its own; `None` for a root.
    pub parent: Option<usize>,
    /// Its bind-pose position, in the character's space.
    pub position: Vec3,
}

/// The BVH-form skeleton of [`Character::skeleton`] for joints listed parents first: offsets
/// from the bind positions, six channels on roots, three on the rest. `tips` are End Sites
/// (joint index, world position), for drawing the last bone of a chain.
pub fn bvh_skeleton(joints: &[BindJoint], tips: &[(usize, Vec3)]) -> Skeleton {
    use Channel::*;
    let mut skeleton = Skeleton::default();
    let mut start = 0;
    for (i, j) in joints.iter().enumerate() {
        debug_assert!(j.parent.is_none_or(|p| p < i));
        let offset = match j.parent {
            Some(p) => j.position - joints[p].position,
            None => j.position,
        };
        let channels = if j.parent.is_none() {
            vec![
                Xposition, Yposition, Zposition, Zrotation, Yrotation, Xrotation,
            ]
        } else {
            vec![Zrotation, Yrotation, Xrotation]
        };
        let n = channels.len();
        skeleton.joints.push(Joint {
            name: j.name.clone(),
            parent: j.parent,
            offset,
            channels,
            channel_start: start,
            line: 0,
        });
        start += n;
    }
    for &(j, tip) in tips {
        skeleton.end_sites.push(crate::anim::EndSite {
            parent: j,
            offset: tip - joints[j].position,
        });
    }
    skeleton
}
