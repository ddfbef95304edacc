//! The mesh goes up once: the device-local buffers ([`Uploaded`], [`Mesh`]), the checks an
//! upload makes before the GPU could read past anything, and the staging copies. Read next:
//! `blend.rs` (the blended modes' vertices), then `retire.rs` (what an upload replaces).

use ash::vk;
use glam::Mat4;
use gpu_allocator::vulkan::Allocator;

use super::super::buffer::{self, Buffer};
use super::super::{Error, Result, JOINT_BYTES, VERTEX_BYTES};
use super::{closed_and_consistent, MeshId, SkinPass, Skinning};
use crate::mesh::blend::{BlendMode, BlendVertex};
use crate::mesh::SkinVertex;

/// An indexed mesh in device-local memory.
pub(super) struct Uploaded {
    pub(super) vertices: Buffer,
    pub(super) indices: Buffer,
    pub(super) index_count: u32,
    /// A closed, consistently wound mesh: its back faces may be culled.
    pub(super) closed: bool,
}

impl Uploaded {
    pub(super) fn destroy(self, device: &ash::Device, allocator: &mut Allocator) {
        self.indices.destroy(device, allocator);
        self.vertices.destroy(device, allocator);
    }
}

/// The blended modes' mesh ([`SkinPass::upload_blend`]).
pub(super) struct BlendMesh {
    /// Bind-space vertices with four joints and weights, device-local.
    pub(super) vertices: Buffer,
    /// Per joint, the inverse of its bind-pose matrix: folded into the palette per frame.
    pub(super) joint_from_bind: Vec<Mat4>,
    /// The vertices, kept for `Skinning::Cpu`.
    pub(super) cpu_vertices: Vec<BlendVertex>,
    /// Influences 4..7 per vertex (`JOINTS_1`/`WEIGHTS_1`), device-local: read by the compute
    /// path's eight-influence blends only ([`SkinPass::upload_blend8`]).
    pub(super) second: Option<Buffer>,
}

/// The mesh as uploaded.
pub(super) struct Mesh {
    /// Joint-space (or, for `Skinning::Static`, world-space) vertices, device-local.
    pub(super) gpu: Uploaded,
    pub(super) joint_count: usize,
    /// The joint-space vertices, kept for `Skinning::Cpu`.
    pub(super) cpu_vertices: Vec<SkinVertex>,
    /// The indices, kept to unpack the derivative path's per-vertex capture into corners.
    pub(super) cpu_indices: Vec<u32>,
    /// For the linear and dual quaternion modes.
    pub(super) blend: Option<BlendMesh>,
}

impl Mesh {
    pub(super) fn destroy(self, device: &ash::Device, allocator: &mut Allocator) {
        if let Some(b) = self.blend {
            if let Some(s) = b.second {
                s.destroy(device, allocator);
            }
            b.vertices.destroy(device, allocator);
        }
        self.gpu.destroy(device, allocator);
    }
}
impl SkinPass {
    /// (vertices, triangles, joints) of the uploaded mesh; zeros before `upload_mesh`.
    pub fn mesh_size(&self) -> (usize, usize, usize) {
        match &self.meshes[0].mesh {
            Some(m) => (
                (m.gpu.vertices.size() / VERTEX_BYTES) as usize,
                m.gpu.index_count as usize / 3,
                m.joint_count,
            ),
            None => (0, 0, 0),
        }
    }

    /// Uploads the mesh once: `vertices` in their joints' spaces (world space for
    /// `Skinning::Static`), `indices` three per counter-clockwise triangle, `joint_count` the
    /// skeleton's size (each slot's palette is resized when the slot is next written). Refuses more joints than
    /// the device allows, joint or vertex indices out of range. A one-time step that may come
    /// while frames are in flight: the buffers it replaces are retired (see the module docs).
    pub fn upload_mesh(
        &mut self,
        allocator: &mut Allocator,
        vertices: &[SkinVertex],
        indices: &[u32],
        joint_count: usize,
    ) -> Result<()> {
        self.replace_mesh(MeshId::FIRST, allocator, vertices, indices, joint_count)
    }

