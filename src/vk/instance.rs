//! The Vulkan instance: the loader, the API version we ask for, and the validation layer
//! with a debug messenger that counts every warning and error it reports.

use super::error::{Check, VkError, VkResult};
use ash::vk;
use std::ffi::{c_void, CStr};
use std::sync::atomic::{AtomicU32, Ordering};
use std::sync::Arc;

const VALIDATION_LAYER: &CStr = c"VK_LAYER_KHRONOS_validation";

/// What the caller wants from the instance.
#[derive(Clone, Debug, Default)]
pub struct InstanceOptions {
    /// Enable `VK_LAYER_KHRONOS_validation` with synchronization validation, and count its messages.
    pub validation: bool,
    /// Instance extensions a window surface needs (from `ash-window`); empty when headless.
    pub extensions: Vec<&'static CStr>,
}

/// Counts validation warnings and errors. Shared (`Arc`) so it can be read after the
/// instance is gone: leaks are reported while the device and instance are destroyed.
#[derive(Debug, Default)]
pub struct ValidationCounter(AtomicU32);

impl ValidationCounter {
    /// Number of warnings and errors reported so far.
    pub fn count(&self) -> u32 {
        self.0.load(Ordering::SeqCst)
    }
}

/// Owns the loader entry, the `VkInstance` and (when validating) the debug messenger.
/// Dropped last of all Vulkan objects; `Device` holds an `Arc` to it.
pub struct Instance {
    pub entry: ash::Entry,
    pub raw: ash::Instance,
    debug: Option<DebugMessenger>,
    counter: Arc<ValidationCounter>,
}

struct DebugMessenger {
    loader: ash::ext::debug_utils::Instance,
    raw: vk::DebugUtilsMessengerEXT,
}

impl Instance {
    /// Loads libvulkan and creates a Vulkan 1.3 instance.
    pub fn new(options: &InstanceOptions) -> VkResult<Arc<Self>> {
        // SAFETY: loading the system loader runs its initialisers; that is what it is for.
        let entry = unsafe { ash::Entry::load() }.map_err(|_| VkError::NoDriver)?;

        // Instance-level 1.3 support lives in the loader; a 1.0 loader reports no version.
        // SAFETY: a global command of a loaded entry; no preconditions.
        let api = unsafe { entry.try_enumerate_instance_version() }
            .check("vkEnumerateInstanceVersion")?
            .unwrap_or(vk::API_VERSION_1_0);
        if api < vk::API_VERSION_1_3 {
            return Err(VkError::Unsupported(format!(
                "the Vulkan loader supports {}.{}; tessera needs Vulkan 1.3",
                vk::api_version_major(api),
                vk::api_version_minor(api)
            )));
        }

        let mut layers = Vec::new();
        let mut extensions: Vec<*const i8> =
            options.extensions.iter().map(|e| e.as_ptr()).collect();
        if options.validation {
            // SAFETY: a global command of a loaded entry; no preconditions.
            let available = unsafe { entry.enumerate_instance_layer_properties() }
                .check("vkEnumerateInstanceLayerProperties")?;
            let present = available
                .iter()
                .any(|l| l.layer_name_as_c_str() == Ok(VALIDATION_LAYER));
            if !present {
                return Err(VkError::NoValidationLayer);
            }
            layers.push(VALIDATION_LAYER.as_ptr());
            extensions.push(ash::ext::debug_utils::NAME.as_ptr());
        }

        let counter = Arc::new(ValidationCounter::default());
        let app_info = vk::ApplicationInfo::default()
            .application_name(c"tessera")
            .engine_name(c"tessera")
            .api_version(vk::API_VERSION_1_3);

        // Synchronization validation is off by default in the layer; hazards are exactly
        // what a reader of explicit-API code needs to hear about, so turn it on.
        let enabled_features = [vk::ValidationFeatureEnableEXT::SYNCHRONIZATION_VALIDATION];
        let mut validation_features =
            vk::ValidationFeaturesEXT::default().enabled_validation_features(&enabled_features);
        // Chained into instance creation too, so vkCreateInstance/vkDestroyInstance are covered.
        let mut messenger_info = messenger_create_info(&counter);

        let mut create_info = vk::InstanceCreateInfo::default()
            .application_info(&app_info)
            .enabled_layer_names(&layers)
            .enabled_extension_names(&extensions);
        if options.validation {
            create_info = create_info
                .push_next(&mut validation_features)
                .push_next(&mut messenger_info);
        }

        // SAFETY: every pointer in `create_info` (names, chained structs, the counter the
        // messenger writes to) outlives the call; the counter outlives the instance (Arc).
        let raw =
            unsafe { entry.create_instance(&create_info, None) }.map_err(
                |result| match result {
                    vk::Result::ERROR_INCOMPATIBLE_DRIVER => VkError::NoDriver,
                    result => VkError::Call {
                        what: "vkCreateInstance",
                        result,
                    },
                },
            )?;

        let debug = if options.validation {
            let loader = ash::ext::debug_utils::Instance::new(&entry, &raw);
            let info = messenger_create_info(&counter);
            // SAFETY: VK_EXT_debug_utils is enabled with validation; `info`'s user data is the
            // counter, kept alive by `self.counter` for as long as the messenger exists.
            match unsafe { loader.create_debug_utils_messenger(&info, None) } {
                Ok(messenger) => Some(DebugMessenger {
                    loader,
                    raw: messenger,
                }),
                Err(result) => {
                    // SAFETY: nothing has been created from the instance yet.
                    unsafe { raw.destroy_instance(None) };
                    return Err(VkError::Call {
                        what: "vkCreateDebugUtilsMessengerEXT",
                        result,
                    });
                }
            }
        } else {
            None
        };

        Ok(Arc::new(Self {
            entry,
            raw,
            debug,
            counter,
        }))
    }

