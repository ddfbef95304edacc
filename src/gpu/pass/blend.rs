//! The blended modes (linear and dual quaternion): their bind-space vertices and inverse bind
//! matrices ([`SkinPass::upload_blend`]), the choice of mode, and the bones overlay moved into
//! bind space for them. Read next: `overlay.rs` (the bones overlay).

use ash::vk;
use glam::{Mat4, Vec3};
use gpu_allocator::vulkan::Allocator;

use super::super::buffer;
use super::super::{Error, Result, VERTEX_BYTES};
use super::upload::BlendMesh;
use super::{MeshId, SecondInfluences, SkinPass, Skinning};
use crate::mesh::blend::{self, BlendMode, BlendVertex};

impl SkinPass {
    /// Uploads, once, the uploaded mesh's vertices for the blended modes: `vertices` in bind
    /// space with up to four weighted joints each (one per vertex of [`SkinPass::upload_mesh`],
    /// in the same order; the triangles are shared), and `joint_from_bind`, the inverse of every
    /// joint's bind-pose matrix (in the frame `write_palette`'s matrices are in). Makes the
    /// blended modes' pipelines on first use. A one-time step; what it replaces is retired. Refuses a
    /// joint index past the skeleton, a vertex count other than the mesh's, and weights that do
    /// not sum to 1 (`unorm16` codes summing to 65535).
    pub fn upload_blend(
        &mut self,
        allocator: &mut Allocator,
        vertices: &[BlendVertex],
        joint_from_bind: &[Mat4],
    ) -> Result<()> {
        self.upload_blend_for(MeshId::FIRST, allocator, vertices, joint_from_bind)
    }

    /// [`SkinPass::upload_blend`] for mesh `mesh` ([`SkinPass::add_mesh`]).
    pub fn upload_blend_for(
        &mut self,
        mesh: MeshId,
        allocator: &mut Allocator,
        vertices: &[BlendVertex],
        joint_from_bind: &[Mat4],
    ) -> Result<()> {
        self.upload_blend_with(mesh, allocator, vertices, None, joint_from_bind)
    }

    /// [`SkinPass::upload_blend`] with **eight influences** a vertex, for the compute path
    /// ([`Skinning::Compute`] only: the vertex shaders read four): the first four in
    /// `vertices`, influences 4..7 in `second` (one per vertex; glTF's `JOINTS_1`/`WEIGHTS_1`),
    /// all eight `unorm16` codes summing to 65535, the first the largest
    /// ([`crate::mesh::blend8::Influences8::pack`] makes them). Linear and dual quaternion
    /// skinning then blend all eight (`shaders/skin.comp`'s `EIGHT` variants).
    pub fn upload_blend8(
        &mut self,
        allocator: &mut Allocator,
        vertices: &[BlendVertex],
        second: &[SecondInfluences],
        joint_from_bind: &[Mat4],
    ) -> Result<()> {
        if self.skinning != Skinning::Compute {
            return Err(Error::Usage(
                "eight influences a vertex are read by the compute path only (Skinning::Compute)"
                    .into(),
            ));
        }
        if second.len() != vertices.len() {
            return Err(Error::InvalidMesh(format!(
                "{} second influence sets for {} blended vertices",
                second.len(),
                vertices.len()
            )));
        }
        self.upload_blend_with(
            MeshId::FIRST,
            allocator,
            vertices,
            Some(second),
            joint_from_bind,
        )
    }

