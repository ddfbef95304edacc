//! The compute skinning path ([`Skinning::Compute`], `--skinning compute`): skin once, draw
//! with a plain vertex shader. Read next: `meshes.rs` (several meshes on one pass).
//!
//! Per frame, before the host's rendering scope ([`SkinPass::record_skinning`]), two dispatches
//! per mesh: `shaders/skin.comp` skins every vertex with the same `skinning.glsl` functions as
//! the vertex shaders (rigid, linear or dual quaternion, from the same palette
//! [`SkinPass::write_palette`] wrote) into a device-local buffer of packed positions, and
//! `shaders/face_normals.comp` writes one flat normal per triangle from the skinned corners
//! (`normal.glsl`'s `flat_normal`, exactly `flat.geom`'s math). Inside the scope
//! ([`SkinPass::record`]) `shaders/cache.vert` draws the triangles non-indexed, pulling each
//! corner's position, joint and its triangle's normal from storage buffers, and hands
//! `lit.frag` exactly what `flat.geom` would have: no geometry stage anywhere, so the path
//! draws the geometry path's flat normals on a device without `geometryShader` (MoltenVK,
//! WebGPU, many mobile drivers). That is Unreal's GPU skin cache and Wicked Engine's compute
//! skinning: every pass of the frame that draws the mesh (a depth pre-pass, a shadow map, the
//! picture) reads the one skinned buffer instead of skinning again.
//!
//! Owns, per mesh ([`MeshCache`]): a descriptor pool and per frame slot a descriptor set and
//! two device-local buffers (the skin cache: 12 bytes a vertex, 8 a triangle,
//! [`SkinPass::skin_cache_bytes`]); and once ([`ComputePipelines`]) the set layout, two
//! pipeline layouts (compute, draw) and the pipelines. A slot's buffers and set are only touched
//! when the host writes that slot's palette, after waiting its fence, so no frame in flight
//! reads what changes.

use ash::vk;
use gpu_allocator::vulkan::Allocator;
use gpu_allocator::MemoryLocation;

use super::super::buffer::Buffer;
use super::super::pipeline::{
    compute_pipeline, graphics_pipeline, lit_frag, shader_module, Attachments, NormalMode, Raster,
    Shading, VertexInput,
};
use super::super::{as_bytes, Error, Result, VkResultExt, VERTEX_BYTES};
use super::record::push_constants;
use super::{Lighting, SkinPass, Skinning, View};
use crate::mesh::blend::BlendMode;

macro_rules! spv {
    ($name:literal) => {
        include_bytes!(concat!(env!("OUT_DIR"), "/", $name, ".spv")).as_slice()
    };
}
/// skin.comp by mode: rigid, linear, dual quaternion, then the eight-influence blends.
const SKIN_COMP: [&[u8]; 5] = [
    spv!("skin.comp"),
    spv!("skin.comp.linear"),
    spv!("skin.comp.dualquat"),
    spv!("skin.comp.linear8"),
    spv!("skin.comp.dualquat8"),
];
const FACE_NORMALS_COMP: &[u8] = spv!("face_normals.comp");
/// cache.vert for `SkinVertex` sources (rigid) and `BlendVertex` sources (blended).
const CACHE_VERT: [&[u8]; 2] = [spv!("cache.vert"), spv!("cache.vert.blended")];
/// The same with motion vectors (the previous positions and camera, locations 3 and 4).
const CACHE_VERT_MOTION: [&[u8]; 2] =
    [spv!("cache.vert.motion"), spv!("cache.vert.blended_motion")];
/// The shadow map's draw: positions and indices only, gl_Position only.
const CACHE_VERT_DEPTH: &[u8] = spv!("cache.vert.depth");
/// The set number of the skin cache in the draws (set 0 in the dispatches): after the pass's
/// sets 0 to 2, so that the host's shadow map at set 2 stays bound (cache.vert's header).
const CACHE_SET: u32 = 3;
/// Bindings of the cache's set: 0 palette, 1 source, 2 positions, 3 indices, 4 normals,
/// 5 second influences, 6 the previous frame's positions, 7 the slot's motion block, 8 the
/// compute shadow rasterizer's list of big triangles (shadow_raster.rs).
const BINDINGS: u32 = 9;

/// skin.comp's and face_normals.comp's `local_size_x`.
const GROUP: u32 = 64;
/// The fewest groups every device dispatches in x (`maxComputeWorkGroupCount[0]` ≥ 65535);
/// bigger meshes go on in y (the shaders fold y back into one index).
const MAX_GROUPS_X: u32 = 65535;
/// Bytes of the skin cache per vertex (a packed vec3 position) and per triangle (its normal).
pub(crate) const POSITION_BYTES: u64 = 12;
/// Octahedral, two f32 (`shaders/octahedral.glsl`): 8 bytes, not a vec3's 12, keeps the cache
/// under 32 bytes a vertex on a closed mesh (about two triangles a vertex: 12 + 2 × 8 = 28).
pub(crate) const NORMAL_BYTES: u64 = 8;
/// Bytes per vertex of the second set of four influences (`JOINTS_1`/`WEIGHTS_1`).
pub(crate) const SECOND_BYTES: u64 = 16;

pub use crate::mesh::blend8::SecondInfluences;
const _: () = assert!(std::mem::size_of::<SecondInfluences>() as u64 == SECOND_BYTES);
// SAFETY: repr(C), u16 fields only, 16 bytes with no padding (asserted above).
unsafe impl super::super::Plain for SecondInfluences {}

