//! The offscreen render target and reading its pixels back.
//!
//! Owns: the colour `VkImage` (single-sample: what is read back), with 4× MSAA a multisampled
//! colour `VkImage` that resolves into it, and a depth `VkImage`; a `VkImageView` of each, and
//! their allocations.
//!
//! Teaches dynamic rendering's attachment description (`VkRenderingAttachmentInfo`, with the
//! MSAA resolve on the colour attachment) and the synchronization2 barriers around a frame:
//! UNDEFINED → attachment at the start (after the previous frame's copy has read it), attachment
//! → TRANSFER_SRC at the end, then a copy into a host-visible buffer and a barrier to the host.
//! For a window, [`Target::blit_to`] then copies the finished picture onto the swapchain image
//! (`vkCmdBlitImage` converts RGBA to the swapchain's BGRA) and leaves it ready to present.

use ash::vk;
use gpu_allocator::vulkan::{Allocation, AllocationCreateDesc, AllocationScheme, Allocator};
use gpu_allocator::MemoryLocation;

use super::context::Context;
use super::{Error, MustDestroy, Result, VkResultExt};

/// Colour format: sRGB, so the shaders light in linear space and the PNG gets sRGB bytes.
pub const COLOR_FORMAT: vk::Format = vk::Format::R8G8B8A8_SRGB;
/// Background, linear RGB.
pub const CLEAR_COLOR: [f32; 4] = [0.16, 0.19, 0.24, 1.0];

/// An image, its view and its memory. Destroyed by its [`Target`]; one dropped without that is
/// reported (an error in the log, never a panic).
pub struct Image {
    image: vk::Image,
    view: vk::ImageView,
    allocation: Allocation,
    guard: MustDestroy,
}

impl Image {
    /// A device-local 2D image of one mip level and layer, and its view of `aspect`.
    pub(crate) fn new(
        ctx: &mut Context,
        name: &str,
        extent: vk::Extent2D,
        format: vk::Format,
        samples: vk::SampleCountFlags,
        usage: vk::ImageUsageFlags,
        aspect: vk::ImageAspectFlags,
    ) -> Result<Image> {
        let device = &ctx.device;
        let info = vk::ImageCreateInfo::default()
            .image_type(vk::ImageType::TYPE_2D)
            .format(format)
            .extent(vk::Extent3D {
                width: extent.width,
                height: extent.height,
                depth: 1,
            })
            .mip_levels(1)
            .array_layers(1)
            .samples(samples)
            .tiling(vk::ImageTiling::OPTIMAL)
            .usage(usage)
            .initial_layout(vk::ImageLayout::UNDEFINED);
        // SAFETY: a valid create-info; destroyed on every failure path below.
        let image = unsafe { device.create_image(&info, None) }.vk("vkCreateImage")?;
        // SAFETY: just created from this device.
        let requirements = unsafe { device.get_image_memory_requirements(image) };
        let allocation = ctx.allocator.allocate(&AllocationCreateDesc {
            name,
            requirements,
            location: MemoryLocation::GpuOnly,
            linear: false,
            allocation_scheme: AllocationScheme::GpuAllocatorManaged,
        });
        let allocation = match allocation {
            Ok(a) => a,
            Err(source) => {
                // SAFETY: never used.
                unsafe { device.destroy_image(image, None) };
                return Err(Error::Alloc {
                    what: name.to_string(),
                    source,
                });
            }
        };
        // SAFETY: the allocation meets the image's requirements.
        let bound =
            unsafe { device.bind_image_memory(image, allocation.memory(), allocation.offset()) }
                .vk("vkBindImageMemory");
        let view = bound.and_then(|()| {
            let view_info = vk::ImageViewCreateInfo::default()
                .image(image)
                .view_type(vk::ImageViewType::TYPE_2D)
                .format(format)
                .subresource_range(range(aspect));
            // SAFETY: the image is bound to memory.
            unsafe { device.create_image_view(&view_info, None) }.vk("vkCreateImageView")
        });
        match view {
            Ok(view) => Ok(Image {
                image,
                view,
                allocation,
                guard: MustDestroy::new("Image"),
            }),
            Err(e) => {
                // SAFETY: never used by the GPU.
                unsafe { device.destroy_image(image, None) };
                let _ = ctx.allocator.free(allocation);
                Err(e)
            }
        }
    }

