//! The skinning pass: the part of vkskin an engine takes. It records its draws into a command
//! buffer the caller gives it, inside the caller's own dynamic-rendering scope.
//!
//! Owns: the [`Pipelines`], a `VkDescriptorPool` (the capture set), a transient `VkCommandPool`
//! for its one-time uploads, per mesh a descriptor pool and per frame slot its joint palette
//! (host-visible, persistently mapped) and, for `Skinning::Cpu`, a world-space vertex buffer,
//! and the device-local vertex and index buffers of the meshes and the bones overlay (the
//! checker ground is the harness's: [`super::Renderer::set_ground`]). It does *not* own the
//! device, the allocator, the render target, the frame's command buffer, its fences or the
//! submit: the harness around it does (the offscreen
//! [`super::Renderer`], the window, or your engine).
//!
//! One-time work ([`SkinPass::upload_mesh`], [`SkinPass::upload_blend`],
//! [`SkinPass::set_bones`]) is kept apart from per-frame work: [`SkinPass::write_palette`]
//! (joints × 64 bytes, or × 32 for dual quaternions) and [`SkinPass::record`].
//!
//! # Several meshes ([`MeshId`])
//!
//! The single-mesh calls are about the first mesh ([`MeshId::FIRST`]). [`SkinPass::add_mesh`]
//! adds another, with its own vertices, indices, blended vertices
//! ([`SkinPass::upload_blend_for`]), blend mode ([`SkinPass::set_mesh_blend`]), closed-mesh
//! cull rule and, per frame slot, its own palette ([`SkinPass::write_mesh_palette`]);
//! [`SkinPass::record_mesh`] draws it, in the same rendering scope as the others. The bones
//! overlay stays with the first mesh ([`SkinPass::record_bones`], part of
//! [`SkinPass::record`]). Meshes are replaced ([`SkinPass::replace_mesh`]), never removed.
//!
//! # Where the vertices are skinned ([`Skinning`])
//!
//! In the vertex shader (`Gpu`, the default), on the CPU (`Cpu`, for comparison), or once per
//! frame in a compute pass (`Compute`, `compute.rs`): skin.comp writes the skin cache,
//! face_normals.comp one flat normal per triangle, and a plain vertex shader draws from them
//! with no geometry stage, so every draw of the mesh in a frame reads the same skinned buffer.
//! The compute path also takes eight influences a vertex ([`SkinPass::upload_blend8`]).
//!
//! # Three ways to skin ([`BlendMode`], [`SkinPass::set_blend`])
//!
//! - **rigid** (the default, the original article's method): [`SkinPass::upload_mesh`]'s
//!   joint-space vertices, one joint each; the palette is `world_from_joint` (skin.vert).
//! - **linear** and **dualquat**: [`SkinPass::upload_blend`]'s bind-space vertices with up to
//!   four weighted joints, and the inverse bind matrices; per frame the pass turns the same
//!   `world_from_joint` palette you give [`SkinPass::write_palette`] into
//!   `world_from_joint × joint_from_bind` (linear) or its dual quaternions (blend.vert). That
//!   is per-joint work on the CPU; with GPU skinning nothing per vertex is written per frame in
//!   any mode.
//!
//! # What the pass needs from the host (bring your own device)
//!
//! Build it with [`SkinPass::new`] from a [`PassDevice`] — your `ash::Instance`, physical
//! device, `ash::Device`, a queue and its family — and a gpu-allocator [`Allocator`] you own
//! (pass the same one to every call that takes one, and to [`SkinPass::destroy`]).
//!
//! - **Vulkan 1.3** with `dynamicRendering` and `synchronization2` enabled
//!   (`VkPhysicalDeviceVulkan13Features`): the pipelines are created for dynamic rendering
//!   (`VkPipelineRenderingCreateInfo` with your colour, depth and stencil formats, sample count
//!   and view mask); there is no render pass object.
//! - A queue with **graphics**; the pass submits its one-time uploads to it (a staging copy)
//!   with a fence of its own and waits for that fence only — never for the device — so do not
//!   submit to the queue from another thread during an `upload_*`/`set_*` call. (That fence
//!   also follows every earlier submission to the queue, so an upload does block the CPU until
//!   the queue has drained: upload at load time, not every frame.)
//! - **Memory**: device-local buffers for the mesh, host-visible (`CpuToGpu`) ones for the
//!   palettes, through your allocator.
//! - Optional, say in [`DeviceFeatures`] what you *enabled*:
//!   - `geometryShader`: flat normals in a geometry stage; without it the same normals come from
//!     screen-space derivatives in the fragment shader ([`NormalMode::Derivatives`]).
//!   - `wideLines`: a 2-pixel bones overlay (1 pixel otherwise).
//!   - `independentBlend`: for more than one colour attachment.
//!   - `VK_EXT_transform_feedback` with `transformFeedback`: only for capture on the
//!     geometry path; `vertexPipelineStoresAndAtomics`: only for capture on the derivative
//!     path.
//!   - `fullDrawIndexUint32`: for meshes whose index values exceed 2²⁴ − 1.
//! - **Your frame's render state**, named in [`PassOptions`] and checked against the device by
//!   [`SkinPass::new`]: your colour formats (any count: the pass writes attachment 0 and leaves
//!   the others' contents alone), depth and stencil formats (a depth-stencil format goes in
//!   both), sample count, depth convention ([`DepthConvention`]: `LESS` against a 1.0 clear,
//!   or reverse-Z `GREATER` against 0.0), cull mode (default: back faces culled for a closed,
//!   consistently wound mesh, none for any other), view mask and pipeline cache; and the
//!   fragment stage ([`Shading`]: vkskin's clay lighting, your own fragment shader, or depth
//!   only). Viewport and scissor are dynamic state that *you* set (a plain, y-down viewport:
//!   the view-projection flips y). [`SkinPass::record`] binds its own pipelines, descriptor
//!   sets, vertex and index buffers and push constants (layouts:
//!   [`SkinPass::pipeline_layout`], [`SkinPass::descriptor_set_layouts`]): rebind yours after
//!   it.
//! - **A view**: [`SkinPass::record_view`] takes your `clip_from_world` ([`View`]) and the
//!   lights ([`Lighting`]); [`SkinPass::record`] takes them from vkskin's
//!   [`Camera`](super::Camera).
//! - **Shadows** ([`PassOptions::shadows`], off by default): the pass also makes depth-only
//!   pipelines, and [`SkinPass::record_depth`] draws the figure into *your* shadow map's
//!   rendering scope (a `D32_SFLOAT` depth attachment alone), seen from your light; its clay
//!   draws then read set 2 ([`SkinPass::shadow_set_layout`]: your map through a comparison
//!   sampler, and the light's block), which you bind before them. vkskin's harness does all of
//!   it in `gpu::shadow`.
//!
//! # Synchronisation and lifetime: the host's fences decide
//!
//! - Before [`SkinPass::write_palette`] for frame slot `s`, the GPU must be done with the last
//!   submission that used slot `s` (wait on that frame's fence). Host writes before
//!   `vkQueueSubmit` are visible to it without a barrier.
//! - [`Skinning::Compute`]: after writing slot `s`'s palettes, record
//!   [`SkinPass::record_skinning`] for slot `s` into the frame's command buffer **before**
//!   `vkCmdBeginRendering` (compute work cannot run inside a rendering scope); it ends with the
//!   barrier that makes the skin cache visible to the draws. It is a no-op on the other paths.
//! - One-time changes ([`SkinPass::upload_mesh`], [`SkinPass::upload_blend`],
//!   [`SkinPass::set_bones`]) may come while frames are in flight:
//!   the buffers they replace are *retired*, not destroyed (kajiya's way): each is freed when
//!   every frame slot has been written again by `write_palette`, which you do only after
//!   waiting that slot's fence — so no frame that could read it is still running. A new mesh's
//!   palette sizes are applied the same way, slot by slot. Nothing in the pass calls
//!   `vkDeviceWaitIdle`.
//! - [`SkinPass::destroy`] does not wait either: call it after you waited for every frame that
//!   used the pass (all your fences, or `vkDeviceWaitIdle` at teardown). A pass dropped
//!   without `destroy` (on an error path) logs the leak at error level and never panics.
//!
//! # Reading order
//!
//! This file (the pass's fields, [`SkinPass::new`], [`SkinPass::destroy`]), then `options.rs`
//! (the host's render state), `device.rs` (what it is built from), `upload.rs` (the mesh goes
//! up once), `blend.rs` (the blended modes), `overlay.rs` (the bones overlay), `retire.rs`
//! (replacing without waiting), `palette.rs` (the per-frame write), `record.rs` (the draws),
//! `capture.rs` (the GPU's skinning read back), `compute.rs` (skin once in a compute pass,
//! draw with a plain vertex shader), `meshes.rs` (several meshes, each with its
//! palettes), `closed.rs` (when back faces may go), `depth.rs` (the shadow map's draws) and
//! `motion.rs` (motion vectors: the previous frame's palette and camera kept per slot,
//! [`PassOptions::motion_vectors`]).

