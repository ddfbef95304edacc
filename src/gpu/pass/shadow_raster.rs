//! The compute path's shadow map without a rendering scope ([`SkinPass::record_shadow_raster`],
//! `--shadow-raster compute`): `shaders/shadow_raster.comp` rasterizes every triangle of the
//! skin cache into a storage buffer of depth bits, with an atomic minimum per texel: one
//! invocation a triangle, and a second, indirect dispatch for the few whose box is too big for
//! one invocation (a workgroup per 16 of their rows). The host clears the buffer to 1.0 before and copies it into its
//! `D32_SFLOAT` map after (vkskin's harness: `gpu::shadow`, `ShadowMaps::begin_raster` and
//! `end_raster`); lit.frag samples the map exactly as it samples the one the depth-only draw
//! ([`SkinPass::record_depth`]) makes, and the two maps hold the same depths
//! (`tests/gpu_shadow_raster.rs`).
//!
//! Why: the depth-only draw is the plain way and stays the default everywhere but here. On the
//! compute path the figure is already skinned, a figure's triangles are a texel or two in the
//! map, and a hardware rasterizer spends most of its time on such triangles per triangle
//! (setup and binning), not per texel. On lavapipe that setup is one CPU thread, and the
//! shadow's second pass over the triangles was most of what shadows cost (BENCHMARKS.md,
//! issue 18); this dispatch runs on every core. On a GPU the same holds for small triangles
//! (Nanite rasterizes them in compute); a mesh of a few huge triangles is the case it does
//! least well (a workgroup per 16 rows, 64 columns at a time, against a rasterizer's tiles).

use ash::vk;

use super::super::pipeline::{compute_pipeline, shader_module};
use super::super::{as_bytes, Error, Plain, Result, VkResultExt};
use super::{MeshId, SkinPass, Skinning, View};

/// The triangles, then the big ones (its `big` variant).
const SHADOW_RASTER_COMP: [&[u8]; 2] = [
    include_bytes!(concat!(env!("OUT_DIR"), "/shadow_raster.comp.spv")),
    include_bytes!(concat!(env!("OUT_DIR"), "/shadow_raster.comp.big.spv")),
];

/// The head of the list of big triangles: `VkDispatchIndirectCommand` (12 bytes) and the count.
const BIG_HEAD_BYTES: u64 = 16;

/// Bytes of one slot's list of big triangles for a mesh of `triangles` (any of them may be
/// big): the head, then 4 bytes a triangle.
pub(super) fn big_list_bytes(triangles: u64) -> u64 {
    BIG_HEAD_BYTES + 4 * triangles
}

/// `shadow_raster.comp`'s push block, 84 bytes.
#[repr(C)]
#[derive(Clone, Copy)]
struct RasterPush {
    light_from_world: [f32; 16],
    triangle_count: u32,
    size: u32,
    /// +1: cull a triangle whose edge function s = (x1 − x0)(y2 − y0) − (y1 − y0)(x2 − x0) is
    /// positive (s = −2a with a Vulkan's signed area: a back face, with the pipelines'
    /// COUNTER_CLOCKWISE front), −1 negative (FRONT), 0 none: `shadow::light_cull`'s choice, as
    /// the depth-only draw's cull mode.
    cull_sign: f32,
    bias_slope: f32,
    bias_constant: f32,
}
const _: () = assert!(std::mem::size_of::<RasterPush>() == 84);
// SAFETY: repr(C), 4-byte fields only, 84 bytes with no padding (asserted above).
unsafe impl Plain for RasterPush {}

/// The rasterizer's set layout (set 1: binding 0 the map's depth bits), pipeline layout (set 0
/// the skin cache's layout, set 1 that; [`RasterPush`]) and pipelines (the triangles, then the
/// big ones). Null handles until made, for a pass without shadows.
#[derive(Default)]
pub(super) struct RasterPipeline {
    pub(super) set_layout: vk::DescriptorSetLayout,
    layout: vk::PipelineLayout,
    pipelines: [vk::Pipeline; 2],
}