    /// The `VkImage` handle.
    pub fn image(&self) -> vk::Image {
        self.image
    }

    /// Its one `VkImageView` (the whole image).
    pub fn view(&self) -> vk::ImageView {
        self.view
    }

    pub(crate) fn destroy(self, device: &ash::Device, allocator: &mut Allocator) {
        let Image {
            image,
            view,
            allocation,
            guard,
        } = self;
        guard.defuse();
        // SAFETY: consumed; the caller waited for the GPU.
        unsafe {
            device.destroy_image_view(view, None);
            device.destroy_image(image, None);
        }
        if let Err(e) = allocator.free(allocation) {
            log::warn!("freeing an image's memory failed: {e}");
        }
    }
}

fn range(aspect: vk::ImageAspectFlags) -> vk::ImageSubresourceRange {
    vk::ImageSubresourceRange::default()
        .aspect_mask(aspect)
        .level_count(1)
        .layer_count(1)
}

/// Colour (+ MSAA colour) + depth, `width × height`.
pub struct Target {
    extent: vk::Extent2D,
    samples: vk::SampleCountFlags,
    depth_format: vk::Format,
    /// Single-sample colour: the MSAA resolve destination, or the attachment itself at 1×.
    color: Image,
    /// The multisampled colour attachment at 4×.
    msaa_color: Option<Image>,
    depth: Image,
    /// Motion vectors (`gpu::motion`): the velocity attachment (colour attachment 1), its
    /// single-sample image (what is read back) and at 4× the multisampled one, and its format.
    motion: Option<(Image, Option<Image>, vk::Format)>,
}

impl Target {
    /// Creates the images. `msaa` is 1 or 4.
    pub fn new(ctx: &mut Context, width: u32, height: u32, msaa: u32) -> Result<Target> {
        Self::with_motion(ctx, width, height, msaa, None)
    }

    /// [`Target::new`] with, for `Some(format)` (`R16G16_SFLOAT` or `R32G32_SFLOAT`), a
    /// velocity attachment beside the colour one (`gpu::motion`).
    pub fn with_motion(
        ctx: &mut Context,
        width: u32,
        height: u32,
        msaa: u32,
        motion: Option<vk::Format>,
    ) -> Result<Target> {
        let mut target = Self::colour_and_depth(ctx, width, height, msaa)?;
        if let Some(format) = motion {
            match target.make_motion(ctx, format) {
                Ok(m) => target.motion = Some(m),
                Err(e) => {
                    target.destroy(&ctx.device, &mut ctx.allocator);
                    return Err(e);
                }
            }
        }
        Ok(target)
    }

    /// The velocity images for `format`, sampled as the colour attachment is.
    fn make_motion(
        &self,
        ctx: &mut Context,
        format: vk::Format,
    ) -> Result<(Image, Option<Image>, vk::Format)> {
        // SAFETY: a query on the context's physical device.
        let props = unsafe {
            ctx.instance
                .get_physical_device_format_properties(ctx.physical_device, format)
        };
        let needed =
            vk::FormatFeatureFlags::COLOR_ATTACHMENT | vk::FormatFeatureFlags::TRANSFER_SRC;
        if !props.optimal_tiling_features.contains(needed) {
            return Err(Error::DeviceUnsuitable {
                device: ctx.info.name.clone(),
                reason: format!("{format:?} cannot be rendered to and copied from"),
            });
        }
        let single = Image::new(
            ctx,
            "motion target",
            self.extent,
            format,
            vk::SampleCountFlags::TYPE_1,
            vk::ImageUsageFlags::COLOR_ATTACHMENT | vk::ImageUsageFlags::TRANSFER_SRC,
            vk::ImageAspectFlags::COLOR,
        )?;
        if self.samples == vk::SampleCountFlags::TYPE_1 {
            return Ok((single, None, format));
        }
        let msaa = Image::new(
            ctx,
            "MSAA motion target",
            self.extent,
            format,
            self.samples,
            vk::ImageUsageFlags::COLOR_ATTACHMENT | vk::ImageUsageFlags::TRANSIENT_ATTACHMENT,
            vk::ImageAspectFlags::COLOR,
        );
        match msaa {
            Ok(m) => Ok((single, Some(m), format)),
            Err(e) => {
                single.destroy(&ctx.device, &mut ctx.allocator);
                Err(e)
            }
        }
    }

