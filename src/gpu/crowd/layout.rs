//! The GPU side's shapes: cull.comp's indirect commands ([`Draws`]) and push constants
//! ([`CullPush`]), the descriptor set layouts, and the draw and cull pipelines. Read next:
//! `resources.rs` (the buffers and sets made for them).

use ash::vk;

use super::super::pass::{PassDevice, PassOptions};
use super::super::pipeline::{
    compute_pipeline, graphics_pipeline, shader_module, Attachments, NormalMode, Raster,
    VertexInput, CROWD_VERT, CULL_COMP, FLAT_GEOM, LIT_FRAG, LIT_FRAG_DERIVATIVES,
    LIT_FRAG_DERIVATIVES_SHADOWS, LIT_FRAG_SHADOWS,
};
use super::super::{Error, Plain, Result, VkResultExt};
use super::{CrowdPass, CrowdPath, MAX_LODS};
use crate::mesh::blend::BlendMode;

/// Bytes of one `VkDrawIndexedIndirectCommand` in [`Draws`], and where its instance count is.
pub(super) const DRAW_STRIDE: u64 = std::mem::size_of::<[u32; 5]>() as u64;
pub(super) const INSTANCE_COUNT_OFFSET: u64 = 4;
/// Where [`Draws::culled`] and [`Draws::shadow_only`] are.
pub(super) const CULLED_OFFSET: u64 = std::mem::offset_of!(Draws, culled) as u64;
pub(super) const SHADOW_ONLY_OFFSET: u64 = std::mem::offset_of!(Draws, shadow_only) as u64;
/// Where the shadow map's commands (and, × the most members, its visible lists) start:
/// after the camera's [`MAX_LODS`].
pub(super) const SHADOW_LISTS: usize = MAX_LODS;

/// `VkDrawIndexedIndirectCommand` × 3 for the camera, × 3 for the shadow map, the culled count
/// and the count of members drawn only into the map: cull.comp's `Draws`, 128 bytes.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default)]
pub(super) struct Draws {
    pub(super) commands: [[u32; 5]; 2 * MAX_LODS],
    pub(super) culled: u32,
    pub(super) shadow_only: u32,
}
const _: () = assert!(std::mem::size_of::<Draws>() == 128);
// SAFETY: only u32s, 128 bytes (asserted): no padding.
unsafe impl Plain for Draws {}

/// cull.comp's push constants, 128 bytes (the least every device allows).
#[repr(C)]
#[derive(Clone, Copy, Debug)]
pub(super) struct CullPush {
    pub(super) clip_from_world: [f32; 16],
    pub(super) eye_scale: [f32; 4],
    pub(super) counts: [u32; 4],
    pub(super) lod_pixels: [f32; 4],
    /// xyz: towards the key light; w: the lowest height a member reaches (its shadow's end).
    pub(super) light: [f32; 4],
}
const _: () = assert!(std::mem::size_of::<CullPush>() == 128);
// SAFETY: f32/u32 only, 128 bytes: no padding.
unsafe impl Plain for CullPush {}

pub(super) const SET_BINDINGS: u32 = 4;
pub(super) const CULL_BINDINGS: u32 = 5;

pub(super) fn set_layout(
    device: &ash::Device,
    count: u32,
    stage: vk::ShaderStageFlags,
) -> Result<vk::DescriptorSetLayout> {
    let bindings: Vec<_> = (0..count)
        .map(|b| {
            vk::DescriptorSetLayoutBinding::default()
                .binding(b)
                .descriptor_type(vk::DescriptorType::STORAGE_BUFFER)
                .descriptor_count(1)
                .stage_flags(stage)
        })
        .collect();
    let info = vk::DescriptorSetLayoutCreateInfo::default().bindings(&bindings);
    // SAFETY: a valid create-info.
    unsafe { device.create_descriptor_set_layout(&info, None) }.vk("vkCreateDescriptorSetLayout")
}

