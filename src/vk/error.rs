//! Errors of the Vulkan layer. Each renders as one line a user can act on.

use ash::vk;

/// Everything that can go wrong while driving Vulkan.
#[derive(Debug, thiserror::Error)]
pub enum VkError {
    /// The Vulkan loader (libvulkan) could not be opened, or it found no driver.
    #[error(
        "no Vulkan driver found — install a Vulkan driver, e.g. mesa-vulkan-drivers on Debian"
    )]
    NoDriver,
    /// The loader works but offers no physical device tessera can use.
    #[error("no usable Vulkan device found ({0}) — install a Vulkan driver, e.g. mesa-vulkan-drivers on Debian")]
    NoDevice(String),
    /// `--device N` named a device that does not exist.
    #[error("--device {index}: no such device ({count} found; `tessera info` lists them)")]
    NoSuchDevice { index: usize, count: usize },
    /// Validation was requested but the Khronos layer is not installed.
    #[error("validation requested but VK_LAYER_KHRONOS_validation is not installed — install vulkan-validationlayers on Debian")]
    NoValidationLayer,
    /// The device stopped working (driver crash, GPU reset, hang recovery). Nothing made from
    /// it can be used again; its objects may still be destroyed, which the owners do as usual.
    #[error("{what}: the GPU device was lost (VK_ERROR_DEVICE_LOST) — the driver crashed or reset it; tessera cannot continue, start it again")]
    DeviceLost { what: &'static str },
    /// The window's surface went away; a new one can be made from the window.
    #[error("{what}: the window surface was lost (VK_ERROR_SURFACE_LOST_KHR)")]
    SurfaceLost { what: &'static str },
    /// A Vulkan call failed; `what` names the call.
    #[error("{what} failed: {result}")]
    Call {
        what: &'static str,
        result: vk::Result,
    },
    /// The sub-allocator could not place a resource; `what` names it (e.g. "msaa colour").
    #[error("GPU memory: cannot allocate {} for {what}: {error} (a smaller --size or --msaa 1 needs less)", mebibytes(*.bytes))]
    Memory {
        what: String,
        bytes: u64,
        error: gpu_allocator::AllocationError,
    },
    /// The device lacks something tessera needs (a format, a feature, a limit).
    #[error("{0}")]
    Unsupported(String),
}

/// "4096.0 MiB": sizes in messages.
fn mebibytes(bytes: u64) -> String {
    format!("{:.1} MiB", bytes as f64 / (1024.0 * 1024.0))
}

/// Result of the Vulkan layer.
pub type VkResult<T> = Result<T, VkError>;

/// Names the failing call: `unsafe { device.create_buffer(..) }.check("vkCreateBuffer")?`.
pub trait Check<T> {
    fn check(self, what: &'static str) -> VkResult<T>;
}

impl<T> Check<T> for Result<T, vk::Result> {
    fn check(self, what: &'static str) -> VkResult<T> {
        self.map_err(|result| VkError::from_call(what, result))
    }
}

impl VkError {
    /// The error for `result` from the call `what`: the two losses get their own variants,
    /// because callers treat them differently (end the program; make a new surface).
    pub fn from_call(what: &'static str, result: vk::Result) -> Self {
        match result {
            vk::Result::ERROR_DEVICE_LOST => VkError::DeviceLost { what },
            vk::Result::ERROR_SURFACE_LOST_KHR => VkError::SurfaceLost { what },
            result => VkError::Call { what, result },
        }
    }
}
