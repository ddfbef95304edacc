//! `SkinPass` in a host's frame, as an engine uses it: the host's attachments (a depth-stencil
//! target and a second colour target), its depth convention, its pipeline cache, its frames in
//! flight, and its error paths. The full host is `examples/own_device.rs`, compiled in here as
//! a module and run several ways; the error paths use vkskin's own `Context` as the host's
//! device. Everything runs under validation (with synchronization validation), and any
//! WARNING or ERROR message fails the test.

use std::sync::atomic::Ordering;
use std::sync::Mutex;

use ash::vk;
use glam::Vec3;
use vkskin::gpu::buffer::Buffer;
use vkskin::gpu::context::Context;
use vkskin::gpu::pass::MeshId;
use vkskin::gpu::target::{Target, COLOR_FORMAT};
use vkskin::gpu::testing::{arm_mesh, arm_pose, CountingLogger};
use vkskin::gpu::{Camera, DepthConvention, Error, PassDevice, PassOptions, Shading, SkinPass};

#[allow(dead_code)]
#[path = "../examples/own_device.rs"]
mod own_device;

/// The host example counts validation messages in one static, and every test here creates a
/// device: one at a time.
static ONE_AT_A_TIME: Mutex<()> = Mutex::new(());

fn lock() -> std::sync::MutexGuard<'static, ()> {
    ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner())
}

fn host(options: own_device::HostOptions) -> own_device::HostRun {
    let run = own_device::run(&options).expect("the host example runs");
    let problems = run.problems();
    assert!(problems.is_empty(), "{problems:#?}");
    assert_eq!(run.messages, 0, "validation messages (see stderr)");
    run
}

#[test]
fn a_stencil_attachment_and_a_second_colour_target_validate_and_the_second_is_left_alone() {
    let _one = lock();
    // HostRun::problems checks the second target kept its clear colour in every picture, and
    // the run validates clean with a D24S8/D32S8 attachment bound as depth *and* stencil
    // (VUID-vkCmdDrawIndexed-pStencilAttachment-06182 and colorAttachmentCount-06179 otherwise).
    let run = host(own_device::HostOptions {
        pipeline_cache: false,
        ..Default::default()
    });
    assert_eq!(
        run.pictures.len(),
        2,
        "the last linear and dual quaternion frames"
    );
    assert!(matches!(
        run.depth_stencil_format,
        vk::Format::D24_UNORM_S8_UINT | vk::Format::D32_SFLOAT_S8_UINT
    ));
}

#[test]
fn reverse_z_draws_the_picture_that_less_with_a_clear_of_one_draws() {
    let _one = lock();
    let standard = host(own_device::HostOptions {
        pipeline_cache: false,
        ..Default::default()
    });
    let reverse = host(own_device::HostOptions {
        depth: DepthConvention::ReverseZ,
        pipeline_cache: false,
        ..Default::default()
    });
    for ((a, _, mode, frame), (b, _, _, _)) in standard.pictures.iter().zip(&reverse.pictures) {
        // The same triangles, the same x, y and w: only depth precision differs (24-bit
        // unorm depth either way), which can flip a pixel where two surfaces nearly touch.
        // A depth test the wrong way round would show the figure's back (or nothing).
        let differing = a
            .pixels()
            .zip(b.pixels())
            .filter(|(p, q)| {
                p.0.iter()
                    .zip(q.0.iter())
                    .any(|(x, y)| (*x as i32 - *y as i32).abs() > 2)
            })
            .count();
        assert!(
            differing <= 20,
            "frame {frame} ({}): {differing} pixels differ between LESS/1.0 and reverse-Z",
            mode.name()
        );
    }
}

#[test]
fn the_pass_makes_its_pipelines_through_the_hosts_pipeline_cache_and_validates() {
    let _one = lock();
    let without = host(own_device::HostOptions {
        pipeline_cache: false,
        ..Default::default()
    });
    assert_eq!(without.cache_bytes, 0);
    // Every pipeline of the pass (rigid, linear and dual quaternion) made with the host's
    // cache, under validation: a cache of another device, or one used after destruction, is
    // reported. Its data is at least the 32-byte header (VkPipelineCacheHeaderVersionOne);
    // drivers that keep pipelines there (most desktop GPUs) return more, lavapipe (Mesa 22.3)
    // returns only the header, so the size cannot show more here.
    let with = host(own_device::HostOptions::default());
    assert!(
        with.cache_bytes >= 32,
        "the cache's data is {} bytes, less than its header",
        with.cache_bytes
    );
}

