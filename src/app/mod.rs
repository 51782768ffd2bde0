//! The app layer: command line, scene files, export. Everything above `render`.

mod animate_cmd;
pub mod asset_path;
pub mod atomic_file;
mod bench_cmd;
pub mod budget;
pub mod camera_flight;
pub mod cli;
pub(crate) mod cost;
pub mod export;
mod export_cmd;
mod flight;
mod frame_stats;
pub mod gltf_load;
mod gpu;
mod info_cmd;
pub mod input_file;
mod memory;
pub mod normal_source;
mod normalmap_cmd;
mod orbit;
mod overlay_lines;
mod render_bench;
mod render_cmd;
mod resize_storm;
pub mod rust_heap;
pub mod scene;
mod view_cmd;

pub use render_cmd::{prepare, prepare_for_viewer, DeviceSupport};

use cli::{Cli, Command};

/// Runs the parsed command line.
pub fn run(cli: Cli) -> anyhow::Result<()> {
    // Tests make the rare failure paths run on demand (see `vk::fault`).
    crate::vk::fault::install_from_env().map_err(anyhow::Error::msg)?;
    budget::configure(cli.limits.memory_limit).map_err(anyhow::Error::msg)?;
    asset_path::allow_outside(cli.limits.allow_outside_assets);
    match &cli.command {
        None => render(&cli.render, &cli.vulkan),
        Some(Command::Render(args)) => render(args, &cli.vulkan),
        Some(Command::View(args)) => view_cmd::run(args, &cli.vulkan),
        Some(Command::Info) => info_cmd::run(&cli.vulkan),
        Some(Command::Export(args)) => export_cmd::run(args),
        Some(Command::Normalmap(args)) => normalmap_cmd::run(args),
        Some(Command::Bench(args)) => bench_cmd::run(args, &cli.vulkan),
    }
}

/// `render`, or with `--bench N` the timed offscreen frames instead of a PNG.
fn render(args: &cli::RenderArgs, vulkan: &cli::VulkanArgs) -> anyhow::Result<()> {
    match (args.bench, args.frames) {
        (Some(frames), _) => render_bench::run(args, vulkan, frames),
        (None, Some(frames)) => animate_cmd::run(args, vulkan, frames),
        (None, None) => render_cmd::run(args, vulkan),
    }
}
