//! The crowd pass: N skinned characters in one indirect draw per level of detail, whatever N.
//! GPU Gems 3 ch. 2 ("Animated Crowd Rendering") in explicit Vulkan, on the same skinning as
//! [`super::SkinPass`]. The CPU half (where everybody stands, the baking) is [`crate::crowd`].
//!
//! Owns: its layouts and pipelines (crowd.vert with flat.geom / lit.frag as the skinning pass
//! has them, and cull.comp; with shadows, crowd.vert depth-only for the shadow map:
//! `shadow.rs`), a descriptor pool, a transient command pool for its uploads, the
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
//!
//! # Reading order
//!
//! This file (the pass's fields, [`CrowdPass::new`], [`CrowdPass::destroy`]), then `setup.rs`
//! (what a crowd is made of), `layout.rs` (cull.comp's shapes, the layouts and pipelines),
//! `resources.rs` (what is made once, and per frame slot), `frame.rs` (a frame), `capture.rs`
//! (the GPU's crowd read back) and `harness.rs` (the crowd through vkskin's `Renderer`).

use ash::vk;
use glam::Mat4;
use gpu_allocator::vulkan::Allocator;

use super::buffer::Buffer;
use super::pass::{DepthConvention, PassDevice, PassOptions};
use super::{Error, MustDestroy, Plain, Result};
use crate::crowd::{ClipInfo, Instance, Key, INSTANCE_BYTES};
use crate::mesh::blend::BlendMode;
use crate::mesh::dualquat::DualQuat;

mod capture;
mod frame;
mod harness;
mod layout;
mod resources;
mod setup;
mod shadow;
pub(crate) use capture::decode_capture;
pub use harness::{upload_crowd, write_crowd, CrowdScratch};
use resources::{LodMesh, Slot};
use setup::check_lod;
pub use setup::{CrowdCounts, CrowdSetup, Lod, LodVertices};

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

/// The most levels of detail (cull.comp's `draws[3]`).
pub const MAX_LODS: usize = 3;

pub use crate::crowd::CrowdPath;

/// The crowd pass. Build with [`CrowdPass::new`], end with [`CrowdPass::destroy`].
pub struct CrowdPass {
    device: ash::Device,
    upload_pool: vk::CommandPool,
    descriptor_pool: vk::DescriptorPool,
    set_layout: vk::DescriptorSetLayout,
    capture_layout: vk::DescriptorSetLayout,
    /// Set 2: the key light's shadow map (`gpu::shadow`), read with shadows on.
    shadow_layout: vk::DescriptorSetLayout,
    layout: vk::PipelineLayout,
    cull_set_layout: vk::DescriptorSetLayout,
    cull_layout: vk::PipelineLayout,
    /// Back faces culled, and both faces drawn (for an open mesh).
    pipelines: [vk::Pipeline; 2],
    capture: Option<vk::Pipeline>,
    /// The shadow map's depth-only draw of crowd.vert (null without shadows): `shadow.rs`.
    depth_pipeline: vk::Pipeline,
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
    /// The lowest height (+Y) any member reaches, from the baked spheres: where a member's
    /// shadow ends, for the shadow map's culling (`shadow.rs`).
    shadow_floor: f32,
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
        let biggest = palettes.max(setup.max_members as u64 * 4 * 2 * MAX_LODS as u64);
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
            shadow_layout: vk::DescriptorSetLayout::null(),
            layout: vk::PipelineLayout::null(),
            cull_set_layout: vk::DescriptorSetLayout::null(),
            cull_layout: vk::PipelineLayout::null(),
            pipelines: [vk::Pipeline::null(); 2],
            capture: None,
            depth_pipeline: vk::Pipeline::null(),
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
            shadow_floor: baked
                .spheres
                .iter()
                .map(|s| s[1] - s[3])
                .filter(|y| y.is_finite())
                .fold(f32::INFINITY, f32::min)
                .min(0.0),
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

    /// Clay, or each vertex tinted by its joint (`--color joints`), from the next frame on.
    pub fn set_color_mode(&mut self, color: super::ColorMode) {
        self.color = color;
    }

    /// Clay or joint colours ([`CrowdPass::set_color_mode`]).
    pub fn color_mode(&self) -> super::ColorMode {
        self.color
    }

    /// How members get their poses: the path the pass was made for ([`CrowdSetup::path`]).
    pub fn path(&self) -> CrowdPath {
        self.path
    }

    /// How the members are skinned: the mode the clips were baked in (`baked.mode`).
    pub fn mode(&self) -> BlendMode {
        self.mode
    }

    /// The most members a frame may have ([`CrowdSetup::max_members`]).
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
            shadow_layout,
            layout,
            cull_set_layout,
            cull_layout,
            pipelines,
            capture,
            depth_pipeline,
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
            for p in pipelines
                .into_iter()
                .chain(capture)
                .chain([depth_pipeline, cull])
            {
                device.destroy_pipeline(p, None);
            }
            device.destroy_pipeline_layout(cull_layout, None);
            device.destroy_pipeline_layout(layout, None);
            device.destroy_descriptor_set_layout(cull_set_layout, None);
            device.destroy_descriptor_set_layout(shadow_layout, None);
            device.destroy_descriptor_set_layout(capture_layout, None);
            device.destroy_descriptor_set_layout(set_layout, None);
            device.destroy_descriptor_pool(descriptor_pool, None);
            device.destroy_command_pool(upload_pool, None);
        }
    }
}
