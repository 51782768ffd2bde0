//! `tessera view`: the scene in a window, through a hand-made swapchain (`render::presenter`).
//!
//! winit drives the loop (`ApplicationHandler`). The loop sleeps in `ControlFlow::Wait`; each
//! presented frame asks for the next redraw, so rendering is continuous while there is
//! something to draw to and stops — without spinning a core — while the window is minimised.
//!
//! Keys: Esc quits; F12 writes a screenshot (the presented swapchain image, read back); space
//! pauses the flight (`[camera.path]` or `--fly`); left-drag orbits and the wheel zooms a free
//! camera; Backspace (or R) returns to the scene camera or the flight; P, C and T toggle the
//! overlays (camera path with its control polygon, patch control nets, tangent frames); N
//! turns normal maps on and off, M cycles their format, W toggles wireframe, + and − step the
//! GPU tessellation level; H shows and hides the HUD, F1 its key panel (`hud`). The title
//! shows the frame time. A fully hidden (occluded) window is not drawn, like a
//! minimised one.
//!
//! Live reload: the scene file and every file it was read from are watched (`file_watch`); a
//! save reloads the scene on another thread (`reload_thread`) and the presenter swaps it in
//! (`Presenter::replace_scene`), the free camera kept where it is. A file that does not load is
//! one line on stderr and the last good scene stays. A file dropped onto the window opens the
//! same way (`dropped`).
//!
//! Validation works as in the headless commands (`gpu::with_device`): any message, leak
//! reports at destruction included, makes the command fail after everything is dropped.

mod dropped;
mod file_watch;
pub mod flight_choice;
pub mod free_camera;
mod hud;
mod keys;
mod reload_thread;
mod reloading;
mod report;
mod resize_storm;
mod viewer_scene;

use crate::cli::args::{PresentMode, ViewArgs, VulkanArgs};
use crate::cli::frame_stats::{ms, FrameTimes, Slowest};
use crate::cli::gpu::validation_requested;
use crate::cli::memory;
use crate::cli::overlay_lines;
use crate::cli::render::{check_output, load_scene};
use anyhow::Context;
use ash::vk;
use free_camera::Orbit;
use raw_window_handle::{HasDisplayHandle, HasWindowHandle};
use reload_thread::Reloader;
use resize_storm::Step;
use std::path::PathBuf;
use std::sync::Arc;
use std::time::{Duration, Instant};
use tessera::render::hud::{HudStatus, Presentation};
use tessera::render::overlay::LAYERS;
use tessera::render::presenter::{FrameInput, FrameOutcome, Presenter, PresenterOptions};
use tessera::render::{Camera, DrawOptions};
use tessera::scene::normal_source::EncodeCache;
use tessera::scene::output_file::{png_bytes, write_atomically};
use tessera::scene::{DeviceSupport, Scene};
use tessera::vk::surface::{required_instance_extensions, Surface};
use tessera::vk::{Device, DeviceChoice, Instance, InstanceOptions};
use viewer_scene::ViewerScene;
use winit::application::ApplicationHandler;
use winit::dpi::{PhysicalPosition, PhysicalSize};
use winit::event::{ElementState, MouseButton, MouseScrollDelta, StartCause, WindowEvent};
use winit::event_loop::{ActiveEventLoop, ControlFlow, EventLoop, EventLoopProxy};
use winit::keyboard::PhysicalKey;
use winit::window::{Window, WindowId};

/// Frames left out of `--bench` statistics: the first ones pay for first-use costs
/// (swapchain creation, shader caches, page faults) that the steady state does not.
const WARMUP_FRAMES: u64 = 5;
/// Most frames the statistics keep (the latest ones); allocated once, up front.
const STATS_CAPACITY: usize = 1 << 16;
/// How often the title's frame time is refreshed.
const TITLE_PERIOD: Duration = Duration::from_millis(500);

