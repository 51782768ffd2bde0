//! The passes after the scene's, on one single-sample colour image and no depth (the shader
//! resolve, the HUD): dynamic rendering with the plain viewport. Layout transitions around
//! them belong to their owners.

use crate::vk::Device;
use ash::vk;
use std::ffi::CStr;

/// A pass on one single-sample colour image and no depth, as the ones after the scene's are
/// (the shader resolve, the HUD).
pub struct ColourPass<'a> {
    /// The command-buffer label around the pass.
    pub label: &'a CStr,
    pub view: vk::ImageView,
    /// Keep the image's contents, or not; they are always stored.
    pub load: vk::AttachmentLoadOp,
    /// The image's size: the viewport covers all of it.
    pub extent: vk::Extent2D,
    /// The render area and scissor, inside `extent`.
    pub area: vk::Rect2D,
}

/// Begins rendering `pass`, with the plain viewport over the whole image — not flipped, so
/// pixel y grows downwards as the image is stored; runs `draw`; ends rendering.
///
/// # Safety
/// `cmd` is a command buffer of `device` in the recording state, outside a rendering pass;
/// `pass.view`'s image is in `COLOR_ATTACHMENT_OPTIMAL` when the pass begins and stays alive
/// until `cmd` has finished executing. `draw` records only commands legal inside a rendering
/// pass, with pipelines that take viewport and scissor as dynamic state, and leaves the pass
/// open.
pub unsafe fn record_colour_pass(
    device: &Device,
    cmd: vk::CommandBuffer,
    pass: &ColourPass<'_>,
    draw: impl FnOnce(vk::CommandBuffer),
) {
    let color = [vk::RenderingAttachmentInfo::default()
        .image_view(pass.view)
        .image_layout(vk::ImageLayout::COLOR_ATTACHMENT_OPTIMAL)
        .load_op(pass.load)
        .store_op(vk::AttachmentStoreOp::STORE)];
    let info = vk::RenderingInfo::default()
        .render_area(pass.area)
        .layer_count(1)
        .color_attachments(&color);
    let viewport = vk::Viewport {
        x: 0.0,
        y: 0.0,
        width: pass.extent.width as f32,
        height: pass.extent.height as f32,
        min_depth: 0.0,
        max_depth: 1.0,
    };
    // SAFETY: the caller's contract; the label's closure opens and closes the rendering pass,
    // so it is balanced, and the pass is still open when it ends (`draw`'s contract).
    unsafe {
        device.debug.labelled(cmd, pass.label, || {
            device.raw.cmd_begin_rendering(cmd, &info);
            device.raw.cmd_set_viewport(cmd, 0, &[viewport]);
            device.raw.cmd_set_scissor(cmd, 0, &[pass.area]);
            draw(cmd);
            device.raw.cmd_end_rendering(cmd);
        })
    }
}
