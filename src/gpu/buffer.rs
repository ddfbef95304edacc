//! A buffer and its memory, and the one-time upload of vertices and indices.
//!
//! Owns: one `VkBuffer` and its gpu-allocator `Allocation` per [`Buffer`]; during an upload, a
//! staging buffer, a command buffer and a fence, all gone when [`upload`] returns.
//!
//! Where memory lives says how it is used: `GpuOnly` for data written once and read by every
//! draw (the joint-space vertices, the indices), `CpuToGpu` for data the CPU rewrites each frame
//! (the joint matrices), `GpuToCpu` for data the CPU reads back (pixels, captures). On lavapipe all
//! three are the same memory type, so only reading the code catches a wrong choice.

use ash::vk;
use gpu_allocator::vulkan::{Allocation, AllocationCreateDesc, AllocationScheme, Allocator};
use gpu_allocator::MemoryLocation;

use super::{as_bytes, Error, MustDestroy, Plain, Result, VkResultExt};

/// A `VkBuffer` bound to its own allocation. Destroy it with [`Buffer::destroy`]; one dropped
/// without it is reported (an error in the log, never a panic).
pub struct Buffer {
    buffer: vk::Buffer,
    allocation: Allocation,
    size: vk::DeviceSize,
    guard: MustDestroy,
}

impl Buffer {
    /// Creates a buffer of `size` bytes and binds fresh memory in `location` to it.
    pub fn new(
        device: &ash::Device,
        allocator: &mut Allocator,
        name: &str,
        size: vk::DeviceSize,
        usage: vk::BufferUsageFlags,
        location: MemoryLocation,
    ) -> Result<Buffer> {
        let info = vk::BufferCreateInfo::default()
            .size(size.max(4)) // a zero-sized buffer is invalid; an empty mesh still gets one
            .usage(usage)
            .sharing_mode(vk::SharingMode::EXCLUSIVE);
        // SAFETY: a valid create-info; the buffer is destroyed on every path below.
        let buffer = unsafe { device.create_buffer(&info, None) }.vk("vkCreateBuffer")?;
        // SAFETY: the buffer was just created from this device.
        let requirements = unsafe { device.get_buffer_memory_requirements(buffer) };
        let allocation = allocator.allocate(&AllocationCreateDesc {
            name,
            requirements,
            location,
            linear: true,
            allocation_scheme: AllocationScheme::GpuAllocatorManaged,
        });
        let allocation = match allocation {
            Ok(a) => a,
            Err(source) => {
                // SAFETY: never used.
                unsafe { device.destroy_buffer(buffer, None) };
                return Err(Error::Alloc {
                    what: format!("{name} ({size} bytes)"),
                    source,
                });
            }
        };
        // SAFETY: the allocation satisfies the buffer's requirements and is not bound elsewhere.
        let bound =
            unsafe { device.bind_buffer_memory(buffer, allocation.memory(), allocation.offset()) };
        if let Err(result) = bound {
            // SAFETY: never used by the GPU.
            unsafe { device.destroy_buffer(buffer, None) };
            let _ = allocator.free(allocation);
            return Err(Error::Vk {
                call: "vkBindBufferMemory",
                result,
            });
        }
        Ok(Buffer {
            buffer,
            allocation,
            size,
            guard: MustDestroy::new("Buffer"),
        })
    }

    /// The `VkBuffer` handle (valid until [`Buffer::destroy`]).
    pub fn buffer(&self) -> vk::Buffer {
        self.buffer
    }

    /// The size asked for at creation, in bytes.
    pub fn size(&self) -> vk::DeviceSize {
        self.size
    }