    fn colour_and_depth(ctx: &mut Context, width: u32, height: u32, msaa: u32) -> Result<Target> {
        let device_name = ctx.info.name.clone();
        if width == 0 || height == 0 {
            return Err(Error::Usage(format!("a {width}×{height} picture is empty")));
        }
        let max = ctx.limits.max_image_dimension2_d;
        if width > max || height > max {
            return Err(Error::Usage(format!(
                "{width}×{height} is larger than `{device_name}` allows ({max}×{max})"
            )));
        }
        let samples = match msaa {
            1 => vk::SampleCountFlags::TYPE_1,
            4 => vk::SampleCountFlags::TYPE_4,
            n => {
                return Err(Error::Usage(format!(
                    "the MSAA sample count must be 1 or 4, not {n}"
                )))
            }
        };
        let limits = &ctx.limits;
        if !(limits.framebuffer_color_sample_counts & limits.framebuffer_depth_sample_counts)
            .contains(samples)
        {
            return Err(Error::MissingFeature {
                device: device_name,
                feature: "4× multisampling of colour and depth",
                advice: "use one sample (no MSAA)",
            });
        }
        let format_ok = |format: vk::Format, needed: vk::FormatFeatureFlags| {
            // SAFETY: a query on the context's physical device.
            let props = unsafe {
                ctx.instance
                    .get_physical_device_format_properties(ctx.physical_device, format)
            };
            props.optimal_tiling_features.contains(needed)
        };
        if !format_ok(
            COLOR_FORMAT,
            vk::FormatFeatureFlags::COLOR_ATTACHMENT | vk::FormatFeatureFlags::TRANSFER_SRC,
        ) {
            return Err(Error::DeviceUnsuitable {
                device: device_name,
                reason: "R8G8B8A8_SRGB cannot be rendered to and copied from".into(),
            });
        }
        // D16_UNORM is the one depth format every device must support; prefer 32-bit float.
        let depth_format = [vk::Format::D32_SFLOAT, vk::Format::D16_UNORM]
            .into_iter()
            .find(|&f| format_ok(f, vk::FormatFeatureFlags::DEPTH_STENCIL_ATTACHMENT))
            .unwrap_or(vk::Format::D16_UNORM);

        let extent = vk::Extent2D { width, height };
        let color = Image::new(
            ctx,
            "colour target",
            extent,
            COLOR_FORMAT,
            vk::SampleCountFlags::TYPE_1,
            vk::ImageUsageFlags::COLOR_ATTACHMENT | vk::ImageUsageFlags::TRANSFER_SRC,
            vk::ImageAspectFlags::COLOR,
        )?;
        let msaa_color = if msaa > 1 {
            let image = Image::new(
                ctx,
                "MSAA colour target",
                extent,
                COLOR_FORMAT,
                samples,
                vk::ImageUsageFlags::COLOR_ATTACHMENT | vk::ImageUsageFlags::TRANSIENT_ATTACHMENT,
                vk::ImageAspectFlags::COLOR,
            );
            match image {
                Ok(i) => Some(i),
                Err(e) => {
                    color.destroy(&ctx.device, &mut ctx.allocator);
                    return Err(e);
                }
            }
        } else {
            None
        };
        let depth = Image::new(
            ctx,
            "depth target",
            extent,
            depth_format,
            samples,
            vk::ImageUsageFlags::DEPTH_STENCIL_ATTACHMENT,
            vk::ImageAspectFlags::DEPTH,
        );
        let depth = match depth {
            Ok(d) => d,
            Err(e) => {
                color.destroy(&ctx.device, &mut ctx.allocator);
                if let Some(m) = msaa_color {
                    m.destroy(&ctx.device, &mut ctx.allocator);
                }
                return Err(e);
            }
        };
        Ok(Target {
            extent,
            samples,
            depth_format,
            color,
            msaa_color,
            depth,
            motion: None,
        })
    }

    /// The velocity attachment's format, if the target has one.
    pub fn motion_format(&self) -> Option<vk::Format> {
        self.motion.as_ref().map(|m| m.2)
    }

