//! The skinning pass: the part of vkskin an engine takes. It records its draws into a command
//! buffer the caller gives it, inside the caller's own dynamic-rendering scope.
//!
//! Owns: the [`Pipelines`], a `VkDescriptorPool` (one joint-palette set per frame slot and one
//! capture set), a transient `VkCommandPool` for its one-time uploads, per frame slot the joint
//! palette (host-visible, persistently mapped) and, for `Skinning::Cpu`, a world-space vertex
//! buffer, and the device-local vertex and index buffers of the mesh, the ground plane and the
//! bones overlay. It does *not* own the device, the allocator, the render target, the frame's
//! command buffer, its fences or the submit: the harness around it does (the offscreen
//! [`super::Renderer`], the window, or your engine).
//!
//! One-time work ([`SkinPass::upload_mesh`], [`SkinPass::upload_blend`], [`SkinPass::set_ground`],
//! [`SkinPass::set_bones`]) is kept apart from per-frame work: [`SkinPass::write_palette`]
//! (joints × 64 bytes, or × 32 for dual quaternions) and [`SkinPass::record`].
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
//!   lights ([`Lighting`]); [`SkinPass::record`] takes them from vkskin's [`Camera`].
//!
//! # Synchronisation and lifetime: the host's fences decide
//!
//! - Before [`SkinPass::write_palette`] for frame slot `s`, the GPU must be done with the last
//!   submission that used slot `s` (wait on that frame's fence). Host writes before
//!   `vkQueueSubmit` are visible to it without a barrier.
//! - One-time changes ([`SkinPass::upload_mesh`], [`SkinPass::upload_blend`],
//!   [`SkinPass::set_ground`], [`SkinPass::set_bones`]) may come while frames are in flight:
//!   the buffers they replace are *retired*, not destroyed (kajiya's way): each is freed when
//!   every frame slot has been written again by `write_palette`, which you do only after
//!   waiting that slot's fence — so no frame that could read it is still running. A new mesh's
//!   palette sizes are applied the same way, slot by slot. Nothing in the pass calls
//!   `vkDeviceWaitIdle`.
//! - [`SkinPass::destroy`] does not wait either: call it after you waited for every frame that
//!   used the pass (all your fences, or `vkDeviceWaitIdle` at teardown). A pass dropped
//!   without `destroy` (on an error path) logs the leak at error level and never panics.

use ash::vk;
use glam::{Mat4, Vec3};
use gpu_allocator::vulkan::Allocator;
use gpu_allocator::MemoryLocation;

use super::buffer::{self, Buffer};
use super::camera::{Camera, Ground};
use super::context::Context;
pub use super::pipeline::Shading;

mod closed;
mod options;
use super::pipeline::{
    Attachments, CaptureKind, ColorMode, NormalMode, Pipelines, PushConstants, SkinnedPipelines,
    GROUND_JOINT, XFB_STRIDE,
};
use super::{
    as_bytes, Error, MustDestroy, Result, VkResultExt, DUALQUAT_BYTES, JOINT_BYTES, VERTEX_BYTES,
};
use crate::mesh::blend::{self, BlendVertex};
use crate::mesh::dualquat::{self, DualQuat};
use crate::mesh::SkinVertex;
pub(crate) use closed::closed_and_consistent;
pub(crate) use options::check_render_state;
pub use options::{DepthConvention, Lighting, PassOptions, View};

pub use crate::mesh::blend::BlendMode;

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
}

impl Skinning {
    /// Whether the uploaded vertices are already world positions (the benchmark's static path).
    fn is_static(self) -> bool {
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
    pub instance: &'a ash::Instance,
    pub physical_device: vk::PhysicalDevice,
    pub device: &'a ash::Device,
    /// A queue with graphics, from `queue_family`.
    pub queue: vk::Queue,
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
                // vkskin's own harnesses draw into one colour attachment.
                independent_blend: false,
            },
        };
        (host, &mut ctx.allocator)
    }
}

/// A draw: a pipeline, the sets it reads, and an indexed mesh.
#[derive(Clone, Copy, Debug)]
struct Draw {
    pipeline: vk::Pipeline,
    /// Descriptor sets bound from set 0 (empty for the static pipeline).
    sets: [Option<vk::DescriptorSet>; 2],
    vertex_buffer: vk::Buffer,
    index_buffer: vk::Buffer,
    index_count: u32,
}

impl Draw {
    /// Binds the pipeline, the descriptor sets and the vertex and index buffers.
    fn bind(&self, device: &ash::Device, cmd: vk::CommandBuffer, layout: vk::PipelineLayout) {
        // SAFETY: cmd is recording; every handle outlives the submission.
        unsafe {
            device.cmd_bind_pipeline(cmd, vk::PipelineBindPoint::GRAPHICS, self.pipeline);
            for (i, set) in self.sets.iter().enumerate() {
                if let Some(set) = set {
                    device.cmd_bind_descriptor_sets(
                        cmd,
                        vk::PipelineBindPoint::GRAPHICS,
                        layout,
                        i as u32,
                        &[*set],
                        &[],
                    );
                }
            }
            device.cmd_bind_vertex_buffers(cmd, 0, &[self.vertex_buffer], &[0]);
            device.cmd_bind_index_buffer(cmd, self.index_buffer, 0, vk::IndexType::UINT32);
        }
    }

    /// Draws the bound mesh once.
    fn draw(&self, device: &ash::Device, cmd: vk::CommandBuffer) {
        // SAFETY: cmd is recording inside rendering, with `bind` done.
        unsafe { device.cmd_draw_indexed(cmd, self.index_count, 1, 0, 0, 0) };
    }
}

/// Pushes the constants every stage reads (`shaders/common.glsl`'s `Push`).
pub(crate) fn push_constants(
    device: &ash::Device,
    cmd: vk::CommandBuffer,
    layout: vk::PipelineLayout,
    push: &PushConstants,
) {
    // SAFETY: cmd is recording; the range matches the pipeline layout's.
    unsafe {
        device.cmd_push_constants(
            cmd,
            layout,
            vk::ShaderStageFlags::VERTEX | vk::ShaderStageFlags::FRAGMENT,
            0,
            as_bytes(std::slice::from_ref(push)),
        );
    }
}

/// The push constants for `view` and `lights`, the colour mode and the ground's checker cell
/// (`shaders/common.glsl`'s `Push`); the crowd fields 0.
pub(crate) fn view_push(
    view: &View,
    lights: &Lighting,
    color: ColorMode,
    cell: f32,
) -> PushConstants {
    PushConstants {
        clip_from_world: view.clip_from_world.to_cols_array(),
        key_light: lights.key.extend(lights.key_strength).to_array(),
        fill_light: lights.fill.extend(lights.fill_strength).to_array(),
        up_cell: view.up.extend(cell).to_array(),
        ambient: lights.ambient,
        color_mode: match color {
            ColorMode::Clay => 0,
            ColorMode::Joints => 1,
        },
        crowd: [0; 2],
    }
}

