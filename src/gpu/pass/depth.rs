//! The shadow map's draws ([`SkinPass::record_depth`]): the figure again, seen from the key
//! light, depth only, into the host's (or vkskin's harness's) shadow-map rendering scope.
//!
//! On the vertex path the figure is skinned again here: the same skin.vert / blend.vert as the
//! picture, with no stage after it, reading the same slot's palette; nothing is stored between
//! the two draws. On the compute path ([`Skinning::Compute`]) nothing is skinned here: the
//! shadow map's draw is cache.vert's `depth` variant over the same slot's skin cache the
//! picture reads (compute.rs, `record_cached_depth`, an indexed draw), after the dispatches'
//! barrier. On both paths a closed mesh draws only its faces towards the light
//! (`shadow::light_cull`). Read next: `gpu/shadow.rs` (the map, its barriers, and the light's
//! fit).

use ash::vk;

use super::record::{push_constants, view_push};
use super::{Lighting, MeshId, Result, SkinPass, Skinning, View};
use crate::gpu::Error;

impl SkinPass {
    /// The layout of set 2, which the clay pipelines of a pass made with
    /// [`PassOptions::shadows`](super::PassOptions::shadows) read: binding 0 the key light's
    /// shadow map (a `D32_SFLOAT` image in `SHADER_READ_ONLY_OPTIMAL` through a comparison
    /// sampler, `LESS_OR_EQUAL`), binding 1 its uniform block
    /// ([`crate::gpu::shadow::ShadowLight`]), both fragment stage. Bind your set 2 through
    /// [`SkinPass::pipeline_layout`] before the pass's draws (it stays bound across them).
    pub fn shadow_set_layout(&self) -> vk::DescriptorSetLayout {
        self.pipelines.shadow_layout
    }

    /// Whether the pass was made with shadows (its clay draws read set 2).
    pub fn shadows(&self) -> bool {
        self.pipelines.depth != vk::Pipeline::null()
    }

    /// Records mesh `mesh`'s depth-only draw into `cmd`, which is recording inside the shadow
    /// map's rendering scope (a `D32_SFLOAT` depth attachment alone, one sample, cleared to 1.0,
    /// viewport and scissor set): the figure seen through `light` (the key light's
    /// `clip_from_world`, standard depth), reading slot `slot`'s palette as the picture's draw
    /// does. With a slope-scaled depth bias; a closed mesh draws only its faces towards the
    /// light, an open one both: the draw sets the cull mode itself (`vkCmdSetCullMode`, from
    /// the handedness of `light`'s matrix: [`crate::gpu::shadow::light_cull`]), which a
    /// host's pipelines without that dynamic state ignore. The rule reads the matrix alone: a
    /// host whose shadow map's viewport flips y (a negative height) flips the winding too, and
    /// should flip its light matrix's y instead, or the wrong faces are culled. Returns the draw
    /// calls (1).
    /// Fails on a pass made without [`PassOptions::shadows`](super::PassOptions::shadows).
    pub fn record_depth(
        &self,
        cmd: vk::CommandBuffer,
        slot: usize,
        mesh: MeshId,
        light: &View,
    ) -> Result<u32> {
        if !self.shadows() {
            return Err(Error::Usage(
                "record_depth on a pass made without PassOptions::shadows".into(),
            ));
        }
        let i = self.index(mesh)?;
        // The vertex stage reads only the push block's clip_from_world: the light's.
        let unlit = Lighting {
            key: glam::Vec3::Y,
            key_strength: 0.0,
            fill: glam::Vec3::Y,
            fill_strength: 0.0,
            ambient: 0.0,
        };
        // Half the triangles of a closed mesh face away from the light and can never be the
        // nearest thing it sees (light_cull says why): not drawing them halves the map's
        // rasterization on every path, and changes no depth. The pipelines take the cull mode
        // as dynamic state (Raster::ShadowCulled), as the light's matrix decides which it is.
        let closed = self.meshes[i].mesh.as_ref().is_some_and(|m| m.gpu.closed);
        let cull = crate::gpu::shadow::light_cull(light.clip_from_world, closed);
        // SAFETY: cmd is recording inside the map's rendering scope; the pipelines bound below
        // take the cull mode as dynamic state (core in Vulkan 1.3, which vkskin requires).
        unsafe { self.device.cmd_set_cull_mode(cmd, cull) };
        if self.skinning == Skinning::Compute {
            // The skin cache record_skinning filled, drawn from the light.
            return self.record_cached_depth(cmd, i, slot, light, &unlit);
        }
        let figure = self.figure(i, slot)?;
        let p = &self.pipelines;
        // The picture's draw with the depth-only pipeline of the same vertex stage: the same
        // sets, vertices and indices.
        let pipeline = match (self.skinning, figure.blended) {
            (Skinning::Gpu, Some((blended, _))) => blended.depth,
            (Skinning::Gpu, None) => p.depth,
            _ => p.depth_world,
        };
        let draw = super::record::Draw {
            pipeline,
            ..figure.draw
        };
        let layout = p.layout;
        push_constants(
            &self.device,
            cmd,
            layout,
            &view_push(light, &unlit, self.color, 1.0),
        );
        draw.bind(&self.device, cmd, layout);
        draw.draw(&self.device, cmd);
        Ok(1)
    }
}