impl RasterPipeline {
    /// Makes the three; `cache_layout` is the skin cache's set layout (its bindings 2 and 3,
    /// the positions and the indices, are what the shader reads). On failure, what was made is
    /// left in `self` for [`RasterPipeline::destroy`].
    pub(super) fn create(
        &mut self,
        device: &ash::Device,
        cache_layout: vk::DescriptorSetLayout,
        cache: vk::PipelineCache,
    ) -> Result<()> {
        let binding = [vk::DescriptorSetLayoutBinding::default()
            .binding(0)
            .descriptor_type(vk::DescriptorType::STORAGE_BUFFER)
            .descriptor_count(1)
            .stage_flags(vk::ShaderStageFlags::COMPUTE)];
        let info = vk::DescriptorSetLayoutCreateInfo::default().bindings(&binding);
        // SAFETY: a valid create-info.
        self.set_layout = unsafe { device.create_descriptor_set_layout(&info, None) }
            .vk("vkCreateDescriptorSetLayout")?;
        let push = [vk::PushConstantRange::default()
            .stage_flags(vk::ShaderStageFlags::COMPUTE)
            .size(std::mem::size_of::<RasterPush>() as u32)];
        let sets = [cache_layout, self.set_layout];
        let info = vk::PipelineLayoutCreateInfo::default()
            .set_layouts(&sets)
            .push_constant_ranges(&push);
        // SAFETY: a valid create-info.
        self.layout =
            unsafe { device.create_pipeline_layout(&info, None) }.vk("vkCreatePipelineLayout")?;
        for (k, spv) in SHADOW_RASTER_COMP.iter().enumerate() {
            let module = shader_module(device, spv)?;
            let made = compute_pipeline(device, cache, self.layout, module);
            // SAFETY: the pipeline keeps what it needs.
            unsafe { device.destroy_shader_module(module, None) };
            self.pipelines[k] = made?;
        }
        Ok(())
    }

    /// Destroys what was made (null handles are ignored). The GPU must be done with it.
    pub(super) fn destroy(&self, device: &ash::Device) {
        // SAFETY: the caller waited for every frame that used them.
        unsafe {
            for p in self.pipelines {
                device.destroy_pipeline(p, None);
            }
            device.destroy_pipeline_layout(self.layout, None);
            device.destroy_descriptor_set_layout(self.set_layout, None);
        }
    }
}

impl SkinPass {
    /// The layout of the set [`SkinPass::record_shadow_raster`] writes through: binding 0, one
    /// storage buffer of `size × size` u32 (the map's depth bits, row-major), compute stage.
    /// `None` unless the pass skins in compute ([`Skinning::Compute`]) and was made with
    /// [`PassOptions::shadows`](super::PassOptions::shadows).
    pub fn shadow_raster_set_layout(&self) -> Option<vk::DescriptorSetLayout> {
        let layout = self.compute.as_ref()?.pipelines.raster.set_layout;
        (layout != vk::DescriptorSetLayout::null()).then_some(layout)
    }

