//! The renderer: setup in creation order, the per-frame loop, the GPU capture, teardown.
//!
//! Owns, through its parts: the [`Context`], a `VkCommandPool`, a `VkDescriptorPool`, the
//! [`Target`], the [`Pipelines`], the [`Frame`]s in flight, the mesh's device-local vertex and
//! index buffers, the ground plane's, and the bones overlay's.
//!
//! One-time work (`new`, `upload_mesh`, `set_ground`, `set_bones`, `resize`) is kept apart from
//! per-frame work (`submit_frame`): per frame the GPU-skinning path writes only `joints × 64`
//! bytes. A window draws the same way: [`Renderer::submit_frame_to`] renders into the offscreen
//! target as always, then blits the picture onto a swapchain image (see `gpu::window`), so a
//! screenshot is the ordinary read-back of the very picture that was presented.

use std::sync::atomic::AtomicUsize;
use std::sync::Arc;

use ash::vk;
use glam::{Mat4, Vec3};
use gpu_allocator::MemoryLocation;
use image::RgbaImage;

use super::buffer::{self, Buffer};
use super::camera::{Camera, Ground};
use super::context::{Context, DeviceInfo};
use super::frame::{Draw, Frame, FrameStats, Pending, SwapchainImage, FRAMES_IN_FLIGHT};
use super::pipeline::{
    Attachments, CaptureKind, Pipelines, PushConstants, GROUND_JOINT, XFB_STRIDE,
};
use super::target::{Target, COLOR_FORMAT};
use super::{Error, Result, VkResultExt};
use crate::mesh::SkinVertex;

pub use super::pipeline::{ColorMode, NormalMode};

/// Who moves the vertices each frame.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Skinning {
    /// The vertex shader: joint-space vertices uploaded once, joints × 64 bytes per frame.
    #[default]
    Gpu,
    /// The CPU computes every world position each frame and uploads all vertices (16 bytes
    /// each); the GPU draws them as they are. For comparison (`--skinning cpu`).
    Cpu,
    /// The vertices given to `upload_mesh` are already world positions; nothing is written per
    /// frame and the joints passed to `submit_frame` are ignored (the "static" benchmark).
    Static,
}

/// How to build a [`Renderer`].
#[derive(Clone, Debug)]
pub struct RendererOptions {
    /// `--device INDEX|NAME`: an index into [`super::list_devices`] or a name substring.
    pub device: Option<String>,
    /// Load `VK_LAYER_KHRONOS_validation` (with synchronization validation).
    pub validation: bool,
    pub width: u32,
    pub height: u32,
    /// 1 or 4.
    pub msaa: u32,
    /// `None`: geometry-shader normals where the device has geometry shaders, else derivatives.
    pub normals: Option<NormalMode>,
    pub color: ColorMode,
    pub skinning: Skinning,
}

impl Default for RendererOptions {
    /// 1280×720, 4× MSAA, automatic device and normals, clay, GPU skinning; validation in debug
    /// builds and whenever `VKSKIN_VALIDATION=1`.
    fn default() -> Self {
        RendererOptions {
            device: None,
            validation: validation_default(),
            width: 1280,
            height: 720,
            msaa: 4,
            normals: None,
            color: ColorMode::Clay,
            skinning: Skinning::Gpu,
        }
    }
}

/// Validation on in debug builds and whenever `VKSKIN_VALIDATION=1` (`=0` turns it off).
pub fn validation_default() -> bool {
    match std::env::var("VKSKIN_VALIDATION").as_deref() {
        Ok("1") => true,
        Ok("0") => false,
        _ => cfg!(debug_assertions),
    }
}

/// What the GPU pipeline itself produced for one pose.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Capture {
    /// World position of every triangle corner, three per triangle, in index-buffer order.
    pub positions: Vec<[f32; 3]>,
    /// One unit normal per triangle.
    pub normals: Vec<[f32; 3]>,
    /// Whether `normals` came from the GPU (the geometry stage, by transform feedback) or were
    /// computed on the CPU from the captured positions (the derivative path computes its
    /// normals per pixel, which cannot be captured per triangle).
    pub normals_from_gpu: bool,
}

/// A frame collected after the GPU finished it.
#[derive(Debug)]
pub struct FinishedFrame {
    pub stats: FrameStats,
    /// The picture, when the frame was submitted with `read_back`.
    pub image: Option<RgbaImage>,
}

/// A summary for `--stats` and benchmarks.
#[derive(Clone, Copy, Debug)]
pub struct Stats {
    /// Frames submitted so far.
    pub frames_submitted: u64,
    /// The most recently collected frame.
    pub last: Option<FrameStats>,
    pub vertices: usize,
    pub triangles: usize,
    pub joints: usize,
    pub normals: NormalMode,
    pub skinning: Skinning,
}

/// The mesh as uploaded.
struct Mesh {
    /// Joint-space (or, for `Skinning::Static`, world-space) vertices, device-local.
    vertices: Buffer,
    indices: Buffer,
    index_count: u32,
    joint_count: usize,
    /// The joint-space vertices, kept for `Skinning::Cpu`.
    cpu_vertices: Vec<SkinVertex>,
    /// The indices, kept to unpack the derivative path's per-vertex capture into corners.
    cpu_indices: Vec<u32>,
}

