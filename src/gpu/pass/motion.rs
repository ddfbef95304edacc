//! Motion vectors ([`PassOptions::motion_vectors`]): what the pass keeps so that its vertex
//! stages can put each vertex where it was the frame before, and the capture of per-vertex
//! velocities the tests compare with the CPU. Read with `shaders/motion.glsl` (the block's
//! layout) and `gpu::motion` (the target, the read-back and the convention).
//!
//! Per mesh and frame slot, beside the joint palette (set 0): a motion block (set 3), one
//! host-visible storage buffer holding
//!
//! | bytes        | what                                                                   |
//! |--------------|------------------------------------------------------------------------|
//! | 0..64        | the previous frame's `clip_from_world` ([`SkinPass::write_motion_view`]) |
//! | 64..80       | the viewport, x, y, width, height in pixels                             |
//! | 80..         | the previous frame's palette, as set 0 held it (matrices or dual quaternions) |
//!
//! **Why a copy of the previous palette, in this slot's own buffer.** Frame N reads slot
//! N % k. The previous frame's palette *is* already on the GPU, in slot (N − 1) % k, but the
//! CPU rewrites that slot for frame N + k − 1 as soon as frame N − 1's fence has signalled,
//! which can be while frame N still runs (k = 2: the very next frame). Binding the previous
//! slot's buffer would read it while it is being rewritten: a race no fence covers. A slot's
//! own buffers are only rewritten after *its* fence, so [`SkinPass::write_palette`] writes the
//! current palette into set 0 and the one it wrote last time (kept on the CPU, [`History`])
//! into this slot's motion block: one extra palette per slot, and one extra palette's bytes
//! written per frame. The first frame (no history), or one after a change of blend mode or
//! joint count, takes the current palette as the previous one: zero motion, never a jump.

use ash::vk;
use gpu_allocator::vulkan::Allocator;
use gpu_allocator::MemoryLocation;

use super::super::buffer::Buffer;
use super::super::pipeline::{NormalMode, Shading};
use super::super::{Error, Result, JOINT_BYTES};
use super::palette::{point_set_at, Palette};
use super::record::{push_constants, Draw};
use super::{Lighting, PassOptions, SkinPass, Skinning, View};
use crate::mesh::blend::BlendMode;

/// Bytes of the motion block before the previous palette: a `mat4` and a `vec4`.
pub(crate) const MOTION_HEADER_BYTES: u64 = 80;

/// The colour formats attachment 1 may have with motion vectors.
pub(crate) const MOTION_FORMATS: [vk::Format; 2] =
    [vk::Format::R16G16_SFLOAT, vk::Format::R32G32_SFLOAT];

/// The palette a mesh was last written with: the next frame's previous palette.
#[derive(Debug, Default)]
pub(crate) struct History {
    bytes: Vec<u8>,
    mode: Option<BlendMode>,
}

/// Refuses motion vectors where the pass cannot make them: no second colour attachment of
/// an RG float format, CPU (or no) skinning (the previous positions would need a second
/// world-space vertex buffer per slot: not done), or a fragment stage that is not vkskin's.
/// The compute path keeps its previous positions per slot (compute.rs).
pub(crate) fn check_motion_state(options: &PassOptions) -> Result<()> {
    if !options.motion_vectors {
        return Ok(());
    }
    match options.color_formats.get(1) {
        Some(f) if MOTION_FORMATS.contains(f) => {}
        other => {
            return Err(Error::Usage(format!(
                "motion vectors go to colour attachment 1, R16G16_SFLOAT or R32G32_SFLOAT; \
                 PassOptions::color_formats has {}",
                other.map_or("none".to_string(), |f| format!("{f:?}"))
            )))
        }
    }
    // The vertex path skins the previous pose in the vertex shader; the compute path keeps
    // the previous frame's skinned positions (compute.rs).
    if !matches!(options.skinning, Skinning::Gpu | Skinning::Compute) {
        return Err(Error::Usage(
            "motion vectors need GPU skinning (the vertex shader or the compute pass keeps \
             the previous pose); CPU skinning has no previous vertices"
                .into(),
        ));
    }
    if options.shading != Shading::Clay {
        return Err(Error::Usage(
            "motion vectors are written by vkskin's own fragment stage (lit.frag); a host \
             shader or depth only writes none"
                .into(),
        ));
    }
    Ok(())
}

/// Makes `palette`'s motion block fit `joint_count` joints (matrices: the larger entry) when
/// motion vectors are on (the palette has a motion set) and it does not; the camera part of
/// an old block is carried over. The slot's last frame is done (its fence was waited).
pub(super) fn resize_motion(
    device: &ash::Device,
    allocator: &mut Allocator,
    palette: &mut Palette,
    slot: usize,
    joint_count: usize,
) -> Result<()> {
    if palette.motion_set == vk::DescriptorSet::null() {
        return Ok(());
    }
    let bytes = MOTION_HEADER_BYTES + (joint_count as u64).max(1) * JOINT_BYTES;
    if palette.motion.as_ref().map(|b| b.size()) == Some(bytes) {
        return Ok(());
    }
    let mut block = Buffer::new(
        device,
        allocator,
        &format!("frame {slot} motion block"),
        bytes,
        vk::BufferUsageFlags::STORAGE_BUFFER,
        MemoryLocation::CpuToGpu,
    )?;
    if let Some(old) = palette.motion.take() {
        let header = old
            .mapped()
            .map(|m| m[..MOTION_HEADER_BYTES as usize].to_vec());
        old.destroy(device, allocator);
        if let Ok(h) = header {
            block.write_at(0, &h)?;
        }
    }
    point_set_at(device, palette.motion_set, &block);
    palette.motion = Some(block);
    Ok(())
}

