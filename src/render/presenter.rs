//! Frames on screen: the swapchain frame loop with two frames in flight.
//!
//! Per frame in flight (a *slot*): a fence (the CPU waits on it before reusing the slot), an
//! acquire semaphore, a command buffer and the frame's uniforms. Per swapchain image: the
//! semaphore its present waits on (see `swapchain_target`). One frame:
//!
//! ```text
//! wait slot fence → acquire (signals slot.acquired) → record → submit (waits slot.acquired at
//! colour output, signals image.rendered, signals slot fence) → present (waits image.rendered)
//! ```
//!
//! The steady state allocates nothing, creates nothing and never waits for the device to idle:
//! the barriers and the submission are built on the stack, the uniforms are a memcpy into
//! mapped memory, and the only CPU wait is on the fence of the frame two back.
//!
//! This is the same scene, shaders and `pass::record_scene` as the offscreen renderer; only the
//! target differs, so both show the same image for the same camera.

use super::draw_options::DrawOptions;
use super::frame::{frame_set_layout, FrameResources};
use super::hud::{HudInstance, HudRenderer};
use super::overlay::{Overlay, OverlayLines, LAYERS};
use super::pass;
use super::queries::FrameQueries;
use super::scene::SceneDesc;
use super::scene_renderer::{SceneRenderer, TargetFormat};
use super::swapchain_target::SwapchainTarget;
use super::target::{check_samples, depth_format};
use super::uniforms::{FrameUniforms, Light};
use super::Camera;
use crate::vk::buffer::Buffer;
use crate::vk::commands::{self, CommandPool};
use crate::vk::descriptors::DescriptorSetLayout;
use crate::vk::error::Check;
use crate::vk::surface::Surface;
use crate::vk::swapchain::{self, Acquired, Presented, Swapchain, SwapchainRequest};
use crate::vk::sync::{Fence, Semaphore};
use crate::vk::{Device, VkError, VkResult};
use ash::vk;
use glam::Vec3;
use gpu_allocator::MemoryLocation;
use std::sync::Arc;
use std::time::{Duration, Instant};

/// Two: the CPU records frame n+1 while the GPU renders frame n, and never gets further ahead
/// (more would only add latency).
pub const FRAMES_IN_FLIGHT: usize = 2;

/// How the presenter is set up.
#[derive(Clone, Copy, Debug)]
pub struct PresenterOptions {
    pub present_mode: vk::PresentModeKHR,
    pub samples: vk::SampleCountFlags,
    /// The window's size in pixels when the presenter is created.
    pub window_extent: vk::Extent2D,
}

/// What a frame draws: the camera and lights may change every frame, the geometry may not.
#[derive(Clone, Copy, Debug)]
pub struct FrameInput<'a> {
    pub camera: &'a Camera,
    pub lights: &'a [Light],
    pub background: Vec3,
    /// Which overlay layers to draw (`overlay::Layer as usize`), if `set_overlay` gave any.
    pub overlays: [bool; LAYERS],
    /// Normal maps, wireframe, GPU tessellation level.
    pub draw: DrawOptions,
    /// The HUD's quads, drawn over the scene and the overlays (`None`: no HUD). Only frames
    /// with a HUD, which shows the GPU time, write timestamps.
    pub hud: Option<&'a [HudInstance]>,
}

/// What `draw` did.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum FrameOutcome {
    /// A frame was submitted and queued for presentation. `record_submit` is the CPU time
    /// from the acquired image to the returned `vkQueueSubmit2` (recording included).
    Presented { record_submit: Duration },
    /// The window has no area (minimised): nothing was drawn. Draw again after a resize.
    Minimised,
    /// The swapchain went out of date at acquire; it has been marked for recreation.
    /// Draw again.
    Skipped,
    /// The window's surface was lost (`VK_ERROR_SURFACE_LOST_KHR`). Nothing can be presented
    /// until [`Presenter::replace_surface`] gives a new surface made from the window.
    SurfaceLost,
}