/// The bones overlay's lines, device-local: two joint-space points per bone.
struct BonesMesh {
    vertices: Buffer,
    indices: Buffer,
    index_count: u32,
}

/// The ground plane's quad, device-local.
struct GroundMesh {
    vertices: Buffer,
    indices: Buffer,
    ground: Ground,
}

/// Renders a skinned mesh offscreen. Build with [`Renderer::new`], end with
/// [`Renderer::destroy`] (which must be called: Vulkan objects are not freed on drop).
pub struct Renderer {
    ctx: Context,
    command_pool: vk::CommandPool,
    descriptor_pool: vk::DescriptorPool,
    target: Target,
    pipelines: Pipelines,
    frames: Vec<Frame>,
    /// Set 1 of the derivative-path capture.
    capture_set: vk::DescriptorSet,
    mesh: Option<Mesh>,
    ground: Option<GroundMesh>,
    bones: Option<BonesMesh>,
    show_bones: bool,
    normals: NormalMode,
    color: ColorMode,
    skinning: Skinning,
    frames_submitted: u64,
    last: Option<FrameStats>,
    /// Scratch for CPU skinning.
    world_scratch: Vec<SkinVertex>,
}

impl Renderer {
    /// Context → command pool → target → pipelines → descriptor pool → frames.
    pub fn new(options: &RendererOptions) -> Result<Renderer> {
        let ctx = Context::new(options.device.as_deref(), options.validation)?;
        Self::with_context(ctx, options)
    }

    /// [`Renderer::new`] for a window: the context also has the window's surface and
    /// `VK_KHR_swapchain` ([`Context::with_window`]); `options.width × height` should be the
    /// window's size. Build a `gpu::window::Swapchain` from it next.
    ///
    /// # Safety
    /// The window must outlive the renderer: destroy the renderer before dropping the window.
    pub unsafe fn new_for_window(
        options: &RendererOptions,
        window: &(impl raw_window_handle::HasDisplayHandle + raw_window_handle::HasWindowHandle),
    ) -> Result<Renderer> {
        // SAFETY: passed on to our caller.
        let ctx =
            unsafe { Context::with_window(options.device.as_deref(), options.validation, window) }?;
        Self::with_context(ctx, options)
    }

    fn with_context(mut ctx: Context, options: &RendererOptions) -> Result<Renderer> {
        let normals = match options.normals {
            Some(NormalMode::Geometry) if !ctx.features.geometry_shader => {
                let device = ctx.info.name.clone();
                ctx.destroy();
                return Err(Error::MissingFeature {
                    device,
                    feature: "geometryShader",
                    advice: "use the derivative-normal path (--normals derivatives)",
                });
            }
            Some(mode) => mode,
            None if ctx.features.geometry_shader => NormalMode::Geometry,
            None => {
                log::info!(
                    "`{}` has no geometryShader: facet normals come from screen-space \
                     derivatives of the world position instead (NormalMode::Derivatives)",
                    ctx.info.name
                );
                NormalMode::Derivatives
            }
        };
        let mut r = Renderer {
            // Filled in below; a failure part-way destroys what exists (see `destroy`).
            command_pool: vk::CommandPool::null(),
            descriptor_pool: vk::DescriptorPool::null(),
            target: match Target::new(&mut ctx, options.width, options.height, options.msaa) {
                Ok(t) => t,
                Err(e) => {
                    ctx.destroy();
                    return Err(e);
                }
            },
            pipelines: Pipelines {
                joints_layout: vk::DescriptorSetLayout::null(),
                capture_layout: vk::DescriptorSetLayout::null(),
                layout: vk::PipelineLayout::null(),
                skinned: vk::Pipeline::null(),
                static_world: vk::Pipeline::null(),
                bones: vk::Pipeline::null(),
                capture: None,
            },
            frames: Vec::new(),
            capture_set: vk::DescriptorSet::null(),
            mesh: None,
            ground: None,
            bones: None,
            show_bones: false,
            normals,
            color: options.color,
            skinning: options.skinning,
            frames_submitted: 0,
            last: None,
            world_scratch: Vec::new(),
            ctx,
        };
        match r.create_objects() {
            Ok(()) => Ok(r),
            Err(e) => {
                r.destroy();
                Err(e)
            }
        }
    }