/// The compute path's layouts and pipelines (made by [`SkinPass::new`] for
/// [`Skinning::Compute`] only).
pub(super) struct ComputePipelines {
    /// Set 0 of the dispatches and set 3 of the draws: binding 0 the palette, 1 the source
    /// vertices, 2 the skinned positions, 3 the indices, 4 the normals, 5 the second four
    /// influences (`shaders/skin.comp`'s header), 6 the previous frame's positions and 7 the
    /// slot's motion block (motion vectors only: cache.vert's `motion` variants), 8 the
    /// compute shadow rasterizer's big triangles (with shadows only: shadow_raster.comp).
    pub(super) set_layout: vk::DescriptorSetLayout,
    /// The set and 8 bytes of push constants (vertex and triangle counts), compute stage.
    compute_layout: vk::PipelineLayout,
    /// The pass's sets 0 to 2 (the same layouts as the pass's pipeline layout: set 2 is the
    /// host's shadow map), the cache at set 3, and `common.glsl`'s 128-byte `Push`, vertex and
    /// fragment stages. Compatible with the pass's layout for sets 0 to 2, so a set 2 the host
    /// bound through [`SkinPass::pipeline_layout`] stays bound across these draws.
    draw_layout: vk::PipelineLayout,
    /// skin.comp in the order of [`SKIN_COMP`].
    skin: [vk::Pipeline; 5],
    normals: vk::Pipeline,
    /// cache.vert → lit.frag: [rigid, blended] × [back faces culled, two-sided].
    draw: [[vk::Pipeline; 2]; 2],
    /// With shadows: cache.vert's `depth` variant alone into the shadow map (null without).
    depth: vk::Pipeline,
    /// With shadows: the shadow map rasterized in a compute shader instead (shadow_raster.rs;
    /// null handles without).
    pub(super) raster: super::shadow_raster::RasterPipeline,
}

/// The pass's own set layouts (sets 0 to 2 of its pipeline layout), for the draw layout.
pub(super) struct PassSets(pub(super) [vk::DescriptorSetLayout; 3]);

impl ComputePipelines {
    pub(super) fn new(
        device: &ash::Device,
        attachments: &Attachments,
        pass_sets: &PassSets,
    ) -> Result<Self> {
        let mut p = ComputePipelines {
            set_layout: vk::DescriptorSetLayout::null(),
            compute_layout: vk::PipelineLayout::null(),
            draw_layout: vk::PipelineLayout::null(),
            skin: [vk::Pipeline::null(); 5],
            normals: vk::Pipeline::null(),
            draw: [[vk::Pipeline::null(); 2]; 2],
            depth: vk::Pipeline::null(),
            raster: Default::default(),
        };
        match p.create(device, attachments, pass_sets) {
            Ok(()) => Ok(p),
            Err(e) => {
                p.destroy(device);
                Err(e)
            }
        }
    }

    fn create(
        &mut self,
        device: &ash::Device,
        attachments: &Attachments,
        pass_sets: &PassSets,
    ) -> Result<()> {
        use vk::ShaderStageFlags as S;
        // Binding 8 (the shadow rasterizer's list) is the dispatches' alone: a binding visible
        // to the vertex stage counts against its maxPerStageDescriptorStorageBuffers.
        let bindings: Vec<_> = (0..BINDINGS)
            .map(|b| {
                vk::DescriptorSetLayoutBinding::default()
                    .binding(b)
                    .descriptor_type(vk::DescriptorType::STORAGE_BUFFER)
                    .descriptor_count(1)
                    .stage_flags(if b == 8 {
                        S::COMPUTE
                    } else {
                        S::COMPUTE | S::VERTEX
                    })
            })
            .collect();
        let info = vk::DescriptorSetLayoutCreateInfo::default().bindings(&bindings);
        // SAFETY: a valid create-info.
        self.set_layout = unsafe { device.create_descriptor_set_layout(&info, None) }
            .vk("vkCreateDescriptorSetLayout")?;
        let layout = |sets: &[vk::DescriptorSetLayout], stages: S, size: usize| {
            let push = [vk::PushConstantRange::default()
                .stage_flags(stages)
                .size(size as u32)];
            let info = vk::PipelineLayoutCreateInfo::default()
                .set_layouts(sets)
                .push_constant_ranges(&push);
            // SAFETY: a valid create-info.
            unsafe { device.create_pipeline_layout(&info, None) }.vk("vkCreatePipelineLayout")
        };
        self.compute_layout = layout(&[self.set_layout], S::COMPUTE, 8)?;
        let [joints, capture, shadow] = pass_sets.0;
        self.draw_layout = layout(
            &[joints, capture, shadow, self.set_layout],
            S::VERTEX | S::FRAGMENT,
            std::mem::size_of::<super::super::pipeline::PushConstants>(),
        )?;
        let mut modules = Vec::new();
        let result = (|| {
            let mut module = |spv: &[u8]| -> Result<vk::ShaderModule> {
                let m = shader_module(device, spv)?;
                modules.push(m);
                Ok(m)
            };
            let compute = |module: vk::ShaderModule| {
                compute_pipeline(device, attachments.cache, self.compute_layout, module)
            };
            for (k, spv) in SKIN_COMP.iter().enumerate() {
                self.skin[k] = compute(module(spv)?)?;
            }
            self.normals = compute(module(FACE_NORMALS_COMP)?)?;
            // lit.frag's geometry variant: it takes flat.geom's outputs, which cache.vert makes;
            // with shadows it reads the map at set 2, with motion vectors it writes attachment 1
            // from inputs 3 and 4 (cache.vert's motion variant), as on the vertex path.
            let frag = match &attachments.shading {
                Shading::Clay => Some(module(lit_frag(
                    NormalMode::Geometry,
                    attachments.shadows,
                    attachments.motion,
                ))?),
                Shading::Host(spv) => Some(module(spv)?),
                Shading::DepthOnly => None,
            };
            let verts = if attachments.motion {
                CACHE_VERT_MOTION
            } else {
                CACHE_VERT
            };
            for (k, spv) in verts.iter().enumerate() {
                let mut stages = vec![(S::VERTEX, module(spv)?)];
                stages.extend(frag.map(|f| (S::FRAGMENT, f)));
                for (c, cull) in [vk::CullModeFlags::BACK, vk::CullModeFlags::NONE]
                    .into_iter()
                    .enumerate()
                {
                    self.draw[k][c] = graphics_pipeline(
                        device,
                        self.draw_layout,
                        attachments,
                        &stages,
                        Raster::Triangles(cull),
                        VertexInput::Pulled,
                    )?;
                }
            }
            if attachments.shadows {
                // The shadow map's draw: the vertex stage alone, into the map's format, the
                // faces towards the light (both for an open mesh) and the slope-scaled bias
                // (Raster::ShadowCulled), as the vertex path's depth pipelines; it reads the
                // same skin cache as the picture, and skins nothing.
                let map = super::super::shadow::depth_attachments(attachments.cache);
                let stages = [(S::VERTEX, module(CACHE_VERT_DEPTH)?)];
                self.depth = graphics_pipeline(
                    device,
                    self.draw_layout,
                    &map,
                    &stages,
                    Raster::ShadowCulled,
                    VertexInput::Pulled,
                )?;
                // The same map without a rendering scope: shadow_raster.comp over the same
                // skin cache (set 0, its positions and indices).
                self.raster
                    .create(device, self.set_layout, attachments.cache)?;
            }
            Ok(())
        })();
        for m in modules {
            // SAFETY: pipelines keep what they need; modules may go after creation.
            unsafe { device.destroy_shader_module(m, None) };
        }
        result
    }

