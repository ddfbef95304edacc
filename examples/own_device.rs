//! Bring your own device: this program is the engine. It makes its own Vulkan instance, device,
//! queue, allocator, attachments (a colour target, a second colour target beside it, a
//! depth-stencil target), command buffers and fences — two frames in flight — and vkskin's
//! [`SkinPass`] records the skinned figure inside the program's own `vkCmdBeginRendering`,
//! thirty frames of the walk: the first half with linear blend skinning, the second with dual
//! quaternions. The pictures are then checked: the figure is where the camera puts it, the
//! corners are the clear colour, and the second colour target is untouched (the pass draws
//! into attachment 0 only).
//!
//! ```sh
//! cargo run --release --example own_device [-- picture.png]
//! ```
//!
//! Validation (`VK_LAYER_KHRONOS_validation`, with synchronization validation) is on in debug
//! builds and with `VKSKIN_VALIDATION=1`; any WARNING or ERROR message fails the run. Exit code 0:
//! the pictures are right; 1: they are not, or validation spoke; 2: something failed on the way.
//!
//! Read [`run`] top to bottom: CPU half, instance and device, attachments, per-frame objects,
//! the pass, the frame loop, teardown. [`record`] is one frame's command buffer.

use std::ffi::c_void;
use std::process::ExitCode;
use std::sync::atomic::{AtomicUsize, Ordering};

use ash::vk;
use glam::Vec3;
use gpu_allocator::vulkan::AllocatorCreateDesc;
use gpu_allocator::vulkan::{Allocation, AllocationCreateDesc, AllocationScheme, Allocator};
use gpu_allocator::MemoryLocation;
use vkskin::gpu::{Camera, DepthConvention, DeviceFeatures, PassDevice, PassOptions, SkinPass};
use vkskin::mesh::blend::BlendMode;
use vkskin::rig::{Rig, RigOptions};

const WIDTH: u32 = 256;
const HEIGHT: u32 = 192;
const COLOR_FORMAT: vk::Format = vk::Format::R8G8B8A8_SRGB;
/// The second colour target: what an engine keeps beside the picture (an ID or a G-buffer
/// target). The pass leaves it alone.
const SECOND_FORMAT: vk::Format = vk::Format::R8G8B8A8_UNORM;
/// Cleared to black, so every pixel the pass drew is told apart from the background.
const CLEAR: [f32; 4] = [0.0, 0.0, 0.0, 1.0];
/// The second target's clear colour, which must survive the pass: (64, 128, 192, 255).
const SECOND_CLEAR: [f32; 4] = [64.0 / 255.0, 128.0 / 255.0, 192.0 / 255.0, 1.0];
const FRAMES_IN_FLIGHT: usize = 2;
/// Frames drawn: the first half linear, the second dual quaternion.
const FRAMES: usize = 30;

type Error = Box<dyn std::error::Error>;

/// WARNING and ERROR messages of the validation layer.
static MESSAGES: AtomicUsize = AtomicUsize::new(0);

unsafe extern "system" fn on_message(
    severity: vk::DebugUtilsMessageSeverityFlagsEXT,
    _types: vk::DebugUtilsMessageTypeFlagsEXT,
    data: *const vk::DebugUtilsMessengerCallbackDataEXT<'_>,
    _user: *mut c_void,
) -> vk::Bool32 {
    use vk::DebugUtilsMessageSeverityFlagsEXT as S;
    if severity.intersects(S::WARNING | S::ERROR) {
        MESSAGES.fetch_add(1, Ordering::SeqCst);
        // SAFETY: the layer passes a valid callback-data struct for the call's duration.
        let text = unsafe { (*data).message_as_c_str() }
            .map(|m| m.to_string_lossy().into_owned())
            .unwrap_or_default();
        eprintln!("validation: {text}");
    }
    vk::FALSE
}

