//! Physical-device choice, the logical device, its one graphics queue, and the memory
//! allocator that lives and dies with it.

use super::debug::DebugNames;
use super::error::{Check, VkError, VkResult};
use super::instance::Instance;
use super::pipeline_cache::{CacheKey, PipelineCache};
use super::surface::Surface;
use ash::vk;
use gpu_allocator::vulkan::{
    Allocation, AllocationCreateDesc, AllocationScheme, Allocator, AllocatorCreateDesc,
};
use gpu_allocator::MemoryLocation;
use std::mem::ManuallyDrop;
use std::sync::{Arc, Mutex};

/// How to pick the physical device.
#[derive(Clone, Copy, Debug, Default)]
pub enum DeviceChoice {
    /// Prefer a discrete GPU, then integrated, then virtual, then CPU (lavapipe).
    #[default]
    Best,
    /// The N-th device in enumeration order (`tessera info` lists them).
    Index(usize),
}

/// What tessera reports about a physical device, for `tessera info` and for choosing.
#[derive(Clone, Debug)]
pub struct PhysicalDeviceInfo {
    pub index: usize,
    pub name: String,
    pub device_type: vk::PhysicalDeviceType,
    pub api_version: u32,
    pub driver: String,
    pub has_graphics_queue: bool,
}

/// Optional features tessera turns on where the device has them.
#[derive(Clone, Copy, Debug, Default)]
pub struct OptionalFeatures {
    pub tessellation_shader: bool,
    pub sampler_anisotropy: bool,
    pub fill_mode_non_solid: bool,
    pub pipeline_statistics_query: bool,
    pub texture_compression_bc: bool,
    /// Storage-buffer writes from vertex and tessellation stages (the shared-edge capture).
    pub vertex_pipeline_stores_and_atomics: bool,
}

/// The logical device. Owns the allocator (freed before the device is destroyed) and keeps
/// the instance alive. Resources hold an `Arc<Device>`, so it is destroyed after them.
pub struct Device {
    pub raw: ash::Device,
    pub physical: vk::PhysicalDevice,
    pub queue: vk::Queue,
    pub queue_family: u32,
    pub info: PhysicalDeviceInfo,
    pub limits: vk::PhysicalDeviceLimits,
    pub features: OptionalFeatures,
    /// Object names and command-buffer labels (no-ops without `VK_EXT_debug_utils`).
    pub debug: DebugNames,
    /// Every pipeline is created through it; saved to the user's cache directory on drop.
    /// `None` only while the device is dropped.
    pipeline_cache: Option<PipelineCache>,
    allocator: ManuallyDrop<Mutex<Allocator>>,
    // Declared last: dropped after `Drop::drop` has destroyed the device.
    pub instance: Arc<Instance>,
}

/// Lists the physical devices in enumeration order.
pub fn list_physical_devices(
    instance: &Instance,
) -> VkResult<Vec<(vk::PhysicalDevice, PhysicalDeviceInfo)>> {
    // SAFETY: the instance is live for the borrow; enumeration has no other precondition.
    let devices =
        unsafe { instance.raw.enumerate_physical_devices() }.check("vkEnumeratePhysicalDevices")?;
    Ok(devices
        .into_iter()
        .enumerate()
        .map(|(index, physical)| (physical, describe(instance, physical, index)))
        .collect())
}

fn describe(instance: &Instance, physical: vk::PhysicalDevice, index: usize) -> PhysicalDeviceInfo {
    let mut driver = vk::PhysicalDeviceDriverProperties::default();
    let mut props2 = vk::PhysicalDeviceProperties2::default().push_next(&mut driver);
    // SAFETY: `physical` came from this instance's enumeration; the chain holds one valid
    // struct (driver properties are core in Vulkan 1.2, and the instance asks for 1.3).
    unsafe {
        instance
            .raw
            .get_physical_device_properties2(physical, &mut props2)
    };
    let props = props2.properties;
    let name = props
        .device_name_as_c_str()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    let driver_name = driver
        .driver_name_as_c_str()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    let driver_info = driver
        .driver_info_as_c_str()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    PhysicalDeviceInfo {
        index,
        name,
        device_type: props.device_type,
        api_version: props.api_version,
        driver: format!("{driver_name} {driver_info}").trim().to_owned(),
        has_graphics_queue: graphics_queue_family(instance, physical).is_some(),
    }
}