    fn create_objects(&mut self) -> Result<()> {
        let device = &self.ctx.device;
        // One pool for every command buffer; frames reset theirs individually.
        let info = vk::CommandPoolCreateInfo::default()
            .flags(vk::CommandPoolCreateFlags::RESET_COMMAND_BUFFER)
            .queue_family_index(self.ctx.queue_family);
        // SAFETY: a valid create-info.
        self.command_pool =
            unsafe { device.create_command_pool(&info, None) }.vk("vkCreateCommandPool")?;

        let capture = match self.normals {
            NormalMode::Geometry if self.ctx.features.transform_feedback => {
                Some(CaptureKind::TransformFeedback)
            }
            NormalMode::Derivatives if self.ctx.features.vertex_stores => {
                Some(CaptureKind::VertexStores)
            }
            _ => None,
        };
        let attachments = Attachments {
            color: COLOR_FORMAT,
            depth: self.target.depth_format,
            samples: self.target.samples,
        };
        let line_width = if self.ctx.features.wide_lines {
            2.0
        } else {
            1.0
        };
        self.pipelines = Pipelines::new(device, attachments, self.normals, capture, line_width)?;

        // One joint-palette set per frame in flight, and one for the capture buffer.
        let sets = FRAMES_IN_FLIGHT as u32 + 1;
        let sizes = [vk::DescriptorPoolSize::default()
            .ty(vk::DescriptorType::STORAGE_BUFFER)
            .descriptor_count(sets)];
        let info = vk::DescriptorPoolCreateInfo::default()
            .max_sets(sets)
            .pool_sizes(&sizes);
        // SAFETY: a valid create-info.
        self.descriptor_pool =
            unsafe { device.create_descriptor_pool(&info, None) }.vk("vkCreateDescriptorPool")?;
        let layouts = [self.pipelines.capture_layout];
        let alloc = vk::DescriptorSetAllocateInfo::default()
            .descriptor_pool(self.descriptor_pool)
            .set_layouts(&layouts);
        // SAFETY: the pool has room for it.
        self.capture_set =
            unsafe { device.allocate_descriptor_sets(&alloc) }.vk("vkAllocateDescriptorSets")?[0];

        for i in 0..FRAMES_IN_FLIGHT {
            let frame = Frame::new(
                &self.ctx.device,
                &mut self.ctx.allocator,
                self.command_pool,
                self.descriptor_pool,
                self.pipelines.joints_layout,
                self.target.readback_size(),
                self.ctx.features.timestamps,
                i,
            )?;
            self.frames.push(frame);
        }
        Ok(())
    }

    /// The chosen device.
    pub fn device_info(&self) -> &DeviceInfo {
        &self.ctx.info
    }

    /// The instance, device and queue, for code that makes its own objects from them (the
    /// window's swapchain).
    pub fn context(&self) -> &Context {
        &self.ctx
    }

    /// The offscreen target's size in pixels.
    pub fn extent(&self) -> vk::Extent2D {
        self.target.extent
    }

    /// Re-creates the offscreen target (and each frame's read-back buffer) at `width × height`,
    /// for a window that was resized. A one-time step: waits for the device; frames in flight
    /// are dropped. The pipelines stay: viewport and scissor are dynamic state.
    pub fn resize(&mut self, width: u32, height: u32) -> Result<()> {
        if self.target.extent.width == width && self.target.extent.height == height {
            return Ok(());
        }
        self.drop_in_flight()?;
        let samples = match self.target.samples {
            vk::SampleCountFlags::TYPE_1 => 1,
            _ => 4,
        };
        let target = Target::new(&mut self.ctx, width, height, samples)?;
        std::mem::replace(&mut self.target, target)
            .destroy(&self.ctx.device, &mut self.ctx.allocator);
        let size = self.target.readback_size();
        for (i, frame) in self.frames.iter_mut().enumerate() {
            frame.resize_readback(&self.ctx.device, &mut self.ctx.allocator, i, size)?;
        }
        Ok(())
    }

    /// Switches between clay and joint colours from the next frame on (a push constant).
    pub fn set_color_mode(&mut self, color: ColorMode) {
        self.color = color;
    }

    /// The colour mode in use.
    pub fn color_mode(&self) -> ColorMode {
        self.color
    }

    /// Uploads (or, with `None`, removes) the bones overlay: a line list, two points per bone,
    /// each a [`SkinVertex`] in its joint's space, skinned by the same joint palette as the mesh
    /// (`Skinning::Gpu` only). A one-time upload: waits for the device. Shown with
    /// [`Renderer::show_bones`].
    pub fn set_bones(&mut self, lines: Option<&[SkinVertex]>) -> Result<()> {
        self.drop_in_flight()?;
        if let Some(old) = self.bones.take() {
            old.vertices
                .destroy(&self.ctx.device, &mut self.ctx.allocator);
            old.indices
                .destroy(&self.ctx.device, &mut self.ctx.allocator);
        }
        let Some(lines) = lines.filter(|l| l.len() >= 2) else {
            return Ok(());
        };
        let count = lines.len() / 2 * 2;
        if let Some(mesh) = &self.mesh {
            if let Some(v) = lines.iter().find(|v| v.joint as usize >= mesh.joint_count) {
                return Err(Error::InvalidMesh(format!(
                    "a bone end is bound to joint {}, but the skeleton has {} joints",
                    v.joint, mesh.joint_count
                )));
            }
        }
        let indices: Vec<u32> = (0..count as u32).collect();
        let (v, i) = self.upload_pair("bones", &lines[..count], &indices)?;
        self.bones = Some(BonesMesh {
            vertices: v,
            indices: i,
            index_count: count as u32,
        });
        Ok(())
    }