    /// Destroys what was made (null handles are ignored). The GPU must be done with it.
    pub(super) fn destroy(&self, device: &ash::Device) {
        // SAFETY: the caller waited for every frame that used them.
        unsafe {
            for p in self
                .skin
                .iter()
                .chain([&self.normals, &self.depth])
                .chain(self.draw.iter().flatten())
            {
                device.destroy_pipeline(*p, None);
            }
            self.raster.destroy(device);
            device.destroy_pipeline_layout(self.draw_layout, None);
            device.destroy_pipeline_layout(self.compute_layout, None);
            device.destroy_descriptor_set_layout(self.set_layout, None);
        }
    }
}

/// One frame slot of one mesh's skin cache.
pub(super) struct CacheSlot {
    set: vk::DescriptorSet,
    /// Packed world positions, 12 bytes a vertex (skin.comp writes, the rest read).
    positions: Option<Buffer>,
    /// One flat normal per triangle, octahedral, 8 bytes (face_normals.comp writes, cache.vert
    /// reads).
    normals: Option<Buffer>,
    /// With motion vectors: the skinned positions of the frame before, copied in by this
    /// frame's command buffer from the slot the previous frame wrote (record_skinning).
    previous: Option<Buffer>,
    /// With shadows: the compute shadow rasterizer's list of the triangles too big for one
    /// invocation, behind its indirect dispatch's arguments (shadow_raster.rs): 16 bytes and
    /// 4 a triangle.
    big: Option<Buffer>,
    /// The slot whose positions are this frame's previous ones (`None`: no frame before of
    /// this mesh and mode, or motion vectors off; then binding 6 is this slot's own positions,
    /// zero motion).
    previous_from: Option<usize>,
    /// Vertices and triangles the set was last pointed for.
    counts: [u32; 2],
    /// The blend mode (and whether with eight influences) the set was last pointed for: the
    /// source buffer and the pipeline depend on it. `None` until the slot is first written.
    ready: Option<(BlendMode, bool)>,
}

/// One mesh's skin cache: per frame slot its buffers and set, from a pool of its own.
pub(super) struct MeshCache {
    pool: vk::DescriptorPool,
    slots: Vec<CacheSlot>,
    /// The slot the last frame was prepared in, with the counts and mode it was prepared for:
    /// the next frame's previous positions, when they match (motion vectors).
    last: Option<(usize, [u32; 2], BlendMode)>,
}

impl MeshCache {
    fn new(device: &ash::Device, layout: vk::DescriptorSetLayout, frames: usize) -> Result<Self> {
        let sizes = [vk::DescriptorPoolSize::default()
            .ty(vk::DescriptorType::STORAGE_BUFFER)
            .descriptor_count(BINDINGS * frames as u32)];
        let info = vk::DescriptorPoolCreateInfo::default()
            .max_sets(frames as u32)
            .pool_sizes(&sizes);
        // SAFETY: a valid create-info.
        let pool =
            unsafe { device.create_descriptor_pool(&info, None) }.vk("vkCreateDescriptorPool")?;
        let mut cache = MeshCache {
            pool,
            slots: Vec::with_capacity(frames),
            last: None,
        };
        for _ in 0..frames {
            match super::allocate_set(device, pool, layout) {
                Ok(set) => cache.slots.push(CacheSlot {
                    set,
                    positions: None,
                    normals: None,
                    previous: None,
                    big: None,
                    previous_from: None,
                    counts: [0; 2],
                    ready: None,
                }),
                Err(e) => {
                    // SAFETY: nothing uses the pool or its sets yet.
                    unsafe { device.destroy_descriptor_pool(pool, None) };
                    return Err(e);
                }
            }
        }
        Ok(cache)
    }

