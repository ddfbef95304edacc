//! Skinning in your own shader: the port most engines do. This program keeps everything of its
//! own — instance, device, allocator, images, descriptor layout (the camera at set 0, the
//! palette at set 1 binding 2), pipeline, vertex and fragment shaders — and takes from vkskin
//! only `shaders/skinning.glsl` (its vertex shader includes it) and the buffers that file reads
//! (`vkskin::skin`: the vertices once, the palette per frame). It then draws the same frame
//! with vkskin's own pass (the offscreen `Renderer`, derivative normals, no MSAA, no ground) and
//! checks that the two pictures are the same, pixel for pixel, for linear and dual quaternion
//! skinning.
//!
//! **Where the port is.** Most of this file is the Vulkan any engine already has (instance,
//! device, images, barriers, teardown). The skinning itself is four places: the palette's
//! binding in the host's own set layout (`Host::make_objects`), the vertex input
//! from `SkinInputs::attributes` (`Host::pipeline`), the one-time upload of
//! `SkinInputs::vertex_bytes` (`Host::upload`), and per frame one write of
//! `SkinPalette::bytes` before the draw (`Host::draw`); the vertex shader is
//! `examples/shaders/own_shader.vert`, whose skinning is one call.
//!
//! ```sh
//! cargo run --release --example own_shader [-- [--blend linear|dualquat] [--bench N] [OUT]]
//! ```
//!
//! `OUT` saves `OUT-linear.png` etc. (the host's pictures). `--bench N` times N frames of each
//! (two frames in flight each, no read-back) and prints the ratio. The shaders,
//! `examples/shaders/own_shader.{vert,frag}`, are compiled by vkskin's build.rs with
//! `-I shaders`, as a host's build script would run glslang with `-I` at its copy of
//! skinning.glsl. Validation (with synchronization validation) is on with `VKSKIN_VALIDATION=1`
//! and in debug builds; any message fails the run. Exit 0: the pictures match; 1: they do not,
//! or validation spoke; 2: something failed on the way.

use std::ffi::c_void;
use std::io::Cursor;
use std::process::ExitCode;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

use ash::vk;
use glam::{Mat4, Vec3};
use gpu_allocator::vulkan::{
    Allocation, AllocationCreateDesc, AllocationScheme, Allocator, AllocatorCreateDesc,
};
use gpu_allocator::MemoryLocation;
use vkskin::anim::Wrap;
use vkskin::gpu::{Camera, NormalMode, Renderer, RendererOptions};
use vkskin::mesh::blend::BlendMode;
use vkskin::rig::{Rig, RigOptions, UP};
use vkskin::skin::{self, AttributeFormat, Pose, SkinInputs, SkinPalette};

const WIDTH: u32 = 320;
const HEIGHT: u32 = 240;
const COLOR_FORMAT: vk::Format = vk::Format::R8G8B8A8_SRGB;
const DEPTH_FORMAT: vk::Format = vk::Format::D32_SFLOAT;
/// What vkskin's offscreen target clears to, and its pass's light strengths and ambient: the
/// same numbers here, so that the pictures can be compared.
const CLEAR: [f32; 4] = [0.16, 0.19, 0.24, 1.0];
const KEY: f32 = 0.9;
const FILL: f32 = 0.25;
const AMBIENT: f32 = 0.12;
/// Frames in flight in the benchmark, as vkskin's renderer has.
const SLOTS: usize = 2;
/// `--bench`: rounds of N frames each, in turn.
const BENCH_ROUNDS: usize = 5;

const VERT: &[u8] = include_bytes!(concat!(env!("OUT_DIR"), "/own_shader.vert.spv"));
const VERT_DUALQUAT: &[u8] =
    include_bytes!(concat!(env!("OUT_DIR"), "/own_shader.vert.dualquat.spv"));
/// The check's variants: the same, also storing every skinned normal (set 1 binding 3).
const VERT_NORMALS: &[u8] =
    include_bytes!(concat!(env!("OUT_DIR"), "/own_shader.vert.normals.spv"));
const VERT_DUALQUAT_NORMALS: &[u8] = include_bytes!(concat!(
    env!("OUT_DIR"),
    "/own_shader.vert.dualquat_normals.spv"
));
/// The largest difference allowed between a normal from skinning.glsl and the CPU's (unit
/// vectors; the capture tests' 1e-4).
const NORMAL_TOLERANCE: f32 = 1e-4;
const FRAG: &[u8] = include_bytes!(concat!(env!("OUT_DIR"), "/own_shader.frag.spv"));

type Error = Box<dyn std::error::Error>;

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
    // vkskin's renderer reports validation messages through `log`.
    log::set_logger(&StderrLogger).expect("no other logger in this program");
    log::set_max_level(log::LevelFilter::Warn);
    match run(std::env::args().skip(1)) {
        Ok(true) => ExitCode::SUCCESS,
        Ok(false) => ExitCode::from(1),
        Err(e) => {
            eprintln!("own_shader: {e}");
            ExitCode::from(2)
        }
    }
}

