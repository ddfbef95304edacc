//! The window's swapchain: the images the presentation engine shows, taking turns with us.
//!
//! Owns: the `VkSwapchainKHR` (and, through it, its `VkImage`s, which are the swapchain's and
//! are never destroyed by us), one "acquired" `VkSemaphore` per frame in flight and one
//! "rendered" `VkSemaphore` per swapchain image. The `VkSurfaceKHR` it presents to belongs to the
//! [`Context`] ([`Context::with_window`]): the device was chosen for being able to present to it.
//!
//! Teaches the present loop, around the renderer's ordinary frame:
//!
//! 1. `Renderer::wait_for_free_frame`: the frame slot's fence, so its acquire semaphore is free;
//! 2. [`Swapchain::acquire`]: `vkAcquireNextImageKHR` names an image and will signal `acquired`;
//! 3. `Renderer::submit_frame_to`: draw offscreen as always, then wait for `acquired` and blit
//!    the picture onto the image (no image views are needed: nothing renders into it), signal
//!    `rendered`;
//! 4. [`Swapchain::present`]: `vkQueuePresentKHR` waits for `rendered` and shows the image.
//!
//! "Rendered" semaphores are per *image*, not per frame in flight: the presentation engine may
//! still be waiting on the one given with an image until that image is acquired again.
//! When the window changes size the swapchain is *out of date* (or suboptimal) and is recreated
//! with [`Swapchain::recreate`]; a minimised window has no area, and nothing is drawn until it
//! comes back.

use ash::vk;

use super::context::Context;
use super::frame::{SwapchainImage, FRAMES_IN_FLIGHT};
use super::target::COLOR_FORMAT;
use super::{Error, MustDestroy, Result, VkResultExt};

/// The swapchain and its semaphores. Destroy with [`Swapchain::destroy`] before the renderer
/// (one dropped without it is reported, as every Vulkan-owning value is: see `MustDestroy`).
pub struct Swapchain {
    loader: ash::khr::swapchain::Device,
    swapchain: vk::SwapchainKHR,
    images: Vec<vk::Image>,
    format: vk::SurfaceFormatKHR,
    extent: vk::Extent2D,
    /// Signalled by `vkAcquireNextImageKHR`; indexed by frame number % [`FRAMES_IN_FLIGHT`].
    acquired: [vk::Semaphore; FRAMES_IN_FLIGHT],
    /// Signalled by a frame's submission, waited on by `vkQueuePresentKHR`; one per image.
    rendered: Vec<vk::Semaphore>,
    guard: MustDestroy,
}

/// The surface's functions and handle, from a window context.
fn surface(ctx: &Context) -> Result<(&ash::khr::surface::Instance, vk::SurfaceKHR)> {
    ctx.surface
        .as_ref()
        .map(|(loader, surface)| (loader, *surface))
        .ok_or_else(|| Error::Usage("a swapchain needs a context made with_window".into()))
}

fn semaphore(device: &ash::Device) -> Result<vk::Semaphore> {
    // SAFETY: no preconditions.
    unsafe { device.create_semaphore(&vk::SemaphoreCreateInfo::default(), None) }
        .vk("vkCreateSemaphore")
}