    fn upload_blend_with(
        &mut self,
        mesh: MeshId,
        allocator: &mut Allocator,
        vertices: &[BlendVertex],
        second: Option<&[SecondInfluences]>,
        joint_from_bind: &[Mat4],
    ) -> Result<()> {
        let m = self.index(mesh)?;
        let mesh = self.meshes[m]
            .mesh
            .as_ref()
            .ok_or_else(|| Error::Usage("upload_blend before upload_mesh".into()))?;
        let (count, joint_count) = (
            (mesh.gpu.vertices.size() / VERTEX_BYTES) as usize,
            mesh.joint_count,
        );
        if vertices.len() != count {
            return Err(Error::InvalidMesh(format!(
                "{} blended vertices for a mesh of {count} vertices",
                vertices.len()
            )));
        }
        if joint_from_bind.len() != joint_count {
            return Err(Error::InvalidMesh(format!(
                "{} inverse bind matrices for a mesh bound to {joint_count} joints",
                joint_from_bind.len()
            )));
        }
        let none = SecondInfluences::default();
        for (i, v) in vertices.iter().enumerate() {
            let s = second.and_then(|s| s.get(i)).unwrap_or(&none);
            let joints = v
                .joints
                .iter()
                .chain(second.map_or(&[][..], |_| &s.joints[..]));
            if let Some(&j) = joints.into_iter().find(|&&j| j as usize >= joint_count) {
                // as in the rigid path, an out-of-range joint would read past the palette.
                return Err(Error::InvalidMesh(format!(
                    "vertex {i} is bound to joint {j}, but the skeleton has {joint_count} joints"
                )));
            }
            let sum: u32 = v.weights.iter().chain(&s.weights).map(|&w| w as u32).sum();
            if sum != blend::UNORM16_ONE as u32 {
                return Err(Error::InvalidMesh(format!(
                    "vertex {i}'s weights sum to {sum}/65535, not 1"
                )));
            }
            // blend.vert's dual quaternion blend leans on the first weight being the largest
            // (so at least 1/4, and the blend's length never 0): strongest first.
            if v.weights[1..]
                .iter()
                .chain(&s.weights)
                .any(|&w| w > v.weights[0])
            {
                return Err(Error::InvalidMesh(format!(
                    "vertex {i}'s weights {:?} are not strongest first",
                    v.weights
                )));
            }
        }
        self.pipelines
            .ensure_blend(&self.device, BlendMode::Linear)?;
        self.pipelines
            .ensure_blend(&self.device, BlendMode::DualQuat)?;
        if let Some(old) = self.meshes[m].mesh.as_mut().and_then(|m| m.blend.take()) {
            if let Some(s) = old.second {
                self.retire(s);
            }
            self.retire(old.vertices);
        }
        // Until the new ones are up, the mesh is rigid, and every palette is stale: new
        // inverse bind matrices change what a blended palette means.
        self.meshes[m].blend = BlendMode::Rigid;
        if m == 0 {
            if let Some(old) = self.blend_bones.take() {
                self.retire_uploaded(old);
            }
        }
        for p in &mut self.meshes[m].palettes {
            p.written = None;
        }
        // the blended vertices (bind space, four joints and weights) go up once, like the
        // joint-space ones; per frame only the palette changes, in every mode.
        let (storage, stages, access) = self.compute_reads();
        let buffer = buffer::upload(
            &self.device,
            allocator,
            self.queue,
            self.upload_pool,
            "blended mesh vertices",
            vertices,
            vk::BufferUsageFlags::VERTEX_BUFFER | storage,
            (
                vk::PipelineStageFlags2::VERTEX_ATTRIBUTE_INPUT | stages,
                vk::AccessFlags2::VERTEX_ATTRIBUTE_READ | access,
            ),
        )?;
        let second = match second {
            Some(s) => match buffer::upload(
                &self.device,
                allocator,
                self.queue,
                self.upload_pool,
                "second influences",
                s,
                storage,
                (stages, access),
            ) {
                Ok(b) => Some(b),
                Err(e) => {
                    buffer.destroy(&self.device, allocator);
                    return Err(e);
                }
            },
            None => None,
        };
        let skinning = self.skinning;
        if let Some(mesh) = self.meshes[m].mesh.as_mut() {
            mesh.blend = Some(BlendMesh {
                vertices: buffer,
                joint_from_bind: joint_from_bind.to_vec(),
                cpu_vertices: if skinning == Skinning::Cpu {
                    vertices.to_vec()
                } else {
                    Vec::new()
                },
                second,
            });
        }
        // The bones overlay rides on the first mesh's palette.
        if m == 0 {
            self.upload_blend_bones(allocator)?;
        }
        Ok(())
    }

    /// Chooses how the mesh is skinned from the next `write_palette` on. The blended modes
    /// need [`SkinPass::upload_blend`] first. Cheap: the pipelines and vertices are made already.
    pub fn set_blend(&mut self, mode: BlendMode) -> Result<()> {
        self.set_mesh_blend(MeshId::FIRST, mode)
    }

    /// [`SkinPass::set_blend`] for mesh `mesh`: each mesh has its own mode.
    pub fn set_mesh_blend(&mut self, mesh: MeshId, mode: BlendMode) -> Result<()> {
        let m = self.index(mesh)?;
        let has_blend = self.meshes[m]
            .mesh
            .as_ref()
            .is_some_and(|m| m.blend.is_some());
        if mode != BlendMode::Rigid && !has_blend {
            return Err(Error::Usage(format!(
                "blend mode {}: the mesh has no blended vertices (upload_blend first)",
                mode.name()
            )));
        }
        if mode != BlendMode::Rigid && self.skinning.is_static() {
            return Err(Error::Usage(
                "a Skinning::Static mesh is drawn as uploaded; it has no blend mode".into(),
            ));
        }
        self.meshes[m].blend = mode;
        Ok(())
    }

    /// The first mesh's blend mode.
    pub fn blend(&self) -> BlendMode {
        self.meshes[0].blend
    }

    /// The bones overlay for the blended modes, whose palette takes bind-space points: each line
    /// end moved out of its joint's space by the joint's bind matrix (the inverse of
    /// `joint_from_bind`), with its one joint at weight 1, so that linear and dual quaternion
    /// skinning carry it exactly as the rigid palette carries the joint-space end.
    pub(super) fn upload_blend_bones(&mut self, allocator: &mut Allocator) -> Result<()> {
        if let Some(old) = self.blend_bones.take() {
            self.retire_uploaded(old);
        }
        let Some(blend) = self.meshes[0].mesh.as_ref().and_then(|m| m.blend.as_ref()) else {
            return Ok(());
        };
        if self.bone_lines.is_empty() {
            return Ok(());
        }
        let bind_from_joint: Vec<Mat4> =
            blend.joint_from_bind.iter().map(|m| m.inverse()).collect();
        let mut lines = Vec::with_capacity(self.bone_lines.len());
        for v in &self.bone_lines {
            let Some(m) = bind_from_joint.get(v.joint as usize) else {
                return Err(Error::InvalidMesh(format!(
                    "a bone end is bound to joint {}, but the skeleton has {} joints",
                    v.joint,
                    bind_from_joint.len()
                )));
            };
            let bind = m.transform_point3(Vec3::from(v.position));
            let one = crate::mesh::bind::VertexWeights::rigid(v.joint);
            lines.push(BlendVertex::new(bind, &one).map_err(Error::InvalidMesh)?);
        }
        let indices: Vec<u32> = (0..lines.len() as u32).collect();
        self.blend_bones = Some(self.upload_pair(allocator, "blended bones", &lines, &indices)?);
        Ok(())
    }
}
