//! A crowd frame: the CPU's writes (instances, palettes), [`CrowdPass::prepare`] outside
//! rendering (reset, cull, barrier, counts copy), [`CrowdPass::record`] inside it, and the
//! counts read back after the fence. Read next: `capture.rs`.

use ash::vk;
use glam::Mat4;

use super::super::buffer;
use super::super::camera::Camera;
use super::super::pass::{push_constants, view_push};
use super::super::{as_bytes, Error, Result};
use super::layout::{
    CullPush, Draws, CULLED_OFFSET, DRAW_STRIDE, INSTANCE_COUNT_OFFSET, SHADOW_LISTS,
    SHADOW_ONLY_OFFSET,
};
use super::resources::LodMesh;
use super::{CrowdCounts, CrowdPass, CrowdPath};
use crate::crowd::{ClipInfo, Instance};
use crate::mesh::blend::BlendMode;
use crate::mesh::dualquat::DualQuat;

impl CrowdPass {
    /// Writes this frame's members into slot `slot` (the GPU must be done with the slot's last
    /// frame). Returns the bytes written: 32 a member. Refuses more members than
    /// [`CrowdSetup::max_members`](super::CrowdSetup::max_members) and a clip index past the
    /// baked clips.
    pub fn write_instances(&mut self, slot: usize, instances: &[Instance]) -> Result<u64> {
        if instances.len() > self.max_members {
            return Err(Error::Usage(format!(
                "{} members, but the crowd was made for {}",
                instances.len(),
                self.max_members
            )));
        }
        let clip_count = self.clip_count();
        if let Some((i, m)) = instances
            .iter()
            .enumerate()
            .find(|(_, m)| m.clip as usize >= clip_count)
        {
            return Err(Error::Usage(format!(
                "member {i} plays clip {}, but {clip_count} are baked",
                m.clip
            )));
        }
        self.slot(slot)?;
        let s = &mut self.slots[slot];
        s.members = instances.len() as u32;
        s.instances.write(instances)
    }

    pub(super) fn clip_count(&self) -> usize {
        self.clips.as_ref().map_or(0, |c| {
            (c.size() / std::mem::size_of::<ClipInfo>() as u64) as usize
        })
    }

    /// The palettes path: every member's world_from_joint palette for this frame, member by
    /// member (members × joints matrices, each member's already placed: what
    /// [`crate::crowd::Crowd::palette_at`] gives), into slot `slot`. For linear and dual
    /// quaternion skinning the pass multiplies in the inverse bind matrices (and turns them
    /// into dual quaternions), as [`super::super::SkinPass::write_palette`] does. Returns the bytes
    /// written.
    pub fn write_palettes(&mut self, slot: usize, world_from_joint: &[Mat4]) -> Result<u64> {
        if self.path != CrowdPath::Palettes {
            return Err(Error::Usage(
                "write_palettes on a baked crowd: its poses are on the GPU".into(),
            ));
        }
        let joints = self.joints;
        let members = self.slot(slot)?.members as usize;
        if world_from_joint.len() != members * joints {
            return Err(Error::Usage(format!(
                "{} matrices, but the slot's {members} members (write_instances first) of \
                 {joints} joints need {}",
                world_from_joint.len(),
                members * joints
            )));
        }
        let mode = self.mode;
        let jfb = &self.joint_from_bind;
        let s = &mut self.slots[slot];
        let Some(buffer) = s.palettes.as_mut() else {
            return Err(Error::Usage("a palettes crowd without palettes".into()));
        };
        match mode {
            BlendMode::Rigid => buffer.write(world_from_joint),
            BlendMode::Linear => {
                self.linear_scratch.clear();
                self.linear_scratch.extend(
                    world_from_joint
                        .iter()
                        .enumerate()
                        .map(|(i, m)| *m * jfb[i % joints]),
                );
                buffer.write(&self.linear_scratch)
            }
            BlendMode::DualQuat => {
                self.dualquat_scratch.clear();
                self.dualquat_scratch.extend(
                    world_from_joint
                        .iter()
                        .enumerate()
                        .map(|(i, m)| DualQuat::from_rigid(&(*m * jfb[i % joints]))),
                );
                buffer.write(&self.dualquat_scratch)
            }
        }
    }