pub fn run(args: &ViewArgs, vulkan: &VulkanArgs) -> anyhow::Result<()> {
    if let Some(path) = &args.screenshot {
        check_output(path, "png")?;
    }
    let scene = load_scene(args.scene.as_deref())?;
    let event_loop = EventLoop::with_user_event().build().map_err(|error| {
        // winit's message starts with its own source location; keep the reason only.
        let text = error.to_string();
        let reason = text
            .rsplit(": ")
            .next()
            .unwrap_or(&text)
            .trim_end_matches('.');
        anyhow::anyhow!("cannot open a window: {reason}")
    })?;
    let display = event_loop
        .display_handle()
        .context("the window system gave no display handle")?
        .as_raw();

    // As `gpu::with_device`, plus the surface's instance extensions and the swapchain.
    // The device is chosen once the window exists (`open_window`): only then can it be asked
    // whether it presents to the window's surface.
    let instance = Instance::new(&InstanceOptions {
        validation: validation_requested(vulkan),
        extensions: required_instance_extensions(display)?,
    })?;
    let counter = instance.validation_counter();
    let choice = vulkan
        .device
        .map_or(DeviceChoice::Best, DeviceChoice::Index);
    let wake = event_loop.create_proxy();
    let mut app = ViewApp::new(args.clone(), scene, instance, choice, wake);
    let looped = event_loop.run_app(&mut app);
    // Normally done in `exiting`; here too in case the loop ended another way. The device
    // (held by `Running` and the instance by the app) is destroyed here, before the count.
    app.running = None;
    app.reloader = None;
    let ViewApp { error, report, .. } = app;
    let messages = counter.count();
    if messages > 0 {
        anyhow::bail!("the Vulkan validation layer reported {messages} message(s) (printed above)");
    }
    if let Some(error) = error {
        return Err(error);
    }
    looped.context("the window event loop failed")?;
    print!("{report}");
    Ok(())
}

/// What exists while the window does. Field order is destruction order: the presenter (and
/// with it the surface) goes before the window the surface belongs to; the device, chosen for
/// that surface, after both.
struct Running {
    presenter: Presenter,
    window: Window,
    device: Arc<Device>,
    /// What is drawn: the scene prepared for `device`.
    shown: ViewerScene,
}

/// The scripted resize storm's progress.
struct Storm {
    steps: Vec<Step>,
    next: usize,
    /// The size the current step waits to see presented, and for how many frames it has.
    waiting_for: Option<((u32, u32), u32)>,
    /// When the current minimise ends.
    restore_at: Option<Instant>,
    minimised_wakeups: u32,
    minimises: u32,
    finished: bool,
}

/// The user event that wakes the loop: the reload thread has a result.
struct ReloadDone;

struct ViewApp {
    args: ViewArgs,
    /// The scene as loaded at start, until it is prepared for the device (`open_window`).
    scene: Option<Scene>,
    /// Held until the device is created from it (which then holds it).
    instance: Arc<Instance>,
    device_choice: DeviceChoice,
    running: Option<Running>,
    /// Live reload and dropped files; started with the window.
    reloader: Option<Reloader>,
    wake: EventLoopProxy<ReloadDone>,
    /// Why the last reload or dropped file failed; cleared by the next one that loads.
    reload_error: Option<String>,
    /// Reloads and opened files handled (good or bad), for `--exit-after-reloads`.
    reloads_handled: u32,
    /// When the save (or drop) that the scene swapped in last came from, until its first frame.
    new_scene_since: Option<Instant>,
    /// Save (or drop) to first frame of the new scene, per scene swapped in.
    reload_latencies: Vec<Duration>,
    /// What the scene swapped in last was loaded from, for the line its first frame prints.
    loaded_label: String,
    /// `--drop-after` entries already handled.
    drops_done: usize,
    /// The free camera, from the first drag or scroll until Backspace/R.
    orbit: Option<Orbit>,
    /// Which overlay layers are shown.
    overlays: [bool; LAYERS],
    /// N: normal maps, W: wireframe, +/-: GPU tessellation level.
    draw: DrawOptions,
    dragging: bool,
    cursor: Option<PhysicalPosition<f64>>,
    /// Flight time in seconds; frozen while `paused`.
    clock: f64,
    paused: bool,
    minimised: bool,
    /// Fully hidden (X11 reports this; an iconified window's FIFO present may otherwise
    /// block for vertical blanks that never come). Drawn again once visible.
    occluded: bool,
    screenshot_requested: bool,
    exit_after_screenshot: bool,
    screenshots_written: u32,
    storm: Option<Storm>,
    presented: u64,
    last_frame_at: Option<Instant>,
    frame_times: FrameTimes,
    /// The longest interval between frames and the flight time of the frame drawn in it. With
    /// two frames in flight, the GPU work waited for may be that frame's or the one before.
    slowest: Slowest,
    record_submit: FrameTimes,
    /// Memory at `memory::baseline_frame`: the report's baseline for growth.
    memory_baseline: Option<memory::Usage>,
    title_at: Instant,
    title_frames: u32,
    title: String,
    /// The heads-up display: status, frame graph, keys.
    hud: hud::ViewHud,
    error: Option<anyhow::Error>,
    /// Printed by `run` after validation was checked.
    report: String,
}

