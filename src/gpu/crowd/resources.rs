//! What the crowd pass makes once: its layouts and pools, the levels of detail and baked clips
//! (device-local), and per frame slot the instances, palettes, indirect commands and visible
//! lists. Read next: `frame.rs` (a frame's writes and commands).

use ash::vk;
use gpu_allocator::vulkan::Allocator;
use gpu_allocator::MemoryLocation;

use super::super::buffer::{self, Buffer};
use super::super::pass::{allocate_set as allocate, PassDevice, PassOptions};
use super::super::pipeline::storage_set_layout;
use super::super::{Error, Result, VkResultExt};
use super::layout::CullPush;
use super::layout::{set_layout, write_set, Draws, CULL_BINDINGS, SET_BINDINGS};
use super::setup::{CrowdSetup, LodVertices, VertexData};
use super::{CrowdPass, CrowdPath, MAX_LODS};
use crate::crowd::{Key, INSTANCE_BYTES};
use crate::mesh::blend::BlendMode;

pub(super) struct LodMesh {
    pub(super) vertices: Buffer,
    pub(super) indices: Buffer,
    pub(super) index_count: u32,
    pub(super) vertex_count: u32,
    pub(super) closed: bool,
}

/// One frame slot's memory.
pub(super) struct Slot {
    /// Per member, written by the CPU every frame (host-visible).
    pub(super) instances: Buffer,
    /// The palettes path's palettes (host-visible), else `None`.
    pub(super) palettes: Option<Buffer>,
    /// The indirect commands and the culled count, device-local: set by a command at the top
    /// of every frame (each level's index count, instance counts 0), counted by the GPU.
    pub(super) draws: Buffer,
    /// A host-visible copy of `draws`, made after the culling, for [`CrowdCounts`]. (The draw
    /// reads its commands from device-local memory: on a discrete GPU, atomics and indirect
    /// reads through host-visible memory would cross the bus.)
    pub(super) counts: Buffer,
    /// Visible members by level of detail (device-local: only the GPU reads and writes it).
    pub(super) visible: Buffer,
    pub(super) set: vk::DescriptorSet,
    pub(super) cull_set: vk::DescriptorSet,
    /// Members written for this slot's next frame.
    pub(super) members: u32,
}
impl CrowdPass {
    pub(super) fn create(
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
        // Set 2: the key light's shadow map, as the skinning pass's (gpu::shadow); defined
        // alike, so the harness's set made with the pass's layout binds here too.
        self.shadow_layout = super::super::shadow::shadow_set_layout(device)?;
        let set_layouts = [self.set_layout, self.capture_layout, self.shadow_layout];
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

        // the one-time uploads: every level of detail, and the baked clips.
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
                closed: super::super::pass::closed_and_consistent(lod.indices),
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

    pub(super) fn create_slot(&mut self, allocator: &mut Allocator, s: usize) -> Result<Slot> {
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
            // per frame, per member: 32 bytes of clip, time and placement.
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
            // The camera's lists by level of detail, then the shadow map's.
            make(
                "visible",
                n * 4 * 2 * MAX_LODS as u64,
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
}
