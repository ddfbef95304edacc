//! Bring your own device: this program makes its own Vulkan instance, device, queue, allocator,
//! colour and depth images, command buffer and fence — as an engine would — and vkskin's
//! [`SkinPass`] records the skinned figure inside the program's own `vkCmdBeginRendering`. The
//! picture is then read back and checked: the figure is where the camera puts it, the corners
//! are the clear colour.
//!
//! ```sh
//! cargo run --release --example own_device [-- picture.png]
//! ```
//!
//! Validation (`VK_LAYER_KHRONOS_validation`, with synchronization validation) is on in debug
//! builds and with `VKSKIN_VALIDATION=1`; any WARNING or ERROR message fails the run. Exit code 0:
//! the picture is right; 1: it is not, or validation spoke; 2: something failed on the way.

use std::ffi::c_void;
use std::process::ExitCode;
use std::sync::atomic::{AtomicUsize, Ordering};

use ash::vk;
use glam::{Mat4, Vec3};
use gpu_allocator::vulkan::AllocatorCreateDesc;
use gpu_allocator::vulkan::{Allocation, AllocationCreateDesc, AllocationScheme, Allocator};
use gpu_allocator::MemoryLocation;
use vkskin::anim::{bvh, Clip, TranslationMode};
use vkskin::gpu::{Camera, ColorMode, DeviceFeatures, PassDevice, PassOptions, SkinPass, Skinning};
use vkskin::mesh::bind::{self, Alignment, BindSource};
use vkskin::mesh::{cpu_skin, mannequin};

const WIDTH: u32 = 256;
const HEIGHT: u32 = 192;
const COLOR_FORMAT: vk::Format = vk::Format::R8G8B8A8_SRGB;
/// Cleared to black, so every pixel the pass drew is told apart from the background.
const CLEAR: [f32; 4] = [0.0, 0.0, 0.0, 1.0];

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

