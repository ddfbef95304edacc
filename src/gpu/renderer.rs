//! The offscreen harness around the skinning pass: it owns a device and a render target, and
//! [`Renderer::frame`] is one whole frame, top to bottom — pose, palette write, record, submit.
//!
//! Owns, through its parts: the [`Context`] (instance, device, queue, allocator), a
//! `VkCommandPool`, the [`Target`] (colour, MSAA colour and depth images), the [`SkinPass`]
//! (pipelines, the uploaded mesh, the per-frame palettes), the [`Frame`]s in flight (command
//! buffer, fence, timestamps, read-back buffer each) and, with [`RendererOptions::shadows`], the
//! key light's shadow maps (`gpu::shadow`, one per frame slot).
//!
//! One-time work (`new`, `upload_mesh`, `set_ground`, `set_bones`, `resize`) is kept apart from
//! per-frame work (`frame`, `submit_frame`): per frame the GPU-skinning path writes only
//! `joints × 64` bytes. A window draws the same way: [`Renderer::submit_frame_to`] renders into
//! the offscreen target as always, then blits the picture onto a swapchain image (see
//! `gpu::window`), so a screenshot is the ordinary read-back of the very picture that was
//! presented. The GPU capture (`vkskin skin --gpu`) is in `gpu::capture`.

use std::sync::atomic::AtomicUsize;
use std::sync::Arc;

use ash::vk;
use glam::{Mat4, Vec3};
use gpu_allocator::MemoryLocation;
use image::RgbaImage;

use super::buffer::{self, Buffer};
use super::camera::{Camera, Ground};
use super::context::{Context, DeviceInfo};
use super::crowd::{decode_capture, CrowdPass, CrowdSetup};
use super::frame::{Frame, FrameStats, Pending, SwapchainImage, FRAMES_IN_FLIGHT};
use super::motion::{MotionField, MotionFormat, MotionReadback};
use super::pass::{MeshId, PassDevice, PassOptions, SkinPass, View};
use super::shadow::{self, ShadowMaps};
use super::target::{Target, COLOR_FORMAT};
use super::{Error, Result, VkResultExt};
use crate::crowd::Instance;
use crate::mesh::SkinVertex;

use super::pass::{BlendMode, Skinning};
use super::pipeline::{ColorMode, NormalMode, GROUND_JOINT};
use crate::mesh::blend::BlendVertex;

/// How to build a [`Renderer`].
#[derive(Clone, Debug)]
pub struct RendererOptions {
    /// `--device INDEX|NAME`: an index into [`super::list_devices`] or a name substring.
    pub device: Option<String>,
    /// Load `VK_LAYER_KHRONOS_validation` (with synchronization validation).
    pub validation: bool,
    /// Width of the picture, in pixels.
    pub width: u32,
    /// Height of the picture, in pixels.
    pub height: u32,
    /// 1 or 4.
    pub msaa: u32,
    /// `None`: geometry-shader normals where the device has geometry shaders, else derivatives.
    pub normals: Option<NormalMode>,
    /// Clay, or each vertex tinted by its joint (`--color`).
    pub color: ColorMode,
    /// Who skins the mesh: the GPU, the CPU, or nobody (`--skinning`).
    pub skinning: Skinning,
    /// Time every frame on the GPU with two timestamp queries ([`FrameStats::gpu_ms`], `--stats`)
    /// where the queue can. Off, frames carry no GPU time: on lavapipe a timestamp waits for the
    /// work before it, which costs the overlap of two frames in flight (BENCHMARKS.md, "The port
    /// kit"), so a throughput measurement turns it off.
    pub timestamps: bool,
    /// Shadows from the key light (`--shadows`): a shadow map drawn before each frame
    /// (`gpu::shadow`) where the device can draw and sample `D32_SFLOAT`; where it cannot, the
    /// renderer draws without them and [`Renderer::shadows_off_reason`] says why. Off (the
    /// library's default), every picture is exactly what it was before shadows.
    pub shadows: bool,
}

impl Default for RendererOptions {
    /// 1280×720, 4× MSAA, automatic device and normals, clay, GPU skinning; validation in debug
    /// builds and whenever `VKSKIN_VALIDATION=1`.
    fn default() -> Self {
        RendererOptions {
            device: None,
            // The library reads no environment variable: the program (VKSKIN_VALIDATION in
            // src/cli) or the test decides, and says so here.
            validation: cfg!(debug_assertions),
            width: 1280,
            height: 720,
            msaa: 4,
            normals: None,
            color: ColorMode::Clay,
            skinning: Skinning::Gpu,
            timestamps: true,
            shadows: false,
        }
    }
}

/// A frame collected after the GPU finished it.
#[derive(Debug)]
pub struct FinishedFrame {
    /// The frame's statistics, its GPU time and crowd counts filled in.
    pub stats: FrameStats,
    /// The picture, when the frame was submitted with `read_back`.
    pub image: Option<RgbaImage>,
    /// Its velocities, when it was submitted with `read_back` by a renderer made with
    /// motion vectors ([`Renderer::new_with_motion`]).
    pub motion: Option<MotionField>,
}

/// A summary for `--stats` and benchmarks.
#[derive(Clone, Copy, Debug)]
pub struct Stats {
    /// Frames submitted so far.
    pub frames_submitted: u64,
    /// The most recently collected frame.
    pub last: Option<FrameStats>,
    /// Vertices of the uploaded mesh.
    pub vertices: usize,
    /// Triangles of the uploaded mesh.
    pub triangles: usize,
    /// Joints of its skeleton.
    pub joints: usize,
    /// How facet normals are made (the resolved [`RendererOptions::normals`]).
    pub normals: NormalMode,
    /// Who skins the mesh ([`RendererOptions::skinning`]).
    pub skinning: Skinning,
    /// How the mesh is skinned: one rigid joint, linear blend or dual quaternions.
    pub blend: BlendMode,
    /// The bytes its palette takes per frame: joints × 64 (× 32 for dual quaternions).
    pub palette_bytes: u64,
}

