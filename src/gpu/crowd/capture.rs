//! The crowd's capture: every member's skinned vertices written by the vertex stage, so that the
//! tests compare the GPU's crowd with the CPU's. Read next: `harness.rs`.

use ash::vk;
use glam::Vec3;

use super::super::buffer::Buffer;
use super::super::camera::Camera;
use super::super::pass::view_push;
use super::super::{Error, Result};
use super::layout::write_set;
use super::CrowdPass;

/// The world positions a capture wrote: member by member, vertex by vertex.
pub(crate) fn decode_capture(bytes: &[u8], members: usize, vertices: usize) -> Vec<Vec<Vec3>> {
    let floats: Vec<f32> = bytes
        .chunks_exact(4)
        .map(|b| f32::from_ne_bytes([b[0], b[1], b[2], b[3]]))
        .collect();
    (0..members)
        .map(|m| {
            (0..vertices)
                .map(|v| {
                    let i = (m * vertices + v) * 4;
                    floats
                        .get(i..i + 3)
                        .map_or(Vec3::NAN, |p| Vec3::new(p[0], p[1], p[2]))
                })
                .collect()
        })
        .collect()
}

impl CrowdPass {
    /// The capture buffer's size for `members` members at level 0, or why there is none.
    pub(crate) fn capture_size(&self, members: usize) -> Result<u64> {
        if self.capture.is_none() {
            return Err(Error::MissingFeature {
                device: "the device".into(),
                feature: "vertexPipelineStoresAndAtomics",
                advice: "the crowd capture writes from the vertex stage",
            });
        }
        let size = (members as u64 * self.lods[0].vertex_count as u64 * 16).max(16);
        if size > self.max_storage_buffer_range {
            return Err(Error::Usage(format!(
                "capturing {members} members of {} vertices needs a {size}-byte buffer, but the \
                 device allows {}: capture fewer members",
                self.lods[0].vertex_count, self.max_storage_buffer_range
            )));
        }
        Ok(size)
    }

    /// Records the capture draw of slot `slot`'s first `members` members at level 0 into `out`
    /// (sized by [`CrowdPass::capture_size`]), inside a rendering scope, without culling.
    pub(crate) fn record_capture(
        &self,
        cmd: vk::CommandBuffer,
        slot: usize,
        members: usize,
        camera: &Camera,
        out: &Buffer,
    ) -> Result<()> {
        let s = self.slot(slot)?;
        let pipeline = self
            .capture
            .ok_or_else(|| Error::Usage("no capture pipeline".into()))?;
        let device = &self.device;
        write_set(device, self.capture_set, &[out.buffer()]);
        let lod = &self.lods[0];
        let mut push = view_push(
            &camera.view_for(self.depth),
            &camera.lighting(),
            self.color,
            1.0,
        );
        push.crowd = [0, lod.vertex_count];
        // The capture set is not in use: the caller waits for each capture.
        self.bind(cmd, pipeline, &push, &[s.set, self.capture_set], lod);
        // SAFETY: recording inside rendering, with level 0 bound above.
        unsafe {
            device.cmd_draw_indexed(cmd, lod.index_count, members as u32, 0, 0, 0);
        }
        Ok(())
    }
}