use ash::vk;
use glam::{Mat4, Vec3};
use gpu_allocator::vulkan::Allocator;

pub use super::pipeline::Shading;

mod blend;
mod capture;
mod closed;
mod compute;
mod depth;
mod device;
mod meshes;
mod motion;
mod options;
mod overlay;
mod palette;
mod record;
mod retire;
mod shadow_raster;
mod upload;
use super::pipeline::{Attachments, CaptureKind, ColorMode, NormalMode, Pipelines};
use super::{Error, MustDestroy, Result, VkResultExt, JOINT_BYTES};
use crate::mesh::dualquat::DualQuat;
use crate::mesh::SkinVertex;
pub(crate) use closed::closed_and_consistent;
pub(crate) use compute::oct_decode;
pub use compute::SecondInfluences;
pub use device::{DeviceFeatures, PassDevice, Skinning};
pub use meshes::MeshId;
use meshes::MeshState;
pub(crate) use options::check_render_state;
pub use options::{DepthConvention, Lighting, PassOptions, View};
pub(crate) use palette::{allocate_set, point_set_at};
pub(crate) use record::{push_constants, view_push};
use retire::Retired;
use upload::Uploaded;

pub use crate::mesh::blend::BlendMode;

/// The skinning pass. Build with [`SkinPass::new`], end with [`SkinPass::destroy`] (a pass
/// dropped without it is reported as a leak in the log, at error level; it never panics).
pub struct SkinPass {
    device: ash::Device,
    queue: vk::Queue,
    /// For the one-time uploads only; per-frame command buffers are the host's.
    upload_pool: vk::CommandPool,
    pipelines: Pipelines,
    /// The capture set's pool (each mesh has its own for its palettes' sets).
    descriptor_pool: vk::DescriptorPool,
    /// The meshes, the first always there ([`MeshId::FIRST`]), each with its palettes.
    meshes: Vec<MeshState>,
    /// Frame slots: palettes per mesh.
    frames: usize,
    /// Set 1 of the derivative-path capture.
    capture_set: vk::DescriptorSet,
    transform_feedback: Option<ash::ext::transform_feedback::Device>,
    bones: Option<Uploaded>,
    /// The bones overlay for the blended modes: the same lines in bind space, one joint each.
    blend_bones: Option<Uploaded>,
    /// The overlay's joint-space lines, kept to make `blend_bones` when a blend mesh comes.
    bone_lines: Vec<SkinVertex>,
    show_bones: bool,
    normals: NormalMode,
    color: ColorMode,
    skinning: Skinning,
    device_name: String,
    max_storage_buffer_range: u64,
    max_xfb_buffer_size: u64,
    /// Scratch for CPU skinning.
    world_scratch: Vec<SkinVertex>,
    /// Scratch for the blended palettes.
    linear_scratch: Vec<Mat4>,
    dualquat_scratch: Vec<DualQuat>,
    blend_positions: Vec<Vec3>,
    /// Buffers replaced by one-time changes, kept until no frame in flight can read them.
    garbage: Vec<Retired>,
    /// The compute path's pipelines and skin caches (`Skinning::Compute` only; compute.rs).
    compute: Option<compute::ComputeState>,
    /// The host's depth convention: [`SkinPass::record`]'s camera follows it.
    depth: DepthConvention,
    /// Motion vectors ([`PassOptions::motion_vectors`]) and the last view given to
    /// [`SkinPass::write_motion_view`], the next frame's previous camera.
    motion: bool,
    previous_view: Option<Mat4>,
    guard: MustDestroy,
}

