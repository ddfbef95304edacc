//! Motion vectors for the skinned figure: a second colour target that every frame's draws write
//! their screen-space velocity into, and its read-back (`vkskin render --motion-vectors`).
//!
//! Owns, in a [`Renderer`] made with [`Renderer::new_with_motion`]: the velocity image of the
//! [`super::target::Target`] (with 4× MSAA a multisampled one that resolves into it) and one
//! host-visible read-back buffer per frame slot; the pass keeps one motion block per mesh and
//! slot (`pass/motion.rs`: the previous camera, and a copy of the previous palette).
//!
//! **What a velocity is.** For each pixel, where the surface point drawn there is now minus where
//! it was the frame before, in pixels, x right and y down (the framebuffer's rows, top to
//! bottom: [`crate::output::motion`] says the same for the PNGs). The vertex shader skins every
//! vertex twice, with this frame's palette and camera and with the previous frame's
//! (`shaders/motion.glsl`), and the fragment shader divides the two interpolated positions by
//! their own w. The figure's velocity is its own motion plus the camera's; the ground's, the
//! camera's only. Where nothing is drawn the target is cleared to 0. The first frame (and the
//! first after [`Renderer::reset_motion`]) has zero motion everywhere: it has no previous frame.
//!
//! **Formats.** [`MotionFormat::Rg16Float`] (4 bytes a pixel) is what engines use for a
//! velocity buffer: a half float holds 11 significant bits, so a velocity is exact to about
//! 1/1000 pixel only below 2 pixels (0.5/1024 px), to 1/64 px at 16 px and to 1/4 px at 300 px.
//! [`MotionFormat::Rg32Float`] (8 bytes) keeps the f32 the shader computed (the tests). With
//! 4× MSAA the samples of a pixel are averaged by the resolve (a float format's only resolve
//! mode), so a pixel on an edge gets the mean of the figure's and the background's velocity.
//!
//! **Cost** (at W × H pixels, J joints, k = 2 frame slots): the target, W·H·4 bytes (RG16F;
//! × 5 with 4× MSAA: the multisampled image and its resolve), plus a read-back buffer of W·H·4
//! per slot; per mesh and slot a motion block of 80 + 64·J bytes; per frame 80 + 64·J (32·J for
//! dual quaternions) more bytes written by the CPU, and each vertex skinned twice.
//!
//! Not supported: CPU skinning (it would need the previous world-space vertices of every slot),
//! the crowd, a host's own fragment shader or depth only ([`super::PassOptions::motion_vectors`]).

use ash::vk;
use glam::{Mat4, Vec3};
use gpu_allocator::MemoryLocation;

use super::buffer::{self, Buffer};
use super::camera::Camera;
use super::renderer::Renderer;
use super::{Error, Result};
pub use crate::output::motion::MotionField;

/// The velocity target's format.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum MotionFormat {
    /// `R16G16_SFLOAT`: half floats, 4 bytes a pixel (`--motion-vectors`).
    #[default]
    Rg16Float,
    /// `R32G32_SFLOAT`: the shader's f32, 8 bytes a pixel (exact comparisons).
    Rg32Float,
}

impl MotionFormat {
    /// The Vulkan format.
    pub fn format(self) -> vk::Format {
        match self {
            MotionFormat::Rg16Float => vk::Format::R16G16_SFLOAT,
            MotionFormat::Rg32Float => vk::Format::R32G32_SFLOAT,
        }
    }

    /// Bytes of one pixel.
    pub fn texel_bytes(self) -> u64 {
        match self {
            MotionFormat::Rg16Float => 4,
            MotionFormat::Rg32Float => 8,
        }
    }

    /// The read-back bytes of a `width × height` target (rows top to bottom, tightly packed)
    /// as velocities.
    pub fn decode(self, width: u32, height: u32, bytes: &[u8]) -> Result<MotionField> {
        let n = width as usize * height as usize;
        let texel = self.texel_bytes() as usize;
        let bytes = bytes.get(..n * texel).ok_or_else(|| {
            Error::Usage("the motion read-back is smaller than the target".into())
        })?;
        let velocity = bytes
            .chunks_exact(texel)
            .map(|t| match self {
                MotionFormat::Rg16Float => [
                    f16_to_f32(u16::from_le_bytes([t[0], t[1]])),
                    f16_to_f32(u16::from_le_bytes([t[2], t[3]])),
                ],
                MotionFormat::Rg32Float => [
                    f32::from_le_bytes([t[0], t[1], t[2], t[3]]),
                    f32::from_le_bytes([t[4], t[5], t[6], t[7]]),
                ],
            })
            .collect();
        Ok(MotionField {
            width,
            height,
            velocity,
        })
    }
}

/// An IEEE half float's value (exact: every half is an f32).
pub fn f16_to_f32(h: u16) -> f32 {
    let sign = if h & 0x8000 != 0 { -1.0 } else { 1.0 };
    let exponent = ((h >> 10) & 0x1f) as i32;
    let mantissa = (h & 0x3ff) as f32;
    sign * match exponent {
        0 => mantissa * (2f32).powi(-24),
        31 if mantissa == 0.0 => f32::INFINITY,
        31 => f32::NAN,
        e => (1.0 + mantissa / 1024.0) * (2f32).powi(e - 15),
    }
}