impl ViewApp {
    fn new(
        args: ViewArgs,
        scene: Scene,
        instance: Arc<Instance>,
        device_choice: DeviceChoice,
        wake: EventLoopProxy<ReloadDone>,
    ) -> Self {
        let start_time = args.time;
        let hud_mode = args.hud;
        let overlays = overlay_lines::visible_layers(&args.overlay);
        let storm = args.resize_storm.map(|count| Storm {
            steps: resize_storm::steps(count),
            next: 0,
            waiting_for: None,
            restore_at: None,
            minimised_wakeups: 0,
            minimises: 0,
            finished: false,
        });
        Self {
            orbit: None,
            overlays,
            draw: DrawOptions::default(),
            args,
            scene: Some(scene),
            instance,
            device_choice,
            running: None,
            reloader: None,
            wake,
            reload_error: None,
            reloads_handled: 0,
            new_scene_since: None,
            reload_latencies: Vec::new(),
            loaded_label: String::new(),
            drops_done: 0,
            dragging: false,
            cursor: None,
            // `--time`: a fixed moment of the flight, shown until space resumes it.
            clock: start_time.unwrap_or(0.0),
            paused: start_time.is_some(),
            minimised: false,
            occluded: false,
            screenshot_requested: false,
            exit_after_screenshot: false,
            screenshots_written: 0,
            storm,
            presented: 0,
            last_frame_at: None,
            frame_times: FrameTimes::new(STATS_CAPACITY),
            slowest: Slowest::default(),
            record_submit: FrameTimes::new(STATS_CAPACITY),
            memory_baseline: None,
            title_at: Instant::now(),
            title_frames: 0,
            title: String::with_capacity(128),
            hud: hud::ViewHud::new(hud_mode),
            error: None,
            report: String::new(),
        }
    }

    fn fail(&mut self, event_loop: &ActiveEventLoop, error: anyhow::Error) {
        if self.error.is_none() {
            self.error = Some(error);
        }
        event_loop.exit();
    }

    fn open_window(&mut self, event_loop: &ActiveEventLoop) -> anyhow::Result<()> {
        let (width, height) = self.args.size;
        let window = event_loop
            .create_window(
                Window::default_attributes()
                    .with_title("tessera")
                    .with_inner_size(PhysicalSize::new(width, height)),
            )
            .context("cannot create a window")?;
        let surface = surface_for(&self.instance, &window)?;
        let device = Device::new_for_surface(
            &self.instance,
            self.device_choice,
            &[ash::khr::swapchain::NAME],
            &surface,
        )?;
        let label = crate::cli::render::scene_label(self.args.scene.as_deref());
        let scene = self.scene.take().context("the window is opened once")?;
        // The window's first size; a later resize makes the swapchain again and is not refused
        // here (a window cannot be larger than the screen it is on).
        let (width, height) = self.args.size;
        let support = DeviceSupport::of(&device)
            .with_target((width, height), self.args.msaa)
            .context(label.clone())?;
        let mut encoded = EncodeCache::default();
        let mut shown = ViewerScene::new(&scene, &label, support, self.args.fly, &mut encoded)?;
        self.start_reloader(&scene, support, encoded)?;
        drop(scene);
        let size = window.inner_size();
        let options = PresenterOptions {
            present_mode: match self.args.present {
                PresentMode::Fifo => vk::PresentModeKHR::FIFO,
                PresentMode::Mailbox => vk::PresentModeKHR::MAILBOX,
                PresentMode::Immediate => vk::PresentModeKHR::IMMEDIATE,
            },
            samples: crate::cli::args::sample_count(self.args.msaa),
            window_extent: vk::Extent2D {
                width: size.width,
                height: size.height,
            },
        };
        let mut presenter = Presenter::new(&device, surface, &shown.desc, &options)?;
        presenter.set_overlay(&shown.overlay)?;
        // The GPU has the textures; what stays resident of them is the reloader's encodings.
        shown.desc.release_texels();
        crate::cli::memory::return_freed_pages();
        window.request_redraw();
        self.running = Some(Running {
            presenter,
            window,
            device,
            shown,
        });
        Ok(())
    }