/// A buffer a one-time change replaced while frames in flight may still read it: kept until
/// every frame slot has been written again ([`SkinPass::write_palette`]), which the host does
/// only after waiting that slot's fence, so by then no submitted frame can use it (kajiya's
/// way of retiring a resource after its frame, instead of idling the device).
struct Retired {
    buffer: Buffer,
    /// Bit `s` set: slot `s` has not been written since the buffer was retired.
    slots_left: u64,
}

/// One frame slot's per-frame memory.
struct Palette {
    /// The joint palette (`shaders/skin.vert` and `blend.vert`, set 0 binding 0): per joint
    /// `world_from_joint` (rigid), `world_from_joint × joint_from_bind` (linear) or its dual
    /// quaternion (dualquat). Sized for matrices, whatever the mode.
    joints: Buffer,
    set: vk::DescriptorSet,
    /// World-space vertices written by the CPU each frame (`Skinning::Cpu` only).
    world_vertices: Option<Buffer>,
    /// The mode the palette was last written for: drawing it in another is an error, not a
    /// picture of matrices read as dual quaternions.
    written: Option<BlendMode>,
    /// What the uploaded mesh needs of this slot: joints, and (CPU skinning) vertices. An
    /// upload only records it; the slot's buffers are remade to fit when the slot is next
    /// written, after the host waited its fence, so no frame in flight loses its palette.
    wanted: (usize, Option<usize>),
}

/// An indexed mesh in device-local memory.
struct Uploaded {
    vertices: Buffer,
    indices: Buffer,
    index_count: u32,
    /// A closed, consistently wound mesh: its back faces may be culled.
    closed: bool,
}

impl Uploaded {
    fn destroy(self, device: &ash::Device, allocator: &mut Allocator) {
        self.indices.destroy(device, allocator);
        self.vertices.destroy(device, allocator);
    }
}

/// The blended modes' mesh ([`SkinPass::upload_blend`]).
struct BlendMesh {
    /// Bind-space vertices with four joints and weights, device-local.
    vertices: Buffer,
    /// Per joint, the inverse of its bind-pose matrix: folded into the palette per frame.
    joint_from_bind: Vec<Mat4>,
    /// The vertices, kept for `Skinning::Cpu`.
    cpu_vertices: Vec<BlendVertex>,
}

/// The mesh as uploaded.
struct Mesh {
    /// Joint-space (or, for `Skinning::Static`, world-space) vertices, device-local.
    gpu: Uploaded,
    joint_count: usize,
    /// The joint-space vertices, kept for `Skinning::Cpu`.
    cpu_vertices: Vec<SkinVertex>,
    /// The indices, kept to unpack the derivative path's per-vertex capture into corners.
    cpu_indices: Vec<u32>,
    /// For the linear and dual quaternion modes.
    blend: Option<BlendMesh>,
}

impl Mesh {
    fn destroy(self, device: &ash::Device, allocator: &mut Allocator) {
        if let Some(b) = self.blend {
            b.vertices.destroy(device, allocator);
        }
        self.gpu.destroy(device, allocator);
    }
}

/// Bytes per vertex of the derivative-path capture: one `vec4` (skin.vert's `Captured`; a
/// vec4, not a vec3, so std430 adds no hidden padding).
const CAPTURED_VERTEX_BYTES: u64 = std::mem::size_of::<[f32; 4]>() as u64;

/// What a capture needs: where it writes, how big, and which stage writes it.
pub(crate) struct CaptureSpec {
    pub size: u64,
    pub usage: vk::BufferUsageFlags,
    pub written: (vk::PipelineStageFlags2, vk::AccessFlags2),
}

/// The skinning pass. Build with [`SkinPass::new`], end with [`SkinPass::destroy`] (a pass
/// dropped without it is reported as a leak in the log, at error level; it never panics).
pub struct SkinPass {
    device: ash::Device,
    queue: vk::Queue,
    /// For the one-time uploads only; per-frame command buffers are the host's.
    upload_pool: vk::CommandPool,
    pipelines: Pipelines,
    descriptor_pool: vk::DescriptorPool,
    palettes: Vec<Palette>,
    /// Set 1 of the derivative-path capture.
    capture_set: vk::DescriptorSet,
    transform_feedback: Option<ash::ext::transform_feedback::Device>,
    mesh: Option<Mesh>,
    ground: Option<(Uploaded, Ground)>,
    bones: Option<Uploaded>,
    /// The bones overlay for the blended modes: the same lines in bind space, one joint each.
    blend_bones: Option<Uploaded>,
    /// The overlay's joint-space lines, kept to make `blend_bones` when a blend mesh comes.
    bone_lines: Vec<SkinVertex>,
    show_bones: bool,
    blend: BlendMode,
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
    /// The host's depth convention: [`SkinPass::record`]'s camera follows it.
    depth: DepthConvention,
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
        let line_width = if features.wide_lines { 2.0 } else { 1.0 };
        let device = host.device;
        let pipelines = Pipelines::new(device, attachments, normals, capture, line_width)?;
        let mut pass = SkinPass {
            device: device.clone(),
            queue: host.queue,
            upload_pool: vk::CommandPool::null(),
            pipelines,
            descriptor_pool: vk::DescriptorPool::null(),
            palettes: Vec::new(),
            capture_set: vk::DescriptorSet::null(),
            transform_feedback: features
                .transform_feedback
                .then(|| ash::ext::transform_feedback::Device::new(host.instance, device)),
            mesh: None,
            ground: None,
            bones: None,
            blend_bones: None,
            bone_lines: Vec::new(),
            show_bones: false,
            blend: BlendMode::Rigid,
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
            depth: options.depth,
            guard: MustDestroy::new("SkinPass"),
        };
        match pass.create_objects(host.queue_family, allocator, options.frames_in_flight) {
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
        // One joint-palette set per frame slot, and one for the capture buffer.
        let sets = frames_in_flight as u32 + 1;
        let sizes = [vk::DescriptorPoolSize::default()
            .ty(vk::DescriptorType::STORAGE_BUFFER)
            .descriptor_count(sets)];
        let info = vk::DescriptorPoolCreateInfo::default()
            .max_sets(sets)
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
        for slot in 0..frames_in_flight {
            // POI: joint matrices change every frame, so they live in CpuToGpu memory, mapped
            // for the pass's whole life, one palette per frame in flight, so the CPU writes frame
            // N+1's while the GPU still reads frame N's; std430 lays a mat4 out as 64 bytes, the
            // same as glam::Mat4.
            let joints = Buffer::new(
                device,
                allocator,
                &format!("frame {slot} joints"),
                JOINT_BYTES,
                vk::BufferUsageFlags::STORAGE_BUFFER,
                MemoryLocation::CpuToGpu,
            )?;
            let set = match allocate_set(device, self.descriptor_pool, self.pipelines.joints_layout)
            {
                Ok(s) => s,
                Err(e) => {
                    joints.destroy(device, allocator);
                    return Err(e);
                }
            };
            point_set_at(device, set, &joints);
            self.palettes.push(Palette {
                joints,
                set,
                world_vertices: None,
                written: None,
                wanted: (1, None),
            });
        }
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
        self.palettes.len()
    }