/// The pixel position of world point `p` seen through `clip_from_world` in a `width × height`
/// viewport at the origin: the shader's arithmetic (motion.glsl), in f64, for references.
pub fn pixel_of(clip_from_world: Mat4, p: Vec3, width: u32, height: u32) -> [f64; 2] {
    let c = clip_from_world.as_dmat4() * p.as_dvec3().extend(1.0);
    [
        (c.x / c.w * 0.5 + 0.5) * width as f64,
        (c.y / c.w * 0.5 + 0.5) * height as f64,
    ]
}

/// The renderer's velocity read-back: one host-visible buffer per frame slot, the size of
/// the target's velocity picture.
pub(crate) struct MotionReadback {
    pub(crate) format: MotionFormat,
    pub(crate) buffers: Vec<Buffer>,
}

impl MotionReadback {
    /// `slots` buffers of `size` bytes.
    pub(crate) fn new(
        ctx: &mut super::context::Context,
        format: MotionFormat,
        slots: usize,
        size: u64,
    ) -> Result<MotionReadback> {
        let mut r = MotionReadback {
            format,
            buffers: Vec::with_capacity(slots),
        };
        if let Err(e) = r.resize(ctx, slots, size) {
            r.destroy(ctx);
            return Err(e);
        }
        Ok(r)
    }

    /// Replaces the buffers with `slots` of `size` bytes (after a resize of the target; no
    /// frame in flight).
    pub(crate) fn resize(
        &mut self,
        ctx: &mut super::context::Context,
        slots: usize,
        size: u64,
    ) -> Result<()> {
        for b in self.buffers.drain(..) {
            b.destroy(&ctx.device, &mut ctx.allocator);
        }
        for slot in 0..slots {
            self.buffers.push(Buffer::new(
                &ctx.device,
                &mut ctx.allocator,
                &format!("frame {slot} motion read-back"),
                size.max(1),
                vk::BufferUsageFlags::TRANSFER_DST,
                MemoryLocation::GpuToCpu,
            )?);
        }
        Ok(())
    }

    pub(crate) fn destroy(self, ctx: &mut super::context::Context) {
        for b in self.buffers {
            b.destroy(&ctx.device, &mut ctx.allocator);
        }
    }
}

impl Renderer {
    /// The velocity of every vertex of the first mesh, in pixels, when it moves from the pose
    /// `before` seen by `before_camera` to the pose `now` seen by `camera` (the shader's own
    /// numbers: skin.vert's or blend.vert's `capture_motion` variant, rasterizer off, indexed
    /// like the uploaded vertices). Needs a renderer made with motion vectors on the
    /// derivative-normal path (`vertexPipelineStoresAndAtomics`). The frames in flight are
    /// collected and dropped first; the pass's motion history becomes `now` and `camera`.
    pub fn capture_motion(
        &mut self,
        before: &[Mat4],
        before_camera: &Camera,
        now: &[Mat4],
        camera: &Camera,
    ) -> Result<Vec<[f32; 2]>> {
        self.finish()?;
        let extent = self.extent();
        let viewport = [0.0, 0.0, extent.width as f32, extent.height as f32];
        let (ctx, pool, target, pass, _) = self.capture_parts();
        let size = pass.motion_capture_size()?;
        let depth = pass.depth_convention();
        let (before_view, view) = (before_camera.view_for(depth), camera.view_for(depth));
        // Slot 0 is free (everything was collected): `before` first, so that it becomes the
        // history that `now` is written after.
        pass.reset_motion();
        pass.write_joints(&mut ctx.allocator, 0, before)?;
        pass.write_motion_view(0, &before_view, viewport)?;
        pass.write_joints(&mut ctx.allocator, 0, now)?;
        pass.write_motion_view(0, &view, viewport)?;
        let out = Buffer::new(
            &ctx.device,
            &mut ctx.allocator,
            "motion capture",
            size,
            vk::BufferUsageFlags::STORAGE_BUFFER,
            MemoryLocation::GpuToCpu,
        )?;
        let device = &ctx.device;
        let mut recorded = Ok(());
        let lights = camera.lighting();
        let submitted = buffer::one_time_submit(device, ctx.queue, pool, |cmd| {
            target.begin(device, cmd);
            recorded = pass.record_motion_capture(cmd, 0, &out, &view, &lights);
            target.end(device, cmd, None);
            let written = (
                vk::PipelineStageFlags2::VERTEX_SHADER,
                vk::AccessFlags2::SHADER_STORAGE_WRITE,
            );
            buffer::barrier_to_host(device, cmd, out.buffer(), written);
        });
        let result = submitted.and(recorded).and_then(|()| {
            Ok(out
                .mapped()?
                .chunks_exact(16)
                .map(|r| {
                    [
                        f32::from_ne_bytes([r[0], r[1], r[2], r[3]]),
                        f32::from_ne_bytes([r[4], r[5], r[6], r[7]]),
                    ]
                })
                .collect())
        });
        out.destroy(&ctx.device, &mut ctx.allocator);
        result
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn half_floats_decode_exactly() {
        assert_eq!(f16_to_f32(0x0000), 0.0);
        assert_eq!(f16_to_f32(0x3c00), 1.0);
        assert_eq!(f16_to_f32(0xc000), -2.0);
        assert_eq!(f16_to_f32(0x3555), 0.333_251_95);
        assert_eq!(f16_to_f32(0x0001), 2f32.powi(-24));
        assert_eq!(f16_to_f32(0x7bff), 65504.0);
        assert!(f16_to_f32(0x7c00).is_infinite());
        assert!(f16_to_f32(0x7e00).is_nan());
    }
}