/// One frame in flight's own objects.
struct FrameSlot {
    resources: FrameResources,
    cmd: vk::CommandBuffer,
    /// Signalled by `vkAcquireNextImageKHR`, waited on by this slot's submission. Safe to
    /// reuse once the slot's fence has signalled: the submission that waited on it is done.
    acquired: Semaphore,
    /// Created signalled, so the first wait on each slot returns at once.
    done: Fence,
    /// Timestamps around the frame's passes; `timed` when the slot's last submission wrote
    /// them (frames with a HUD).
    queries: FrameQueries,
    timed: bool,
}

/// A retired swapchain (with its attachments and semaphores) and the number of the first
/// frame submitted after it was retired.
struct Retired {
    // Only held: dropping it destroys the old swapchain and its attachments.
    _target: SwapchainTarget,
    retired_at: u64,
}

/// A scene replaced by [`Presenter::replace_scene`] and the number of the first frame
/// submitted without it.
struct RetiredScene {
    // Only held: dropping it destroys the old scene's buffers, textures and pipelines.
    _scene: SceneRenderer,
    retired_at: u64,
}

/// The swapchain frame loop. Field order is destruction order, after `Drop::drop` has waited
/// for the GPU: swapchains, frame state, pipelines, command pool, surface, device.
pub struct Presenter {
    retired: Vec<Retired>,
    target: Option<SwapchainTarget>,
    screenshot: Option<Buffer>,
    frames: Vec<FrameSlot>,
    overlay: Option<Overlay>,
    retired_scenes: Vec<RetiredScene>,
    hud: HudRenderer,
    scene: SceneRenderer,
    // Outlives the pipelines and the sets created with it.
    _frame_set_layout: DescriptorSetLayout,
    // Owns the slots' command buffers; freed after everything recorded into them is gone.
    _commands: CommandPool,
    surface: Surface,
    device: Arc<Device>,
    request: SwapchainRequest,
    samples: vk::SampleCountFlags,
    color_format: vk::Format,
    depth_format: vk::Format,
    /// Frames submitted so far; frame n uses slot `n % FRAMES_IN_FLIGHT`.
    frame_number: u64,
    needs_recreate: bool,
    recreations: u32,
    /// Set when the surface was lost; cleared by `replace_surface`.
    surface_lost: bool,
    surfaces_replaced: u32,
    /// GPU time of the latest frame known to have finished, if it was timed.
    gpu_time_ms: Option<f64>,
}

impl Presenter {
    /// Uploads the scene and builds the pipelines for the surface's format. The swapchain
    /// itself is created by the first `draw` (and recreated whenever the surface changes).
    pub fn new(
        device: &Arc<Device>,
        surface: Surface,
        scene: &SceneDesc,
        options: &PresenterOptions,
    ) -> VkResult<Self> {
        let color_format = presentable_format(device, &surface)?;
        check_samples(device, options.samples)?;
        let depth_format = depth_format(device)?;
        let commands = CommandPool::new(device, "presenter commands")?;
        let frame_set_layout = frame_set_layout(device)?;
        let format = TargetFormat {
            color: color_format,
            depth: depth_format,
            samples: options.samples,
        };
        // Viewers toggle wireframe with a key: build those variants up front, not mid-flight.
        let scene = SceneRenderer::new(device, &commands, &frame_set_layout, format, scene, true)?;
        let cmds = commands.allocate("frame slot", FRAMES_IN_FLIGHT as u32)?;
        let frames = cmds
            .into_iter()
            .enumerate()
            .map(|(i, cmd)| {
                Ok(FrameSlot {
                    resources: FrameResources::new(device, &frame_set_layout)?,
                    cmd,
                    acquired: Semaphore::new(device, &format!("frame slot #{i} acquired"))?,
                    done: Fence::new(device, &format!("frame slot #{i} done"), true)?,
                    queries: FrameQueries::timestamps_only(
                        device,
                        &format!("frame slot #{i} timestamps"),
                    )?,
                    timed: false,
                })
            })
            .collect::<VkResult<Vec<_>>>()?;
        Ok(Self {
            retired: Vec::new(),
            target: None,
            screenshot: None,
            frames,
            overlay: None,
            retired_scenes: Vec::new(),
            hud: HudRenderer::new(device, &commands, color_format, FRAMES_IN_FLIGHT)?,
            scene,
            _frame_set_layout: frame_set_layout,
            _commands: commands,
            surface,
            device: Arc::clone(device),
            request: SwapchainRequest {
                window_extent: options.window_extent,
                present_mode: options.present_mode,
                // For screenshots (F12, `--screenshot`): read back the very image presented.
                optional_usage: vk::ImageUsageFlags::TRANSFER_SRC,
            },
            samples: options.samples,
            color_format,
            depth_format,
            frame_number: 0,
            needs_recreate: true,
            recreations: 0,
            surface_lost: false,
            surfaces_replaced: 0,
            gpu_time_ms: None,
        })
    }

