//! A Vulkan object dropped without its `destroy` is reported, not silently leaked: an error in
//! the log in release builds (what `cargo test --release` runs) and a panic in debug builds.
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
    // In debug builds the drop panics (after logging); in release it only logs.
    let dropped = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| drop(buffer)));
    assert_eq!(dropped.is_err(), cfg!(debug_assertions));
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
