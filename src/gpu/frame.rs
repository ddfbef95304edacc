//! One frame in flight of the offscreen and window harnesses: its command buffer, fence,
//! timing queries and read-back buffer. The frame's joint palette is the pass's
//! ([`super::pass::SkinPass::write_palette`]), one per frame slot.
//!
//! Owns, per frame (the renderer keeps [`FRAMES_IN_FLIGHT`] of them): a `VkCommandBuffer`, a
//! `VkFence`, a timestamp `VkQueryPool` and a read-back buffer (`GpuToCpu`).
//!
//! With two frames, the CPU writes frame N+1's joints while the GPU still reads frame N's: each
//! frame slot has its own palette, and a frame's fence is waited on before any of its memory is
//! rewritten.
//!
//! A window frame ([`SwapchainImage`]) adds two semaphores to the submission: it waits for the
//! swapchain image to be acquired before blitting onto it, and signals when the image may be
//! presented. Fences are for the CPU to wait on the GPU; semaphores order GPU work against the
//! presentation engine, which the CPU never waits on.

use ash::vk;
use gpu_allocator::vulkan::Allocator;
use gpu_allocator::MemoryLocation;

use super::buffer::Buffer;
use super::{Error, MustDestroy, Result, VkResultExt};

/// Frames the CPU may run ahead of the GPU.
pub const FRAMES_IN_FLIGHT: usize = 2;

/// What one frame cost.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct FrameStats {
    /// The frame's number, counting from 0.
    pub frame: u64,
    /// Bytes the CPU wrote into GPU-visible memory for this frame: joints × 64 when the GPU
    /// skins (whatever the vertex count), vertices × 16 when the CPU skins, 0 for a static mesh.
    /// Push constants (128 bytes, recorded into the command buffer) are not counted.
    pub bytes_written: u64,
    /// Draw commands recorded for the frame (figure, ground, bones; or the crowd's).
    pub draw_calls: u32,
    /// GPU time between the first and the last command, from timestamp queries; `None` where
    /// the queue has no timestamps.
    pub gpu_ms: Option<f64>,
    /// A crowd frame ([`super::Renderer::crowd_frame`]): members drawn per level of detail and
    /// culled, as the GPU's culling pass counted them.
    pub crowd: Option<super::crowd::CrowdCounts>,
}

/// A swapchain image that a frame is also copied onto, and the semaphores around it (see
/// `gpu::window`).
#[derive(Clone, Copy, Debug)]
pub struct SwapchainImage {
    /// The swapchain's image; the presentation engine owns it.
    pub image: vk::Image,
    /// Its size in pixels.
    pub extent: vk::Extent2D,
    /// Signalled by `vkAcquireNextImageKHR` when the presentation engine has let go of the image.
    pub acquired: vk::Semaphore,
    /// Signalled by this frame's submission; `vkQueuePresentKHR` waits on it.
    pub rendered: vk::Semaphore,
}

/// A submitted frame not yet collected.
#[derive(Clone, Copy, Debug)]
pub struct Pending {
    /// Whether the picture is read back when the frame is collected.
    pub read_back: bool,
    /// The frame's statistics so far; GPU time and crowd counts come at collection.
    pub stats: FrameStats,
    /// A crowd frame: its culling counts are read back when it is collected.
    pub crowd: bool,
}

/// The resources of one frame in flight. Destroy with [`Frame::destroy`]; one dropped without
/// it is reported (an error in the log, never a panic).
pub struct Frame {
    readback: Buffer,
    command_buffer: vk::CommandBuffer,
    /// Signalled when the GPU has finished this frame; created signalled.
    fence: vk::Fence,
    queries: Option<vk::QueryPool>,
    /// The submitted frame not yet collected, if any.
    pub pending: Option<Pending>,
    guard: MustDestroy,
}

impl Frame {
    /// Creates one frame's resources, with a read-back buffer of `readback_size` bytes.
    pub fn new(
        device: &ash::Device,
        allocator: &mut Allocator,
        command_pool: vk::CommandPool,
        readback_size: vk::DeviceSize,
        timestamps: bool,
        index: usize,
    ) -> Result<Frame> {
        let readback = Buffer::new(
            device,
            allocator,
            &format!("frame {index} read-back"),
            readback_size,
            vk::BufferUsageFlags::TRANSFER_DST,
            MemoryLocation::GpuToCpu,
        )?;
        let mut frame = Frame {
            readback,
            command_buffer: vk::CommandBuffer::null(),
            fence: vk::Fence::null(),
            queries: None,
            pending: None,
            guard: MustDestroy::new("Frame"),
        };
        if let Err(e) = frame.create_objects(device, command_pool, timestamps) {
            frame.destroy(device, allocator, command_pool);
            return Err(e);
        }
        Ok(frame)
    }

