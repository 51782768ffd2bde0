//! Headless rendering: a scene drawn into an offscreen target and read back to the CPU.
//! This is the whole of one frame, from uploaded meshes to pixels, in one file.

use super::draw_options::DrawOptions;
use super::frame::{frame_set_layout, FrameResources};
use super::hud::{HudInstance, HudRenderer};
use super::overlay::{Overlay, OverlayLines, LAYERS};
use super::pass;
use super::queries::{FrameQueries, FrameReport};
use super::readback::{readback_buffer, record_copy_to_buffer, to_rgba_image};
use super::resolve::ResolveMethod;
use super::scene::SceneDesc;
use super::scene_renderer::{SceneRenderer, TargetFormat};
use super::target::{self, OffscreenTarget};
use super::uniforms::FrameUniforms;
use crate::vk::barrier::{self, ImageTransition};
use crate::vk::buffer::Buffer;
use crate::vk::commands::{self, CommandPool};
use crate::vk::descriptors::DescriptorSetLayout;
use crate::vk::error::Check;
use crate::vk::sync::Fence;
use crate::vk::{Device, VkResult};
use ash::vk;
use std::sync::Arc;
use std::time::Instant;

/// Renders a scene offscreen, as many times as asked (e.g. one call per animation frame).
/// Field order is destruction order; everything holds the device alive until the end.
pub struct OffscreenRenderer {
    /// Normal maps on/off and the GPU tessellation level override, for every later frame.
    /// (No wireframe variants are built offscreen; `wireframe` is ignored here.)
    pub draw_options: DrawOptions,
    frame: FrameResources,
    /// Line overlays and the layers drawn, once `set_overlay` was called.
    overlay: Option<(Overlay, [bool; LAYERS])>,
    /// The HUD drawn over every later frame, once `set_hud` was called.
    hud: Option<HudRenderer>,
    scene: SceneRenderer,
    // Outlives the pipelines and the set created with it.
    _frame_set_layout: DescriptorSetLayout,
    readback: Buffer,
    target: OffscreenTarget,
    queries: FrameQueries,
    /// Whether frames record `queries` ([`OffscreenRenderer::measure_frames`]).
    measured: bool,
    fence: Fence,
    cmd: vk::CommandBuffer,
    // Owns `cmd`; freed after everything recorded into it is gone.
    commands: CommandPool,
    device: Arc<Device>,
}

impl OffscreenRenderer {
    /// Uploads the scene's geometry and creates the target, pipelines and per-frame state,
    /// with the MSAA resolve the device is best served by ([`ResolveMethod::for_device`]).
    pub fn new(
        device: &Arc<Device>,
        scene: &SceneDesc,
        extent: vk::Extent2D,
        samples: vk::SampleCountFlags,
    ) -> VkResult<Self> {
        let resolve = ResolveMethod::for_device(device);
        Self::with_resolve(device, scene, extent, samples, resolve)
    }

    /// As [`OffscreenRenderer::new`], with the MSAA resolve named (ignored without MSAA).
    pub fn with_resolve(
        device: &Arc<Device>,
        scene: &SceneDesc,
        extent: vk::Extent2D,
        samples: vk::SampleCountFlags,
        resolve: ResolveMethod,
    ) -> VkResult<Self> {
        let commands = CommandPool::new(device, "offscreen commands")?;
        let target = OffscreenTarget::new(device, extent, samples, resolve)?;
        let frame_set_layout = frame_set_layout(device)?;
        let format = TargetFormat {
            color: target::COLOR_FORMAT,
            depth: target.depth.desc.format,
            samples,
        };
        let scene = SceneRenderer::new(device, &commands, &frame_set_layout, format, scene, false)?;
        Ok(Self {
            draw_options: DrawOptions::default(),
            frame: FrameResources::new(device, &frame_set_layout)?,
            overlay: None,
            hud: None,
            scene,
            _frame_set_layout: frame_set_layout,
            readback: readback_buffer(device, extent)?,
            target,
            queries: FrameQueries::new(device)?,
            measured: false,
            fence: Fence::new(device, "offscreen frame done", false)?,
            cmd: commands.allocate("offscreen frame", 1)?[0],
            commands,
            device: Arc::clone(device),
        })
    }