    pub(super) fn destroy(self, device: &ash::Device, allocator: &mut Allocator) {
        for s in self.slots.into_iter().rev() {
            for b in [s.big, s.previous, s.normals, s.positions]
                .into_iter()
                .flatten()
            {
                b.destroy(device, allocator);
            }
        }
        // SAFETY: the caller waited for every frame that used the sets.
        unsafe { device.destroy_descriptor_pool(self.pool, None) };
    }
}

impl CacheSlot {
    /// The slot's set: set 0 of the dispatches, set 3 of the draws.
    pub(super) fn set(&self) -> vk::DescriptorSet {
        self.set
    }

    /// The compute shadow rasterizer's list of big triangles (with shadows only).
    pub(super) fn big(&self) -> Option<&Buffer> {
        self.big.as_ref()
    }

    /// The triangles the slot was last prepared for (its buffers' sizes).
    pub(super) fn triangles(&self) -> u32 {
        self.counts[1]
    }
}

/// The compute path's state in the pass.
pub(super) struct ComputeState {
    pub(super) pipelines: ComputePipelines,
    /// Indexed like the pass's meshes; grown when a mesh is first written.
    pub(super) meshes: Vec<MeshCache>,
}

impl ComputeState {
    pub(super) fn destroy(self, device: &ash::Device, allocator: &mut Allocator) {
        for m in self.meshes.into_iter().rev() {
            m.destroy(device, allocator);
        }
        self.pipelines.destroy(device);
    }
}

/// Groups for `n` invocations of [`GROUP`]: up to 65535 in x, the rest in y.
pub(super) fn groups(n: u32) -> (u32, u32) {
    let groups = n.div_ceil(GROUP);
    if groups <= MAX_GROUPS_X {
        (groups, 1)
    } else {
        (MAX_GROUPS_X, groups.div_ceil(MAX_GROUPS_X))
    }
}

/// A buffer of `size` bytes in `slot`, kept when it has that size already (`slot` is free: the
/// host waited its fence).
fn fit(
    device: &ash::Device,
    allocator: &mut Allocator,
    slot: &mut Option<Buffer>,
    name: &str,
    size: u64,
    usage: vk::BufferUsageFlags,
) -> Result<()> {
    let size = size.max(12);
    if slot.as_ref().is_some_and(|b| b.size() == size) {
        return Ok(());
    }
    if let Some(old) = slot.take() {
        old.destroy(device, allocator);
    }
    // Device-local: written and read only by the GPU, the CPU never maps it. TRANSFER_SRC for
    // the capture (`Renderer::capture` on this path) and the copy of the previous positions,
    // TRANSFER_DST for that copy's destination.
    *slot = Some(Buffer::new(
        device,
        allocator,
        name,
        size,
        vk::BufferUsageFlags::STORAGE_BUFFER | usage,
        MemoryLocation::GpuOnly,
    )?);
    Ok(())
}

impl SkinPass {
    /// Makes the compute path's pipelines (for [`Skinning::Compute`] only).
    pub(super) fn create_compute(&mut self, attachments: &Attachments) -> Result<()> {
        if self.skinning == Skinning::Compute {
            let p = &self.pipelines;
            let sets = PassSets([p.joints_layout, p.capture_layout, p.shadow_layout]);
            self.compute = Some(ComputeState {
                pipelines: ComputePipelines::new(&self.device, attachments, &sets)?,
                meshes: Vec::new(),
            });
        }
        Ok(())
    }

    /// Bytes of one frame slot's skin cache for the first mesh: 12 per vertex (its skinned
    /// position, three f32) + 8 per triangle (its flat normal, octahedral in two f32);
    /// 0 on the other paths. The cache is one per frame in flight.
    pub fn skin_cache_bytes(&self) -> u64 {
        if self.skinning != Skinning::Compute {
            return 0;
        }
        let (vertices, triangles, _) = self.mesh_size();
        vertices as u64 * POSITION_BYTES + triangles as u64 * NORMAL_BYTES
    }