impl SkinPass {
    /// Normal mode → pipelines → descriptor pool → upload command pool → one palette per frame
    /// slot. Fails with [`Error::MissingFeature`] when `options.normals` asks for geometry
    /// normals on a device without `geometryShader`.
    pub fn new(
        host: &PassDevice,
        allocator: &mut Allocator,
        options: &PassOptions,
    ) -> Result<SkinPass> {
        // SAFETY: queries on the host's physical device.
        let props = unsafe {
            host.instance
                .get_physical_device_properties(host.physical_device)
        };
        let device_name = props
            .device_name_as_c_str()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_else(|_| "the device".into());
        check_render_state(host, options, &device_name)?;
        let features = host.features;
        let normals = match options.normals {
            Some(NormalMode::Geometry) if !features.geometry_shader => {
                return Err(Error::MissingFeature {
                    device: device_name,
                    feature: "geometryShader",
                    advice: "use the derivative-normal path (NormalMode::Derivatives)",
                });
            }
            Some(mode) => mode,
            None if features.geometry_shader => NormalMode::Geometry,
            None => {
                log::info!(
                    "`{device_name}` has no geometryShader: facet normals come from screen-space \
                     derivatives of the world position instead (NormalMode::Derivatives)"
                );
                NormalMode::Derivatives
            }
        };
        let mut max_xfb_buffer_size = 0;
        if features.transform_feedback {
            let mut xfb = vk::PhysicalDeviceTransformFeedbackPropertiesEXT::default();
            let mut props2 = vk::PhysicalDeviceProperties2::default().push_next(&mut xfb);
            // SAFETY: the host enabled VK_EXT_transform_feedback, so the struct is defined.
            unsafe {
                host.instance
                    .get_physical_device_properties2(host.physical_device, &mut props2)
            };
            max_xfb_buffer_size = xfb.max_transform_feedback_buffer_size;
        }
        let capture = match normals {
            NormalMode::Geometry if features.transform_feedback => {
                Some(CaptureKind::TransformFeedback)
            }
            NormalMode::Derivatives if features.vertex_stores => Some(CaptureKind::VertexStores),
            _ => None,
        };
        let attachments = Attachments::from_options(options);
        let compute_attachments = attachments.clone();
        let line_width = if features.wide_lines { 2.0 } else { 1.0 };
        let device = host.device;
        let pipelines = Pipelines::new(device, attachments, normals, capture, line_width)?;
        let mut pass = SkinPass {
            device: device.clone(),
            queue: host.queue,
            upload_pool: vk::CommandPool::null(),
            pipelines,
            descriptor_pool: vk::DescriptorPool::null(),
            meshes: Vec::new(),
            frames: options.frames_in_flight,
            capture_set: vk::DescriptorSet::null(),
            transform_feedback: features
                .transform_feedback
                .then(|| ash::ext::transform_feedback::Device::new(host.instance, device)),
            bones: None,
            blend_bones: None,
            bone_lines: Vec::new(),
            show_bones: false,
            normals,
            color: options.color,
            skinning: options.skinning,
            device_name,
            max_storage_buffer_range: props.limits.max_storage_buffer_range as u64,
            max_xfb_buffer_size,
            world_scratch: Vec::new(),
            linear_scratch: Vec::new(),
            dualquat_scratch: Vec::new(),
            blend_positions: Vec::new(),
            garbage: Vec::new(),
            compute: None,
            depth: options.depth,
            motion: options.motion_vectors,
            previous_view: None,
            guard: MustDestroy::new("SkinPass"),
        };
        let made = pass
            .create_objects(host.queue_family, allocator, options.frames_in_flight)
            .and_then(|()| pass.create_compute(&compute_attachments));
        match made {
            Ok(()) => Ok(pass),
            Err(e) => {
                pass.destroy(allocator);
                Err(e)
            }
        }
    }

