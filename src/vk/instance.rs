//! The Vulkan instance: the loader, the API version we ask for, and the validation layer
//! with a debug messenger that counts every warning and error it reports.

use super::error::{Check, VkError, VkResult};
use ash::vk;
use std::ffi::{c_void, CStr};
use std::sync::atomic::{AtomicU32, Ordering};
use std::sync::{Arc, Mutex};

const VALIDATION_LAYER: &CStr = c"VK_LAYER_KHRONOS_validation";

/// What the caller wants from the instance.
#[derive(Clone, Debug, Default)]
pub struct InstanceOptions {
    /// Enable `VK_LAYER_KHRONOS_validation` with synchronization validation, and count its messages.
    pub validation: bool,
    /// Instance extensions a window surface needs (from `ash-window`); empty when headless.
    pub extensions: Vec<&'static CStr>,
}

/// Counts validation warnings and errors, and keeps the first few messages. Shared (`Arc`)
/// so it can be read after the instance is gone: leaks are reported while the device and
/// instance are destroyed.
#[derive(Debug, Default)]
pub struct ValidationCounter {
    count: AtomicU32,
    first_messages: Mutex<Vec<String>>,
}

/// How many messages [`ValidationCounter::messages`] keeps (a soak run that goes wrong must
/// not grow without bound; the first messages are the ones that explain the rest).
const KEPT_MESSAGES: usize = 32;

impl ValidationCounter {
    /// Number of warnings and errors reported so far.
    pub fn count(&self) -> u32 {
        self.count.load(Ordering::SeqCst)
    }

    /// The first messages reported, each with the debug names of the objects and the
    /// command-buffer labels it concerns.
    pub fn messages(&self) -> Vec<String> {
        self.first_messages
            .lock()
            .unwrap_or_else(|poison| poison.into_inner())
            .clone()
    }

    fn record(&self, message: String) {
        self.count.fetch_add(1, Ordering::SeqCst);
        let mut kept = self
            .first_messages
            .lock()
            .unwrap_or_else(|poison| poison.into_inner());
        if kept.len() < KEPT_MESSAGES {
            kept.push(message);
        }
    }
}

/// Owns the loader entry, the `VkInstance` and (when validating) the debug messenger.
/// Dropped last of all Vulkan objects; `Device` holds an `Arc` to it.
pub struct Instance {
    pub entry: ash::Entry,
    pub raw: ash::Instance,
    /// Whether `VK_EXT_debug_utils` is enabled: devices then name their objects.
    pub debug_utils: bool,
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

        // SAFETY: a global command of a loaded entry; no layer is named.
        let available_extensions = unsafe { entry.enumerate_instance_extension_properties(None) }
            .check("vkEnumerateInstanceExtensionProperties")?;
        let offered = |name: &CStr| {
            available_extensions
                .iter()
                .any(|e| e.extension_name_as_c_str() == Ok(name))
        };
        let mut layers = Vec::new();
        let mut extensions: Vec<*const i8> =
            options.extensions.iter().map(|e| e.as_ptr()).collect();
        // Names and labels for every object, also without validation: a capture tool
        // (RenderDoc) or profiler attached to a release build shows them.
        let mut debug_utils = offered(ash::ext::debug_utils::NAME);
        if debug_utils {
            extensions.push(ash::ext::debug_utils::NAME.as_ptr());
        }
        // Portability drivers (MoltenVK on macOS) are listed only to instances that say they
        // can handle a device that is not fully conformant; ash's own examples do the same.
        let portability = offered(ash::khr::portability_enumeration::NAME);
        if portability {
            extensions.push(ash::khr::portability_enumeration::NAME.as_ptr());
        }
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
            // The validation layer implements the extension itself.
            if !debug_utils {
                extensions.push(ash::ext::debug_utils::NAME.as_ptr());
                debug_utils = true;
            }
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

        let flags = if portability {
            vk::InstanceCreateFlags::ENUMERATE_PORTABILITY_KHR
        } else {
            vk::InstanceCreateFlags::empty()
        };
        let mut create_info = vk::InstanceCreateInfo::default()
            .flags(flags)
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
            debug_utils,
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
    // SAFETY: the layer passes either null or callback data valid for this call.
    let message = unsafe { data.as_ref() }
        // SAFETY: the callback data is valid for this call (above).
        .map(|data| unsafe { describe_message(data) })
        .unwrap_or_default();
    if severity.contains(vk::DebugUtilsMessageSeverityFlagsEXT::ERROR) {
        log::error!(target: "vulkan", "{message}");
    } else {
        log::warn!(target: "vulkan", "{message}");
    }
    counter.record(message);
    // Returning FALSE lets the call proceed, as the spec requires for non-layer callers.
    vk::FALSE
}

/// The layer's message, then the debug names of the objects it concerns and the labels open
/// in the command buffer: `… [objects: VkBuffer "frame uniforms"] [labels: "scene pass"]`.
///
/// # Safety
/// `data` is callback data as the layer passes it: its arrays hold the counts it says, and
/// every string in it is null or NUL-terminated.
unsafe fn describe_message(data: &vk::DebugUtilsMessengerCallbackDataEXT<'_>) -> String {
    let text = |p: *const std::ffi::c_char| {
        // SAFETY: the function's contract: every string is null or NUL-terminated.
        (!p.is_null()).then(|| unsafe { CStr::from_ptr(p) }.to_string_lossy().into_owned())
    };
    let mut message = text(data.p_message).unwrap_or_default();
    let objects: &[vk::DebugUtilsObjectNameInfoEXT<'_>] = if data.p_objects.is_null() {
        &[]
    } else {
        // SAFETY: the function's contract: `object_count` objects at `p_objects`.
        unsafe { std::slice::from_raw_parts(data.p_objects, data.object_count as usize) }
    };
    let named: Vec<String> = objects
        .iter()
        .filter_map(|o| Some(format!("{:?} {:?}", o.object_type, text(o.p_object_name)?)))
        .collect();
    if !named.is_empty() {
        message += &format!(" [objects: {}]", named.join(", "));
    }
    let labels: &[vk::DebugUtilsLabelEXT<'_>] = if data.p_cmd_buf_labels.is_null() {
        &[]
    } else {
        // SAFETY: the function's contract: `cmd_buf_label_count` labels at `p_cmd_buf_labels`.
        unsafe {
            std::slice::from_raw_parts(data.p_cmd_buf_labels, data.cmd_buf_label_count as usize)
        }
    };
    let labels: Vec<String> = labels
        .iter()
        .filter_map(|l| Some(format!("{:?}", text(l.p_label_name)?)))
        .collect();
    if !labels.is_empty() {
        message += &format!(" [labels: {}]", labels.join(", "));
    }
    message
}