    /// After mesh `i`'s palette of slot `slot` was written (the host waited the slot's fence):
    /// sizes the slot's skin cache for the mesh and points its set at this frame's buffers.
    /// Rewriting a few descriptors per frame is cheaper than tracking every one-time change
    /// that moves one (a new mesh, new blended vertices, a resized palette, a blend mode).
    pub(super) fn prepare_cache(
        &mut self,
        allocator: &mut Allocator,
        i: usize,
        slot: usize,
    ) -> Result<()> {
        let SkinPass {
            compute,
            meshes,
            device,
            frames,
            motion,
            ..
        } = self;
        let motion = *motion;
        let Some(compute) = compute.as_mut() else {
            return Err(Error::Usage(
                "compute skinning without its pipelines".into(),
            ));
        };
        let state = &meshes[i];
        let mesh = state
            .mesh
            .as_ref()
            .ok_or_else(|| Error::Usage("a frame before upload_mesh".into()))?;
        while compute.meshes.len() <= i {
            let cache = MeshCache::new(device, compute.pipelines.set_layout, *frames)?;
            compute.meshes.push(cache);
        }
        let vertices = mesh.gpu.vertices.size() / VERTEX_BYTES;
        let triangles = mesh.gpu.index_count as u64 / 3;
        let counts = [vertices as u32, triangles as u32];
        let mesh_cache = &mut compute.meshes[i];
        // Motion vectors: the frame before is the one last prepared, if it drew this mesh with
        // the same counts and mode (else, as on the vertex path, zero motion, never a jump).
        let previous_from = match mesh_cache.last {
            Some((p, c, mode)) if motion && c == counts && mode == state.blend => Some(p),
            _ => None,
        };
        mesh_cache.last = Some((slot, counts, state.blend));
        let cache = mesh_cache
            .slots
            .get_mut(slot)
            .ok_or_else(|| Error::Usage(format!("frame slot {slot}, but {frames} slots")))?;
        let src = vk::BufferUsageFlags::TRANSFER_SRC;
        fit(
            device,
            allocator,
            &mut cache.positions,
            &format!("frame {slot} skin cache positions"),
            vertices * POSITION_BYTES,
            src,
        )?;
        fit(
            device,
            allocator,
            &mut cache.normals,
            &format!("frame {slot} skin cache normals"),
            triangles * NORMAL_BYTES,
            src,
        )?;
        if compute.pipelines.raster.set_layout != vk::DescriptorSetLayout::null() {
            fit(
                device,
                allocator,
                &mut cache.big,
                &format!("frame {slot} shadow raster's big triangles"),
                super::shadow_raster::big_list_bytes(triangles),
                vk::BufferUsageFlags::INDIRECT_BUFFER | vk::BufferUsageFlags::TRANSFER_DST,
            )?;
        }
        if motion {
            fit(
                device,
                allocator,
                &mut cache.previous,
                &format!("frame {slot} skin cache previous positions"),
                vertices * POSITION_BYTES,
                vk::BufferUsageFlags::TRANSFER_DST,
            )?;
        }
        let blend = mesh.blend.as_ref();
        let (source, second) = match (state.blend, blend) {
            (BlendMode::Rigid, _) => (mesh.gpu.vertices.buffer(), None),
            (_, Some(b)) => (b.vertices.buffer(), b.second.as_ref().map(|s| s.buffer())),
            (_, None) => {
                return Err(Error::Usage(
                    "a blended mode without blended vertices (upload_blend)".into(),
                ))
            }
        };
        let (Some(positions), Some(normals)) = (&cache.positions, &cache.normals) else {
            return Err(Error::Usage("the skin cache was not made".into()));
        };
        let palette = &state.palettes[slot].joints;
        // Binding 6, the previous positions: the copy (made by record_skinning) when there was
        // a frame before, else this frame's own positions (zero motion, and no copy).
        let previous = match (previous_from, &cache.previous) {
            (Some(_), Some(b)) => b.buffer(),
            _ => positions.buffer(),
        };
        // Binding 7: the slot's motion block (its header, written by write_motion_view).
        let motion_block = state.palettes[slot].motion.as_ref().map(|b| b.buffer());
        // Binding 5 is read only by the eight-influence variants, 6 and 7 only by the motion
        // ones, 8 only by the compute shadow rasterizer; the others get buffers of the set
        // again, so that every binding is valid.
        let buffers = [
            palette.buffer(),
            source,
            positions.buffer(),
            mesh.gpu.indices.buffer(),
            normals.buffer(),
            second.unwrap_or(source),
            previous,
            motion_block.unwrap_or(palette.buffer()),
            cache.big.as_ref().map_or(palette.buffer(), Buffer::buffer),
        ];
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
            .map(|(binding, info)| {
                vk::WriteDescriptorSet::default()
                    .dst_set(cache.set)
                    .dst_binding(binding as u32)
                    .descriptor_type(vk::DescriptorType::STORAGE_BUFFER)
                    .buffer_info(info)
            })
            .collect();
        // SAFETY: the set is this slot's, and the host waited the slot's fence: no submitted
        // frame reads it.
        unsafe { device.update_descriptor_sets(&writes, &[]) };
        cache.counts = counts;
        cache.previous_from = previous_from.filter(|_| cache.previous.is_some());
        cache.ready = Some((state.blend, second.is_some()));
        Ok(())
    }