#[allow(dead_code)] // main is not used where tests/gpu_host.rs compiles this file as a module
fn main() -> ExitCode {
    let validation = match std::env::var("VKSKIN_VALIDATION").as_deref() {
        Ok("1") => true,
        Ok("0") => false,
        _ => cfg!(debug_assertions),
    };
    let options = HostOptions {
        validation,
        ..HostOptions::default()
    };
    let run = match run(&options) {
        Ok(run) => run,
        Err(e) => {
            eprintln!("own_device: {e}");
            return ExitCode::from(2);
        }
    };
    if let Some(path) = std::env::args().nth(1) {
        if let Err(e) = run.pictures[run.pictures.len() - 1].0.save(&path) {
            eprintln!("own_device: {path}: {e}");
            return ExitCode::from(2);
        }
        println!("wrote {path}");
    }
    let problems = run.problems();
    for p in &problems {
        eprintln!("own_device: {p}");
    }
    if !problems.is_empty() {
        return ExitCode::from(1);
    }
    println!(
        "own_device: the pass drew {FRAMES} frames, {FRAMES_IN_FLIGHT} in flight, linear then \
         dual quaternion, into this program's own frame ({:?} with stencil and a second colour \
         target; {} joints, {} triangles; validation {})",
        run.depth_stencil_format,
        run.joints,
        run.triangles,
        if validation { "on, silent" } else { "off" }
    );
    ExitCode::SUCCESS
}

/// What the host varies (tests/gpu_host.rs runs it several ways).
#[derive(Clone, Debug)]
pub struct HostOptions {
    pub validation: bool,
    /// The depth convention of the host's frame: the pass follows it.
    pub depth: DepthConvention,
    /// Make the pass's pipelines through a pipeline cache of the host's.
    pub pipeline_cache: bool,
}

impl Default for HostOptions {
    fn default() -> Self {
        HostOptions {
            validation: true,
            depth: DepthConvention::Standard,
            pipeline_cache: true,
        }
    }
}

/// What came out of a run.
pub struct HostRun {
    /// The last frame of each blend mode: (picture, second colour target, mode, frame).
    pub pictures: Vec<(image::RgbaImage, image::RgbaImage, BlendMode, usize)>,
    /// Where the hips (joint 0) land in each of `pictures`, in pixels.
    pub hips: Vec<(u32, u32)>,
    /// Validation WARNING and ERROR messages.
    pub messages: usize,
    /// Bytes in the host's pipeline cache after the pass made its pipelines (0 without one).
    pub cache_bytes: usize,
    pub depth_stencil_format: vk::Format,
    pub joints: usize,
    pub triangles: usize,
}

impl HostRun {
    /// What is wrong with the pictures, one sentence each; empty when they are right.
    pub fn problems(&self) -> Vec<String> {
        let mut out = Vec::new();
        for ((picture, second, mode, frame), &(hx, hy)) in self.pictures.iter().zip(&self.hips) {
            let name = format!("frame {frame} ({})", mode.name());
            let drawn = picture.pixels().filter(|p| p.0[..3] != [0, 0, 0]).count();
            if drawn < (WIDTH * HEIGHT / 50) as usize {
                out.push(format!(
                    "{name}: only {drawn} pixels differ from the clear colour"
                ));
            }
            // Clay is warm: red well above blue.
            let hip = picture.get_pixel(hx.min(WIDTH - 1), hy.min(HEIGHT - 1)).0;
            if (hip[0] as i32) < hip[2] as i32 + 25 {
                out.push(format!(
                    "{name}: the pixel at the hips ({hx}, {hy}) is {hip:?}, not clay"
                ));
            }
            let corners = [
                (0, 0),
                (WIDTH - 1, 0),
                (0, HEIGHT - 1),
                (WIDTH - 1, HEIGHT - 1),
            ];
            if let Some((x, y)) = corners
                .into_iter()
                .find(|&(x, y)| picture.get_pixel(x, y).0[..3] != [0, 0, 0])
            {
                out.push(format!("{name}: corner ({x}, {y}) is not the clear colour"));
            }
            if let Some(p) = second.pixels().find(|p| p.0 != [64, 128, 192, 255]) {
                out.push(format!(
                    "{name}: the second colour target was written ({:?}): the pass must leave it",
                    p.0
                ));
            }
        }
        if self.messages > 0 {
            out.push(format!("{} validation messages", self.messages));
        }
        out
    }
}

/// An image with one view, in memory from the program's allocator.
struct Image {
    image: vk::Image,
    view: vk::ImageView,
    allocation: Allocation,
}