pub(super) fn write_set(device: &ash::Device, set: vk::DescriptorSet, buffers: &[vk::Buffer]) {
    let infos: Vec<[vk::DescriptorBufferInfo; 1]> = buffers
        .iter()
        .map(|&b| {
            [vk::DescriptorBufferInfo::default()
                .buffer(b)
                .range(vk::WHOLE_SIZE)]
        })
        .collect();
    let writes: Vec<_> = infos
        .iter()
        .enumerate()
        .map(|(i, info)| {
            vk::WriteDescriptorSet::default()
                .dst_set(set)
                .dst_binding(i as u32)
                .descriptor_type(vk::DescriptorType::STORAGE_BUFFER)
                .buffer_info(info)
        })
        .collect();
    // SAFETY: the set is not in use (fresh, or the device is idle).
    unsafe { device.update_descriptor_sets(&writes, &[]) };
}

impl CrowdPass {
    pub(super) fn create_pipelines(
        &mut self,
        host: &PassDevice,
        options: &PassOptions,
    ) -> Result<()> {
        let device = host.device;
        let normals = match options.normals {
            Some(n) => n,
            None if host.features.geometry_shader => NormalMode::Geometry,
            None => NormalMode::Derivatives,
        };
        if normals == NormalMode::Geometry && !host.features.geometry_shader {
            return Err(Error::MissingFeature {
                device: "the device".into(),
                feature: "geometryShader",
                advice: "use the derivative-normal path (NormalMode::Derivatives)",
            });
        }
        let path = match self.path {
            CrowdPath::Baked => 0,
            CrowdPath::Palettes => 1,
        };
        let mode = match self.mode {
            BlendMode::Rigid => 0,
            BlendMode::Linear => 1,
            BlendMode::DualQuat => 2,
        };
        let input = if self.mode == BlendMode::Rigid {
            VertexInput::Skin
        } else {
            VertexInput::Blend
        };
        let attachments = Attachments::from_options(options);
        let attachments = &attachments;
        let mut modules = Vec::new();
        let result = (|| {
            let mut module = |spv: &[u8]| -> Result<vk::ShaderModule> {
                let m = shader_module(device, spv)?;
                modules.push(m);
                Ok(m)
            };
            use vk::ShaderStageFlags as S;
            let vert = module(CROWD_VERT[path][mode][0])?;
            let mut stages = vec![(S::VERTEX, vert)];
            match normals {
                NormalMode::Geometry => {
                    stages.push((S::GEOMETRY, module(FLAT_GEOM)?));
                    let lit = [LIT_FRAG, LIT_FRAG_SHADOWS][options.shadows as usize];
                    stages.push((S::FRAGMENT, module(lit)?));
                }
                NormalMode::Derivatives => {
                    let lit = [LIT_FRAG_DERIVATIVES, LIT_FRAG_DERIVATIVES_SHADOWS]
                        [options.shadows as usize];
                    stages.push((S::FRAGMENT, module(lit)?));
                }
            }
            if options.shadows {
                // The members' shadows: crowd.vert alone into the shadow map (gpu::shadow).
                self.depth_pipeline = graphics_pipeline(
                    device,
                    self.layout,
                    &super::super::shadow::depth_attachments(options.pipeline_cache),
                    &[(S::VERTEX, vert)],
                    Raster::Shadow,
                    input,
                )?;
            }
            for (i, cull) in [vk::CullModeFlags::BACK, vk::CullModeFlags::NONE]
                .into_iter()
                .enumerate()
            {
                self.pipelines[i] = graphics_pipeline(
                    device,
                    self.layout,
                    attachments,
                    &stages,
                    Raster::Triangles(cull),
                    input,
                )?;
            }
            if host.features.vertex_stores {
                // The capture: the vertex stage's world positions by storage writes, the
                // rasterizer off.
                let capture = [
                    (S::VERTEX, module(CROWD_VERT[path][mode][1])?),
                    (S::FRAGMENT, module(LIT_FRAG_DERIVATIVES)?),
                ];
                self.capture = Some(graphics_pipeline(
                    device,
                    self.layout,
                    attachments,
                    &capture,
                    Raster::Discard,
                    input,
                )?);
            }
            let comp = module(CULL_COMP)?;
            self.cull =
                compute_pipeline(device, vk::PipelineCache::null(), self.cull_layout, comp)?;
            Ok(())
        })();
        for m in modules {
            // SAFETY: pipelines keep what they need.
            unsafe { device.destroy_shader_module(m, None) };
        }
        result
    }
}