fn context() -> Context {
    let ctx = Context::new(None, true).expect("a Vulkan device (run scripts/deps.sh)");
    assert!(ctx.validation_active(), "the validation layer is installed");
    ctx
}

/// What an engine writes: make the pass with `?`, use it with `?`, destroy it.
fn host_function(
    ctx: &mut Context,
    options: &PassOptions,
    joint_count: usize,
) -> Result<(), Error> {
    let (host, allocator) = PassDevice::from_context(ctx);
    let mut pass = SkinPass::new(&host, allocator, options)?;
    let (vertices, indices) = arm_mesh();
    pass.upload_mesh(allocator, &vertices, &indices, joint_count)?;
    pass.destroy(allocator);
    Ok(())
}

#[test]
fn a_colour_format_the_device_cannot_render_to_is_an_error_and_nothing_is_made() {
    let _one = lock();
    let mut ctx = context();
    let messages = ctx.messages();
    // A compressed format is never a colour attachment.
    let options = PassOptions {
        color_formats: vec![vk::Format::BC1_RGBA_SRGB_BLOCK],
        ..PassOptions::default()
    };
    let e = host_function(&mut ctx, &options, 2).expect_err("BC1 cannot be rendered to");
    assert!(
        matches!(e, Error::UnsupportedFormat { .. }) && e.to_string().contains("BC1"),
        "{e}"
    );
    // A depth format as the stencil format, and one without the device's support, likewise.
    let options = PassOptions {
        stencil_format: vk::Format::D32_SFLOAT,
        ..PassOptions::default()
    };
    let e = host_function(&mut ctx, &options, 2).expect_err("D32_SFLOAT has no stencil");
    assert!(matches!(e, Error::UnsupportedFormat { .. }), "{e}");
    // Before the check, the pipelines were made for the format: an invalid
    // vkCreateGraphicsPipelines, which validation reports. Now nothing is made, so nothing
    // leaks either (VUID-vkDestroyDevice-device-00378 at teardown).
    ctx.destroy();
    assert_eq!(messages.load(Ordering::SeqCst), 0, "validation messages");
}

#[test]
fn a_question_mark_after_new_returns_the_hosts_error_and_reports_the_leak_without_panicking() {
    let _one = lock();
    let log = CountingLogger::install();
    let mut ctx = context();
    let before = log.count_containing("a SkinPass was dropped without destroy()");
    // The arm's vertices are bound to joints 0 and 1: a one-joint skeleton is refused, and
    // the `?` drops the pass on the host's error path.
    let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        host_function(&mut ctx, &PassOptions::default(), 1)
    }));
    let e = result
        .expect("no panic: dropping the pass on an error path must not hide the host's error")
        .expect_err("a one-joint skeleton for a two-joint mesh");
    assert!(matches!(e, Error::InvalidMesh(_)), "{e}");
    assert_eq!(
        log.count_containing("a SkinPass was dropped without destroy()"),
        before + 1,
        "the leak is reported in the log"
    );
    // The leaked objects make validation speak at vkDestroyDevice: expected here.
    ctx.destroy();
}

/// Records one frame of `pass` into a fresh command buffer and submits it without waiting:
/// the command pool and the fence to wait on.
fn submit_frame(
    ctx: &Context,
    target: &Target,
    pass: &SkinPass,
    slot: usize,
    camera: &Camera,
    readback: Option<&Buffer>,
) -> (vk::CommandPool, vk::Fence) {
    submit_with(ctx, target, readback, &|cmd| {
        pass.record(cmd, slot, camera).expect("record");
    })
}

/// [`submit_frame`] with the draws `draw` records inside the target's rendering scope.
fn submit_with(
    ctx: &Context,
    target: &Target,
    readback: Option<&Buffer>,
    draw: &dyn Fn(vk::CommandBuffer),
) -> (vk::CommandPool, vk::Fence) {
    let device = ctx.device();
    let (queue, family) = ctx.queue();
    // SAFETY: (test) valid create-infos; everything is waited for and destroyed below.
    unsafe {
        let pool = device
            .create_command_pool(
                &vk::CommandPoolCreateInfo::default().queue_family_index(family),
                None,
            )
            .expect("a command pool");
        let cmd = device
            .allocate_command_buffers(
                &vk::CommandBufferAllocateInfo::default()
                    .command_pool(pool)
                    .command_buffer_count(1),
            )
            .expect("a command buffer")[0];
        device
            .begin_command_buffer(cmd, &vk::CommandBufferBeginInfo::default())
            .expect("begin");
        target.begin(device, cmd);
        draw(cmd);
        target.end(device, cmd, readback.map(|b| b.buffer()));
        device.end_command_buffer(cmd).expect("end");
        let fence = device
            .create_fence(&vk::FenceCreateInfo::default(), None)
            .expect("a fence");
        let cmds = [vk::CommandBufferSubmitInfo::default().command_buffer(cmd)];
        let submit = [vk::SubmitInfo2::default().command_buffer_infos(&cmds)];
        device.queue_submit2(queue, &submit, fence).expect("submit");
        (pool, fence)
    }
}

