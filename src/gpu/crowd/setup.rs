//! What a crowd is made of ([`CrowdSetup`]: the path, the baked clips, the levels of detail) and
//! what a frame's culling decided ([`CrowdCounts`]), with the checks a level of detail passes
//! before it goes up. Read next: `layout.rs` (the sets and pipelines).

use ash::vk;
use glam::Mat4;
use gpu_allocator::vulkan::Allocator;

use super::super::buffer::{self, Buffer};
use super::super::{Error, Plain, Result};
use super::{CrowdPath, MAX_LODS};
use crate::crowd::Baked;
use crate::mesh::blend::{BlendMode, BlendVertex};
use crate::mesh::SkinVertex;

/// One level of detail's mesh: the same skeleton, fewer triangles.
#[derive(Clone, Copy, Debug)]
pub enum LodVertices<'a> {
    /// Joint-space vertices, one joint each ([`BlendMode::Rigid`]).
    Rigid(&'a [SkinVertex]),
    /// Bind-space vertices with four weighted joints (linear, dual quaternion).
    Blend(&'a [BlendVertex]),
}

/// One level of detail: its vertices and its triangle list.
#[derive(Clone, Copy, Debug)]
pub struct Lod<'a> {
    /// The mesh's vertices, in the form the crowd's mode skins.
    pub vertices: LodVertices<'a>,
    /// Three indices into `vertices` per triangle.
    pub indices: &'a [u32],
}

/// What a crowd pass is made for.
#[derive(Clone, Copy, Debug)]
pub struct CrowdSetup<'a> {
    /// How members get their poses: baked clips, or palettes the CPU computes each frame.
    pub path: CrowdPath,
    /// The clips, baked in the mode the members are skinned in (`baked.mode`). On the palettes
    /// path only the spheres and the clip table are used (the culling's bounds).
    pub baked: &'a Baked,
    /// Finest first, 1 to [`MAX_LODS`].
    pub lods: &'a [Lod<'a>],
    /// For the palettes path's linear and dual quaternion modes: every joint's inverse bind
    /// matrix (`Rig::joint_from_bind`).
    pub joint_from_bind: &'a [Mat4],
    /// The most members a frame may have.
    pub max_members: usize,
}

/// What the culling pass decided for one frame ([`CrowdPass::counts`](super::CrowdPass::counts)).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct CrowdCounts {
    /// Members drawn at each level of detail, finest first.
    pub drawn: [u32; MAX_LODS],
    /// Members left out: their bounding sphere lies outside the view.
    pub culled: u32,
    /// Of the culled, those drawn into the shadow map all the same: their shadow can reach
    /// into the view (0 without shadows).
    pub shadow_only: u32,
}

impl CrowdCounts {
    /// Members drawn, all levels of detail together.
    pub fn total_drawn(&self) -> u32 {
        self.drawn.iter().sum()
    }
}

/// A level's vertices of either kind, uploaded as a vertex buffer.
pub(super) trait VertexData {
    fn upload(
        &self,
        device: &ash::Device,
        allocator: &mut Allocator,
        queue: vk::Queue,
        pool: vk::CommandPool,
        name: &str,
    ) -> Result<Buffer>;
}

impl<V: Plain> VertexData for &[V] {
    fn upload(
        &self,
        device: &ash::Device,
        allocator: &mut Allocator,
        queue: vk::Queue,
        pool: vk::CommandPool,
        name: &str,
    ) -> Result<Buffer> {
        let vertex_use = (
            vk::PipelineStageFlags2::VERTEX_ATTRIBUTE_INPUT,
            vk::AccessFlags2::VERTEX_ATTRIBUTE_READ,
        );
        buffer::upload(
            device,
            allocator,
            queue,
            pool,
            name,
            self,
            vk::BufferUsageFlags::VERTEX_BUFFER,
            vertex_use,
        )
    }
}

/// Refuses a level of detail of the wrong kind for `mode`, or with indices or joints out of
/// range: on the GPU either would read past a buffer.
pub(super) fn check_lod(l: usize, lod: &Lod, mode: BlendMode, joints: usize) -> Result<()> {
    let (count, bad_joint) = match (lod.vertices, mode) {
        (LodVertices::Rigid(v), BlendMode::Rigid) => {
            (v.len(), v.iter().position(|v| v.joint as usize >= joints))
        }
        (LodVertices::Blend(v), BlendMode::Linear | BlendMode::DualQuat) => (
            v.len(),
            v.iter()
                .position(|v| v.joints.iter().any(|&j| j as usize >= joints)),
        ),
        _ => {
            return Err(Error::Usage(format!(
                "crowd level {l}: {} skinning needs {} vertices",
                mode.name(),
                if mode == BlendMode::Rigid {
                    "joint-space"
                } else {
                    "blended"
                }
            )))
        }
    };
    if let Some(v) = bad_joint {
        return Err(Error::InvalidMesh(format!(
            "crowd level {l}: vertex {v} is bound to a joint past the skeleton's {joints}"
        )));
    }
    if lod.indices.len() % 3 != 0 {
        return Err(Error::InvalidMesh(format!(
            "crowd level {l}: {} indices is not a whole number of triangles",
            lod.indices.len()
        )));
    }
    if let Some(i) = lod.indices.iter().position(|&i| i as usize >= count) {
        return Err(Error::InvalidMesh(format!(
            "crowd level {l}: index {i} is past the {count} vertices"
        )));
    }
    Ok(())
}
