//! The members' shadows: the crowd's indirect draws again, depth only, into the key light's
//! shadow map (`gpu::shadow`), and the map's set bound for the crowd's lit draws.
//!
//! The draws use this frame's culling ([`CrowdPass::prepare`] ran first), its second set of
//! lists: every member in view, and every member outside it whose shadow can reach into it
//! (cull.comp sweeps the member's sphere along the light until its shadow is below the lowest
//! height a member reaches, so the shadow's far tip is in too). Culled by the camera's lists alone, a member just outside the picture cast no
//! shadow, and a long evening shadow ended at the picture's edge.

use ash::vk;

use super::super::pass::{view_push, Lighting, View};
use super::super::{Error, Result};
use super::layout::{DRAW_STRIDE, SHADOW_LISTS};
use super::CrowdPass;

impl CrowdPass {
    /// Records the members' depth-only draws into `cmd`, inside the shadow map's rendering
    /// scope, seen through `light` (the key light's `clip_from_world`): one indirect draw per
    /// level of detail, as [`CrowdPass::record`]. Returns the draw calls. Fails on a pass made
    /// without `PassOptions::shadows`.
    pub fn record_depth(&self, cmd: vk::CommandBuffer, slot: usize, light: &View) -> Result<u32> {
        if self.depth_pipeline == vk::Pipeline::null() {
            return Err(Error::Usage(
                "record_depth on a crowd pass made without PassOptions::shadows".into(),
            ));
        }
        let s = self.slot(slot)?;
        let unlit = Lighting {
            key: glam::Vec3::Y,
            key_strength: 0.0,
            fill: glam::Vec3::Y,
            fill_strength: 0.0,
            ambient: 0.0,
        };
        let mut push = view_push(light, &unlit, self.color, 1.0);
        for (l, lod) in self.lods.iter().enumerate() {
            // The shadow map's lists and commands, after the camera's.
            let list = SHADOW_LISTS + l;
            push.crowd = [(list * self.max_members) as u32, 0];
            self.bind(cmd, self.depth_pipeline, &push, &[s.set], lod);
            // SAFETY: cmd is recording inside the map's scope, with the level bound above.
            unsafe {
                self.device.cmd_draw_indexed_indirect(
                    cmd,
                    s.draws.buffer(),
                    list as u64 * DRAW_STRIDE,
                    1,
                    DRAW_STRIDE as u32,
                );
            }
        }
        Ok(self.lods.len() as u32)
    }

    /// Whether the pass was made with shadows (its depth-only pipeline): then the culling
    /// makes the shadow map's lists too.
    pub(super) fn has_shadows(&self) -> bool {
        self.depth_pipeline != vk::Pipeline::null()
    }

    /// Binds `set` (made with the skinning pass's set-2 layout, which the crowd's is defined
    /// like) as set 2 for the crowd's lit draws of [`CrowdPass::record`] that follow: the
    /// crowd binds its set 0 through the same layout, which leaves set 2 bound.
    pub fn bind_shadow_set(&self, cmd: vk::CommandBuffer, set: vk::DescriptorSet) {
        // SAFETY: cmd is recording; the set outlives the submission.
        unsafe {
            self.device.cmd_bind_descriptor_sets(
                cmd,
                vk::PipelineBindPoint::GRAPHICS,
                self.layout,
                2,
                &[set],
                &[],
            );
        }
    }
}
