//! `VK_EXT_debug_utils` names and labels: what RenderDoc, a GPU profiler and the validation
//! layer's messages show instead of raw handles.
//!
//! Every object tessera creates is named where it is created (`Buffer::new(device, "frame
//! uniforms", ..)`), and every pass and upload is wrapped in a command-buffer label. The
//! extension is enabled whenever the loader offers it, validating or not; without it both are
//! no-ops, and with it but no layer or tool listening they cost one driver call at creation.

use ash::vk;
use std::ffi::{CStr, CString};

/// The device-level functions of `VK_EXT_debug_utils`, or nothing when the instance lacks it.
pub struct DebugNames {
    loader: Option<ash::ext::debug_utils::Device>,
}

impl DebugNames {
    /// `loader` is `None` when the instance was created without the extension.
    pub fn new(loader: Option<ash::ext::debug_utils::Device>) -> Self {
        Self { loader }
    }

    /// Whether names and labels reach the driver (the extension is enabled).
    pub fn enabled(&self) -> bool {
        self.loader.is_some()
    }

    /// Names `handle` for debuggers and validation messages. A name with a NUL byte in it is
    /// cut there. Failure to name is logged, never an error: names are a diagnostic.
    ///
    /// # Safety
    /// `handle` is a live object of this device (or the device itself), and no other thread
    /// uses it during the call (in tessera: it was just created on this thread).
    pub unsafe fn name<H: vk::Handle>(&self, handle: H, name: &str) {
        let Some(loader) = &self.loader else {
            return;
        };
        let name = CString::new(name.split('\0').next().unwrap_or_default())
            .expect("the NUL bytes were cut off");
        let info = vk::DebugUtilsObjectNameInfoEXT::default()
            .object_handle(handle)
            .object_name(&name);
        // SAFETY: the caller's contract (a live object of this device, externally
        // synchronised); `info` and `name` outlive the call.
        if let Err(result) = unsafe { loader.set_debug_utils_object_name(&info) } {
            log::warn!("vkSetDebugUtilsObjectNameEXT({name:?}) failed: {result}");
        }
    }

    /// Records `record` inside a label named `name`, so a capture or a validation message
    /// says which pass or upload a command belongs to. Takes a `&CStr` so that the frame loop
    /// can label without allocating (`c"scene pass"`).
    ///
    /// # Safety
    /// `cmd` is a command buffer of this device in the recording state, and `record` leaves it
    /// recording (labels nest: whatever `record` opens it closes).
    pub unsafe fn labelled<R>(
        &self,
        cmd: vk::CommandBuffer,
        name: &CStr,
        record: impl FnOnce() -> R,
    ) -> R {
        let Some(loader) = &self.loader else {
            return record();
        };
        let label = vk::DebugUtilsLabelEXT::default().label_name(name);
        // SAFETY: the caller's contract: `cmd` is recording.
        unsafe { loader.cmd_begin_debug_utils_label(cmd, &label) };
        let result = record();
        // SAFETY: `cmd` is still recording and the label begun above is the innermost one
        // (`record`'s contract).
        unsafe { loader.cmd_end_debug_utils_label(cmd) };
        result
    }
}