fn graphics_queue_family(instance: &Instance, physical: vk::PhysicalDevice) -> Option<u32> {
    // SAFETY: `physical` came from this instance's enumeration.
    let families = unsafe {
        instance
            .raw
            .get_physical_device_queue_family_properties(physical)
    };
    // A graphics queue can always do transfers too (spec: graphics implies transfer), so
    // one queue serves uploads, rendering and readback.
    families
        .iter()
        .position(|f| f.queue_flags.contains(vk::QueueFlags::GRAPHICS))
        .map(|i| i as u32)
}

/// The physical device's properties (for the pipeline cache's key).
fn physical_properties(
    instance: &Instance,
    physical: vk::PhysicalDevice,
) -> vk::PhysicalDeviceProperties {
    // SAFETY: `physical` came from this instance's enumeration.
    unsafe { instance.raw.get_physical_device_properties(physical) }
}

fn type_rank(device_type: vk::PhysicalDeviceType) -> u32 {
    match device_type {
        vk::PhysicalDeviceType::DISCRETE_GPU => 0,
        vk::PhysicalDeviceType::INTEGRATED_GPU => 1,
        vk::PhysicalDeviceType::VIRTUAL_GPU => 2,
        vk::PhysicalDeviceType::CPU => 3,
        _ => 4,
    }
}