    /// Bytes of one read-back velocity picture (tightly packed), 0 without one.
    pub fn motion_readback_size(&self) -> vk::DeviceSize {
        let texel = match self.motion_format() {
            Some(vk::Format::R32G32_SFLOAT) => 8,
            Some(_) => 4,
            None => 0,
        };
        self.extent.width as u64 * self.extent.height as u64 * texel
    }

    /// The picture's size in pixels.
    pub fn extent(&self) -> vk::Extent2D {
        self.extent
    }

    /// The colour and depth attachments' sample count.
    pub fn samples(&self) -> vk::SampleCountFlags {
        self.samples
    }

    /// The depth attachment's format (D32_SFLOAT where the device renders to it, else D16).
    pub fn depth_format(&self) -> vk::Format {
        self.depth_format
    }

    /// Bytes of one read-back picture (RGBA8, tightly packed).
    pub fn readback_size(&self) -> vk::DeviceSize {
        self.extent.width as u64 * self.extent.height as u64 * 4
    }

    /// [`Target::to_attachments`] then [`Target::begin_rendering`]: the start of a frame's
    /// drawing, for a harness that needs no step of its own in between.
    pub fn begin(&self, device: &ash::Device, cmd: vk::CommandBuffer) {
        self.to_attachments(device, cmd);
        self.begin_rendering(device, cmd);
    }

    /// Records the barriers that move the colour and depth images into attachment layouts,
    /// after whatever the previous frame did with them (the hazards, one by one, below).
    pub fn to_attachments(&self, device: &ash::Device, cmd: vk::CommandBuffer) {
        use vk::AccessFlags2 as A;
        use vk::PipelineStageFlags2 as S;
        // UNDEFINED: last frame's pixels are not needed. The source scope waits for last
        // frame's attachment writes (WAW) and its copy and blit out of `color` (WAR).
        let color_barrier = |image: vk::Image| {
            vk::ImageMemoryBarrier2::default()
                .src_stage_mask(S::COLOR_ATTACHMENT_OUTPUT | S::COPY | S::BLIT)
                .src_access_mask(A::COLOR_ATTACHMENT_WRITE)
                .dst_stage_mask(S::COLOR_ATTACHMENT_OUTPUT)
                .dst_access_mask(A::COLOR_ATTACHMENT_WRITE | A::COLOR_ATTACHMENT_READ)
                .old_layout(vk::ImageLayout::UNDEFINED)
                .new_layout(vk::ImageLayout::COLOR_ATTACHMENT_OPTIMAL)
                .image(image)
                .subresource_range(range(vk::ImageAspectFlags::COLOR))
        };
        let mut barriers = vec![
            color_barrier(self.color.image),
            vk::ImageMemoryBarrier2::default()
                .src_stage_mask(S::EARLY_FRAGMENT_TESTS | S::LATE_FRAGMENT_TESTS)
                .src_access_mask(A::DEPTH_STENCIL_ATTACHMENT_WRITE)
                .dst_stage_mask(S::EARLY_FRAGMENT_TESTS | S::LATE_FRAGMENT_TESTS)
                .dst_access_mask(
                    A::DEPTH_STENCIL_ATTACHMENT_READ | A::DEPTH_STENCIL_ATTACHMENT_WRITE,
                )
                .old_layout(vk::ImageLayout::UNDEFINED)
                .new_layout(vk::ImageLayout::DEPTH_ATTACHMENT_OPTIMAL)
                .image(self.depth.image)
                .subresource_range(range(vk::ImageAspectFlags::DEPTH)),
        ];
        if let Some(msaa) = &self.msaa_color {
            barriers.push(color_barrier(msaa.image));
        }
        // The velocity images: the same hazards as the colour's (last frame's writes, copy).
        if let Some((single, msaa, _)) = &self.motion {
            barriers.extend(
                std::iter::once(single)
                    .chain(msaa)
                    .map(|i| color_barrier(i.image)),
            );
        }
        // SAFETY: cmd is recording outside rendering; the images outlive the submission.
        unsafe {
            device.cmd_pipeline_barrier2(
                cmd,
                &vk::DependencyInfo::default().image_memory_barriers(&barriers),
            );
        }
    }