    fn create_objects(
        &mut self,
        device: &ash::Device,
        command_pool: vk::CommandPool,
        timestamps: bool,
    ) -> Result<()> {
        let alloc = vk::CommandBufferAllocateInfo::default()
            .command_pool(command_pool)
            .level(vk::CommandBufferLevel::PRIMARY)
            .command_buffer_count(1);
        // SAFETY: a valid pool.
        self.command_buffer =
            unsafe { device.allocate_command_buffers(&alloc) }.vk("vkAllocateCommandBuffers")?[0];
        // Signalled, so the first wait on a fresh frame returns at once.
        let info = vk::FenceCreateInfo::default().flags(vk::FenceCreateFlags::SIGNALED);
        // SAFETY: no preconditions.
        self.fence = unsafe { device.create_fence(&info, None) }.vk("vkCreateFence")?;
        if timestamps {
            let info = vk::QueryPoolCreateInfo::default()
                .query_type(vk::QueryType::TIMESTAMP)
                .query_count(2);
            // SAFETY: no preconditions.
            self.queries =
                Some(unsafe { device.create_query_pool(&info, None) }.vk("vkCreateQueryPool")?);
        }
        Ok(())
    }

    /// Re-creates the read-back buffer for a picture of `size` bytes (after the target was
    /// resized). The frame must be idle.
    pub fn resize_readback(
        &mut self,
        device: &ash::Device,
        allocator: &mut Allocator,
        index: usize,
        size: vk::DeviceSize,
    ) -> Result<()> {
        let readback = Buffer::new(
            device,
            allocator,
            &format!("frame {index} read-back"),
            size,
            vk::BufferUsageFlags::TRANSFER_DST,
            MemoryLocation::GpuToCpu,
        )?;
        std::mem::replace(&mut self.readback, readback).destroy(device, allocator);
        Ok(())
    }

    /// Waits until the GPU has finished this frame (returns at once for a fresh frame).
    pub fn wait(&self, device: &ash::Device) -> Result<()> {
        // SAFETY: the fence belongs to this device.
        unsafe { device.wait_for_fences(&[self.fence], true, u64::MAX) }.vk("vkWaitForFences")
    }

    /// Begins this frame's command buffer (the fence was waited on, so it is not pending) and
    /// writes the first timestamp. Returns the command buffer, recording.
    pub fn begin_commands(&self, device: &ash::Device) -> Result<vk::CommandBuffer> {
        let cmd = self.command_buffer;
        let begin = vk::CommandBufferBeginInfo::default()
            .flags(vk::CommandBufferUsageFlags::ONE_TIME_SUBMIT);
        // SAFETY: the frame's fence was waited on, so the command buffer is not pending; the
        // pool was created with RESET_COMMAND_BUFFER.
        unsafe {
            device
                .reset_command_buffer(cmd, vk::CommandBufferResetFlags::empty())
                .vk("vkResetCommandBuffer")?;
            device
                .begin_command_buffer(cmd, &begin)
                .vk("vkBeginCommandBuffer")?;
            if let Some(q) = self.queries {
                device.cmd_reset_query_pool(cmd, q, 0, 2);
                device.cmd_write_timestamp2(cmd, vk::PipelineStageFlags2::TOP_OF_PIPE, q, 0);
            }
        }
        Ok(cmd)
    }

    /// Writes the last timestamp and ends the command buffer: it is ready for
    /// [`Frame::submit`].
    pub fn end_commands(&self, device: &ash::Device) -> Result<()> {
        let cmd = self.command_buffer;
        // SAFETY: recording, begun by begin_commands.
        unsafe {
            if let Some(q) = self.queries {
                device.cmd_write_timestamp2(cmd, vk::PipelineStageFlags2::BOTTOM_OF_PIPE, q, 1);
            }
            device.end_command_buffer(cmd).vk("vkEndCommandBuffer")
        }
    }

    /// Ends a command buffer whose recording failed part-way; it is never submitted (the next
    /// [`Frame::begin_commands`] resets it).
    pub fn abandon_commands(&self, device: &ash::Device) {
        // SAFETY: recording; a command buffer ended with an error is reset before reuse.
        unsafe {
            let _ = device.end_command_buffer(self.command_buffer);
        }
    }