impl Swapchain {
    /// Creates the swapchain for a window of `width × height` pixels (the surface's own extent
    /// wins where it has one). Returns `Ok(None)` while the window has no area (minimised).
    pub fn new(ctx: &Context, width: u32, height: u32) -> Result<Option<Swapchain>> {
        let (surface_loader, surface) = surface(ctx)?;
        let pd = ctx.physical_device;
        // SAFETY: queries on the context's physical device and its surface.
        let formats = unsafe { surface_loader.get_physical_device_surface_formats(pd, surface) }
            .vk("vkGetPhysicalDeviceSurfaceFormatsKHR")?;
        // An sRGB format, so the blit copies the sRGB-encoded picture unchanged; BGRA is the
        // common one, and the blit swaps the channels from the target's RGBA.
        let format = formats
            .iter()
            .copied()
            .find(|f| {
                matches!(
                    f.format,
                    vk::Format::B8G8R8A8_SRGB | vk::Format::R8G8B8A8_SRGB
                ) && f.color_space == vk::ColorSpaceKHR::SRGB_NONLINEAR
            })
            .or_else(|| {
                log::info!(
                    "the window offers no sRGB format: colours will look darker than in PNGs"
                );
                formats.first().copied()
            })
            .ok_or_else(|| Error::DeviceUnsuitable {
                device: ctx.info.name.clone(),
                reason: "the window's surface offers no format".into(),
            })?;
        let blit_ok = |format: vk::Format, needed: vk::FormatFeatureFlags| {
            // SAFETY: a query on the context's physical device.
            let props = unsafe {
                ctx.instance
                    .get_physical_device_format_properties(pd, format)
            };
            props.optimal_tiling_features.contains(needed)
        };
        if !blit_ok(COLOR_FORMAT, vk::FormatFeatureFlags::BLIT_SRC)
            || !blit_ok(format.format, vk::FormatFeatureFlags::BLIT_DST)
        {
            return Err(Error::DeviceUnsuitable {
                device: ctx.info.name.clone(),
                reason: format!(
                    "it cannot blit {COLOR_FORMAT:?} onto the window's {:?}",
                    format.format
                ),
            });
        }
        let mut s = Swapchain {
            loader: ash::khr::swapchain::Device::new(&ctx.instance, &ctx.device),
            swapchain: vk::SwapchainKHR::null(),
            images: Vec::new(),
            format,
            extent: vk::Extent2D::default(),
            acquired: [vk::Semaphore::null(); FRAMES_IN_FLIGHT],
            rendered: Vec::new(),
            guard: MustDestroy::new("Swapchain"),
        };
        let created = (|| {
            for a in &mut s.acquired {
                *a = semaphore(&ctx.device)?;
            }
            s.recreate(ctx, width, height)
        })();
        match created {
            Ok(true) => Ok(Some(s)),
            Ok(false) => {
                s.destroy(ctx);
                Ok(None)
            }
            Err(e) => {
                s.destroy(ctx);
                Err(e)
            }
        }
    }

    /// The images' size.
    pub fn extent(&self) -> vk::Extent2D {
        self.extent
    }

    /// The images' format and colour space.
    pub fn format(&self) -> vk::SurfaceFormatKHR {
        self.format
    }

    /// Makes a new swapchain for the window's current size, handing the old one over
    /// (`oldSwapchain`) and then destroying it. Waits for the device first, so no frame still
    /// uses an old image or semaphore. Returns `false`, keeping the old swapchain, while the
    /// window has no area (minimised): try again when it is restored.
    pub fn recreate(&mut self, ctx: &Context, width: u32, height: u32) -> Result<bool> {
        let (surface_loader, surface) = surface(ctx)?;
        let pd = ctx.physical_device;
        // SAFETY: a query on the context's physical device and its surface.
        let caps = unsafe { surface_loader.get_physical_device_surface_capabilities(pd, surface) }
            .vk("vkGetPhysicalDeviceSurfaceCapabilitiesKHR")?;
        // u32::MAX means "the swapchain decides" (Wayland): then the window's size, clamped.
        let extent = if caps.current_extent.width == u32::MAX {
            vk::Extent2D {
                width: width.clamp(caps.min_image_extent.width, caps.max_image_extent.width),
                height: height.clamp(caps.min_image_extent.height, caps.max_image_extent.height),
            }
        } else {
            caps.current_extent
        };
        if extent.width == 0 || extent.height == 0 {
            return Ok(false);
        }
        if !caps
            .supported_usage_flags
            .contains(vk::ImageUsageFlags::TRANSFER_DST)
        {
            return Err(Error::DeviceUnsuitable {
                device: ctx.info.name.clone(),
                reason: "its swapchain images cannot be copied to (TRANSFER_DST)".into(),
            });
        }
        // One more than the minimum, so acquiring rarely waits for the display.
        let mut image_count = caps.min_image_count + 1;
        if caps.max_image_count > 0 {
            image_count = image_count.min(caps.max_image_count);
        }
        let composite = [
            vk::CompositeAlphaFlagsKHR::OPAQUE,
            vk::CompositeAlphaFlagsKHR::INHERIT,
            vk::CompositeAlphaFlagsKHR::PRE_MULTIPLIED,
            vk::CompositeAlphaFlagsKHR::POST_MULTIPLIED,
        ]
        .into_iter()
        .find(|&c| caps.supported_composite_alpha.contains(c))
        .unwrap_or(vk::CompositeAlphaFlagsKHR::OPAQUE);
        // SAFETY: no frame is in flight after this, so no old image or semaphore is in use.
        unsafe { ctx.device.device_wait_idle() }.vk("vkDeviceWaitIdle")?;
        let info = vk::SwapchainCreateInfoKHR::default()
            .surface(surface)
            .min_image_count(image_count)
            .image_format(self.format.format)
            .image_color_space(self.format.color_space)
            .image_extent(extent)
            .image_array_layers(1)
            // Only blitted to: the renderer draws into its own target.
            .image_usage(vk::ImageUsageFlags::TRANSFER_DST)
            .image_sharing_mode(vk::SharingMode::EXCLUSIVE)
            .pre_transform(caps.current_transform)
            .composite_alpha(composite)
            // FIFO: wait for the display's refresh (vsync). Every device has it.
            .present_mode(vk::PresentModeKHR::FIFO)
            .clipped(true)
            .old_swapchain(self.swapchain);
        // SAFETY: the surface is alive; the old swapchain is retired by this call.
        let swapchain =
            unsafe { self.loader.create_swapchain(&info, None) }.vk("vkCreateSwapchainKHR")?;
        // SAFETY: idle (waited above); its images go with it.
        unsafe { self.loader.destroy_swapchain(self.swapchain, None) };
        self.swapchain = swapchain;
        self.extent = extent;
        // SAFETY: a swapchain of this device.
        self.images =
            unsafe { self.loader.get_swapchain_images(swapchain) }.vk("vkGetSwapchainImagesKHR")?;
        while self.rendered.len() < self.images.len() {
            self.rendered.push(semaphore(&ctx.device)?);
        }
        Ok(true)
    }