/// The program, given its arguments (after its name): whether the pictures matched.
pub fn run(mut args: impl Iterator<Item = String>) -> Result<bool, Error> {
    let mut modes = vec![BlendMode::Linear, BlendMode::DualQuat];
    let (mut bench, mut out) = (0usize, None);
    while let Some(arg) = args.next() {
        match arg.as_str() {
            "--blend" => match args.next().as_deref() {
                Some("linear") => modes = vec![BlendMode::Linear],
                Some("dualquat") => modes = vec![BlendMode::DualQuat],
                other => {
                    let got = other.unwrap_or("nothing");
                    return Err(format!("--blend linear|dualquat, not {got}").into());
                }
            },
            "--bench" => {
                let n = args.next().ok_or("--bench needs a frame count")?;
                bench = n
                    .parse()
                    .map_err(|_| format!("--bench {n}: not a frame count"))?;
            }
            _ if arg.starts_with('-') => return Err(format!("unknown option {arg}").into()),
            _ => out = Some(arg),
        }
    }
    let validation = match std::env::var("VKSKIN_VALIDATION").as_deref() {
        Ok("1") => true,
        Ok("0") => false,
        _ => cfg!(debug_assertions),
    };

    // The CPU half: the walk on the mannequin, one pose, a camera that frames it.
    let walk = concat!(env!("CARGO_MANIFEST_DIR"), "/examples/walk.bvh");
    let rig = Rig::load(walk.as_ref(), &RigOptions::default())?;
    let frame_time = rig.clip().frame_time();
    let seconds = (rig.clip().frame_count() / 3) as f64 * frame_time;
    let pose = rig.pose_at_time(seconds, Wrap::Clamp);
    // The box that holds every vertex in each mode drawn, from the palette alone.
    let (min, max) = rig
        .figure_box(pose.world_from_joint(), &modes)
        .ok_or("the mesh has no vertices")?;
    let camera = Camera::frame_box(min, max, UP, WIDTH as f32 / HEIGHT as f32);

    // vkskin's pass, for the reference pictures (and the benchmark's other half).
    let mut renderer = Renderer::new(&RendererOptions {
        validation,
        width: WIDTH,
        height: HEIGHT,
        msaa: 1,
        normals: Some(NormalMode::Derivatives),
        // The host times nothing on the GPU either: a timestamp on lavapipe waits for the work
        // before it, and the benchmark would measure that instead of the two pipelines.
        timestamps: false,
        ..RendererOptions::default()
    })?;
    let result = (|| -> Result<bool, Error> {
        renderer.upload_mesh(rig.vertices(), rig.indices(), rig.joint_count())?;
        renderer.upload_blend(
            &rig.blend_vertices(BlendMode::Linear)?,
            rig.joint_from_bind(),
        )?;
        let mut host = Host::new(validation)?;
        let outcome = compare_and_time(
            &mut host,
            &mut renderer,
            &rig,
            &modes,
            &pose,
            &camera,
            bench,
            out,
        );
        host.destroy();
        outcome
    })();
    let renderer_messages = renderer.validation_messages().load(Ordering::SeqCst);
    renderer.destroy();
    let mut ok = result?;
    let messages = MESSAGES.load(Ordering::SeqCst) + renderer_messages;
    if messages > 0 {
        eprintln!("own_shader: {messages} validation messages");
        ok = false;
    }
    println!(
        "own_shader: validation {}",
        if validation { "on" } else { "off" }
    );
    Ok(ok)
}

#[allow(clippy::too_many_arguments)]
/// Per mode: the host's picture against the pass's, then (with `--bench`) the timing.
fn compare_and_time(
    host: &mut Host,
    renderer: &mut Renderer,
    rig: &Rig,
    modes: &[BlendMode],
    pose: &Pose,
    camera: &Camera,
    bench: usize,
    out: Option<String>,
) -> Result<bool, Error> {
    let frame_time = rig.clip().frame_time();
    let mut ok = true;
    for &mode in modes {
        // The host's whole port: the buffers skinning.glsl reads, from the rig.
        let inputs = rig.skin_inputs(mode)?;
        let mut palette = rig.skin_palette(mode, pose);
        host.upload(&inputs, palette.bytes().len())?;
        // Drawn with the normal-storing variant where the device can store from a vertex
        // shader: its picture is the plain one's.
        let capture = host.can_capture;
        let mine = host.draw(mode, capture, camera, &[palette.bytes()], true)?;
        if capture {
            let worst = normals_against_cpu(host, rig, mode, pose)?;
            println!(
                "own_shader: {}: skinned normals within {worst:.1e} of the CPU's",
                mode.name()
            );
            ok &= worst <= NORMAL_TOLERANCE;
        }

        renderer.set_blend(mode)?;
        let theirs = renderer.render_frame(pose.world_from_joint(), camera)?;
        let differ = mine
            .pixels()
            .zip(theirs.pixels())
            .filter(|(a, b)| a != b)
            .count();
        let drawn = mine
            .pixels()
            .filter(|p| p.0 != theirs.get_pixel(0, 0).0)
            .count();
        if let Some(prefix) = &out {
            let path = format!("{prefix}-{}.png", mode.name());
            mine.save(&path)?;
            println!("wrote {path}");
        }
        println!(
            "own_shader: {}: {differ} of {} pixels differ from vkskin's pass ({drawn} drawn)",
            mode.name(),
            WIDTH * HEIGHT
        );
        // The same vertices, palette, matrices and arithmetic: the same picture, exactly.
        if differ > 0 || drawn < (WIDTH * HEIGHT / 50) as usize {
            ok = false;
        }

        if bench > 0 {
            let poses: Vec<_> = (0..bench)
                .map(|i| rig.pose_at_time(i as f64 * frame_time, Wrap::Loop))
                .collect();
            // Rounds taken in turn, the best of each kept: on a shared machine the slowest
            // runs measure the neighbours, not the pipelines.
            let (mut own, mut pass) = (f64::INFINITY, f64::INFINITY);
            for _ in 0..BENCH_ROUNDS {
                // The palettes are made in the timed part, as the pass makes its own per frame.
                let start = Instant::now();
                let palettes: Vec<SkinPalette> = poses
                    .iter()
                    .map(|p| {
                        rig.skin_palette_into(p, &mut palette);
                        palette.clone()
                    })
                    .collect();
                let bytes: Vec<&[u8]> = palettes.iter().map(|p| p.bytes()).collect();
                host.draw(mode, false, camera, &bytes, false)?;
                own = own.min(start.elapsed().as_secs_f64() / bench as f64);
                let start = Instant::now();
                for p in &poses {
                    renderer.submit_frame(p.world_from_joint(), camera, false)?;
                }
                renderer.finish()?;
                pass = pass.min(start.elapsed().as_secs_f64() / bench as f64);
            }
            println!(
                "own_shader: {}: {bench} frames, best of {BENCH_ROUNDS} rounds: own pipeline \
                 {:.3} ms/frame, vkskin's pass {:.3} ms/frame: own / pass = {:.3}",
                mode.name(),
                own * 1e3,
                pass * 1e3,
                own / pass
            );
        }
    }
    Ok(ok)
}

