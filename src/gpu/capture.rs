//! Reading back what the GPU computed: the capture harness behind `vkskin skin --gpu`.
//!
//! Owns, for the length of one [`Renderer::capture`] call: a `GpuToCpu` buffer the pass's
//! capture pipeline writes into (transform feedback of `flat.geom`, or `skin.vert`'s storage
//! writes on the derivative path) and a one-time command buffer. The pass records the capture
//! draw ([`super::pass::SkinPass`]); this harness allocates, submits, waits and decodes.

use ash::vk;
use glam::{Mat4, Vec3};
use gpu_allocator::MemoryLocation;

use super::buffer::{self, Buffer};
use super::pass::Skinning;
use super::pipeline::NormalMode;
use super::renderer::Renderer;
use super::{Error, Result};

/// What the GPU pipeline itself produced for one pose.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Capture {
    /// World position of every triangle corner, three per triangle, in index-buffer order.
    pub positions: Vec<[f32; 3]>,
    /// One unit normal per triangle.
    pub normals: Vec<[f32; 3]>,
    /// Whether `normals` came from the GPU (the geometry stage, by transform feedback) or were
    /// computed on the CPU from the captured positions (the derivative path computes its
    /// normals per pixel, which cannot be captured per triangle).
    pub normals_from_gpu: bool,
}

impl Renderer {
    /// Runs the skinning pipeline once for `joints` and returns what the GPU computed: every
    /// triangle corner's world position and every triangle's normal.
    ///
    /// Geometry-shader path: transform feedback of `flat.geom`'s output (positions *and* the
    /// normals it computed; needs `VK_EXT_transform_feedback`). Derivative path: `skin.vert`
    /// stores each world position into a buffer (needs `vertexPipelineStoresAndAtomics`); the
    /// normals are then computed on the CPU from those positions, since that path's normals only
    /// exist per pixel. Always skins on the GPU, whatever [`super::Skinning`] the renderer
    /// draws with. Compute path ([`Skinning::Compute`]): the skin cache itself, read back (the
    /// positions skin.comp wrote, the normals face_normals.comp wrote: both from the GPU).
    pub fn capture(&mut self, joints: &[Mat4]) -> Result<Capture> {
        if self.pass().skinning() == Skinning::Compute {
            return self.capture_cache(joints);
        }
        let (ctx, pool, target, pass, frame0) = self.capture_parts();
        let spec = pass.capture_spec()?;
        // Frame slot 0's palette is free once its fence has signalled (its picture stays
        // pending).
        frame0.wait(&ctx.device)?;
        pass.write_joints(&mut ctx.allocator, 0, joints)?;
        let out = Buffer::new(
            &ctx.device,
            &mut ctx.allocator,
            "capture",
            spec.size,
            spec.usage,
            MemoryLocation::GpuToCpu,
        )?;
        let device = &ctx.device;
        let mut recorded = Ok(());
        let submitted = buffer::one_time_submit(device, ctx.queue, pool, |cmd| {
            target.begin(device, cmd);
            recorded = pass.record_capture(cmd, 0, &out);
            target.end(device, cmd, None);
            buffer::barrier_to_host(device, cmd, out.buffer(), spec.written);
        });
        let capture = submitted
            .and(recorded)
            .and_then(|()| decode(pass.normal_mode(), out.mapped()?, pass.indices()));
        out.destroy(&ctx.device, &mut ctx.allocator);
        capture
    }
}