    /// **The compute skinning path's per-frame dispatches**, for every mesh whose palette of
    /// slot `slot` was written: skin every vertex, then one flat normal per triangle. Call it
    /// after [`SkinPass::write_palette`] (and every [`SkinPass::write_mesh_palette`]) and
    /// **before `vkCmdBeginRendering`**: compute work cannot be recorded inside a rendering
    /// scope. A no-op on the other paths ([`Skinning::Gpu`] skins in the vertex shader), so a
    /// host may always call it.
    pub fn record_skinning(&self, cmd: vk::CommandBuffer, slot: usize) -> Result<()> {
        if self.skinning != Skinning::Compute {
            return Ok(());
        }
        let Some(compute) = self.compute.as_ref() else {
            return Err(Error::Usage(
                "compute skinning without its pipelines".into(),
            ));
        };
        if slot >= self.frames {
            return Err(Error::Usage(format!(
                "frame slot {slot}, but the pass has {} slots",
                self.frames
            )));
        }
        let p = &compute.pipelines;
        let device = &self.device;
        let mut dispatched = false;
        // Hazard 0, the palette: the host wrote it (write_palette) before vkQueueSubmit, and a
        // submission makes every earlier host write visible to the commands it submits: no
        // barrier (the vertex path relies on the same).
        //
        // Hazard 0', write-after-read on the slot's own skin cache: frame N+F (F frames in
        // flight) overwrites the buffers frame N's draws read. The host waited frame N's fence
        // before writing the slot's palette (and so before recording this), so every read of
        // frame N is complete: an execution dependency through the host, no barrier. The other
        // slots' buffers are their own.
        self.record_previous_copies(cmd, slot);
        for (i, cache) in compute.meshes.iter().enumerate() {
            let state = &self.meshes[i];
            let written = state.palettes.get(slot).and_then(|p| p.written);
            let Some(slot_cache) = cache.slots.get(slot) else {
                continue;
            };
            // A mesh not written for its current mode this frame is not dispatched (and its
            // draw is refused, as on the vertex path).
            let Some((mode, eight)) = slot_cache.ready else {
                continue;
            };
            if written != Some(state.blend) || mode != state.blend {
                continue;
            }
            let skin = match (mode, eight) {
                (BlendMode::Rigid, _) => p.skin[0],
                (BlendMode::Linear, false) => p.skin[1],
                (BlendMode::DualQuat, false) => p.skin[2],
                (BlendMode::Linear, true) => p.skin[3],
                (BlendMode::DualQuat, true) => p.skin[4],
            };
            let [vertices, triangles] = slot_cache.counts;
            let (vx, vy) = groups(vertices);
            let (tx, ty) = groups(triangles);
            // SAFETY: cmd is recording outside rendering; every handle outlives the
            // submission (the host waits its fence before the pass changes them).
            unsafe {
                device.cmd_bind_pipeline(cmd, vk::PipelineBindPoint::COMPUTE, skin);
                device.cmd_bind_descriptor_sets(
                    cmd,
                    vk::PipelineBindPoint::COMPUTE,
                    p.compute_layout,
                    0,
                    &[slot_cache.set],
                    &[],
                );
                device.cmd_push_constants(
                    cmd,
                    p.compute_layout,
                    vk::ShaderStageFlags::COMPUTE,
                    0,
                    as_bytes(&slot_cache.counts),
                );
                device.cmd_dispatch(cmd, vx, vy, 1);
                // Hazard 1, read-after-write, compute → compute: face_normals.comp reads the
                // positions skin.comp just wrote (three corners each, written by other
                // invocations, other groups: only a barrier orders them).
                compute_barrier(
                    device,
                    cmd,
                    vk::PipelineStageFlags2::COMPUTE_SHADER,
                    vk::AccessFlags2::SHADER_STORAGE_READ,
                );
                device.cmd_bind_pipeline(cmd, vk::PipelineBindPoint::COMPUTE, p.normals);
                device.cmd_dispatch(cmd, tx, ty, 1);
            }
            dispatched = true;
        }
        if dispatched {
            // Hazard 2, read-after-write, compute (and the copy of the previous positions) →
            // vertex shader: cache.vert reads the buffers in the draws that follow. One memory
            // barrier covers every mesh's positions, normals and previous positions, and every
            // rendering scope after it in this command buffer: the shadow map's (its depth draw
            // reads the positions in its vertex stage too, and the host records the map after
            // this call, `Renderer::frame` step 4c) as much as the picture's. Both read in
            // VERTEX_SHADER, the barrier's second scope, so no second barrier is needed.
            barrier(
                device,
                cmd,
                [
                    vk::PipelineStageFlags2::COMPUTE_SHADER | vk::PipelineStageFlags2::COPY,
                    vk::PipelineStageFlags2::VERTEX_SHADER,
                ],
                [
                    vk::AccessFlags2::SHADER_STORAGE_WRITE | vk::AccessFlags2::TRANSFER_WRITE,
                    vk::AccessFlags2::SHADER_STORAGE_READ,
                ],
            );
        }
        Ok(())
    }

    /// Motion vectors: copies the positions the frame before skinned (slot `previous_from`'s)
    /// into this slot's `previous` buffer, for every mesh whose slot has a frame before, before
    /// this frame's dispatches overwrite anything. Why a copy into this slot, and the hazards:
    ///
    /// - Why not bind the previous slot's positions directly: the next frame (k = 2 frames in
    ///   flight: slot `previous_from` again) is recorded after waiting *that* slot's fence, not
    ///   this frame's, and may resize or free that slot's buffers (`fit`) while this frame still
    ///   reads them. A slot's own buffers change only after its own fence (as motion.rs says of
    ///   the palette). With one frame in flight the previous slot *is* this slot, and its
    ///   positions are overwritten by this very frame: again a copy is needed.
    /// - Read-after-write, compute → copy: the copy reads what the previous frame's skin.comp
    ///   wrote, in an earlier submission on the same queue. A pipeline barrier's first scope is
    ///   every command earlier in submission order, earlier submissions included: barrier A.
    /// - Write-after-read, copy → compute: the positions the copy reads are overwritten by the
    ///   next skin.comp into that slot (this frame's with one slot; the next frame's with two).
    ///   An execution dependency suffices for a write after a read: barrier B, whose second
    ///   scope is every later command in submission order, the next frame's too.
    /// - Write-after-read on `previous` itself: frame N − k's draws read it; the host waited
    ///   that frame's fence before writing this slot's palette (hazard 0').
    /// - Read-after-write, copy → vertex shader: the final barrier of record_skinning.
    ///
    /// A host that prepares a slot (write_palette) must record and submit its record_skinning:
    /// the next frame takes that slot's positions as its previous ones.
    fn record_previous_copies(&self, cmd: vk::CommandBuffer, slot: usize) {
        let Some(compute) = self.compute.as_ref() else {
            return;
        };
        let copies: Vec<(vk::Buffer, vk::Buffer, u64)> = compute
            .meshes
            .iter()
            .filter_map(|cache| {
                let here = cache.slots.get(slot)?;
                let from = cache.slots.get(here.previous_from?)?;
                let (src, dst) = (from.positions.as_ref()?, here.previous.as_ref()?);
                let size = src.size().min(dst.size());
                Some((src.buffer(), dst.buffer(), size))
            })
            .collect();
        if copies.is_empty() {
            return;
        }
        let device = &self.device;
        // Barrier A (see above).
        barrier(
            device,
            cmd,
            [
                vk::PipelineStageFlags2::COMPUTE_SHADER,
                vk::PipelineStageFlags2::COPY,
            ],
            [
                vk::AccessFlags2::SHADER_STORAGE_WRITE,
                vk::AccessFlags2::TRANSFER_READ,
            ],
        );
        for (src, dst, size) in copies {
            let region = [vk::BufferCopy::default().size(size)];
            // SAFETY: outside rendering; both buffers outlive the submission (each changes
            // only after its own slot's fence, and the next frame's barrier B orders it).
            unsafe { device.cmd_copy_buffer(cmd, src, dst, &region) };
        }
        // Barrier B (see above): an execution dependency, no memory to make visible.
        barrier(
            device,
            cmd,
            [
                vk::PipelineStageFlags2::COPY,
                vk::PipelineStageFlags2::COMPUTE_SHADER,
            ],
            [vk::AccessFlags2::NONE, vk::AccessFlags2::NONE],
        );
    }