    /// The host-visible buffer the picture is copied into ([`super::target::Target::copy_to`]).
    pub fn readback_buffer(&self) -> vk::Buffer {
        self.readback.buffer()
    }

    /// The read-back picture's bytes, once the frame's fence has signalled.
    pub fn readback(&self) -> Result<&[u8]> {
        self.readback.mapped()
    }

    /// Submits the recorded command buffer; the fence signals when the GPU is done. A window
    /// frame waits for its image's `acquired` semaphore at the blit and signals `rendered` when
    /// everything is done.
    pub fn submit(
        &mut self,
        device: &ash::Device,
        queue: vk::Queue,
        pending: Pending,
        swapchain: Option<&SwapchainImage>,
    ) -> Result<()> {
        let cmds = [vk::CommandBufferSubmitInfo::default().command_buffer(self.command_buffer)];
        // The wait stage is the blit's, the first use of the image (see Target::blit_to): the
        // drawing itself goes ahead while the presentation engine still holds the image.
        let waits: Vec<_> = swapchain
            .map(|s| {
                vk::SemaphoreSubmitInfo::default()
                    .semaphore(s.acquired)
                    .stage_mask(vk::PipelineStageFlags2::BLIT)
            })
            .into_iter()
            .collect();
        let signals: Vec<_> = swapchain
            .map(|s| {
                vk::SemaphoreSubmitInfo::default()
                    .semaphore(s.rendered)
                    .stage_mask(vk::PipelineStageFlags2::ALL_COMMANDS)
            })
            .into_iter()
            .collect();
        let submit = [vk::SubmitInfo2::default()
            .wait_semaphore_infos(&waits)
            .command_buffer_infos(&cmds)
            .signal_semaphore_infos(&signals)];
        // SAFETY: the fence was waited on (the frame is idle); submission makes the CPU's
        // writes to the mapped joints buffer visible to the GPU (host writes before a submit
        // are covered by its implicit host-write memory dependency).
        unsafe { device.reset_fences(&[self.fence]) }.vk("vkResetFences")?;
        // SAFETY: as above; the command buffer was ended by `end_commands`.
        if let Err(result) = unsafe { device.queue_submit2(queue, &submit, self.fence) } {
            // Nothing will ever signal the fence just reset, and every later use of this frame
            // starts by waiting on it: put a signalled one in its place.
            let info = vk::FenceCreateInfo::default().flags(vk::FenceCreateFlags::SIGNALED);
            // SAFETY: the submission failed, so the GPU holds no reference to the old fence.
            unsafe { device.destroy_fence(self.fence, None) };
            // SAFETY: a plain create-info on a valid device.
            self.fence = unsafe { device.create_fence(&info, None) }.vk("vkCreateFence")?;
            return Err(Error::Vk {
                call: "vkQueueSubmit2",
                result,
            });
        }
        self.pending = Some(pending);
        Ok(())
    }

    /// GPU milliseconds of the finished frame, from its two timestamps.
    pub fn gpu_ms(&self, device: &ash::Device, timestamp_period_ns: f32) -> Option<f64> {
        let q = self.queries?;
        let mut ticks = [0u64; 2];
        // SAFETY: the frame's fence has signalled, so both timestamps are written.
        let ok = unsafe {
            device.get_query_pool_results(
                q,
                0,
                &mut ticks,
                vk::QueryResultFlags::TYPE_64 | vk::QueryResultFlags::WAIT,
            )
        };
        ok.ok()?;
        Some(ticks[1].saturating_sub(ticks[0]) as f64 * timestamp_period_ns as f64 * 1e-6)
    }

    /// Destroys the frame's objects. The GPU must be done with it.
    pub fn destroy(self, device: &ash::Device, allocator: &mut Allocator, pool: vk::CommandPool) {
        let Frame {
            readback,
            command_buffer,
            fence,
            queries,
            guard,
            ..
        } = self;
        guard.defuse();
        // SAFETY: consumed; the caller waited for the GPU. Null handles are ignored.
        unsafe {
            if let Some(q) = queries {
                device.destroy_query_pool(q, None);
            }
            device.destroy_fence(fence, None);
            if command_buffer != vk::CommandBuffer::null() {
                device.free_command_buffers(pool, &[command_buffer]);
            }
        }
        readback.destroy(device, allocator);
    }
}