/// Renders a skinned mesh offscreen. Build with [`Renderer::new`], end with
/// [`Renderer::destroy`] (which must be called: Vulkan objects are not freed on drop, and a
/// renderer dropped without it is reported as a leak).
pub struct Renderer {
    ctx: Context,
    command_pool: vk::CommandPool,
    target: Target,
    pass: SkinPass,
    frames: Vec<Frame>,
    frames_submitted: u64,
    last: Option<FrameStats>,
    /// The pose of the frame being made, reused from frame to frame.
    pose: Vec<Mat4>,
    /// What the pass was made for: a crowd pass is made for the same.
    pass_options: PassOptions,
    /// The crowd, once [`Renderer::set_crowd`] made one.
    crowd: Option<CrowdPass>,
    /// The checker ground under the figure: the harness's picture, not the pass's
    /// ([`Renderer::set_ground`]).
    ground: Option<GroundQuad>,
    /// Draws of the figure per frame ([`Renderer::set_passes`]).
    passes: u32,
    /// The key light's shadow maps, one per frame slot, when shadows are on.
    shadows: Option<ShadowMaps>,
    /// Whether [`Renderer::set_shadow_map_size`] chose the map's side; until then it follows
    /// the picture's size ([`Renderer::resize`] fits it again).
    shadow_size_set: bool,
    /// Who draws the figure's shadow map ([`Renderer::set_shadow_raster`]).
    shadow_raster: shadow::ShadowRaster,
    /// Why shadows were asked for and are off (the device cannot), for one line of the CLI.
    shadows_off: Option<String>,
    /// The box the shadow map is fitted to ([`Renderer::set_shadow_casters`]).
    casters: Option<(Vec3, Vec3)>,
    /// Motion vectors: the velocity read-back per frame slot ([`Renderer::new_with_motion`]).
    motion: Option<MotionReadback>,
}

/// The ground plane's quad in device-local memory (world-space vertices with
/// `GROUND_JOINT`, two triangles) and the plane it was made for.
struct GroundQuad {
    vertices: Buffer,
    indices: Buffer,
    ground: Ground,
}

impl GroundQuad {
    /// The quad's vertex and index buffers and index count, for `SkinPass::record_world`.
    fn mesh(&self) -> (vk::Buffer, vk::Buffer, u32) {
        (self.vertices.buffer(), self.indices.buffer(), 6)
    }

    fn destroy(self, device: &ash::Device, allocator: &mut gpu_allocator::vulkan::Allocator) {
        self.indices.destroy(device, allocator);
        self.vertices.destroy(device, allocator);
    }
}

impl Renderer {
    /// Context → target → pass → command pool → frames.
    pub fn new(options: &RendererOptions) -> Result<Renderer> {
        let ctx = Context::new(options.device.as_deref(), options.validation)?;
        Self::with_context(ctx, options, None)
    }

    /// [`Renderer::new`] with motion vectors (`gpu::motion`): a second colour target of
    /// `format` that every frame writes its velocities into, read back with the picture
    /// ([`FinishedFrame::motion`]). GPU skinning only; no crowd.
    pub fn new_with_motion(options: &RendererOptions, format: MotionFormat) -> Result<Renderer> {
        let ctx = Context::new(options.device.as_deref(), options.validation)?;
        Self::with_context(ctx, options, Some(format))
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
        Self::with_context(ctx, options, None)
    }

    fn with_context(
        mut ctx: Context,
        options: &RendererOptions,
        motion: Option<MotionFormat>,
    ) -> Result<Renderer> {
        // No timestamps asked for: the frames are made without their query pools.
        ctx.features.timestamps &= options.timestamps;
        let (width, height) = (options.width, options.height);
        let formats = motion.map(MotionFormat::format);
        let target = match Target::with_motion(&mut ctx, width, height, options.msaa, formats) {
            Ok(t) => t,
            Err(e) => {
                ctx.destroy();
                return Err(e);
            }
        };
        // Shadows where the device can draw and sample the map's format.
        let (shadows, shadows_off, linear) = match options.shadows {
            false => (false, None, false),
            true => match shadow::shadow_support(ctx.instance(), ctx.physical_device()) {
                Ok(linear) => (true, None, linear),
                Err(why) => (false, Some(why), false),
            },
        };
        // The pass is made for the target's formats, as an engine makes it for its own.
        let pass_options = PassOptions {
            // Motion vectors: the velocity is colour attachment 1.
            color_formats: std::iter::once(COLOR_FORMAT).chain(formats).collect(),
            motion_vectors: motion.is_some(),
            depth_format: target.depth_format(),
            samples: target.samples(),
            frames_in_flight: FRAMES_IN_FLIGHT,
            normals: options.normals,
            color: options.color,
            skinning: options.skinning,
            shadows,
            ..PassOptions::default()
        };
        let (host, allocator) = PassDevice::from_context(&mut ctx);
        let pass = match SkinPass::new(&host, allocator, &pass_options) {
            Ok(p) => p,
            Err(e) => {
                target.destroy(&ctx.device, &mut ctx.allocator);
                ctx.destroy();
                return Err(e);
            }
        };
        let mut r = Renderer {
            ctx,
            // Filled in below; a failure part-way destroys what exists (see `destroy`).
            command_pool: vk::CommandPool::null(),
            target,
            pass,
            frames: Vec::new(),
            frames_submitted: 0,
            last: None,
            pose: Vec::new(),
            pass_options,
            crowd: None,
            ground: None,
            passes: 1,
            shadows: None,
            shadow_size_set: false,
            shadow_raster: shadow::ShadowRaster::default(),
            shadows_off,
            casters: None,
            motion: None,
        };
        match r.create_objects(shadows.then_some(linear), motion) {
            Ok(()) => Ok(r),
            Err(e) => {
                r.destroy();
                Err(e)
            }
        }
    }