#[test]
fn a_removal_while_a_frame_is_in_flight_keeps_the_buffer_until_every_slot_came_round() {
    let _one = lock();
    let mut ctx = context();
    let messages = ctx.messages();
    let target = Target::new(&mut ctx, 64, 48, 1).expect("a target");
    let options = PassOptions {
        color_formats: vec![COLOR_FORMAT],
        depth_format: target.depth_format(),
        samples: target.samples(),
        frames_in_flight: 2,
        ..PassOptions::default()
    };
    let (host, allocator) = PassDevice::from_context(&mut ctx);
    let mut pass = SkinPass::new(&host, allocator, &options).expect("a pass");
    let (vertices, indices) = arm_mesh();
    pass.upload_mesh(allocator, &vertices, &indices, 2)
        .expect("the arm");
    let (min, max) = (Vec3::new(-1.0, 0.0, -1.0), Vec3::new(1.5, 2.0, 1.0));
    // A bones overlay, shown: the frame below reads its buffers.
    let bone = |x: f32, joint: u32| vkskin::mesh::SkinVertex {
        position: [x, 0.0, 0.0],
        joint,
    };
    let lines = [bone(0.0, 0), bone(1.0, 0), bone(0.0, 1), bone(0.9, 1)];
    pass.set_bones(allocator, Some(&lines)).expect("the bones");
    pass.show_bones(true);
    let camera = Camera::frame_box(min, max, Vec3::Y, 4.0 / 3.0);
    pass.write_palette(allocator, 0, &arm_pose(30.0))
        .expect("slot 0");
    let (pool, fence) = submit_frame(&ctx, &target, &pass, 0, &camera, None);
    // The frame reads the overlay's buffers; removing the overlay now must not destroy them
    // (VUID-vkDestroyBuffer-buffer-00922, a buffer in use), nor wait for the device.
    let (_, allocator) = ctx.device_and_allocator();
    pass.set_bones(allocator, None).expect("no bones");
    // Slot 1 comes round: its fence (none yet) is done; slot 0's frame is still in flight,
    // so the overlay stays.
    pass.write_palette(allocator, 1, &arm_pose(40.0))
        .expect("slot 1");
    let device = ctx.device().clone();
    // SAFETY: (test) the fence of the submit above.
    unsafe { device.wait_for_fences(&[fence], true, u64::MAX) }.expect("the frame");
    // Slot 0 comes round after its fence: now the overlay goes.
    let (_, allocator) = ctx.device_and_allocator();
    pass.write_palette(allocator, 0, &arm_pose(50.0))
        .expect("slot 0 again");
    pass.destroy(allocator);
    // SAFETY: (test) the frame is done.
    unsafe {
        device.destroy_fence(fence, None);
        device.destroy_command_pool(pool, None);
    }
    let (device, allocator) = ctx.device_and_allocator();
    target.destroy(device, allocator);
    ctx.destroy();
    assert_eq!(messages.load(Ordering::SeqCst), 0, "validation messages");
}

/// One frame of the arm drawn by a pass made with `options` into vkskin's offscreen target
/// (64×48, one sample), read back: the picture, and the validation messages of the whole run.
fn draw_arm(options: PassOptions) -> (image::RgbaImage, usize) {
    let mut ctx = context();
    let messages = ctx.messages();
    let target = Target::new(&mut ctx, 64, 48, 1).expect("a target");
    let options = PassOptions {
        color_formats: vec![COLOR_FORMAT],
        depth_format: target.depth_format(),
        samples: target.samples(),
        ..options
    };
    let (host, allocator) = PassDevice::from_context(&mut ctx);
    let mut pass = SkinPass::new(&host, allocator, &options).expect("a pass");
    let (vertices, indices) = arm_mesh();
    pass.upload_mesh(allocator, &vertices, &indices, 2)
        .expect("the arm");
    pass.write_palette(allocator, 0, &arm_pose(30.0))
        .expect("slot 0");
    let (device, allocator) = ctx.device_and_allocator();
    let readback = Buffer::new(
        device,
        allocator,
        "read-back",
        target.readback_size(),
        vk::BufferUsageFlags::TRANSFER_DST,
        gpu_allocator::MemoryLocation::GpuToCpu,
    )
    .expect("a read-back buffer");
    let camera = Camera::frame_box(
        Vec3::new(-0.7, 0.6, -0.4),
        Vec3::new(1.2, 2.2, 0.4),
        Vec3::Y,
        4.0 / 3.0,
    );
    let (pool, fence) = submit_frame(&ctx, &target, &pass, 0, &camera, Some(&readback));
    let device = ctx.device().clone();
    // SAFETY: (test) the fence of the submit above.
    unsafe { device.wait_for_fences(&[fence], true, u64::MAX) }.expect("the frame");
    let picture = target
        .to_image(readback.mapped().expect("mapped"))
        .expect("a picture");
    // SAFETY: (test) the frame is done.
    unsafe {
        device.destroy_fence(fence, None);
        device.destroy_command_pool(pool, None);
    }
    let (device, allocator) = ctx.device_and_allocator();
    readback.destroy(device, allocator);
    pass.destroy(allocator);
    target.destroy(device, allocator);
    ctx.destroy();
    (picture, messages.load(Ordering::SeqCst))
}

