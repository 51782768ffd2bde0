//! The swapchain frame loop's promise, checked in-process: once warmed up, `Presenter::draw`
//! allocates nothing — on the default scene (GPU patches, normal map, 4× MSAA) with overlay
//! lines and the HUD (its text formatted, its graph and quads rebuilt every frame), in a real window on a private Xvfb, with validation on and silent through shutdown.
//!
//! A plain `main` (`harness = false` in Cargo.toml): winit wants its event loop on the main
//! thread, and the counting global allocator below must see no test-harness threads.

#[path = "support/xvfb.rs"]
mod xvfb;

use ash::vk;
use raw_window_handle::{HasDisplayHandle, HasWindowHandle};
use std::sync::Arc;
use tessera::render::hud::status::STATUS_COLUMNS;
use tessera::render::hud::{write_status, FrameGraph, HudBuilder, HudStatus, Presentation};
use tessera::render::overlay::{LineVertex, OverlayLines, LAYERS};
use tessera::render::presenter::{FrameInput, FrameOutcome, Presenter, PresenterOptions};
use tessera::render::{DrawOptions, SceneDesc};
use tessera::rust_heap::{self, CountingAllocator};
use tessera::scene::Scene;
use tessera::scene::{prepare_for_viewer, DeviceSupport};
use tessera::vk::surface::{required_instance_extensions, Surface};
use tessera::vk::{Device, DeviceChoice, Instance, InstanceOptions, VkError};
use winit::application::ApplicationHandler;
use winit::dpi::PhysicalSize;
use winit::event::WindowEvent;
use winit::event_loop::{ActiveEventLoop, EventLoop};
use winit::window::{Window, WindowId};

/// Counts every allocation and reallocation made through Rust's allocator (the same one the
/// `tessera` binary installs for `--bench`'s memory figures).
#[global_allocator]
static COUNTING: CountingAllocator = CountingAllocator;

fn allocations() -> u64 {
    rust_heap::allocation_calls().expect("the counting allocator is installed")
}

/// Frames before counting: the first ones create the swapchain and touch everything once.
const WARMUP: u32 = 5;
const COUNTED: u32 = 30;

struct Running {
    presenter: Presenter,
    window: Window,
}

struct App {
    device: Arc<Device>,
    desc: SceneDesc,
    running: Option<Running>,
    presented: u32,
    allocations: u64,
    error: Option<String>,
    hud: HudBuilder,
    graph: FrameGraph,
    status: String,
}

impl App {
    fn open(&mut self, event_loop: &ActiveEventLoop) -> Result<(), String> {
        let window = event_loop
            .create_window(
                Window::default_attributes()
                    .with_title("tessera frame_loop test")
                    .with_inner_size(PhysicalSize::new(160, 120)),
            )
            .map_err(|e| e.to_string())?;
        let display = window.display_handle().map_err(|e| e.to_string())?;
        let handle = window.window_handle().map_err(|e| e.to_string())?;
        // SAFETY: `Running` drops the presenter (which owns the surface) before the window.
        let surface =
            unsafe { Surface::new(&self.device.instance, display.as_raw(), handle.as_raw()) }
                .map_err(|e| e.to_string())?;
        let size = window.inner_size();
        let options = PresenterOptions {
            present_mode: vk::PresentModeKHR::FIFO,
            samples: vk::SampleCountFlags::TYPE_4,
            window_extent: vk::Extent2D {
                width: size.width,
                height: size.height,
            },
        };
        let mut presenter = Presenter::new(&self.device, surface, &self.desc, &options)
            .map_err(|e| e.to_string())?;
        // A few overlay lines in every layer, all drawn each frame.
        let mut lines = OverlayLines::default();
        for (i, layer) in lines.layers.iter_mut().enumerate() {
            let z = i as f32;
            layer.push(LineVertex {
                position: [-3.0, 0.0, z],
                color: [1.0, 0.0, 0.0],
            });
            layer.push(LineVertex {
                position: [3.0, 0.0, z],
                color: [0.0, 1.0, 0.0],
            });
        }
        presenter.set_overlay(&lines).map_err(|e| e.to_string())?;
        window.request_redraw();
        self.running = Some(Running { presenter, window });
        Ok(())
    }