    /// Uploads overlay lines (camera path, control nets, tangent frames) and builds their
    /// pipeline; `FrameInput::overlays` then picks the layers each frame draws.
    pub fn set_overlay(&mut self, lines: &OverlayLines) -> VkResult<()> {
        let format = TargetFormat {
            color: self.color_format,
            depth: self.depth_format,
            samples: self.samples,
        };
        // The GPU may still draw the old overlay in a frame in flight; this is not the frame
        // loop, so wait for those frames rather than keep the old one alive.
        if self.overlay.is_some() {
            for slot in &self.frames {
                slot.done.wait()?;
            }
        }
        self.overlay = Some(Overlay::new(
            &self.device,
            &self._commands,
            &self._frame_set_layout,
            format,
            lines,
        )?);
        Ok(())
    }

    /// Draws `scene` from the next frame on (a live reload, a file dropped onto the window).
    /// The new scene is uploaded and its pipelines built beside the old one, which frames in
    /// flight may still be drawing: it is destroyed once the fences of those frames have
    /// signalled (`destroy_finished_scenes`), without waiting for the device here. The upload
    /// itself waits for its own transfer, as at creation.
    pub fn replace_scene(&mut self, scene: &SceneDesc) -> VkResult<()> {
        let format = TargetFormat {
            color: self.color_format,
            depth: self.depth_format,
            samples: self.samples,
        };
        let new = SceneRenderer::new(
            &self.device,
            &self._commands,
            &self._frame_set_layout,
            format,
            scene,
            true,
        )?;
        let old = std::mem::replace(&mut self.scene, new);
        self.retired_scenes.push(RetiredScene {
            _scene: old,
            retired_at: self.frame_number,
        });
        Ok(())
    }

    /// The window changed size: recreate the swapchain before the next frame. Cheap, so a
    /// burst of resize events costs one recreation.
    pub fn resized(&mut self, window_extent: vk::Extent2D) {
        self.request.window_extent = window_extent;
        self.needs_recreate = true;
    }

    /// The current swapchain's extent (zero before the first frame or while minimised).
    pub fn extent(&self) -> vk::Extent2D {
        match (&self.target, self.needs_recreate) {
            (Some(target), false) => target.extent(),
            _ => vk::Extent2D::default(),
        }
    }

    /// Bytes of device memory the current swapchain's attachments occupy (MSAA colour and
    /// depth, shared by all its images); zero before the first frame.
    pub fn attachment_bytes(&self) -> u64 {
        self.target
            .as_ref()
            .map_or(0, SwapchainTarget::attachment_bytes)
    }

    /// How many images the current swapchain has; zero before the first frame.
    pub fn swapchain_image_count(&self) -> usize {
        self.target.as_ref().map_or(0, |t| t.swapchain.images.len())
    }

    /// The present mode in use (the requested one when the surface offers it, else FIFO).
    pub fn present_mode(&self) -> vk::PresentModeKHR {
        self.target
            .as_ref()
            .map_or(self.request.present_mode, |t| t.swapchain.present_mode)
    }

    /// How many swapchains have been created (the first one included).
    pub fn swapchains_created(&self) -> u32 {
        self.recreations
    }