/// Pixels unlike the top-left one (the clear colour).
fn drawn(picture: &image::RgbaImage) -> usize {
    let background = picture.get_pixel(0, 0).0;
    picture.pixels().filter(|p| p.0 != background).count()
}

#[test]
fn depth_only_shading_writes_no_colour_and_validates() {
    let _one = lock();
    let (clay, messages) = draw_arm(PassOptions::default());
    assert_eq!(messages, 0, "validation messages");
    assert!(
        drawn(&clay) > 100,
        "the clay arm covers {} pixels",
        drawn(&clay)
    );
    let (depth_only, messages) = draw_arm(PassOptions {
        shading: Shading::DepthOnly,
        ..PassOptions::default()
    });
    assert_eq!(messages, 0, "validation messages");
    assert_eq!(drawn(&depth_only), 0, "a depth-only pass wrote colour");
}

#[test]
fn the_hosts_fragment_shader_replaces_the_clay_lighting() {
    let _one = lock();
    // A host's shader for the derivative path's inputs (world position, joint): vkskin's own
    // bones colour, which paints every fragment one cyan.
    let cyan = include_bytes!(concat!(env!("OUT_DIR"), "/bone.frag.spv")).to_vec();
    let is_cyan = |p: &image::Rgba<u8>| p.0[0] < 120 && p.0[1] > 200 && p.0[2] > 230;
    let derivatives = PassOptions {
        normals: Some(vkskin::gpu::NormalMode::Derivatives),
        ..PassOptions::default()
    };
    let (clay, messages) = draw_arm(derivatives.clone());
    assert_eq!(messages, 0, "validation messages");
    assert_eq!(clay.pixels().filter(|p| is_cyan(p)).count(), 0);
    let (host, messages) = draw_arm(PassOptions {
        shading: Shading::Host(cyan),
        ..derivatives
    });
    assert_eq!(messages, 0, "validation messages");
    let cyan_pixels = host.pixels().filter(|p| is_cyan(p)).count();
    assert_eq!(
        cyan_pixels,
        drawn(&clay),
        "every pixel the arm covers is the host's cyan"
    );
}

#[test]
fn the_hosts_cull_mode_replaces_the_closed_mesh_rule() {
    let _one = lock();
    // The arm is not closed (it has a zero-area triangle), so vkskin's rule draws it two-sided:
    // naming NONE gives the same picture, and culling both faces leaves nothing.
    let (rule, messages) = draw_arm(PassOptions::default());
    assert_eq!(messages, 0, "validation messages");
    let (none, messages) = draw_arm(PassOptions {
        cull: Some(vk::CullModeFlags::NONE),
        ..PassOptions::default()
    });
    assert_eq!(messages, 0, "validation messages");
    assert!(drawn(&rule) > 100);
    assert_eq!(rule, none, "NONE is what the rule chose for an open mesh");
    let (both, messages) = draw_arm(PassOptions {
        cull: Some(vk::CullModeFlags::FRONT_AND_BACK),
        ..PassOptions::default()
    });
    assert_eq!(messages, 0, "validation messages");
    assert_eq!(drawn(&both), 0, "culling both faces still drew the arm");
}

