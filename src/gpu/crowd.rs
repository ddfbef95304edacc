//! The crowd pass: N skinned characters in one indirect draw per level of detail, whatever N.
//! GPU Gems 3 ch. 2 ("Animated Crowd Rendering") in explicit Vulkan, on the same skinning as
//! [`super::SkinPass`]. The CPU half (where everybody stands, the baking) is [`crate::crowd`].
//!
//! Owns: its layouts and pipelines (crowd.vert with flat.geom / lit.frag as the skinning pass
//! has them, and cull.comp), a descriptor pool, a transient command pool for its uploads, the
//! level-of-detail meshes and the baked clips (device-local, uploaded once), and per frame slot
//! the members' [`Instance`]s (and on the palettes path their palettes), the indirect draw
//! commands and the visible lists. Not the device, the allocator, the frame's command buffer or
//! the submit: the harness's ([`super::Renderer::crowd_frame`]) or your engine's.
//!
//! # A frame
//!
//! 1. [`CrowdPass::write_instances`] (32 bytes a member) and, on the palettes path,
//!    [`CrowdPass::write_palettes`] (joints × 64 bytes a member): after slot `s`'s last
//!    submission has finished, as for [`super::SkinPass::write_palette`].
//! 2. [`CrowdPass::prepare`], *outside* rendering: reset the indirect commands (instance
//!    counts 0), dispatch cull.comp (one invocation per member: frustum test, level of detail,
//!    append), a barrier from its writes to the indirect draw and the vertex shader, and a copy
//!    of the counts for the host.
//! 3. [`CrowdPass::record`], inside your rendering scope: per level of detail one
//!    `vkCmdDrawIndexedIndirect` whose instance count the GPU wrote.
//! 4. After the frame's fence, [`CrowdPass::counts`]: members drawn per level, and culled.
//!
//! Needs what [`super::SkinPass`] needs, plus Vulkan 1.3's `maintenance4` (cull.comp is
//! compiled for Vulkan 1.3, whose SPIR-V states the workgroup size by `LocalSizeId`; every 1.3
//! device has the feature, enable it), and `vertexPipelineStoresAndAtomics` only for the
//! capture ([`super::Renderer::crowd_capture`], the tests' check of the GPU against the CPU).

use ash::vk;
use glam::{Mat4, Vec3};
use gpu_allocator::vulkan::Allocator;
use gpu_allocator::MemoryLocation;

use super::buffer::{self, Buffer};
use super::camera::Camera;
use super::pass::{
    allocate_set as allocate, push_constants, view_push, DepthConvention, PassDevice, PassOptions,
};
use super::pipeline::{
    graphics_pipeline, shader_module, storage_set_layout, Attachments, NormalMode, Raster,
    VertexInput, CROWD_VERT, CULL_COMP, FLAT_GEOM, LIT_FRAG, LIT_FRAG_DERIVATIVES,
};
use super::{as_bytes, Error, MustDestroy, Plain, Result, VkResultExt};
use crate::crowd::{Baked, ClipInfo, CrowdRig, Instance, Key, INSTANCE_BYTES};
use crate::mesh::blend::{BlendMode, BlendVertex};
use crate::mesh::dualquat::DualQuat;
use crate::mesh::SkinVertex;

// SAFETY: repr(C), only f32/u32 fields, sizes asserted in crate::crowd: no padding.
unsafe impl Plain for Instance {}
// SAFETY: as above.
unsafe impl Plain for Key {}
// SAFETY: as above.
unsafe impl Plain for ClipInfo {}
// SAFETY: four f32s.
unsafe impl Plain for [f32; 4] {}

/// The most bytes of palettes one frame slot holds on the palettes path: 128 MiB, the smallest
/// `maxStorageBufferRange` Vulkan allows (100,000 members of a 163-joint skeleton would ask for
/// a gigabyte per frame in flight).
pub const MAX_PALETTE_BYTES: u64 = 128 << 20;

/// Bytes of one `VkDrawIndexedIndirectCommand` in [`Draws`], and where its instance count is.
const DRAW_STRIDE: u64 = std::mem::size_of::<[u32; 5]>() as u64;
const INSTANCE_COUNT_OFFSET: u64 = 4;
/// Where [`Draws::culled`] is.
const CULLED_OFFSET: u64 = std::mem::offset_of!(Draws, culled) as u64;

/// The most levels of detail (cull.comp's `draws[3]`).
pub const MAX_LODS: usize = 3;

pub use crate::crowd::CrowdPath;

/// One level of detail's mesh: the same skeleton, fewer triangles.
#[derive(Clone, Copy, Debug)]
pub enum LodVertices<'a> {
    /// Joint-space vertices, one joint each ([`BlendMode::Rigid`]).
    Rigid(&'a [SkinVertex]),
    /// Bind-space vertices with four weighted joints (linear, dual quaternion).
    Blend(&'a [BlendVertex]),
}

#[derive(Clone, Copy, Debug)]
pub struct Lod<'a> {
    pub vertices: LodVertices<'a>,
    pub indices: &'a [u32],
}

/// What a crowd pass is made for.
#[derive(Clone, Copy, Debug)]
pub struct CrowdSetup<'a> {
    pub path: CrowdPath,
    /// The clips, baked in the mode the members are skinned in (`baked.mode`). On the palettes
    /// path only the spheres and the clip table are used (the culling's bounds).
    pub baked: &'a Baked,
    /// Finest first, 1 to [`MAX_LODS`].
    pub lods: &'a [Lod<'a>],
    /// For the palettes path's linear and dual quaternion modes: every joint's inverse bind
    /// matrix (`Rig::joint_from_bind`).
    pub joint_from_bind: &'a [Mat4],
    /// The most members a frame may have.
    pub max_members: usize,
}

