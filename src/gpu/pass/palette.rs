//! The per-frame work: one joint palette per frame slot (host-visible, persistently mapped),
//! written by [`SkinPass::write_palette`] as `world_from_joint` (rigid), `world_from_joint ×
//! joint_from_bind` (linear) or dual quaternions, or, for CPU skinning, every world-space
//! vertex. Read next: `record.rs` (the draws that read it).

use ash::vk;
use glam::Mat4;
use gpu_allocator::vulkan::Allocator;
use gpu_allocator::MemoryLocation;

use super::super::buffer::Buffer;
use super::super::{
    as_bytes, Error, Result, VkResultExt, DUALQUAT_BYTES, JOINT_BYTES, VERTEX_BYTES,
};
use super::upload::Mesh;
use super::{MeshId, SkinPass, Skinning};
use crate::mesh::blend::{self, BlendMode};
use crate::mesh::dualquat;
use crate::mesh::SkinVertex;

/// One frame slot's per-frame memory.
pub(super) struct Palette {
    /// The joint palette (`shaders/skin.vert` and `blend.vert`, set 0 binding 0): per joint
    /// `world_from_joint` (rigid), `world_from_joint × joint_from_bind` (linear) or its dual
    /// quaternion (dualquat). Sized for matrices, whatever the mode.
    pub(super) joints: Buffer,
    pub(super) set: vk::DescriptorSet,
    /// World-space vertices written by the CPU each frame (`Skinning::Cpu` only).
    pub(super) world_vertices: Option<Buffer>,
    /// With motion vectors: the previous frame's camera and a copy of its palette (set 3,
    /// `shaders/motion.glsl`; `motion.rs` says why a copy), and its set (null without).
    pub(super) motion: Option<Buffer>,
    pub(super) motion_set: vk::DescriptorSet,
    /// The mode the palette was last written for: drawing it in another is an error, not a
    /// picture of matrices read as dual quaternions.
    pub(super) written: Option<BlendMode>,
    /// What the uploaded mesh needs of this slot: joints, and (CPU skinning) vertices. An
    /// upload only records it; the slot's buffers are remade to fit when the slot is next
    /// written, after the host waited its fence, so no frame in flight loses its palette.
    pub(super) wanted: (usize, Option<usize>),
}

/// The uploaded mesh, if `joints` has one matrix per joint of it. (A function of the field, not
/// of the pass, so that the pass's other fields stay free to borrow.)
pub(super) fn mesh_for<'a>(mesh: &'a Option<Mesh>, joints: &[Mat4]) -> Result<&'a Mesh> {
    let mesh = mesh
        .as_ref()
        .ok_or_else(|| Error::Usage("a frame before upload_mesh".into()))?;
    if joints.len() != mesh.joint_count {
        return Err(Error::Usage(format!(
            "{} joint matrices for a mesh bound to {} joints",
            joints.len(),
            mesh.joint_count
        )));
    }
    Ok(mesh)
}

pub(crate) fn allocate_set(
    device: &ash::Device,
    pool: vk::DescriptorPool,
    layout: vk::DescriptorSetLayout,
) -> Result<vk::DescriptorSet> {
    let layouts = [layout];
    let alloc = vk::DescriptorSetAllocateInfo::default()
        .descriptor_pool(pool)
        .set_layouts(&layouts);
    // SAFETY: the caller's pool was sized for every set it allocates.
    Ok(unsafe { device.allocate_descriptor_sets(&alloc) }.vk("vkAllocateDescriptorSets")?[0])
}

/// Points a set's binding 0 (one storage buffer: a palette's joints, the shadow rasterizer's
/// depth bits) at `joints`. The set must not be in use.
pub(crate) fn point_set_at(device: &ash::Device, set: vk::DescriptorSet, joints: &Buffer) {
    let info = [vk::DescriptorBufferInfo::default()
        .buffer(joints.buffer())
        .range(vk::WHOLE_SIZE)];
    let write = [vk::WriteDescriptorSet::default()
        .dst_set(set)
        .dst_binding(0)
        .descriptor_type(vk::DescriptorType::STORAGE_BUFFER)
        .buffer_info(&info)];
    // SAFETY: callers only rewrite a set the GPU is not reading (fresh, or its slot's last frame
    // is done).
    unsafe { device.update_descriptor_sets(&write, &[]) };
}
impl SkinPass {
    /// Bytes one frame's palette takes in `mode` for the uploaded mesh: joints × 64 (a matrix
    /// each, rigid and linear) or joints × 32 (a dual quaternion each).
    pub fn palette_bytes(&self, mode: BlendMode) -> u64 {
        let joints = self.meshes[0].mesh.as_ref().map_or(0, |m| m.joint_count) as u64;
        joints
            * match mode {
                BlendMode::DualQuat => DUALQUAT_BYTES,
                _ => JOINT_BYTES,
            }
    }

