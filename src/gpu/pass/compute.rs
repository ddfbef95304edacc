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
    graphics_pipeline, shader_module, Attachments, Raster, Shading, VertexInput, LIT_FRAG,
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
    /// Set 0 of both the dispatches and the draw: binding 0 the palette, 1 the source
    /// vertices, 2 the skinned positions, 3 the indices, 4 the normals, 5 the second four
    /// influences (`shaders/skin.comp`'s header).
    set_layout: vk::DescriptorSetLayout,
    /// The set and 8 bytes of push constants (vertex and triangle counts), compute stage.
    compute_layout: vk::PipelineLayout,
    /// The set and `common.glsl`'s 128-byte `Push`, vertex and fragment stages.
    draw_layout: vk::PipelineLayout,
    /// skin.comp in the order of [`SKIN_COMP`].
    skin: [vk::Pipeline; 5],
    normals: vk::Pipeline,
    /// cache.vert → lit.frag: [rigid, blended] × [back faces culled, two-sided].
    draw: [[vk::Pipeline; 2]; 2],
}

impl ComputePipelines {
    pub(super) fn new(device: &ash::Device, attachments: &Attachments) -> Result<Self> {
        let mut p = ComputePipelines {
            set_layout: vk::DescriptorSetLayout::null(),
            compute_layout: vk::PipelineLayout::null(),
            draw_layout: vk::PipelineLayout::null(),
            skin: [vk::Pipeline::null(); 5],
            normals: vk::Pipeline::null(),
            draw: [[vk::Pipeline::null(); 2]; 2],
        };
        match p.create(device, attachments) {
            Ok(()) => Ok(p),
            Err(e) => {
                p.destroy(device);
                Err(e)
            }
        }
    }