    /// `shadows`: make the shadow maps, their sampler filtering linearly or not; `motion`: the
    /// velocity read-back in that format.
    fn create_objects(
        &mut self,
        shadows: Option<bool>,
        motion: Option<MotionFormat>,
    ) -> Result<()> {
        let device = &self.ctx.device;
        // One pool for the frames' command buffers and the capture's; frames reset theirs
        // individually.
        let info = vk::CommandPoolCreateInfo::default()
            .flags(vk::CommandPoolCreateFlags::RESET_COMMAND_BUFFER)
            .queue_family_index(self.ctx.queue_family);
        // SAFETY: a valid create-info.
        self.command_pool =
            unsafe { device.create_command_pool(&info, None) }.vk("vkCreateCommandPool")?;
        for i in 0..FRAMES_IN_FLIGHT {
            let frame = Frame::new(
                &self.ctx.device,
                &mut self.ctx.allocator,
                self.command_pool,
                self.target.readback_size(),
                self.ctx.features.timestamps,
                i,
            )?;
            self.frames.push(frame);
        }
        if let Some(linear) = shadows {
            let layout = self.pass.shadow_set_layout();
            let maps = ShadowMaps::new(
                &mut self.ctx,
                layout,
                FRAMES_IN_FLIGHT,
                // Fitted to the picture (shadow_map_size says why); set_shadow_map_size
                // changes it.
                shadow::shadow_map_size(self.target.extent().width, self.target.extent().height),
                linear,
            )?;
            self.shadows = Some(maps);
        }
        if let Some(format) = motion {
            let size = self.target.motion_readback_size();
            self.motion = Some(MotionReadback::new(
                &mut self.ctx,
                format,
                FRAMES_IN_FLIGHT,
                size,
            )?);
        }
        Ok(())
    }

    /// Whether frames are drawn with shadows.
    pub fn shadows(&self) -> bool {
        self.shadows.is_some()
    }

    /// The shadow map's side in texels (`None` without shadows): by default fitted to the
    /// picture's size ([`crate::gpu::shadow::shadow_map_size`], again at each
    /// [`Renderer::resize`]) until [`Renderer::set_shadow_map_size`] sets it.
    pub fn shadow_map_size(&self) -> Option<u32> {
        self.shadows.as_ref().map(ShadowMaps::size)
    }

    /// Re-creates the shadow maps `size × size` texels (64 to 4096; `vkskin bench
    /// --shadow-map`), and keeps that side through later resizes. A one-time step, as
    /// [`Renderer::resize`]: waits for the device; frames in flight are dropped. Without
    /// shadows, nothing to do.
    pub fn set_shadow_map_size(&mut self, size: u32) -> Result<()> {
        if !shadow::SHADOW_SIZES.contains(&size) {
            return Err(Error::Usage(format!(
                "a shadow map of {size} texels: the side must be 64 to 4096"
            )));
        }
        self.remake_shadow_maps(size)?;
        self.shadow_size_set = true;
        Ok(())
    }

    /// The shadow maps remade at `size` texels when they are another size (frames in flight
    /// dropped first); on failure the old maps stay.
    fn remake_shadow_maps(&mut self, size: u32) -> Result<()> {
        let Some(linear) = self.shadows.as_ref().map(ShadowMaps::linear) else {
            return Ok(());
        };
        if self.shadow_map_size() == Some(size) {
            return Ok(());
        }
        self.drop_in_flight()?;
        let layout = self.pass.shadow_set_layout();
        let maps = ShadowMaps::new(&mut self.ctx, layout, FRAMES_IN_FLIGHT, size, linear)?;
        if let Some(old) = self.shadows.replace(maps) {
            old.destroy(&self.ctx.device, &mut self.ctx.allocator);
        }
        Ok(())
    }

    /// Who draws the figure's shadow map from the next frame on: the depth-only draw
    /// ([`shadow::ShadowRaster::Hardware`], the default) or, on the compute path only, the
    /// compute rasterizer over the skin cache ([`shadow::ShadowRaster::Compute`],
    /// [`SkinPass::record_shadow_raster`]): the same depths, no rendering scope. Fails for
    /// `Compute` on another path. Without shadows (not asked for, or the device cannot) it is
    /// kept and changes nothing. The crowd's map is always the depth-only draw's.
    pub fn set_shadow_raster(&mut self, raster: shadow::ShadowRaster) -> Result<()> {
        if raster == shadow::ShadowRaster::Compute && self.pass.skinning() != Skinning::Compute {
            return Err(Error::Usage(format!(
                "the compute shadow rasterizer reads the compute path's skin cache: it needs \
                 compute skinning, not {:?}",
                self.pass.skinning()
            )));
        }
        self.shadow_raster = raster;
        Ok(())
    }

    /// The key light's depths as the last submitted frame's shadow map holds them, after
    /// waiting for every frame in flight (their pictures are dropped, as by
    /// [`Renderer::finish`]): the map's side and its `side²` depths, row-major, 0 nearest the
    /// light, 1.0 where the light saw nothing. `None` without shadows, or before a frame drew
    /// the map (after [`Renderer::set_shadow_map_size`] or a resize, too). A debugging aid, and
    /// how the tests compare the two rasterizers' maps.
    pub fn read_shadow_map(&mut self) -> Result<Option<(u32, Vec<f32>)>> {
        self.finish()?;
        let (Some(maps), Some(last)) = (&self.shadows, self.frames_submitted.checked_sub(1)) else {
            return Ok(None);
        };
        let slot = (last % FRAMES_IN_FLIGHT as u64) as usize;
        let depths = maps.read(&mut self.ctx, self.command_pool, slot)?;
        Ok(depths.map(|d| (maps.size(), d)))
    }

    /// Who draws the figure's shadow map ([`Renderer::set_shadow_raster`]).
    pub fn shadow_raster(&self) -> shadow::ShadowRaster {
        self.shadow_raster
    }

