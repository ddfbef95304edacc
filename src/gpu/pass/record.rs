//! Recording into the host's command buffer, inside its rendering scope: which pipeline, sets
//! and buffers each draw binds ([`Draw`]), the push constants (`shaders/common.glsl`'s
//! `Push`), the layouts a host needs to bind around the pass, and [`SkinPass::record_view`].
//! Read next: `capture.rs` (the same draw with rasterization off).

use ash::vk;

use super::super::camera::Camera;
use super::super::pipeline::{ColorMode, PushConstants, SkinnedPipelines};
use super::super::{as_bytes, Error, Result};
use super::upload::Mesh;
use super::{DepthConvention, Lighting, MeshId, SkinPass, Skinning, View};
use crate::mesh::blend::BlendMode;

/// A draw: a pipeline, the sets it reads, and an indexed mesh.
#[derive(Clone, Copy, Debug)]
pub(super) struct Draw {
    pub(super) pipeline: vk::Pipeline,
    /// Descriptor sets bound from set 0 (empty for the static pipeline); set 3 is the motion
    /// block (`motion.rs`), set 2 is never the pass's.
    pub(super) sets: [Option<vk::DescriptorSet>; 4],
    pub(super) vertex_buffer: vk::Buffer,
    pub(super) index_buffer: vk::Buffer,
    pub(super) index_count: u32,
}

impl Draw {
    /// Binds the pipeline, the descriptor sets and the vertex and index buffers.
    pub(super) fn bind(
        &self,
        device: &ash::Device,
        cmd: vk::CommandBuffer,
        layout: vk::PipelineLayout,
    ) {
        // SAFETY: cmd is recording; every handle outlives the submission.
        unsafe {
            device.cmd_bind_pipeline(cmd, vk::PipelineBindPoint::GRAPHICS, self.pipeline);
            for (i, set) in self.sets.iter().enumerate() {
                if let Some(set) = set {
                    device.cmd_bind_descriptor_sets(
                        cmd,
                        vk::PipelineBindPoint::GRAPHICS,
                        layout,
                        i as u32,
                        &[*set],
                        &[],
                    );
                }
            }
            device.cmd_bind_vertex_buffers(cmd, 0, &[self.vertex_buffer], &[0]);
            device.cmd_bind_index_buffer(cmd, self.index_buffer, 0, vk::IndexType::UINT32);
        }
    }

    /// Draws the bound mesh once.
    pub(super) fn draw(&self, device: &ash::Device, cmd: vk::CommandBuffer) {
        // SAFETY: cmd is recording inside rendering, with `bind` done.
        unsafe { device.cmd_draw_indexed(cmd, self.index_count, 1, 0, 0, 0) };
    }
}

/// Pushes the constants every stage reads (`shaders/common.glsl`'s `Push`).
pub(crate) fn push_constants(
    device: &ash::Device,
    cmd: vk::CommandBuffer,
    layout: vk::PipelineLayout,
    push: &PushConstants,
) {
    // SAFETY: cmd is recording; the range matches the pipeline layout's.
    unsafe {
        device.cmd_push_constants(
            cmd,
            layout,
            vk::ShaderStageFlags::VERTEX | vk::ShaderStageFlags::FRAGMENT,
            0,
            as_bytes(std::slice::from_ref(push)),
        );
    }
}