    /// The most joints one frame's joint palette may hold on this device:
    /// `maxStorageBufferRange / 64`.
    pub fn max_joints(&self) -> u64 {
        self.max_storage_buffer_range / JOINT_BYTES
    }

    /// (vertices, triangles, joints) of the uploaded mesh; zeros before `upload_mesh`.
    pub fn mesh_size(&self) -> (usize, usize, usize) {
        match &self.mesh {
            Some(m) => (
                (m.gpu.vertices.size() / VERTEX_BYTES) as usize,
                m.gpu.index_count as usize / 3,
                m.joint_count,
            ),
            None => (0, 0, 0),
        }
    }

    /// Keeps `buffer`, which frames in flight may still read, until every slot was written
    /// again (see [`Retired`]): a one-time change never waits for the device.
    fn retire(&mut self, buffer: Buffer) {
        let slots = self.palettes.len();
        let slots_left = if slots >= 64 {
            u64::MAX
        } else {
            (1u64 << slots) - 1
        };
        self.garbage.push(Retired { buffer, slots_left });
    }

    fn retire_uploaded(&mut self, uploaded: Uploaded) {
        self.retire(uploaded.indices);
        self.retire(uploaded.vertices);
    }

    fn retire_mesh(&mut self, mesh: Mesh) {
        if let Some(b) = mesh.blend {
            self.retire(b.vertices);
        }
        self.retire_uploaded(mesh.gpu);
    }

    /// The host waited slot `slot`'s fence and is about to write it: what was retired before
    /// every slot came round again is freed now, and the slot's palette (and CPU-skinned
    /// vertex buffer) is remade if the uploaded mesh needs another size. Nothing the GPU may
    /// still read is touched: the slot's own last frame is done, and retired buffers go only
    /// once every slot's last frame since they were retired is.
    fn begin_slot(&mut self, allocator: &mut Allocator, slot: usize) -> Result<()> {
        let slots = self.palettes.len();
        if slot >= slots {
            return Err(Error::Usage(format!(
                "frame slot {slot}, but the pass has {slots} slots"
            )));
        }
        let bit = 1u64 << slot;
        let mut kept = Vec::with_capacity(self.garbage.len());
        for mut r in std::mem::take(&mut self.garbage) {
            r.slots_left &= !bit;
            if r.slots_left == 0 {
                r.buffer.destroy(&self.device, allocator);
            } else {
                kept.push(r);
            }
        }
        self.garbage = kept;
        self.resize_palette(allocator, slot)
    }

    /// Uploads the mesh once: `vertices` in their joints' spaces (world space for
    /// `Skinning::Static`), `indices` three per counter-clockwise triangle, `joint_count` the
    /// skeleton's size (each slot's palette is resized when the slot is next written). Refuses more joints than
    /// the device allows, joint or vertex indices out of range. A one-time step that may come
    /// while frames are in flight: the buffers it replaces are retired (see the module docs).
    pub fn upload_mesh(
        &mut self,
        allocator: &mut Allocator,
        vertices: &[SkinVertex],
        indices: &[u32],
        joint_count: usize,
    ) -> Result<()> {
        let max_joints = self.max_joints();
        if joint_count as u64 > max_joints {
            return Err(Error::TooManyJoints {
                joints: joint_count,
                bytes: joint_count as u64 * JOINT_BYTES,
                max_joints,
                max_bytes: self.max_storage_buffer_range,
                device: self.device_name.clone(),
            });
        }
        if indices.len() % 3 != 0 {
            return Err(Error::InvalidMesh(format!(
                "{} indices is not a whole number of triangles",
                indices.len()
            )));
        }
        if let Some((i, &v)) = indices
            .iter()
            .enumerate()
            .find(|(_, &v)| v as usize >= vertices.len())
        {
            return Err(Error::InvalidMesh(format!(
                "index {i} is {v}, but there are {} vertices",
                vertices.len()
            )));
        }
        if !self.skinning.is_static() {
            if let Some((i, v)) = vertices
                .iter()
                .enumerate()
                .find(|(_, v)| v.joint as usize >= joint_count)
            {
                // POI: an out-of-range joint would read past the joint palette on the GPU.
                return Err(Error::InvalidMesh(format!(
                    "vertex {i} is bound to joint {}, but the skeleton has {joint_count} joints",
                    v.joint
                )));
            }
        }
        if indices.len() > u32::MAX as usize {
            return Err(Error::InvalidMesh("more than 2³² indices".into()));
        }

        // POI: the joint-space vertices go to device-local memory once; frames never touch them.
        let gpu = self.upload_pair(allocator, "mesh", vertices, indices)?;
        // The old mesh may still be read by frames in flight: retired, not destroyed.
        if let Some(old) = self.mesh.take() {
            self.retire_mesh(old);
        }
        // A new mesh drops the old one's blended vertices: back to rigid until upload_blend.
        self.blend = BlendMode::Rigid;
        if let Some(old) = self.blend_bones.take() {
            self.retire_uploaded(old);
        }
        // An overlay made for another skeleton would read past the new palette: it goes.
        if self
            .bone_lines
            .iter()
            .any(|v| v.joint as usize >= joint_count)
        {
            self.drop_bones();
        }
        // Every palette is stale, and is remade to the new size when its slot is next written.
        let cpu_vertices = (self.skinning == Skinning::Cpu).then_some(vertices.len());
        for p in &mut self.palettes {
            p.written = None;
            p.wanted = (joint_count, cpu_vertices);
        }
        self.mesh = Some(Mesh {
            gpu,
            joint_count,
            cpu_vertices: if self.skinning == Skinning::Cpu {
                vertices.to_vec()
            } else {
                Vec::new()
            },
            cpu_indices: indices.to_vec(),
            blend: None,
        });
        Ok(())
    }