    /// A new inner size, from the window system or the storm. 0×0 is a minimised window:
    /// rendering pauses (no redraw is asked for) until a non-zero size arrives.
    fn resized(&mut self, size: PhysicalSize<u32>) {
        let Some(running) = &mut self.running else {
            return;
        };
        running.presenter.resized(vk::Extent2D {
            width: size.width,
            height: size.height,
        });
        self.minimised = size.width == 0 || size.height == 0;
        if self.minimised {
            // The pause is not a frame time.
            self.last_frame_at = None;
        } else {
            running.window.request_redraw();
        }
    }

    /// Whether the frame about to be drawn is the last one.
    fn last_frame(&self) -> bool {
        if let Some(reloads) = self.args.exit_after_reloads {
            if self.reloads_handled >= reloads {
                return true;
            }
        }
        match &self.storm {
            Some(storm) => storm.finished,
            None => self.args.frames.is_some_and(|n| self.presented + 1 >= n),
        }
    }

    fn redraw(&mut self, event_loop: &ActiveEventLoop) -> anyhow::Result<()> {
        if self.minimised || self.occluded || self.running.is_none() {
            return Ok(());
        }
        let now = Instant::now();
        let previous_clock = self.clock;
        if let Some(last) = self.last_frame_at {
            if !self.paused {
                self.clock += (now - last).as_secs_f64();
            }
        }
        let last_frame = self.last_frame();
        let screenshot =
            self.screenshot_requested || (last_frame && self.args.screenshot.is_some());
        let Some(camera) = self.camera() else {
            return Ok(());
        };
        let running = self.running.as_ref().expect("checked above");
        let presenter = &running.presenter;
        let (device, draw, msaa) = (&running.device, self.draw, self.args.msaa);
        let flight = running
            .shown
            .flight
            .as_ref()
            .map(|_| (self.clock, self.paused));
        let hud = self.hud.build(
            now,
            &running.shown.desc,
            presenter.extent(),
            self.reload_error.as_deref(),
            |frame_ms, cpu_ms| HudStatus {
                frame_ms,
                cpu_ms,
                gpu_ms: presenter.gpu_time_ms(),
                device: &device.info.name,
                presentation: Presentation::Window {
                    present_mode: presenter.present_mode(),
                    images: presenter.swapchain_image_count() as u32,
                },
                extent: presenter.extent(),
                msaa,
                draw,
                camera: camera.position,
                flight,
            },
        );
        let running = self.running.as_mut().expect("checked above");
        let input = FrameInput {
            camera: &camera,
            lights: &running.shown.desc.lights,
            background: running.shown.desc.background,
            overlays: self.overlays,
            draw: self.draw,
            hud,
        };
        let (outcome, image) = running.presenter.draw(&input, screenshot)?;
        let record_submit = match outcome {
            FrameOutcome::Presented { record_submit } => record_submit,
            // Nothing to draw to until the window system reports a size again.
            FrameOutcome::Minimised => {
                self.last_frame_at = None;
                return Ok(());
            }
            FrameOutcome::Skipped => {
                running.window.request_redraw();
                return Ok(());
            }
            // The window is still there: make it a new surface and go on drawing.
            FrameOutcome::SurfaceLost => {
                let surface = surface_for(&running.device.instance, &running.window)?;
                running.presenter.replace_surface(surface)?;
                running.window.request_redraw();
                return Ok(());
            }
        };

        self.presented += 1;
        let gpu_ms = running.presenter.gpu_time_ms();
        let interval = self.last_frame_at.map(|last| now - last);
        self.hud.note_frame(interval, record_submit, gpu_ms);
        if let Some(since) = self.new_scene_since.take() {
            let latency = since.elapsed();
            self.reload_latencies.push(latency);
            println!(
                "view: {} on screen {} after the save or drop",
                self.loaded_label,
                ms(latency)
            );
        }
        self.scripted_drops();
        if self.args.bench && self.presented == memory::baseline_frame(self.args.frames) {
            // Once (reading /proc allocates, which the steady state otherwise never does), with
            // the GPU idle so that no submission's transient driver memory is counted: that one
            // frame loses its overlap with the next.
            let device = &self.running.as_ref().expect("checked above").device;
            device.wait_idle()?;
            self.memory_baseline = memory::usage(device);
        }
        if self.presented > WARMUP_FRAMES {
            if let Some(last) = self.last_frame_at {
                self.frame_times.push(now - last);
                self.slowest.note(now - last, previous_clock);
            }
            self.record_submit.push(record_submit);
        }
        self.last_frame_at = Some(now);
        self.update_title(now);

        if let Some(image) = image {
            self.screenshot_requested = false;
            let path = match (
                &self.args.screenshot,
                last_frame || self.exit_after_screenshot,
            ) {
                (Some(path), true) => path.clone(),
                _ => self.next_screenshot_path(),
            };
            png_bytes(&image)
                .and_then(|bytes| write_atomically(&path, &bytes))
                .with_context(|| format!("{}: cannot write the screenshot", path.display()))?;
            println!(
                "wrote {} ({}x{})",
                path.display(),
                image.width(),
                image.height()
            );
            if self.exit_after_screenshot {
                event_loop.exit();
                return Ok(());
            }
        }
        if last_frame {
            event_loop.exit();
            return Ok(());
        }
        self.advance_storm(event_loop);
        if let Some(running) = &self.running {
            if !self.minimised && !self.occluded {
                running.window.request_redraw();
            }
        }
        Ok(())
    }