    fn create_objects(
        &mut self,
        queue_family: u32,
        allocator: &mut Allocator,
        frames_in_flight: usize,
    ) -> Result<()> {
        let device = &self.device;
        // The capture buffer's set; each mesh's palettes have a pool of their own (meshes.rs).
        let sizes = [vk::DescriptorPoolSize::default()
            .ty(vk::DescriptorType::STORAGE_BUFFER)
            .descriptor_count(1)];
        let info = vk::DescriptorPoolCreateInfo::default()
            .max_sets(1)
            .pool_sizes(&sizes);
        // SAFETY: a valid create-info.
        self.descriptor_pool =
            unsafe { device.create_descriptor_pool(&info, None) }.vk("vkCreateDescriptorPool")?;
        self.capture_set =
            allocate_set(device, self.descriptor_pool, self.pipelines.capture_layout)?;
        // TRANSIENT: its command buffers live for one upload each.
        let info = vk::CommandPoolCreateInfo::default()
            .flags(vk::CommandPoolCreateFlags::TRANSIENT)
            .queue_family_index(queue_family);
        // SAFETY: a valid create-info.
        self.upload_pool =
            unsafe { device.create_command_pool(&info, None) }.vk("vkCreateCommandPool")?;
        // The first mesh's palettes, one per frame slot (its vertices come with upload_mesh).
        let first = MeshState::new(
            device,
            allocator,
            self.pipelines.joints_layout,
            frames_in_flight,
            self.motion,
        )?;
        self.meshes.push(first);
        Ok(())
    }