    /// Uploads line overlays (camera path, control nets, tangent frames) and draws the
    /// `visible` layers over every later frame. Load-time work: call it before rendering.
    pub fn set_overlay(&mut self, lines: &OverlayLines, visible: [bool; LAYERS]) -> VkResult<()> {
        let format = TargetFormat {
            color: target::COLOR_FORMAT,
            depth: self.target.depth.desc.format,
            samples: self.target.samples(),
        };
        let overlay = Overlay::new(
            &self.device,
            &self.commands,
            &self._frame_set_layout,
            format,
            lines,
        )?;
        self.overlay = Some((overlay, visible));
        Ok(())
    }

    /// Draws `instances` as the HUD over every later frame (an empty slice: no HUD). The
    /// pipeline and atlas are made on the first call; later calls only copy the instances.
    pub fn set_hud(&mut self, instances: &[HudInstance]) -> VkResult<()> {
        if self.hud.is_none() {
            self.hud = Some(HudRenderer::new(
                &self.device,
                &self.commands,
                target::COLOR_FORMAT,
                1,
            )?);
        }
        // Every frame ends waiting on its fence, so the GPU no longer reads the buffer.
        self.hud.as_mut().expect("made above").write(0, instances);
        Ok(())
    }

    /// With `true`, every later frame records its GPU time and primitive count (where the device
    /// has the queries) and [`OffscreenRenderer::draw`] reports them; with `false` (the default)
    /// a frame records no query at all. For benchmarks and the HUD, which show them; a plain
    /// render has no use for them.
    pub fn measure_frames(&mut self, on: bool) {
        self.measured = on;
    }

    /// The size of the images rendered.
    pub fn extent(&self) -> vk::Extent2D {
        self.target.extent()
    }

    /// Bytes of GPU memory holding the scene's geometry.
    pub fn geometry_bytes(&self) -> u64 {
        self.scene.geometry_bytes()
    }

    /// How many `VkSampler`s the scene's textures use: one per distinct filtering.
    pub fn sampler_count(&self) -> usize {
        self.scene.sampler_count()
    }

    /// Bytes of GPU memory holding the scene's textures (each distinct one counted once).
    pub fn texture_bytes(&self) -> u64 {
        self.scene.texture_bytes()
    }

    /// Draws the scene as seen by `scene.camera` and returns the image, top row first.
    pub fn render(&mut self, scene: &SceneDesc) -> VkResult<image::RgbaImage> {
        self.draw(scene, true)?;
        Ok(to_rgba_image(&self.readback, self.target.extent()))
    }