    /// Uploads, once, the uploaded mesh's vertices for the blended modes: `vertices` in bind
    /// space with up to four weighted joints each (one per vertex of [`SkinPass::upload_mesh`],
    /// in the same order; the triangles are shared), and `joint_from_bind`, the inverse of every
    /// joint's bind-pose matrix (in the frame `write_palette`'s matrices are in). Makes the
    /// blended modes' pipelines on first use. A one-time step; what it replaces is retired. Refuses a
    /// joint index past the skeleton, a vertex count other than the mesh's, and weights that do
    /// not sum to 1 (`unorm16` codes summing to 65535).
    pub fn upload_blend(
        &mut self,
        allocator: &mut Allocator,
        vertices: &[BlendVertex],
        joint_from_bind: &[Mat4],
    ) -> Result<()> {
        let mesh = self
            .mesh
            .as_ref()
            .ok_or_else(|| Error::Usage("upload_blend before upload_mesh".into()))?;
        let (count, joint_count) = (
            (mesh.gpu.vertices.size() / VERTEX_BYTES) as usize,
            mesh.joint_count,
        );
        if vertices.len() != count {
            return Err(Error::InvalidMesh(format!(
                "{} blended vertices for a mesh of {count} vertices",
                vertices.len()
            )));
        }
        if joint_from_bind.len() != joint_count {
            return Err(Error::InvalidMesh(format!(
                "{} inverse bind matrices for a mesh bound to {joint_count} joints",
                joint_from_bind.len()
            )));
        }
        for (i, v) in vertices.iter().enumerate() {
            if let Some(&j) = v.joints.iter().find(|&&j| j as usize >= joint_count) {
                // POI: as in the rigid path, an out-of-range joint would read past the palette.
                return Err(Error::InvalidMesh(format!(
                    "vertex {i} is bound to joint {j}, but the skeleton has {joint_count} joints"
                )));
            }
            let sum: u32 = v.weights.iter().map(|&w| w as u32).sum();
            if sum != blend::UNORM16_ONE as u32 {
                return Err(Error::InvalidMesh(format!(
                    "vertex {i}'s weights sum to {sum}/65535, not 1"
                )));
            }
            // blend.vert's dual quaternion blend leans on the first weight being the largest
            // (so at least 1/4, and the blend's length never 0): strongest first.
            if v.weights[1..].iter().any(|&w| w > v.weights[0]) {
                return Err(Error::InvalidMesh(format!(
                    "vertex {i}'s weights {:?} are not strongest first",
                    v.weights
                )));
            }
        }
        self.pipelines
            .ensure_blend(&self.device, BlendMode::Linear)?;
        self.pipelines
            .ensure_blend(&self.device, BlendMode::DualQuat)?;
        if let Some(old) = self.mesh.as_mut().and_then(|m| m.blend.take()) {
            self.retire(old.vertices);
        }
        // Until the new ones are up, the pass is rigid, and every palette is stale: new
        // inverse bind matrices change what a blended palette means.
        self.blend = BlendMode::Rigid;
        if let Some(old) = self.blend_bones.take() {
            self.retire_uploaded(old);
        }
        for p in &mut self.palettes {
            p.written = None;
        }
        // POI: the blended vertices (bind space, four joints and weights) go up once, like the
        // joint-space ones; per frame only the palette changes, in every mode.
        let buffer = buffer::upload(
            &self.device,
            allocator,
            self.queue,
            self.upload_pool,
            "blended mesh vertices",
            vertices,
            vk::BufferUsageFlags::VERTEX_BUFFER,
            (
                vk::PipelineStageFlags2::VERTEX_ATTRIBUTE_INPUT,
                vk::AccessFlags2::VERTEX_ATTRIBUTE_READ,
            ),
        )?;
        let skinning = self.skinning;
        if let Some(mesh) = self.mesh.as_mut() {
            mesh.blend = Some(BlendMesh {
                vertices: buffer,
                joint_from_bind: joint_from_bind.to_vec(),
                cpu_vertices: if skinning == Skinning::Cpu {
                    vertices.to_vec()
                } else {
                    Vec::new()
                },
            });
        }
        self.upload_blend_bones(allocator)
    }

    /// Chooses how the mesh is skinned from the next `write_palette` on. The blended modes
    /// need [`SkinPass::upload_blend`] first. Cheap: the pipelines and vertices are made already.
    pub fn set_blend(&mut self, mode: BlendMode) -> Result<()> {
        let has_blend = self.mesh.as_ref().is_some_and(|m| m.blend.is_some());
        if mode != BlendMode::Rigid && !has_blend {
            return Err(Error::Usage(format!(
                "blend mode {}: the mesh has no blended vertices (upload_blend first)",
                mode.name()
            )));
        }
        if mode != BlendMode::Rigid && self.skinning.is_static() {
            return Err(Error::Usage(
                "a Skinning::Static mesh is drawn as uploaded; it has no blend mode".into(),
            ));
        }
        self.blend = mode;
        Ok(())
    }

    /// The blend mode in use.
    pub fn blend(&self) -> BlendMode {
        self.blend
    }

    /// Bytes one frame's palette takes in `mode` for the uploaded mesh: joints × 64 (a matrix
    /// each, rigid and linear) or joints × 32 (a dual quaternion each).
    pub fn palette_bytes(&self, mode: BlendMode) -> u64 {
        let joints = self.mesh.as_ref().map_or(0, |m| m.joint_count) as u64;
        joints
            * match mode {
                BlendMode::DualQuat => DUALQUAT_BYTES,
                _ => JOINT_BYTES,
            }
    }

    /// Remakes slot `slot`'s joint palette and, for CPU skinning, its world-space vertex buffer
    /// when they do not have the size the uploaded mesh needs (`Palette::wanted`). The host
    /// has waited the slot's fence ([`SkinPass::begin_slot`]): its buffers and set are free.
    fn resize_palette(&mut self, allocator: &mut Allocator, slot: usize) -> Result<()> {
        let device = &self.device;
        let palette = &mut self.palettes[slot];
        let (joint_count, cpu_vertices) = palette.wanted;
        let joint_bytes = (joint_count as u64 * JOINT_BYTES).max(JOINT_BYTES);
        if palette.joints.size() != joint_bytes {
            // A fresh buffer holds no palette: drawing it before write_palette is refused.
            palette.written = None;
            let joints = Buffer::new(
                device,
                allocator,
                &format!("frame {slot} joints"),
                joint_bytes,
                vk::BufferUsageFlags::STORAGE_BUFFER,
                MemoryLocation::CpuToGpu,
            )?;
            std::mem::replace(&mut palette.joints, joints).destroy(device, allocator);
            // The set is not in use: the slot's last frame is done.
            point_set_at(device, palette.set, &palette.joints);
        }
        let vertex_bytes = cpu_vertices.map(|n| (n as u64 * VERTEX_BYTES).max(VERTEX_BYTES));
        if palette.world_vertices.as_ref().map(|b| b.size()) != vertex_bytes {
            palette.written = None;
            if let Some(old) = palette.world_vertices.take() {
                old.destroy(device, allocator);
            }
            if let Some(bytes) = vertex_bytes {
                // Rewritten by the CPU every frame: CpuToGpu, like the joints.
                palette.world_vertices = Some(Buffer::new(
                    device,
                    allocator,
                    &format!("frame {slot} CPU-skinned vertices"),
                    bytes,
                    vk::BufferUsageFlags::VERTEX_BUFFER,
                    MemoryLocation::CpuToGpu,
                )?);
            }
        }
        Ok(())
    }

