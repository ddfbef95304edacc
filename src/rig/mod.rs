//! A character: a BVH clip, a mesh (or the mannequin) bound to its skeleton, and the one matrix
//! that brings the BVH into the mesh's frame. Everything a program needs between "two files"
//! and "a palette to upload", with no Vulkan in it.
//!
//! ```no_run
//! use vkskin::rig::{Rig, RigOptions};
//! # fn demo() -> Result<(), vkskin::rig::RigError> {
//! // The mannequin around examples/walk.bvh, up axis guessed, bound, prepared.
//! let rig = Rig::load("examples/walk.bvh".as_ref(), &RigOptions::default())?;
//! // Upload once: rig.vertices() (joint-space) and rig.indices().
//! let mut palette = Vec::new();
//! rig.palette_at_time(0.5, vkskin::anim::Wrap::Loop, &mut palette);
//! // Per frame: write `palette` (one mesh_from_joint matrix per joint) and draw.
//! # Ok(()) }
//! ```
//!
//! The steps, in the order [`Rig::from_clip`] takes them:
//!
//! 1. the mesh: an OBJ (with `--hide` groups dropped), or the mannequin built around the
//!    skeleton;
//! 2. the alignment: `mesh_from_bvh` ([`Alignment`](crate::mesh::Alignment): up axis onto +Y,
//!    scale, offset);
//! 3. the binding: one joint per vertex ([`bind`](crate::mesh::bind::bind)), against the rest
//!    pose in the mesh's frame;
//! 4. the preparation: every vertex into its joint's space
//!    ([`prepare`](crate::mesh::cpu_skin::prepare)), once.
//!
//! Per frame only the palette changes: [`Rig::palette_at_time`] walks the hierarchy and
//! premultiplies `mesh_from_bvh`. That premultiply is applied here and nowhere else, so a
//! program that takes its palette from a `Rig` cannot misplace the figure by forgetting it.
//!
//! Read in this order:
//!
//! - `options.rs`: [`RigOptions`], how a BVH and its mesh meet, checked before any work.
//! - `parts.rs`: the [`Rig`] and what it holds.
//! - `load.rs`: [`Rig::load`] and [`Rig::from_clip`], the four steps above for an OBJ or the
//!   mannequin; the warning for a mesh that does not fit its skeleton.
//! - `mannequin_skin.rs`: the mannequin made for the skeleton, and its checks.
//! - `character.rs`: a clip retargeted onto a character of its own skeleton.
//! - `palette.rs`: **per frame**, the palette in the mesh's frame, and its finiteness checks.
//! - `blend.rs`: the blended modes' weights, vertices and palettes.
//! - `bounds.rs`: the figure's box at a pose, over the clip, and for a following camera.
//! - `bones.rs`: the bones overlay; vertices per joint.
//! - `error.rs`: [`RigError`] and [`RigWarning`].
//! - `names.rs`: names and lists as messages quote them.
#![forbid(unsafe_code)]
#![warn(missing_docs)]

use glam::Vec3;

use crate::mesh::SkinVertex;

mod blend;
mod bones;
mod bounds;
mod character;
mod error;
mod load;
mod mannequin_skin;
mod names;
mod options;
mod palette;
mod parts;

pub use bones::bone_lines;
pub use bounds::ClipBounds;
pub use error::{figure_fixes, size_fix, Ignored, RigError, RigOption, RigWarning};
// The benchmarks size their mannequins within it.
#[cfg(feature = "bench")]
pub(crate) use mannequin_skin::MIN_DETAIL;
pub use mannequin_skin::{check_detail, check_mannequin_joints, mannequin_for};
pub use options::RigOptions;
pub use parts::Rig;

/// The mesh's frame is Y-up (the BVH is turned into it).
pub const UP: Vec3 = Vec3::Y;

/// Bytes of one [`SkinVertex`] (three `f32` and a `u32` joint index): what a frame of CPU
/// skinning writes per vertex.
pub(crate) const SKIN_VERTEX_BYTES: usize = std::mem::size_of::<SkinVertex>();
const _: () = assert!(SKIN_VERTEX_BYTES == 16);

#[cfg(test)]
mod tests;