/// Two arms on one pass, each its own mesh with its own pose (the first moved left with its
/// elbow at 30°, the second right at 90°), recorded with `record_mesh` as `draw` says (first,
/// second) in one rendering scope: the picture and the run's validation messages.
fn two_arms(draw: (bool, bool)) -> (image::RgbaImage, usize) {
    let mut ctx = context();
    let messages = ctx.messages();
    let target = Target::new(&mut ctx, 160, 80, 1).expect("a target");
    let options = PassOptions {
        color_formats: vec![COLOR_FORMAT],
        depth_format: target.depth_format(),
        samples: target.samples(),
        ..PassOptions::default()
    };
    let (host, allocator) = PassDevice::from_context(&mut ctx);
    let mut pass = SkinPass::new(&host, allocator, &options).expect("a pass");
    let (vertices, indices) = arm_mesh();
    pass.upload_mesh(allocator, &vertices, &indices, 2)
        .expect("the first arm");
    let second = pass
        .add_mesh(allocator, &vertices, &indices, 2)
        .expect("the second arm");
    assert_ne!(second, MeshId::FIRST);
    assert_eq!(pass.mesh_count(), 2);
    let moved = |by: f32, pose: Vec<glam::Mat4>| -> Vec<glam::Mat4> {
        let m = glam::Mat4::from_translation(Vec3::new(by, 0.0, 0.0));
        pose.into_iter().map(|j| m * j).collect()
    };
    pass.write_mesh_palette(allocator, MeshId::FIRST, 0, &moved(-1.2, arm_pose(30.0)))
        .expect("the first arm's palette");
    pass.write_mesh_palette(allocator, second, 0, &moved(1.2, arm_pose(90.0)))
        .expect("the second arm's palette");
    let (device, allocator) = ctx.device_and_allocator();
    let readback = Buffer::new(
        device,
        allocator,
        "read-back",
        target.readback_size(),
        vk::BufferUsageFlags::TRANSFER_DST,
        gpu_allocator::MemoryLocation::GpuToCpu,
    )
    .expect("a read-back buffer");
    let camera = Camera::frame_box(
        Vec3::new(-2.0, 0.4, -0.5),
        Vec3::new(2.0, 2.4, 0.5),
        Vec3::Y,
        2.0,
    );
    let (view, lights) = (camera.view_for(pass.depth_convention()), camera.lighting());
    let (pool, fence) = submit_with(&ctx, &target, Some(&readback), &|cmd| {
        for (mesh, on) in [(MeshId::FIRST, draw.0), (second, draw.1)] {
            if on {
                pass.record_mesh(cmd, 0, mesh, &view, &lights)
                    .expect("record_mesh");
            }
        }
    });
    let device = ctx.device().clone();
    // SAFETY: (test) the fence of the submit above.
    unsafe { device.wait_for_fences(&[fence], true, u64::MAX) }.expect("the frame");
    let picture = target
        .to_image(readback.mapped().expect("mapped"))
        .expect("a picture");
    // SAFETY: (test) the frame is done.
    unsafe {
        device.destroy_fence(fence, None);
        device.destroy_command_pool(pool, None);
    }
    let (device, allocator) = ctx.device_and_allocator();
    readback.destroy(device, allocator);
    pass.destroy(allocator);
    target.destroy(device, allocator);
    ctx.destroy();
    (picture, messages.load(Ordering::SeqCst))
}

#[test]
fn two_meshes_with_their_own_poses_draw_in_one_rendering_scope() {
    let _one = lock();
    let (first, m1) = two_arms((true, false));
    let (second, m2) = two_arms((false, true));
    let (both, m3) = two_arms((true, true));
    assert_eq!((m1, m2, m3), (0, 0, 0), "validation messages");
    let background = both.get_pixel(0, 0).0;
    let covered = |p: &image::RgbaImage, x: u32, y: u32| p.get_pixel(x, y).0 != background;
    let (mut in_first, mut in_second) = (0, 0);
    for (x, y, pixel) in both.enumerate_pixels() {
        // Each arm on its own side, and the picture of both is each arm's where it covers.
        if covered(&first, x, y) {
            assert!(
                !covered(&second, x, y),
                "the arms overlap at ({x}, {y}): move them apart"
            );
            assert_eq!(pixel, first.get_pixel(x, y), "the first arm at ({x}, {y})");
            in_first += 1;
        } else if covered(&second, x, y) {
            assert_eq!(
                pixel,
                second.get_pixel(x, y),
                "the second arm at ({x}, {y})"
            );
            in_second += 1;
        } else {
            assert_eq!(
                pixel.0, background,
                "a pixel neither arm covers at ({x}, {y})"
            );
        }
    }
    assert!(in_first > 100, "the first arm covers {in_first} pixels");
    assert!(in_second > 100, "the second arm covers {in_second} pixels");
    // Their own poses: the second arm (elbow at 90°) is not the first one moved over.
    assert_ne!(
        in_first, in_second,
        "both arms cover as many pixels: the same pose?"
    );
}