    fn upload_pair<V: super::Plain>(
        &mut self,
        allocator: &mut Allocator,
        name: &str,
        vertices: &[V],
        indices: &[u32],
    ) -> Result<Uploaded> {
        let device = &self.device;
        let vertex_use = (
            vk::PipelineStageFlags2::VERTEX_ATTRIBUTE_INPUT,
            vk::AccessFlags2::VERTEX_ATTRIBUTE_READ,
        );
        let index_use = (
            vk::PipelineStageFlags2::INDEX_INPUT,
            vk::AccessFlags2::INDEX_READ,
        );
        let v = buffer::upload(
            device,
            allocator,
            self.queue,
            self.upload_pool,
            &format!("{name} vertices"),
            vertices,
            vk::BufferUsageFlags::VERTEX_BUFFER,
            vertex_use,
        )?;
        let i = buffer::upload(
            device,
            allocator,
            self.queue,
            self.upload_pool,
            &format!("{name} indices"),
            indices,
            vk::BufferUsageFlags::INDEX_BUFFER,
            index_use,
        );
        // POI: two-sided unless closed: culling back faces only hides what the depth test would
        // hide anyway when every edge has a neighbour wound the other way.
        let closed = closed_and_consistent(indices);
        match i {
            Ok(i) => Ok(Uploaded {
                vertices: v,
                indices: i,
                index_count: indices.len() as u32,
                closed,
            }),
            Err(e) => {
                v.destroy(device, allocator);
                Err(e)
            }
        }
    }

    /// Sets (or, with `None`, removes) the ground plane drawn under the figure. A one-time
    /// upload; the old plane is retired.
    pub fn set_ground(&mut self, allocator: &mut Allocator, ground: Option<&Ground>) -> Result<()> {
        if self.ground.as_ref().map(|g| &g.1) == ground {
            return Ok(());
        }
        if let Some((old, _)) = self.ground.take() {
            self.retire_uploaded(old);
        }
        let Some(ground) = ground else { return Ok(()) };
        let vertices = ground.corners().map(|p| SkinVertex {
            position: p.to_array(),
            joint: GROUND_JOINT,
        });
        let quad = self.upload_pair(allocator, "ground", &vertices, &[0, 1, 2, 0, 2, 3])?;
        self.ground = Some((quad, *ground));
        Ok(())
    }

    /// Uploads (or, with `None`, removes) the bones overlay: a line list, two points per bone,
    /// each a [`SkinVertex`] in its joint's space, skinned by the same joint palette as the mesh
    /// (`Skinning::Gpu` only). A one-time upload; the old plane is retired. Shown with
    /// [`SkinPass::show_bones`].
    pub fn set_bones(
        &mut self,
        allocator: &mut Allocator,
        lines: Option<&[SkinVertex]>,
    ) -> Result<()> {
        // Checked before anything is replaced, so a refusal keeps the old overlay.
        let lines = lines.filter(|l| l.len() >= 2);
        if let (Some(lines), Some(mesh)) = (lines, &self.mesh) {
            if let Some(v) = lines.iter().find(|v| v.joint as usize >= mesh.joint_count) {
                return Err(Error::InvalidMesh(format!(
                    "a bone end is bound to joint {}, but the skeleton has {} joints",
                    v.joint, mesh.joint_count
                )));
            }
        }
        self.drop_bones();
        let Some(lines) = lines else {
            return Ok(());
        };
        let count = lines.len() / 2 * 2;
        let indices: Vec<u32> = (0..count as u32).collect();
        self.bones = Some(self.upload_pair(allocator, "bones", &lines[..count], &indices)?);
        self.bone_lines = lines[..count].to_vec();
        let blended = self.upload_blend_bones(allocator);
        if blended.is_err() {
            self.drop_bones();
        }
        blended
    }

    /// Removes the bones overlay, both forms (retired: frames in flight may draw it).
    fn drop_bones(&mut self) {
        for old in [self.bones.take(), self.blend_bones.take()]
            .into_iter()
            .flatten()
        {
            self.retire_uploaded(old);
        }
        self.bone_lines.clear();
    }

    /// The bones overlay for the blended modes, whose palette takes bind-space points: each line
    /// end moved out of its joint's space by the joint's bind matrix (the inverse of
    /// `joint_from_bind`), with its one joint at weight 1, so that linear and dual quaternion
    /// skinning carry it exactly as the rigid palette carries the joint-space end.
    fn upload_blend_bones(&mut self, allocator: &mut Allocator) -> Result<()> {
        if let Some(old) = self.blend_bones.take() {
            self.retire_uploaded(old);
        }
        let Some(blend) = self.mesh.as_ref().and_then(|m| m.blend.as_ref()) else {
            return Ok(());
        };
        if self.bone_lines.is_empty() {
            return Ok(());
        }
        let bind_from_joint: Vec<Mat4> =
            blend.joint_from_bind.iter().map(|m| m.inverse()).collect();
        let mut lines = Vec::with_capacity(self.bone_lines.len());
        for v in &self.bone_lines {
            let Some(m) = bind_from_joint.get(v.joint as usize) else {
                return Err(Error::InvalidMesh(format!(
                    "a bone end is bound to joint {}, but the skeleton has {} joints",
                    v.joint,
                    bind_from_joint.len()
                )));
            };
            let bind = m.transform_point3(Vec3::from(v.position));
            let one = crate::mesh::bind::VertexWeights::rigid(v.joint);
            lines.push(BlendVertex::new(bind, &one).map_err(Error::InvalidMesh)?);
        }
        let indices: Vec<u32> = (0..lines.len() as u32).collect();
        self.blend_bones = Some(self.upload_pair(allocator, "blended bones", &lines, &indices)?);
        Ok(())
    }

    /// Per frame, before recording slot `slot`: writes this frame's joint palette (GPU
    /// skinning) or its CPU-skinned vertices (CPU skinning); returns the bytes written.
    /// `joints` are world_from_joint matrices, one per joint of `upload_mesh` (ignored for
    /// `Skinning::Static`), whatever the [`BlendMode`]: the blended modes' palettes are made
    /// from them here.
    ///
    /// The GPU must be done with slot `slot`'s last submission (the host waited that frame's
    /// fence): this is also where the pass frees what one-time changes retired and remakes the
    /// slot's buffers for a new mesh, so `allocator` is the pass's.
    pub fn write_palette(
        &mut self,
        allocator: &mut Allocator,
        slot: usize,
        joints: &[Mat4],
    ) -> Result<u64> {
        match self.skinning {
            Skinning::Gpu => self.write_joints(allocator, slot, joints),
            Skinning::Cpu => {
                self.begin_slot(allocator, slot)?;
                self.write_cpu_skinned(slot, joints)
            }
            Skinning::Static => {
                self.begin_slot(allocator, slot)?;
                let slots = self.palettes.len();
                let palette = self.palettes.get_mut(slot).ok_or_else(|| {
                    Error::Usage(format!("frame slot {slot}, but the pass has {slots} slots"))
                })?;
                palette.written = Some(self.blend);
                Ok(0)
            }
        }
    }