    /// Records the culling, **outside** a rendering scope: reset the indirect commands (every
    /// level's index count, no instances), dispatch cull.comp over the slot's members, a barrier
    /// to the indirect draws and the vertex shader, and a copy of the counts for the host.
    /// `height` is the picture's height in pixels (for the level of detail). With shadows the
    /// culling also makes the shadow map's lists: the members whose shadow, cast along
    /// `camera.key_light`, can reach the view (see cull.comp), for [`CrowdPass::record_depth`].
    pub fn prepare(
        &self,
        cmd: vk::CommandBuffer,
        slot: usize,
        camera: &Camera,
        height: u32,
    ) -> Result<()> {
        let s = self.slot(slot)?;
        let device = &self.device;
        // Pixels per unit of size at unit distance: half the picture's height times the
        // projection's y scale (1 / tan of half the field of view), from the camera itself.
        let pixels_per_unit = height as f32 * 0.5 * camera.proj.y_axis.y.abs();
        let push = CullPush {
            clip_from_world: camera.clip_from_world().to_cols_array(),
            eye_scale: camera.eye.extend(pixels_per_unit).to_array(),
            counts: [
                s.members,
                self.lods.len() as u32,
                self.max_members as u32,
                self.culling as u32 | (self.has_shadows() as u32) << 1,
            ],
            lod_pixels: [self.lod_pixels[0], self.lod_pixels[1], 0.0, 0.0],
            light: camera.key_light.extend(self.shadow_floor).to_array(),
        };
        // SAFETY: cmd is recording outside rendering; every handle outlives the submission.
        unsafe {
            // The commands start each frame with every level's index count and no instances:
            // 128 bytes recorded into the command buffer (not per member).
            let mut header = Draws::default();
            for (l, lod) in self.lods.iter().enumerate() {
                header.commands[l] = [lod.index_count, 0, 0, 0, 0];
                header.commands[SHADOW_LISTS + l] = [lod.index_count, 0, 0, 0, 0];
            }
            device.cmd_update_buffer(
                cmd,
                s.draws.buffer(),
                0,
                as_bytes(std::slice::from_ref(&header)),
            );
            let to_compute = [vk::BufferMemoryBarrier2::default()
                .src_stage_mask(vk::PipelineStageFlags2::ALL_TRANSFER)
                .src_access_mask(vk::AccessFlags2::TRANSFER_WRITE)
                .dst_stage_mask(vk::PipelineStageFlags2::COMPUTE_SHADER)
                .dst_access_mask(
                    vk::AccessFlags2::SHADER_STORAGE_READ | vk::AccessFlags2::SHADER_STORAGE_WRITE,
                )
                .buffer(s.draws.buffer())
                .size(vk::WHOLE_SIZE)];
            device.cmd_pipeline_barrier2(
                cmd,
                &vk::DependencyInfo::default().buffer_memory_barriers(&to_compute),
            );
            device.cmd_bind_pipeline(cmd, vk::PipelineBindPoint::COMPUTE, self.cull);
            device.cmd_bind_descriptor_sets(
                cmd,
                vk::PipelineBindPoint::COMPUTE,
                self.cull_layout,
                0,
                &[s.cull_set],
                &[],
            );
            device.cmd_push_constants(
                cmd,
                self.cull_layout,
                vk::ShaderStageFlags::COMPUTE,
                0,
                as_bytes(std::slice::from_ref(&push)),
            );
            device.cmd_dispatch(cmd, s.members.div_ceil(64), 1, 1);
            // POI 31: the compute pass's writes become the draw's input: the indirect commands
            // (read by the draw itself, and copied for the host below) and the visible lists
            // (read by crowd.vert).
            let to_draw = [
                vk::BufferMemoryBarrier2::default()
                    .src_stage_mask(vk::PipelineStageFlags2::COMPUTE_SHADER)
                    .src_access_mask(vk::AccessFlags2::SHADER_STORAGE_WRITE)
                    .dst_stage_mask(
                        vk::PipelineStageFlags2::DRAW_INDIRECT | vk::PipelineStageFlags2::COPY,
                    )
                    .dst_access_mask(
                        vk::AccessFlags2::INDIRECT_COMMAND_READ | vk::AccessFlags2::TRANSFER_READ,
                    )
                    .buffer(s.draws.buffer())
                    .size(vk::WHOLE_SIZE),
                vk::BufferMemoryBarrier2::default()
                    .src_stage_mask(vk::PipelineStageFlags2::COMPUTE_SHADER)
                    .src_access_mask(vk::AccessFlags2::SHADER_STORAGE_WRITE)
                    .dst_stage_mask(vk::PipelineStageFlags2::VERTEX_SHADER)
                    .dst_access_mask(vk::AccessFlags2::SHADER_STORAGE_READ)
                    .buffer(s.visible.buffer())
                    .size(vk::WHOLE_SIZE),
            ];
            device.cmd_pipeline_barrier2(
                cmd,
                &vk::DependencyInfo::default().buffer_memory_barriers(&to_draw),
            );
            // The counts, copied for the host to read after the frame's fence.
            let size = std::mem::size_of::<Draws>() as u64;
            let region = [vk::BufferCopy::default().size(size)];
            device.cmd_copy_buffer(cmd, s.draws.buffer(), s.counts.buffer(), &region);
            let written = (
                vk::PipelineStageFlags2::COPY,
                vk::AccessFlags2::TRANSFER_WRITE,
            );
            buffer::barrier_to_host(device, cmd, s.counts.buffer(), written);
        }
        Ok(())
    }