/// The push constants for `view` and `lights`, the colour mode and the ground's checker cell
/// (`shaders/common.glsl`'s `Push`); the crowd fields 0.
pub(crate) fn view_push(
    view: &View,
    lights: &Lighting,
    color: ColorMode,
    cell: f32,
) -> PushConstants {
    PushConstants {
        clip_from_world: view.clip_from_world.to_cols_array(),
        key_light: lights.key.extend(lights.key_strength).to_array(),
        fill_light: lights.fill.extend(lights.fill_strength).to_array(),
        up_cell: view.up.extend(cell).to_array(),
        ambient: lights.ambient,
        color_mode: match color {
            ColorMode::Clay => 0,
            ColorMode::Joints => 1,
        },
        crowd: [0; 2],
    }
}
/// One mesh's draw and what the bones overlay after it needs ([`SkinPass::record_bones`]).
pub(super) struct Figure {
    pub(super) draw: Draw,
    /// The blended modes' pipelines and vertices (`None`: rigid).
    pub(super) blended: Option<(SkinnedPipelines, vk::Buffer)>,
    /// The palette's set (the bones overlay reads it).
    pub(super) palette_set: vk::DescriptorSet,
}

impl SkinPass {
    pub(super) fn push_constants(&self, view: &View, lights: &Lighting) -> PushConstants {
        // The cell is the checker ground's (lit.frag's ground branch): not the pass's to draw.
        view_push(view, lights, self.color, 1.0)
    }

    /// The descriptor set layouts of the pass's pipelines: set 0, the joint palette (one
    /// storage buffer at binding 0, vertex stage), and set 1, the derivative path's capture
    /// buffer (the same shape). For a host that binds its own sets around the pass's draws or
    /// makes pipelines compatible with its layout.
    pub fn descriptor_set_layouts(&self) -> [vk::DescriptorSetLayout; 2] {
        [self.pipelines.joints_layout, self.pipelines.capture_layout]
    }

    /// The pipeline layout of every pipeline the pass binds: the two sets of
    /// [`SkinPass::descriptor_set_layouts`], set 2 ([`SkinPass::shadow_set_layout`], read
    /// only by a pass made with shadows), with motion vectors
    /// ([`super::PassOptions::motion_vectors`]) also set 3, the motion block (a storage buffer
    /// at binding 0, vertex stage: set 0's shape), and [`SkinPass::push_constant_range`].
    pub fn pipeline_layout(&self) -> vk::PipelineLayout {
        self.pipelines.layout
    }

    /// The push-constant range of [`SkinPass::pipeline_layout`]: 128 bytes
    /// (`shaders/common.glsl`'s `Push`), vertex and fragment stages. [`SkinPass::record`]
    /// overwrites it: push yours again after it.
    pub fn push_constant_range(&self) -> vk::PushConstantRange {
        vk::PushConstantRange::default()
            .stage_flags(vk::ShaderStageFlags::VERTEX | vk::ShaderStageFlags::FRAGMENT)
            .size(std::mem::size_of::<PushConstants>() as u32)
    }

    /// The depth convention the pass was made for.
    pub fn depth_convention(&self) -> DepthConvention {
        self.depth
    }

    /// [`SkinPass::record_view`] with vkskin's [`Camera`]: its view in the pass's depth
    /// convention, and its lights.
    pub fn record(&self, cmd: vk::CommandBuffer, slot: usize, camera: &Camera) -> Result<u32> {
        self.record_view(cmd, slot, &camera.view_for(self.depth), &camera.lighting())
    }

    /// Records the frame's draws into `cmd`, which is recording inside the caller's
    /// `vkCmdBeginRendering` (with viewport and scissor set), reading slot `slot`'s palette:
    /// the first mesh, the ground plane, then the bones overlay, seen through `view` (the host's
    /// view-projection, in the depth convention the pass was made for) and lit by `lights`.
    /// Returns the number of draw calls. Other meshes: [`SkinPass::record_mesh`].
    pub fn record_view(
        &self,
        cmd: vk::CommandBuffer,
        slot: usize,
        view: &View,
        lights: &Lighting,
    ) -> Result<u32> {
        let drawn = self.record_mesh(cmd, slot, MeshId::FIRST, view, lights)?;
        Ok(drawn + self.record_bones(cmd, slot, view, lights)?)
    }

