//! Pipeline barriers with synchronization2: every call site states what it waits for
//! (source stage and access) and what must wait (destination stage and access).

use super::device::Device;
use ash::vk;

/// One image layout transition with its execution and memory dependency.
#[derive(Clone, Copy, Debug)]
pub struct ImageTransition {
    pub image: vk::Image,
    pub aspect: vk::ImageAspectFlags,
    pub old_layout: vk::ImageLayout,
    pub new_layout: vk::ImageLayout,
    pub src_stage: vk::PipelineStageFlags2,
    pub src_access: vk::AccessFlags2,
    pub dst_stage: vk::PipelineStageFlags2,
    pub dst_access: vk::AccessFlags2,
}

/// Most image transitions one barrier command records (a frame needs three).
pub const MAX_IMAGE_TRANSITIONS: usize = 4;

/// Records image layout transitions (all mips and layers) in one barrier command. Builds
/// the barriers on the stack: frame loops call it every frame and must not allocate.
///
/// # Safety
/// `cmd` is a command buffer of `device` in the recording state, outside a rendering pass.
/// Every `image` is a live image of `device` that stays alive until `cmd` has finished
/// executing, and `old_layout` is its layout when the barrier executes (or `UNDEFINED`).
pub unsafe fn images(device: &Device, cmd: vk::CommandBuffer, transitions: &[ImageTransition]) {
    assert!(
        transitions.len() <= MAX_IMAGE_TRANSITIONS,
        "at most {MAX_IMAGE_TRANSITIONS} image transitions per barrier"
    );
    let mut barriers = [vk::ImageMemoryBarrier2::default(); MAX_IMAGE_TRANSITIONS];
    for (barrier, t) in barriers.iter_mut().zip(transitions) {
        *barrier = vk::ImageMemoryBarrier2::default()
            .image(t.image)
            .old_layout(t.old_layout)
            .new_layout(t.new_layout)
            .src_stage_mask(t.src_stage)
            .src_access_mask(t.src_access)
            .dst_stage_mask(t.dst_stage)
            .dst_access_mask(t.dst_access)
            .src_queue_family_index(vk::QUEUE_FAMILY_IGNORED)
            .dst_queue_family_index(vk::QUEUE_FAMILY_IGNORED)
            .subresource_range(
                vk::ImageSubresourceRange::default()
                    .aspect_mask(t.aspect)
                    .level_count(vk::REMAINING_MIP_LEVELS)
                    .layer_count(vk::REMAINING_ARRAY_LAYERS),
            );
    }
    let dependency =
        vk::DependencyInfo::default().image_memory_barriers(&barriers[..transitions.len()]);
    // SAFETY: the caller's contract (recording `cmd`, live images, true old layouts); the
    // barriers are fully initialised above and outlive the call.
    unsafe { device.raw.cmd_pipeline_barrier2(cmd, &dependency) };
}

/// A global memory barrier: writes in `src` become visible to reads in `dst`.
///
/// # Safety
/// `cmd` is a command buffer of `device` in the recording state, outside a rendering pass.
pub unsafe fn memory(
    device: &Device,
    cmd: vk::CommandBuffer,
    src_stage: vk::PipelineStageFlags2,
    src_access: vk::AccessFlags2,
    dst_stage: vk::PipelineStageFlags2,
    dst_access: vk::AccessFlags2,
) {
    let barrier = [vk::MemoryBarrier2::default()
        .src_stage_mask(src_stage)
        .src_access_mask(src_access)
        .dst_stage_mask(dst_stage)
        .dst_access_mask(dst_access)];
    let dependency = vk::DependencyInfo::default().memory_barriers(&barrier);
    // SAFETY: `cmd` is recording (the caller's contract); a global barrier names no resource.
    unsafe { device.raw.cmd_pipeline_barrier2(cmd, &dependency) };
}
