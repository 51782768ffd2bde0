//! The swapchain by hand: surface format, present mode, image count and extent chosen from
//! what the surface reports, one view per image, and acquire/present that turn
//! `ERROR_OUT_OF_DATE_KHR` / `SUBOPTIMAL_KHR` into "recreate me" instead of errors.
//!
//! Recreation passes the old swapchain as `oldSwapchain`, which *retires* it: it can no longer
//! acquire, but images already queued for presentation still go to the screen. The caller
//! keeps the retired `Swapchain` alive until the GPU is done with it (see `render::presenter`).

use super::device::Device;
use super::error::{Check, VkError, VkResult};
use super::fault;
use super::surface::Surface;
use ash::vk;
use std::sync::Arc;

/// What the caller asks for; the surface decides what it gets.
#[derive(Clone, Copy, Debug)]
pub struct SwapchainRequest {
    /// The window's size in pixels, used only when the surface leaves the extent to us
    /// (Wayland reports `0xFFFFFFFF`); X11 and Windows dictate their own.
    pub window_extent: vk::Extent2D,
    /// Preferred present mode; FIFO (the only one the spec guarantees) when unsupported.
    pub present_mode: vk::PresentModeKHR,
    /// Image usage beyond `COLOR_ATTACHMENT`, granted only where the surface supports it
    /// (`TRANSFER_SRC` for screenshots).
    pub optional_usage: vk::ImageUsageFlags,
}

/// A `VkSwapchainKHR`, its images (owned by the swapchain, not by us) and our views of them.
pub struct Swapchain {
    pub raw: vk::SwapchainKHR,
    pub images: Vec<vk::Image>,
    pub views: Vec<vk::ImageView>,
    pub format: vk::SurfaceFormatKHR,
    pub extent: vk::Extent2D,
    pub present_mode: vk::PresentModeKHR,
    pub usage: vk::ImageUsageFlags,
    loader: ash::khr::swapchain::Device,
    device: Arc<Device>,
}

/// The result of `acquire`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Acquired {
    /// The image at `index` is ours once the semaphore signals. `suboptimal`: it still
    /// presents, but the swapchain no longer matches the surface; recreate after this frame.
    Image { index: u32, suboptimal: bool },
    /// The swapchain no longer matches the surface; nothing was acquired (the semaphore will
    /// not be signalled), recreate before trying again.
    OutOfDate,
}

/// The result of `present`: whether the swapchain should be recreated before the next frame.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Presented {
    Optimal,
    NeedsRecreate,
}

/// Prefers an 8-bit sRGB format, so the hardware encodes the shaders' linear output exactly as
/// the offscreen `R8G8B8A8_SRGB` target does; otherwise the first format (colours will be off).
pub fn choose_format(formats: &[vk::SurfaceFormatKHR]) -> Option<vk::SurfaceFormatKHR> {
    let preferred = [vk::Format::B8G8R8A8_SRGB, vk::Format::R8G8B8A8_SRGB];
    preferred
        .iter()
        .find_map(|&want| {
            formats
                .iter()
                .copied()
                .find(|f| f.format == want && f.color_space == vk::ColorSpaceKHR::SRGB_NONLINEAR)
        })
        .or_else(|| formats.first().copied())
}

/// The wanted present mode if the surface has it, else FIFO (always supported).
pub fn choose_present_mode(
    available: &[vk::PresentModeKHR],
    wanted: vk::PresentModeKHR,
) -> vk::PresentModeKHR {
    if available.contains(&wanted) {
        wanted
    } else {
        vk::PresentModeKHR::FIFO
    }
}

/// One more than the minimum, so the CPU can acquire an image while one is on screen and one
/// waits to be; capped by the maximum (0 = no maximum).
pub fn choose_image_count(capabilities: &vk::SurfaceCapabilitiesKHR) -> u32 {
    let wanted = capabilities.min_image_count + 1;
    if capabilities.max_image_count == 0 {
        wanted
    } else {
        wanted.min(capabilities.max_image_count)
    }
}

/// The surface's current extent, or the window's clamped to the allowed range when the
/// surface leaves it to the swapchain (`0xFFFFFFFF`). 0×0 means minimised: no swapchain.
pub fn choose_extent(
    capabilities: &vk::SurfaceCapabilitiesKHR,
    window: vk::Extent2D,
) -> vk::Extent2D {
    if capabilities.current_extent.width != u32::MAX {
        return capabilities.current_extent;
    }
    let (min, max) = (capabilities.min_image_extent, capabilities.max_image_extent);
    vk::Extent2D {
        width: window.width.clamp(min.width, max.width),
        height: window.height.clamp(min.height, max.height),
    }
}