    /// Whether `draw(.., screenshot: true)` can work: the swapchain images can be copied from.
    /// True before the first swapchain (the request asks for it; most surfaces grant it).
    pub fn screenshots_supported(&self) -> bool {
        self.target.as_ref().is_none_or(|t| {
            t.swapchain
                .usage
                .contains(vk::ImageUsageFlags::TRANSFER_SRC)
        })
    }

    /// GPU time of the scene and HUD passes of the latest frame known to be finished (two
    /// frames back), where the queue has timestamps.
    pub fn gpu_time_ms(&self) -> Option<f64> {
        self.gpu_time_ms
    }

    /// Frames submitted so far.
    pub fn frames_submitted(&self) -> u64 {
        self.frame_number
    }

    /// Draws one frame. With `screenshot`, the presented image is also copied back and
    /// returned (this frame then waits for the GPU, so screenshots are not for the hot loop).
    pub fn draw(
        &mut self,
        input: &FrameInput,
        screenshot: bool,
    ) -> VkResult<(FrameOutcome, Option<image::RgbaImage>)> {
        self.scene.check_lights(input.lights)?;
        if self.surface_lost {
            return Ok((FrameOutcome::SurfaceLost, None));
        }
        if self.needs_recreate {
            match self.recreate() {
                Ok(true) => {}
                Ok(false) => return Ok((FrameOutcome::Minimised, None)),
                Err(VkError::SurfaceLost { .. }) => return Ok(self.lost_surface()),
                Err(error) => return Err(error),
            }
        }
        let slot_index = (self.frame_number % FRAMES_IN_FLIGHT as u64) as usize;
        // The slot's previous frame (two back) must be done before its command buffer,
        // uniforms and acquire semaphore are reused.
        self.frames[slot_index].done.wait()?;
        self.gpu_time_ms = match self.frames[slot_index].timed {
            // SAFETY: the slot's last submission wrote both timestamps, and its fence was
            // just waited on.
            true => unsafe {
                self.frames[slot_index]
                    .queries
                    .read_gpu_time_ms(&self.device)
            }?,
            false => None,
        };
        self.destroy_finished_retirees();
        self.destroy_finished_scenes();
        // Before acquiring: an image once acquired must be submitted and presented.
        if screenshot {
            self.prepare_screenshot_buffer()?;
        }

        let target = self.target.as_ref().expect("recreate() made a swapchain");
        let slot = &self.frames[slot_index];
        // SAFETY: the slot's fence wait above means the submission that waited on this
        // semaphore (two frames back) has finished, so it has no signal pending; an acquire
        // that reported OutOfDate or failed signalled nothing. `target` is the current,
        // unretired swapchain.
        let acquired = unsafe { target.swapchain.acquire(slot.acquired.raw) };
        let (index, suboptimal) = match acquired {
            Ok(Acquired::Image { index, suboptimal }) => (index, suboptimal),
            // Nothing was acquired and the fence was not reset: the slot is still free.
            Ok(Acquired::OutOfDate) => {
                self.needs_recreate = true;
                return Ok((FrameOutcome::Skipped, None));
            }
            Err(VkError::SurfaceLost { .. }) => return Ok(self.lost_surface()),
            Err(error) => return Err(error),
        };
        let started = Instant::now();
        let target = self.target.as_ref().expect("checked above");
        let slot = &mut self.frames[slot_index];
        let device = &self.device;
        let extent = target.extent();
        let aspect = extent.width as f32 / extent.height as f32;
        // The fence wait above guarantees the GPU no longer reads this slot's uniforms.
        slot.resources.update(&FrameUniforms::new(
            input.camera.view_projection(aspect),
            input.camera.position,
            input.lights,
        ));
        let cmd = slot.cmd;
        // SAFETY: the slot's command buffer, from `self._commands` (RESET_COMMAND_BUFFER), is
        // not pending: its last submission signalled `slot.done`, waited on above.
        unsafe {
            device
                .raw
                .reset_command_buffer(cmd, vk::CommandBufferResetFlags::empty())
        }
        .check("vkResetCommandBuffer")?;
        let frame_set = slot.resources.descriptor_set;
        // The slot's fence wait above: the GPU no longer reads its HUD buffer.
        if let Some(instances) = input.hud {
            self.hud.write(slot_index, instances);
        }
        // Only the HUD shows the GPU time: frames without one record no queries.
        let timed = input.hud.is_some();
        let (scene, overlay, hud) = (&self.scene, &self.overlay, &self.hud);
        let readback = if screenshot {
            self.screenshot.as_ref()
        } else {
            None
        };
        // SAFETY: for the whole recording: `cmd` was reset above and is begun from the initial
        // state; each call is made in the pass state its contract names; the frame is
        // submitted waiting on this image's acquire semaphore at COLOR_ATTACHMENT_OUTPUT. What
        // it references lives long enough: the target's images, until the swapchain retires
        // and `destroy_finished_retirees` finds every frame that used them done; the scene,
        // until `replace_scene` retires it and `destroy_finished_scenes` finds the frames
        // that drew it done; the overlay, HUD (atlas, this slot's instances), timestamps,
        // frame set and screenshot buffer, until this slot's fence is waited on again (before
        // any of them is replaced: `set_overlay` and the screenshot path wait, and `Drop`
        // idles the device).
        unsafe {
            commands::begin(device, cmd)?;
            if timed {
                slot.queries.record_reset(cmd);
            }
            target.record_begin(device, cmd, index);
            if timed {
                slot.queries.record_begin(device, cmd);
            }
            pass::record_scene(
                device,
                cmd,
                &target.attachments(index),
                input.background,
                |cmd| {
                    scene.record_draws(
                        device,
                        cmd,
                        frame_set,
                        extent,
                        &input.draw,
                        input.camera.position,
                    );
                    if let Some(overlay) = overlay {
                        overlay.record(device, cmd, frame_set, input.overlays);
                    }
                },
            );
            if timed {
                slot.queries.record_scene_end(device, cmd);
            }
            target.record_resolve(device, cmd, index);
            if input.hud.is_some() {
                // The HUD goes on the swapchain image itself, after the resolve into it.
                let i = index as usize;
                let (image, view) = (target.swapchain.images[i], target.swapchain.views[i]);
                hud.record(device, cmd, slot_index, image, view, extent);
            }
            if timed {
                slot.queries.record_end(device, cmd);
            }
            target.record_end(device, cmd, index, readback);
            commands::end(device, cmd)?;
        }

        // Reset only now that a submission is certain to signal it again.
        // SAFETY: the fence's last submission was waited on at the top of this frame.
        unsafe { slot.done.reset() }?;
        // SAFETY: `cmd` is executable; the resources it uses live as the recording's SAFETY
        // note says; `acquired` was signalled by this frame's acquire (pending, and waited on
        // by this submission alone); `rendered` has no signal pending — its last signal was
        // consumed by the previous present of image `index`, which was queued before the
        // presentation engine could hand `index` back.
        unsafe {
            submit(
                device,
                cmd,
                slot.acquired.raw,
                target.rendered_semaphore(index),
                &slot.done,
            )
        }?;
        slot.timed = timed;
        let record_submit = started.elapsed();
        // SAFETY: `index` was acquired by this frame and not presented yet; its rendered
        // semaphore was just submitted for signalling, after the transition to PRESENT_SRC_KHR.
        let presented = unsafe {
            target
                .swapchain
                .present(index, target.rendered_semaphore(index))
        };
        // Submitted, and (even when the surface is lost) queued for presentation.
        self.frame_number += 1;
        let presented = match presented {
            Ok(presented) => presented,
            Err(VkError::SurfaceLost { .. }) => return Ok(self.lost_surface()),
            Err(error) => return Err(error),
        };
        if suboptimal || presented == Presented::NeedsRecreate {
            self.needs_recreate = true;
        }

        let image = if screenshot {
            self.frames[slot_index].done.wait()?;
            Some(self.read_screenshot(extent))
        } else {
            None
        };
        Ok((FrameOutcome::Presented { record_submit }, image))
    }

