//! A Vulkan object dropped without its `destroy` is reported, not silently leaked: an error in
//! the log, in every build. Never a panic: objects are dropped that way on a host's error path,
//! and a panic there would hide the host's own error (exit 101).
//! This test leaks on purpose, so it lives in its own test binary: the validation layer's and
//! gpu-allocator's complaints at teardown are expected here and fail no other test.

use vkskin::gpu::buffer::Buffer;
use vkskin::gpu::context::Context;
use vkskin::gpu::testing::CountingLogger;

#[test]
fn a_buffer_dropped_without_destroy_is_reported() {
    let log = CountingLogger::install();
    let mut ctx = Context::new(None, false).expect("a Vulkan device (run scripts/deps.sh)");
    let (device, allocator) = ctx.device_and_allocator();
    let buffer = Buffer::new(
        device,
        allocator,
        "forgotten",
        64,
        ash::vk::BufferUsageFlags::STORAGE_BUFFER,
        gpu_allocator::MemoryLocation::CpuToGpu,
    )
    .expect("a buffer");
    let before = log.count_containing("a Buffer was dropped without destroy()");
    // Debug builds used to panic here (after logging); no build does now.
    let dropped = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| drop(buffer)));
    assert!(dropped.is_ok(), "dropping a leaked buffer panicked");
    assert_eq!(
        log.count_containing("a Buffer was dropped without destroy()"),
        before + 1,
        "the forgotten destroy was not reported"
    );
    // A properly destroyed one says nothing.
    let (device, allocator) = ctx.device_and_allocator();
    Buffer::new(
        device,
        allocator,
        "destroyed",
        64,
        ash::vk::BufferUsageFlags::STORAGE_BUFFER,
        gpu_allocator::MemoryLocation::CpuToGpu,
    )
    .expect("a buffer")
    .destroy(device, allocator);
    assert_eq!(
        log.count_containing("dropped without destroy()"),
        before + 1
    );
    ctx.destroy();
}