    /// Acquires the next image for frame number `frame`, whose slot the renderer has waited for
    /// (`Renderer::wait_for_free_frame`). `None`: the swapchain is out of date; recreate it and
    /// skip this frame. A suboptimal swapchain still returns its image (the semaphore will be
    /// signalled, so it must be used); [`Swapchain::present`] then asks for the recreation.
    pub fn acquire(&mut self, frame: u64) -> Result<Option<(u32, SwapchainImage)>> {
        let acquired = self.acquired[(frame % FRAMES_IN_FLIGHT as u64) as usize];
        // SAFETY: the semaphore is unsignalled with no pending wait: the last submission that
        // waited on it has finished (its frame slot's fence was waited on).
        let result = unsafe {
            self.loader
                .acquire_next_image(self.swapchain, u64::MAX, acquired, vk::Fence::null())
        };
        match result {
            Ok((index, _suboptimal)) => Ok(Some((
                index,
                SwapchainImage {
                    image: self.images[index as usize],
                    extent: self.extent,
                    acquired,
                    rendered: self.rendered[index as usize],
                },
            ))),
            Err(vk::Result::ERROR_OUT_OF_DATE_KHR) => Ok(None),
            Err(result) => Err(Error::Vk {
                call: "vkAcquireNextImageKHR",
                result,
            }),
        }
    }

    /// Presents image `index` once its frame's `rendered` semaphore is signalled. Returns `true`
    /// when the swapchain no longer matches the window (out of date or suboptimal): recreate it
    /// before the next frame.
    pub fn present(&self, ctx: &Context, index: u32) -> Result<bool> {
        let waits = [self.rendered[index as usize]];
        let swapchains = [self.swapchain];
        let indices = [index];
        let info = vk::PresentInfoKHR::default()
            .wait_semaphores(&waits)
            .swapchains(&swapchains)
            .image_indices(&indices);
        // SAFETY: the image was acquired and its frame submitted with `rendered` to signal.
        match unsafe { self.loader.queue_present(ctx.queue, &info) } {
            Ok(suboptimal) => Ok(suboptimal),
            Err(vk::Result::ERROR_OUT_OF_DATE_KHR) => Ok(true),
            Err(result) => Err(Error::Vk {
                call: "vkQueuePresentKHR",
                result,
            }),
        }
    }

    /// Waits for the device, then destroys the semaphores and the swapchain. Call before
    /// destroying the renderer (whose context owns the surface).
    pub fn destroy(self, ctx: &Context) {
        self.guard.defuse();
        // SAFETY: after the wait nothing is in flight (presentation waits included: they are
        // queue operations). Null handles are ignored.
        unsafe {
            let _ = ctx.device.device_wait_idle();
            for s in self.rendered.into_iter().rev() {
                ctx.device.destroy_semaphore(s, None);
            }
            for s in self.acquired.into_iter().rev() {
                ctx.device.destroy_semaphore(s, None);
            }
            self.loader.destroy_swapchain(self.swapchain, None);
        }
    }
}
