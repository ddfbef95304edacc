//! The capture: the skinning draw with rasterization off, writing what the vertex (or geometry)
//! stage made into a buffer, so that the tests compare the GPU's skinning with the CPU's.
//! Read next: `meshes.rs` (several meshes on one pass).

use ash::vk;
use glam::{Mat4, Vec3};

use super::super::buffer::Buffer;
use super::super::camera::Camera;
use super::super::pipeline::{NormalMode, PushConstants, XFB_STRIDE};
use super::super::{Error, Result, VERTEX_BYTES};
use super::record::{push_constants, Draw};
use super::SkinPass;

/// Bytes per vertex of the derivative-path capture: one `vec4` (skin.vert's `Captured`; a
/// vec4, not a vec3, so std430 adds no hidden padding).
pub(super) const CAPTURED_VERTEX_BYTES: u64 = std::mem::size_of::<[f32; 4]>() as u64;

/// What a capture needs: where it writes, how big, and which stage writes it.
pub(crate) struct CaptureSpec {
    pub size: u64,
    pub usage: vk::BufferUsageFlags,
    pub written: (vk::PipelineStageFlags2, vk::AccessFlags2),
}
impl SkinPass {
    /// The capture buffer [`SkinPass::record_capture`] needs for the uploaded mesh, or why the
    /// device cannot capture.
    pub(crate) fn capture_spec(&self) -> Result<CaptureSpec> {
        if self.pipelines.capture.is_none() {
            return Err(match self.normals {
                NormalMode::Geometry => Error::MissingFeature {
                    device: self.device_name.clone(),
                    feature: "transformFeedback (VK_EXT_transform_feedback)",
                    advice:
                        "capture on the derivative-normal path instead (NormalMode::Derivatives)",
                },
                NormalMode::Derivatives => Error::MissingFeature {
                    device: self.device_name.clone(),
                    feature: "vertexPipelineStoresAndAtomics",
                    advice: "compare with the CPU reference (mesh::cpu_skin) instead",
                },
            });
        }
        let mesh = self.meshes[0]
            .mesh
            .as_ref()
            .ok_or_else(|| Error::Usage("capture before upload_mesh".into()))?;
        if self.skinning.is_static() {
            return Err(Error::Usage(
                "capture skins on the GPU; a Skinning::Static mesh has no joint-space vertices"
                    .into(),
            ));
        }
        let triangles = mesh.gpu.index_count as u64 / 3;
        let vertex_count = mesh.gpu.vertices.size() / VERTEX_BYTES;
        let (size, usage, written, limit) = match self.normals {
            NormalMode::Geometry => (
                triangles * 3 * XFB_STRIDE,
                vk::BufferUsageFlags::TRANSFORM_FEEDBACK_BUFFER_EXT,
                (
                    vk::PipelineStageFlags2::TRANSFORM_FEEDBACK_EXT,
                    vk::AccessFlags2::TRANSFORM_FEEDBACK_WRITE_EXT,
                ),
                self.max_xfb_buffer_size,
            ),
            NormalMode::Derivatives => (
                vertex_count * CAPTURED_VERTEX_BYTES,
                vk::BufferUsageFlags::STORAGE_BUFFER,
                (
                    vk::PipelineStageFlags2::VERTEX_SHADER,
                    vk::AccessFlags2::SHADER_STORAGE_WRITE,
                ),
                self.max_storage_buffer_range,
            ),
        };
        if size > limit {
            return Err(Error::Usage(format!(
                "capturing {triangles} triangles needs a {size}-byte buffer, but `{}` allows \
                 {limit}; capture a smaller mesh",
                self.device_name
            )));
        }
        Ok(CaptureSpec {
            size,
            usage,
            written,
        })
    }

    /// Records the capture draw of slot `slot`'s palette into `out` (sized by
    /// [`SkinPass::capture_spec`]), inside a rendering scope: the skinning pipeline with
    /// rasterization off, recording the geometry stage's output by transform feedback, or, on
    /// the derivative path, the vertex stage's world positions (skin.vert's or blend.vert's) by storage writes. The command
    /// buffer must have completed before the next capture (the capture set is rewritten).
    pub(crate) fn record_capture(
        &self,
        cmd: vk::CommandBuffer,
        slot: usize,
        out: &Buffer,
    ) -> Result<()> {
        let device = &self.device;
        let state = &self.meshes[0];
        let (Some(mesh), Some(palette)) = (state.mesh.as_ref(), state.palettes.get(slot)) else {
            return Err(Error::Usage("capture without a mesh".into()));
        };
        let (pipeline, vertex_buffer) = match self.blended_parts(mesh, state.blend)? {
            Some((p, vertices)) => (p.capture, vertices),
            None => (self.pipelines.capture, mesh.gpu.vertices.buffer()),
        };
        let Some(pipeline) = pipeline else {
            return Err(Error::Usage("capture without a capture pipeline".into()));
        };
        if palette.written != Some(state.blend) {
            return Err(Error::Usage(
                "capture of a palette written for another blend mode".into(),
            ));
        }
        let geometry = self.normals == NormalMode::Geometry;
        if !geometry {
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
        }
        // The camera does not matter: nothing is rasterized, and capture happens before clipping.
        let camera = Camera::frame_box(Vec3::NEG_ONE, Vec3::ONE, Vec3::Y, 1.0);
        let push = PushConstants {
            clip_from_world: Mat4::IDENTITY.to_cols_array(),
            ..self.push_constants(&camera.view_for(self.depth), &camera.lighting())
        };
        let draw = Draw {
            pipeline,
            sets: [
                Some(palette.set),
                (!geometry).then_some(self.capture_set),
                None,
                None,
            ],
            vertex_buffer,
            index_buffer: mesh.gpu.indices.buffer(),
            index_count: mesh.gpu.index_count,
        };
        let layout = self.pipelines.layout;
        push_constants(device, cmd, layout, &push);
        // The pipeline must be bound before transform feedback begins.
        draw.bind(device, cmd, layout);
        match (&self.transform_feedback, geometry) {
            (Some(xfb), true) => {
                let fp = xfb.fp();
                let (buffer, size) = (out.buffer(), out.size());
                // SAFETY: cmd is recording inside rendering; `out` outlives the submission
                // (the caller waits); it has TRANSFORM_FEEDBACK_BUFFER usage and `size` bytes.
                unsafe {
                    (fp.cmd_bind_transform_feedback_buffers_ext)(cmd, 0, 1, &buffer, &0u64, &size);
                    (fp.cmd_begin_transform_feedback_ext)(
                        cmd,
                        0,
                        0,
                        std::ptr::null(),
                        std::ptr::null(),
                    );
                }
                draw.draw(device, cmd);
                // SAFETY: matches the begin above.
                unsafe {
                    (fp.cmd_end_transform_feedback_ext)(
                        cmd,
                        0,
                        0,
                        std::ptr::null(),
                        std::ptr::null(),
                    );
                }
            }
            _ => draw.draw(device, cmd),
        }
        Ok(())
    }

    /// The mesh's indices as uploaded (to unpack a capture into corners).
    pub(crate) fn indices(&self) -> &[u32] {
        self.meshes[0].mesh.as_ref().map_or(&[], |m| &m.cpu_indices)
    }
}