impl Swapchain {
    /// Creates a swapchain for the surface's current state, retiring `old` if given.
    /// Returns `None` when the surface has no area (a minimised window): there is nothing to
    /// present to until it is restored.
    pub fn new(
        device: &Arc<Device>,
        surface: &Surface,
        request: &SwapchainRequest,
        old: Option<&Swapchain>,
    ) -> VkResult<Option<Self>> {
        let capabilities = surface.capabilities(device.physical)?;
        let extent = choose_extent(&capabilities, request.window_extent);
        if extent.width == 0 || extent.height == 0 {
            return Ok(None);
        }
        let format = choose_format(&surface.formats(device.physical)?)
            .ok_or_else(|| VkError::Unsupported("the surface offers no formats".into()))?;
        let present_mode = choose_present_mode(
            &surface.present_modes(device.physical)?,
            request.present_mode,
        );
        let usage = vk::ImageUsageFlags::COLOR_ATTACHMENT
            | (request.optional_usage & capabilities.supported_usage_flags);
        // Opaque if possible: the window shows the frame, not what lies behind it.
        let composite_alpha = [
            vk::CompositeAlphaFlagsKHR::OPAQUE,
            vk::CompositeAlphaFlagsKHR::INHERIT,
            vk::CompositeAlphaFlagsKHR::PRE_MULTIPLIED,
            vk::CompositeAlphaFlagsKHR::POST_MULTIPLIED,
        ]
        .into_iter()
        .find(|&mode| capabilities.supported_composite_alpha.contains(mode))
        .unwrap_or(vk::CompositeAlphaFlagsKHR::OPAQUE);

        let loader = match old {
            Some(old) => old.loader.clone(),
            None => ash::khr::swapchain::Device::new(&device.instance.raw, &device.raw),
        };
        let info = vk::SwapchainCreateInfoKHR::default()
            .surface(surface.raw)
            .min_image_count(choose_image_count(&capabilities))
            .image_format(format.format)
            .image_color_space(format.color_space)
            .image_extent(extent)
            .image_array_layers(1)
            .image_usage(usage)
            // One queue renders and presents, so the images are never shared between families.
            .image_sharing_mode(vk::SharingMode::EXCLUSIVE)
            // `currentTransform` says the images already carry the display's rotation, so the
            // presentation engine applies none. tessera renders upright, which is right for the
            // identity transform desktops report; on a rotated (mobile) display the picture
            // would come out rotated, and the projection would have to rotate instead.
            .pre_transform(capabilities.current_transform)
            .composite_alpha(composite_alpha)
            .present_mode(present_mode)
            // Pixels hidden behind other windows need not be rendered.
            .clipped(true)
            .old_swapchain(old.map_or(vk::SwapchainKHR::null(), |o| o.raw));
        // SAFETY: every value in `info` was chosen from what the surface reports (extent,
        // format, usage, alpha, transform, mode); `old` is a live, unretired swapchain of the
        // same surface, which this call retires.
        let raw = unsafe { loader.create_swapchain(&info, None) }.check("vkCreateSwapchainKHR")?;
        // SAFETY: just created on this thread.
        unsafe { device.name(raw, "swapchain") };
        let mut swapchain = Self {
            raw,
            images: Vec::new(),
            views: Vec::new(),
            format,
            extent,
            present_mode,
            usage,
            loader,
            device: Arc::clone(device),
        };
        // From here on, Drop destroys whatever was created if a later call fails.
        // SAFETY: `raw` was just created.
        swapchain.images = unsafe { swapchain.loader.get_swapchain_images(raw) }
            .check("vkGetSwapchainImagesKHR")?;
        for (i, &image) in swapchain.images.iter().enumerate() {
            // SAFETY: the swapchain's images are objects of this device, just handed to us.
            unsafe { device.name(image, &format!("swapchain image {i}")) };
            let view_info = vk::ImageViewCreateInfo::default()
                .image(image)
                .view_type(vk::ImageViewType::TYPE_2D)
                .format(format.format)
                .subresource_range(
                    vk::ImageSubresourceRange::default()
                        .aspect_mask(vk::ImageAspectFlags::COLOR)
                        .level_count(1)
                        .layer_count(1),
                );
            // SAFETY: `image` belongs to the live swapchain; the view uses its format.
            let view = unsafe { device.raw.create_image_view(&view_info, None) }
                .check("vkCreateImageView (swapchain)")?;
            swapchain.views.push(view);
            // SAFETY: just created on this thread.
            unsafe { device.name(view, &format!("swapchain image {i} (view)")) };
        }
        log::info!(
            "swapchain: {}x{} {:?} {:?}, {} images, {:?}",
            extent.width,
            extent.height,
            format.format,
            format.color_space,
            swapchain.images.len(),
            present_mode
        );
        Ok(Some(swapchain))
    }