    fn lost_surface(&mut self) -> (FrameOutcome, Option<image::RgbaImage>) {
        if !self.surface_lost {
            log::warn!("the window surface was lost; waiting for a new one");
        }
        self.surface_lost = true;
        (FrameOutcome::SurfaceLost, None)
    }

    /// Puts a new surface (made from the same window) in place of a lost one. The swapchains
    /// of the old surface go first — a swapchain must not outlive its surface, and it cannot be
    /// the `oldSwapchain` of one made for another surface — so this waits for the GPU, the one
    /// wait outside shutdown: a lost surface is rare and presents nothing meanwhile.
    pub fn replace_surface(&mut self, surface: Surface) -> VkResult<()> {
        let format = presentable_format(&self.device, &surface)?;
        if format != self.color_format {
            // The pipelines were built for the old format.
            return Err(VkError::Unsupported(format!(
                "the new surface's format {format:?} differs from the lost one's {:?}",
                self.color_format
            )));
        }
        self.device.wait_idle()?;
        self.retired.clear();
        self.target = None;
        // The old surface is dropped here, after every swapchain made from it.
        self.surface = surface;
        self.surface_lost = false;
        self.needs_recreate = true;
        self.surfaces_replaced += 1;
        log::info!("window surface replaced");
        Ok(())
    }

