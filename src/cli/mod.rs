//! The `tessera` program above the library: the command line, one file a command, and the
//! desktop viewer. Nothing in the library depends on this; it is where clap and winit live.

mod animate;
pub mod args;
mod bench;
mod export;
mod frame_stats;
mod gpu;
mod hud;
mod info;
mod interrupt;
mod memory;
mod normalmap;
mod overlay_lines;
mod reference_bench;
mod reference_loop;
mod render;
mod render_bench;
mod view;

use args::{Cli, Command};

/// Runs the parsed command line.
pub fn run(cli: Cli) -> anyhow::Result<()> {
    // Tests make the rare failure paths run on demand (see `vk::fault`).
    tessera::vk::fault::install_from_env().map_err(anyhow::Error::msg)?;
    tessera::scene::budget::configure(cli.limits.memory_limit).map_err(anyhow::Error::msg)?;
    tessera::scene::asset_path::allow_outside(cli.limits.allow_outside_assets);
    match &cli.command {
        None => render(&cli.render, &cli.vulkan),
        Some(Command::Render(args)) => render(args, &cli.vulkan),
        Some(Command::View(args)) => view::run(args, &cli.vulkan),
        Some(Command::Info) => info::run(&cli.vulkan),
        Some(Command::Export(args)) => export::run(args),
        Some(Command::Normalmap(args)) => normalmap::run(args),
        Some(Command::Bench(args)) if args.reference => reference_bench::run(args, &cli.vulkan),
        Some(Command::Bench(args)) => bench::run(args, &cli.vulkan),
    }
}

/// `render`, or with `--bench N` the timed offscreen frames instead of a PNG.
fn render(args: &args::RenderArgs, vulkan: &args::VulkanArgs) -> anyhow::Result<()> {
    match (args.bench, args.frames) {
        (Some(frames), _) => render_bench::run(args, vulkan, frames),
        (None, Some(frames)) => animate::run(args, vulkan, frames),
        (None, None) => render::run(args, vulkan),
    }
}