/// What the culling pass decided for one frame ([`CrowdPass::counts`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct CrowdCounts {
    /// Members drawn at each level of detail, finest first.
    pub drawn: [u32; MAX_LODS],
    pub culled: u32,
}

impl CrowdCounts {
    pub fn total_drawn(&self) -> u32 {
        self.drawn.iter().sum()
    }
}

/// `VkDrawIndexedIndirectCommand` × 3 and the culled count: cull.comp's `Draws`, 64 bytes.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default)]
struct Draws {
    commands: [[u32; 5]; MAX_LODS],
    culled: u32,
}
const _: () = assert!(std::mem::size_of::<Draws>() == 64);
// SAFETY: only u32s, 64 bytes (asserted): no padding.
unsafe impl Plain for Draws {}

/// cull.comp's push constants, 112 bytes.
#[repr(C)]
#[derive(Clone, Copy, Debug)]
struct CullPush {
    clip_from_world: [f32; 16],
    eye_scale: [f32; 4],
    counts: [u32; 4],
    lod_pixels: [f32; 4],
}
const _: () = assert!(std::mem::size_of::<CullPush>() == 112);
// SAFETY: f32/u32 only, 112 bytes: no padding.
unsafe impl Plain for CullPush {}

struct LodMesh {
    vertices: Buffer,
    indices: Buffer,
    index_count: u32,
    vertex_count: u32,
    closed: bool,
}

/// One frame slot's memory.
struct Slot {
    /// Per member, written by the CPU every frame (host-visible).
    instances: Buffer,
    /// The palettes path's palettes (host-visible), else `None`.
    palettes: Option<Buffer>,
    /// The indirect commands and the culled count, device-local: set by a command at the top
    /// of every frame (each level's index count, instance counts 0), counted by the GPU.
    draws: Buffer,
    /// A host-visible copy of `draws`, made after the culling, for [`CrowdCounts`]. (The draw
    /// reads its commands from device-local memory: on a discrete GPU, atomics and indirect
    /// reads through host-visible memory would cross the bus.)
    counts: Buffer,
    /// Visible members by level of detail (device-local: only the GPU reads and writes it).
    visible: Buffer,
    set: vk::DescriptorSet,
    cull_set: vk::DescriptorSet,
    /// Members written for this slot's next frame.
    members: u32,
}

/// The crowd pass. Build with [`CrowdPass::new`], end with [`CrowdPass::destroy`].
pub struct CrowdPass {
    device: ash::Device,
    upload_pool: vk::CommandPool,
    descriptor_pool: vk::DescriptorPool,
    set_layout: vk::DescriptorSetLayout,
    capture_layout: vk::DescriptorSetLayout,
    layout: vk::PipelineLayout,
    cull_set_layout: vk::DescriptorSetLayout,
    cull_layout: vk::PipelineLayout,
    /// Back faces culled, and both faces drawn (for an open mesh).
    pipelines: [vk::Pipeline; 2],
    capture: Option<vk::Pipeline>,
    cull: vk::Pipeline,
    lods: Vec<LodMesh>,
    keys: Option<Buffer>,
    spheres: Option<Buffer>,
    clips: Option<Buffer>,
    slots: Vec<Slot>,
    capture_set: vk::DescriptorSet,
    path: CrowdPath,
    mode: BlendMode,
    joints: usize,
    max_members: usize,
    joint_from_bind: Vec<Mat4>,
    max_storage_buffer_range: u64,
    color: super::ColorMode,
    /// Whether members outside the view are culled (else all are drawn).
    pub culling: bool,
    /// The bounding sphere's diameter on screen, in pixels, from which level 0 and level 1 are
    /// drawn.
    pub lod_pixels: [f32; 2],
    linear_scratch: Vec<Mat4>,
    dualquat_scratch: Vec<DualQuat>,
    /// The host's depth convention (the draws' camera follows it).
    depth: DepthConvention,
    guard: MustDestroy,
}

/// Default [`CrowdPass::lod_pixels`], in pixels of the member's bounding sphere's diameter on
/// screen (about 1.2 to 1.5 times the figure's height): the full mesh from 96 pixels (a figure
/// about 70 pixels tall: below that the prisms' facets are a pixel or two), the 12-sided prisms
/// from 32, the 4-sided ones below (a figure 25 pixels tall is 25 rows of pixels: a 300-triangle
/// figure reads as well as a 20,000-triangle one there).
pub const DEFAULT_LOD_PIXELS: [f32; 2] = [96.0, 32.0];

const SET_BINDINGS: u32 = 4;
const CULL_BINDINGS: u32 = 5;