    /// Copies `data` to the start of a host-visible buffer (`CpuToGpu`, `GpuToCpu`); returns
    /// the number of bytes written, which the per-frame stats add up.
    ///
    /// The caller makes sure the GPU is not reading this buffer (its frame's fence has signalled).
    pub fn write<T: Plain>(&mut self, data: &[T]) -> Result<u64> {
        let bytes = as_bytes(data);
        let mapped = self
            .allocation
            .mapped_slice_mut()
            .ok_or_else(|| Error::Usage("write() on a buffer that is not host-visible".into()))?;
        if bytes.len() > mapped.len() {
            return Err(Error::Usage(format!(
                "write() of {} bytes into a {}-byte buffer",
                bytes.len(),
                mapped.len()
            )));
        }
        mapped[..bytes.len()].copy_from_slice(bytes);
        Ok(bytes.len() as u64)
    }

    /// Copies `bytes` into a host-visible buffer at byte `offset` (a buffer that holds two
    /// things, as a motion block holds a camera and a palette); returns the bytes written. The
    /// GPU must not be reading it, as for [`Buffer::write`].
    pub fn write_at(&mut self, offset: u64, bytes: &[u8]) -> Result<u64> {
        let mapped = self.allocation.mapped_slice_mut().ok_or_else(|| {
            Error::Usage("write_at() on a buffer that is not host-visible".into())
        })?;
        let start = offset as usize;
        let end = start
            .checked_add(bytes.len())
            .filter(|&e| e <= mapped.len());
        let Some(end) = end else {
            return Err(Error::Usage(format!(
                "write_at() of {} bytes at {offset} into a {}-byte buffer",
                bytes.len(),
                mapped.len()
            )));
        };
        mapped[start..end].copy_from_slice(bytes);
        Ok(bytes.len() as u64)
    }

    /// The mapped bytes of a host-visible buffer, `size` long.
    pub fn mapped(&self) -> Result<&[u8]> {
        let mapped = self
            .allocation
            .mapped_slice()
            .ok_or_else(|| Error::Usage("read of a buffer that is not host-visible".into()))?;
        Ok(&mapped[..self.size as usize])
    }

    /// Frees the memory and destroys the buffer. The GPU must be done with it.
    pub fn destroy(self, device: &ash::Device, allocator: &mut Allocator) {
        let Buffer {
            buffer,
            allocation,
            guard,
            ..
        } = self;
        guard.defuse();
        // SAFETY: consumed, so no later use; the caller waited for the GPU.
        unsafe { device.destroy_buffer(buffer, None) };
        if let Err(e) = allocator.free(allocation) {
            log::warn!("freeing a buffer's memory failed: {e}");
        }
    }
}

/// Uploads `data` once into a new device-local (`GpuOnly`) buffer through a staging buffer:
/// CPU → staging (`CpuToGpu`) → `vkCmdCopyBuffer` → device-local. Waits for the copy, so the
/// staging buffer can go at once. `usage` is what the result is for (VERTEX_BUFFER, ...).
#[allow(clippy::too_many_arguments)]
pub fn upload<T: Plain>(
    device: &ash::Device,
    allocator: &mut Allocator,
    queue: vk::Queue,
    pool: vk::CommandPool,
    name: &str,
    data: &[T],
    usage: vk::BufferUsageFlags,
    consumer: (vk::PipelineStageFlags2, vk::AccessFlags2),
) -> Result<Buffer> {
    let size = std::mem::size_of_val(data) as vk::DeviceSize;
    let mut staging = Buffer::new(
        device,
        allocator,
        &format!("{name} (staging)"),
        size,
        vk::BufferUsageFlags::TRANSFER_SRC,
        MemoryLocation::CpuToGpu,
    )?;
    let result = (|| {
        staging.write(data)?;
        let target = Buffer::new(
            device,
            allocator,
            name,
            size,
            usage | vk::BufferUsageFlags::TRANSFER_DST,
            MemoryLocation::GpuOnly,
        )?;
        let copied = one_time_submit(device, queue, pool, |cmd| {
            let region = [vk::BufferCopy::default().size(size.max(4))];
            // The copy's writes must be visible to whatever reads the buffer next.
            let barrier = [vk::BufferMemoryBarrier2::default()
                .src_stage_mask(vk::PipelineStageFlags2::COPY)
                .src_access_mask(vk::AccessFlags2::TRANSFER_WRITE)
                .dst_stage_mask(consumer.0)
                .dst_access_mask(consumer.1)
                .buffer(target.buffer)
                .size(vk::WHOLE_SIZE)];
            // SAFETY: both buffers are alive until the submit below has completed.
            unsafe {
                device.cmd_copy_buffer(cmd, staging.buffer, target.buffer, &region);
                device.cmd_pipeline_barrier2(
                    cmd,
                    &vk::DependencyInfo::default().buffer_memory_barriers(&barrier),
                );
            }
        });
        match copied {
            Ok(()) => Ok(target),
            Err(e) => {
                target.destroy(device, allocator);
                Err(e)
            }
        }
    })();
    staging.destroy(device, allocator);
    result
}

