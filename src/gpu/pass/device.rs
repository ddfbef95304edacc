//! What the pass is built from: the host's device ([`PassDevice`]), the optional features it
//! enabled ([`DeviceFeatures`]) and who moves the vertices ([`Skinning`]). Read next:
//! `upload.rs` (the mesh goes up once).

use ash::vk;
use gpu_allocator::vulkan::Allocator;

use super::super::context::Context;

/// Who moves the vertices each frame.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[non_exhaustive]
pub enum Skinning {
    /// The vertex shader: joint-space vertices uploaded once, joints × 64 bytes per frame.
    #[default]
    Gpu,
    /// The CPU computes every world position each frame and uploads all vertices (16 bytes
    /// each); the GPU draws them as they are. For comparison (`--skinning cpu`).
    Cpu,
    /// The vertices given to `upload_mesh` are already world positions; nothing is written per
    /// frame and the joints passed to `write_palette` are ignored: the benchmark's baseline
    /// (what drawing costs with no skinning at all). Always present, so that turning on the
    /// `bench` feature adds no variant (features stay additive).
    Static,
    /// A compute pass skins every vertex once per frame into a device-local buffer (the skin
    /// cache, one per frame in flight), a second writes one flat normal per triangle, and a
    /// plain vertex shader draws from them: no geometry stage, so the geometry path's flat
    /// normals on any device (`--skinning compute`; `compute.rs`). The host records
    /// [`super::SkinPass::record_skinning`] before its rendering scope.
    Compute,
}

impl Skinning {
    /// Whether the uploaded vertices are already world positions (the benchmark's static path).
    pub(super) fn is_static(self) -> bool {
        self == Skinning::Static
    }
}

/// The optional device features the caller *enabled* on its device (see the module docs).
#[derive(Clone, Copy, Debug, Default)]
pub struct DeviceFeatures {
    /// `geometryShader`.
    pub geometry_shader: bool,
    /// `VK_EXT_transform_feedback` and its `transformFeedback` feature.
    pub transform_feedback: bool,
    /// `vertexPipelineStoresAndAtomics`.
    pub vertex_stores: bool,
    /// `wideLines`.
    pub wide_lines: bool,
    /// `independentBlend`: needed for more than one colour attachment, since the pass writes
    /// attachment 0 and gives the others a colour write mask of 0 (without the feature every
    /// attachment's blend state must be the same).
    pub independent_blend: bool,
}

/// The host's Vulkan objects the pass is created from. The pass keeps a clone of the device's
/// function table and the queue handle; the host keeps ownership of everything.
#[derive(Clone, Copy)]
pub struct PassDevice<'a> {
    /// The host's instance.
    pub instance: &'a ash::Instance,
    /// The physical device the host's device was created on.
    pub physical_device: vk::PhysicalDevice,
    /// The host's logical device; the pass keeps a clone of its function table.
    pub device: &'a ash::Device,
    /// A queue with graphics, from `queue_family`.
    pub queue: vk::Queue,
    /// The family of `queue`; the pass's command pools are created for it.
    pub queue_family: u32,
    /// What the device was created with.
    pub features: DeviceFeatures,
}

impl<'a> PassDevice<'a> {
    /// vkskin's own [`Context`] as a host, and its allocator.
    pub fn from_context(ctx: &'a mut Context) -> (PassDevice<'a>, &'a mut Allocator) {
        let host = PassDevice {
            instance: &ctx.instance,
            physical_device: ctx.physical_device,
            device: &ctx.device,
            queue: ctx.queue,
            queue_family: ctx.queue_family,
            features: DeviceFeatures {
                geometry_shader: ctx.features.geometry_shader,
                transform_feedback: ctx.features.transform_feedback,
                vertex_stores: ctx.features.vertex_stores,
                wide_lines: ctx.features.wide_lines,
                // vkskin's own harnesses draw into one colour attachment, or two with motion
                // vectors (gpu::motion), which need it.
                independent_blend: ctx.features.independent_blend,
            },
        };
        (host, &mut ctx.allocator)
    }
}