    /// The normal path in use (chosen automatically unless forced).
    pub fn normal_mode(&self) -> NormalMode {
        self.normals
    }

    /// Who moves the vertices.
    pub fn skinning(&self) -> Skinning {
        self.skinning
    }

    /// Switches between clay and joint colours from the next `record` on (a push constant).
    pub fn set_color_mode(&mut self, color: ColorMode) {
        self.color = color;
    }

    /// The colour mode in use.
    pub fn color_mode(&self) -> ColorMode {
        self.color
    }

    /// Draws the bones overlay (when one was uploaded) from the next `record` on.
    pub fn show_bones(&mut self, show: bool) {
        self.show_bones = show;
    }

    /// The number of frame slots (palettes).
    pub fn frames_in_flight(&self) -> usize {
        self.frames
    }

    /// The most joints one frame's joint palette may hold on this device:
    /// `maxStorageBufferRange / 64`.
    pub fn max_joints(&self) -> u64 {
        self.max_storage_buffer_range / JOINT_BYTES
    }

    /// Destroys everything in reverse creation order, retired buffers included. `allocator`
    /// is the one the pass was created with.
    ///
    /// It does not wait: **the host must have waited for every frame that used the pass** (each
    /// frame slot's fence, or `vkDeviceWaitIdle` at teardown) before calling it.
    pub fn destroy(self, allocator: &mut Allocator) {
        let SkinPass {
            device,
            upload_pool,
            pipelines,
            descriptor_pool,
            meshes,
            bones,
            blend_bones,
            garbage,
            compute,
            guard,
            ..
        } = self;
        guard.defuse();
        if let Some(c) = compute {
            c.destroy(&device, allocator);
        }
        for r in garbage {
            r.buffer.destroy(&device, allocator);
        }
        for b in [blend_bones, bones].into_iter().flatten() {
            b.destroy(&device, allocator);
        }
        for m in meshes.into_iter().rev() {
            m.destroy(&device, allocator);
        }
        // SAFETY: the host waited for every frame that used the pass (see above); the sets go
        // with their pool; every upload command buffer was freed. Null handles (a pass that
        // failed part-way) are ignored.
        unsafe {
            device.destroy_command_pool(upload_pool, None);
            device.destroy_descriptor_pool(descriptor_pool, None);
        }
        pipelines.destroy(&device);
    }
}