    /// Motion vectors: the next frame has no frame before (zero motion; reset_motion).
    pub(super) fn forget_previous_positions(&mut self) {
        if let Some(c) = self.compute.as_mut() {
            for m in &mut c.meshes {
                m.last = None;
            }
        }
    }

    /// Mesh `i`'s shadow-map draw from its skin cache of slot `slot` (inside the shadow map's
    /// rendering scope, after [`SkinPass::record_skinning`] before it, the cull mode set),
    /// through `light`: cache.vert's `depth` variant. Nothing is skinned again, and no vertex
    /// attribute is read. Returns the draw calls (1).
    ///
    /// Indexed, unlike the picture's draw: the picture needs each corner to know its triangle
    /// (for the triangle's normal), so it runs the vertex shader once per corner, about six
    /// times per vertex; depth needs only the position, which the cache holds per vertex, so
    /// the mesh's own index buffer draws it and the post-transform cache runs the shader about
    /// once per vertex. The same positions through the same matrix: the same depths. On
    /// lavapipe, where vertex work is one CPU thread, that was most of what the shadow map cost
    /// the compute path over the vertex paths (BENCHMARKS.md, issue 18).
    pub(super) fn record_cached_depth(
        &self,
        cmd: vk::CommandBuffer,
        i: usize,
        slot: usize,
        light: &View,
        unlit: &Lighting,
    ) -> Result<u32> {
        let (mesh, index_count) =
            self.bind_cache_draw(cmd, i, slot, light, unlit, |p, _| p.depth)?;
        let indices = mesh.gpu.indices.buffer();
        // SAFETY: cmd is recording inside the shadow map's rendering scope (bind_cache_draw
        // bound the pipeline and the cache's set).
        unsafe {
            // The mesh's index buffer (INDEX_BUFFER as well as STORAGE_BUFFER, upload.rs):
            // gl_VertexIndex is then the mesh vertex whose cached position cache.vert reads.
            self.device
                .cmd_bind_index_buffer(cmd, indices, 0, vk::IndexType::UINT32);
            self.device.cmd_draw_indexed(cmd, index_count, 1, 0, 0, 0);
        }
        Ok(1)
    }