/// The largest distance between skinning.glsl's normals (of a bind-space +Z at every vertex)
/// and the CPU's (`vkskin::skin::skin_linear_normal`, `skin_dualquat_normal`).
fn normals_against_cpu(host: &Host, rig: &Rig, mode: BlendMode, pose: &Pose) -> Result<f32, Error> {
    let vertices = rig.blend_vertices(mode)?;
    let gpu = host.captured_normals(vertices.len())?;
    let cpu: Vec<Vec3> = if mode == BlendMode::DualQuat {
        let mut palette = Vec::new();
        rig.dualquat_palette(pose.world_from_joint(), &mut palette);
        vertices
            .iter()
            .map(|v| skin::skin_dualquat_normal(v, Vec3::Z, &palette))
            .collect()
    } else {
        let mut palette = Vec::new();
        rig.linear_palette(pose.world_from_joint(), &mut palette);
        vertices
            .iter()
            .map(|v| skin::skin_linear_normal(v, Vec3::Z, &palette))
            .collect()
    };
    Ok(gpu
        .iter()
        .zip(&cpu)
        .map(|(g, c)| (*g - *c).abs().max_element())
        .fold(0.0, f32::max))
}

/// A buffer with its memory from the host's allocator.
struct Buffer {
    buffer: vk::Buffer,
    allocation: Allocation,
}

/// An image with one view.
struct Image {
    image: vk::Image,
    view: vk::ImageView,
    allocation: Allocation,
}

/// The host: its device and everything it draws with.
struct Host {
    _entry: ash::Entry,
    instance: ash::Instance,
    debug: Option<(ash::ext::debug_utils::Instance, vk::DebugUtilsMessengerEXT)>,
    device: ash::Device,
    queue: vk::Queue,
    allocator: Option<Allocator>,
    color: Option<Image>,
    depth: Option<Image>,
    readback: Option<Buffer>,
    pool: vk::CommandPool,
    cmds: Vec<vk::CommandBuffer>,
    fences: Vec<vk::Fence>,
    /// Set 0: the camera (uniform); set 1: the palette at binding 2 (storage).
    set_layouts: [vk::DescriptorSetLayout; 2],
    layout: vk::PipelineLayout,
    descriptor_pool: vk::DescriptorPool,
    /// Per frame slot: (camera set, palette set), and their buffers.
    sets: Vec<[vk::DescriptorSet; 2]>,
    frame_buffers: Vec<Buffer>,
    palettes: Vec<Buffer>,
    vertices: Option<Buffer>,
    indices: Option<Buffer>,
    index_count: u32,
    /// By mode and whether it stores the normals.
    pipelines: Vec<(BlendMode, bool, vk::Pipeline)>,
    /// `vertexPipelineStoresAndAtomics`: the normal check's variants can run.
    can_capture: bool,
    normals: Option<Buffer>,
}