    /// Whether the validation layer is active on this instance.
    pub fn validating(&self) -> bool {
        self.debug.is_some()
    }

    /// The counter of validation warnings and errors; it outlives the instance.
    pub fn validation_counter(&self) -> Arc<ValidationCounter> {
        Arc::clone(&self.counter)
    }
}

impl Drop for Instance {
    fn drop(&mut self) {
        // SAFETY: every device (which holds an Arc<Instance>) is gone by now.
        unsafe {
            if let Some(debug) = self.debug.take() {
                debug.loader.destroy_debug_utils_messenger(debug.raw, None);
            }
            self.raw.destroy_instance(None);
        }
    }
}

fn messenger_create_info(
    counter: &Arc<ValidationCounter>,
) -> vk::DebugUtilsMessengerCreateInfoEXT<'static> {
    vk::DebugUtilsMessengerCreateInfoEXT::default()
        .message_severity(
            vk::DebugUtilsMessageSeverityFlagsEXT::WARNING
                | vk::DebugUtilsMessageSeverityFlagsEXT::ERROR,
        )
        .message_type(
            vk::DebugUtilsMessageTypeFlagsEXT::GENERAL
                | vk::DebugUtilsMessageTypeFlagsEXT::VALIDATION
                | vk::DebugUtilsMessageTypeFlagsEXT::PERFORMANCE,
        )
        .pfn_user_callback(Some(on_validation_message))
        // The counter lives in an Arc held by the Instance (and by anyone who asked for it),
        // so the pointer stays valid for as long as the messenger can fire.
        .user_data(Arc::as_ptr(counter) as *mut c_void)
}

unsafe extern "system" fn on_validation_message(
    severity: vk::DebugUtilsMessageSeverityFlagsEXT,
    _types: vk::DebugUtilsMessageTypeFlagsEXT,
    data: *const vk::DebugUtilsMessengerCallbackDataEXT<'_>,
    user_data: *mut c_void,
) -> vk::Bool32 {
    // SAFETY: user_data is the ValidationCounter set in messenger_create_info.
    let counter = unsafe { &*(user_data as *const ValidationCounter) };
    counter.0.fetch_add(1, Ordering::SeqCst);
    // SAFETY: the layer passes either null or callback data valid for this call, whose
    // message is null or NUL-terminated.
    let message = unsafe { data.as_ref() }
        // SAFETY: as above, `p_message` is null or a NUL-terminated string.
        .and_then(|d| unsafe { d.message_as_c_str() })
        .map(|m| m.to_string_lossy().into_owned())
        .unwrap_or_default();
    if severity.contains(vk::DebugUtilsMessageSeverityFlagsEXT::ERROR) {
        log::error!(target: "vulkan", "{message}");
    } else {
        log::warn!(target: "vulkan", "{message}");
    }
    // Returning FALSE lets the call proceed, as the spec requires for non-layer callers.
    vk::FALSE
}