/// Records `record` into a fresh command buffer, submits it and waits for it to finish.
pub fn one_time_submit(
    device: &ash::Device,
    queue: vk::Queue,
    pool: vk::CommandPool,
    record: impl FnOnce(vk::CommandBuffer),
) -> Result<()> {
    let alloc = vk::CommandBufferAllocateInfo::default()
        .command_pool(pool)
        .level(vk::CommandBufferLevel::PRIMARY)
        .command_buffer_count(1);
    // SAFETY: a valid pool of this device.
    let cmds = unsafe { device.allocate_command_buffers(&alloc) }.vk("vkAllocateCommandBuffers")?;
    let cmd = cmds[0];
    let result = (|| {
        let begin = vk::CommandBufferBeginInfo::default()
            .flags(vk::CommandBufferUsageFlags::ONE_TIME_SUBMIT);
        // SAFETY: a freshly allocated command buffer.
        unsafe { device.begin_command_buffer(cmd, &begin) }.vk("vkBeginCommandBuffer")?;
        record(cmd);
        // SAFETY: recording was begun above.
        unsafe { device.end_command_buffer(cmd) }.vk("vkEndCommandBuffer")?;
        // SAFETY: creating a fence has no preconditions.
        let fence = unsafe { device.create_fence(&vk::FenceCreateInfo::default(), None) }
            .vk("vkCreateFence")?;
        let cmd_infos = [vk::CommandBufferSubmitInfo::default().command_buffer(cmd)];
        let submit = [vk::SubmitInfo2::default().command_buffer_infos(&cmd_infos)];
        // SAFETY: the command buffer is recorded; we wait before anything it uses is freed.
        let submitted = unsafe { device.queue_submit2(queue, &submit, fence) }
            .vk("vkQueueSubmit2")
            .and_then(|()| {
                // SAFETY: the fence belongs to this device.
                unsafe { device.wait_for_fences(&[fence], true, u64::MAX) }.vk("vkWaitForFences")
            });
        // SAFETY: waited for (or never submitted).
        unsafe { device.destroy_fence(fence, None) };
        submitted
    })();
    // SAFETY: finished or never submitted.
    unsafe { device.free_command_buffers(pool, &cmds) };
    result
}

/// Records a barrier that makes `buffer`'s writes by `written` (stage, access) visible to the
/// host: before a fence wait and a read of its mapped memory. `cmd` is recording, outside
/// rendering.
pub fn barrier_to_host(
    device: &ash::Device,
    cmd: vk::CommandBuffer,
    buffer: vk::Buffer,
    written: (vk::PipelineStageFlags2, vk::AccessFlags2),
) {
    let to_host = [vk::BufferMemoryBarrier2::default()
        .src_stage_mask(written.0)
        .src_access_mask(written.1)
        .dst_stage_mask(vk::PipelineStageFlags2::HOST)
        .dst_access_mask(vk::AccessFlags2::HOST_READ)
        .buffer(buffer)
        .size(vk::WHOLE_SIZE)];
    // SAFETY: the caller's command buffer is recording, outside rendering.
    unsafe {
        device.cmd_pipeline_barrier2(
            cmd,
            &vk::DependencyInfo::default().buffer_memory_barriers(&to_host),
        );
    }
}