    /// The palette for the blend mode into slot `slot`, whatever the [`Skinning`] (the capture
    /// always skins on the GPU). `joints`: world_from_joint, one per joint. The slot is free
    /// (see [`SkinPass::write_palette`]).
    pub(crate) fn write_joints(
        &mut self,
        allocator: &mut Allocator,
        slot: usize,
        joints: &[Mat4],
    ) -> Result<u64> {
        mesh_for(&self.mesh, joints)?;
        self.begin_slot(allocator, slot)?;
        let mesh = mesh_for(&self.mesh, joints)?;
        let mode = self.blend;
        let blend = mesh.blend.as_ref();
        let palette = {
            let slots = self.palettes.len();
            self.palettes.get_mut(slot).ok_or_else(|| {
                Error::Usage(format!("frame slot {slot}, but the pass has {slots} slots"))
            })?
        };
        let bytes = match (mode, blend) {
            // POI: the whole per-frame upload of GPU skinning: 64 bytes per joint.
            (BlendMode::Rigid, _) => palette.joints.write(joints)?,
            (BlendMode::Linear, Some(b)) => {
                blend::linear_palette_into(joints, &b.joint_from_bind, &mut self.linear_scratch);
                palette.joints.write(&self.linear_scratch)?
            }
            // POI: the dual quaternion palette is half the bytes: 32 per joint.
            (BlendMode::DualQuat, Some(b)) => {
                blend::linear_palette_into(joints, &b.joint_from_bind, &mut self.linear_scratch);
                dualquat::dualquat_palette_into(&self.linear_scratch, &mut self.dualquat_scratch);
                palette.joints.write(&self.dualquat_scratch)?
            }
            (_, None) => {
                return Err(Error::Usage(
                    "a blended mode without blended vertices (upload_blend)".into(),
                ))
            }
        };
        palette.written = Some(mode);
        Ok(bytes)
    }

    /// CPU skinning, as in the original article (and, for the blended modes, their CPU
    /// references): every vertex skinned here and all of them written; the (strongest) joint
    /// index rides along for `--color joints`.
    fn write_cpu_skinned(&mut self, slot: usize, joints: &[Mat4]) -> Result<u64> {
        let mesh = mesh_for(&self.mesh, joints)?;
        self.world_scratch.clear();
        match (self.blend, mesh.blend.as_ref()) {
            (BlendMode::Rigid, _) => {
                self.world_scratch
                    .extend(mesh.cpu_vertices.iter().map(|v| SkinVertex {
                        position: crate::mesh::cpu_skin::skin_vertex(v, joints).to_array(),
                        joint: v.joint,
                    }));
            }
            (mode, Some(b)) => {
                blend::linear_palette_into(joints, &b.joint_from_bind, &mut self.linear_scratch);
                if mode == BlendMode::DualQuat {
                    dualquat::dualquat_palette_into(
                        &self.linear_scratch,
                        &mut self.dualquat_scratch,
                    );
                    dualquat::skin_dualquat_into(
                        &b.cpu_vertices,
                        &self.dualquat_scratch,
                        &mut self.blend_positions,
                    );
                } else {
                    blend::skin_linear_into(
                        &b.cpu_vertices,
                        &self.linear_scratch,
                        &mut self.blend_positions,
                    );
                }
                self.world_scratch
                    .extend(
                        self.blend_positions
                            .iter()
                            .zip(&b.cpu_vertices)
                            .map(|(p, v)| SkinVertex {
                                position: p.to_array(),
                                joint: v.joints[0] as u32,
                            }),
                    );
            }
            (_, None) => {
                return Err(Error::Usage(
                    "a blended mode without blended vertices (upload_blend)".into(),
                ))
            }
        }
        let mode = self.blend;
        let slots = self.palettes.len();
        let palette = self.palettes.get_mut(slot).ok_or_else(|| {
            Error::Usage(format!("frame slot {slot}, but the pass has {slots} slots"))
        })?;
        let bytes = match &mut palette.world_vertices {
            Some(b) => b.write(&self.world_scratch)?,
            None => return Err(Error::Usage("CPU skinning without its buffer".into())),
        };
        palette.written = Some(mode);
        Ok(bytes)
    }

    fn push_constants(&self, view: &View, lights: &Lighting) -> PushConstants {
        let cell = self.ground.as_ref().map_or(1.0, |g| g.1.cell);
        view_push(view, lights, self.color, cell)
    }

    /// The descriptor set layouts of the pass's pipelines: set 0, the joint palette (one
    /// storage buffer at binding 0, vertex stage), and set 1, the derivative path's capture
    /// buffer (the same shape). For a host that binds its own sets around the pass's draws or
    /// makes pipelines compatible with its layout.
    pub fn descriptor_set_layouts(&self) -> [vk::DescriptorSetLayout; 2] {
        [self.pipelines.joints_layout, self.pipelines.capture_layout]
    }

    /// The pipeline layout of every pipeline the pass binds: the two sets of
    /// [`SkinPass::descriptor_set_layouts`] and [`SkinPass::push_constant_range`].
    pub fn pipeline_layout(&self) -> vk::PipelineLayout {
        self.pipelines.layout
    }

    /// The push-constant range of [`SkinPass::pipeline_layout`]: 128 bytes
    /// (`shaders/common.glsl`'s `Push`), vertex and fragment stages. [`SkinPass::record`]
    /// overwrites it: push yours again after it.
    pub fn push_constant_range(&self) -> vk::PushConstantRange {
        vk::PushConstantRange::default()
            .stage_flags(vk::ShaderStageFlags::VERTEX | vk::ShaderStageFlags::FRAGMENT)
            .size(std::mem::size_of::<PushConstants>() as u32)
    }

    /// The depth convention the pass was made for.
    pub fn depth_convention(&self) -> DepthConvention {
        self.depth
    }

    /// The ground plane's checker cell (1 without a ground).
    pub fn ground_cell(&self) -> f32 {
        self.ground.as_ref().map_or(1.0, |g| g.1.cell)
    }

    /// [`SkinPass::record_view`] with vkskin's [`Camera`]: its view in the pass's depth
    /// convention, and its lights.
    pub fn record(&self, cmd: vk::CommandBuffer, slot: usize, camera: &Camera) -> Result<u32> {
        self.record_view(cmd, slot, &camera.view_for(self.depth), &camera.lighting())
    }