fn main() -> ExitCode {
    match run() {
        Ok(true) => ExitCode::SUCCESS,
        Ok(false) => ExitCode::from(1),
        Err(e) => {
            eprintln!("own_device: {e}");
            ExitCode::from(2)
        }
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

fn run() -> Result<bool, Error> {
    let validation = match std::env::var("VKSKIN_VALIDATION").as_deref() {
        Ok("1") => true,
        Ok("0") => false,
        _ => cfg!(debug_assertions),
    };

    // --- The CPU half: clip, mannequin, binding, preparation, one pose. -------------------
    let file = concat!(env!("CARGO_MANIFEST_DIR"), "/examples/walk.bvh");
    let clip = Clip::new(
        bvh::load(std::path::Path::new(file))?,
        TranslationMode::Auto,
    );
    let skeleton = &clip.skeleton;
    let mesh_from_bvh = Alignment::default().mesh_from_bvh(skeleton, None);
    let mesh = mannequin::build_in(skeleton, mesh_from_bvh, 20_000);
    let rest_world: Vec<Mat4> = skeleton
        .rest_world()
        .iter()
        .map(|w| mesh_from_bvh * *w)
        .collect();
    let binding = bind::bind(&mesh, skeleton, &rest_world, &BindSource::Auto)?;
    let vertices = cpu_skin::prepare(&mesh, &binding.vertex_joint, &rest_world);
    let indices: Vec<u32> = mesh.triangles.iter().flatten().copied().collect();
    let mut joints = Vec::new();
    clip.world_at_frame(clip.frame_count() / 3, &mut joints);
    for m in &mut joints {
        *m = mesh_from_bvh * *m;
    }
    let world = cpu_skin::skin(&vertices, &joints);
    let (min, max) = world
        .iter()
        .fold((Vec3::INFINITY, Vec3::NEG_INFINITY), |(lo, hi), p| {
            (lo.min(*p), hi.max(*p))
        });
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
    if validation {
        instance_info = instance_info
            .enabled_layer_names(&layers)
            .enabled_extension_names(&extensions)
            .push_next(&mut messenger_info)
            .push_next(&mut features);
    }
    // SAFETY: the create-info borrows locals that outlive the call.
    let instance = unsafe { entry.create_instance(&instance_info, None) }?;
    let debug = if validation {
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
    // What the pass needs: Vulkan 1.3's dynamic rendering and synchronization2; a geometry
    // shader if there is one (flat normals in a geometry stage; derivatives otherwise).
    let core = vk::PhysicalDeviceFeatures::default().geometry_shader(geometry_shader);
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

    // --- The program's own render target, read-back buffer, command buffer and fence. ------
    // SAFETY: a query on the physical device.
    let depth_ok = |f| unsafe {
        instance
            .get_physical_device_format_properties(physical_device, f)
            .optimal_tiling_features
            .contains(vk::FormatFeatureFlags::DEPTH_STENCIL_ATTACHMENT)
    };
    let depth_format = if depth_ok(vk::Format::D32_SFLOAT) {
        vk::Format::D32_SFLOAT
    } else {
        vk::Format::D16_UNORM
    };
    let color = make_image(
        &device,
        &mut allocator,
        COLOR_FORMAT,
        vk::ImageUsageFlags::COLOR_ATTACHMENT | vk::ImageUsageFlags::TRANSFER_SRC,
        vk::ImageAspectFlags::COLOR,
    )?;
    let depth = make_image(
        &device,
        &mut allocator,
        depth_format,
        vk::ImageUsageFlags::DEPTH_STENCIL_ATTACHMENT,
        vk::ImageAspectFlags::DEPTH,
    )?;
    let readback_size = (WIDTH * HEIGHT * 4) as u64;
    let info = vk::BufferCreateInfo::default()
        .size(readback_size)
        .usage(vk::BufferUsageFlags::TRANSFER_DST);
    // SAFETY: a valid create-info.
    let readback = unsafe { device.create_buffer(&info, None) }?;
    let readback_memory = allocator.allocate(&AllocationCreateDesc {
        name: "own_device read-back",
        // SAFETY: a buffer of this device.
        requirements: unsafe { device.get_buffer_memory_requirements(readback) },
        location: MemoryLocation::GpuToCpu,
        linear: true,
        allocation_scheme: AllocationScheme::GpuAllocatorManaged,
    })?;
    // SAFETY: the allocation meets the buffer's requirements.
    unsafe {
        device.bind_buffer_memory(readback, readback_memory.memory(), readback_memory.offset())
    }?;
    let pool_info = vk::CommandPoolCreateInfo::default().queue_family_index(queue_family);
    // SAFETY: valid create-infos.
    let pool = unsafe { device.create_command_pool(&pool_info, None) }?;
    let alloc = vk::CommandBufferAllocateInfo::default()
        .command_pool(pool)
        .level(vk::CommandBufferLevel::PRIMARY)
        .command_buffer_count(1);
    // SAFETY: a valid pool.
    let cmd = unsafe { device.allocate_command_buffers(&alloc) }?[0];
    // SAFETY: no preconditions.
    let fence = unsafe { device.create_fence(&vk::FenceCreateInfo::default(), None) }?;

    // --- vkskin's pass, made for this program's device and attachments. --------------------
    let host = PassDevice {
        instance: &instance,
        physical_device,
        device: &device,
        queue,
        queue_family,
        features: DeviceFeatures {
            geometry_shader,
            ..DeviceFeatures::default()
        },
    };
    let mut pass = SkinPass::new(
        &host,
        &mut allocator,
        &PassOptions {
            color_formats: vec![COLOR_FORMAT],
            depth_format,
            frames_in_flight: 1,
            color: ColorMode::Clay,
            skinning: Skinning::Gpu,
            ..PassOptions::default()
        },
    )?;
    pass.upload_mesh(&mut allocator, &vertices, &indices, joints.len())?;

    // --- One frame: palette write, the program's own recording with the pass inside, submit.
    pass.write_palette(&mut allocator, 0, &joints)?;
    record(&device, cmd, &color, &depth, readback, |cmd| {
        pass.record(cmd, 0, &camera).map(|_| ())
    })?;
    let cmds = [vk::CommandBufferSubmitInfo::default().command_buffer(cmd)];
    let submit = [vk::SubmitInfo2::default().command_buffer_infos(&cmds)];
    // SAFETY: the command buffer is recorded; everything it uses lives until the wait.
    unsafe {
        device.queue_submit2(queue, &submit, fence)?;
        device.wait_for_fences(&[fence], true, u64::MAX)?;
    }
    let pixels = readback_memory
        .mapped_slice()
        .ok_or("the read-back buffer is not host-visible")?[..readback_size as usize]
        .to_vec();

    // --- Teardown, in reverse: the pass, the program's objects, the allocator, the device. --
    pass.destroy(&mut allocator);
    // SAFETY: the fence was waited on, so nothing is in flight.
    unsafe {
        device.destroy_fence(fence, None);
        device.destroy_command_pool(pool, None);
        device.destroy_buffer(readback, None);
        for image in [&color, &depth] {
            device.destroy_image_view(image.view, None);
            device.destroy_image(image.image, None);
        }
    }
    allocator.free(readback_memory)?;
    allocator.free(color.allocation)?;
    allocator.free(depth.allocation)?;
    drop(allocator); // before the device: its Drop frees the device memory
                     // SAFETY: every child object is destroyed.
    unsafe {
        device.destroy_device(None);
        if let Some((loader, messenger)) = debug {
            loader.destroy_debug_utils_messenger(messenger, None);
        }
        instance.destroy_instance(None);
    }

    // --- The check. --------------------------------------------------------------------------
    let picture = image::RgbaImage::from_raw(WIDTH, HEIGHT, pixels).ok_or("short read-back")?;
    if let Some(path) = std::env::args().nth(1) {
        picture.save(&path)?;
        println!("wrote {path}");
    }
    let is_clear = |x: u32, y: u32| picture.get_pixel(x, y).0[..3] == [0, 0, 0];
    let drawn = picture.pixels().filter(|p| p.0[..3] != [0, 0, 0]).count();
    // The hips (joint 0) through the camera: Vulkan clip space, a plain y-down viewport.
    let hips = camera.clip_from_world() * joints[0].w_axis.truncate().extend(1.0);
    let (hx, hy) = (
        ((hips.x / hips.w * 0.5 + 0.5) * WIDTH as f32) as u32,
        ((hips.y / hips.w * 0.5 + 0.5) * HEIGHT as f32) as u32,
    );
    let hip = picture.get_pixel(hx.min(WIDTH - 1), hy.min(HEIGHT - 1)).0;
    let corners = [
        (0, 0),
        (WIDTH - 1, 0),
        (0, HEIGHT - 1),
        (WIDTH - 1, HEIGHT - 1),
    ];
    let mut ok = true;
    let mut fail = |what: String| {
        eprintln!("own_device: {what}");
        ok = false;
    };
    if drawn < (WIDTH * HEIGHT / 50) as usize {
        fail(format!("only {drawn} pixels differ from the clear colour"));
    }
    // Clay is warm: red well above blue.
    if (hip[0] as i32) < hip[2] as i32 + 25 {
        fail(format!(
            "the pixel at the hips ({hx}, {hy}) is {hip:?}, not clay"
        ));
    }
    if let Some((x, y)) = corners.into_iter().find(|&(x, y)| !is_clear(x, y)) {
        fail(format!("corner ({x}, {y}) is not the clear colour"));
    }
    let messages = MESSAGES.load(Ordering::SeqCst);
    if messages > 0 {
        fail(format!("{messages} validation messages"));
    }
    if ok {
        println!(
            "own_device: the pass drew {drawn} of {} pixels into this program's own frame \
             ({} joints, {} triangles; validation {})",
            WIDTH * HEIGHT,
            joints.len(),
            indices.len() / 3,
            if validation { "on, silent" } else { "off" }
        );
    }
    Ok(ok)
}

/// The program's own command buffer: attachments into their layouts, `vkCmdBeginRendering`,
/// viewport and scissor, then `draw` (vkskin's pass), `vkCmdEndRendering`, and the copy of the
/// picture into `readback` for the host.
fn record(
    device: &ash::Device,
    cmd: vk::CommandBuffer,
    color: &Image,
    depth: &Image,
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
    let to_attachments = [
        vk::ImageMemoryBarrier2::default()
            .dst_stage_mask(S::COLOR_ATTACHMENT_OUTPUT)
            .dst_access_mask(A::COLOR_ATTACHMENT_WRITE)
            .old_layout(vk::ImageLayout::UNDEFINED)
            .new_layout(vk::ImageLayout::COLOR_ATTACHMENT_OPTIMAL)
            .image(color.image)
            .subresource_range(range(vk::ImageAspectFlags::COLOR)),
        vk::ImageMemoryBarrier2::default()
            .dst_stage_mask(S::EARLY_FRAGMENT_TESTS | S::LATE_FRAGMENT_TESTS)
            .dst_access_mask(A::DEPTH_STENCIL_ATTACHMENT_WRITE | A::DEPTH_STENCIL_ATTACHMENT_READ)
            .old_layout(vk::ImageLayout::UNDEFINED)
            .new_layout(vk::ImageLayout::DEPTH_ATTACHMENT_OPTIMAL)
            .image(depth.image)
            .subresource_range(range(vk::ImageAspectFlags::DEPTH)),
    ];
    let colors = [vk::RenderingAttachmentInfo::default()
        .image_view(color.view)
        .image_layout(vk::ImageLayout::COLOR_ATTACHMENT_OPTIMAL)
        .load_op(vk::AttachmentLoadOp::CLEAR)
        .store_op(vk::AttachmentStoreOp::STORE)
        .clear_value(vk::ClearValue {
            color: vk::ClearColorValue { float32: CLEAR },
        })];
    let depth_attachment = vk::RenderingAttachmentInfo::default()
        .image_view(depth.view)
        .image_layout(vk::ImageLayout::DEPTH_ATTACHMENT_OPTIMAL)
        .load_op(vk::AttachmentLoadOp::CLEAR)
        .store_op(vk::AttachmentStoreOp::DONT_CARE)
        .clear_value(vk::ClearValue {
            depth_stencil: vk::ClearDepthStencilValue {
                depth: 1.0,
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
    let rendering = vk::RenderingInfo::default()
        .render_area(area)
        .layer_count(1)
        .color_attachments(&colors)
        .depth_attachment(&depth_attachment);
    let viewport = vk::Viewport {
        x: 0.0,
        y: 0.0,
        width: WIDTH as f32,
        height: HEIGHT as f32,
        min_depth: 0.0,
        max_depth: 1.0,
    };
    let to_copy = [vk::ImageMemoryBarrier2::default()
        .src_stage_mask(S::COLOR_ATTACHMENT_OUTPUT)
        .src_access_mask(A::COLOR_ATTACHMENT_WRITE)
        .dst_stage_mask(S::COPY)
        .dst_access_mask(A::TRANSFER_READ)
        .old_layout(vk::ImageLayout::COLOR_ATTACHMENT_OPTIMAL)
        .new_layout(vk::ImageLayout::TRANSFER_SRC_OPTIMAL)
        .image(color.image)
        .subresource_range(range(vk::ImageAspectFlags::COLOR))];
    let region = [vk::BufferImageCopy::default()
        .image_subresource(
            vk::ImageSubresourceLayers::default()
                .aspect_mask(vk::ImageAspectFlags::COLOR)
                .layer_count(1),
        )
        .image_extent(vk::Extent3D {
            width: WIDTH,
            height: HEIGHT,
            depth: 1,
        })];
    let to_host = [vk::BufferMemoryBarrier2::default()
        .src_stage_mask(S::COPY)
        .src_access_mask(A::TRANSFER_WRITE)
        .dst_stage_mask(S::HOST)
        .dst_access_mask(A::HOST_READ)
        .buffer(readback)
        .size(vk::WHOLE_SIZE)];
    let begin =
        vk::CommandBufferBeginInfo::default().flags(vk::CommandBufferUsageFlags::ONE_TIME_SUBMIT);
    // SAFETY: a fresh command buffer; every object it names lives until the fence is waited on.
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
        device.cmd_copy_image_to_buffer(
            cmd,
            color.image,
            vk::ImageLayout::TRANSFER_SRC_OPTIMAL,
            readback,
            &region,
        );
        device.cmd_pipeline_barrier2(
            cmd,
            &vk::DependencyInfo::default().buffer_memory_barriers(&to_host),
        );
        device.end_command_buffer(cmd)?;
    }
    Ok(())
}