    /// The camera to draw with: the free camera if the user took over, else the flight's at
    /// the current time, else the scene's.
    /// `None` before the window (and with it the prepared scene) exists.
    fn camera(&self) -> Option<Camera> {
        let shown = &self.running.as_ref()?.shown;
        Some(match (&self.orbit, &shown.flight) {
            (Some(orbit), _) => orbit.camera(),
            (None, Some(flight)) => flight.camera_at(&shown.desc.camera, self.clock),
            (None, None) => shown.desc.camera,
        })
    }

    /// The free camera, made from the camera shown now at the first drag or scroll.
    fn orbit(&mut self) -> Option<&mut Orbit> {
        let shown = self.camera()?;
        Some(self.orbit.get_or_insert_with(|| Orbit::new(shown)))
    }

    /// `tessera-screenshot-N.png` in the working directory, N the first free number.
    fn next_screenshot_path(&mut self) -> PathBuf {
        loop {
            self.screenshots_written += 1;
            let path = PathBuf::from(format!(
                "tessera-screenshot-{}.png",
                self.screenshots_written
            ));
            if !path.exists() {
                return path;
            }
        }
    }

    /// Refreshes the title twice a second with the mean frame time since the last refresh.
    /// The string is reused, so this does not allocate once it has grown to fit.
    fn update_title(&mut self, now: Instant) {
        use std::fmt::Write;
        self.title_frames += 1;
        let elapsed = now - self.title_at;
        if elapsed < TITLE_PERIOD {
            return;
        }
        let Some(running) = &self.running else {
            return;
        };
        let frame = elapsed.as_secs_f64() / f64::from(self.title_frames);
        let extent = running.presenter.extent();
        self.title.clear();
        let _ = write!(
            self.title,
            "tessera — {:.2} ms ({:.0} fps) — {}x{} {:?}{}{}{}",
            frame * 1e3,
            1.0 / frame,
            extent.width,
            extent.height,
            running.presenter.present_mode(),
            if self.orbit.is_some() {
                " — orbit"
            } else {
                ""
            },
            if self.paused { " — paused" } else { "" },
            if self.reload_error.is_some() {
                " — reload failed (see the terminal)"
            } else {
                ""
            },
        );
        running.window.set_title(&self.title);
        self.title_at = now;
        self.title_frames = 0;
    }
}