    fn create(&mut self, device: &ash::Device, attachments: &Attachments) -> Result<()> {
        use vk::ShaderStageFlags as S;
        let bindings: Vec<_> = (0..6)
            .map(|b| {
                vk::DescriptorSetLayoutBinding::default()
                    .binding(b)
                    .descriptor_type(vk::DescriptorType::STORAGE_BUFFER)
                    .descriptor_count(1)
                    .stage_flags(S::COMPUTE | S::VERTEX)
            })
            .collect();
        let info = vk::DescriptorSetLayoutCreateInfo::default().bindings(&bindings);
        // SAFETY: a valid create-info.
        self.set_layout = unsafe { device.create_descriptor_set_layout(&info, None) }
            .vk("vkCreateDescriptorSetLayout")?;
        let sets = [self.set_layout];
        let layout = |stages: S, size: usize| {
            let push = [vk::PushConstantRange::default()
                .stage_flags(stages)
                .size(size as u32)];
            let info = vk::PipelineLayoutCreateInfo::default()
                .set_layouts(&sets)
                .push_constant_ranges(&push);
            // SAFETY: a valid create-info.
            unsafe { device.create_pipeline_layout(&info, None) }.vk("vkCreatePipelineLayout")
        };
        self.compute_layout = layout(S::COMPUTE, 8)?;
        self.draw_layout = layout(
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
            let compute = |module: vk::ShaderModule| -> Result<vk::Pipeline> {
                let stage = vk::PipelineShaderStageCreateInfo::default()
                    .stage(S::COMPUTE)
                    .module(module)
                    .name(c"main");
                let info = vk::ComputePipelineCreateInfo::default()
                    .stage(stage)
                    .layout(self.compute_layout);
                // SAFETY: a valid create-info; the module lives until after the call.
                unsafe { device.create_compute_pipelines(attachments.cache, &[info], None) }
                    .map(|p| p[0])
                    .map_err(|(_, result)| Error::Vk {
                        call: "vkCreateComputePipelines",
                        result,
                    })
            };
            for (k, spv) in SKIN_COMP.iter().enumerate() {
                self.skin[k] = compute(module(spv)?)?;
            }
            self.normals = compute(module(FACE_NORMALS_COMP)?)?;
            // lit.frag's geometry variant: it takes flat.geom's outputs, which cache.vert makes.
            let frag = match &attachments.shading {
                Shading::Clay => Some(module(LIT_FRAG)?),
                Shading::Host(spv) => Some(module(spv)?),
                Shading::DepthOnly => None,
            };
            for (k, spv) in CACHE_VERT.iter().enumerate() {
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
                .chain([&self.normals])
                .chain(self.draw.iter().flatten())
            {
                device.destroy_pipeline(*p, None);
            }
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
}

impl MeshCache {
    fn new(device: &ash::Device, layout: vk::DescriptorSetLayout, frames: usize) -> Result<Self> {
        let sizes = [vk::DescriptorPoolSize::default()
            .ty(vk::DescriptorType::STORAGE_BUFFER)
            .descriptor_count(6 * frames as u32)];
        let info = vk::DescriptorPoolCreateInfo::default()
            .max_sets(frames as u32)
            .pool_sizes(&sizes);
        // SAFETY: a valid create-info.
        let pool =
            unsafe { device.create_descriptor_pool(&info, None) }.vk("vkCreateDescriptorPool")?;
        let mut cache = MeshCache {
            pool,
            slots: Vec::with_capacity(frames),
        };
        for _ in 0..frames {
            match super::allocate_set(device, pool, layout) {
                Ok(set) => cache.slots.push(CacheSlot {
                    set,
                    positions: None,
                    normals: None,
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
            for b in [s.normals, s.positions].into_iter().flatten() {
                b.destroy(device, allocator);
            }
        }
        // SAFETY: the caller waited for every frame that used the sets.
        unsafe { device.destroy_descriptor_pool(self.pool, None) };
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
fn groups(n: u32) -> (u32, u32) {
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
) -> Result<()> {
    let size = size.max(12);
    if slot.as_ref().is_some_and(|b| b.size() == size) {
        return Ok(());
    }
    if let Some(old) = slot.take() {
        old.destroy(device, allocator);
    }
    // Device-local: written and read only by the GPU, the CPU never maps it. TRANSFER_SRC for
    // the capture (`Renderer::capture` on this path).
    *slot = Some(Buffer::new(
        device,
        allocator,
        name,
        size,
        vk::BufferUsageFlags::STORAGE_BUFFER | vk::BufferUsageFlags::TRANSFER_SRC,
        MemoryLocation::GpuOnly,
    )?);
    Ok(())
}

impl SkinPass {
    /// Makes the compute path's pipelines (for [`Skinning::Compute`] only).
    pub(super) fn create_compute(&mut self, attachments: &Attachments) -> Result<()> {
        if self.skinning == Skinning::Compute {
            self.compute = Some(ComputeState {
                pipelines: ComputePipelines::new(&self.device, attachments)?,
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
            ..
        } = self;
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
        let cache = compute.meshes[i]
            .slots
            .get_mut(slot)
            .ok_or_else(|| Error::Usage(format!("frame slot {slot}, but {frames} slots")))?;
        fit(
            device,
            allocator,
            &mut cache.positions,
            &format!("frame {slot} skin cache positions"),
            vertices * POSITION_BYTES,
        )?;
        fit(
            device,
            allocator,
            &mut cache.normals,
            &format!("frame {slot} skin cache normals"),
            triangles * NORMAL_BYTES,
        )?;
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
        // Binding 5 is read only by the eight-influence variants; the others get the source
        // again, so that every binding of the set is valid.
        let buffers = [
            palette.buffer(),
            source,
            positions.buffer(),
            mesh.gpu.indices.buffer(),
            normals.buffer(),
            second.unwrap_or(source),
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
        cache.counts = [vertices as u32, triangles as u32];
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
            // Hazard 2, read-after-write, compute → vertex shader: cache.vert reads both
            // buffers in the draws of the rendering scope that follows. One memory barrier
            // covers every mesh's positions and normals.
            compute_barrier(
                device,
                cmd,
                vk::PipelineStageFlags2::VERTEX_SHADER,
                vk::AccessFlags2::SHADER_STORAGE_READ,
            );
        }
        Ok(())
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
        let Some(compute) = self.compute.as_ref() else {
            return Err(Error::Usage(
                "compute skinning without its pipelines".into(),
            ));
        };
        let state = &self.meshes[i];
        let mesh = state
            .mesh
            .as_ref()
            .ok_or_else(|| Error::Usage("record before upload_mesh".into()))?;
        let written = state.palettes.get(slot).and_then(|p| p.written);
        let cache = compute.meshes.get(i).and_then(|m| m.slots.get(slot));
        let ready = cache.and_then(|c| c.ready.map(|(mode, _)| mode));
        let (Some(cache), true, true) = (
            cache,
            written == Some(state.blend),
            ready == Some(state.blend),
        ) else {
            return Err(Error::Usage(format!(
                "frame slot {slot}'s skin cache was made for {}, but the pass draws {}: call \
                 write_palette (after set_blend) and record_skinning before record",
                ready.map_or("nothing", |m| m.name()),
                state.blend.name()
            )));
        };
        let p = &compute.pipelines;
        let blended = state.blend != BlendMode::Rigid;
        // Back faces culled only for a closed, consistently wound mesh (closed.rs).
        let pipeline = p.draw[blended as usize][!mesh.gpu.closed as usize];
        push_constants(
            &self.device,
            cmd,
            p.draw_layout,
            &self.push_constants(view, lights),
        );
        // SAFETY: cmd is recording inside rendering; the set and its buffers outlive the
        // submission (see record_skinning).
        unsafe {
            self.device
                .cmd_bind_pipeline(cmd, vk::PipelineBindPoint::GRAPHICS, pipeline);
            self.device.cmd_bind_descriptor_sets(
                cmd,
                vk::PipelineBindPoint::GRAPHICS,
                p.draw_layout,
                0,
                &[cache.set],
                &[],
            );
            self.device.cmd_draw(cmd, mesh.gpu.index_count, 1, 0, 0);
        }
        Ok(1)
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