    /// Records the frame's draws into `cmd`, which is recording inside the caller's
    /// `vkCmdBeginRendering` (with viewport and scissor set), reading slot `slot`'s palette:
    /// the figure, the ground plane, then the bones overlay, seen through `view` (the host's
    /// view-projection, in the depth convention the pass was made for) and lit by `lights`.
    /// Returns the number of draw calls.
    pub fn record_view(
        &self,
        cmd: vk::CommandBuffer,
        slot: usize,
        view: &View,
        lights: &Lighting,
    ) -> Result<u32> {
        let mesh = self
            .mesh
            .as_ref()
            .ok_or_else(|| Error::Usage("record before upload_mesh".into()))?;
        let palette = self.palettes.get(slot).ok_or_else(|| {
            Error::Usage(format!(
                "frame slot {slot}, but the pass has {} slots",
                self.palettes.len()
            ))
        })?;
        if palette.written != Some(self.blend) {
            return Err(Error::Usage(format!(
                "frame slot {slot}'s palette was written for {}, but the pass draws {}: call \
                 write_palette after set_blend",
                palette.written.map_or("nothing", |m| m.name()),
                self.blend.name()
            )));
        }
        // The figure decides for the ground too, so that a closed figure draws exactly as
        // before two-sided drawing existed (the ground is seen from above either way).
        let p = &self.pipelines;
        let (skinned, world) = if mesh.gpu.closed {
            (p.skinned, p.static_world)
        } else {
            (p.skinned_two_sided, p.static_world_two_sided)
        };
        // The blended modes: blend.vert over the blended vertices, and its bones overlay.
        let blended = self.blended_parts(mesh)?;
        let mut draws = Vec::with_capacity(3);
        draws.push(match (self.skinning, blended) {
            (Skinning::Gpu, Some((pipelines, vertices))) => Draw {
                pipeline: if mesh.gpu.closed {
                    pipelines.skinned
                } else {
                    pipelines.skinned_two_sided
                },
                sets: [Some(palette.set), None],
                vertex_buffer: vertices,
                index_buffer: mesh.gpu.indices.buffer(),
                index_count: mesh.gpu.index_count,
            },
            (Skinning::Gpu, None) => Draw {
                pipeline: skinned,
                sets: [Some(palette.set), None],
                vertex_buffer: mesh.gpu.vertices.buffer(),
                index_buffer: mesh.gpu.indices.buffer(),
                index_count: mesh.gpu.index_count,
            },
            // CPU skinning (and the benchmark's static path): world-space vertices.
            _ => Draw {
                pipeline: world,
                sets: [None, None],
                vertex_buffer: match (&palette.world_vertices, self.skinning) {
                    (Some(b), Skinning::Cpu) => b.buffer(),
                    _ => mesh.gpu.vertices.buffer(),
                },
                index_buffer: mesh.gpu.indices.buffer(),
                index_count: mesh.gpu.index_count,
            },
        });
        if let Some((g, _)) = &self.ground {
            draws.push(Draw {
                pipeline: world,
                sets: [None, None],
                vertex_buffer: g.vertices.buffer(),
                index_buffer: g.indices.buffer(),
                index_count: g.index_count,
            });
        }
        // Last, with no depth test: the overlay is seen through the figure.
        let bones = match blended {
            Some((pipelines, _)) => self.blend_bones.as_ref().map(|b| (pipelines.bones, b)),
            None => self.bones.as_ref().map(|b| (self.pipelines.bones, b)),
        };
        if let (Some((pipeline, b)), true, Skinning::Gpu) = (bones, self.show_bones, self.skinning)
        {
            draws.push(Draw {
                pipeline,
                sets: [Some(palette.set), None],
                vertex_buffer: b.vertices.buffer(),
                index_buffer: b.indices.buffer(),
                index_count: b.index_count,
            });
        }
        let layout = self.pipelines.layout;
        push_constants(
            &self.device,
            cmd,
            layout,
            &self.push_constants(view, lights),
        );
        for d in &draws {
            d.bind(&self.device, cmd, layout);
            d.draw(&self.device, cmd);
        }
        Ok(draws.len() as u32)
    }

    /// Records only the ground plane (if one is set), inside the caller's rendering scope: for
    /// a harness that draws its figures another way (the crowd). Returns the draw calls.
    pub fn record_ground(&self, cmd: vk::CommandBuffer, camera: &Camera) -> Result<u32> {
        let Some((g, _)) = &self.ground else {
            return Ok(0);
        };
        let layout = self.pipelines.layout;
        let push = self.push_constants(&camera.view_for(self.depth), &camera.lighting());
        push_constants(&self.device, cmd, layout, &push);
        let draw = Draw {
            pipeline: self.pipelines.static_world,
            sets: [None, None],
            vertex_buffer: g.vertices.buffer(),
            index_buffer: g.indices.buffer(),
            index_count: g.index_count,
        };
        draw.bind(&self.device, cmd, layout);
        draw.draw(&self.device, cmd);
        Ok(1)
    }

    /// For a blended mode: its pipelines and the blended vertex buffer; `None` for rigid.
    fn blended_parts(&self, mesh: &Mesh) -> Result<Option<(SkinnedPipelines, vk::Buffer)>> {
        let pipelines = match self.blend {
            BlendMode::Rigid => return Ok(None),
            BlendMode::Linear => self.pipelines.linear,
            BlendMode::DualQuat => self.pipelines.dualquat,
        };
        match (pipelines, mesh.blend.as_ref()) {
            (Some(p), Some(b)) => Ok(Some((p, b.vertices.buffer()))),
            _ => Err(Error::Usage(format!(
                "blend mode {} without blended vertices (upload_blend first)",
                self.blend.name()
            ))),
        }
    }

    /// The capture buffer [`SkinPass::record_capture`] needs for the uploaded mesh, or why the
    /// device cannot capture.
    pub(crate) fn capture_spec(&self) -> Result<CaptureSpec> {
        if self.pipelines.capture.is_none() {
            return Err(match self.normals {
                NormalMode::Geometry => Error::MissingFeature {
                    device: self.device_name.clone(),
                    feature: "transformFeedback (VK_EXT_transform_feedback)",
                    advice:
                        "capture on the derivative-normal path instead (NormalMode::Derivatives)",
                },
                NormalMode::Derivatives => Error::MissingFeature {
                    device: self.device_name.clone(),
                    feature: "vertexPipelineStoresAndAtomics",
                    advice: "compare with the CPU reference (mesh::cpu_skin) instead",
                },
            });
        }
        let mesh = self
            .mesh
            .as_ref()
            .ok_or_else(|| Error::Usage("capture before upload_mesh".into()))?;
        if self.skinning.is_static() {
            return Err(Error::Usage(
                "capture skins on the GPU; a Skinning::Static mesh has no joint-space vertices"
                    .into(),
            ));
        }
        let triangles = mesh.gpu.index_count as u64 / 3;
        let vertex_count = mesh.gpu.vertices.size() / VERTEX_BYTES;
        let (size, usage, written, limit) = match self.normals {
            NormalMode::Geometry => (
                triangles * 3 * XFB_STRIDE,
                vk::BufferUsageFlags::TRANSFORM_FEEDBACK_BUFFER_EXT,
                (
                    vk::PipelineStageFlags2::TRANSFORM_FEEDBACK_EXT,
                    vk::AccessFlags2::TRANSFORM_FEEDBACK_WRITE_EXT,
                ),
                self.max_xfb_buffer_size,
            ),
            NormalMode::Derivatives => (
                vertex_count * CAPTURED_VERTEX_BYTES,
                vk::BufferUsageFlags::STORAGE_BUFFER,
                (
                    vk::PipelineStageFlags2::VERTEX_SHADER,
                    vk::AccessFlags2::SHADER_STORAGE_WRITE,
                ),
                self.max_storage_buffer_range,
            ),
        };
        if size > limit {
            return Err(Error::Usage(format!(
                "capturing {triangles} triangles needs a {size}-byte buffer, but `{}` allows \
                 {limit}; capture a smaller mesh",
                self.device_name
            )));
        }
        Ok(CaptureSpec {
            size,
            usage,
            written,
        })
    }