    /// How many times a lost surface was replaced.
    pub fn surfaces_replaced(&self) -> u32 {
        self.surfaces_replaced
    }

    /// Recreates the swapchain for the surface's current size, retiring the old one.
    /// Returns false while the surface has no area (minimised); the old swapchain is then
    /// kept, to be passed as `oldSwapchain` once the window is restored.
    fn recreate(&mut self) -> VkResult<bool> {
        let old = self.target.as_ref().map(|t| &t.swapchain);
        let Some(swapchain) = Swapchain::new(&self.device, &self.surface, &self.request, old)?
        else {
            return Ok(false);
        };
        if swapchain.format.format != self.color_format {
            return Err(VkError::Unsupported(format!(
                "the surface changed its format from {:?} to {:?}",
                self.color_format, swapchain.format.format
            )));
        }
        // Frames up to frame_number − 1 may still use the old images; it goes when they are done.
        if let Some(old) = self.target.take() {
            self.retired.push(Retired {
                _target: old,
                retired_at: self.frame_number,
            });
        }
        self.target = Some(SwapchainTarget::new(
            &self.device,
            swapchain,
            self.samples,
            self.depth_format,
        )?);
        self.needs_recreate = false;
        self.recreations += 1;
        Ok(true)
    }

    /// Destroys retired swapchains nothing can still use. A swapchain retired before frame F
    /// was last rendered to by frame F − 1 and last presented right after it. When frame n
    /// starts, its slot's fence has shown frames up to n − FRAMES_IN_FLIGHT complete (slots
    /// are waited in order). So at n ≥ F + FRAMES_IN_FLIGHT + 1, frames F − 1, F and F + 1
    /// are done: every command buffer that touched the old attachments has finished, and two
    /// frames that waited on images acquired from the *new* swapchain were submitted after
    /// the old presents on the same queue. (`VK_EXT_swapchain_maintenance1` present fences
    /// would make this exact; without it this is the usual, and validation-clean, rule.)
    fn destroy_finished_retirees(&mut self) {
        let now = self.frame_number;
        self.retired
            .retain(|r| now < r.retired_at + FRAMES_IN_FLIGHT as u64 + 1);
    }

    /// Destroys replaced scenes no frame in flight draws. A scene replaced before frame F was
    /// last drawn by frame F − 1. When frame n starts, its slot's fence has just shown frame
    /// n − FRAMES_IN_FLIGHT complete, and every earlier frame's fence was waited on before it
    /// (slots are waited in order). So at n ≥ F + FRAMES_IN_FLIGHT − 1 frame F − 1 is done and
    /// no command buffer that references the old scene is pending.
    fn destroy_finished_scenes(&mut self) {
        let now = self.frame_number;
        self.retired_scenes
            .retain(|r| now + 1 < r.retired_at + FRAMES_IN_FLIGHT as u64);
    }