fn make_image(
    device: &ash::Device,
    allocator: &mut Allocator,
    format: vk::Format,
    usage: vk::ImageUsageFlags,
    aspect: vk::ImageAspectFlags,
) -> Result<Image, Error> {
    let info = vk::ImageCreateInfo::default()
        .image_type(vk::ImageType::TYPE_2D)
        .format(format)
        .extent(vk::Extent3D {
            width: WIDTH,
            height: HEIGHT,
            depth: 1,
        })
        .mip_levels(1)
        .array_layers(1)
        .samples(vk::SampleCountFlags::TYPE_1)
        .usage(usage);
    // SAFETY: a valid create-info; destroyed at the end of `run`.
    let image = unsafe { device.create_image(&info, None) }?;
    // SAFETY: just created.
    let requirements = unsafe { device.get_image_memory_requirements(image) };
    let allocation = allocator.allocate(&AllocationCreateDesc {
        name: "own_device image",
        requirements,
        location: MemoryLocation::GpuOnly,
        linear: false,
        allocation_scheme: AllocationScheme::GpuAllocatorManaged,
    })?;
    // SAFETY: the allocation meets the image's requirements.
    unsafe { device.bind_image_memory(image, allocation.memory(), allocation.offset()) }?;
    let range = vk::ImageSubresourceRange::default()
        .aspect_mask(aspect)
        .level_count(1)
        .layer_count(1);
    let view_info = vk::ImageViewCreateInfo::default()
        .image(image)
        .view_type(vk::ImageViewType::TYPE_2D)
        .format(format)
        .subresource_range(range);
    // SAFETY: the image is bound to memory.
    let view = unsafe { device.create_image_view(&view_info, None) }?;
    Ok(Image {
        image,
        view,
        allocation,
    })
}

/// One frame in flight's own objects: its command buffer, the fence its submit signals, and
/// the buffer both colour targets are copied into for the host to read.
struct FrameSlot {
    cmd: vk::CommandBuffer,
    fence: vk::Fence,
    readback: vk::Buffer,
    memory: Allocation,
    /// The frame last submitted from this slot, and its blend mode.
    pending: Option<(usize, BlendMode)>,
}

/// Bytes of one colour target (4 bytes a pixel); the read-back buffer holds two.
const TARGET_BYTES: u64 = (WIDTH * HEIGHT * 4) as u64;