    /// Records the compute rasterizer of mesh `mesh`'s shadow into `cmd`, **outside any
    /// rendering scope**, after [`SkinPass::record_skinning`] for slot `slot` in the same
    /// command buffer: two dispatches (the second indirect, for the triangles too big for one
    /// invocation; shadow_raster.comp says why) that write, for every texel centre of a `size × size` map
    /// a triangle of the skin cache covers seen through `light` (the key light's
    /// `clip_from_world`, standard depth, orthographic or with w positive over the figure), the
    /// nearer of its biased depth and what the texel held (an atomic minimum of the float's
    /// bits). `map` is a set of [`SkinPass::shadow_raster_set_layout`] pointing at a storage
    /// buffer of at least `size²` u32; `size` is 64 to 4096 (`shadow::SHADOW_SIZES`). A corner
    /// more than 2²⁰ texels outside the map leaves its triangle out (the shader's guard band).
    ///
    /// The host's part, which vkskin's harness does in `gpu::shadow`: before it, fill the
    /// buffer with the bits of 1.0 (`0x3F80_0000`, the clear) and a barrier from that fill to
    /// `COMPUTE_SHADER` storage reads and writes; after it, a barrier from `COMPUTE_SHADER`
    /// storage writes to the copy, and `vkCmdCopyBufferToImage` into the `D32_SFLOAT` map's
    /// depth aspect (a copy reads exactly these bits). The same faces are culled and the same
    /// depth bias applied as in [`SkinPass::record_depth`]'s pipelines, so lit.frag reads
    /// either map the same way. Returns the dispatches (2). Fails on a pass without the
    /// compute path's shadows, or before the slot's skin cache was written.
    pub fn record_shadow_raster(
        &self,
        cmd: vk::CommandBuffer,
        slot: usize,
        mesh: MeshId,
        light: &View,
        map: vk::DescriptorSet,
        size: u32,
    ) -> Result<u32> {
        let layout = self.shadow_raster_set_layout();
        let (Some(compute), Some(_), Skinning::Compute) = (&self.compute, layout, self.skinning)
        else {
            return Err(Error::Usage(
                "record_shadow_raster on a pass without compute skinning and shadows".into(),
            ));
        };
        if !crate::gpu::shadow::SHADOW_SIZES.contains(&size) {
            return Err(Error::Usage(format!(
                "record_shadow_raster into a map of {size} texels: the side must be 64 to 4096"
            )));
        }
        let i = self.index(mesh)?;
        let (cache, _) = self.ready_cache(compute, i, slot)?;
        let closed = self.meshes[i].mesh.as_ref().is_some_and(|m| m.gpu.closed);
        let cull = match crate::gpu::shadow::light_cull(light.clip_from_world, closed) {
            vk::CullModeFlags::BACK => 1.0,
            vk::CullModeFlags::FRONT => -1.0,
            _ => 0.0,
        };
        let push = RasterPush {
            light_from_world: light.clip_from_world.to_cols_array(),
            // The count the slot's list of big triangles was sized for (write_palette).
            triangle_count: cache.triangles(),
            size,
            cull_sign: cull,
            bias_slope: crate::gpu::shadow::BIAS_SLOPE,
            bias_constant: crate::gpu::shadow::BIAS_CONSTANT,
        };
        let raster = &compute.pipelines.raster;
        let Some(big) = cache.big() else {
            return Err(Error::Usage(
                "record_shadow_raster before the slot's write_palette".into(),
            ));
        };
        let (gx, gy) = super::compute::groups(push.triangle_count);
        use vk::AccessFlags2 as A;
        use vk::PipelineStageFlags2 as S;
        // The list's head zeroed before the first dispatch appends to it. Hazards, in order:
        // - write-after-read and write-after-write against this slot's last use of the list (a
        //   frame before, or the draw before this one in the same frame with --passes 3+): the
        //   second dispatch's indirect read and storage reads, the first's writes;
        // - read-after-write, fill → the first dispatch's atomics on the head;
        // - read-after-write, the first dispatch's list and map writes → the indirect read of
        //   the head and the second dispatch's reads and atomics.
        // Read-after-write on the positions: skin.comp wrote them in record_skinning, whose
        // barrier after it (hazard 1, compute writes → compute reads) covers every later
        // dispatch in the command buffer, these too. The indices were uploaded once.
        let barrier =
            |stages, accesses| super::compute::barrier(&self.device, cmd, stages, accesses);
        barrier(
            [S::COMPUTE_SHADER | S::DRAW_INDIRECT, S::ALL_TRANSFER],
            [A::SHADER_STORAGE_WRITE, A::TRANSFER_WRITE],
        );
        // SAFETY: cmd is recording outside rendering; the buffer outlives the submission.
        unsafe {
            self.device
                .cmd_fill_buffer(cmd, big.buffer(), 0, BIG_HEAD_BYTES, 0)
        };
        barrier(
            [S::ALL_TRANSFER, S::COMPUTE_SHADER],
            [
                A::TRANSFER_WRITE,
                A::SHADER_STORAGE_READ | A::SHADER_STORAGE_WRITE,
            ],
        );
        // SAFETY: cmd is recording outside rendering; the sets, the pipelines and the buffers
        // behind them outlive the submission (the host waits its fence before changing them).
        unsafe {
            let d = &self.device;
            d.cmd_bind_pipeline(cmd, vk::PipelineBindPoint::COMPUTE, raster.pipelines[0]);
            d.cmd_bind_descriptor_sets(
                cmd,
                vk::PipelineBindPoint::COMPUTE,
                raster.layout,
                0,
                &[cache.set(), map],
                &[],
            );
            d.cmd_push_constants(
                cmd,
                raster.layout,
                vk::ShaderStageFlags::COMPUTE,
                0,
                as_bytes(std::slice::from_ref(&push)),
            );
            d.cmd_dispatch(cmd, gx, gy, 1);
        }
        barrier(
            [S::COMPUTE_SHADER, S::DRAW_INDIRECT | S::COMPUTE_SHADER],
            [
                A::SHADER_STORAGE_WRITE,
                A::INDIRECT_COMMAND_READ | A::SHADER_STORAGE_READ | A::SHADER_STORAGE_WRITE,
            ],
        );
        // SAFETY: as above; the sets and push constants stay bound across the pipeline change
        // (same layout).
        unsafe {
            let d = &self.device;
            d.cmd_bind_pipeline(cmd, vk::PipelineBindPoint::COMPUTE, raster.pipelines[1]);
            d.cmd_dispatch_indirect(cmd, big.buffer(), 0);
        }
        Ok(2)
    }
}
