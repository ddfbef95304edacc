//! The [`Rig`] itself: what it holds once made (the clip, the mesh and its name, `mesh_from_bvh`,
//! the bind pose, the binding and weights, the joint-space vertices and indices) and the
//! getters for it.
//!
//! Read next: [`super::load`], how a rig is made from a clip and a mesh.

use glam::Mat4;

use super::error::RigWarning;
use crate::anim::{Clip, Skeleton};
use crate::mesh::bind::{Binding, VertexWeights};
use crate::mesh::blend8::Influences8;
use crate::mesh::bounds::{SkinBounds, SupportPoints};
use crate::mesh::{Mesh, SkinVertex};

/// The two boxes a rig keeps of its skinned mesh, made once at bind time from the joint-space
/// `vertices` (one joint each) and the bind-space `mesh`: the support points (the figure's own
/// size) and the bounds that hold it in every mode, the vertex path's four influences
/// (`weights`) and, where the weights have more, the compute path's eight (`eight`).
///
/// Only the vertices a drawn triangle uses count: `--hide` drops triangles and keeps their
/// vertices (the indices still name them), and a hidden helper's vertices would otherwise
/// widen the box, lower the ground under the figure and shrink it in the picture (MakeHuman's
/// hm08 has clothing helpers that reach below its feet, hidden with `--hide 'helper-*'`). A mesh whose triangles use none (nothing
/// drawn) keeps every vertex: some box is better than none.
pub(super) fn bounds_of(
    vertices: &[SkinVertex],
    mesh: &Mesh,
    weights: &[VertexWeights],
    eight: Option<&[Influences8]>,
    joint_from_bind: &[Mat4],
) -> (SupportPoints, SkinBounds) {
    let mut drawn = vec![false; vertices.len()];
    for &v in mesh.triangles.iter().flatten() {
        if let Some(d) = drawn.get_mut(v as usize) {
            *d = true;
        }
    }
    let joints = joint_from_bind.len();
    if drawn.iter().all(|&d| d) || !drawn.iter().any(|&d| d) {
        let support = SupportPoints::new(vertices, joints);
        let bounds =
            SkinBounds::with_eight(vertices, &mesh.positions, weights, eight, joint_from_bind);
        return (support, bounds);
    }
    // The drawn vertices alone, in the same order (the bounds do not care which vertex is
    // which, only where each one can go).
    fn kept<T: Copy>(all: &[T], drawn: &[bool]) -> Vec<T> {
        all.iter()
            .zip(drawn)
            .filter(|(_, &d)| d)
            .map(|(x, _)| *x)
            .collect()
    }
    let vertices = kept(vertices, &drawn);
    let positions = kept(&mesh.positions, &drawn);
    let weights = kept(weights, &drawn);
    let eight = eight.map(|e| kept(e, &drawn));
    let support = SupportPoints::new(&vertices, joints);
    let bounds = SkinBounds::with_eight(
        &vertices,
        &positions,
        &weights,
        eight.as_deref(),
        joint_from_bind,
    );
    (support, bounds)
}

