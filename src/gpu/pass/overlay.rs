//! What the pass draws besides the figure: the bones overlay (a line list skinned by the first
//! mesh's palette). (The checker ground is the harness's: `Renderer::set_ground`.) Read next:
//! `retire.rs` (what a replacement keeps alive).

use gpu_allocator::vulkan::Allocator;

use super::super::{Error, Result};
use super::SkinPass;
use crate::mesh::SkinVertex;

impl SkinPass {
    /// Uploads (or, with `None`, removes) the bones overlay: a line list, two points per bone,
    /// each a [`SkinVertex`] in its joint's space, skinned by the same joint palette as the mesh
    /// (`Skinning::Gpu` only). A one-time upload; the old plane is retired. Shown with
    /// [`SkinPass::show_bones`].
    pub fn set_bones(
        &mut self,
        allocator: &mut Allocator,
        lines: Option<&[SkinVertex]>,
    ) -> Result<()> {
        // Checked before anything is replaced, so a refusal keeps the old overlay.
        let lines = lines.filter(|l| l.len() >= 2);
        if let (Some(lines), Some(mesh)) = (lines, &self.meshes[0].mesh) {
            if let Some(v) = lines.iter().find(|v| v.joint as usize >= mesh.joint_count) {
                return Err(Error::InvalidMesh(format!(
                    "a bone end is bound to joint {}, but the skeleton has {} joints",
                    v.joint, mesh.joint_count
                )));
            }
        }
        self.drop_bones();
        let Some(lines) = lines else {
            return Ok(());
        };
        let count = lines.len() / 2 * 2;
        let indices: Vec<u32> = (0..count as u32).collect();
        self.bones = Some(self.upload_pair(allocator, "bones", &lines[..count], &indices)?);
        self.bone_lines = lines[..count].to_vec();
        let blended = self.upload_blend_bones(allocator);
        if blended.is_err() {
            self.drop_bones();
        }
        blended
    }

    /// Removes the bones overlay, both forms (retired: frames in flight may draw it).
    pub(super) fn drop_bones(&mut self) {
        for old in [self.bones.take(), self.blend_bones.take()]
            .into_iter()
            .flatten()
        {
            self.retire_uploaded(old);
        }
        self.bone_lines.clear();
    }
}