    /// Asks for the next image; `semaphore` is signalled when the presentation engine has
    /// finished reading it (the image may still be on screen when this returns).
    ///
    /// # Safety
    /// `semaphore` is a live semaphore of this swapchain's device with no signal pending
    /// (unsignalled, and every earlier wait on it has been submitted), and this swapchain has
    /// not been retired.
    pub unsafe fn acquire(&self, semaphore: vk::Semaphore) -> VkResult<Acquired> {
        // An injected fault replaces the call: nothing is acquired, nothing will be signalled.
        let result = match fault::inject(fault::Point::Acquire) {
            Some(injected) => Err(injected),
            // SAFETY: the caller's contract; no fence is signalled.
            None => unsafe {
                self.loader
                    .acquire_next_image(self.raw, u64::MAX, semaphore, vk::Fence::null())
            },
        };
        match result {
            Ok((index, suboptimal)) => Ok(Acquired::Image { index, suboptimal }),
            Err(vk::Result::ERROR_OUT_OF_DATE_KHR) => Ok(Acquired::OutOfDate),
            Err(result) => Err(VkError::from_call("vkAcquireNextImageKHR", result)),
        }
    }

    /// Queues image `index` for presentation once `wait` is signalled.
    ///
    /// # Safety
    /// `index` was acquired from this swapchain and not presented since; `wait` is a live
    /// semaphore with a signal submitted (the frame's rendering) that nothing else waits on,
    /// and the image is in `PRESENT_SRC_KHR` when that signal fires.
    pub unsafe fn present(&self, index: u32, wait: vk::Semaphore) -> VkResult<Presented> {
        let waits = [wait];
        let swapchains = [self.raw];
        let indices = [index];
        let info = vk::PresentInfoKHR::default()
            .wait_semaphores(&waits)
            .swapchains(&swapchains)
            .image_indices(&indices);
        // SAFETY: the caller's contract; the queue can present (checked when the presenter
        // was made) and is used from the device's thread only.
        let real = unsafe { self.loader.queue_present(self.device.queue, &info) };
        match fault::after(fault::Point::Present, real) {
            Ok(false) => Ok(Presented::Optimal),
            Ok(true) | Err(vk::Result::ERROR_OUT_OF_DATE_KHR) => Ok(Presented::NeedsRecreate),
            // Even then the present is queued and waits on `wait` (spec, vkQueuePresentKHR).
            Err(result) => Err(VkError::from_call("vkQueuePresentKHR", result)),
        }
    }
}

impl Drop for Swapchain {
    fn drop(&mut self) {
        // SAFETY: the owner keeps a swapchain until no submitted work or pending present uses
        // its images. Views first: they look into images the swapchain owns.
        unsafe {
            for &view in &self.views {
                self.device.raw.destroy_image_view(view, None);
            }
            self.loader.destroy_swapchain(self.raw, None);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn format(format: vk::Format) -> vk::SurfaceFormatKHR {
        vk::SurfaceFormatKHR {
            format,
            color_space: vk::ColorSpaceKHR::SRGB_NONLINEAR,
        }
    }

    #[test]
    fn srgb_formats_are_preferred() {
        let unorm = format(vk::Format::B8G8R8A8_UNORM);
        let srgb = format(vk::Format::R8G8B8A8_SRGB);
        assert_eq!(choose_format(&[unorm, srgb]), Some(srgb));
        assert_eq!(choose_format(&[unorm]), Some(unorm));
        assert_eq!(choose_format(&[]), None);
    }

    #[test]
    fn unsupported_present_modes_fall_back_to_fifo() {
        let modes = [vk::PresentModeKHR::FIFO, vk::PresentModeKHR::IMMEDIATE];
        assert_eq!(
            choose_present_mode(&modes, vk::PresentModeKHR::IMMEDIATE),
            vk::PresentModeKHR::IMMEDIATE
        );
        assert_eq!(
            choose_present_mode(&modes, vk::PresentModeKHR::MAILBOX),
            vk::PresentModeKHR::FIFO
        );
    }

    #[test]
    fn extent_and_image_count_follow_the_capabilities() {
        let mut caps = vk::SurfaceCapabilitiesKHR {
            min_image_count: 2,
            max_image_count: 2,
            current_extent: vk::Extent2D {
                width: 300,
                height: 200,
            },
            min_image_extent: vk::Extent2D {
                width: 1,
                height: 1,
            },
            max_image_extent: vk::Extent2D {
                width: 4096,
                height: 4096,
            },
            ..Default::default()
        };
        let window = vk::Extent2D {
            width: 9000,
            height: 0,
        };
        assert_eq!(choose_image_count(&caps), 2);
        assert_eq!(choose_extent(&caps, window), caps.current_extent);
        caps.max_image_count = 0;
        caps.current_extent = vk::Extent2D {
            width: u32::MAX,
            height: u32::MAX,
        };
        assert_eq!(choose_image_count(&caps), 3);
        assert_eq!(
            choose_extent(&caps, window),
            vk::Extent2D {
                width: 4096,
                height: 1
            }
        );
    }
}