    /// Records `vkCmdBeginRendering` into the attachments (after [`Target::to_attachments`]),
    /// clearing colour and depth, and sets the viewport and scissor to the whole target.
    pub fn begin_rendering(&self, device: &ash::Device, cmd: vk::CommandBuffer) {
        let clear_color = vk::ClearValue {
            color: vk::ClearColorValue {
                float32: CLEAR_COLOR,
            },
        };
        let mut color = vk::RenderingAttachmentInfo::default()
            .image_layout(vk::ImageLayout::COLOR_ATTACHMENT_OPTIMAL)
            .load_op(vk::AttachmentLoadOp::CLEAR)
            .clear_value(clear_color);
        color = match &self.msaa_color {
            // 4×: draw into the multisampled image, average into `color` at the end of the
            // pass; the samples themselves are not kept.
            Some(msaa) => color
                .image_view(msaa.view)
                .store_op(vk::AttachmentStoreOp::DONT_CARE)
                .resolve_mode(vk::ResolveModeFlags::AVERAGE)
                .resolve_image_view(self.color.view)
                .resolve_image_layout(vk::ImageLayout::COLOR_ATTACHMENT_OPTIMAL),
            None => color
                .image_view(self.color.view)
                .store_op(vk::AttachmentStoreOp::STORE),
        };
        // Motion vectors: attachment 1, cleared to zero velocity (what the background keeps).
        let motion = self.motion.as_ref().map(|(single, msaa, _)| {
            let a = vk::RenderingAttachmentInfo::default()
                .image_layout(vk::ImageLayout::COLOR_ATTACHMENT_OPTIMAL)
                .load_op(vk::AttachmentLoadOp::CLEAR)
                .clear_value(vk::ClearValue {
                    color: vk::ClearColorValue { float32: [0.0; 4] },
                });
            match msaa {
                // A float format resolves by AVERAGE only: an edge pixel gets the mean.
                Some(m) => a
                    .image_view(m.view)
                    .store_op(vk::AttachmentStoreOp::DONT_CARE)
                    .resolve_mode(vk::ResolveModeFlags::AVERAGE)
                    .resolve_image_view(single.view)
                    .resolve_image_layout(vk::ImageLayout::COLOR_ATTACHMENT_OPTIMAL),
                None => a
                    .image_view(single.view)
                    .store_op(vk::AttachmentStoreOp::STORE),
            }
        });
        let colors: Vec<_> = std::iter::once(color).chain(motion).collect();
        let depth = vk::RenderingAttachmentInfo::default()
            .image_view(self.depth.view)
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
            extent: self.extent,
        };
        let rendering = vk::RenderingInfo::default()
            .render_area(area)
            .layer_count(1)
            .color_attachments(&colors)
            .depth_attachment(&depth);
        // The projection flips y (see camera.rs), so the viewport is the plain one.
        let viewport = vk::Viewport {
            x: 0.0,
            y: 0.0,
            width: self.extent.width as f32,
            height: self.extent.height as f32,
            min_depth: 0.0,
            max_depth: 1.0,
        };
        // SAFETY: cmd is recording, the attachments are in their layouts (to_attachments); the
        // images outlive the submission (destroyed after idle).
        unsafe {
            device.cmd_begin_rendering(cmd, &rendering);
            device.cmd_set_viewport(cmd, 0, &[viewport]);
            device.cmd_set_scissor(cmd, 0, &[area]);
        }
    }

    /// [`Target::end_rendering`] and, with `readback`, [`Target::copy_to`].
    pub fn end(&self, device: &ash::Device, cmd: vk::CommandBuffer, readback: Option<vk::Buffer>) {
        self.end_rendering(device, cmd);
        if let Some(buffer) = readback {
            self.copy_to(device, cmd, buffer);
        }
    }

    /// Records `vkCmdEndRendering`.
    pub fn end_rendering(&self, device: &ash::Device, cmd: vk::CommandBuffer) {
        // SAFETY: cmd is recording inside the rendering begun by `begin_rendering`.
        unsafe { device.cmd_end_rendering(cmd) };
    }

    /// Records, after [`Target::end_rendering`], the copy of the picture into `buffer`
    /// (host-visible, [`Target::readback_size`] bytes) followed by a barrier that makes it
    /// visible to the host.
    pub fn copy_to(&self, device: &ash::Device, cmd: vk::CommandBuffer, buffer: vk::Buffer) {
        // COPY and BLIT: a window frame blits the same picture after this copy.
        let stages = vk::PipelineStageFlags2::COPY | vk::PipelineStageFlags2::BLIT;
        self.copy_out(device, cmd, self.color.image, stages, buffer);
    }

    /// Records, after [`Target::end_rendering`], the copy of the velocity picture into `buffer`
    /// (host-visible, [`Target::motion_readback_size`] bytes) and a barrier to the host; nothing
    /// without a velocity attachment. The next frame's [`Target::to_attachments`] waits for
    /// the copy (its COPY source stage) before the image is written again.
    pub fn copy_motion_to(&self, device: &ash::Device, cmd: vk::CommandBuffer, buffer: vk::Buffer) {
        if let Some((single, _, _)) = &self.motion {
            let stages = vk::PipelineStageFlags2::COPY;
            self.copy_out(device, cmd, single.image, stages, buffer);
        }
    }

    /// The copy of one single-sampled attachment of the target's extent (the picture or the
    /// velocity) into the host-visible `buffer`, with its two barriers. `read_stages`: the
    /// stages that read the image in `TRANSFER_SRC_OPTIMAL` after it (the copy, and a blit).
    fn copy_out(
        &self,
        device: &ash::Device,
        cmd: vk::CommandBuffer,
        image: vk::Image,
        read_stages: vk::PipelineStageFlags2,
        buffer: vk::Buffer,
    ) {
        use vk::AccessFlags2 as A;
        use vk::PipelineStageFlags2 as S;
        // RAW: the image written (or resolved) as an attachment, then read by the copy.
        let to_copy = [vk::ImageMemoryBarrier2::default()
            .src_stage_mask(S::COLOR_ATTACHMENT_OUTPUT)
            .src_access_mask(A::COLOR_ATTACHMENT_WRITE)
            .dst_stage_mask(read_stages)
            .dst_access_mask(A::TRANSFER_READ)
            .old_layout(vk::ImageLayout::COLOR_ATTACHMENT_OPTIMAL)
            .new_layout(vk::ImageLayout::TRANSFER_SRC_OPTIMAL)
            .image(image)
            .subresource_range(range(vk::ImageAspectFlags::COLOR))];
        let region = [vk::BufferImageCopy::default()
            .image_subresource(
                vk::ImageSubresourceLayers::default()
                    .aspect_mask(vk::ImageAspectFlags::COLOR)
                    .layer_count(1),
            )
            .image_extent(vk::Extent3D {
                width: self.extent.width,
                height: self.extent.height,
                depth: 1,
            })];
        // RAW again: the copy's writes, then the host's reads after the fence.
        let to_host = [vk::BufferMemoryBarrier2::default()
            .src_stage_mask(S::COPY)
            .src_access_mask(A::TRANSFER_WRITE)
            .dst_stage_mask(S::HOST)
            .dst_access_mask(A::HOST_READ)
            .buffer(buffer)
            .size(vk::WHOLE_SIZE)];
        // SAFETY: cmd is recording outside rendering; buffer holds the image's readback size
        // (readback_size or motion_readback_size, as the callers say).
        unsafe {
            device.cmd_pipeline_barrier2(
                cmd,
                &vk::DependencyInfo::default().image_memory_barriers(&to_copy),
            );
            device.cmd_copy_image_to_buffer(
                cmd,
                image,
                vk::ImageLayout::TRANSFER_SRC_OPTIMAL,
                buffer,
                &region,
            );
            device.cmd_pipeline_barrier2(
                cmd,
                &vk::DependencyInfo::default().buffer_memory_barriers(&to_host),
            );
        }
    }

    /// Records, after [`Target::end`], the blit of the finished picture onto `dst`, a swapchain
    /// image of `dst_extent` just acquired (its old contents are discarded), and leaves `dst` in
    /// `PRESENT_SRC_KHR`. `read_back` says whether `end` copied the picture out, which already
    /// moved `color` to `TRANSFER_SRC_OPTIMAL`.
    ///
    /// The submission must wait for the image's acquire semaphore at the `BLIT` stage: this
    /// barrier's source scope is that stage, so the layout change waits for the semaphore.
    pub fn blit_to(
        &self,
        device: &ash::Device,
        cmd: vk::CommandBuffer,
        dst: vk::Image,
        dst_extent: vk::Extent2D,
        read_back: bool,
    ) {
        use vk::AccessFlags2 as A;
        use vk::PipelineStageFlags2 as S;
        let color = range(vk::ImageAspectFlags::COLOR);
        let mut before = vec![vk::ImageMemoryBarrier2::default()
            .src_stage_mask(S::BLIT)
            .dst_stage_mask(S::BLIT)
            .dst_access_mask(A::TRANSFER_WRITE)
            .old_layout(vk::ImageLayout::UNDEFINED)
            .new_layout(vk::ImageLayout::TRANSFER_DST_OPTIMAL)
            .image(dst)
            .subresource_range(color)];
        if !read_back {
            before.push(
                vk::ImageMemoryBarrier2::default()
                    .src_stage_mask(S::COLOR_ATTACHMENT_OUTPUT)
                    .src_access_mask(A::COLOR_ATTACHMENT_WRITE)
                    .dst_stage_mask(S::BLIT)
                    .dst_access_mask(A::TRANSFER_READ)
                    .old_layout(vk::ImageLayout::COLOR_ATTACHMENT_OPTIMAL)
                    .new_layout(vk::ImageLayout::TRANSFER_SRC_OPTIMAL)
                    .image(self.color.image)
                    .subresource_range(color),
            );
        }
        let layers = vk::ImageSubresourceLayers::default()
            .aspect_mask(vk::ImageAspectFlags::COLOR)
            .layer_count(1);
        let corner = |e: vk::Extent2D| vk::Offset3D {
            x: e.width as i32,
            y: e.height as i32,
            z: 1,
        };
        // Same size after a resize; a scaled (linear-filtered) copy in between.
        let region = [vk::ImageBlit::default()
            .src_subresource(layers)
            .src_offsets([vk::Offset3D::default(), corner(self.extent)])
            .dst_subresource(layers)
            .dst_offsets([vk::Offset3D::default(), corner(dst_extent)])];
        // The presentation engine reads the image after the present semaphore, which the
        // submission signals once everything here (layout change included) is done.
        let after = [vk::ImageMemoryBarrier2::default()
            .src_stage_mask(S::BLIT)
            .src_access_mask(A::TRANSFER_WRITE)
            .old_layout(vk::ImageLayout::TRANSFER_DST_OPTIMAL)
            .new_layout(vk::ImageLayout::PRESENT_SRC_KHR)
            .image(dst)
            .subresource_range(color)];
        // SAFETY: cmd is recording outside rendering; `dst` stays alive until the swapchain is
        // recreated or destroyed, which waits for the device first.
        unsafe {
            device.cmd_pipeline_barrier2(
                cmd,
                &vk::DependencyInfo::default().image_memory_barriers(&before),
            );
            device.cmd_blit_image(
                cmd,
                self.color.image,
                vk::ImageLayout::TRANSFER_SRC_OPTIMAL,
                dst,
                vk::ImageLayout::TRANSFER_DST_OPTIMAL,
                &region,
                vk::Filter::LINEAR,
            );
            device.cmd_pipeline_barrier2(
                cmd,
                &vk::DependencyInfo::default().image_memory_barriers(&after),
            );
        }
    }

    /// The read-back bytes as an image (rows top to bottom, sRGB-encoded RGBA8).
    pub fn to_image(&self, bytes: &[u8]) -> Result<image::RgbaImage> {
        let n = self.readback_size() as usize;
        image::RgbaImage::from_raw(
            self.extent.width,
            self.extent.height,
            bytes.get(..n).unwrap_or(bytes).to_vec(),
        )
        .ok_or_else(|| Error::Usage("read-back buffer is smaller than the picture".into()))
    }

    /// Destroys the images. The GPU must be done with them.
    pub fn destroy(self, device: &ash::Device, allocator: &mut Allocator) {
        if let Some((single, msaa, _)) = self.motion {
            if let Some(m) = msaa {
                m.destroy(device, allocator);
            }
            single.destroy(device, allocator);
        }
        self.depth.destroy(device, allocator);
        if let Some(m) = self.msaa_color {
            m.destroy(device, allocator);
        }
        self.color.destroy(device, allocator);
    }
}
