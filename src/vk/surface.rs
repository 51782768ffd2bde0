//! A window's `VkSurfaceKHR`, made through `ash-window` from the raw window handles, and the
//! queries a swapchain is built from (capabilities, formats, present modes).
//!
//! The surface holds an `Arc<Instance>`, so it is destroyed before the instance; the window it
//! was made from must outlive it (the app drops its renderer before its window).

use super::error::{Check, VkResult};
use super::instance::Instance;
use ash::vk;
use raw_window_handle::{RawDisplayHandle, RawWindowHandle};
use std::ffi::CStr;
use std::sync::Arc;

/// The instance extensions a surface on this display needs (`VK_KHR_surface` plus the
/// platform's: xlib/xcb, wayland, win32, metal), in the form `InstanceOptions` takes.
pub fn required_instance_extensions(display: RawDisplayHandle) -> VkResult<Vec<&'static CStr>> {
    let names = ash_window::enumerate_required_extensions(display)
        .check("vkEnumerateInstanceExtensionProperties (surface)")?;
    Ok(names
        .iter()
        // SAFETY: ash-window returns pointers to its own 'static NUL-terminated names.
        .map(|&p| unsafe { CStr::from_ptr(p) })
        .collect())
}

/// An owned `VkSurfaceKHR` and the `VK_KHR_surface` functions that query it.
pub struct Surface {
    pub raw: vk::SurfaceKHR,
    pub loader: ash::khr::surface::Instance,
    // Held so the instance outlives the surface; dropped after `Drop::drop` ran.
    _instance: Arc<Instance>,
}

impl Surface {
    /// Creates a surface for a window.
    ///
    /// # Safety
    /// The handles must name a live window and display that outlive the returned surface.
    pub unsafe fn new(
        instance: &Arc<Instance>,
        display: RawDisplayHandle,
        window: RawWindowHandle,
    ) -> VkResult<Self> {
        // SAFETY: the caller promises live handles that outlive the surface; the instance was
        // created with the extensions `required_instance_extensions` lists.
        let raw = unsafe {
            ash_window::create_surface(&instance.entry, &instance.raw, display, window, None)
        }
        .check("vkCreate*SurfaceKHR")?;
        Ok(Self {
            raw,
            loader: ash::khr::surface::Instance::new(&instance.entry, &instance.raw),
            _instance: Arc::clone(instance),
        })
    }

    /// Whether queue family `queue_family` of `physical` can present to this surface. tessera
    /// uses one queue for everything, so a device whose graphics queue cannot present is not
    /// usable for `view`. (The surface takes the physical device, not a `Device`: devices are
    /// chosen by what their surfaces support, so this module sits below `device`.)
    pub fn supported_by(&self, physical: vk::PhysicalDevice, queue_family: u32) -> VkResult<bool> {
        self.can_present_from(physical, queue_family)
    }

    /// Whether queue family `family` of `physical` can present to this surface; for choosing
    /// a device before it is created, and for a created one through `supported_by`.
    pub(super) fn can_present_from(
        &self,
        physical: vk::PhysicalDevice,
        family: u32,
    ) -> VkResult<bool> {
        // SAFETY: `physical` was enumerated from the instance this surface belongs to, and
        // `family` is one of its queue families.
        unsafe {
            self.loader
                .get_physical_device_surface_support(physical, family, self.raw)
        }
        .check("vkGetPhysicalDeviceSurfaceSupportKHR")
    }

    /// Current size limits, image counts, transforms and usages. Queried at every swapchain
    /// (re)creation: the extent changes with the window.
    pub fn capabilities(
        &self,
        physical: vk::PhysicalDevice,
    ) -> VkResult<vk::SurfaceCapabilitiesKHR> {
        // SAFETY: `physical` comes from the instance this surface belongs to, which is live.
        unsafe {
            self.loader
                .get_physical_device_surface_capabilities(physical, self.raw)
        }
        .check("vkGetPhysicalDeviceSurfaceCapabilitiesKHR")
    }

    pub fn formats(&self, physical: vk::PhysicalDevice) -> VkResult<Vec<vk::SurfaceFormatKHR>> {
        // SAFETY: as in `capabilities`.
        unsafe {
            self.loader
                .get_physical_device_surface_formats(physical, self.raw)
        }
        .check("vkGetPhysicalDeviceSurfaceFormatsKHR")
    }

    pub fn present_modes(&self, physical: vk::PhysicalDevice) -> VkResult<Vec<vk::PresentModeKHR>> {
        // SAFETY: as in `capabilities`.
        unsafe {
            self.loader
                .get_physical_device_surface_present_modes(physical, self.raw)
        }
        .check("vkGetPhysicalDeviceSurfacePresentModesKHR")
    }
}

impl Drop for Surface {
    fn drop(&mut self) {
        // SAFETY: every swapchain made from this surface is gone (they are owned by the
        // renderer that owns this surface and are declared before it).
        unsafe { self.loader.destroy_surface(self.raw, None) };
    }
}