impl Device {
    /// Chooses a physical device and creates the logical device, queue and allocator.
    /// `extensions` are device extensions a caller needs (the swapchain, when windowed); a
    /// device without them is not chosen.
    pub fn new(
        instance: &Arc<Instance>,
        choice: DeviceChoice,
        extensions: &[&'static std::ffi::CStr],
    ) -> VkResult<Arc<Self>> {
        Self::choose_and_create(instance, choice, extensions, None)
    }

    /// As [`Device::new`], choosing only among devices whose graphics queue can present to
    /// `surface` (tessera renders and presents on one queue): on a machine with a GPU that
    /// drives the display and one that does not, `view` gets the one that does.
    pub fn new_for_surface(
        instance: &Arc<Instance>,
        choice: DeviceChoice,
        extensions: &[&'static std::ffi::CStr],
        surface: &Surface,
    ) -> VkResult<Arc<Self>> {
        Self::choose_and_create(instance, choice, extensions, Some(surface))
    }

    fn choose_and_create(
        instance: &Arc<Instance>,
        choice: DeviceChoice,
        extensions: &[&'static std::ffi::CStr],
        surface: Option<&Surface>,
    ) -> VkResult<Arc<Self>> {
        let candidates = list_physical_devices(instance)?;
        if candidates.is_empty() {
            return Err(VkError::NoDevice(
                "the loader lists no physical devices".into(),
            ));
        }
        let has_extensions = |physical: vk::PhysicalDevice| {
            // SAFETY: `physical` came from this instance's enumeration.
            let offered = unsafe { instance.raw.enumerate_device_extension_properties(physical) }
                .unwrap_or_default();
            extensions.iter().all(|&wanted| {
                offered
                    .iter()
                    .any(|e| e.extension_name_as_c_str() == Ok(wanted))
            })
        };
        let presents = |physical: vk::PhysicalDevice| match surface {
            None => true,
            Some(surface) => graphics_queue_family(instance, physical)
                .is_some_and(|family| surface.can_present_from(physical, family).unwrap_or(false)),
        };
        // Why a device cannot be used, the first reason found; `None` when it can.
        let unusable = |physical: vk::PhysicalDevice, info: &PhysicalDeviceInfo| {
            if info.api_version < vk::API_VERSION_1_3 {
                Some("lacks Vulkan 1.3".to_string())
            } else if !info.has_graphics_queue {
                Some("has no graphics queue".to_string())
            } else if !has_extensions(physical) {
                Some(format!("lacks one of {extensions:?}"))
            } else if !presents(physical) {
                Some("cannot present to this window (its graphics queue has no present support for the surface)".to_string())
            } else {
                None
            }
        };
        let usable = |physical: vk::PhysicalDevice, info: &PhysicalDeviceInfo| {
            unusable(physical, info).is_none()
        };
        let (physical, info) = match choice {
            DeviceChoice::Index(index) => {
                let (physical, info) =
                    candidates
                        .get(index)
                        .cloned()
                        .ok_or(VkError::NoSuchDevice {
                            index,
                            count: candidates.len(),
                        })?;
                if let Some(reason) = unusable(physical, &info) {
                    return Err(VkError::Unsupported(format!(
                        "--device {index} ({}) {reason}; `tessera info` lists the devices",
                        info.name
                    )));
                }
                (physical, info)
            }
            DeviceChoice::Best => candidates
                .iter()
                .filter(|(physical, info)| usable(*physical, info))
                .min_by_key(|(_, info)| (type_rank(info.device_type), info.index))
                .cloned()
                .ok_or_else(|| {
                    VkError::NoDevice(format!(
                        "no device offers Vulkan 1.3 with a graphics queue{} and {extensions:?}",
                        match surface {
                            Some(_) => " that can present to this window",
                            None => "",
                        }
                    ))
                })?,
        };
        let queue_family =
            graphics_queue_family(instance, physical).expect("usable implies a graphics queue");

        // SAFETY: `physical` came from this instance's enumeration.
        let supported = unsafe { instance.raw.get_physical_device_features(physical) };
        let features = OptionalFeatures {
            tessellation_shader: supported.tessellation_shader == vk::TRUE,
            sampler_anisotropy: supported.sampler_anisotropy == vk::TRUE,
            fill_mode_non_solid: supported.fill_mode_non_solid == vk::TRUE,
            pipeline_statistics_query: supported.pipeline_statistics_query == vk::TRUE,
            texture_compression_bc: supported.texture_compression_bc == vk::TRUE,
            vertex_pipeline_stores_and_atomics: supported.vertex_pipeline_stores_and_atomics
                == vk::TRUE,
        };
        let enabled = vk::PhysicalDeviceFeatures::default()
            .tessellation_shader(features.tessellation_shader)
            .sampler_anisotropy(features.sampler_anisotropy)
            .fill_mode_non_solid(features.fill_mode_non_solid)
            .pipeline_statistics_query(features.pipeline_statistics_query)
            .texture_compression_bc(features.texture_compression_bc)
            .vertex_pipeline_stores_and_atomics(features.vertex_pipeline_stores_and_atomics);
        // Vulkan 1.3 core: render without VkRenderPass objects and use the clearer
        // synchronization2 barriers; `discard` in SPIR-V 1.6 is OpDemoteToHelperInvocation
        // (mesh.frag's alpha mask). All three are required features of 1.3 devices.
        let mut vulkan13 = vk::PhysicalDeviceVulkan13Features::default()
            .dynamic_rendering(true)
            .synchronization2(true)
            .shader_demote_to_helper_invocation(true);

        let priorities = [1.0];
        let queue_info = [vk::DeviceQueueCreateInfo::default()
            .queue_family_index(queue_family)
            .queue_priorities(&priorities)];
        let mut extension_names: Vec<*const i8> = extensions.iter().map(|e| e.as_ptr()).collect();
        // A portability driver (MoltenVK) must be told that we know it is one.
        // SAFETY: `physical` came from this instance's enumeration.
        let device_extensions =
            unsafe { instance.raw.enumerate_device_extension_properties(physical) }
                .check("vkEnumerateDeviceExtensionProperties")?;
        if device_extensions
            .iter()
            .any(|e| e.extension_name_as_c_str() == Ok(ash::khr::portability_subset::NAME))
        {
            extension_names.push(ash::khr::portability_subset::NAME.as_ptr());
        }
        let create_info = vk::DeviceCreateInfo::default()
            .queue_create_infos(&queue_info)
            .enabled_extension_names(&extension_names)
            .enabled_features(&enabled)
            .push_next(&mut vulkan13);
        // SAFETY: every feature enabled was reported supported above (the 1.3 ones are required
        // by 1.3); the extensions are ones the caller checked; one queue of a graphics family.
        let raw = unsafe { instance.raw.create_device(physical, &create_info, None) }
            .check("vkCreateDevice")?;
        // SAFETY: queue 0 of `queue_family` was requested in `queue_info`.
        let queue = unsafe { raw.get_device_queue(queue_family, 0) };
        // SAFETY: `physical` came from this instance's enumeration.
        let limits = unsafe { instance.raw.get_physical_device_properties(physical) }.limits;

        let pipeline_cache =
            match PipelineCache::load(&raw, CacheKey::of(&physical_properties(instance, physical)))
            {
                Ok(cache) => cache,
                Err(err) => {
                    // SAFETY: nothing has been created from the device yet.
                    unsafe { raw.destroy_device(None) };
                    return Err(err);
                }
            };
        let debug = DebugNames::new(
            instance
                .debug_utils
                .then(|| ash::ext::debug_utils::Device::new(&instance.raw, &raw)),
        );
        let allocator = Allocator::new(&AllocatorCreateDesc {
            instance: instance.raw.clone(),
            device: raw.clone(),
            physical_device: physical,
            debug_settings: Default::default(),
            buffer_device_address: false,
            allocation_sizes: Default::default(),
        });
        let allocator = match allocator {
            Ok(allocator) => allocator,
            Err(err) => {
                // SAFETY: only the pipeline cache has been created from the device, and it is
                // destroyed first.
                unsafe {
                    pipeline_cache.save_and_destroy(&raw);
                    raw.destroy_device(None);
                }
                return Err(VkError::Memory {
                    what: "the allocator".into(),
                    bytes: 0,
                    error: err,
                });
            }
        };

        log::info!(
            "device: {} ({:?}), driver {}",
            info.name,
            info.device_type,
            info.driver
        );
        Ok(Arc::new(Self {
            raw,
            physical,
            queue,
            queue_family,
            info,
            limits,
            features,
            debug,
            pipeline_cache: Some(pipeline_cache),
            allocator: ManuallyDrop::new(Mutex::new(allocator)),
            instance: Arc::clone(instance),
        }))
    }

    /// The cache every pipeline is created through.
    pub fn pipeline_cache(&self) -> vk::PipelineCache {
        self.pipeline_cache
            .as_ref()
            .map_or(vk::PipelineCache::null(), |c| c.raw)
    }

    /// Names `handle` (an object of this device) for debuggers and validation messages.
    ///
    /// # Safety
    /// As [`DebugNames::name`]: a live object of this device, used by no other thread now.
    pub unsafe fn name<H: vk::Handle>(&self, handle: H, name: &str) {
        // SAFETY: the caller's contract.
        unsafe { self.debug.name(handle, name) };
    }

    /// Sub-allocates memory for a resource with the given requirements.
    pub fn allocate(
        &self,
        name: &str,
        requirements: vk::MemoryRequirements,
        location: MemoryLocation,
        linear: bool,
    ) -> VkResult<Allocation> {
        let mut allocator = self
            .allocator
            .lock()
            .unwrap_or_else(|poison| poison.into_inner());
        allocator
            .allocate(&AllocationCreateDesc {
                name,
                requirements,
                location,
                linear,
                allocation_scheme: AllocationScheme::GpuAllocatorManaged,
            })
            .map_err(|error| VkError::Memory {
                what: name.to_string(),
                bytes: requirements.size,
                error,
            })
    }

    /// Bytes of GPU memory handed out to resources now (not the blocks reserved around them).
    pub fn gpu_memory_in_use(&self) -> u64 {
        let allocator = self
            .allocator
            .lock()
            .unwrap_or_else(|poison| poison.into_inner());
        allocator.generate_report().total_allocated_bytes
    }

    /// Returns memory to the allocator. Called from resources' `Drop`.
    pub fn free(&self, allocation: Allocation) {
        let mut allocator = self
            .allocator
            .lock()
            .unwrap_or_else(|poison| poison.into_inner());
        if let Err(err) = allocator.free(allocation) {
            log::error!("freeing GPU memory: {err}");
        }
    }

    /// Waits until the GPU has finished everything submitted. Not for the frame loop (which
    /// waits on one frame's fence); for quiet points such as a memory reading, where the
    /// driver's per-submission allocations must have been given back.
    pub fn wait_idle(&self) -> VkResult<()> {
        // SAFETY: as in `settle_after_error`.
        unsafe { self.raw.device_wait_idle() }.check("vkDeviceWaitIdle")
    }

    /// For error paths: waits until the queue is idle, ignoring the result. A submission or
    /// wait that failed may still have left work queued (a driver may queue a batch and then
    /// report the loss of the device), and the error unwinds through owners that destroy the
    /// fences, command buffers and memory that work uses. On a lost device this returns at once.
    pub fn settle_after_error(&self) {
        // SAFETY: vkDeviceWaitIdle has no preconditions beyond external synchronisation of the
        // queue, which tessera only uses from the thread that owns the device.
        let _ = unsafe { self.raw.device_wait_idle() };
    }

    /// Format properties, for choosing formats (sRGB targets, depth, BC5) at run time.
    pub fn format_properties(&self, format: vk::Format) -> vk::FormatProperties {
        // SAFETY: `physical` belongs to the instance this device holds alive.
        unsafe {
            self.instance
                .raw
                .get_physical_device_format_properties(self.physical, format)
        }
    }
}

impl Drop for Device {
    fn drop(&mut self) {
        // SAFETY: all resources hold an Arc<Device>, so none is alive; waiting for the queue
        // makes sure no submitted work still references memory we are about to free.
        unsafe {
            let _ = self.raw.device_wait_idle();
            if let Some(cache) = self.pipeline_cache.take() {
                cache.save_and_destroy(&self.raw);
            }
            ManuallyDrop::drop(&mut self.allocator);
            self.raw.destroy_device(None);
        }
    }
}