/// The whole host: see the module docs.
pub fn run(options: &HostOptions) -> Result<HostRun, Error> {
    // --- The CPU half: the walk on the mannequin, through vkskin's Rig. ----------------------
    let file = concat!(env!("CARGO_MANIFEST_DIR"), "/examples/walk.bvh");
    let rig = Rig::load(std::path::Path::new(file), &RigOptions::default())?;
    let linear = rig.blend_vertices(BlendMode::Linear)?;
    // The clip's frames spread over the thirty frames drawn.
    let clip_frame = |frame: usize| frame * rig.clip().frame_count().max(1) / FRAMES;
    // A camera that frames the whole walk, so that every frame's figure is inside the picture.
    let mut palette = Vec::new();
    let (mut min, mut max) = (Vec3::INFINITY, Vec3::NEG_INFINITY);
    for frame in 0..FRAMES {
        rig.palette_at_frame(clip_frame(frame), &mut palette);
        // The box that holds every vertex in both modes drawn (linear and dual quaternions).
        let modes = [BlendMode::Linear, BlendMode::DualQuat];
        if let Some((lo, hi)) = rig.figure_box(&palette, &modes) {
            (min, max) = (min.min(lo), max.max(hi));
        }
    }
    let camera = Camera::frame_box(min, max, Vec3::Y, WIDTH as f32 / HEIGHT as f32);

    // --- The program's own Vulkan: instance, device, queue, allocator. --------------------
    // SAFETY: loading the system's libvulkan.
    let entry = unsafe { ash::Entry::load() }?;
    let app = vk::ApplicationInfo::default()
        .application_name(c"own_device")
        .api_version(vk::API_VERSION_1_3);
    let layers = [c"VK_LAYER_KHRONOS_validation".as_ptr()];
    let extensions = [ash::ext::debug_utils::NAME.as_ptr()];
    let enabled = [vk::ValidationFeatureEnableEXT::SYNCHRONIZATION_VALIDATION];
    let mut features = vk::ValidationFeaturesEXT::default().enabled_validation_features(&enabled);
    let mut messenger_info = vk::DebugUtilsMessengerCreateInfoEXT::default()
        .message_severity(
            vk::DebugUtilsMessageSeverityFlagsEXT::WARNING
                | vk::DebugUtilsMessageSeverityFlagsEXT::ERROR,
        )
        .message_type(
            vk::DebugUtilsMessageTypeFlagsEXT::GENERAL
                | vk::DebugUtilsMessageTypeFlagsEXT::VALIDATION
                | vk::DebugUtilsMessageTypeFlagsEXT::PERFORMANCE,
        )
        .pfn_user_callback(Some(on_message));
    let mut instance_info = vk::InstanceCreateInfo::default().application_info(&app);
    if options.validation {
        instance_info = instance_info
            .enabled_layer_names(&layers)
            .enabled_extension_names(&extensions)
            .push_next(&mut messenger_info)
            .push_next(&mut features);
    }
    let messages_before = MESSAGES.load(Ordering::SeqCst);
    // SAFETY: the create-info borrows locals that outlive the call.
    let instance = unsafe { entry.create_instance(&instance_info, None) }?;
    let debug = if options.validation {
        let loader = ash::ext::debug_utils::Instance::new(&entry, &instance);
        let info = vk::DebugUtilsMessengerCreateInfoEXT {
            p_next: std::ptr::null(),
            ..messenger_info
        };
        // SAFETY: a valid create-info; destroyed before the instance.
        let messenger = unsafe { loader.create_debug_utils_messenger(&info, None) }?;
        Some((loader, messenger))
    } else {
        None
    };

    // The first Vulkan 1.3 device with a graphics queue.
    // SAFETY: queries on a live instance.
    let (physical_device, queue_family) = unsafe { instance.enumerate_physical_devices() }?
        .into_iter()
        .find_map(|pd| {
            // SAFETY: queries on a physical device of this instance.
            let props = unsafe { instance.get_physical_device_properties(pd) };
            // SAFETY: as above.
            let queues = unsafe { instance.get_physical_device_queue_family_properties(pd) };
            let family = queues
                .iter()
                .position(|q| q.queue_flags.contains(vk::QueueFlags::GRAPHICS))?;
            (props.api_version >= vk::API_VERSION_1_3).then_some((pd, family as u32))
        })
        .ok_or("no Vulkan 1.3 device with a graphics queue")?;
    // SAFETY: a query on that device.
    let available = unsafe { instance.get_physical_device_features(physical_device) };
    let geometry_shader = available.geometry_shader == vk::TRUE;
    if available.independent_blend != vk::TRUE {
        return Err("the device lacks independentBlend (needed for a second colour target)".into());
    }
    // What the pass needs: Vulkan 1.3's dynamic rendering and synchronization2; a geometry
    // shader if there is one (flat normals in a geometry stage; derivatives otherwise); and,
    // with a second colour target, independentBlend (the pass writes attachment 0 only).
    let core = vk::PhysicalDeviceFeatures::default()
        .geometry_shader(geometry_shader)
        .independent_blend(true);
    let mut v13 = vk::PhysicalDeviceVulkan13Features::default()
        .dynamic_rendering(true)
        .synchronization2(true);
    let priorities = [1.0];
    let queues = [vk::DeviceQueueCreateInfo::default()
        .queue_family_index(queue_family)
        .queue_priorities(&priorities)];
    let device_info = vk::DeviceCreateInfo::default()
        .queue_create_infos(&queues)
        .enabled_features(&core)
        .push_next(&mut v13);
    // SAFETY: the create-info borrows locals that outlive the call.
    let device = unsafe { instance.create_device(physical_device, &device_info, None) }?;
    // SAFETY: the family was created with one queue.
    let queue = unsafe { device.get_device_queue(queue_family, 0) };
    let mut allocator = Allocator::new(&AllocatorCreateDesc {
        instance: instance.clone(),
        device: device.clone(),
        physical_device,
        debug_settings: Default::default(),
        buffer_device_address: false,
        allocation_sizes: Default::default(),
    })?;

    // --- The program's own attachments: colour, a second colour, depth-stencil. -------------
    // A depth-stencil format, as most engines have one (for outlines, portals, decals): the
    // pass must be made for its stencil aspect too. Every device has one of these two.
    let depth_stencil_ok = |f| {
        // SAFETY: a query on the physical device.
        unsafe { instance.get_physical_device_format_properties(physical_device, f) }
            .optimal_tiling_features
            .contains(vk::FormatFeatureFlags::DEPTH_STENCIL_ATTACHMENT)
    };
    let depth_format = [
        vk::Format::D24_UNORM_S8_UINT,
        vk::Format::D32_SFLOAT_S8_UINT,
    ]
    .into_iter()
    .find(|&f| depth_stencil_ok(f))
    .ok_or("neither D24_UNORM_S8_UINT nor D32_SFLOAT_S8_UINT is a depth-stencil format here")?;
    let colour_usage = vk::ImageUsageFlags::COLOR_ATTACHMENT | vk::ImageUsageFlags::TRANSFER_SRC;
    let color = make_image(
        &device,
        &mut allocator,
        COLOR_FORMAT,
        colour_usage,
        vk::ImageAspectFlags::COLOR,
    )?;
    let second = make_image(
        &device,
        &mut allocator,
        SECOND_FORMAT,
        colour_usage,
        vk::ImageAspectFlags::COLOR,
    )?;
    let depth = make_image(
        &device,
        &mut allocator,
        depth_format,
        vk::ImageUsageFlags::DEPTH_STENCIL_ATTACHMENT,
        vk::ImageAspectFlags::DEPTH | vk::ImageAspectFlags::STENCIL,
    )?;

    // --- Per frame in flight: command buffer, fence, read-back buffer. -------------------
    let pool_info = vk::CommandPoolCreateInfo::default()
        .flags(vk::CommandPoolCreateFlags::RESET_COMMAND_BUFFER)
        .queue_family_index(queue_family);
    // SAFETY: a valid create-info.
    let pool = unsafe { device.create_command_pool(&pool_info, None) }?;
    let mut slots = Vec::new();
    for _ in 0..FRAMES_IN_FLIGHT {
        let alloc = vk::CommandBufferAllocateInfo::default()
            .command_pool(pool)
            .level(vk::CommandBufferLevel::PRIMARY)
            .command_buffer_count(1);
        // SAFETY: a valid pool.
        let cmd = unsafe { device.allocate_command_buffers(&alloc) }?[0];
        // Signalled at birth, so the first wait on each slot returns at once.
        let info = vk::FenceCreateInfo::default().flags(vk::FenceCreateFlags::SIGNALED);
        // SAFETY: a valid create-info.
        let fence = unsafe { device.create_fence(&info, None) }?;
        let info = vk::BufferCreateInfo::default()
            .size(2 * TARGET_BYTES)
            .usage(vk::BufferUsageFlags::TRANSFER_DST);
        // SAFETY: a valid create-info.
        let readback = unsafe { device.create_buffer(&info, None) }?;
        let memory = allocator.allocate(&AllocationCreateDesc {
            name: "own_device read-back",
            // SAFETY: a buffer of this device.
            requirements: unsafe { device.get_buffer_memory_requirements(readback) },
            location: MemoryLocation::GpuToCpu,
            linear: true,
            allocation_scheme: AllocationScheme::GpuAllocatorManaged,
        })?;
        // SAFETY: the allocation meets the buffer's requirements.
        unsafe { device.bind_buffer_memory(readback, memory.memory(), memory.offset()) }?;
        slots.push(FrameSlot {
            cmd,
            fence,
            readback,
            memory,
            pending: None,
        });
    }
    let cache = if options.pipeline_cache {
        // SAFETY: a valid create-info (an empty cache).
        unsafe { device.create_pipeline_cache(&vk::PipelineCacheCreateInfo::default(), None) }?
    } else {
        vk::PipelineCache::null()
    };

    // --- vkskin's pass, made for this program's device, attachments and frames in flight. --
    let host = PassDevice {
        instance: &instance,
        physical_device,
        device: &device,
        queue,
        queue_family,
        features: DeviceFeatures {
            geometry_shader,
            independent_blend: true,
            ..DeviceFeatures::default()
        },
    };
    let mut pass = SkinPass::new(
        &host,
        &mut allocator,
        &PassOptions {
            color_formats: vec![COLOR_FORMAT, SECOND_FORMAT],
            depth_format,
            stencil_format: depth_format,
            depth: options.depth,
            pipeline_cache: cache,
            frames_in_flight: FRAMES_IN_FLIGHT,
            ..PassOptions::default()
        },
    )?;
    // One-time uploads: the joint-space vertices (rigid), then the bind-space blended ones.
    // They are submitted to our queue with a fence of the pass's own, before any frame.
    pass.upload_mesh(
        &mut allocator,
        rig.vertices(),
        rig.indices(),
        rig.joint_count(),
    )?;
    pass.upload_blend(&mut allocator, &linear, rig.joint_from_bind())?;

    // --- The frames: wait the slot's fence, write its palette, record, submit. -------------
    let mut pictures = Vec::new();
    let mut read = |slot: &mut FrameSlot| -> Result<(), Error> {
        if let Some((frame, mode)) = slot.pending.take() {
            let bytes = slot
                .memory
                .mapped_slice()
                .ok_or("the read-back buffer is not host-visible")?;
            let target = |i: u64| {
                let range = (i * TARGET_BYTES) as usize..((i + 1) * TARGET_BYTES) as usize;
                image::RgbaImage::from_raw(WIDTH, HEIGHT, bytes[range].to_vec())
                    .ok_or("short read-back")
            };
            pictures.push((target(0)?, target(1)?, mode, frame));
        }
        Ok(())
    };
    for frame in 0..FRAMES {
        let slot_index = frame % FRAMES_IN_FLIGHT;
        let slot = &mut slots[slot_index];
        // 1. The GPU is done with this slot's last frame: its palette, command buffer and
        //    read-back buffer may be rewritten.
        // SAFETY: a fence of this device.
        unsafe { device.wait_for_fences(&[slot.fence], true, u64::MAX) }?;
        read(slot)?;
        // SAFETY: waited on above, so not in use by a pending submit.
        unsafe { device.reset_fences(&[slot.fence]) }?;
        // 2. The pose: first half linear blend skinning, second half dual quaternions.
        let mode = if frame < FRAMES / 2 {
            BlendMode::Linear
        } else {
            BlendMode::DualQuat
        };
        if frame == FRAMES / 2 {
            // A one-time change while frames are in flight, as an engine streams a mesh in:
            // the pass does not wait for the device; it keeps the buffers it replaces until
            // every frame slot has come round again (our fences say when).
            pass.upload_blend(&mut allocator, &linear, rig.joint_from_bind())?;
        }
        pass.set_blend(mode)?;
        rig.palette_at_frame(clip_frame(frame), &mut palette);
        pass.write_palette(&mut allocator, slot_index, &palette)?;
        // 3. Record: our barriers and rendering scope, the pass's draws inside.
        let targets = [&color, &second, &depth];
        record(
            &device,
            slot.cmd,
            targets,
            options.depth,
            slot.readback,
            |cmd| pass.record(cmd, slot_index, &camera).map(|_| ()),
        )?;
        // 4. Submit, signalling the slot's fence.
        let cmds = [vk::CommandBufferSubmitInfo::default().command_buffer(slot.cmd)];
        let submit = [vk::SubmitInfo2::default().command_buffer_infos(&cmds)];
        // SAFETY: the command buffer is recorded; everything it uses lives until its fence.
        unsafe { device.queue_submit2(queue, &submit, slot.fence) }?;
        slot.pending = Some((frame, mode));
    }
    // The frames still in flight, oldest first.
    for k in 0..FRAMES_IN_FLIGHT {
        let slot = &mut slots[(FRAMES + k) % FRAMES_IN_FLIGHT];
        // SAFETY: a fence of this device.
        unsafe { device.wait_for_fences(&[slot.fence], true, u64::MAX) }?;
        read(slot)?;
    }
    // Keep the last picture of each mode.
    pictures.sort_by_key(|p| p.3);
    let mut last: Vec<_> = Vec::new();
    for p in pictures {
        if p.3 == FRAMES / 2 - 1 || p.3 == FRAMES - 1 {
            last.push(p);
        }
    }
    let clip_from_world = camera.clip_from_world();
    let hips = last
        .iter()
        .map(|p| {
            rig.palette_at_frame(clip_frame(p.3), &mut palette);
            let hips = clip_from_world * palette[0].w_axis.truncate().extend(1.0);
            (
                ((hips.x / hips.w * 0.5 + 0.5) * WIDTH as f32) as u32,
                ((hips.y / hips.w * 0.5 + 0.5) * HEIGHT as f32) as u32,
            )
        })
        .collect();
    let cache_bytes = if cache != vk::PipelineCache::null() {
        // SAFETY: the host's cache, not in use by another thread.
        unsafe { device.get_pipeline_cache_data(cache) }?.len()
    } else {
        0
    };

    // --- Teardown, in reverse. Every fence was waited on above: nothing is in flight, so
    //     the pass (which does not wait itself) may go first. --------------------------------
    pass.destroy(&mut allocator);
    // SAFETY: nothing is in flight (every fence waited on above).
    unsafe {
        device.destroy_pipeline_cache(cache, None);
        for s in &slots {
            device.destroy_fence(s.fence, None);
            device.destroy_buffer(s.readback, None);
        }
        device.destroy_command_pool(pool, None);
        for image in [&color, &second, &depth] {
            device.destroy_image_view(image.view, None);
            device.destroy_image(image.image, None);
        }
    }
    for s in slots {
        allocator.free(s.memory)?;
    }
    for image in [color, second, depth] {
        allocator.free(image.allocation)?;
    }
    drop(allocator); // before the device: its Drop frees the device memory
                     // SAFETY: every child object is destroyed.
    unsafe {
        device.destroy_device(None);
        if let Some((loader, messenger)) = debug {
            loader.destroy_debug_utils_messenger(messenger, None);
        }
        instance.destroy_instance(None);
    }
    Ok(HostRun {
        pictures: last,
        hips,
        messages: MESSAGES.load(Ordering::SeqCst) - messages_before,
        cache_bytes,
        depth_stencil_format: depth_format,
        joints: rig.joint_count(),
        triangles: rig.indices().len() / 3,
    })
}