    /// When [`RendererOptions::shadows`] asked for shadows and the device cannot draw them:
    /// the sentence saying why.
    pub fn shadows_off_reason(&self) -> Option<&str> {
        self.shadows_off.as_deref()
    }

    /// The box (world space) that holds everything that casts a shadow: the clip's bounds
    /// (`Rig::bounds`). The shadow map is fitted to it and to where its shadow falls on the
    /// ground, every frame, along that frame's key light. Without it the map is fitted to the
    /// box the ground was made for (`Ground::under_box`: a radius a quarter of its half-extent,
    /// as tall as it is wide), or to a 2 m cube at the origin without a ground.
    pub fn set_shadow_casters(&mut self, min: Vec3, max: Vec3) {
        self.casters = Some((min, max));
    }

    /// The casters' box: the one set, or one guessed from the ground.
    fn caster_box(&self) -> (Vec3, Vec3) {
        if let Some(b) = self.casters {
            return b;
        }
        match &self.ground {
            Some(g) => {
                let g = &g.ground;
                let r = g.half_extent / Ground::SCALE;
                let side = Vec3::splat(r);
                (g.center - side, g.center + side + g.up * r)
            }
            None => (Vec3::splat(-1.0), Vec3::ONE),
        }
    }

    /// Step 4½ of [`Renderer::frame`]: with shadows, the key light's map for slot `slot`,
    /// recorded before the main rendering scope (its own scope, its own barriers): the light
    /// fitted to the casters, the figure drawn depth-only. Returns the bytes written (the
    /// light's block) and the draw calls.
    /// `figure`: the casters are the first mesh, else the crowd's members (after their culling).
    fn record_shadow_map(
        &mut self,
        cmd: vk::CommandBuffer,
        slot: usize,
        camera: &Camera,
        figure: bool,
    ) -> Result<(u64, u32)> {
        // Passes 3 to N (set_passes): the figure drawn into the map again, depth only.
        let again = self.passes.saturating_sub(2);
        let casters = self.caster_box();
        let ground = self.ground.as_ref().map(|g| g.ground);
        let Some(maps) = self.shadows.as_mut() else {
            return Ok((0, 0));
        };
        let (light_from_world, bytes) =
            maps.write_light(slot, camera.key_light, casters, ground.as_ref())?;
        let light = View {
            clip_from_world: light_from_world,
            up: camera.up,
        };
        let device = &self.ctx.device;
        let raster = self.pass.shadow_raster_set_layout();
        if let (true, shadow::ShadowRaster::Compute, Some(layout)) =
            (figure, self.shadow_raster, raster)
        {
            // The compute rasterizer: the same map from the skin cache, in a dispatch rather
            // than a rendering scope (shadow_raster.comp says why).
            let size = maps.size();
            let set = maps.begin_raster(device, &mut self.ctx.allocator, cmd, slot, layout)?;
            let dispatched = (0..=again).try_for_each(|_| {
                self.pass
                    .record_shadow_raster(cmd, slot, MeshId::FIRST, &light, set, size)
                    .map(|_| ())
            });
            maps.end_raster(device, cmd, slot);
            // Dispatches, not draw calls: the frame's draw count leaves them out.
            return dispatched.map(|()| (bytes, 0));
        }
        maps.begin(device, cmd, slot);
        let drawn = match (figure, &self.crowd) {
            (true, _) => (0..=again).try_fold(0, |n, _| {
                Ok::<u32, Error>(n + self.pass.record_depth(cmd, slot, MeshId::FIRST, &light)?)
            }),
            (false, Some(crowd)) => crowd.record_depth(cmd, slot, &light),
            (false, None) => Ok(0),
        };
        maps.end(device, cmd, slot);
        Ok((bytes, drawn?))
    }

    /// With shadows, binds slot `slot`'s set 2 (the map and the light) for the lit draws of
    /// the main scope: it stays bound while the pass binds its pipelines and sets 0 and 1,
    /// all through the same pipeline layout.
    fn bind_shadow_set(&self, cmd: vk::CommandBuffer, slot: usize) {
        let Some(maps) = &self.shadows else { return };
        // SAFETY: cmd is recording; the set and layout outlive the submission.
        unsafe {
            self.ctx.device.cmd_bind_descriptor_sets(
                cmd,
                vk::PipelineBindPoint::GRAPHICS,
                self.pass.pipeline_layout(),
                2,
                &[maps.set(slot)],
                &[],
            );
        }
    }

    /// Whether frames carry motion vectors ([`Renderer::new_with_motion`]).
    pub fn motion_format(&self) -> Option<MotionFormat> {
        self.motion.as_ref().map(|m| m.format)
    }