    /// Records the crowd's draws inside the caller's rendering scope (after [`CrowdPass::prepare`]
    /// in the same command buffer): one indirect draw per level of detail. `cell` is the
    /// ground's checker cell (the push constants are shared with lit.frag). Returns the draw
    /// calls.
    pub fn record(
        &self,
        cmd: vk::CommandBuffer,
        slot: usize,
        camera: &Camera,
        cell: f32,
    ) -> Result<u32> {
        let s = self.slot(slot)?;
        let device = &self.device;
        let mut push = view_push(
            &camera.view_for(self.depth),
            &camera.lighting(),
            self.color,
            cell,
        );
        for (l, lod) in self.lods.iter().enumerate() {
            let pipeline = if lod.closed {
                self.pipelines[0]
            } else {
                self.pipelines[1]
            };
            push.crowd = [(l * self.max_members) as u32, 0];
            self.bind(cmd, pipeline, &push, &[s.set], lod);
            // SAFETY: cmd is recording inside rendering, with the level bound above.
            unsafe {
                // one draw for every member at this level: the instance count is the
                // culling pass's, read by the GPU from the buffer it wrote.
                device.cmd_draw_indexed_indirect(
                    cmd,
                    s.draws.buffer(),
                    l as u64 * DRAW_STRIDE,
                    1,
                    DRAW_STRIDE as u32,
                );
            }
        }
        Ok(self.lods.len() as u32)
    }

    /// Pushes `push` and binds `pipeline`, `sets` (from set 0) and level `lod`'s buffers.
    pub(super) fn bind(
        &self,
        cmd: vk::CommandBuffer,
        pipeline: vk::Pipeline,
        push: &super::super::pipeline::PushConstants,
        sets: &[vk::DescriptorSet],
        lod: &LodMesh,
    ) {
        let device = &self.device;
        push_constants(device, cmd, self.layout, push);
        // SAFETY: cmd is recording inside rendering; the handles outlive the submission.
        unsafe {
            device.cmd_bind_pipeline(cmd, vk::PipelineBindPoint::GRAPHICS, pipeline);
            device.cmd_bind_descriptor_sets(
                cmd,
                vk::PipelineBindPoint::GRAPHICS,
                self.layout,
                0,
                sets,
                &[],
            );
            device.cmd_bind_vertex_buffers(cmd, 0, &[lod.vertices.buffer()], &[0]);
            device.cmd_bind_index_buffer(cmd, lod.indices.buffer(), 0, vk::IndexType::UINT32);
        }
    }

    /// What the culling decided for slot `slot`'s last frame; valid once its fence has
    /// signalled.
    pub fn counts(&self, slot: usize) -> Result<CrowdCounts> {
        let bytes = self.slot(slot)?.counts.mapped()?;
        let word =
            |i: usize| u32::from_ne_bytes([bytes[i], bytes[i + 1], bytes[i + 2], bytes[i + 3]]);
        let mut c = CrowdCounts {
            culled: word(CULLED_OFFSET as usize),
            shadow_only: word(SHADOW_ONLY_OFFSET as usize),
            ..CrowdCounts::default()
        };
        for l in 0..self.lods.len() {
            c.drawn[l] = word((l as u64 * DRAW_STRIDE + INSTANCE_COUNT_OFFSET) as usize);
        }
        Ok(c)
    }
}