fn set_layout(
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

fn write_set(device: &ash::Device, set: vk::DescriptorSet, buffers: &[vk::Buffer]) {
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
    /// Layouts → pipelines → uploads (level-of-detail meshes, baked clips) → per slot buffers
    /// and sets. Refuses 0 or more than [`MAX_LODS`] levels, levels of another kind than the
    /// mode, joints or indices out of range, and more members than the device's storage
    /// buffers can hold.
    pub fn new(
        host: &PassDevice,
        allocator: &mut Allocator,
        options: &PassOptions,
        setup: &CrowdSetup,
    ) -> Result<CrowdPass> {
        let baked = setup.baked;
        let mode = baked.mode;
        if setup.lods.is_empty() || setup.lods.len() > MAX_LODS {
            return Err(Error::Usage(format!(
                "a crowd takes 1 to {MAX_LODS} levels of detail, not {}",
                setup.lods.len()
            )));
        }
        if baked.clips.is_empty() {
            return Err(Error::Usage("a crowd needs at least one clip".into()));
        }
        if setup.max_members == 0 {
            return Err(Error::Usage("a crowd needs at least one member".into()));
        }
        let joints = baked.joints.max(1);
        for (l, lod) in setup.lods.iter().enumerate() {
            check_lod(l, lod, mode, joints)?;
        }
        if mode != BlendMode::Rigid
            && setup.path == CrowdPath::Palettes
            && setup.joint_from_bind.len() != baked.joints
        {
            return Err(Error::Usage(format!(
                "{} inverse bind matrices for {} joints",
                setup.joint_from_bind.len(),
                baked.joints
            )));
        }
        // SAFETY: a query on the host's physical device.
        let props = unsafe {
            host.instance
                .get_physical_device_properties(host.physical_device)
        };
        let max_range = props.limits.max_storage_buffer_range as u64;
        let per_member = match (setup.path, mode) {
            (CrowdPath::Baked, _) => INSTANCE_BYTES,
            (CrowdPath::Palettes, BlendMode::DualQuat) => joints as u64 * 32,
            (CrowdPath::Palettes, _) => joints as u64 * 64,
        };
        let palettes = setup.max_members as u64 * per_member;
        if setup.path == CrowdPath::Palettes && palettes > MAX_PALETTE_BYTES {
            return Err(Error::Usage(format!(
                "{} members × {joints} joints of palettes take {palettes} bytes a frame, more \
                 than {MAX_PALETTE_BYTES}: use the baked path, or fewer members",
                setup.max_members
            )));
        }
        if setup.path == CrowdPath::Baked && baked.keys.is_empty() {
            return Err(Error::Usage(
                "the baked path with clips baked without keys (made for the palettes path)".into(),
            ));
        }
        let keys = baked.keys.len() as u64 * 32;
        if setup.path == CrowdPath::Baked && keys > max_range {
            return Err(Error::Usage(format!(
                "the baked clips take {keys} bytes, but the device allows {max_range} in one \
                 storage buffer: draw a shorter clip, or use --crowd-path palettes"
            )));
        }
        let biggest = palettes.max(setup.max_members as u64 * 4 * MAX_LODS as u64);
        if biggest > max_range {
            return Err(Error::Usage(format!(
                "{} members of {joints} joints need a {biggest}-byte storage buffer, but the \
                 device allows {max_range}: draw fewer members",
                setup.max_members
            )));
        }
        let device = host.device;
        let mut pass = CrowdPass {
            device: device.clone(),
            upload_pool: vk::CommandPool::null(),
            descriptor_pool: vk::DescriptorPool::null(),
            set_layout: vk::DescriptorSetLayout::null(),
            capture_layout: vk::DescriptorSetLayout::null(),
            layout: vk::PipelineLayout::null(),
            cull_set_layout: vk::DescriptorSetLayout::null(),
            cull_layout: vk::PipelineLayout::null(),
            pipelines: [vk::Pipeline::null(); 2],
            capture: None,
            cull: vk::Pipeline::null(),
            lods: Vec::new(),
            keys: None,
            spheres: None,
            clips: None,
            slots: Vec::new(),
            capture_set: vk::DescriptorSet::null(),
            path: setup.path,
            mode,
            joints,
            max_members: setup.max_members,
            joint_from_bind: setup.joint_from_bind.to_vec(),
            max_storage_buffer_range: max_range,
            color: options.color,
            culling: true,
            lod_pixels: DEFAULT_LOD_PIXELS,
            linear_scratch: Vec::new(),
            dualquat_scratch: Vec::new(),
            depth: options.depth,
            guard: MustDestroy::new("CrowdPass"),
        };
        match pass.create(host, allocator, options, setup) {
            Ok(()) => Ok(pass),
            Err(e) => {
                pass.destroy(allocator);
                Err(e)
            }
        }
    }

    fn create(
        &mut self,
        host: &PassDevice,
        allocator: &mut Allocator,
        options: &PassOptions,
        setup: &CrowdSetup,
    ) -> Result<()> {
        let device = host.device;
        use vk::ShaderStageFlags as S;
        self.set_layout = set_layout(device, SET_BINDINGS, S::VERTEX)?;
        self.capture_layout = storage_set_layout(device)?;
        self.cull_set_layout = set_layout(device, CULL_BINDINGS, S::COMPUTE)?;
        let set_layouts = [self.set_layout, self.capture_layout];
        let push = [vk::PushConstantRange::default()
            .stage_flags(S::VERTEX | S::FRAGMENT)
            .size(128)];
        let info = vk::PipelineLayoutCreateInfo::default()
            .set_layouts(&set_layouts)
            .push_constant_ranges(&push);
        // SAFETY: a valid create-info.
        self.layout =
            unsafe { device.create_pipeline_layout(&info, None) }.vk("vkCreatePipelineLayout")?;
        let cull_sets = [self.cull_set_layout];
        let cull_push = [vk::PushConstantRange::default()
            .stage_flags(S::COMPUTE)
            .size(std::mem::size_of::<CullPush>() as u32)];
        let info = vk::PipelineLayoutCreateInfo::default()
            .set_layouts(&cull_sets)
            .push_constant_ranges(&cull_push);
        // SAFETY: a valid create-info.
        self.cull_layout =
            unsafe { device.create_pipeline_layout(&info, None) }.vk("vkCreatePipelineLayout")?;

        self.create_pipelines(host, options)?;

        let info = vk::CommandPoolCreateInfo::default()
            .flags(vk::CommandPoolCreateFlags::TRANSIENT)
            .queue_family_index(host.queue_family);
        // SAFETY: a valid create-info.
        self.upload_pool =
            unsafe { device.create_command_pool(&info, None) }.vk("vkCreateCommandPool")?;
        let slots = options.frames_in_flight as u32;
        let sets = slots * 2 + 1;
        let sizes = [vk::DescriptorPoolSize::default()
            .ty(vk::DescriptorType::STORAGE_BUFFER)
            .descriptor_count(slots * (SET_BINDINGS + CULL_BINDINGS) + 1)];
        let info = vk::DescriptorPoolCreateInfo::default()
            .max_sets(sets)
            .pool_sizes(&sizes);
        // SAFETY: a valid create-info.
        self.descriptor_pool =
            unsafe { device.create_descriptor_pool(&info, None) }.vk("vkCreateDescriptorPool")?;
        self.capture_set = allocate(device, self.descriptor_pool, self.capture_layout)?;

        // POI: the one-time uploads: every level of detail, and the baked clips.
        let queue = host.queue;
        let index_use = (
            vk::PipelineStageFlags2::INDEX_INPUT,
            vk::AccessFlags2::INDEX_READ,
        );
        let storage_use = (
            vk::PipelineStageFlags2::VERTEX_SHADER | vk::PipelineStageFlags2::COMPUTE_SHADER,
            vk::AccessFlags2::SHADER_STORAGE_READ,
        );
        let pool = self.upload_pool;
        for (l, lod) in setup.lods.iter().enumerate() {
            let name = format!("crowd level {l}");
            let upload_vertices = |allocator: &mut Allocator, data: &dyn VertexData| {
                data.upload(device, allocator, queue, pool, &format!("{name} vertices"))
            };
            let (vertices, vertex_count) = match lod.vertices {
                LodVertices::Rigid(v) => (upload_vertices(allocator, &v)?, v.len()),
                LodVertices::Blend(v) => (upload_vertices(allocator, &v)?, v.len()),
            };
            let indices = match buffer::upload(
                device,
                allocator,
                queue,
                pool,
                &format!("{name} indices"),
                lod.indices,
                vk::BufferUsageFlags::INDEX_BUFFER,
                index_use,
            ) {
                Ok(i) => i,
                Err(e) => {
                    vertices.destroy(device, allocator);
                    return Err(e);
                }
            };
            self.lods.push(LodMesh {
                vertices,
                indices,
                index_count: lod.indices.len() as u32,
                vertex_count: vertex_count as u32,
                closed: super::pass::closed_and_consistent(lod.indices),
            });
        }
        let baked = setup.baked;
        let storage = vk::BufferUsageFlags::STORAGE_BUFFER;
        // The palettes path reads no keys: a one-key buffer keeps the set complete.
        let keys: &[Key] = match setup.path {
            CrowdPath::Baked => &baked.keys,
            CrowdPath::Palettes => &[Key {
                a: [0.0; 4],
                b: [0.0; 4],
            }],
        };
        self.keys = Some(buffer::upload(
            device,
            allocator,
            queue,
            pool,
            "crowd baked keys",
            keys,
            storage,
            storage_use,
        )?);
        self.spheres = Some(buffer::upload(
            device,
            allocator,
            queue,
            pool,
            "crowd spheres",
            &baked.spheres,
            storage,
            storage_use,
        )?);
        self.clips = Some(buffer::upload(
            device,
            allocator,
            queue,
            pool,
            "crowd clips",
            &baked.clips,
            storage,
            storage_use,
        )?);

        for s in 0..slots as usize {
            let slot = self.create_slot(allocator, s)?;
            self.slots.push(slot);
        }
        Ok(())
    }

    fn create_pipelines(&mut self, host: &PassDevice, options: &PassOptions) -> Result<()> {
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
                    stages.push((S::FRAGMENT, module(LIT_FRAG)?));
                }
                NormalMode::Derivatives => {
                    stages.push((S::FRAGMENT, module(LIT_FRAG_DERIVATIVES)?));
                }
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
            let stage = vk::PipelineShaderStageCreateInfo::default()
                .stage(S::COMPUTE)
                .module(comp)
                .name(c"main");
            let info = vk::ComputePipelineCreateInfo::default()
                .stage(stage)
                .layout(self.cull_layout);
            // SAFETY: a valid create-info; the module lives until after the call.
            self.cull = unsafe {
                device.create_compute_pipelines(vk::PipelineCache::null(), &[info], None)
            }
            .map_err(|(_, result)| Error::Vk {
                call: "vkCreateComputePipelines",
                result,
            })?[0];
            Ok(())
        })();
        for m in modules {
            // SAFETY: pipelines keep what they need.
            unsafe { device.destroy_shader_module(m, None) };
        }
        result
    }

    fn create_slot(&mut self, allocator: &mut Allocator, s: usize) -> Result<Slot> {
        let (keys, spheres, clips) = match (&self.keys, &self.spheres, &self.clips) {
            (Some(k), Some(s), Some(c)) => (k.buffer(), s.buffer(), c.buffer()),
            _ => return Err(Error::Usage("crowd slot before its uploads".into())),
        };
        let device = &self.device;
        let n = self.max_members as u64;
        let storage = vk::BufferUsageFlags::STORAGE_BUFFER;
        // Each buffer made so far is destroyed if a later one fails.
        let mut made: Vec<Buffer> = Vec::new();
        let mut make = |name: &str, size: u64, usage: vk::BufferUsageFlags, at: MemoryLocation| {
            let b = Buffer::new(
                device,
                allocator,
                &format!("crowd frame {s} {name}"),
                size,
                usage,
                at,
            );
            b.map(|b| made.push(b)).map(|()| made.len() - 1)
        };
        let result = (|| {
            // POI: per frame, per member: 32 bytes of clip, time and placement.
            make(
                "instances",
                n * INSTANCE_BYTES,
                storage,
                MemoryLocation::CpuToGpu,
            )?;
            make(
                "draws",
                std::mem::size_of::<Draws>() as u64,
                storage
                    | vk::BufferUsageFlags::INDIRECT_BUFFER
                    | vk::BufferUsageFlags::TRANSFER_SRC
                    | vk::BufferUsageFlags::TRANSFER_DST,
                MemoryLocation::GpuOnly,
            )?;
            make(
                "counts",
                std::mem::size_of::<Draws>() as u64,
                vk::BufferUsageFlags::TRANSFER_DST,
                MemoryLocation::GpuToCpu,
            )?;
            make(
                "visible",
                n * 4 * MAX_LODS as u64,
                storage,
                MemoryLocation::GpuOnly,
            )?;

            if self.path == CrowdPath::Palettes {
                let bytes = if self.mode == BlendMode::DualQuat {
                    32
                } else {
                    64
                };
                make(
                    "palettes",
                    n * self.joints as u64 * bytes,
                    storage,
                    MemoryLocation::CpuToGpu,
                )?;
            }
            Ok::<(), Error>(())
        })();
        if let Err(e) = result {
            for b in made {
                b.destroy(device, allocator);
            }
            return Err(e);
        }
        let mut made = made.into_iter();
        let (Some(instances), Some(draws), Some(counts), Some(visible)) =
            (made.next(), made.next(), made.next(), made.next())
        else {
            return Err(Error::Usage("crowd slot buffers missing".into()));
        };
        let palettes = made.next();
        let sets = allocate(device, self.descriptor_pool, self.set_layout).and_then(|set| {
            allocate(device, self.descriptor_pool, self.cull_set_layout).map(|c| (set, c))
        });
        let (set, cull_set) = match sets {
            Ok(s) => s,
            Err(e) => {
                for b in [
                    Some(instances),
                    palettes,
                    Some(draws),
                    Some(counts),
                    Some(visible),
                ]
                .into_iter()
                .flatten()
                {
                    b.destroy(device, allocator);
                }
                return Err(e);
            }
        };
        let second = palettes.as_ref().map_or(keys, |p| p.buffer());
        write_set(
            device,
            set,
            &[instances.buffer(), visible.buffer(), second, clips],
        );
        write_set(
            device,
            cull_set,
            &[
                instances.buffer(),
                visible.buffer(),
                spheres,
                clips,
                draws.buffer(),
            ],
        );
        Ok(Slot {
            instances,
            palettes,
            draws,
            counts,
            visible,
            set,
            cull_set,
            members: 0,
        })
    }

    /// Clay, or each vertex tinted by its joint (`--color joints`), from the next frame on.
    pub fn set_color_mode(&mut self, color: super::ColorMode) {
        self.color = color;
    }

    pub fn color_mode(&self) -> super::ColorMode {
        self.color
    }

    pub fn path(&self) -> CrowdPath {
        self.path
    }

    pub fn mode(&self) -> BlendMode {
        self.mode
    }

    pub fn max_members(&self) -> usize {
        self.max_members
    }

    /// Levels of detail: (vertices, triangles) of each, finest first.
    pub fn lod_sizes(&self) -> Vec<(usize, usize)> {
        self.lods
            .iter()
            .map(|l| (l.vertex_count as usize, l.index_count as usize / 3))
            .collect()
    }

    fn slot(&self, slot: usize) -> Result<&Slot> {
        self.slots.get(slot).ok_or_else(|| {
            Error::Usage(format!(
                "frame slot {slot}, but the crowd has {} slots",
                self.slots.len()
            ))
        })
    }

    /// Writes this frame's members into slot `slot` (the GPU must be done with the slot's last
    /// frame). Returns the bytes written: 32 a member. Refuses more members than
    /// [`CrowdSetup::max_members`] and a clip index past the baked clips.
    pub fn write_instances(&mut self, slot: usize, instances: &[Instance]) -> Result<u64> {
        if instances.len() > self.max_members {
            return Err(Error::Usage(format!(
                "{} members, but the crowd was made for {}",
                instances.len(),
                self.max_members
            )));
        }
        let clip_count = self.clip_count();
        if let Some((i, m)) = instances
            .iter()
            .enumerate()
            .find(|(_, m)| m.clip as usize >= clip_count)
        {
            return Err(Error::Usage(format!(
                "member {i} plays clip {}, but {clip_count} are baked",
                m.clip
            )));
        }
        self.slot(slot)?;
        let s = &mut self.slots[slot];
        s.members = instances.len() as u32;
        s.instances.write(instances)
    }

    fn clip_count(&self) -> usize {
        self.clips.as_ref().map_or(0, |c| {
            (c.size() / std::mem::size_of::<ClipInfo>() as u64) as usize
        })
    }

    /// The palettes path: every member's world_from_joint palette for this frame, member by
    /// member (members × joints matrices, each member's already placed: what
    /// [`crate::crowd::Crowd::palette_at`] gives), into slot `slot`. For linear and dual
    /// quaternion skinning the pass multiplies in the inverse bind matrices (and turns them
    /// into dual quaternions), as [`super::SkinPass::write_palette`] does. Returns the bytes
    /// written.
    pub fn write_palettes(&mut self, slot: usize, world_from_joint: &[Mat4]) -> Result<u64> {
        if self.path != CrowdPath::Palettes {
            return Err(Error::Usage(
                "write_palettes on a baked crowd: its poses are on the GPU".into(),
            ));
        }
        let joints = self.joints;
        let members = self.slot(slot)?.members as usize;
        if world_from_joint.len() != members * joints {
            return Err(Error::Usage(format!(
                "{} matrices, but the slot's {members} members (write_instances first) of \
                 {joints} joints need {}",
                world_from_joint.len(),
                members * joints
            )));
        }
        let mode = self.mode;
        let jfb = &self.joint_from_bind;
        let s = &mut self.slots[slot];
        let Some(buffer) = s.palettes.as_mut() else {
            return Err(Error::Usage("a palettes crowd without palettes".into()));
        };
        match mode {
            BlendMode::Rigid => buffer.write(world_from_joint),
            BlendMode::Linear => {
                self.linear_scratch.clear();
                self.linear_scratch.extend(
                    world_from_joint
                        .iter()
                        .enumerate()
                        .map(|(i, m)| *m * jfb[i % joints]),
                );
                buffer.write(&self.linear_scratch)
            }
            BlendMode::DualQuat => {
                self.dualquat_scratch.clear();
                self.dualquat_scratch.extend(
                    world_from_joint
                        .iter()
                        .enumerate()
                        .map(|(i, m)| DualQuat::from_rigid(&(*m * jfb[i % joints]))),
                );
                buffer.write(&self.dualquat_scratch)
            }
        }
    }

    /// Records the culling, **outside** a rendering scope: reset the indirect commands (every
    /// level's index count, no instances), dispatch cull.comp over the slot's members, a barrier
    /// to the indirect draws and the vertex shader, and a copy of the counts for the host.
    /// `height` is the picture's height in pixels (for the level of detail).
    pub fn prepare(
        &self,
        cmd: vk::CommandBuffer,
        slot: usize,
        camera: &Camera,
        height: u32,
    ) -> Result<()> {
        let s = self.slot(slot)?;
        let device = &self.device;
        // Pixels per unit of size at unit distance: half the picture's height times the
        // projection's y scale (1 / tan of half the field of view), from the camera itself.
        let pixels_per_unit = height as f32 * 0.5 * camera.proj.y_axis.y.abs();
        let push = CullPush {
            clip_from_world: camera.clip_from_world().to_cols_array(),
            eye_scale: camera.eye.extend(pixels_per_unit).to_array(),
            counts: [
                s.members,
                self.lods.len() as u32,
                self.max_members as u32,
                self.culling as u32,
            ],
            lod_pixels: [self.lod_pixels[0], self.lod_pixels[1], 0.0, 0.0],
        };
        // SAFETY: cmd is recording outside rendering; every handle outlives the submission.
        unsafe {
            // The commands start each frame with every level's index count and no instances:
            // 64 bytes recorded into the command buffer (not per member).
            let mut header = Draws::default();
            for (l, lod) in self.lods.iter().enumerate() {
                header.commands[l] = [lod.index_count, 0, 0, 0, 0];
            }
            device.cmd_update_buffer(
                cmd,
                s.draws.buffer(),
                0,
                as_bytes(std::slice::from_ref(&header)),
            );
            let to_compute = [vk::BufferMemoryBarrier2::default()
                .src_stage_mask(vk::PipelineStageFlags2::ALL_TRANSFER)
                .src_access_mask(vk::AccessFlags2::TRANSFER_WRITE)
                .dst_stage_mask(vk::PipelineStageFlags2::COMPUTE_SHADER)
                .dst_access_mask(
                    vk::AccessFlags2::SHADER_STORAGE_READ | vk::AccessFlags2::SHADER_STORAGE_WRITE,
                )
                .buffer(s.draws.buffer())
                .size(vk::WHOLE_SIZE)];
            device.cmd_pipeline_barrier2(
                cmd,
                &vk::DependencyInfo::default().buffer_memory_barriers(&to_compute),
            );
            device.cmd_bind_pipeline(cmd, vk::PipelineBindPoint::COMPUTE, self.cull);
            device.cmd_bind_descriptor_sets(
                cmd,
                vk::PipelineBindPoint::COMPUTE,
                self.cull_layout,
                0,
                &[s.cull_set],
                &[],
            );
            device.cmd_push_constants(
                cmd,
                self.cull_layout,
                vk::ShaderStageFlags::COMPUTE,
                0,
                as_bytes(std::slice::from_ref(&push)),
            );
            device.cmd_dispatch(cmd, s.members.div_ceil(64), 1, 1);
            // POI: the compute pass's writes become the draw's input: the indirect commands
            // (read by the draw itself, and copied for the host below) and the visible lists
            // (read by crowd.vert).
            let to_draw = [
                vk::BufferMemoryBarrier2::default()
                    .src_stage_mask(vk::PipelineStageFlags2::COMPUTE_SHADER)
                    .src_access_mask(vk::AccessFlags2::SHADER_STORAGE_WRITE)
                    .dst_stage_mask(
                        vk::PipelineStageFlags2::DRAW_INDIRECT | vk::PipelineStageFlags2::COPY,
                    )
                    .dst_access_mask(
                        vk::AccessFlags2::INDIRECT_COMMAND_READ | vk::AccessFlags2::TRANSFER_READ,
                    )
                    .buffer(s.draws.buffer())
                    .size(vk::WHOLE_SIZE),
                vk::BufferMemoryBarrier2::default()
                    .src_stage_mask(vk::PipelineStageFlags2::COMPUTE_SHADER)
                    .src_access_mask(vk::AccessFlags2::SHADER_STORAGE_WRITE)
                    .dst_stage_mask(vk::PipelineStageFlags2::VERTEX_SHADER)
                    .dst_access_mask(vk::AccessFlags2::SHADER_STORAGE_READ)
                    .buffer(s.visible.buffer())
                    .size(vk::WHOLE_SIZE),
            ];
            device.cmd_pipeline_barrier2(
                cmd,
                &vk::DependencyInfo::default().buffer_memory_barriers(&to_draw),
            );
            // The counts, copied for the host to read after the frame's fence.
            let size = std::mem::size_of::<Draws>() as u64;
            let region = [vk::BufferCopy::default().size(size)];
            device.cmd_copy_buffer(cmd, s.draws.buffer(), s.counts.buffer(), &region);
            let written = (
                vk::PipelineStageFlags2::COPY,
                vk::AccessFlags2::TRANSFER_WRITE,
            );
            buffer::barrier_to_host(device, cmd, s.counts.buffer(), written);
        }
        Ok(())
    }

    /// Records the crowd's draws inside the caller's rendering scope (after [`CrowdPass::prepare`]
    /// in the same command buffer): one indirect draw per level of detail. `cell` is the
    /// ground's checker cell (the push constants are shared with lit.frag). Returns the draw
    /// calls.
    pub fn record(
        &self,
        cmd: vk::CommandBuffer,
        slot: usize,
        camera: &Camera,
        cell: f32,
    ) -> Result<u32> {
        let s = self.slot(slot)?;
        let device = &self.device;
        let mut push = view_push(
            &camera.view_for(self.depth),
            &camera.lighting(),
            self.color,
            cell,
        );
        for (l, lod) in self.lods.iter().enumerate() {
            let pipeline = if lod.closed {
                self.pipelines[0]
            } else {
                self.pipelines[1]
            };
            push.crowd = [(l * self.max_members) as u32, 0];
            self.bind(cmd, pipeline, &push, &[s.set], lod);
            // SAFETY: cmd is recording inside rendering, with the level bound above.
            unsafe {
                // POI: one draw for every member at this level: the instance count is the
                // culling pass's, read by the GPU from the buffer it wrote.
                device.cmd_draw_indexed_indirect(
                    cmd,
                    s.draws.buffer(),
                    l as u64 * DRAW_STRIDE,
                    1,
                    DRAW_STRIDE as u32,
                );
            }
        }
        Ok(self.lods.len() as u32)
    }

    /// Pushes `push` and binds `pipeline`, `sets` (from set 0) and level `lod`'s buffers.
    fn bind(
        &self,
        cmd: vk::CommandBuffer,
        pipeline: vk::Pipeline,
        push: &super::pipeline::PushConstants,
        sets: &[vk::DescriptorSet],
        lod: &LodMesh,
    ) {
        let device = &self.device;
        push_constants(device, cmd, self.layout, push);
        // SAFETY: cmd is recording inside rendering; the handles outlive the submission.
        unsafe {
            device.cmd_bind_pipeline(cmd, vk::PipelineBindPoint::GRAPHICS, pipeline);
            device.cmd_bind_descriptor_sets(
                cmd,
                vk::PipelineBindPoint::GRAPHICS,
                self.layout,
                0,
                sets,
                &[],
            );
            device.cmd_bind_vertex_buffers(cmd, 0, &[lod.vertices.buffer()], &[0]);
            device.cmd_bind_index_buffer(cmd, lod.indices.buffer(), 0, vk::IndexType::UINT32);
        }
    }

    /// What the culling decided for slot `slot`'s last frame; valid once its fence has
    /// signalled.
    pub fn counts(&self, slot: usize) -> Result<CrowdCounts> {
        let bytes = self.slot(slot)?.counts.mapped()?;
        let word =
            |i: usize| u32::from_ne_bytes([bytes[i], bytes[i + 1], bytes[i + 2], bytes[i + 3]]);
        let mut c = CrowdCounts {
            culled: word(CULLED_OFFSET as usize),
            ..CrowdCounts::default()
        };
        for l in 0..self.lods.len() {
            c.drawn[l] = word((l as u64 * DRAW_STRIDE + INSTANCE_COUNT_OFFSET) as usize);
        }
        Ok(c)
    }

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

    /// Destroys everything in reverse creation order. It does not wait: **the host must have
    /// waited for every frame that used the crowd pass** (each frame slot's fence, or
    /// `vkDeviceWaitIdle` at teardown) before calling it.
    pub fn destroy(self, allocator: &mut Allocator) {
        let CrowdPass {
            device,
            upload_pool,
            descriptor_pool,
            set_layout,
            capture_layout,
            layout,
            cull_set_layout,
            cull_layout,
            pipelines,
            capture,
            cull,
            lods,
            keys,
            spheres,
            clips,
            slots,
            guard,
            ..
        } = self;
        guard.defuse();
        for s in slots.into_iter().rev() {
            for b in [
                Some(s.instances),
                s.palettes,
                Some(s.draws),
                Some(s.counts),
                Some(s.visible),
            ]
            .into_iter()
            .flatten()
            {
                b.destroy(&device, allocator);
            }
        }
        for b in [keys, spheres, clips].into_iter().flatten() {
            b.destroy(&device, allocator);
        }
        for l in lods {
            l.indices.destroy(&device, allocator);
            l.vertices.destroy(&device, allocator);
        }
        // SAFETY: the host waited for every frame that used the pass (see above); null handles
        // (a pass that failed part-way) are ignored.
        unsafe {
            for p in pipelines.into_iter().chain(capture).chain([cull]) {
                device.destroy_pipeline(p, None);
            }
            device.destroy_pipeline_layout(cull_layout, None);
            device.destroy_pipeline_layout(layout, None);
            device.destroy_descriptor_set_layout(cull_set_layout, None);
            device.destroy_descriptor_set_layout(capture_layout, None);
            device.destroy_descriptor_set_layout(set_layout, None);
            device.destroy_descriptor_pool(descriptor_pool, None);
            device.destroy_command_pool(upload_pool, None);
        }
    }
}