/// One frame's command buffer, the program's own: attachments into their layouts,
/// `vkCmdBeginRendering` with two colour attachments and a depth-stencil one, viewport and
/// scissor, then `draw` (vkskin's pass), `vkCmdEndRendering`, and the copy of both colour
/// targets into `readback` for the host.
fn record(
    device: &ash::Device,
    cmd: vk::CommandBuffer,
    [color, second, depth]: [&Image; 3],
    convention: DepthConvention,
    readback: vk::Buffer,
    draw: impl FnOnce(vk::CommandBuffer) -> Result<(), vkskin::gpu::Error>,
) -> Result<(), Error> {
    use vk::AccessFlags2 as A;
    use vk::PipelineStageFlags2 as S;
    let range = |aspect| {
        vk::ImageSubresourceRange::default()
            .aspect_mask(aspect)
            .level_count(1)
            .layer_count(1)
    };
    // UNDEFINED: the last frame's contents are not needed. The source scopes wait for the
    // previous frame (still in flight) to be done writing and copying the same images: its
    // attachment writes (write-after-write) and its copies out (write-after-read).
    let colour_barrier = |image: vk::Image| {
        vk::ImageMemoryBarrier2::default()
            .src_stage_mask(S::COLOR_ATTACHMENT_OUTPUT | S::COPY)
            .src_access_mask(A::COLOR_ATTACHMENT_WRITE)
            .dst_stage_mask(S::COLOR_ATTACHMENT_OUTPUT)
            .dst_access_mask(A::COLOR_ATTACHMENT_WRITE)
            .old_layout(vk::ImageLayout::UNDEFINED)
            .new_layout(vk::ImageLayout::COLOR_ATTACHMENT_OPTIMAL)
            .image(image)
            .subresource_range(range(vk::ImageAspectFlags::COLOR))
    };
    let fragment_tests = S::EARLY_FRAGMENT_TESTS | S::LATE_FRAGMENT_TESTS;
    let depth_access = A::DEPTH_STENCIL_ATTACHMENT_WRITE | A::DEPTH_STENCIL_ATTACHMENT_READ;
    let to_attachments = [
        colour_barrier(color.image),
        colour_barrier(second.image),
        vk::ImageMemoryBarrier2::default()
            .src_stage_mask(fragment_tests)
            .src_access_mask(A::DEPTH_STENCIL_ATTACHMENT_WRITE)
            .dst_stage_mask(fragment_tests)
            .dst_access_mask(depth_access)
            .old_layout(vk::ImageLayout::UNDEFINED)
            .new_layout(vk::ImageLayout::DEPTH_STENCIL_ATTACHMENT_OPTIMAL)
            .image(depth.image)
            .subresource_range(range(
                vk::ImageAspectFlags::DEPTH | vk::ImageAspectFlags::STENCIL,
            )),
    ];
    let attachment = |image: &Image, clear: [f32; 4]| {
        vk::RenderingAttachmentInfo::default()
            .image_view(image.view)
            .image_layout(vk::ImageLayout::COLOR_ATTACHMENT_OPTIMAL)
            .load_op(vk::AttachmentLoadOp::CLEAR)
            .store_op(vk::AttachmentStoreOp::STORE)
            .clear_value(vk::ClearValue {
                color: vk::ClearColorValue { float32: clear },
            })
    };
    let colors = [attachment(color, CLEAR), attachment(second, SECOND_CLEAR)];
    // The depth clear follows the frame's convention: 1.0 for LESS, 0.0 for reverse-Z.
    let depth_stencil = vk::RenderingAttachmentInfo::default()
        .image_view(depth.view)
        .image_layout(vk::ImageLayout::DEPTH_STENCIL_ATTACHMENT_OPTIMAL)
        .load_op(vk::AttachmentLoadOp::CLEAR)
        .store_op(vk::AttachmentStoreOp::DONT_CARE)
        .clear_value(vk::ClearValue {
            depth_stencil: vk::ClearDepthStencilValue {
                depth: convention.clear_depth(),
                stencil: 0,
            },
        });
    let area = vk::Rect2D {
        offset: vk::Offset2D::default(),
        extent: vk::Extent2D {
            width: WIDTH,
            height: HEIGHT,
        },
    };
    // The same image is the depth and the stencil attachment, as with any combined format.
    let rendering = vk::RenderingInfo::default()
        .render_area(area)
        .layer_count(1)
        .color_attachments(&colors)
        .depth_attachment(&depth_stencil)
        .stencil_attachment(&depth_stencil);
    let viewport = vk::Viewport {
        x: 0.0,
        y: 0.0,
        width: WIDTH as f32,
        height: HEIGHT as f32,
        min_depth: 0.0,
        max_depth: 1.0,
    };
    let to_copy = [color.image, second.image].map(|image| {
        vk::ImageMemoryBarrier2::default()
            .src_stage_mask(S::COLOR_ATTACHMENT_OUTPUT)
            .src_access_mask(A::COLOR_ATTACHMENT_WRITE)
            .dst_stage_mask(S::COPY)
            .dst_access_mask(A::TRANSFER_READ)
            .old_layout(vk::ImageLayout::COLOR_ATTACHMENT_OPTIMAL)
            .new_layout(vk::ImageLayout::TRANSFER_SRC_OPTIMAL)
            .image(image)
            .subresource_range(range(vk::ImageAspectFlags::COLOR))
    });
    let region = |offset: u64| {
        [vk::BufferImageCopy::default()
            .buffer_offset(offset)
            .image_subresource(
                vk::ImageSubresourceLayers::default()
                    .aspect_mask(vk::ImageAspectFlags::COLOR)
                    .layer_count(1),
            )
            .image_extent(vk::Extent3D {
                width: WIDTH,
                height: HEIGHT,
                depth: 1,
            })]
    };
    let to_host = [vk::BufferMemoryBarrier2::default()
        .src_stage_mask(S::COPY)
        .src_access_mask(A::TRANSFER_WRITE)
        .dst_stage_mask(S::HOST)
        .dst_access_mask(A::HOST_READ)
        .buffer(readback)
        .size(vk::WHOLE_SIZE)];
    let begin =
        vk::CommandBufferBeginInfo::default().flags(vk::CommandBufferUsageFlags::ONE_TIME_SUBMIT);
    // SAFETY: the slot's fence was waited on, so the command buffer is not pending; every object
    // it names lives until that fence is waited on again.
    unsafe {
        device.begin_command_buffer(cmd, &begin)?;
        device.cmd_pipeline_barrier2(
            cmd,
            &vk::DependencyInfo::default().image_memory_barriers(&to_attachments),
        );
        device.cmd_begin_rendering(cmd, &rendering);
        device.cmd_set_viewport(cmd, 0, &[viewport]);
        device.cmd_set_scissor(cmd, 0, &[area]);
    }
    // vkskin records here, inside the program's rendering scope.
    draw(cmd)?;
    // SAFETY: as above.
    unsafe {
        device.cmd_end_rendering(cmd);
        device.cmd_pipeline_barrier2(
            cmd,
            &vk::DependencyInfo::default().image_memory_barriers(&to_copy),
        );
        for (i, image) in [color, second].into_iter().enumerate() {
            device.cmd_copy_image_to_buffer(
                cmd,
                image.image,
                vk::ImageLayout::TRANSFER_SRC_OPTIMAL,
                readback,
                &region(i as u64 * TARGET_BYTES),
            );
        }
        device.cmd_pipeline_barrier2(
            cmd,
            &vk::DependencyInfo::default().buffer_memory_barriers(&to_host),
        );
        device.end_command_buffer(cmd)?;
    }
    Ok(())
}