impl Host {
    fn new(validation: bool) -> Result<Host, Error> {
        // SAFETY: loading the system's libvulkan.
        let entry = unsafe { ash::Entry::load() }?;
        let app = vk::ApplicationInfo::default()
            .application_name(c"own_shader")
            .api_version(vk::API_VERSION_1_3);
        let layers = [c"VK_LAYER_KHRONOS_validation".as_ptr()];
        let extensions = [ash::ext::debug_utils::NAME.as_ptr()];
        let enabled = [vk::ValidationFeatureEnableEXT::SYNCHRONIZATION_VALIDATION];
        let mut features =
            vk::ValidationFeaturesEXT::default().enabled_validation_features(&enabled);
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
        // The first Vulkan 1.3 device with a graphics queue (the renderer's automatic choice
        // on a machine with one device, as CI's lavapipe).
        // SAFETY: queries on a live instance and its physical devices.
        let (physical_device, family) = unsafe { instance.enumerate_physical_devices() }?
            .into_iter()
            .find_map(|pd| {
                // SAFETY: as above.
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
        let can_capture = available.vertex_pipeline_stores_and_atomics == vk::TRUE;
        let core =
            vk::PhysicalDeviceFeatures::default().vertex_pipeline_stores_and_atomics(can_capture);
        let mut v13 = vk::PhysicalDeviceVulkan13Features::default()
            .dynamic_rendering(true)
            .synchronization2(true);
        let priorities = [1.0];
        let queues = [vk::DeviceQueueCreateInfo::default()
            .queue_family_index(family)
            .queue_priorities(&priorities)];
        let device_info = vk::DeviceCreateInfo::default()
            .queue_create_infos(&queues)
            .enabled_features(&core)
            .push_next(&mut v13);
        // SAFETY: the create-info borrows locals that outlive the call.
        let device = unsafe { instance.create_device(physical_device, &device_info, None) }?;
        // SAFETY: the family was created with one queue.
        let queue = unsafe { device.get_device_queue(family, 0) };
        let allocator = Allocator::new(&AllocatorCreateDesc {
            instance: instance.clone(),
            device: device.clone(),
            physical_device,
            debug_settings: Default::default(),
            buffer_device_address: false,
            allocation_sizes: Default::default(),
        })?;
        let mut host = Host {
            _entry: entry,
            instance,
            debug,
            device,
            queue,
            allocator: Some(allocator),
            color: None,
            depth: None,
            readback: None,
            pool: vk::CommandPool::null(),
            cmds: Vec::new(),
            fences: Vec::new(),
            set_layouts: [vk::DescriptorSetLayout::null(); 2],
            layout: vk::PipelineLayout::null(),
            descriptor_pool: vk::DescriptorPool::null(),
            sets: Vec::new(),
            frame_buffers: Vec::new(),
            palettes: Vec::new(),
            vertices: None,
            indices: None,
            index_count: 0,
            pipelines: Vec::new(),
            can_capture,
            normals: None,
        };
        // From here on `destroy` frees whatever was made, on every path.
        if let Err(e) = host.make_objects(family) {
            host.destroy();
            return Err(e);
        }
        Ok(host)
    }

    fn allocator(&mut self) -> &mut Allocator {
        self.allocator
            .as_mut()
            .expect("the allocator lives until destroy")
    }

    fn buffer(&mut self, size: u64, usage: vk::BufferUsageFlags) -> Result<Buffer, Error> {
        self.buffer_in(size, usage, MemoryLocation::CpuToGpu)
    }

    fn buffer_in(
        &mut self,
        size: u64,
        usage: vk::BufferUsageFlags,
        location: MemoryLocation,
    ) -> Result<Buffer, Error> {
        let info = vk::BufferCreateInfo::default()
            .size(size.max(4))
            .usage(usage);
        // SAFETY: a valid create-info; destroyed in `destroy`.
        let buffer = unsafe { self.device.create_buffer(&info, None) }?;
        // SAFETY: a buffer of this device.
        let requirements = unsafe { self.device.get_buffer_memory_requirements(buffer) };
        // Host-visible, written straight from the CPU: small and simple (an engine may stage
        // its vertices into device-local memory instead).
        let allocation = self.allocator().allocate(&AllocationCreateDesc {
            name: "own_shader buffer",
            requirements,
            location,
            linear: true,
            allocation_scheme: AllocationScheme::GpuAllocatorManaged,
        })?;
        // SAFETY: the allocation meets the buffer's requirements.
        unsafe {
            self.device
                .bind_buffer_memory(buffer, allocation.memory(), allocation.offset())
        }?;
        Ok(Buffer { buffer, allocation })
    }

    fn image(&mut self, format: vk::Format, usage: vk::ImageUsageFlags) -> Result<Image, Error> {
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
        // SAFETY: a valid create-info.
        let image = unsafe { self.device.create_image(&info, None) }?;
        // SAFETY: just created.
        let requirements = unsafe { self.device.get_image_memory_requirements(image) };
        let allocation = self.allocator().allocate(&AllocationCreateDesc {
            name: "own_shader image",
            requirements,
            location: MemoryLocation::GpuOnly,
            linear: false,
            allocation_scheme: AllocationScheme::GpuAllocatorManaged,
        })?;
        // SAFETY: the allocation meets the image's requirements.
        unsafe {
            self.device
                .bind_image_memory(image, allocation.memory(), allocation.offset())
        }?;
        let view_info = vk::ImageViewCreateInfo::default()
            .image(image)
            .view_type(vk::ImageViewType::TYPE_2D)
            .format(format)
            .subresource_range(range(aspect(format)));
        // SAFETY: the image is bound to memory.
        let view = unsafe { self.device.create_image_view(&view_info, None) }?;
        Ok(Image {
            image,
            view,
            allocation,
        })
    }

    /// Target, command buffers, fences, the two set layouts, the pipeline layout, the sets and
    /// the pipelines (one per mode: skinning.glsl with and without VKSKIN_DUALQUAT).
    fn make_objects(&mut self, family: u32) -> Result<(), Error> {
        use vk::ImageUsageFlags as U;
        self.color = Some(self.image(COLOR_FORMAT, U::COLOR_ATTACHMENT | U::TRANSFER_SRC)?);
        self.depth = Some(self.image(DEPTH_FORMAT, U::DEPTH_STENCIL_ATTACHMENT)?);
        let size = (WIDTH * HEIGHT * 4) as u64;
        self.readback = Some(self.buffer(size, vk::BufferUsageFlags::TRANSFER_DST)?);
        let d = &self.device;
        let pool_info = vk::CommandPoolCreateInfo::default()
            .queue_family_index(family)
            .flags(vk::CommandPoolCreateFlags::RESET_COMMAND_BUFFER);
        // SAFETY: (this whole block) valid create-infos on a live device; all destroyed in `destroy`.
        unsafe {
            self.pool = d.create_command_pool(&pool_info, None)?;
            let alloc = vk::CommandBufferAllocateInfo::default()
                .command_pool(self.pool)
                .level(vk::CommandBufferLevel::PRIMARY)
                .command_buffer_count(SLOTS as u32);
            self.cmds = d.allocate_command_buffers(&alloc)?;
            for _ in 0..SLOTS {
                let info = vk::FenceCreateInfo::default().flags(vk::FenceCreateFlags::SIGNALED);
                self.fences.push(d.create_fence(&info, None)?);
            }
            // The port, 1 of 4: the host's own layout, skinning.glsl's palette wherever the
            // host wants it, here set 1 binding 2 (VKSKIN_PALETTE_SET / _BINDING in the shader).
            let camera = [vk::DescriptorSetLayoutBinding::default()
                .binding(0)
                .descriptor_type(vk::DescriptorType::UNIFORM_BUFFER)
                .descriptor_count(1)
                .stage_flags(vk::ShaderStageFlags::VERTEX | vk::ShaderStageFlags::FRAGMENT)];
            let storage = |binding| {
                vk::DescriptorSetLayoutBinding::default()
                    .binding(binding)
                    .descriptor_type(vk::DescriptorType::STORAGE_BUFFER)
                    .descriptor_count(1)
                    .stage_flags(vk::ShaderStageFlags::VERTEX)
            };
            // Binding 3: the check's captured normals (only its variants use it).
            let palette = [storage(2), storage(3)];
            for (k, bindings) in [&camera[..], &palette[..]].into_iter().enumerate() {
                let info = vk::DescriptorSetLayoutCreateInfo::default().bindings(bindings);
                self.set_layouts[k] = d.create_descriptor_set_layout(&info, None)?;
            }
            let info = vk::PipelineLayoutCreateInfo::default().set_layouts(&self.set_layouts);
            self.layout = d.create_pipeline_layout(&info, None)?;
            let sizes = [
                vk::DescriptorPoolSize {
                    ty: vk::DescriptorType::UNIFORM_BUFFER,
                    descriptor_count: SLOTS as u32,
                },
                vk::DescriptorPoolSize {
                    ty: vk::DescriptorType::STORAGE_BUFFER,
                    descriptor_count: 2 * SLOTS as u32,
                },
            ];
            let info = vk::DescriptorPoolCreateInfo::default()
                .max_sets(2 * SLOTS as u32)
                .pool_sizes(&sizes);
            self.descriptor_pool = d.create_descriptor_pool(&info, None)?;
            for _ in 0..SLOTS {
                let info = vk::DescriptorSetAllocateInfo::default()
                    .descriptor_pool(self.descriptor_pool)
                    .set_layouts(&self.set_layouts);
                let sets = d.allocate_descriptor_sets(&info)?;
                self.sets.push([sets[0], sets[1]]);
            }
        }
        for slot in 0..SLOTS {
            let buffer = self.buffer(FRAME_BYTES, vk::BufferUsageFlags::UNIFORM_BUFFER)?;
            let info = [vk::DescriptorBufferInfo::default()
                .buffer(buffer.buffer)
                .range(vk::WHOLE_SIZE)];
            let write = vk::WriteDescriptorSet::default()
                .dst_set(self.sets[slot][0])
                .dst_binding(0)
                .descriptor_type(vk::DescriptorType::UNIFORM_BUFFER)
                .buffer_info(&info);
            // SAFETY: the set and the buffer are live; the set is not in use yet.
            unsafe { self.device.update_descriptor_sets(&[write], &[]) };
            self.frame_buffers.push(buffer);
        }
        let mut shaders = vec![
            (BlendMode::Linear, false, VERT),
            (BlendMode::DualQuat, false, VERT_DUALQUAT),
        ];
        if self.can_capture {
            shaders.push((BlendMode::Linear, true, VERT_NORMALS));
            shaders.push((BlendMode::DualQuat, true, VERT_DUALQUAT_NORMALS));
        }
        for (mode, capture, vert) in shaders {
            let pipeline = self.pipeline(vert)?;
            self.pipelines.push((mode, capture, pipeline));
        }
        Ok(())
    }

    /// The host's pipeline: its shaders, skinning.glsl's vertex input (from `SkinInputs`), the
    /// render state vkskin's pass uses for a closed mesh (back faces culled, depth LESS).
    fn pipeline(&self, vert: &[u8]) -> Result<vk::Pipeline, Error> {
        let d = &self.device;
        let module = |bytes: &[u8]| -> Result<vk::ShaderModule, Error> {
            let code = ash::util::read_spv(&mut Cursor::new(bytes))?;
            // SAFETY: valid SPIR-V from glslang; destroyed below.
            Ok(unsafe {
                d.create_shader_module(&vk::ShaderModuleCreateInfo::default().code(&code), None)
            }?)
        };
        let (vs, fs) = (module(vert)?, module(FRAG)?);
        let stages = [
            vk::PipelineShaderStageCreateInfo::default()
                .stage(vk::ShaderStageFlags::VERTEX)
                .module(vs)
                .name(c"main"),
            vk::PipelineShaderStageCreateInfo::default()
                .stage(vk::ShaderStageFlags::FRAGMENT)
                .module(fs)
                .name(c"main"),
        ];
        // The vertex layout, as vkskin::skin describes it (the blended modes': 28 bytes).
        let layout = BLEND_LAYOUT;
        let bindings = [vk::VertexInputBindingDescription::default()
            .binding(0)
            .stride(layout.0)];
        let attributes: Vec<_> = layout
            .1
            .iter()
            .map(|&(location, format, offset)| {
                vk::VertexInputAttributeDescription::default()
                    .location(location)
                    .binding(0)
                    .format(format)
                    .offset(offset)
            })
            .collect();
        let vertex_input = vk::PipelineVertexInputStateCreateInfo::default()
            .vertex_binding_descriptions(&bindings)
            .vertex_attribute_descriptions(&attributes);
        let input_assembly = vk::PipelineInputAssemblyStateCreateInfo::default()
            .topology(vk::PrimitiveTopology::TRIANGLE_LIST);
        let viewport = vk::PipelineViewportStateCreateInfo::default()
            .viewport_count(1)
            .scissor_count(1);
        let raster = vk::PipelineRasterizationStateCreateInfo::default()
            .polygon_mode(vk::PolygonMode::FILL)
            .cull_mode(vk::CullModeFlags::BACK)
            .front_face(vk::FrontFace::COUNTER_CLOCKWISE)
            .line_width(1.0);
        let multisample = vk::PipelineMultisampleStateCreateInfo::default()
            .rasterization_samples(vk::SampleCountFlags::TYPE_1);
        let depth = vk::PipelineDepthStencilStateCreateInfo::default()
            .depth_test_enable(true)
            .depth_write_enable(true)
            .depth_compare_op(vk::CompareOp::LESS);
        let blend_attachments = [vk::PipelineColorBlendAttachmentState::default()
            .color_write_mask(vk::ColorComponentFlags::RGBA)];
        let blend =
            vk::PipelineColorBlendStateCreateInfo::default().attachments(&blend_attachments);
        let dynamic_states = [vk::DynamicState::VIEWPORT, vk::DynamicState::SCISSOR];
        let dynamic = vk::PipelineDynamicStateCreateInfo::default().dynamic_states(&dynamic_states);
        let formats = [COLOR_FORMAT];
        let mut rendering = vk::PipelineRenderingCreateInfo::default()
            .color_attachment_formats(&formats)
            .depth_attachment_format(DEPTH_FORMAT);
        let info = vk::GraphicsPipelineCreateInfo::default()
            .stages(&stages)
            .vertex_input_state(&vertex_input)
            .input_assembly_state(&input_assembly)
            .viewport_state(&viewport)
            .rasterization_state(&raster)
            .multisample_state(&multisample)
            .depth_stencil_state(&depth)
            .color_blend_state(&blend)
            .dynamic_state(&dynamic)
            .layout(self.layout)
            .push_next(&mut rendering);
        // SAFETY: the create-info borrows locals alive for the call.
        let made = unsafe { d.create_graphics_pipelines(vk::PipelineCache::null(), &[info], None) };
        // SAFETY: the modules are no longer needed once the pipeline is made (or not).
        unsafe {
            d.destroy_shader_module(vs, None);
            d.destroy_shader_module(fs, None);
        }
        Ok(made.map_err(|(_, e)| e)?[0])
    }

    /// Once per mesh: the vertex and index buffers, and one palette buffer per frame slot.
    fn upload(&mut self, inputs: &SkinInputs, palette_bytes: usize) -> Result<(), Error> {
        // The pipelines were made for this layout; the inputs must have it.
        let layout: Vec<_> = inputs
            .attributes()
            .iter()
            .map(|a| (a.location, vk_format(a.format), a.offset))
            .collect();
        if (inputs.stride(), &layout[..]) != (BLEND_LAYOUT.0, BLEND_LAYOUT.1) {
            return Err("the pipelines were made for the blended modes' vertices".into());
        }
        self.wait_idle()?;
        self.free_mesh();
        let mut vertices = self.buffer(
            inputs.vertex_bytes().len() as u64,
            vk::BufferUsageFlags::VERTEX_BUFFER,
        )?;
        write(&mut vertices, inputs.vertex_bytes())?;
        self.vertices = Some(vertices);
        let index_bytes: Vec<u8> = inputs
            .indices()
            .iter()
            .flat_map(|i| i.to_ne_bytes())
            .collect();
        let mut indices =
            self.buffer(index_bytes.len() as u64, vk::BufferUsageFlags::INDEX_BUFFER)?;
        write(&mut indices, &index_bytes)?;
        self.indices = Some(indices);
        self.index_count = inputs.indices().len() as u32;
        let normals_size = inputs.vertex_count() as u64 * 16;
        let normals = self.buffer_in(
            normals_size,
            vk::BufferUsageFlags::STORAGE_BUFFER,
            MemoryLocation::GpuToCpu,
        )?;
        for slot in 0..SLOTS {
            let buffer = self.buffer(palette_bytes as u64, vk::BufferUsageFlags::STORAGE_BUFFER)?;
            let infos = [
                [vk::DescriptorBufferInfo::default()
                    .buffer(buffer.buffer)
                    .range(vk::WHOLE_SIZE)],
                [vk::DescriptorBufferInfo::default()
                    .buffer(normals.buffer)
                    .range(vk::WHOLE_SIZE)],
            ];
            let writes = [2, 3].map(|binding| {
                vk::WriteDescriptorSet::default()
                    .dst_set(self.sets[slot][1])
                    .dst_binding(binding)
                    .descriptor_type(vk::DescriptorType::STORAGE_BUFFER)
                    .buffer_info(&infos[binding as usize - 2])
            });
            // SAFETY: the device is idle, so the set is not in use.
            unsafe { self.device.update_descriptor_sets(&writes, &[]) };
            self.palettes.push(buffer);
        }
        self.normals = Some(normals);
        Ok(())
    }

    /// One frame per palette, two in flight: wait for the slot's fence, write its camera and
    /// palette, record, submit. With `read_back`, the last frame's picture.
    fn draw(
        &mut self,
        mode: BlendMode,
        capture: bool,
        camera: &Camera,
        palettes: &[&[u8]],
        read_back: bool,
    ) -> Result<image::RgbaImage, Error> {
        let pipeline = self
            .pipelines
            .iter()
            .find(|&&(m, c, _)| (m, c) == (mode, capture))
            .map(|&(_, _, p)| p)
            .ok_or("no pipeline for this mode")?;
        let frame = frame_uniform(camera);
        for (i, palette) in palettes.iter().enumerate() {
            let slot = i % SLOTS;
            let fence = self.fences[slot];
            // SAFETY: the fence is this host's; after the wait its slot's buffers are free.
            unsafe {
                self.device.wait_for_fences(&[fence], true, u64::MAX)?;
                self.device.reset_fences(&[fence])?;
            }
            write(&mut self.palettes[slot], palette)?;
            write(&mut self.frame_buffers[slot], &frame)?;
            let last = read_back && i + 1 == palettes.len();
            self.record(slot, pipeline, last)?;
            let cmds = [vk::CommandBufferSubmitInfo::default().command_buffer(self.cmds[slot])];
            let submit = [vk::SubmitInfo2::default().command_buffer_infos(&cmds)];
            // SAFETY: recorded; what it uses lives until its fence is waited on.
            unsafe { self.device.queue_submit2(self.queue, &submit, fence) }?;
        }
        // SAFETY: waits on this host's fences.
        unsafe { self.device.wait_for_fences(&self.fences, true, u64::MAX) }?;
        let readback = self.readback.as_ref().ok_or("no read-back buffer")?;
        let pixels = readback
            .allocation
            .mapped_slice()
            .ok_or("the read-back buffer is not host-visible")?[..(WIDTH * HEIGHT * 4) as usize]
            .to_vec();
        Ok(image::RgbaImage::from_raw(WIDTH, HEIGHT, pixels).ok_or("short read-back")?)
    }

    /// The frame's commands: attachments into their layouts, begin rendering, the draw (the
    /// host's pipeline, its two sets, skinning.glsl's buffers), end, and the copy out.
    fn record(&self, slot: usize, pipeline: vk::Pipeline, read_back: bool) -> Result<(), Error> {
        use vk::AccessFlags2 as A;
        use vk::PipelineStageFlags2 as S;
        let (color, depth) = (
            self.color.as_ref().ok_or("no target")?,
            self.depth.as_ref().ok_or("no depth")?,
        );
        let (vertices, indices) = (
            self.vertices.as_ref().ok_or("no mesh")?,
            self.indices.as_ref().ok_or("no mesh")?,
        );
        let cmd = self.cmds[slot];
        // The previous frame (other slot) may still be drawing into the same attachments or
        // copying out of them: wait for those stages before overwriting.
        let to_attachments = [
            vk::ImageMemoryBarrier2::default()
                .src_stage_mask(S::COLOR_ATTACHMENT_OUTPUT | S::COPY)
                .src_access_mask(A::COLOR_ATTACHMENT_WRITE)
                .dst_stage_mask(S::COLOR_ATTACHMENT_OUTPUT)
                .dst_access_mask(A::COLOR_ATTACHMENT_WRITE)
                .old_layout(vk::ImageLayout::UNDEFINED)
                .new_layout(vk::ImageLayout::COLOR_ATTACHMENT_OPTIMAL)
                .image(color.image)
                .subresource_range(range(vk::ImageAspectFlags::COLOR)),
            vk::ImageMemoryBarrier2::default()
                .src_stage_mask(S::EARLY_FRAGMENT_TESTS | S::LATE_FRAGMENT_TESTS)
                .src_access_mask(A::DEPTH_STENCIL_ATTACHMENT_WRITE)
                .dst_stage_mask(S::EARLY_FRAGMENT_TESTS | S::LATE_FRAGMENT_TESTS)
                .dst_access_mask(
                    A::DEPTH_STENCIL_ATTACHMENT_WRITE | A::DEPTH_STENCIL_ATTACHMENT_READ,
                )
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
        let d = &self.device;
        let begin = vk::CommandBufferBeginInfo::default()
            .flags(vk::CommandBufferUsageFlags::ONE_TIME_SUBMIT);
        // SAFETY: the slot's fence was waited on, so its command buffer is free; every object
        // named lives until the frame's fence is waited on.
        unsafe {
            d.begin_command_buffer(cmd, &begin)?;
            d.cmd_pipeline_barrier2(
                cmd,
                &vk::DependencyInfo::default().image_memory_barriers(&to_attachments),
            );
            d.cmd_begin_rendering(cmd, &rendering);
            d.cmd_set_viewport(cmd, 0, &[viewport]);
            d.cmd_set_scissor(cmd, 0, &[area]);
            // the host's draw: its pipeline, its sets, vkskin's buffers. That is the port.
            d.cmd_bind_pipeline(cmd, vk::PipelineBindPoint::GRAPHICS, pipeline);
            d.cmd_bind_descriptor_sets(
                cmd,
                vk::PipelineBindPoint::GRAPHICS,
                self.layout,
                0,
                &self.sets[slot],
                &[],
            );
            d.cmd_bind_vertex_buffers(cmd, 0, &[vertices.buffer], &[0]);
            d.cmd_bind_index_buffer(cmd, indices.buffer, 0, vk::IndexType::UINT32);
            d.cmd_draw_indexed(cmd, self.index_count, 1, 0, 0, 0);
            d.cmd_end_rendering(cmd);
        }
        if read_back {
            let readback = self.readback.as_ref().ok_or("no read-back buffer")?;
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
            // The picture's copy and the vertex stage's stores (the normal check), for the host.
            let to_host = [vk::MemoryBarrier2::default()
                .src_stage_mask(S::COPY | S::VERTEX_SHADER)
                .src_access_mask(A::TRANSFER_WRITE | A::SHADER_STORAGE_WRITE)
                .dst_stage_mask(S::HOST)
                .dst_access_mask(A::HOST_READ)];
            // SAFETY: as above.
            unsafe {
                d.cmd_pipeline_barrier2(
                    cmd,
                    &vk::DependencyInfo::default().image_memory_barriers(&to_copy),
                );
                d.cmd_copy_image_to_buffer(
                    cmd,
                    color.image,
                    vk::ImageLayout::TRANSFER_SRC_OPTIMAL,
                    readback.buffer,
                    &region,
                );
                d.cmd_pipeline_barrier2(
                    cmd,
                    &vk::DependencyInfo::default().memory_barriers(&to_host),
                );
            }
        }
        // SAFETY: recording into this command buffer.
        unsafe { d.end_command_buffer(cmd) }?;
        Ok(())
    }

    /// The normals the last capturing draw stored, one per vertex.
    fn captured_normals(&self, count: usize) -> Result<Vec<Vec3>, Error> {
        let bytes = self
            .normals
            .as_ref()
            .and_then(|b| b.allocation.mapped_slice())
            .ok_or("no captured normals")?;
        let floats: Vec<f32> = bytes
            .chunks_exact(4)
            .map(|c| f32::from_ne_bytes([c[0], c[1], c[2], c[3]]))
            .collect();
        Ok(floats
            .chunks_exact(4)
            .take(count)
            .map(|v| Vec3::new(v[0], v[1], v[2]))
            .collect())
    }

    fn wait_idle(&self) -> Result<(), Error> {
        if !self.fences.is_empty() {
            // SAFETY: waits on this host's fences (all created signalled).
            unsafe { self.device.wait_for_fences(&self.fences, true, u64::MAX) }?;
        }
        Ok(())
    }

    fn free_buffer(&mut self, buffer: Buffer) {
        // SAFETY: the caller waited for every frame that used it.
        unsafe { self.device.destroy_buffer(buffer.buffer, None) };
        if let Err(e) = self.allocator().free(buffer.allocation) {
            eprintln!("own_shader: freeing a buffer: {e}");
        }
    }

    fn free_mesh(&mut self) {
        let mut old: Vec<Buffer> = self.palettes.drain(..).collect();
        old.extend(self.vertices.take());
        old.extend(self.indices.take());
        old.extend(self.normals.take());
        for b in old {
            self.free_buffer(b);
        }
    }

    /// Everything, in reverse, after the last frame's fence.
    fn destroy(mut self) {
        if let Err(e) = self.wait_idle() {
            eprintln!("own_shader: waiting for the last frames: {e}");
        }
        self.free_mesh();
        let mut old: Vec<Buffer> = self.frame_buffers.drain(..).collect();
        old.extend(self.readback.take());
        for b in old {
            self.free_buffer(b);
        }
        let d = &self.device;
        // SAFETY: every frame was waited on; each handle is this host's (null ones are ignored).
        unsafe {
            for &(_, _, p) in &self.pipelines {
                d.destroy_pipeline(p, None);
            }
            d.destroy_pipeline_layout(self.layout, None);
            d.destroy_descriptor_pool(self.descriptor_pool, None);
            for &l in &self.set_layouts {
                d.destroy_descriptor_set_layout(l, None);
            }
            for &f in &self.fences {
                d.destroy_fence(f, None);
            }
            d.destroy_command_pool(self.pool, None);
        }
        for image in [self.color.take(), self.depth.take()].into_iter().flatten() {
            // SAFETY: as above.
            unsafe {
                self.device.destroy_image_view(image.view, None);
                self.device.destroy_image(image.image, None);
            }
            if let Err(e) = self.allocator().free(image.allocation) {
                eprintln!("own_shader: freeing an image: {e}");
            }
        }
        drop(self.allocator.take()); // before the device: its Drop frees the device memory
                                     // SAFETY: every child object is destroyed.
        unsafe {
            self.device.destroy_device(None);
            if let Some((loader, messenger)) = self.debug.take() {
                loader.destroy_debug_utils_messenger(messenger, None);
            }
            self.instance.destroy_instance(None);
        }
    }
}

/// The blended modes' vertex layout: stride and (location, format, offset), what the pipelines
/// are made for; `Host::upload` checks that `SkinInputs` says the same.
const BLEND_LAYOUT: (u32, &[(u32, vk::Format, u32)]) = (
    28,
    &[
        (0, vk::Format::R32G32B32_SFLOAT, 0),
        (1, vk::Format::R16G16B16A16_UINT, 12),
        (2, vk::Format::R16G16B16A16_UNORM, 20),
    ],
);

fn vk_format(format: AttributeFormat) -> vk::Format {
    match format {
        AttributeFormat::Vec3F32 => vk::Format::R32G32B32_SFLOAT,
        AttributeFormat::U32 => vk::Format::R32_UINT,
        AttributeFormat::U16x4 => vk::Format::R16G16B16A16_UINT,
        AttributeFormat::Unorm16x4 => vk::Format::R16G16B16A16_UNORM,
    }
}

/// The shaders' `Frame` block (std140): clip_from_world, then the key and fill lights
/// (direction, strength) and the up axis with the ambient term.
const FRAME_BYTES: u64 = 112;

fn frame_uniform(camera: &Camera) -> Vec<u8> {
    let clip_from_world: Mat4 = camera.clip_from_world();
    let mut floats = clip_from_world.to_cols_array().to_vec();
    floats.extend(camera.key_light.extend(KEY).to_array());
    floats.extend(camera.fill_light.extend(FILL).to_array());
    floats.extend(camera.up.extend(AMBIENT).to_array());
    floats.iter().flat_map(|f| f.to_ne_bytes()).collect()
}

fn write(buffer: &mut Buffer, bytes: &[u8]) -> Result<(), Error> {
    let mapped = buffer
        .allocation
        .mapped_slice_mut()
        .ok_or("a host buffer is not mapped")?;
    mapped
        .get_mut(..bytes.len())
        .ok_or("a buffer is too small")?
        .copy_from_slice(bytes);
    Ok(())
}

fn aspect(format: vk::Format) -> vk::ImageAspectFlags {
    if format == DEPTH_FORMAT {
        vk::ImageAspectFlags::DEPTH
    } else {
        vk::ImageAspectFlags::COLOR
    }
}

fn range(aspect: vk::ImageAspectFlags) -> vk::ImageSubresourceRange {
    vk::ImageSubresourceRange::default()
        .aspect_mask(aspect)
        .level_count(1)
        .layer_count(1)
}

/// Prints `log` warnings and errors (vkskin's validation messages) to stderr.
struct StderrLogger;

impl log::Log for StderrLogger {
    fn enabled(&self, metadata: &log::Metadata) -> bool {
        metadata.level() <= log::Level::Warn
    }
    fn log(&self, record: &log::Record) {
        if self.enabled(record.metadata()) {
            eprintln!("{}: {}", record.level(), record.args());
        }
    }
    fn flush(&self) {}
}