/// A level's vertices of either kind, uploaded as a vertex buffer.
trait VertexData {
    fn upload(
        &self,
        device: &ash::Device,
        allocator: &mut Allocator,
        queue: vk::Queue,
        pool: vk::CommandPool,
        name: &str,
    ) -> Result<Buffer>;
}

impl<V: Plain> VertexData for &[V] {
    fn upload(
        &self,
        device: &ash::Device,
        allocator: &mut Allocator,
        queue: vk::Queue,
        pool: vk::CommandPool,
        name: &str,
    ) -> Result<Buffer> {
        let vertex_use = (
            vk::PipelineStageFlags2::VERTEX_ATTRIBUTE_INPUT,
            vk::AccessFlags2::VERTEX_ATTRIBUTE_READ,
        );
        buffer::upload(
            device,
            allocator,
            queue,
            pool,
            name,
            self,
            vk::BufferUsageFlags::VERTEX_BUFFER,
            vertex_use,
        )
    }
}

/// Refuses a level of detail of the wrong kind for `mode`, or with indices or joints out of
/// range: on the GPU either would read past a buffer.
fn check_lod(l: usize, lod: &Lod, mode: BlendMode, joints: usize) -> Result<()> {
    let (count, bad_joint) = match (lod.vertices, mode) {
        (LodVertices::Rigid(v), BlendMode::Rigid) => {
            (v.len(), v.iter().position(|v| v.joint as usize >= joints))
        }
        (LodVertices::Blend(v), BlendMode::Linear | BlendMode::DualQuat) => (
            v.len(),
            v.iter()
                .position(|v| v.joints.iter().any(|&j| j as usize >= joints)),
        ),
        _ => {
            return Err(Error::Usage(format!(
                "crowd level {l}: {} skinning needs {} vertices",
                mode.name(),
                if mode == BlendMode::Rigid {
                    "joint-space"
                } else {
                    "blended"
                }
            )))
        }
    };
    if let Some(v) = bad_joint {
        return Err(Error::InvalidMesh(format!(
            "crowd level {l}: vertex {v} is bound to a joint past the skeleton's {joints}"
        )));
    }
    if lod.indices.len() % 3 != 0 {
        return Err(Error::InvalidMesh(format!(
            "crowd level {l}: {} indices is not a whole number of triangles",
            lod.indices.len()
        )));
    }
    if let Some(i) = lod.indices.iter().position(|&i| i as usize >= count) {
        return Err(Error::InvalidMesh(format!(
            "crowd level {l}: index {i} is past the {count} vertices"
        )));
    }
    Ok(())
}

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