    /// Remakes mesh `i`'s slot `slot` joint palette and, for CPU skinning, its world-space vertex buffer
    /// when they do not have the size the uploaded mesh needs (`Palette::wanted`). The host
    /// has waited the slot's fence ([`SkinPass::begin_slot`]): its buffers and set are free.
    pub(super) fn resize_palette(
        &mut self,
        allocator: &mut Allocator,
        i: usize,
        slot: usize,
    ) -> Result<()> {
        let device = &self.device;
        let palette = &mut self.meshes[i].palettes[slot];
        let (joint_count, cpu_vertices) = palette.wanted;
        let joint_bytes = (joint_count as u64 * JOINT_BYTES).max(JOINT_BYTES);
        if palette.joints.size() != joint_bytes {
            // A fresh buffer holds no palette: drawing it before write_palette is refused.
            palette.written = None;
            let joints = Buffer::new(
                device,
                allocator,
                &format!("frame {slot} joints"),
                joint_bytes,
                vk::BufferUsageFlags::STORAGE_BUFFER,
                MemoryLocation::CpuToGpu,
            )?;
            std::mem::replace(&mut palette.joints, joints).destroy(device, allocator);
            // The set is not in use: the slot's last frame is done.
            point_set_at(device, palette.set, &palette.joints);
        }
        super::motion::resize_motion(device, allocator, palette, slot, joint_count)?;
        let vertex_bytes = cpu_vertices.map(|n| (n as u64 * VERTEX_BYTES).max(VERTEX_BYTES));
        if palette.world_vertices.as_ref().map(|b| b.size()) != vertex_bytes {
            palette.written = None;
            if let Some(old) = palette.world_vertices.take() {
                old.destroy(device, allocator);
            }
            if let Some(bytes) = vertex_bytes {
                // Rewritten by the CPU every frame: CpuToGpu, like the joints.
                palette.world_vertices = Some(Buffer::new(
                    device,
                    allocator,
                    &format!("frame {slot} CPU-skinned vertices"),
                    bytes,
                    vk::BufferUsageFlags::VERTEX_BUFFER,
                    MemoryLocation::CpuToGpu,
                )?);
            }
        }
        Ok(())
    }

    /// Per frame, before recording slot `slot`: writes this frame's joint palette (GPU
    /// skinning) or its CPU-skinned vertices (CPU skinning); returns the bytes written.
    /// `joints` are world_from_joint matrices, one per joint of `upload_mesh` (ignored for
    /// `Skinning::Static`), whatever the [`BlendMode`]: the blended modes' palettes are made
    /// from them here.
    ///
    /// The GPU must be done with slot `slot`'s last submission (the host waited that frame's
    /// fence): this is also where the pass frees what one-time changes retired and remakes the
    /// slot's buffers for a new mesh, so `allocator` is the pass's.
    pub fn write_palette(
        &mut self,
        allocator: &mut Allocator,
        slot: usize,
        joints: &[Mat4],
    ) -> Result<u64> {
        self.write_mesh_palette(allocator, MeshId::FIRST, slot, joints)
    }

    /// [`SkinPass::write_palette`] for mesh `mesh` ([`SkinPass::add_mesh`]): its own pose,
    /// into its own palette of slot `slot`. Every mesh drawn in a frame is written for it.
    pub fn write_mesh_palette(
        &mut self,
        allocator: &mut Allocator,
        mesh: MeshId,
        slot: usize,
        joints: &[Mat4],
    ) -> Result<u64> {
        let i = self.index(mesh)?;
        match self.skinning {
            Skinning::Gpu => self.write_joints_of(allocator, i, slot, joints),
            // The same palette, read by skin.comp; then the slot's skin cache is pointed at
            // this frame's buffers (compute.rs).
            Skinning::Compute => {
                let bytes = self.write_joints_of(allocator, i, slot, joints)?;
                self.prepare_cache(allocator, i, slot)?;
                Ok(bytes)
            }
            Skinning::Cpu => {
                self.begin_slot(allocator, i, slot)?;
                self.write_cpu_skinned(i, slot, joints)
            }
            Skinning::Static => {
                self.begin_slot(allocator, i, slot)?;
                let state = &mut self.meshes[i];
                let slots = state.palettes.len();
                let palette = state.palettes.get_mut(slot).ok_or_else(|| {
                    Error::Usage(format!("frame slot {slot}, but the pass has {slots} slots"))
                })?;
                palette.written = Some(state.blend);
                Ok(0)
            }
        }
    }

    /// The palette for the blend mode into slot `slot`, whatever the [`Skinning`] (the capture
    /// always skins on the GPU). `joints`: world_from_joint, one per joint. The slot is free
    /// (see [`SkinPass::write_palette`]).
    pub(crate) fn write_joints(
        &mut self,
        allocator: &mut Allocator,
        slot: usize,
        joints: &[Mat4],
    ) -> Result<u64> {
        self.write_joints_of(allocator, 0, slot, joints)
    }