    /// Records the bones overlay (when one is uploaded and shown, GPU and compute skinning) with the
    /// first mesh's palette of slot `slot`, inside the caller's rendering scope, after the
    /// figure and whatever the host draws around it: with no depth test, it is seen through
    /// everything drawn before it. Returns the draw calls (0 or 1).
    pub fn record_bones(
        &self,
        cmd: vk::CommandBuffer,
        slot: usize,
        view: &View,
        lights: &Lighting,
    ) -> Result<u32> {
        if !self.show_bones || !matches!(self.skinning, Skinning::Gpu | Skinning::Compute) {
            return Ok(0);
        }
        let figure = self.figure(0, slot)?;
        let bones = match figure.blended {
            Some((pipelines, _)) => self.blend_bones.as_ref().map(|b| (pipelines.bones, b)),
            None => self.bones.as_ref().map(|b| (self.pipelines.bones, b)),
        };
        let Some((pipeline, b)) = bones else {
            return Ok(0);
        };
        let draw = Draw {
            pipeline,
            sets: [Some(figure.palette_set), None, None, None],
            vertex_buffer: b.vertices.buffer(),
            index_buffer: b.indices.buffer(),
            index_count: b.index_count,
        };
        let layout = self.pipelines.layout;
        push_constants(
            &self.device,
            cmd,
            layout,
            &self.push_constants(view, lights),
        );
        draw.bind(&self.device, cmd, layout);
        draw.draw(&self.device, cmd);
        Ok(1)
    }

    /// Records mesh `mesh` alone ([`SkinPass::add_mesh`]; no ground, no bones overlay) into
    /// `cmd`, inside the caller's rendering scope, reading its palette of slot `slot` (written by
    /// [`SkinPass::write_mesh_palette`]). Several meshes share one scope: record each in turn.
    /// Returns the draw calls (1).
    pub fn record_mesh(
        &self,
        cmd: vk::CommandBuffer,
        slot: usize,
        mesh: MeshId,
        view: &View,
        lights: &Lighting,
    ) -> Result<u32> {
        if self.skinning == Skinning::Compute {
            // The skin cache that record_skinning filled, drawn by cache.vert (compute.rs).
            return self.record_cached(cmd, self.index(mesh)?, slot, view, lights);
        }
        let figure = self.figure(self.index(mesh)?, slot)?;
        let layout = self.pipelines.layout;
        push_constants(
            &self.device,
            cmd,
            layout,
            &self.push_constants(view, lights),
        );
        figure.draw.bind(&self.device, cmd, layout);
        figure.draw.draw(&self.device, cmd);
        Ok(1)
    }