/// Makes `renderer`'s crowd pass for `scene`: every level of detail's vertices for the baked
/// mode (`scene.baked.mode`), on `path`, for as many members as the crowd has. (A scene made for
/// the palettes path has no baked keys, and is refused on the baked path.)
pub fn upload_crowd(
    renderer: &mut super::Renderer,
    scene: &CrowdRig,
    path: CrowdPath,
) -> Result<()> {
    let mode = scene.baked.mode;
    let blended: Vec<Vec<BlendVertex>> = if mode == BlendMode::Rigid {
        Vec::new()
    } else {
        scene
            .levels
            .iter()
            .map(|r| r.blend_vertices(mode))
            .collect::<std::result::Result<_, _>>()
            .map_err(|e| Error::Usage(e.to_string()))?
    };
    let lods: Vec<Lod> = scene
        .levels
        .iter()
        .enumerate()
        .map(|(l, r)| Lod {
            vertices: if mode == BlendMode::Rigid {
                LodVertices::Rigid(r.vertices())
            } else {
                LodVertices::Blend(&blended[l])
            },
            indices: r.indices(),
        })
        .collect();
    renderer.set_crowd(&CrowdSetup {
        path,
        baked: &scene.baked,
        lods: &lods,
        joint_from_bind: scene.rig().joint_from_bind(),
        max_members: scene.crowd.len(),
    })
}

/// Scratch for [`write_crowd`], kept from frame to frame.
#[derive(Default)]
pub struct CrowdScratch {
    instances: Vec<Instance>,
    palettes: Vec<Mat4>,
    one: Vec<Mat4>,
}

/// The per-frame CPU work of a crowd at `seconds`, into slot `slot`: every member's
/// [`Instance`] (32 bytes each) and, on the palettes path, every member's palette (the CPU walks
/// every member's hierarchy). Returns the bytes written.
pub fn write_crowd(
    pass: &mut CrowdPass,
    slot: usize,
    scene: &CrowdRig,
    seconds: f64,
    scratch: &mut CrowdScratch,
) -> Result<u64> {
    scene.crowd.instances_at(seconds, &mut scratch.instances);
    let mut bytes = pass.write_instances(slot, &scratch.instances)?;
    if pass.path() == CrowdPath::Palettes {
        scene.palettes_at(seconds, &mut scratch.palettes, &mut scratch.one);
        bytes += pass.write_palettes(slot, &scratch.palettes)?;
    }
    Ok(bytes)
}