    /// Forgets the previous pose and camera: the next frame has zero motion (a cut).
    pub fn reset_motion(&mut self) {
        self.pass.reset_motion();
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

    /// The skinning pass this harness draws with.
    pub fn pass(&self) -> &SkinPass {
        &self.pass
    }

    /// The offscreen target's size in pixels.
    pub fn extent(&self) -> vk::Extent2D {
        self.target.extent()
    }

    /// Re-creates the offscreen target (and each frame's read-back buffer) at `width × height`,
    /// for a window that was resized. A one-time step: waits for the device; frames in flight
    /// are dropped. The pipelines stay: viewport and scissor are dynamic state.
    pub fn resize(&mut self, width: u32, height: u32) -> Result<()> {
        let extent = self.target.extent();
        if extent.width == width && extent.height == height {
            return Ok(());
        }
        self.drop_in_flight()?;
        let samples = match self.target.samples() {
            vk::SampleCountFlags::TYPE_1 => 1,
            _ => 4,
        };
        let motion = self.target.motion_format();
        let target = Target::with_motion(&mut self.ctx, width, height, samples, motion)?;
        std::mem::replace(&mut self.target, target)
            .destroy(&self.ctx.device, &mut self.ctx.allocator);
        let size = self.target.readback_size();
        for (i, frame) in self.frames.iter_mut().enumerate() {
            frame.resize_readback(&self.ctx.device, &mut self.ctx.allocator, i, size)?;
        }
        if let Some(m) = &mut self.motion {
            let size = self.target.motion_readback_size();
            m.resize(&mut self.ctx, FRAMES_IN_FLIGHT, size)?;
        }
        // The shadow map follows the picture (a window made larger gets the finer map it
        // would have been made with), unless set_shadow_map_size chose its side.
        if !self.shadow_size_set {
            self.remake_shadow_maps(shadow::shadow_map_size(width, height))?;
        }
        Ok(())
    }

    /// Switches between clay and joint colours from the next frame on (a push constant).
    pub fn set_color_mode(&mut self, color: ColorMode) {
        self.pass.set_color_mode(color);
    }

    /// The colour mode in use.
    pub fn color_mode(&self) -> ColorMode {
        self.pass.color_mode()
    }

    /// Uploads (or, with `None`, removes) the bones overlay: a line list, two points per bone,
    /// each a [`SkinVertex`] in its joint's space, skinned by the same joint palette as the mesh
    /// (`Skinning::Gpu` only). A one-time upload: waits for the device. Shown with
    /// [`Renderer::show_bones`].
    pub fn set_bones(&mut self, lines: Option<&[SkinVertex]>) -> Result<()> {
        self.drop_in_flight()?;
        self.pass.set_bones(&mut self.ctx.allocator, lines)
    }

    /// Draws the bones overlay (when one was uploaded) from the next frame on.
    pub fn show_bones(&mut self, show: bool) {
        self.pass.show_bones(show);
    }

    /// The normal path in use (chosen automatically unless forced).
    pub fn normal_mode(&self) -> NormalMode {
        self.pass.normal_mode()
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
        self.pass.max_joints()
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
        self.drop_in_flight()?;
        self.pass
            .upload_mesh(&mut self.ctx.allocator, vertices, indices, joint_count)
    }

    /// Uploads the mesh's vertices for the blended modes once (see [`SkinPass::upload_blend`]):
    /// bind-space vertices with four weighted joints, one per vertex of `upload_mesh`, and
    /// every joint's inverse bind matrix. Waits for the device; frames in flight are dropped.
    pub fn upload_blend(
        &mut self,
        vertices: &[BlendVertex],
        joint_from_bind: &[Mat4],
    ) -> Result<()> {
        self.drop_in_flight()?;
        self.pass
            .upload_blend(&mut self.ctx.allocator, vertices, joint_from_bind)
    }

    /// [`Renderer::upload_blend`] with eight influences a vertex, for `Skinning::Compute`
    /// (see [`SkinPass::upload_blend8`]). Waits for the device; frames in flight are dropped.
    pub fn upload_blend8(
        &mut self,
        vertices: &[BlendVertex],
        second: &[super::pass::SecondInfluences],
        joint_from_bind: &[Mat4],
    ) -> Result<()> {
        self.drop_in_flight()?;
        self.pass
            .upload_blend8(&mut self.ctx.allocator, vertices, second, joint_from_bind)
    }

    /// Passes over the skinned figure per frame (at least 1; the benchmark's `--passes`).
    /// Pass 1 is the picture. With shadows ([`RendererOptions::shadows`]) pass 2 is the key
    /// light's shadow map (drawn anyway), and passes 3 to N are further depth-only draws of the
    /// figure into the same map (`SkinPass::record_depth` again, or
    /// `SkinPass::record_shadow_raster` with [`shadow::ShadowRaster::Compute`]: the vertex work
    /// of a depth pre-pass or of more shadow cascades). Without shadows there is no depth-only target:
    /// passes 2 to N redraw the picture's pipeline, rejected by the depth test. The vertex path
    /// skins in each pass; the compute path skins once ([`SkinPass::record_skinning`]) and
    /// every pass reads the skin cache.
    pub fn set_passes(&mut self, passes: u32) {
        self.passes = passes.max(1);
    }

    /// Chooses rigid, linear or dual quaternion skinning from the next frame on (the blended
    /// modes after [`Renderer::upload_blend`]).
    pub fn set_blend(&mut self, mode: BlendMode) -> Result<()> {
        self.pass.set_blend(mode)
    }

    /// The blend mode in use.
    pub fn blend(&self) -> BlendMode {
        self.pass.blend()
    }

    /// Sets (or, with `None`, removes) the ground plane drawn under the figure. A one-time
    /// upload: waits for the device; frames in flight are dropped.
    pub fn set_ground(&mut self, ground: Option<&Ground>) -> Result<()> {
        if self.ground.as_ref().map(|g| &g.ground) == ground {
            return Ok(());
        }
        // The frames in flight may read the old quad: waited for, then it goes.
        self.drop_in_flight()?;
        let ctx = &mut self.ctx;
        if let Some(old) = self.ground.take() {
            old.destroy(&ctx.device, &mut ctx.allocator);
        }
        let Some(ground) = ground else { return Ok(()) };
        let vertices = ground.corners().map(|p| SkinVertex {
            position: p.to_array(),
            joint: GROUND_JOINT,
        });
        let v = buffer::upload(
            &ctx.device,
            &mut ctx.allocator,
            ctx.queue,
            self.command_pool,
            "ground vertices",
            &vertices,
            vk::BufferUsageFlags::VERTEX_BUFFER,
            (
                vk::PipelineStageFlags2::VERTEX_ATTRIBUTE_INPUT,
                vk::AccessFlags2::VERTEX_ATTRIBUTE_READ,
            ),
        )?;
        let i = buffer::upload(
            &ctx.device,
            &mut ctx.allocator,
            ctx.queue,
            self.command_pool,
            "ground indices",
            &[0u32, 1, 2, 0, 2, 3],
            vk::BufferUsageFlags::INDEX_BUFFER,
            (
                vk::PipelineStageFlags2::INDEX_INPUT,
                vk::AccessFlags2::INDEX_READ,
            ),
        );
        match i {
            Ok(i) => {
                self.ground = Some(GroundQuad {
                    vertices: v,
                    indices: i,
                    ground: *ground,
                });
                Ok(())
            }
            Err(e) => {
                v.destroy(&ctx.device, &mut ctx.allocator);
                Err(e)
            }
        }
    }

    /// Records the checker ground (if set) with the pass's world-space pipeline: `like_first`
    /// culls it as the pass culls its first mesh (so a closed figure's picture is what it was
    /// before two-sided drawing existed). Returns the draw calls (0 or 1).
    fn record_ground(&self, cmd: vk::CommandBuffer, camera: &Camera, like_first: bool) -> u32 {
        let Some(g) = &self.ground else { return 0 };
        // The slot being recorded (counted when it is submitted): its motion block, if any.
        let slot = (self.frames_submitted % FRAMES_IN_FLIGHT as u64) as usize;
        self.pass.record_world(
            cmd,
            slot,
            g.mesh(),
            &camera.view_for(self.pass.depth_convention()),
            &camera.lighting(),
            g.ground.cell,
            like_first,
        )
    }

    /// The ground's checker cell (1 without a ground).
    fn ground_cell(&self) -> f32 {
        self.ground.as_ref().map_or(1.0, |g| g.ground.cell)
    }

    /// Waits for every frame in flight and forgets it (its picture is not read).
    fn drop_in_flight(&mut self) -> Result<()> {
        for f in &mut self.frames {
            f.wait(&self.ctx.device)?;
            f.pending = None;
        }
        Ok(())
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
        self.frame(
            |pose| pose.extend_from_slice(joints),
            camera,
            read_back,
            None,
        )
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
        self.frame(
            |pose| pose.extend_from_slice(joints),
            camera,
            read_back,
            Some(swapchain),
        )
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

    /// **One whole frame, top to bottom.** `pose` pushes the frame's world_from_joint matrices
    /// (one per joint of `upload_mesh`: the hierarchy walk's output, in the mesh's frame) into
    /// the vector it is given. Returns the frame [`FRAMES_IN_FLIGHT`] back if it was still to be
    /// collected (with its picture, if it was submitted with `read_back`). A window frame
    /// (`swapchain`) is also blitted onto the acquired swapchain image.
    pub fn frame(
        &mut self,
        pose: impl FnOnce(&mut Vec<Mat4>),
        camera: &Camera,
        read_back: bool,
        swapchain: Option<&SwapchainImage>,
    ) -> Result<Option<FinishedFrame>> {
        // POI 15: the per-frame path in one place, in the order the GPU sees it.
        // 1. Wait for this frame slot: the GPU must be done with the frame that last used it
        //    (its fence), before its palette and command buffer are rewritten. Collect it.
        let slot = (self.frames_submitted % FRAMES_IN_FLIGHT as u64) as usize;
        let finished = self.collect(slot)?;

        // 2. Pose: every joint's world matrix at this frame (the hierarchy walk, src/anim/pose.rs).
        self.pose.clear();
        pose(&mut self.pose);

        // 3. Palette write: joints × 64 bytes into this slot's mapped storage buffer
        //    (src/gpu/pass/palette.rs). No copy command and no barrier: the submit below makes
        //    host writes visible to the GPU.
        let mut bytes_written =
            self.pass
                .write_palette(&mut self.ctx.allocator, slot, &self.pose)?;
        // 3b. Motion vectors: the camera the frame before had, into this slot (gpu::motion).
        if self.motion.is_some() {
            let e = self.target.extent();
            let viewport = [0.0, 0.0, e.width as f32, e.height as f32];
            let view = camera.view_for(self.pass.depth_convention());
            bytes_written += self.pass.write_motion_view(slot, &view, viewport)?;
        }

        // 4. Begin the slot's command buffer (reset: its last submission is done, step 1).
        let cmd = self.frames[slot].begin_commands(&self.ctx.device)?;

        // 4b. The compute path's dispatches (skin once, then the facet normals), outside any
        //     rendering scope and before every draw that reads the skin cache; a no-op on the
        //     other paths (src/gpu/pass/compute.rs).
        if let Err(e) = self.pass.record_skinning(cmd, slot) {
            self.frames[slot].abandon_commands(&self.ctx.device);
            return Err(e);
        }

        // 4c. With shadows: the key light's shadow map, in a rendering scope of its own before
        //     the picture's (src/gpu/shadow.rs: the light's fit, the barriers hazard by hazard).
        let (light_bytes, shadow_draws) = match self.record_shadow_map(cmd, slot, camera, true) {
            Ok(n) => n,
            Err(e) => {
                self.frames[slot].abandon_commands(&self.ctx.device);
                return Err(e);
            }
        };
        let bytes_written = bytes_written + light_bytes;
        let device = &self.ctx.device;
        let (frame, target) = (&self.frames[slot], &self.target);

        // 5. Barriers: colour and depth into attachment layouts, after the last frame's
        //    attachment writes, copy and blit out of them (src/gpu/target.rs, hazard by hazard).
        target.to_attachments(device, cmd);

        // 6. Begin rendering: clear colour and depth, set the viewport and scissor; with
        //    shadows, bind the map for the lit draws (set 2).
        target.begin_rendering(device, cmd);
        self.bind_shadow_set(cmd, slot);

        // 7. The draws, inside our rendering scope: the pass's figure (src/gpu/pass/record.rs),
        //    our checker ground, then the pass's bones overlay (seen through both).
        let (view, lights) = (
            camera.view_for(self.pass.depth_convention()),
            camera.lighting(),
        );
        let drawn = self
            .pass
            .record_mesh(cmd, slot, MeshId::FIRST, &view, &lights)
            .and_then(|mut figure| {
                // Without a shadow map, passes 2 to N redraw the picture depth-rejected (with
                // one, they went into the map: record_shadow_map).
                let redraws = if self.shadows.is_some() {
                    1
                } else {
                    self.passes
                };
                for _ in 1..redraws {
                    figure += self
                        .pass
                        .record_mesh(cmd, slot, MeshId::FIRST, &view, &lights)?;
                }
                let ground = self.record_ground(cmd, camera, true);
                let bones = self.pass.record_bones(cmd, slot, &view, &lights)?;
                Ok(shadow_draws + figure + ground + bones)
            });

        // 8. End rendering (always, so that a failed record still leaves a well-formed buffer).
        target.end_rendering(device, cmd);
        let draw_calls = match drawn {
            Ok(n) => n,
            Err(e) => {
                frame.abandon_commands(device);
                return Err(e);
            }
        };

        // 9. Copy out: the picture into the slot's read-back buffer, and for a window onto the
        //    acquired swapchain image; then the last timestamp and the end of the buffer.
        if read_back {
            target.copy_to(device, cmd, frame.readback_buffer());
            if let Some(m) = &self.motion {
                target.copy_motion_to(device, cmd, m.buffers[slot].buffer());
            }
        }
        if let Some(s) = swapchain {
            target.blit_to(device, cmd, s.image, s.extent, read_back);
        }
        frame.end_commands(device)?;

        // 10. Submit: the fence signals when the GPU is done; a window frame waits for the
        //     swapchain image and signals its present semaphore (src/gpu/frame.rs).
        self.submit(slot, bytes_written, draw_calls, read_back, false, swapchain)?;
        Ok(finished)
    }

    /// Makes the crowd pass (replacing an earlier one) for this renderer's target: see
    /// [`CrowdPass::new`]. A one-time step: waits for the device, and collects the frames still
    /// in flight and drops them (pictures included: call [`Renderer::finish`] first to keep them).
    pub fn set_crowd(&mut self, setup: &CrowdSetup) -> Result<()> {
        if self.motion.is_some() {
            return Err(Error::Usage(
                "the crowd draws no motion vectors: make the renderer with Renderer::new".into(),
            ));
        }
        self.wait_idle()?;
        // Pending crowd frames would read their counts from the new pass: collect them first.
        self.finish()?;
        if let Some(old) = self.crowd.take() {
            old.destroy(&mut self.ctx.allocator);
        }
        let options = self.pass_options.clone();
        let (host, allocator) = PassDevice::from_context(&mut self.ctx);
        self.crowd = Some(CrowdPass::new(&host, allocator, &options, setup)?);
        Ok(())
    }

    /// The crowd pass, if [`Renderer::set_crowd`] made one (to change its culling and levels of
    /// detail).
    pub fn crowd_mut(&mut self) -> Option<&mut CrowdPass> {
        self.crowd.as_mut()
    }

    /// The crowd pass, if [`Renderer::set_crowd`] made one.
    pub fn crowd(&self) -> Option<&CrowdPass> {
        self.crowd.as_ref()
    }

    /// **One crowd frame, top to bottom**: [`Renderer::frame`] for the crowd. `write` writes the
    /// frame's members (and on the palettes path their palettes) into the slot it is given and
    /// returns the bytes written; then the culling is recorded before rendering, the ground and
    /// the crowd's indirect draws inside it. The [`FinishedFrame`]'s stats carry the culling's
    /// counts.
    pub fn crowd_frame(
        &mut self,
        write: impl FnOnce(&mut CrowdPass, usize) -> Result<u64>,
        camera: &Camera,
        read_back: bool,
        swapchain: Option<&SwapchainImage>,
    ) -> Result<Option<FinishedFrame>> {
        if self.crowd.is_none() {
            return Err(Error::Usage("crowd_frame before set_crowd".into()));
        }
        let slot = (self.frames_submitted % FRAMES_IN_FLIGHT as u64) as usize;
        let finished = self.collect(slot)?;
        let crowd = self
            .crowd
            .as_mut()
            .ok_or_else(|| Error::Usage("crowd_frame before set_crowd".into()))?;
        let bytes_written = write(crowd, slot)?;
        let cmd = self.frames[slot].begin_commands(&self.ctx.device)?;
        let crowd = self
            .crowd
            .as_ref()
            .ok_or_else(|| Error::Usage("crowd_frame before set_crowd".into()))?;
        // The steps of Renderer::frame, with the culling before rendering (compute work cannot
        // run inside a rendering scope).
        let device = &self.ctx.device;
        if let Err(e) = crowd.prepare(cmd, slot, camera, self.target.extent().height) {
            self.frames[slot].abandon_commands(device);
            return Err(e);
        }
        // With shadows, the members' shadow map, after the culling (the depth draws are the
        // same indirect draws, and prepare's barrier covers them too).
        let (light_bytes, shadow_draws) = match self.record_shadow_map(cmd, slot, camera, false) {
            Ok(n) => n,
            Err(e) => {
                self.frames[slot].abandon_commands(&self.ctx.device);
                return Err(e);
            }
        };
        let bytes_written = bytes_written + light_bytes;
        let crowd = self
            .crowd
            .as_ref()
            .ok_or_else(|| Error::Usage("crowd_frame before set_crowd".into()))?;
        let device = &self.ctx.device;
        let (frame, target) = (&self.frames[slot], &self.target);
        target.to_attachments(device, cmd);
        target.begin_rendering(device, cmd);
        self.bind_shadow_set(cmd, slot);
        let ground = self.record_ground(cmd, camera, false);
        if let Some(maps) = &self.shadows {
            crowd.bind_shadow_set(cmd, maps.set(slot));
        }
        let drawn = crowd
            .record(cmd, slot, camera, self.ground_cell())
            .map(|members| shadow_draws + ground + members);
        target.end_rendering(device, cmd);
        let draw_calls = match drawn {
            Ok(n) => n,
            Err(e) => {
                frame.abandon_commands(device);
                return Err(e);
            }
        };
        if read_back {
            target.copy_to(device, cmd, frame.readback_buffer());
        }
        if let Some(s) = swapchain {
            target.blit_to(device, cmd, s.image, s.extent, read_back);
        }
        frame.end_commands(device)?;
        self.submit(slot, bytes_written, draw_calls, read_back, true, swapchain)?;
        Ok(finished)
    }

    /// The world positions of the first `members` members of `instances` at level of detail 0,
    /// as the crowd's vertex shader computes them (drawn once, without culling, the rasterizer
    /// off): the test of the GPU crowd against [`crate::crowd::Crowd::palette_at`]. On the
    /// palettes path, `palettes` are the members' palettes ([`CrowdPass::write_palettes`]). The
    /// frames still in flight are collected first and dropped, as by [`Renderer::set_crowd`].
    pub fn crowd_capture(
        &mut self,
        instances: &[Instance],
        palettes: Option<&[Mat4]>,
        camera: &Camera,
    ) -> Result<Vec<Vec<Vec3>>> {
        // Collect everything in flight: slot 0 is rewritten.
        self.finish()?;
        let crowd = self
            .crowd
            .as_mut()
            .ok_or_else(|| Error::Usage("crowd_capture before set_crowd".into()))?;
        crowd.write_instances(0, instances)?;
        if let Some(p) = palettes {
            crowd.write_palettes(0, p)?;
        }
        let members = instances.len();
        let size = crowd.capture_size(members)?;
        let vertices = crowd.lod_sizes()[0].0;
        let ctx = &mut self.ctx;
        let out = Buffer::new(
            &ctx.device,
            &mut ctx.allocator,
            "crowd capture",
            size,
            vk::BufferUsageFlags::STORAGE_BUFFER,
            MemoryLocation::GpuToCpu,
        )?;
        let device = &ctx.device;
        let target = &self.target;
        let mut recorded = Ok(());
        let submitted = buffer::one_time_submit(device, ctx.queue, self.command_pool, |cmd| {
            target.begin(device, cmd);
            recorded = crowd.record_capture(cmd, 0, members, camera, &out);
            target.end(device, cmd, None);
            let written = (
                vk::PipelineStageFlags2::VERTEX_SHADER,
                vk::AccessFlags2::SHADER_STORAGE_WRITE,
            );
            buffer::barrier_to_host(device, cmd, out.buffer(), written);
        });
        let result = submitted
            .and(recorded)
            .and_then(|()| Ok(decode_capture(out.mapped()?, members, vertices)));
        out.destroy(&ctx.device, &mut ctx.allocator);
        result
    }

    /// Submits slot `slot`'s recorded frame with its stats (`crowd`: a crowd frame, whose
    /// culling counts are read when it is collected) and counts it.
    fn submit(
        &mut self,
        slot: usize,
        bytes_written: u64,
        draw_calls: u32,
        read_back: bool,
        crowd: bool,
        swapchain: Option<&SwapchainImage>,
    ) -> Result<()> {
        let stats = FrameStats {
            frame: self.frames_submitted,
            bytes_written,
            draw_calls,
            gpu_ms: None,
            crowd: None,
        };
        let pending = Pending {
            read_back,
            stats,
            crowd,
        };
        self.frames[slot].submit(&self.ctx.device, self.ctx.queue, pending, swapchain)?;
        self.frames_submitted += 1;
        Ok(())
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
        if pending.crowd {
            if let Some(c) = &self.crowd {
                stats.crowd = Some(c.counts(slot)?);
            }
        }
        let image = if pending.read_back {
            Some(self.target.to_image(frame.readback()?)?)
        } else {
            None
        };
        let motion = match (&self.motion, pending.read_back) {
            (Some(m), true) => {
                let e = self.target.extent();
                Some(
                    m.format
                        .decode(e.width, e.height, m.buffers[slot].mapped()?)?,
                )
            }
            _ => None,
        };
        self.last = Some(stats);
        Ok(Some(FinishedFrame {
            stats,
            image,
            motion,
        }))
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

    /// Frames submitted, the last collected frame's stats, and the mesh's size.
    pub fn stats(&self) -> Stats {
        let (vertices, triangles, joints) = self.pass.mesh_size();
        Stats {
            frames_submitted: self.frames_submitted,
            last: self.last,
            vertices,
            triangles,
            joints,
            normals: self.pass.normal_mode(),
            skinning: self.pass.skinning(),
            blend: self.pass.blend(),
            palette_bytes: self.pass.palette_bytes(self.pass.blend()),
        }
    }

    /// The parts the capture harness (`gpu::capture`) works with.
    pub(crate) fn capture_parts(
        &mut self,
    ) -> (
        &mut Context,
        vk::CommandPool,
        &Target,
        &mut SkinPass,
        &Frame,
    ) {
        (
            &mut self.ctx,
            self.command_pool,
            &self.target,
            &mut self.pass,
            &self.frames[0],
        )
    }

    /// Waits for the GPU, then destroys everything in reverse creation order, the context last.
    pub fn destroy(self) {
        let Renderer {
            mut ctx,
            command_pool,
            target,
            pass,
            frames,
            crowd,
            ground,
            shadows,
            motion,
            ..
        } = self;
        // SAFETY: after this, nothing is in flight.
        unsafe {
            let _ = ctx.device.device_wait_idle();
        }
        for f in frames.into_iter().rev() {
            f.destroy(&ctx.device, &mut ctx.allocator, command_pool);
        }
        // SAFETY: every command buffer from the pool was freed or finished.
        unsafe { ctx.device.destroy_command_pool(command_pool, None) };
        if let Some(c) = crowd {
            c.destroy(&mut ctx.allocator);
        }
        if let Some(g) = ground {
            g.destroy(&ctx.device, &mut ctx.allocator);
        }
        if let Some(s) = shadows {
            s.destroy(&ctx.device, &mut ctx.allocator);
        }
        if let Some(m) = motion {
            m.destroy(&mut ctx);
        }
        pass.destroy(&mut ctx.allocator);
        target.destroy(&ctx.device, &mut ctx.allocator);
        ctx.destroy();
    }
}