    fn frame(&mut self, event_loop: &ActiveEventLoop) -> Result<(), String> {
        let Some(running) = &mut self.running else {
            return Ok(());
        };
        let before = allocations();
        // The HUD rebuilt every frame, as the viewer does: status text, graph, quads.
        let status = HudStatus {
            frame_ms: 16.7,
            cpu_ms: self.presented as f64 * 0.01,
            gpu_ms: running.presenter.gpu_time_ms(),
            device: &self.device.info.name,
            presentation: Presentation::Window {
                present_mode: running.presenter.present_mode(),
                images: running.presenter.swapchain_image_count() as u32,
            },
            extent: running.presenter.extent(),
            msaa: 4,
            draw: DrawOptions::default(),
            camera: self.desc.camera.position,
            flight: Some((self.presented as f64, false)),
        };
        write_status(&mut self.status, &status, &self.desc);
        self.graph.push(status.cpu_ms, status.gpu_ms);
        self.hud.clear();
        let panel = self.hud.text_panel(8, 8, STATUS_COLUMNS, &self.status);
        self.graph
            .draw(&mut self.hud, 8, panel.y + panel.height + 8);
        let input = FrameInput {
            camera: &self.desc.camera,
            lights: &self.desc.lights,
            background: self.desc.background,
            overlays: [true; LAYERS],
            // The most expensive variant: wireframe pipelines and a level override.
            draw: DrawOptions {
                normal_maps: true,
                wireframe: true,
                gpu_levels: Some(12),
                normal_format: Some(tessera::render::material::NormalMapFormat::Rgba8),
            },
            hud: Some(self.hud.instances()),
        };
        let (outcome, _) = running
            .presenter
            .draw(&input, false)
            .map_err(|e| e.to_string())?;
        let allocated = allocations() - before;
        match outcome {
            FrameOutcome::Presented { .. } => self.presented += 1,
            // Xvfb has no window manager to minimise or resize the window behind our back.
            other => return Err(format!("frame {}: {other:?}", self.presented)),
        }
        if self.presented > WARMUP {
            self.allocations += allocated;
        }
        if self.presented >= WARMUP + COUNTED {
            event_loop.exit();
        } else {
            running.window.request_redraw();
        }
        Ok(())
    }
}

impl ApplicationHandler for App {
    fn resumed(&mut self, event_loop: &ActiveEventLoop) {
        if self.running.is_none() && self.error.is_none() {
            if let Err(error) = self.open(event_loop) {
                self.error = Some(error);
                event_loop.exit();
            }
        }
    }

    fn window_event(&mut self, event_loop: &ActiveEventLoop, _: WindowId, event: WindowEvent) {
        match event {
            WindowEvent::RedrawRequested => {
                if let Err(error) = self.frame(event_loop) {
                    self.error = Some(error);
                    event_loop.exit();
                }
            }
            WindowEvent::CloseRequested => event_loop.exit(),
            _ => {}
        }
    }

    fn exiting(&mut self, _: &ActiveEventLoop) {
        self.running = None;
    }
}

fn main() {
    // `cargo test -- --list` and filters come to harness-less tests too; answer the listing.
    let args: Vec<String> = std::env::args().skip(1).collect();
    if args.iter().any(|a| a == "--list") {
        println!("frame_loop: test");
        return;
    }
    // A name filter (`cargo test storm`) that does not match this test skips it, as libtest would.
    let filters: Vec<&String> = args.iter().filter(|a| !a.starts_with('-')).collect();
    if !filters.is_empty() && !filters.iter().any(|f| "frame_loop".contains(f.as_str())) {
        println!("test result: ok. 0 passed; 0 failed; 0 ignored; 0 measured; 1 filtered out");
        return;
    }
    let _ = env_logger::builder()
        .is_test(true)
        .filter_level(log::LevelFilter::Warn)
        .try_init();
    let Some(display) = xvfb::display() else {
        return;
    };
    // Before any other thread exists: the event loop reads these when it is created.
    std::env::set_var("DISPLAY", &display.name);
    std::env::remove_var("WAYLAND_DISPLAY");
    let event_loop = EventLoop::new().expect("an X11 event loop on the test's display");
    let display_handle = event_loop
        .display_handle()
        .expect("display handle")
        .as_raw();
    let instance = match Instance::new(&InstanceOptions {
        validation: true,
        extensions: required_instance_extensions(display_handle).expect("surface extensions"),
    }) {
        Ok(instance) => instance,
        Err(err @ (VkError::NoDriver | VkError::NoDevice(_))) => {
            return xvfb::skip_or_fail::<()>(&err.to_string()).unwrap_or(());
        }
        Err(err) => panic!("cannot create a validated instance: {err}"),
    };
    let validation = instance.validation_counter();
    let device = Device::new(&instance, DeviceChoice::Best, &[ash::khr::swapchain::NAME])
        .expect("a device with VK_KHR_swapchain");
    drop(instance);
    let desc = prepare_for_viewer(&Scene::builtin_default(), DeviceSupport::of(&device))
        .expect("the default scene prepares");

    let mut app = App {
        device,
        desc,
        running: None,
        presented: 0,
        allocations: 0,
        error: None,
        hud: HudBuilder::default(),
        graph: FrameGraph::default(),
        status: String::with_capacity(4096),
    };
    event_loop.run_app(&mut app).expect("the event loop runs");
    let App {
        presented,
        allocations,
        error,
        ..
    } = app; // everything Vulkan is dropped here
    if let Some(error) = error {
        panic!("frame loop failed: {error}");
    }
    assert_eq!(
        validation.count(),
        0,
        "validation messages were reported (see the log above)"
    );
    assert_eq!(presented, WARMUP + COUNTED);
    assert_eq!(
        allocations, 0,
        "Presenter::draw allocated {allocations} time(s) in {COUNTED} steady-state frames"
    );
    println!("frame_loop: {COUNTED} steady-state frames, 0 allocations in Presenter::draw ... ok");
    println!("test result: ok. 1 passed; 0 failed; 0 ignored; 0 measured; 0 filtered out");
}
