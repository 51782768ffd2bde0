//! One scene pass with dynamic rendering: clear, draw, resolve. Layout transitions around
//! it belong to the target (offscreen and swapchain images end their frames differently).

use super::target::Attachments;
use crate::vk::Device;
use ash::vk;
use glam::Vec3;

/// Begins rendering into `attachments`, sets the viewport, runs `draw`, ends rendering.
/// Colour is cleared to `background`; with MSAA the samples are averaged into `resolve`.
///
/// # Safety
/// `cmd` is a command buffer of `device` in the recording state, outside a rendering pass;
/// the attachments' views are live and their images in the layouts named below
/// (`COLOR_ATTACHMENT_OPTIMAL`, `DEPTH_ATTACHMENT_OPTIMAL`) when the pass begins, and stay
/// alive until `cmd` has finished executing. `draw` records only commands legal inside a
/// rendering pass and leaves it open.
pub unsafe fn record_scene(
    device: &Device,
    cmd: vk::CommandBuffer,
    attachments: &Attachments,
    background: Vec3,
    draw: impl FnOnce(vk::CommandBuffer),
) {
    let clear_color = vk::ClearValue {
        color: vk::ClearColorValue {
            float32: background.extend(1.0).to_array(),
        },
    };
    let mut color = vk::RenderingAttachmentInfo::default()
        .image_view(attachments.color)
        .image_layout(vk::ImageLayout::COLOR_ATTACHMENT_OPTIMAL)
        .load_op(vk::AttachmentLoadOp::CLEAR)
        .clear_value(clear_color);
    color = match attachments.resolve {
        // The multisampled image is only an intermediate: nothing reads it after the resolve.
        Some(resolve) => color
            .store_op(vk::AttachmentStoreOp::DONT_CARE)
            .resolve_mode(vk::ResolveModeFlags::AVERAGE)
            .resolve_image_view(resolve)
            .resolve_image_layout(vk::ImageLayout::COLOR_ATTACHMENT_OPTIMAL),
        None => color.store_op(vk::AttachmentStoreOp::STORE),
    };
    let depth = vk::RenderingAttachmentInfo::default()
        .image_view(attachments.depth)
        .image_layout(vk::ImageLayout::DEPTH_ATTACHMENT_OPTIMAL)
        .load_op(vk::AttachmentLoadOp::CLEAR)
        // Depth is only needed during the pass.
        .store_op(vk::AttachmentStoreOp::DONT_CARE)
        .clear_value(vk::ClearValue {
            depth_stencil: vk::ClearDepthStencilValue {
                depth: 1.0,
                stencil: 0,
            },
        });
    let colors = [color];
    let area = vk::Rect2D {
        offset: vk::Offset2D::default(),
        extent: attachments.extent,
    };
    let info = vk::RenderingInfo::default()
        .render_area(area)
        .layer_count(1)
        .color_attachments(&colors)
        .depth_attachment(&depth);

    let (w, h) = (
        attachments.extent.width as f32,
        attachments.extent.height as f32,
    );
    // Negative height flips Y so that +Y in clip space is up in the image (docs/conventions.md: upright PNGs).
    let viewport = vk::Viewport {
        x: 0.0,
        y: h,
        width: w,
        height: -h,
        min_depth: 0.0,
        max_depth: 1.0,
    };
    // SAFETY: `cmd` is recording (the caller's contract) and the closure both opens and
    // closes the rendering pass, so the label around it is balanced. The render area is the
    // attachments' extent, the pipelines all take viewport and scissor as dynamic state, and
    // the pass is still open when it ends (`draw`'s contract).
    unsafe {
        device.debug.labelled(cmd, c"scene pass", || {
            device.raw.cmd_begin_rendering(cmd, &info);
            device.raw.cmd_set_viewport(cmd, 0, &[viewport]);
            device.raw.cmd_set_scissor(cmd, 0, &[area]);
            draw(cmd);
            device.raw.cmd_end_rendering(cmd);
        })
    }
}
