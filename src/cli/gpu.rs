//! Opening Vulkan for a command: instance (validated when asked), device, and the check
//! that validation stayed silent for the whole run, shutdown included.

use super::args::VulkanArgs;
use std::sync::Arc;
use tessera::vk::{Device, DeviceChoice, Instance, InstanceOptions, ValidationCounter};

/// Whether validation is on: `--validate` or `TESSERA_VALIDATE=1`.
pub fn validation_requested(args: &VulkanArgs) -> bool {
    args.validate || std::env::var("TESSERA_VALIDATE").is_ok_and(|v| v == "1" || v == "true")
}

/// Runs `work` with a device, then destroys everything and fails if the validation layer
/// reported anything — including leaked objects, which it reports at destruction.
pub fn with_device<T>(
    args: &VulkanArgs,
    work: impl FnOnce(&Arc<Device>) -> anyhow::Result<T>,
) -> anyhow::Result<T> {
    let instance = Instance::new(&InstanceOptions {
        validation: validation_requested(args),
        extensions: Vec::new(),
    })?;
    let counter: Arc<ValidationCounter> = instance.validation_counter();
    let choice = args.device.map_or(DeviceChoice::Best, DeviceChoice::Index);
    let device = Device::new(&instance, choice, &[])?;
    drop(instance); // the device holds it now; it goes when the device goes
    let result = work(&device);
    drop(device);
    let messages = counter.count();
    if messages > 0 {
        anyhow::bail!("the Vulkan validation layer reported {messages} message(s) (printed above)");
    }
    result
}