    /// A host-visible buffer for one frame of the current extent (made on the first
    /// screenshot, remade when the size changed).
    fn prepare_screenshot_buffer(&mut self) -> VkResult<()> {
        let target = self.target.as_ref().expect("called with a swapchain");
        if !target
            .swapchain
            .usage
            .contains(vk::ImageUsageFlags::TRANSFER_SRC)
        {
            return Err(VkError::Unsupported(
                "the surface cannot copy from swapchain images (no TRANSFER_SRC usage), so no screenshot".into(),
            ));
        }
        let extent = target.extent();
        let size = u64::from(extent.width) * u64::from(extent.height) * 4;
        if self.screenshot.as_ref().map(|b| b.size) != Some(size) {
            // The previous screenshot frame was waited on, so nothing uses the old buffer.
            self.screenshot = Some(Buffer::new(
                &self.device,
                "screenshot",
                size,
                vk::BufferUsageFlags::TRANSFER_DST,
                MemoryLocation::GpuToCpu,
            )?);
        }
        Ok(())
    }

    /// The screenshot buffer as RGBA, top row first (BGRA swapchains are swizzled).
    fn read_screenshot(&self, extent: vk::Extent2D) -> image::RgbaImage {
        let buffer = self
            .screenshot
            .as_ref()
            .expect("made by prepare_screenshot_buffer");
        let mut bytes = buffer.mapped().expect("host-visible").to_vec();
        if matches!(
            self.color_format,
            vk::Format::B8G8R8A8_SRGB | vk::Format::B8G8R8A8_UNORM
        ) {
            for pixel in bytes.chunks_exact_mut(4) {
                pixel.swap(0, 2);
            }
        }
        image::RgbaImage::from_raw(extent.width, extent.height, bytes)
            .expect("buffer sized for the extent")
    }
}

impl Drop for Presenter {
    fn drop(&mut self) {
        // Shutdown only: every frame in flight and every retired swapchain must be finished
        // with before the fields below destroy them.
        // SAFETY: the queue is used only from this thread; waiting has no other precondition.
        unsafe {
            let _ = self.device.raw.device_wait_idle();
        }
    }
}

/// The colour format the swapchain will have on `surface`, checking the device can present to
/// it. The same choice `Swapchain::new` makes, made up front so the pipelines can be built
/// before the first swapchain (the window may start minimised).
fn presentable_format(device: &Device, surface: &Surface) -> VkResult<vk::Format> {
    if !surface.supported_by(device.physical, device.queue_family)? {
        return Err(VkError::Unsupported(format!(
            "{}: its graphics queue cannot present to this window",
            device.info.name
        )));
    }
    Ok(swapchain::choose_format(&surface.formats(device.physical)?)
        .ok_or_else(|| VkError::Unsupported("the surface offers no formats".into()))?
        .format)
}

/// Submits one frame. Waits for the acquired image before colour output (the only stage
/// that touches it; the vertex and tessellation work may start before the image is free),
/// signals `rendered` once colour output (and the transition to `PRESENT_SRC_KHR` chained
/// to it) is done.
///
/// # Safety
/// As [`commands::submit`], for a frame that waits on `acquired` and signals `rendered`.
unsafe fn submit(
    device: &Device,
    cmd: vk::CommandBuffer,
    acquired: vk::Semaphore,
    rendered: vk::Semaphore,
    fence: &Fence,
) -> VkResult<()> {
    let stage = vk::PipelineStageFlags2::COLOR_ATTACHMENT_OUTPUT;
    // SAFETY: the caller's contract.
    unsafe {
        commands::submit(
            device,
            cmd,
            &[(acquired, stage)],
            &[(rendered, stage)],
            Some(fence),
        )
    }
}