impl ApplicationHandler<ReloadDone> for ViewApp {
    fn resumed(&mut self, event_loop: &ActiveEventLoop) {
        // Called again after a suspend on some platforms; the window then already exists.
        if self.running.is_some() || self.error.is_some() {
            return;
        }
        event_loop.set_control_flow(ControlFlow::Wait);
        if let Err(error) = self.open_window(event_loop) {
            self.fail(event_loop, error);
        }
    }

    fn user_event(&mut self, _event_loop: &ActiveEventLoop, _: ReloadDone) {
        self.take_loaded();
    }

    fn new_events(&mut self, event_loop: &ActiveEventLoop, cause: StartCause) {
        let Some(storm) = &mut self.storm else {
            return;
        };
        let Some(restore_at) = storm.restore_at else {
            return;
        };
        if Instant::now() >= restore_at {
            self.restore_from_storm(event_loop);
        } else if !matches!(cause, StartCause::Init) {
            // Anything that wakes the loop while nothing is drawn; a spinning loop would
            // count thousands here.
            storm.minimised_wakeups += 1;
        }
    }

    fn window_event(&mut self, event_loop: &ActiveEventLoop, _id: WindowId, event: WindowEvent) {
        match event {
            WindowEvent::CloseRequested => event_loop.exit(),
            WindowEvent::Resized(size) => self.resized(size),
            WindowEvent::Occluded(occluded) => {
                self.occluded = occluded;
                self.last_frame_at = None;
                if let (false, Some(running)) = (occluded, &self.running) {
                    running.window.request_redraw();
                }
            }
            WindowEvent::RedrawRequested => {
                if let Err(error) = self.redraw(event_loop) {
                    self.fail(event_loop, error);
                }
            }
            WindowEvent::KeyboardInput { event, .. }
                if event.state == ElementState::Pressed && !event.repeat =>
            {
                if let PhysicalKey::Code(code) = event.physical_key {
                    self.key(event_loop, code);
                }
            }
            WindowEvent::MouseInput {
                state,
                button: MouseButton::Left,
                ..
            } => self.dragging = state == ElementState::Pressed,
            WindowEvent::CursorMoved { position, .. } => {
                if let (true, Some(last)) = (self.dragging, self.cursor) {
                    if let Some(orbit) = self.orbit() {
                        orbit.drag((position.x - last.x) as f32, (position.y - last.y) as f32);
                    }
                }
                self.cursor = Some(position);
            }
            WindowEvent::CursorLeft { .. } => self.cursor = None,
            WindowEvent::MouseWheel { delta, .. } => {
                if let Some(orbit) = self.orbit() {
                    orbit.zoom(match delta {
                        MouseScrollDelta::LineDelta(_, lines) => lines,
                        MouseScrollDelta::PixelDelta(pixels) => pixels.y as f32 / 40.0,
                    });
                }
            }
            WindowEvent::DroppedFile(path) => self.dropped_file(&path),
            _ => {}
        }
    }

    fn exiting(&mut self, _event_loop: &ActiveEventLoop) {
        self.write_report();
        // Stops the watcher and the reload thread (after a load in progress, if any).
        self.reloader = None;
        // The presenter waits for the GPU, then destroys the swapchain and surface; the
        // window goes after them, while the event loop (and its display connection) lives.
        self.running = None;
    }
}

/// A Vulkan surface for `window`.
fn surface_for(instance: &Arc<Instance>, window: &Window) -> anyhow::Result<Surface> {
    // SAFETY: the surface lives in the presenter, which `Running` drops before the window
    // (or, when no device can present to it, is dropped in `open_window` before the window).
    Ok(unsafe {
        Surface::new(
            instance,
            window.display_handle()?.as_raw(),
            window.window_handle()?.as_raw(),
        )
    }?)
}