    /// [`SkinPass::upload_mesh`] for mesh `mesh`: its vertices, indices and skeleton replaced
    /// (what it had is retired), back to rigid until its blended vertices come. The bones
    /// overlay belongs to the first mesh.
    pub fn replace_mesh(
        &mut self,
        mesh: MeshId,
        allocator: &mut Allocator,
        vertices: &[SkinVertex],
        indices: &[u32],
        joint_count: usize,
    ) -> Result<()> {
        let m = self.index(mesh)?;
        let max_joints = self.max_joints();
        if joint_count as u64 > max_joints {
            return Err(Error::TooManyJoints {
                joints: joint_count,
                bytes: joint_count as u64 * JOINT_BYTES,
                max_joints,
                max_bytes: self.max_storage_buffer_range,
                device: self.device_name.clone(),
            });
        }
        if indices.len() % 3 != 0 {
            return Err(Error::InvalidMesh(format!(
                "{} indices is not a whole number of triangles",
                indices.len()
            )));
        }
        if let Some((i, &v)) = indices
            .iter()
            .enumerate()
            .find(|(_, &v)| v as usize >= vertices.len())
        {
            return Err(Error::InvalidMesh(format!(
                "index {i} is {v}, but there are {} vertices",
                vertices.len()
            )));
        }
        if !self.skinning.is_static() {
            if let Some((i, v)) = vertices
                .iter()
                .enumerate()
                .find(|(_, v)| v.joint as usize >= joint_count)
            {
                // an out-of-range joint would read past the joint palette on the GPU.
                return Err(Error::InvalidMesh(format!(
                    "vertex {i} is bound to joint {}, but the skeleton has {joint_count} joints",
                    v.joint
                )));
            }
        }
        if indices.len() > u32::MAX as usize {
            return Err(Error::InvalidMesh("more than 2³² indices".into()));
        }

        // POI 6: the joint-space vertices go to device-local memory once; frames never touch them.
        let gpu = self.upload_pair(allocator, "mesh", vertices, indices)?;
        // The old mesh may still be read by frames in flight: retired, not destroyed.
        if let Some(old) = self.meshes[m].mesh.take() {
            self.retire_mesh(old);
        }
        // A new mesh drops the old one's blended vertices: back to rigid until upload_blend.
        self.meshes[m].blend = BlendMode::Rigid;
        if m == 0 {
            if let Some(old) = self.blend_bones.take() {
                self.retire_uploaded(old);
            }
            // An overlay made for another skeleton would read past the new palette: it goes.
            if self
                .bone_lines
                .iter()
                .any(|v| v.joint as usize >= joint_count)
            {
                self.drop_bones();
            }
        }
        // Every palette is stale, and is remade to the new size when its slot is next written.
        let cpu_vertices = (self.skinning == Skinning::Cpu).then_some(vertices.len());
        for p in &mut self.meshes[m].palettes {
            p.written = None;
            p.wanted = (joint_count, cpu_vertices);
        }
        self.meshes[m].mesh = Some(Mesh {
            gpu,
            joint_count,
            cpu_vertices: if self.skinning == Skinning::Cpu {
                vertices.to_vec()
            } else {
                Vec::new()
            },
            cpu_indices: indices.to_vec(),
            blend: None,
        });
        Ok(())
    }

    /// What the compute path adds to a mesh buffer's upload: storage-buffer usage, and its
    /// readers (skin.comp, face_normals.comp and cache.vert read vertices and indices as
    /// storage buffers) in the copy's barrier. Nothing on the other paths.
    pub(super) fn compute_reads(
        &self,
    ) -> (
        vk::BufferUsageFlags,
        vk::PipelineStageFlags2,
        vk::AccessFlags2,
    ) {
        if self.skinning == Skinning::Compute {
            (
                vk::BufferUsageFlags::STORAGE_BUFFER,
                vk::PipelineStageFlags2::COMPUTE_SHADER | vk::PipelineStageFlags2::VERTEX_SHADER,
                vk::AccessFlags2::SHADER_STORAGE_READ,
            )
        } else {
            Default::default()
        }
    }

    pub(super) fn upload_pair<V: super::super::Plain>(
        &mut self,
        allocator: &mut Allocator,
        name: &str,
        vertices: &[V],
        indices: &[u32],
    ) -> Result<Uploaded> {
        let device = &self.device;
        let (storage, stages, access) = self.compute_reads();
        let vertex_use = (
            vk::PipelineStageFlags2::VERTEX_ATTRIBUTE_INPUT | stages,
            vk::AccessFlags2::VERTEX_ATTRIBUTE_READ | access,
        );
        let index_use = (
            vk::PipelineStageFlags2::INDEX_INPUT | stages,
            vk::AccessFlags2::INDEX_READ | access,
        );
        let v = buffer::upload(
            device,
            allocator,
            self.queue,
            self.upload_pool,
            &format!("{name} vertices"),
            vertices,
            vk::BufferUsageFlags::VERTEX_BUFFER | storage,
            vertex_use,
        )?;
        let i = buffer::upload(
            device,
            allocator,
            self.queue,
            self.upload_pool,
            &format!("{name} indices"),
            indices,
            vk::BufferUsageFlags::INDEX_BUFFER | storage,
            index_use,
        );
        // two-sided unless closed: culling back faces only hides what the depth test would
        // hide anyway when every edge has a neighbour wound the other way.
        let closed = closed_and_consistent(indices);
        match i {
            Ok(i) => Ok(Uploaded {
                vertices: v,
                indices: i,
                index_count: indices.len() as u32,
                closed,
            }),
            Err(e) => {
                v.destroy(device, allocator);
                Err(e)
            }
        }
    }
}