    /// Records the capture draw of slot `slot`'s palette into `out` (sized by
    /// [`SkinPass::capture_spec`]), inside a rendering scope: the skinning pipeline with
    /// rasterization off, recording the geometry stage's output by transform feedback, or, on
    /// the derivative path, the vertex stage's world positions (skin.vert's or blend.vert's) by storage writes. The command
    /// buffer must have completed before the next capture (the capture set is rewritten).
    pub(crate) fn record_capture(
        &self,
        cmd: vk::CommandBuffer,
        slot: usize,
        out: &Buffer,
    ) -> Result<()> {
        let device = &self.device;
        let (Some(mesh), Some(palette)) = (self.mesh.as_ref(), self.palettes.get(slot)) else {
            return Err(Error::Usage("capture without a mesh".into()));
        };
        let (pipeline, vertex_buffer) = match self.blended_parts(mesh)? {
            Some((p, vertices)) => (p.capture, vertices),
            None => (self.pipelines.capture, mesh.gpu.vertices.buffer()),
        };
        let Some(pipeline) = pipeline else {
            return Err(Error::Usage("capture without a capture pipeline".into()));
        };
        if palette.written != Some(self.blend) {
            return Err(Error::Usage(
                "capture of a palette written for another blend mode".into(),
            ));
        }
        let geometry = self.normals == NormalMode::Geometry;
        if !geometry {
            let info = [vk::DescriptorBufferInfo::default()
                .buffer(out.buffer())
                .range(vk::WHOLE_SIZE)];
            let write = [vk::WriteDescriptorSet::default()
                .dst_set(self.capture_set)
                .dst_binding(0)
                .descriptor_type(vk::DescriptorType::STORAGE_BUFFER)
                .buffer_info(&info)];
            // SAFETY: the capture set is only used by captures, which wait for completion.
            unsafe { device.update_descriptor_sets(&write, &[]) };
        }
        // The camera does not matter: nothing is rasterized, and capture happens before clipping.
        let camera = Camera::frame_box(Vec3::NEG_ONE, Vec3::ONE, Vec3::Y, 1.0);
        let push = PushConstants {
            clip_from_world: Mat4::IDENTITY.to_cols_array(),
            ..self.push_constants(&camera.view_for(self.depth), &camera.lighting())
        };
        let draw = Draw {
            pipeline,
            sets: [Some(palette.set), (!geometry).then_some(self.capture_set)],
            vertex_buffer,
            index_buffer: mesh.gpu.indices.buffer(),
            index_count: mesh.gpu.index_count,
        };
        let layout = self.pipelines.layout;
        push_constants(device, cmd, layout, &push);
        // The pipeline must be bound before transform feedback begins.
        draw.bind(device, cmd, layout);
        match (&self.transform_feedback, geometry) {
            (Some(xfb), true) => {
                let fp = xfb.fp();
                let (buffer, size) = (out.buffer(), out.size());
                // SAFETY: cmd is recording inside rendering; `out` outlives the submission
                // (the caller waits); it has TRANSFORM_FEEDBACK_BUFFER usage and `size` bytes.
                unsafe {
                    (fp.cmd_bind_transform_feedback_buffers_ext)(cmd, 0, 1, &buffer, &0u64, &size);
                    (fp.cmd_begin_transform_feedback_ext)(
                        cmd,
                        0,
                        0,
                        std::ptr::null(),
                        std::ptr::null(),
                    );
                }
                draw.draw(device, cmd);
                // SAFETY: matches the begin above.
                unsafe {
                    (fp.cmd_end_transform_feedback_ext)(
                        cmd,
                        0,
                        0,
                        std::ptr::null(),
                        std::ptr::null(),
                    );
                }
            }
            _ => draw.draw(device, cmd),
        }
        Ok(())
    }

    /// The mesh's indices as uploaded (to unpack a capture into corners).
    pub(crate) fn indices(&self) -> &[u32] {
        self.mesh.as_ref().map_or(&[], |m| &m.cpu_indices)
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
            palettes,
            mesh,
            ground,
            bones,
            blend_bones,
            garbage,
            guard,
            ..
        } = self;
        guard.defuse();
        for r in garbage {
            r.buffer.destroy(&device, allocator);
        }
        for b in [blend_bones, bones].into_iter().flatten() {
            b.destroy(&device, allocator);
        }
        if let Some((g, _)) = ground {
            g.destroy(&device, allocator);
        }
        if let Some(m) = mesh {
            m.destroy(&device, allocator);
        }
        for p in palettes.into_iter().rev() {
            if let Some(b) = p.world_vertices {
                b.destroy(&device, allocator);
            }
            p.joints.destroy(&device, allocator);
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

/// The uploaded mesh, if `joints` has one matrix per joint of it. (A function of the field, not
/// of the pass, so that the pass's other fields stay free to borrow.)
fn mesh_for<'a>(mesh: &'a Option<Mesh>, joints: &[Mat4]) -> Result<&'a Mesh> {
    let mesh = mesh
        .as_ref()
        .ok_or_else(|| Error::Usage("a frame before upload_mesh".into()))?;
    if joints.len() != mesh.joint_count {
        return Err(Error::Usage(format!(
            "{} joint matrices for a mesh bound to {} joints",
            joints.len(),
            mesh.joint_count
        )));
    }
    Ok(mesh)
}

pub(crate) fn allocate_set(
    device: &ash::Device,
    pool: vk::DescriptorPool,
    layout: vk::DescriptorSetLayout,
) -> Result<vk::DescriptorSet> {
    let layouts = [layout];
    let alloc = vk::DescriptorSetAllocateInfo::default()
        .descriptor_pool(pool)
        .set_layouts(&layouts);
    // SAFETY: the caller's pool was sized for every set it allocates.
    Ok(unsafe { device.allocate_descriptor_sets(&alloc) }.vk("vkAllocateDescriptorSets")?[0])
}

/// Points a palette's descriptor set at its joints buffer. The set must not be in use.
fn point_set_at(device: &ash::Device, set: vk::DescriptorSet, joints: &Buffer) {
    let info = [vk::DescriptorBufferInfo::default()
        .buffer(joints.buffer())
        .range(vk::WHOLE_SIZE)];
    let write = [vk::WriteDescriptorSet::default()
        .dst_set(set)
        .dst_binding(0)
        .descriptor_type(vk::DescriptorType::STORAGE_BUFFER)
        .buffer_info(&info)];
    // SAFETY: callers only rewrite a set the GPU is not reading (fresh, or its slot's last frame
    // is done).
    unsafe { device.update_descriptor_sets(&write, &[]) };
}
