//! `VK_EXT_debug_utils` names and labels reach the validation layer: a message about an
//! object tessera created names it by the name tessera gave it, and says which labelled
//! upload the offending command was recorded in.

mod common;

use ash::vk;
use common::gpu;
use gpu_allocator::MemoryLocation;
use tessera::vk::buffer::Buffer;
use tessera::vk::commands::CommandPool;

/// A copy out of a buffer made without `TRANSFER_SRC` usage is invalid
/// (VUID-vkCmdCopyBuffer-srcBuffer-00118). The layer's message must name the buffer
/// "debug-names source" — given only through `Buffer::new` — and carry the label that
/// `submit_and_wait` opened around the recording.
#[test]
fn validation_messages_name_the_object_and_the_label() {
    let Some(gpu) = gpu() else { return };
    let device = &gpu.device;
    assert!(
        device.debug.enabled(),
        "validation is on, so VK_EXT_debug_utils must be enabled"
    );
    let source = Buffer::new(
        device,
        "debug-names source",
        256,
        // Deliberately no TRANSFER_SRC.
        vk::BufferUsageFlags::UNIFORM_BUFFER,
        MemoryLocation::CpuToGpu,
    )
    .expect("source buffer");
    let target = Buffer::new(
        device,
        "debug-names target",
        256,
        vk::BufferUsageFlags::TRANSFER_DST,
        MemoryLocation::GpuOnly,
    )
    .expect("target buffer");
    let pool = CommandPool::new(device, "debug-names commands").expect("command pool");
    assert_eq!(
        gpu.validation.count(),
        0,
        "nothing reported before the copy"
    );

    pool.submit_and_wait(c"debug-names copy", |cmd| {
        let region = [vk::BufferCopy::default().size(256)];
        // SAFETY: `cmd` is recording (submit_and_wait) and both buffers outlive the wait. The
        // missing usage flag is the invalid use under test: lavapipe copies the bytes anyway.
        unsafe {
            device
                .raw
                .cmd_copy_buffer(cmd, source.raw, target.raw, &region)
        };
    })
    .expect("submit the copy");

    let messages = gpu.validation.messages();
    let about_the_copy: Vec<&String> = messages
        .iter()
        .filter(|m| m.contains("VUID-vkCmdCopyBuffer-srcBuffer-00118"))
        .collect();
    assert!(
        !about_the_copy.is_empty(),
        "the layer reported no missing TRANSFER_SRC usage; messages: {messages:#?}"
    );
    for message in about_the_copy {
        assert!(
            message.contains("debug-names source"),
            "the message does not name the buffer: {message}"
        );
        // The command buffer bears the same name; the label is the part tessera appends.
        assert!(
            message.contains(r#"[labels: "debug-names copy""#),
            "the message does not carry the upload's label: {message}"
        );
    }
    // The expected messages were counted: this test ends without `finish`, which asserts none.
    drop((source, target, pool));
}

/// With the validation layer's object tracker, a leaked object is reported by name when the
/// device is destroyed: the name given to a raw handle through `Device::name` is the one the
/// report uses (the other half of the contract: names reach the layer, not only the message
/// formatter).
#[test]
fn leak_reports_use_the_debug_name() {
    let Some(gpu) = gpu() else { return };
    // SAFETY: a plain create info on a live device.
    let fence = unsafe {
        gpu.device
            .raw
            .create_fence(&vk::FenceCreateInfo::default(), None)
    }
    .expect("fence");
    // SAFETY: the fence was just created on this thread.
    unsafe { gpu.device.name(fence, "debug-names leaked fence") };
    let counter = gpu.validation.clone();
    drop(gpu.device);
    let messages = counter.messages();
    assert!(
        messages
            .iter()
            .any(|m| m.contains("debug-names leaked fence")),
        "no leak report names the fence: {messages:#?}"
    );
}