    /// Mesh `i`'s draw from its palette of slot `slot`, after checking the palette was written
    /// for the mesh's blend mode; with the static pipeline its closed-mesh rule picks (the
    /// ground's) and its blended pipelines.
    pub(super) fn figure(&self, i: usize, slot: usize) -> Result<Figure> {
        let state = &self.meshes[i];
        let mesh = state
            .mesh
            .as_ref()
            .ok_or_else(|| Error::Usage("record before upload_mesh".into()))?;
        let palette = state.palettes.get(slot).ok_or_else(|| {
            Error::Usage(format!(
                "frame slot {slot}, but the pass has {} slots",
                state.palettes.len()
            ))
        })?;
        if palette.written != Some(state.blend) {
            return Err(Error::Usage(format!(
                "frame slot {slot}'s palette was written for {}, but the pass draws {}: call \
                 write_palette after set_blend",
                palette.written.map_or("nothing", |m| m.name()),
                state.blend.name()
            )));
        }
        // Back faces culled only for a closed, consistently wound mesh (closed.rs).
        let p = &self.pipelines;
        let (skinned, world) = if mesh.gpu.closed {
            (p.skinned, p.static_world)
        } else {
            (p.skinned_two_sided, p.static_world_two_sided)
        };
        // The blended modes: blend.vert over the blended vertices, and its bones overlay.
        let blended = self.blended_parts(mesh, state.blend)?;
        // Motion vectors: the slot's previous camera and palette (set 3).
        let motion_set = self.motion.then_some(palette.motion_set);
        let draw = match (self.skinning, blended) {
            (Skinning::Gpu, Some((pipelines, vertices))) => Draw {
                pipeline: if mesh.gpu.closed {
                    pipelines.skinned
                } else {
                    pipelines.skinned_two_sided
                },
                sets: [Some(palette.set), None, None, motion_set],
                vertex_buffer: vertices,
                index_buffer: mesh.gpu.indices.buffer(),
                index_count: mesh.gpu.index_count,
            },
            (Skinning::Gpu, None) => Draw {
                pipeline: skinned,
                sets: [Some(palette.set), None, None, motion_set],
                vertex_buffer: mesh.gpu.vertices.buffer(),
                index_buffer: mesh.gpu.indices.buffer(),
                index_count: mesh.gpu.index_count,
            },
            // CPU skinning (and the benchmark's static path): world-space vertices.
            _ => Draw {
                pipeline: world,
                sets: [None, None, None, motion_set],
                vertex_buffer: match (&palette.world_vertices, self.skinning) {
                    (Some(b), Skinning::Cpu) => b.buffer(),
                    _ => mesh.gpu.vertices.buffer(),
                },
                index_buffer: mesh.gpu.indices.buffer(),
                index_count: mesh.gpu.index_count,
            },
        };
        Ok(Figure {
            draw,
            blended,
            palette_set: palette.set,
        })
    }

    /// For vkskin's harness (its checker ground, `Renderer::set_ground`): one world-space
    /// triangle mesh (`SkinVertex`es already in world space) drawn with the pass's static
    /// pipeline, culled like the first mesh (`like_first`) or back faces culled, with `cell` as
    /// the checker's cell (lit.frag's ground branch). Returns the draw calls (1). With motion
    /// vectors it reads the previous camera of the first mesh's slot `slot` (camera motion
    /// only: the world-space vertices stay where they are).
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn record_world(
        &self,
        cmd: vk::CommandBuffer,
        slot: usize,
        (vertex_buffer, index_buffer, index_count): (vk::Buffer, vk::Buffer, u32),
        view: &View,
        lights: &Lighting,
        cell: f32,
        like_first: bool,
    ) -> u32 {
        let p = &self.pipelines;
        let closed = self.meshes[0].mesh.as_ref().is_none_or(|m| m.gpu.closed);
        let pipeline = if like_first && !closed {
            p.static_world_two_sided
        } else {
            p.static_world
        };
        let layout = p.layout;
        let push = view_push(view, lights, self.color, cell);
        push_constants(&self.device, cmd, layout, &push);
        let motion_set = match self.meshes[0].palettes.get(slot) {
            Some(p) if self.motion => Some(p.motion_set),
            _ => None,
        };
        let draw = Draw {
            pipeline,
            sets: [None, None, None, motion_set],
            vertex_buffer,
            index_buffer,
            index_count,
        };
        draw.bind(&self.device, cmd, layout);
        draw.draw(&self.device, cmd);
        1
    }

    /// For a blended mode: its pipelines and the blended vertex buffer; `None` for rigid.
    pub(super) fn blended_parts(
        &self,
        mesh: &Mesh,
        mode: BlendMode,
    ) -> Result<Option<(SkinnedPipelines, vk::Buffer)>> {
        let pipelines = match mode {
            BlendMode::Rigid => return Ok(None),
            BlendMode::Linear => self.pipelines.linear,
            BlendMode::DualQuat => self.pipelines.dualquat,
        };
        match (pipelines, mesh.blend.as_ref()) {
            (Some(p), Some(b)) => Ok(Some((p, b.vertices.buffer()))),
            _ => Err(Error::Usage(format!(
                "blend mode {} without blended vertices (upload_blend first)",
                mode.name()
            ))),
        }
    }
}