impl Renderer {
    /// The compute path's capture: slot 0's skin cache, dispatched for `joints` and copied out.
    fn capture_cache(&mut self, joints: &[Mat4]) -> Result<Capture> {
        let (ctx, pool, _, pass, frame0) = self.capture_parts();
        // Frame slot 0's palette and skin cache are free once its fence has signalled.
        frame0.wait(&ctx.device)?;
        pass.write_palette(&mut ctx.allocator, 0, joints)?;
        let out = Buffer::new(
            &ctx.device,
            &mut ctx.allocator,
            "skin cache capture",
            pass.skin_cache_bytes(),
            vk::BufferUsageFlags::TRANSFER_DST,
            MemoryLocation::GpuToCpu,
        )?;
        let device = &ctx.device;
        let mut recorded = Ok(0);
        let submitted = buffer::one_time_submit(device, ctx.queue, pool, |cmd| {
            recorded = pass
                .record_skinning(cmd, 0)
                .and_then(|()| pass.record_cache_copy(cmd, 0, &out));
            buffer::barrier_to_host(
                device,
                cmd,
                out.buffer(),
                (
                    vk::PipelineStageFlags2::COPY,
                    vk::AccessFlags2::TRANSFER_WRITE,
                ),
            );
        });
        let capture = submitted.and(recorded).and_then(|split| {
            let bytes = out.mapped()?;
            let split = (split as usize).min(bytes.len());
            let floats = |b: &[u8]| -> Vec<[f32; 3]> {
                b.chunks_exact(12)
                    .map(|c| {
                        let f = |k: usize| f32::from_ne_bytes([c[k], c[k + 1], c[k + 2], c[k + 3]]);
                        [f(0), f(4), f(8)]
                    })
                    .collect()
            };
            let world = floats(&bytes[..split]);
            let triangles = pass.indices().len() / 3;
            Ok(Capture {
                positions: pass
                    .indices()
                    .iter()
                    .map(|&i| world.get(i as usize).copied().unwrap_or([f32::NAN; 3]))
                    .collect(),
                // Octahedral: two floats a triangle (shaders/octahedral.glsl).
                normals: bytes[split..]
                    .chunks_exact(8)
                    .take(triangles)
                    .map(|c| {
                        let f = |k: usize| f32::from_ne_bytes([c[k], c[k + 1], c[k + 2], c[k + 3]]);
                        super::pass::oct_decode([f(0), f(4)])
                    })
                    .collect(),
                normals_from_gpu: true,
            })
        });
        out.destroy(&ctx.device, &mut ctx.allocator);
        capture
    }
}

/// Turns the capture buffer into positions per corner and normals per triangle.
fn decode(normals: NormalMode, bytes: &[u8], indices: &[u32]) -> Result<Capture> {
    let floats: Vec<f32> = bytes
        .chunks_exact(4)
        .map(|b| f32::from_ne_bytes([b[0], b[1], b[2], b[3]]))
        .collect();
    let triangles = indices.len() / 3;
    let mut cap = Capture::default();
    match normals {
        NormalMode::Geometry => {
            // POI 16: transform feedback records every corner flat.geom emitted: world, normal.
            let records: Vec<&[f32]> = floats.chunks_exact(6).take(triangles * 3).collect();
            if records.len() < triangles * 3 {
                return Err(Error::Usage(
                    "transform feedback captured too little".into(),
                ));
            }
            cap.positions = records.iter().map(|r| [r[0], r[1], r[2]]).collect();
            cap.normals = records
                .chunks_exact(3)
                .map(|t| [t[0][3], t[0][4], t[0][5]])
                .collect();
            cap.normals_from_gpu = true;
        }
        NormalMode::Derivatives => {
            let world: Vec<[f32; 3]> = floats.chunks_exact(4).map(|r| [r[0], r[1], r[2]]).collect();
            cap.positions = indices
                .iter()
                .map(|&i| world.get(i as usize).copied().unwrap_or([f32::NAN; 3]))
                .collect();
            cap.normals = cap
                .positions
                .chunks_exact(3)
                .map(|t| {
                    let (a, b, c) = (Vec3::from(t[0]), Vec3::from(t[1]), Vec3::from(t[2]));
                    crate::mesh::cpu_skin::face_normal(a, b, c).to_array()
                })
                .collect();
            cap.normals_from_gpu = false;
        }
    }
    Ok(cap)
}