    /// [`SkinPass::write_joints`] for mesh `i`.
    fn write_joints_of(
        &mut self,
        allocator: &mut Allocator,
        i: usize,
        slot: usize,
        joints: &[Mat4],
    ) -> Result<u64> {
        // The joint count is checked before the slot is begun, so a wrong one changes nothing.
        mesh_for(&self.meshes[i].mesh, joints)?;
        self.begin_slot(allocator, i, slot)?;
        let state = &mut self.meshes[i];
        let mesh = mesh_for(&state.mesh, joints)?;
        let mode = state.blend;
        let blend = mesh.blend.as_ref();
        let palette = {
            let slots = state.palettes.len();
            state.palettes.get_mut(slot).ok_or_else(|| {
                Error::Usage(format!("frame slot {slot}, but the pass has {slots} slots"))
            })?
        };
        let mut bytes = match (mode, blend) {
            // POI 9: the whole per-frame upload of GPU skinning: 64 bytes per joint.
            (BlendMode::Rigid, _) => palette.joints.write(joints)?,
            (BlendMode::Linear, Some(b)) => {
                blend::linear_palette_into(joints, &b.joint_from_bind, &mut self.linear_scratch);
                palette.joints.write(&self.linear_scratch)?
            }
            // the dual quaternion palette is half the bytes: 32 per joint.
            (BlendMode::DualQuat, Some(b)) => {
                blend::linear_palette_into(joints, &b.joint_from_bind, &mut self.linear_scratch);
                dualquat::dualquat_palette_into(&self.linear_scratch, &mut self.dualquat_scratch);
                palette.joints.write(&self.dualquat_scratch)?
            }
            (_, None) => {
                return Err(Error::Usage(
                    "a blended mode without blended vertices (upload_blend)".into(),
                ))
            }
        };
        // Motion vectors: this slot also keeps the palette the frame before had (motion.rs).
        // The compute path keeps the previous *positions* instead (compute.rs): it reads only
        // the block's camera header, and no palette copy is written.
        if palette.motion.is_some() && self.skinning == Skinning::Gpu {
            let current = match mode {
                BlendMode::Rigid => as_bytes(joints),
                BlendMode::Linear => as_bytes(&self.linear_scratch),
                BlendMode::DualQuat => as_bytes(&self.dualquat_scratch),
            };
            bytes += super::motion::keep_previous(palette, &mut state.history, current, mode)?;
        }
        palette.written = Some(mode);
        Ok(bytes)
    }

    /// CPU skinning, as in the original article (and, for the blended modes, their CPU
    /// references): every vertex skinned here and all of them written; the (strongest) joint
    /// index rides along for `--color joints`.
    pub(super) fn write_cpu_skinned(
        &mut self,
        i: usize,
        slot: usize,
        joints: &[Mat4],
    ) -> Result<u64> {
        let state = &mut self.meshes[i];
        let mesh = mesh_for(&state.mesh, joints)?;
        self.world_scratch.clear();
        match (state.blend, mesh.blend.as_ref()) {
            (BlendMode::Rigid, _) => {
                self.world_scratch
                    .extend(mesh.cpu_vertices.iter().map(|v| SkinVertex {
                        position: crate::mesh::cpu_skin::skin_vertex(v, joints).to_array(),
                        joint: v.joint,
                    }));
            }
            (mode, Some(b)) => {
                blend::linear_palette_into(joints, &b.joint_from_bind, &mut self.linear_scratch);
                if mode == BlendMode::DualQuat {
                    dualquat::dualquat_palette_into(
                        &self.linear_scratch,
                        &mut self.dualquat_scratch,
                    );
                    dualquat::skin_dualquat_into(
                        &b.cpu_vertices,
                        &self.dualquat_scratch,
                        &mut self.blend_positions,
                    );
                } else {
                    blend::skin_linear_into(
                        &b.cpu_vertices,
                        &self.linear_scratch,
                        &mut self.blend_positions,
                    );
                }
                self.world_scratch
                    .extend(
                        self.blend_positions
                            .iter()
                            .zip(&b.cpu_vertices)
                            .map(|(p, v)| SkinVertex {
                                position: p.to_array(),
                                joint: v.joints[0] as u32,
                            }),
                    );
            }
            (_, None) => {
                return Err(Error::Usage(
                    "a blended mode without blended vertices (upload_blend)".into(),
                ))
            }
        }
        let mode = state.blend;
        let slots = state.palettes.len();
        let palette = state.palettes.get_mut(slot).ok_or_else(|| {
            Error::Usage(format!("frame slot {slot}, but the pass has {slots} slots"))
        })?;
        let bytes = match &mut palette.world_vertices {
            Some(b) => b.write(&self.world_scratch)?,
            None => return Err(Error::Usage("CPU skinning without its buffer".into())),
        };
        palette.written = Some(mode);
        Ok(bytes)
    }
}