    /// Draws one frame and waits for it; with `read_back` the image is also copied into the
    /// readback buffer (what `render` returns). Without it this is the frame a benchmark
    /// times: record, submit, wait — nothing created or allocated.
    pub fn draw(&mut self, scene: &SceneDesc, read_back: bool) -> VkResult<FrameReport> {
        self.scene.check_lights(&scene.lights)?;
        let started = Instant::now();
        let extent = self.target.extent();
        let aspect = extent.width as f32 / extent.height as f32;
        // The previous frame waited on the fence, so the GPU no longer reads the uniforms.
        self.frame.update(&FrameUniforms::new(
            scene.camera.view_projection(aspect),
            scene.camera.position,
            &scene.lights,
        ));

        let device = &self.device;
        let cmd = self.cmd;
        // SAFETY: `cmd` is ours, allocated from `self.commands` (a pool made with
        // RESET_COMMAND_BUFFER), and not pending: every frame ends waiting on `self.fence`,
        // and a failed submit or wait idles the device (`settle_after_error`).
        unsafe {
            device
                .raw
                .reset_command_buffer(cmd, vk::CommandBufferResetFlags::empty())
        }
        .check("vkResetCommandBuffer")?;
        // SAFETY: for the whole recording: `cmd` was reset above, so it is begun from the
        // initial state; each call is made in the pass state its contract names (queries and
        // transitions outside, draws inside `record_scene`); every image, buffer, set and
        // pipeline recorded is owned by `self`, which the fence wait below outlives.
        unsafe {
            commands::begin(device, cmd)?;
            if self.measured {
                self.queries.record_reset(cmd);
            }
            self.record_transitions_into_attachments(cmd);
            if self.measured {
                self.queries.record_begin(device, cmd);
            }
            pass::record_scene(
                device,
                cmd,
                &self.target.attachments(),
                scene.background,
                |cmd| {
                    self.scene.record_draws(
                        device,
                        cmd,
                        self.frame.descriptor_set,
                        extent,
                        &self.draw_options,
                        scene.camera.position,
                    );
                    if let Some((overlay, visible)) = &self.overlay {
                        overlay.record(device, cmd, self.frame.descriptor_set, *visible);
                    }
                },
            );
            if self.measured {
                self.queries.record_scene_end(device, cmd);
            }
            self.target.record_resolve(device, cmd);
            if let Some(hud) = &self.hud {
                let color = &self.target.color;
                hud.record(device, cmd, 0, color.raw, color.view, extent);
            }
            // After the HUD: its cost is part of the frame's GPU time.
            if self.measured {
                self.queries.record_end(device, cmd);
            }
            if read_back {
                record_copy_to_buffer(device, cmd, &self.target.color, &self.readback);
            }
            commands::end(device, cmd)?;
        }

        // SAFETY: the fence's last submission was waited for at the end of the previous frame
        // (or an error idled the device); before the first frame it was never submitted.
        unsafe { self.fence.reset() }?;
        // SAFETY: `cmd` is executable (ended above); what it references is owned by `self`
        // and kept until the fence wait below; no semaphores.
        unsafe { commands::submit(device, cmd, &[], &[], Some(&self.fence)) }?;
        let cpu_record_submit = started.elapsed();
        self.fence.wait()?;
        let (gpu_time_ms, primitives) = match self.measured {
            true => self.queries.read(device)?,
            false => (None, None),
        };
        Ok(FrameReport {
            cpu_record_submit,
            gpu_time_ms,
            primitives,
        })
    }

    /// Every attachment starts the frame from `UNDEFINED`: its old contents are cleared anyway,
    /// and discarding them lets the driver skip preserving them.
    ///
    /// # Safety
    /// `cmd` is recording, outside a rendering pass, and `self` outlives its execution.
    unsafe fn record_transitions_into_attachments(&self, cmd: vk::CommandBuffer) {
        let color = |image: vk::Image| ImageTransition {
            image,
            aspect: vk::ImageAspectFlags::COLOR,
            old_layout: vk::ImageLayout::UNDEFINED,
            new_layout: vk::ImageLayout::COLOR_ATTACHMENT_OPTIMAL,
            // The previous frame wrote this image (WAW) and may have copied it out (WAR):
            // both must be done before the clear.
            src_stage: vk::PipelineStageFlags2::COPY
                | vk::PipelineStageFlags2::COLOR_ATTACHMENT_OUTPUT,
            src_access: vk::AccessFlags2::COLOR_ATTACHMENT_WRITE,
            dst_stage: vk::PipelineStageFlags2::COLOR_ATTACHMENT_OUTPUT,
            dst_access: vk::AccessFlags2::COLOR_ATTACHMENT_WRITE,
        };
        let mut transitions = vec![color(self.target.color.raw)];
        if let Some(msaa) = &self.target.msaa_color {
            // The previous frame wrote the samples (WAW) and resolved them (WAR).
            transitions.push(ImageTransition {
                src_stage: self.target.resolve.samples_last_used_in(),
                ..color(msaa.raw)
            });
        }
        transitions.push(target::depth_into_attachment(self.target.depth.raw));
        // SAFETY: the caller's contract; the images are the target's own, and UNDEFINED is a
        // valid old layout for any of them.
        unsafe { barrier::images(&self.device, cmd, &transitions) };
    }
}
