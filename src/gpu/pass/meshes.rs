//! Several meshes on one pass: each mesh ([`MeshId`]) has its own vertices, indices, blended
//! vertices, blend mode, closed-mesh cull rule and, per frame slot, its own joint palette and
//! descriptor set (from a descriptor pool of its own, so that adding a mesh never touches the
//! sets a frame in flight reads). The first mesh ([`MeshId::FIRST`]) always exists: the
//! single-mesh calls (`upload_mesh`, `write_palette`, `record` ...) are about it. Meshes are
//! added and replaced, never removed, so a pool lives as long as the pass. Read next:
//! `closed.rs` (when a mesh's back faces may be culled), the last file of the pass.

use ash::vk;
use gpu_allocator::vulkan::Allocator;
use gpu_allocator::MemoryLocation;

use super::super::buffer::Buffer;
use super::super::{Error, Result, VkResultExt, JOINT_BYTES};
use super::palette::{allocate_set, point_set_at, Palette};
use super::upload::Mesh;
use super::SkinPass;
use crate::mesh::blend::BlendMode;
use crate::mesh::SkinVertex;

/// Which of the pass's meshes: returned by [`SkinPass::add_mesh`]; [`MeshId::FIRST`] is the one
/// the single-mesh calls use.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct MeshId(pub(super) usize);

impl MeshId {
    /// The mesh [`SkinPass::upload_mesh`], [`SkinPass::write_palette`] and
    /// [`SkinPass::record`] are about.
    pub const FIRST: MeshId = MeshId(0);
}

/// One mesh and what it needs per frame slot.
pub(super) struct MeshState {
    /// `None` until its first upload (the first mesh, before `upload_mesh`).
    pub(super) mesh: Option<Mesh>,
    /// One per frame slot.
    pub(super) palettes: Vec<Palette>,
    pub(super) blend: BlendMode,
    /// Motion vectors: the last palette written, to be the next frame's previous one.
    pub(super) history: super::motion::History,
    /// The palettes' descriptor sets come from here (`frames` sets, twice that with motion
    /// vectors).
    pool: vk::DescriptorPool,
}

impl MeshState {
    /// A descriptor pool of `frames` sets and, per frame slot, a one-joint palette pointed at by
    /// its set (resized when the slot is written after an upload). Frees what it made on error.
    pub(super) fn new(
        device: &ash::Device,
        allocator: &mut Allocator,
        joints_layout: vk::DescriptorSetLayout,
        frames: usize,
        motion: bool,
    ) -> Result<MeshState> {
        // With motion vectors each slot has a second set (set 3) of the joint set's shape.
        let sets = frames as u32 * if motion { 2 } else { 1 };
        let sizes = [vk::DescriptorPoolSize::default()
            .ty(vk::DescriptorType::STORAGE_BUFFER)
            .descriptor_count(sets)];
        let info = vk::DescriptorPoolCreateInfo::default()
            .max_sets(sets)
            .pool_sizes(&sizes);
        // SAFETY: a valid create-info.
        let pool =
            unsafe { device.create_descriptor_pool(&info, None) }.vk("vkCreateDescriptorPool")?;
        let mut state = MeshState {
            mesh: None,
            palettes: Vec::with_capacity(frames),
            blend: BlendMode::Rigid,
            history: super::motion::History::default(),
            pool,
        };
        if let Err(e) = state.make_palettes(device, allocator, joints_layout, frames, motion) {
            state.destroy(device, allocator);
            return Err(e);
        }
        Ok(state)
    }

    fn make_palettes(
        &mut self,
        device: &ash::Device,
        allocator: &mut Allocator,
        joints_layout: vk::DescriptorSetLayout,
        frames: usize,
        motion: bool,
    ) -> Result<()> {
        for slot in 0..frames {
            // POI 7: joint matrices change every frame, so they live in CpuToGpu memory, mapped
            // for the pass's whole life, one palette per frame in flight, so the CPU writes frame
            // N+1's while the GPU still reads frame N's; std430 lays a mat4 out as 64 bytes, the
            // same as glam::Mat4.
            let joints = Buffer::new(
                device,
                allocator,
                &format!("frame {slot} joints"),
                JOINT_BYTES,
                vk::BufferUsageFlags::STORAGE_BUFFER,
                MemoryLocation::CpuToGpu,
            )?;
            let set = match allocate_set(device, self.pool, joints_layout) {
                Ok(s) => s,
                Err(e) => {
                    joints.destroy(device, allocator);
                    return Err(e);
                }
            };
            point_set_at(device, set, &joints);
            self.palettes.push(Palette {
                joints,
                set,
                world_vertices: None,
                motion: None,
                motion_set: vk::DescriptorSet::null(),
                written: None,
                wanted: (1, None),
            });
            if motion {
                let last = self.palettes.len() - 1;
                let motion_set = allocate_set(device, self.pool, joints_layout)?;
                let palette = &mut self.palettes[last];
                palette.motion_set = motion_set;
                super::motion::resize_motion(device, allocator, palette, slot, 1)?;
            }
        }
        Ok(())
    }

    /// Frees the mesh, the palettes and the pool (its sets with it). Nothing may use them.
    pub(super) fn destroy(self, device: &ash::Device, allocator: &mut Allocator) {
        if let Some(m) = self.mesh {
            m.destroy(device, allocator);
        }
        for p in self.palettes.into_iter().rev() {
            if let Some(b) = p.world_vertices {
                b.destroy(device, allocator);
            }
            if let Some(b) = p.motion {
                b.destroy(device, allocator);
            }
            p.joints.destroy(device, allocator);
        }
        // SAFETY: the caller says no submitted frame uses the sets; a null pool is ignored.
        unsafe { device.destroy_descriptor_pool(self.pool, None) };
    }
}

impl SkinPass {
    /// Adds a mesh beside the others, with its own palettes per frame slot: `vertices`,
    /// `indices` and `joint_count` as for [`SkinPass::upload_mesh`] (the checks are the same).
    /// Give it its blended vertices with [`SkinPass::upload_blend_for`], its pose each frame with
    /// [`SkinPass::write_mesh_palette`], and draw it with [`SkinPass::record_mesh`]. A one-time
    /// step, allowed while frames are in flight: nothing they read is touched.
    pub fn add_mesh(
        &mut self,
        allocator: &mut Allocator,
        vertices: &[SkinVertex],
        indices: &[u32],
        joint_count: usize,
    ) -> Result<MeshId> {
        let state = MeshState::new(
            &self.device,
            allocator,
            self.pipelines.joints_layout,
            self.frames,
            self.motion,
        )?;
        self.meshes.push(state);
        let id = MeshId(self.meshes.len() - 1);
        if let Err(e) = self.replace_mesh(id, allocator, vertices, indices, joint_count) {
            // Never drawn: no frame can have read it.
            if let Some(state) = self.meshes.pop() {
                state.destroy(&self.device, allocator);
            }
            return Err(e);
        }
        Ok(id)
    }

    /// How many meshes the pass has (the first counts once uploaded).
    pub fn mesh_count(&self) -> usize {
        self.meshes.iter().filter(|m| m.mesh.is_some()).count()
    }

    /// The index of `id` in `meshes`, or a usage error for an id of another pass.
    pub(super) fn index(&self, id: MeshId) -> Result<usize> {
        if id.0 < self.meshes.len() {
            Ok(id.0)
        } else {
            Err(Error::Usage(format!(
                "mesh {} of a pass with {} meshes",
                id.0,
                self.meshes.len()
            )))
        }
    }
}