    /// Draws the bones overlay (when one was uploaded) from the next frame on.
    pub fn show_bones(&mut self, show: bool) {
        self.show_bones = show;
    }

    /// The normal path in use (chosen automatically unless forced).
    pub fn normal_mode(&self) -> NormalMode {
        self.normals
    }

    /// Validation WARNING/ERROR count; readable after [`Renderer::destroy`] too.
    pub fn validation_messages(&self) -> Arc<AtomicUsize> {
        self.ctx.messages()
    }

    /// Whether the validation layer is loaded.
    pub fn validation_active(&self) -> bool {
        self.ctx.validation_active()
    }

    /// The most joints one frame's joint palette may hold on this device:
    /// `maxStorageBufferRange / 64`.
    pub fn max_joints(&self) -> u64 {
        self.ctx.limits.max_storage_buffer_range as u64 / 64
    }

    /// Uploads the mesh once: `vertices` in their joints' spaces (world space for
    /// `Skinning::Static`), `indices` three per counter-clockwise triangle, `joint_count` the
    /// skeleton's size. Refuses more joints than the device allows, joint or vertex indices out
    /// of range. Waits for the device; frames still in flight are dropped.
    pub fn upload_mesh(
        &mut self,
        vertices: &[SkinVertex],
        indices: &[u32],
        joint_count: usize,
    ) -> Result<()> {
        let max_joints = self.max_joints();
        if joint_count as u64 > max_joints {
            return Err(Error::TooManyJoints {
                joints: joint_count,
                bytes: joint_count as u64 * 64,
                max_joints,
                max_bytes: self.ctx.limits.max_storage_buffer_range as u64,
                device: self.ctx.info.name.clone(),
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
        if self.skinning != Skinning::Static {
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

        self.drop_in_flight()?;
        if let Some(old) = self.mesh.take() {
            old.vertices
                .destroy(&self.ctx.device, &mut self.ctx.allocator);
            old.indices
                .destroy(&self.ctx.device, &mut self.ctx.allocator);
        }
        let cpu_vertices = (self.skinning == Skinning::Cpu).then_some(vertices.len());
        for (i, frame) in self.frames.iter_mut().enumerate() {
            frame.resize(
                &self.ctx.device,
                &mut self.ctx.allocator,
                i,
                joint_count,
                cpu_vertices,
            )?;
        }
        // POI: the joint-space vertices go to device-local memory once; frames never touch them.
        let (vertices_buf, indices_buf) = self.upload_pair("mesh", vertices, indices)?;
        self.mesh = Some(Mesh {
            vertices: vertices_buf,
            indices: indices_buf,
            index_count: indices.len() as u32,
            joint_count,
            cpu_vertices: if self.skinning == Skinning::Cpu {
                vertices.to_vec()
            } else {
                Vec::new()
            },
            cpu_indices: indices.to_vec(),
        });
        Ok(())
    }

    fn upload_pair(
        &mut self,
        name: &str,
        vertices: &[SkinVertex],
        indices: &[u32],
    ) -> Result<(Buffer, Buffer)> {
        let ctx = &mut self.ctx;
        let vertex_use = (
            vk::PipelineStageFlags2::VERTEX_ATTRIBUTE_INPUT,
            vk::AccessFlags2::VERTEX_ATTRIBUTE_READ,
        );
        let index_use = (
            vk::PipelineStageFlags2::INDEX_INPUT,
            vk::AccessFlags2::INDEX_READ,
        );
        let v = buffer::upload(
            &ctx.device,
            &mut ctx.allocator,
            ctx.queue,
            self.command_pool,
            &format!("{name} vertices"),
            vertices,
            vk::BufferUsageFlags::VERTEX_BUFFER,
            vertex_use,
        )?;
        let i = buffer::upload(
            &ctx.device,
            &mut ctx.allocator,
            ctx.queue,
            self.command_pool,
            &format!("{name} indices"),
            indices,
            vk::BufferUsageFlags::INDEX_BUFFER,
            index_use,
        );
        match i {
            Ok(i) => Ok((v, i)),
            Err(e) => {
                v.destroy(&ctx.device, &mut ctx.allocator);
                Err(e)
            }
        }
    }

    /// Sets (or, with `None`, removes) the ground plane drawn under the figure. A one-time
    /// upload: waits for the device; frames in flight are dropped.
    pub fn set_ground(&mut self, ground: Option<&Ground>) -> Result<()> {
        if self.ground.as_ref().map(|g| &g.ground) == ground {
            return Ok(());
        }
        self.drop_in_flight()?;
        if let Some(old) = self.ground.take() {
            old.vertices
                .destroy(&self.ctx.device, &mut self.ctx.allocator);
            old.indices
                .destroy(&self.ctx.device, &mut self.ctx.allocator);
        }
        let Some(ground) = ground else { return Ok(()) };
        let vertices = ground.corners().map(|p| SkinVertex {
            position: p.to_array(),
            joint: GROUND_JOINT,
        });
        let (v, i) = self.upload_pair("ground", &vertices, &[0, 1, 2, 0, 2, 3])?;
        self.ground = Some(GroundMesh {
            vertices: v,
            indices: i,
            ground: *ground,
        });
        Ok(())
    }

    /// Waits for every frame in flight and forgets it (its picture is not read).
    fn drop_in_flight(&mut self) -> Result<()> {
        for f in &mut self.frames {
            f.wait(&self.ctx.device)?;
            f.pending = None;
        }
        Ok(())
    }

    fn push_constants(&self, camera: &Camera) -> PushConstants {
        let up = camera.up;
        let cell = self.ground.as_ref().map_or(1.0, |g| g.ground.cell);
        PushConstants {
            clip_from_world: camera.clip_from_world().to_cols_array(),
            key_light: camera.key_light.extend(0.9).to_array(),
            fill_light: camera.fill_light.extend(0.25).to_array(),
            up_cell: up.extend(cell).to_array(),
            ambient: 0.12,
            color_mode: match self.color {
                ColorMode::Clay => 0,
                ColorMode::Joints => 1,
            },
            _pad: [0; 2],
        }
    }

    /// Starts a frame: waits for the frame two back (this slot's last use) and collects it,
    /// writes this frame's joints (GPU skinning) or skinned vertices (CPU skinning), records and
    /// submits. `joints` are world_from_joint matrices, one per joint of `upload_mesh`.
    /// With `read_back`, the picture comes back in the [`FinishedFrame`] when this frame is
    /// collected, by a later `submit_frame` or by [`Renderer::finish`].
    pub fn submit_frame(
        &mut self,
        joints: &[Mat4],
        camera: &Camera,
        read_back: bool,
    ) -> Result<Option<FinishedFrame>> {
        self.submit(joints, camera, read_back, None)
    }

    /// [`Renderer::submit_frame`] for a window: the frame is also blitted onto `swapchain`'s
    /// image, after its `acquired` semaphore, and signals its `rendered` semaphore for
    /// `vkQueuePresentKHR`. Call [`Renderer::wait_for_free_frame`] *before* acquiring the image,
    /// so that the acquire semaphore of this frame slot is no longer in use.
    pub fn submit_frame_to(
        &mut self,
        joints: &[Mat4],
        camera: &Camera,
        read_back: bool,
        swapchain: &SwapchainImage,
    ) -> Result<Option<FinishedFrame>> {
        self.submit(joints, camera, read_back, Some(swapchain))
    }

    /// Waits until the next frame's slot is free (the frame [`FRAMES_IN_FLIGHT`] back has
    /// finished on the GPU) and returns that frame, collected. After this, everything the
    /// slot's last submission waited on or signalled is idle.
    pub fn wait_for_free_frame(&mut self) -> Result<Option<FinishedFrame>> {
        let slot = (self.frames_submitted % FRAMES_IN_FLIGHT as u64) as usize;
        self.collect(slot)
    }

    /// Waits for the device to go idle (before destroying objects it may still use).
    pub fn wait_idle(&self) -> Result<()> {
        // SAFETY: no preconditions.
        unsafe { self.ctx.device.device_wait_idle() }.vk("vkDeviceWaitIdle")
    }

    fn submit(
        &mut self,
        joints: &[Mat4],
        camera: &Camera,
        read_back: bool,
        swapchain: Option<&SwapchainImage>,
    ) -> Result<Option<FinishedFrame>> {
        let no_mesh = || Error::Usage("submit_frame before upload_mesh".into());
        let joint_count = self.mesh.as_ref().ok_or_else(no_mesh)?.joint_count;
        if self.skinning != Skinning::Static && joints.len() != joint_count {
            return Err(Error::Usage(format!(
                "{} joint matrices for a mesh bound to {joint_count} joints",
                joints.len(),
            )));
        }
        let slot = (self.frames_submitted % FRAMES_IN_FLIGHT as u64) as usize;
        let finished = self.collect(slot)?;
        let mesh = self.mesh.as_ref().ok_or_else(no_mesh)?;

        let frame = &mut self.frames[slot];
        let bytes_written = match self.skinning {
            // POI: the whole per-frame upload of GPU skinning: 64 bytes per joint.
            Skinning::Gpu => frame.joints.write(joints)?,
            Skinning::Cpu => {
                self.world_scratch.clear();
                // The seed's path: the CPU reference skins every vertex, and all of them are
                // written; the joint index rides along for `--color joints`.
                self.world_scratch
                    .extend(mesh.cpu_vertices.iter().map(|v| SkinVertex {
                        position: crate::mesh::cpu_skin::skin_vertex(v, joints).to_array(),
                        joint: v.joint,
                    }));
                match &mut frame.world_vertices {
                    Some(b) => b.write(&self.world_scratch)?,
                    None => return Err(Error::Usage("CPU skinning without its buffer".into())),
                }
            }
            Skinning::Static => 0,
        };

        let mut draws = Vec::with_capacity(2);
        let frame = &self.frames[slot];
        draws.push(match self.skinning {
            Skinning::Gpu => Draw {
                pipeline: self.pipelines.skinned,
                sets: [Some(frame.descriptor_set), None],
                vertex_buffer: mesh.vertices.buffer,
                index_buffer: mesh.indices.buffer,
                index_count: mesh.index_count,
            },
            Skinning::Cpu | Skinning::Static => Draw {
                pipeline: self.pipelines.static_world,
                sets: [None, None],
                vertex_buffer: match (&frame.world_vertices, self.skinning) {
                    (Some(b), Skinning::Cpu) => b.buffer,
                    _ => mesh.vertices.buffer,
                },
                index_buffer: mesh.indices.buffer,
                index_count: mesh.index_count,
            },
        });
        if let Some(g) = &self.ground {
            draws.push(Draw {
                pipeline: self.pipelines.static_world,
                sets: [None, None],
                vertex_buffer: g.vertices.buffer,
                index_buffer: g.indices.buffer,
                index_count: 6,
            });
        }
        // Last, with no depth test: the overlay is seen through the figure.
        if let (Some(b), true, Skinning::Gpu) = (&self.bones, self.show_bones, self.skinning) {
            draws.push(Draw {
                pipeline: self.pipelines.bones,
                sets: [Some(frame.descriptor_set), None],
                vertex_buffer: b.vertices.buffer,
                index_buffer: b.indices.buffer,
                index_count: b.index_count,
            });
        }
        let push = self.push_constants(camera);
        frame.record(
            &self.ctx.device,
            &self.target,
            self.pipelines.layout,
            &push,
            &draws,
            read_back,
            swapchain,
        )?;
        let stats = FrameStats {
            frame: self.frames_submitted,
            bytes_written,
            draw_calls: draws.len() as u32,
            gpu_ms: None,
        };
        self.frames[slot].submit(
            &self.ctx.device,
            self.ctx.queue,
            Pending { read_back, stats },
            swapchain,
        )?;
        self.frames_submitted += 1;
        Ok(finished)
    }

    /// Waits for the frame in `slot`, if one is pending, and collects its stats and picture.
    fn collect(&mut self, slot: usize) -> Result<Option<FinishedFrame>> {
        let frame = &mut self.frames[slot];
        let Some(pending) = frame.pending else {
            return Ok(None);
        };
        frame.wait(&self.ctx.device)?;
        frame.pending = None;
        let mut stats = pending.stats;
        stats.gpu_ms = frame.gpu_ms(&self.ctx.device, self.ctx.limits.timestamp_period);
        let image = if pending.read_back {
            Some(self.target.to_image(frame.readback.mapped()?)?)
        } else {
            None
        };
        self.last = Some(stats);
        Ok(Some(FinishedFrame { stats, image }))
    }

    /// Waits for every frame still in flight and returns them, oldest first.
    pub fn finish(&mut self) -> Result<Vec<FinishedFrame>> {
        let mut out = Vec::new();
        // The oldest pending frame is in the slot after the last submitted one.
        for k in 0..FRAMES_IN_FLIGHT as u64 {
            let slot = ((self.frames_submitted + k) % FRAMES_IN_FLIGHT as u64) as usize;
            if let Some(f) = self.collect(slot)? {
                out.push(f);
            }
        }
        Ok(out)
    }

    /// Renders one frame and returns its picture (earlier frames still in flight are collected
    /// and dropped first).
    pub fn render_frame(&mut self, joints: &[Mat4], camera: &Camera) -> Result<RgbaImage> {
        self.finish()?;
        self.submit_frame(joints, camera, true)?;
        self.finish()?
            .pop()
            .and_then(|f| f.image)
            .ok_or_else(|| Error::Usage("the frame came back without its picture".into()))
    }

    /// Renders one frame per pose with two frames in flight, handing each picture to `on_image`
    /// in order (frame index, picture).
    pub fn render_frames<'a>(
        &mut self,
        poses: impl IntoIterator<Item = &'a [Mat4]>,
        camera: &Camera,
        mut on_image: impl FnMut(u64, RgbaImage) -> Result<()>,
    ) -> Result<()> {
        self.finish()?;
        let first = self.frames_submitted;
        let mut deliver = |f: FinishedFrame| match f.image {
            Some(img) => on_image(f.stats.frame - first, img),
            None => Ok(()),
        };
        for joints in poses {
            if let Some(f) = self.submit_frame(joints, camera, true)? {
                deliver(f)?;
            }
        }
        for f in self.finish()? {
            deliver(f)?;
        }
        Ok(())
    }

    /// Runs the skinning pipeline once for `joints` and returns what the GPU computed: every
    /// triangle corner's world position and every triangle's normal.
    ///
    /// Geometry-shader path: transform feedback of `flat.geom`'s output (positions *and* the
    /// normals it computed; needs `VK_EXT_transform_feedback`). Derivative path: `skin.vert`
    /// stores each world position into a buffer (needs `vertexPipelineStoresAndAtomics`); the
    /// normals are then computed on the CPU from those positions, since that path's normals only
    /// exist per pixel. Always skins on the GPU, whatever [`Skinning`] the renderer draws with.
    pub fn capture(&mut self, joints: &[Mat4]) -> Result<Capture> {
        let Some(capture_pipeline) = self.pipelines.capture else {
            return Err(match self.normals {
                NormalMode::Geometry => Error::MissingFeature {
                    device: self.ctx.info.name.clone(),
                    feature: "transformFeedback (VK_EXT_transform_feedback)",
                    advice: "capture on the derivative-normal path instead (--normals derivatives)",
                },
                NormalMode::Derivatives => Error::MissingFeature {
                    device: self.ctx.info.name.clone(),
                    feature: "vertexPipelineStoresAndAtomics",
                    advice: "compare the CPU reference (vkskin skin without --gpu)",
                },
            });
        };
        let mesh = self
            .mesh
            .as_ref()
            .ok_or_else(|| Error::Usage("capture before upload_mesh".into()))?;
        if self.skinning == Skinning::Static {
            return Err(Error::Usage(
                "capture skins on the GPU; a Skinning::Static mesh has no joint-space vertices"
                    .into(),
            ));
        }
        if joints.len() != mesh.joint_count {
            return Err(Error::Usage(format!(
                "{} joint matrices for a mesh bound to {} joints",
                joints.len(),
                mesh.joint_count
            )));
        }
        let triangles = mesh.index_count as u64 / 3;
        let vertex_count = mesh.vertices.size / std::mem::size_of::<SkinVertex>() as u64;
        let (index_count, vertex_buffer, index_buffer) =
            (mesh.index_count, mesh.vertices.buffer, mesh.indices.buffer);

        // Frame 0's palette is free once its fence has signalled (its picture stays pending).
        self.frames[0].wait(&self.ctx.device)?;
        self.frames[0].joints.write(joints)?;
        let joints_set = self.frames[0].descriptor_set;

        let (size, usage, written) = match self.normals {
            NormalMode::Geometry => (
                triangles * 3 * XFB_STRIDE,
                vk::BufferUsageFlags::TRANSFORM_FEEDBACK_BUFFER_EXT,
                (
                    vk::PipelineStageFlags2::TRANSFORM_FEEDBACK_EXT,
                    vk::AccessFlags2::TRANSFORM_FEEDBACK_WRITE_EXT,
                ),
            ),
            NormalMode::Derivatives => (
                vertex_count * 16,
                vk::BufferUsageFlags::STORAGE_BUFFER,
                (
                    vk::PipelineStageFlags2::VERTEX_SHADER,
                    vk::AccessFlags2::SHADER_STORAGE_WRITE,
                ),
            ),
        };
        let limit = match self.normals {
            NormalMode::Geometry => self.ctx.features.max_xfb_buffer_size,
            NormalMode::Derivatives => self.ctx.limits.max_storage_buffer_range as u64,
        };
        if size > limit {
            return Err(Error::Usage(format!(
                "capturing {triangles} triangles needs a {size}-byte buffer, but `{}` allows \
                 {limit}; capture a smaller mesh",
                self.ctx.info.name
            )));
        }
        let out = Buffer::new(
            &self.ctx.device,
            &mut self.ctx.allocator,
            "capture",
            size,
            usage,
            MemoryLocation::GpuToCpu,
        )?;
        let result = self.record_capture(
            capture_pipeline,
            joints_set,
            &out,
            written,
            (vertex_buffer, index_buffer, index_count),
        );
        let capture = result.and_then(|()| {
            let indices = &self
                .mesh
                .as_ref()
                .ok_or_else(|| Error::Usage("no mesh".into()))?
                .cpu_indices;
            decode_capture(self.normals, out.mapped()?, indices)
        });
        out.destroy(&self.ctx.device, &mut self.ctx.allocator);
        capture
    }

    fn record_capture(
        &mut self,
        pipeline: vk::Pipeline,
        joints_set: vk::DescriptorSet,
        out: &Buffer,
        written: (vk::PipelineStageFlags2, vk::AccessFlags2),
        (vertex_buffer, index_buffer, index_count): (vk::Buffer, vk::Buffer, u32),
    ) -> Result<()> {
        let device = &self.ctx.device;
        let geometry = self.normals == NormalMode::Geometry;
        if !geometry {
            let info = [vk::DescriptorBufferInfo::default()
                .buffer(out.buffer)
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
        let push = PushConstants {
            clip_from_world: Mat4::IDENTITY.to_cols_array(),
            ..self.push_constants(&Camera::frame_box(Vec3::NEG_ONE, Vec3::ONE, Vec3::Y, 1.0))
        };
        let draw = Draw {
            pipeline,
            sets: [Some(joints_set), (!geometry).then_some(self.capture_set)],
            vertex_buffer,
            index_buffer,
            index_count,
        };
        let xfb = self.ctx.transform_feedback.as_ref().map(|x| x.fp().clone());
        let target = &self.target;
        let layout = self.pipelines.layout;
        buffer::one_time_submit(device, self.ctx.queue, self.command_pool, |cmd| {
            target.begin(device, cmd);
            match (&xfb, geometry) {
                (Some(fp), true) => {
                    super::frame::push_constants(device, cmd, layout, &push);
                    // The pipeline must be bound before transform feedback begins.
                    draw.bind(device, cmd, layout);
                    // SAFETY: cmd is recording inside rendering; `out` outlives the wait in
                    // one_time_submit; it has TRANSFORM_FEEDBACK_BUFFER usage and `size` bytes.
                    unsafe {
                        (fp.cmd_bind_transform_feedback_buffers_ext)(
                            cmd,
                            0,
                            1,
                            &out.buffer,
                            &0u64,
                            &out.size,
                        );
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
                _ => super::frame::record_draws(device, cmd, layout, &push, &[draw]),
            }
            target.end(device, cmd, None);
            let to_host = [vk::BufferMemoryBarrier2::default()
                .src_stage_mask(written.0)
                .src_access_mask(written.1)
                .dst_stage_mask(vk::PipelineStageFlags2::HOST)
                .dst_access_mask(vk::AccessFlags2::HOST_READ)
                .buffer(out.buffer)
                .size(vk::WHOLE_SIZE)];
            // SAFETY: recording, outside rendering.
            unsafe {
                device.cmd_pipeline_barrier2(
                    cmd,
                    &vk::DependencyInfo::default().buffer_memory_barriers(&to_host),
                );
            }
        })
    }

    /// Frames submitted, the last collected frame's stats, and the mesh's size.
    pub fn stats(&self) -> Stats {
        let (vertices, triangles, joints) = match &self.mesh {
            Some(m) => (
                (m.vertices.size / 16) as usize,
                m.index_count as usize / 3,
                m.joint_count,
            ),
            None => (0, 0, 0),
        };
        Stats {
            frames_submitted: self.frames_submitted,
            last: self.last,
            vertices,
            triangles,
            joints,
            normals: self.normals,
            skinning: self.skinning,
        }
    }

    /// Waits for the GPU, then destroys everything in reverse creation order, the context last.
    pub fn destroy(self) {
        let Renderer {
            mut ctx,
            command_pool,
            descriptor_pool,
            target,
            pipelines,
            frames,
            mesh,
            ground,
            bones,
            ..
        } = self;
        // SAFETY: after this, nothing is in flight.
        unsafe {
            let _ = ctx.device.device_wait_idle();
        }
        let (device, allocator) = (&ctx.device, &mut ctx.allocator);
        if let Some(b) = bones {
            b.indices.destroy(device, allocator);
            b.vertices.destroy(device, allocator);
        }
        if let Some(g) = ground {
            g.indices.destroy(device, allocator);
            g.vertices.destroy(device, allocator);
        }
        if let Some(m) = mesh {
            m.indices.destroy(device, allocator);
            m.vertices.destroy(device, allocator);
        }
        for f in frames.into_iter().rev() {
            f.destroy(device, allocator, command_pool);
        }
        // SAFETY: idle; the sets allocated from the pool go with it. Null handles are ignored.
        unsafe { device.destroy_descriptor_pool(descriptor_pool, None) };
        pipelines.destroy(device);
        target.destroy(device, allocator);
        // SAFETY: every command buffer from the pool was freed or finished.
        unsafe { device.destroy_command_pool(command_pool, None) };
        ctx.destroy();
    }
}

/// Turns the capture buffer into positions per corner and normals per triangle.
fn decode_capture(normals: NormalMode, bytes: &[u8], indices: &[u32]) -> Result<Capture> {
    let floats: Vec<f32> = bytes
        .chunks_exact(4)
        .map(|b| f32::from_ne_bytes([b[0], b[1], b[2], b[3]]))
        .collect();
    let triangles = indices.len() / 3;
    let mut cap = Capture::default();
    match normals {
        NormalMode::Geometry => {
            // POI: transform feedback records every corner flat.geom emitted: world, normal.
            let records: Vec<&[f32]> = floats.chunks_exact(6).take(triangles * 3).collect();
            if records.len() < triangles * 3 {
                return Err(Error::Usage(
                    "transform feedback captured too little".into(),
                ));
            }
            cap.positions = records.iter().map(|r| [r[0], r[1], r[2]]).collect();
            cap.normals = records
                .chunks_exact(3)
                .map(|t| [t[0][3], t[0][4], t[0][5]])
                .collect();
            cap.normals_from_gpu = true;
        }
        NormalMode::Derivatives => {
            let world: Vec<[f32; 3]> = floats.chunks_exact(4).map(|r| [r[0], r[1], r[2]]).collect();
            cap.positions = indices
                .iter()
                .map(|&i| world.get(i as usize).copied().unwrap_or([f32::NAN; 3]))
                .collect();
            cap.normals = cap
                .positions
                .chunks_exact(3)
                .map(|t| {
                    let (a, b, c) = (Vec3::from(t[0]), Vec3::from(t[1]), Vec3::from(t[2]));
                    crate::mesh::cpu_skin::face_normal(a, b, c).to_array()
                })
                .collect();
            cap.normals_from_gpu = false;
        }
    }
    Ok(cap)
}