    /// Mesh `i`'s skin cache of slot `slot`, checked to be made for the mode the pass draws,
    /// and the mesh's index count.
    pub(super) fn ready_cache<'a>(
        &self,
        compute: &'a ComputeState,
        i: usize,
        slot: usize,
    ) -> Result<(&'a CacheSlot, u32)> {
        let state = &self.meshes[i];
        let mesh = state
            .mesh
            .as_ref()
            .ok_or_else(|| Error::Usage("record before upload_mesh".into()))?;
        let written = state.palettes.get(slot).and_then(|p| p.written);
        let cache = compute.meshes.get(i).and_then(|m| m.slots.get(slot));
        let ready = cache.and_then(|c| c.ready.map(|(mode, _)| mode));
        match (
            cache,
            written == Some(state.blend),
            ready == Some(state.blend),
        ) {
            (Some(cache), true, true) => Ok((cache, mesh.gpu.index_count)),
            _ => Err(Error::Usage(format!(
                "frame slot {slot}'s skin cache was made for {}, but the pass draws {}: call \
                 write_palette (after set_blend) and record_skinning before record",
                ready.map_or("nothing", |m| m.name()),
                state.blend.name()
            ))),
        }
    }

    /// Records mesh `i`'s draw from its skin cache of slot `slot` (inside the host's rendering
    /// scope, after [`SkinPass::record_skinning`] before it): cache.vert, non-indexed, three
    /// vertices a triangle. Returns the draw calls (1).
    pub(super) fn record_cached(
        &self,
        cmd: vk::CommandBuffer,
        i: usize,
        slot: usize,
        view: &View,
        lights: &Lighting,
    ) -> Result<u32> {
        let blended = self.meshes[i].blend != BlendMode::Rigid;
        // Back faces culled only for a closed, consistently wound mesh (closed.rs).
        let (_, index_count) = self.bind_cache_draw(cmd, i, slot, view, lights, |p, closed| {
            p.draw[blended as usize][!closed as usize]
        })?;
        // SAFETY: cmd is recording inside rendering (bind_cache_draw bound the pipeline and the
        // cache's set).
        unsafe { self.device.cmd_draw(cmd, index_count, 1, 0, 0) };
        Ok(1)
    }

    /// What both draws from mesh `i`'s skin cache of slot `slot` bind before drawing: the push
    /// constants of `view` and `lights`, the pipeline `pick` chooses (from the compute path's
    /// pipelines and whether the mesh is closed) and the cache's set. Returns the uploaded mesh
    /// and its index count.
    fn bind_cache_draw(
        &self,
        cmd: vk::CommandBuffer,
        i: usize,
        slot: usize,
        view: &View,
        lights: &Lighting,
        pick: impl FnOnce(&ComputePipelines, bool) -> vk::Pipeline,
    ) -> Result<(&super::upload::Mesh, u32)> {
        let Some(compute) = self.compute.as_ref() else {
            return Err(Error::Usage(
                "compute skinning without its pipelines".into(),
            ));
        };
        let (cache, index_count) = self.ready_cache(compute, i, slot)?;
        let mesh = self.meshes[i]
            .mesh
            .as_ref()
            .ok_or_else(|| Error::Usage("record before upload_mesh".into()))?;
        let p = &compute.pipelines;
        let pipeline = pick(p, mesh.gpu.closed);
        push_constants(
            &self.device,
            cmd,
            p.draw_layout,
            &self.push_constants(view, lights),
        );
        // SAFETY: cmd is recording inside a rendering scope; the set and its buffers outlive
        // the submission (see record_skinning).
        unsafe {
            self.device
                .cmd_bind_pipeline(cmd, vk::PipelineBindPoint::GRAPHICS, pipeline);
            self.device.cmd_bind_descriptor_sets(
                cmd,
                vk::PipelineBindPoint::GRAPHICS,
                p.draw_layout,
                CACHE_SET,
                &[cache.set],
                &[],
            );
        }
        Ok((mesh, index_count))
    }

    /// For the capture (`Renderer::capture` on this path): copies slot `slot`'s skin cache of
    /// the first mesh — positions, then normals — into `out` (`TRANSFER_DST`, at least
    /// [`SkinPass::skin_cache_bytes`]), after [`SkinPass::record_skinning`] in the same command
    /// buffer, outside rendering. Returns the bytes of the positions (where the normals start).
    pub(crate) fn record_cache_copy(
        &self,
        cmd: vk::CommandBuffer,
        slot: usize,
        out: &Buffer,
    ) -> Result<u64> {
        let cache = self
            .compute
            .as_ref()
            .and_then(|c| c.meshes.first())
            .and_then(|m| m.slots.get(slot));
        let Some((Some(positions), Some(normals))) =
            cache.map(|c| (c.positions.as_ref(), c.normals.as_ref()))
        else {
            return Err(Error::Usage(
                "capture of a skin cache that was never written".into(),
            ));
        };
        let (vertices, triangles, _) = self.mesh_size();
        let (pb, nb) = (
            vertices as u64 * POSITION_BYTES,
            triangles as u64 * NORMAL_BYTES,
        );
        if out.size() < pb + nb {
            return Err(Error::Usage("capture buffer too small".into()));
        }
        // Read-after-write, compute → copy: the copy reads what both dispatches wrote.
        compute_barrier(
            &self.device,
            cmd,
            vk::PipelineStageFlags2::COPY,
            vk::AccessFlags2::TRANSFER_READ,
        );
        // SAFETY: outside rendering; both buffers alive until the caller's wait.
        unsafe {
            if pb > 0 {
                let region = [vk::BufferCopy::default().size(pb)];
                self.device
                    .cmd_copy_buffer(cmd, positions.buffer(), out.buffer(), &region);
            }
            if nb > 0 {
                let region = [vk::BufferCopy::default().dst_offset(pb).size(nb)];
                self.device
                    .cmd_copy_buffer(cmd, normals.buffer(), out.buffer(), &region);
            }
        }
        Ok(pb)
    }
}

/// `shaders/octahedral.glsl`'s `oct_decode`, for the capture: two floats back to a unit
/// normal (the zero normal from the (2, 2) it is stored as).
pub(crate) fn oct_decode(p: [f32; 2]) -> [f32; 3] {
    if p[0] > 1.5 {
        return [0.0; 3];
    }
    let mut v = glam::Vec3::new(p[0], p[1], 1.0 - p[0].abs() - p[1].abs());
    let t = (-v.z).max(0.0);
    v.x += if v.x >= 0.0 { -t } else { t };
    v.y += if v.y >= 0.0 { -t } else { t };
    v.normalize().to_array()
}

/// A memory barrier from `[src, dst]` stages to `[src, dst]` accesses.
pub(super) fn barrier(
    device: &ash::Device,
    cmd: vk::CommandBuffer,
    [src_stage, dst_stage]: [vk::PipelineStageFlags2; 2],
    [src_access, dst_access]: [vk::AccessFlags2; 2],
) {
    let barrier = [vk::MemoryBarrier2::default()
        .src_stage_mask(src_stage)
        .src_access_mask(src_access)
        .dst_stage_mask(dst_stage)
        .dst_access_mask(dst_access)];
    // SAFETY: cmd is recording, outside rendering.
    unsafe {
        device.cmd_pipeline_barrier2(
            cmd,
            &vk::DependencyInfo::default().memory_barriers(&barrier),
        )
    };
}

/// A memory barrier from the compute stage's storage writes to `dst`'s accesses.
fn compute_barrier(
    device: &ash::Device,
    cmd: vk::CommandBuffer,
    dst_stage: vk::PipelineStageFlags2,
    dst_access: vk::AccessFlags2,
) {
    let barrier = [vk::MemoryBarrier2::default()
        .src_stage_mask(vk::PipelineStageFlags2::COMPUTE_SHADER)
        .src_access_mask(vk::AccessFlags2::SHADER_STORAGE_WRITE)
        .dst_stage_mask(dst_stage)
        .dst_access_mask(dst_access)];
    // SAFETY: cmd is recording, outside rendering.
    unsafe {
        device.cmd_pipeline_barrier2(
            cmd,
            &vk::DependencyInfo::default().memory_barriers(&barrier),
        )
    };
}