/// A clip, its mesh bound and prepared, and how the BVH sits in the mesh's frame.
pub struct Rig {
    pub(super) name: String,
    pub(super) clip: Clip,
    pub(super) mesh: Mesh,
    pub(super) mesh_name: String,
    pub(super) mesh_from_bvh: Mat4,
    /// The bind pose in the mesh's frame: the rest pose, or the frame `bind_frame`.
    pub(super) rest_world: Vec<Mat4>,
    pub(super) bind_frame: Option<usize>,
    pub(super) bind_reason: String,
    pub(super) binding: Binding,
    /// Up to four joints per vertex for the blended modes: the weight file's or bone heat's,
    /// the mannequin's own smooth weights, or else one joint of weight 1 (`binding`'s).
    pub(super) weights: Vec<VertexWeights>,
    /// Beside `weights`, when the weights give some vertex more than four influences: every
    /// vertex's eight strongest renormalised over eight, for the compute path only
    /// ([`Rig::blend8_vertices`]).
    pub(super) eight: Option<Vec<crate::mesh::blend8::Influences8>>,
    /// Whether the user asked for weights (`weights=FILE`, `smooth`): `--blend auto` is then
    /// linear.
    pub(super) weighted: bool,
    /// The inverse of every joint's bind-pose matrix in the mesh's frame (the blended palettes
    /// multiply it in: [`blend::linear_palette`](crate::mesh::blend::linear_palette)).
    pub(super) joint_from_bind: Vec<Mat4>,
    pub(super) vertices: Vec<SkinVertex>,
    pub(super) indices: Vec<u32>,
    /// The figure's own box from inside ([`Rig::box_at`]); the camera frames by
    /// [`Rig::figure_box`].
    pub(super) support: SupportPoints,
    /// Per joint, the boxes that hold the skinned mesh ([`Rig::skinned_box`]).
    pub(super) skin_bounds: SkinBounds,
    pub(super) warnings: Vec<RigWarning>,
    /// What a character file held that vkskin ignores (textures, materials, MakeHuman's
    /// helper geometry hidden), one line each; `render -v` prints them.
    pub(super) notes: Vec<String>,
}

impl Rig {
    /// The frame the mesh was bound in (`None`: the rest pose) and why that pose was chosen.
    pub fn bind_pose(&self) -> (Option<usize>, &str) {
        (self.bind_frame, &self.bind_reason)
    }

    /// What the character file held that vkskin ignores, one line each (empty for an OBJ or
    /// the mannequin).
    pub fn notes(&self) -> &[String] {
        &self.notes
    }

    /// Puts `notes` before the rig's own: what the clip's file said (a glTF animation's frames
    /// and what it ignored) when the clip came from elsewhere than the character.
    pub fn add_notes(&mut self, mut notes: Vec<String>) {
        notes.append(&mut self.notes);
        self.notes = notes;
    }

    /// The BVH's name in messages (its path, or what [`Rig::from_clip`] was told).
    pub fn name(&self) -> &str {
        &self.name
    }

    /// The clip the rig plays (for a character, the clip retargeted onto its skeleton).
    pub fn clip(&self) -> &Clip {
        &self.clip
    }

    /// The clip's skeleton: the joints the palette has one matrix for.
    pub fn skeleton(&self) -> &Skeleton {
        &self.clip.skeleton
    }

    /// Joints of the skeleton: the palette's length.
    pub fn joint_count(&self) -> usize {
        self.clip.skeleton.len()
    }

    /// The mesh as read (or made), in its own frame; hidden groups' triangles left out.
    pub fn mesh(&self) -> &Mesh {
        &self.mesh
    }

    /// The mesh's file, or `"mannequin"`.
    pub fn mesh_name(&self) -> &str {
        &self.mesh_name
    }

    /// `mesh_from_bvh`: what every BVH joint matrix is premultiplied by.
    pub fn mesh_from_bvh(&self) -> Mat4 {
        self.mesh_from_bvh
    }

    /// Which joint each vertex is bound to, and where that came from.
    pub fn binding(&self) -> &Binding {
        &self.binding
    }

    /// Joint-space vertices (the preparation's result), in the mesh's vertex order: upload once.
    pub fn vertices(&self) -> &[SkinVertex] {
        &self.vertices
    }

    /// Three indices per triangle, counter-clockwise.
    pub fn indices(&self) -> &[u32] {
        &self.indices
    }

    /// What was accepted but worth telling (see [`RigWarning`]).
    pub fn warnings(&self) -> &[RigWarning] {
        &self.warnings
    }

    /// Gives the clip back (to make another rig from it without parsing again).
    pub fn into_clip(self) -> Clip {
        self.clip
    }

    /// The bind pose's palette (the rest pose's, unless [`RigOptions::bind_pose`](super::RigOptions::bind_pose) chose a
    /// frame): mesh_from_joint of every joint, in the mesh's frame.
    pub fn rest_palette(&self) -> &[Mat4] {
        &self.rest_world
    }
}