/// Writes the previous palette into `palette`'s motion block (`history`'s, or `current` when
/// there is none of this mode and size: zero motion), then makes `current` the history.
/// Returns the bytes written.
pub(super) fn keep_previous(
    palette: &mut Palette,
    history: &mut History,
    current: &[u8],
    mode: BlendMode,
) -> Result<u64> {
    let Some(block) = palette.motion.as_mut() else {
        return Ok(0);
    };
    let same = history.mode == Some(mode) && history.bytes.len() == current.len();
    let previous = if same { &history.bytes[..] } else { current };
    let written = block.write_at(MOTION_HEADER_BYTES, previous)?;
    history.bytes.clear();
    history.bytes.extend_from_slice(current);
    history.mode = Some(mode);
    Ok(written)
}

impl SkinPass {
    /// Whether the pass writes motion vectors ([`PassOptions::motion_vectors`]).
    pub fn motion_vectors(&self) -> bool {
        self.motion
    }

    /// With motion vectors, once per frame after [`SkinPass::write_palette`] (and
    /// [`SkinPass::write_mesh_palette`] for every other mesh) for slot `slot`: this frame's
    /// `view` and `viewport` (x, y, width, height in pixels, as set with `vkCmdSetViewport`).
    /// Every mesh's motion block of the slot gets the view given the time before (this one,
    /// the first time: zero camera motion) as the previous camera. Returns the bytes written.
    pub fn write_motion_view(
        &mut self,
        slot: usize,
        view: &View,
        viewport: [f32; 4],
    ) -> Result<u64> {
        if !self.motion {
            return Err(Error::Usage(
                "write_motion_view on a pass made without motion vectors".into(),
            ));
        }
        if slot >= self.frames {
            return Err(Error::Usage(format!(
                "frame slot {slot}, but the pass has {} slots",
                self.frames
            )));
        }
        let now = view.clip_from_world;
        let before = self.previous_view.unwrap_or(now);
        let header: Vec<u8> = (before.to_cols_array().iter().chain(&viewport))
            .flat_map(|f| f.to_ne_bytes())
            .collect();
        let mut bytes = 0;
        for state in &mut self.meshes {
            if let Some(block) = state.palettes[slot].motion.as_mut() {
                bytes += block.write_at(0, &header)?;
            }
        }
        self.previous_view = Some(now);
        Ok(bytes)
    }

    /// Forgets the previous palettes and camera: the next frame has zero motion (a cut).
    pub fn reset_motion(&mut self) {
        self.previous_view = None;
        for state in &mut self.meshes {
            state.history = History::default();
        }
        self.forget_previous_positions();
    }

    /// The per-vertex velocity capture of the first mesh: bytes of its buffer (a `vec4` per
    /// vertex, xy the velocity), or why it cannot be made (it needs motion vectors on the
    /// derivative path with vertex stores).
    pub(crate) fn motion_capture_size(&self) -> Result<u64> {
        if !self.motion {
            return Err(Error::Usage(
                "a motion capture on a pass made without motion vectors".into(),
            ));
        }
        if self.normals != NormalMode::Derivatives || self.pipelines.capture_motion.is_none() {
            return Err(Error::MissingFeature {
                device: self.device_name.clone(),
                feature: "vertexPipelineStoresAndAtomics on the derivative-normal path",
                advice: "capture motion with NormalMode::Derivatives",
            });
        }
        self.capture_spec().map(|s| s.size)
    }

    /// Records the velocity capture of slot `slot` into `out` (sized by
    /// [`SkinPass::motion_capture_size`]), seen through `view`, inside a rendering scope:
    /// skin.vert's or blend.vert's `capture_motion` variant with the rasterizer off, storing
    /// each vertex's velocity in pixels. As for [`SkinPass::record_capture`], the command
    /// buffer must complete before the next capture.
    pub(crate) fn record_motion_capture(
        &self,
        cmd: vk::CommandBuffer,
        slot: usize,
        out: &Buffer,
        view: &View,
        lights: &Lighting,
    ) -> Result<()> {
        let device = &self.device;
        let state = &self.meshes[0];
        let (Some(mesh), Some(palette)) = (state.mesh.as_ref(), state.palettes.get(slot)) else {
            return Err(Error::Usage("motion capture without a mesh".into()));
        };
        let (pipeline, vertex_buffer) = match self.blended_parts(mesh, state.blend)? {
            Some((p, vertices)) => (p.capture_motion, vertices),
            None => (self.pipelines.capture_motion, mesh.gpu.vertices.buffer()),
        };
        let Some(pipeline) = pipeline else {
            return Err(Error::Usage("motion capture without its pipeline".into()));
        };
        if palette.written != Some(state.blend) {
            return Err(Error::Usage(
                "motion capture of a palette written for another blend mode".into(),
            ));
        }
        let info = [vk::DescriptorBufferInfo::default()
            .buffer(out.buffer())
            .range(vk::WHOLE_SIZE)];
        let write = [vk::WriteDescriptorSet::default()
            .dst_set(self.capture_set)
            .dst_binding(0)
            .descriptor_type(vk::DescriptorType::STORAGE_BUFFER)
            .buffer_info(&info)];
        // SAFETY: the capture set is only used by captures, which wait for completion.
        unsafe { device.update_descriptor_sets(&write, &[]) };
        let draw = Draw {
            pipeline,
            sets: [
                Some(palette.set),
                Some(self.capture_set),
                None,
                Some(palette.motion_set),
            ],
            vertex_buffer,
            index_buffer: mesh.gpu.indices.buffer(),
            index_count: mesh.gpu.index_count,
        };
        let layout = self.pipelines.layout;
        push_constants(device, cmd, layout, &self.push_constants(view, lights));
        draw.bind(device, cmd, layout);
        draw.draw(device, cmd);
        Ok(())
    }
}
