//! The command line. `render` is the default subcommand, so a bare `tessera` renders the
//! built-in scene to `tessera.png`.

use clap::{Args, Parser, Subcommand, ValueEnum};
use std::path::PathBuf;

#[derive(Debug, Parser)]
#[command(
    name = "tessera",
    version,
    about = "A Vulkan-native renderer for Bézier patches and surface-space lighting"
)]
#[command(args_conflicts_with_subcommands = true)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Option<Command>,
    /// Arguments of the default `render` subcommand.
    #[command(flatten)]
    pub render: RenderArgs,
    #[command(flatten)]
    pub vulkan: VulkanArgs,
    #[command(flatten)]
    pub limits: LimitArgs,
}

/// What a scene may cost and read (docs/limits.md), for every subcommand.
#[derive(Clone, Debug, Args)]
pub struct LimitArgs {
    /// Most CPU memory scene data may take (meshes, textures, their working copies), e.g. 4G;
    /// also TESSERA_MEMORY_LIMIT. Default 2G.
    #[arg(long, value_name = "SIZE", global = true, value_parser = tessera::scene::budget::parse_bytes)]
    pub memory_limit: Option<u64>,
    /// Let glTF models read buffers and images outside their own directory (absolute paths,
    /// `..`, symbolic links out of it).
    #[arg(long, global = true)]
    pub allow_outside_assets: bool,
}

#[derive(Debug, Subcommand)]
pub enum Command {
    /// Render a scene offscreen to a PNG (the default).
    Render(RenderArgs),
    /// Show a scene in a window (keys: Esc quit, F12 screenshot, space pause, drag/scroll orbit).
    View(ViewArgs),
    /// Print the Vulkan devices and the features and formats tessera uses.
    Info,
    /// Write the CPU-tessellated meshes of a scene as a glTF 2.0 binary (.glb).
    Export(ExportArgs),
    /// Convert an RGB(A) normal map into a two-channel KTX2 (RG8 or BC5) with mips.
    Normalmap(NormalMapArgs),
    /// Compare CPU- and GPU-tessellated teapots: frame time, primitives, geometry memory.
    Bench(BenchArgs),
}

/// Options shared by every subcommand that touches Vulkan.
#[derive(Clone, Debug, Args)]
pub struct VulkanArgs {
    /// Enable the Khronos validation layer (also: TESSERA_VALIDATE=1). Any validation
    /// message then makes tessera exit with an error.
    #[arg(long, global = true)]
    pub validate: bool,
    /// Use the N-th Vulkan device (see `tessera info`) instead of the best one.
    #[arg(long, value_name = "N", global = true)]
    pub device: Option<usize>,
}

#[derive(Clone, Debug, Args)]
pub struct RenderArgs {
    /// Scene file (TOML); the built-in normal-mapped teapot when omitted.
    pub scene: Option<PathBuf>,
    /// Output PNG.
    #[arg(short, long, default_value = "tessera.png")]
    pub output: PathBuf,
    /// Image size, WIDTHxHEIGHT.
    #[arg(long, default_value = "1280x720", value_parser = parse_size)]
    pub size: (u32, u32),
    /// Samples per pixel: 1 (off) or 4.
    #[arg(long, default_value_t = 4, value_parser = parse_msaa)]
    pub msaa: u32,
    /// Time N offscreen frames (no present, no PNG written) and print the frame-time
    /// median, p99 and fps.
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u32).range(1..))]
    pub bench: Option<u32>,
    /// Render the camera flight (`[camera.path]`) as N frames: numbered PNGs in the `-o`
    /// directory, or one animated PNG with `--apng`.
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u32).range(1..=100_000), conflicts_with = "bench")]
    pub frames: Option<u32>,
    /// Frames per second of the animation (its time step, and the APNG's frame delay).
    #[arg(long, default_value_t = 30, value_parser = clap::value_parser!(u16).range(1..=240), requires = "frames")]
    pub fps: u16,
    /// Write the animation as one animated PNG (`-o flight.png`) instead of a directory.
    #[arg(long, requires = "frames")]
    pub apng: bool,
    /// Replace frames already in the `--frames` directory (by default they are left alone and
    /// the run refused).
    #[arg(long, requires = "frames")]
    pub overwrite: bool,
    /// Line overlays drawn over the scene: the camera path and its control polygon (needs a
    /// [camera.path]), patch control nets, tangent frames (T red, B green, N blue).
    #[arg(long, value_enum, value_delimiter = ',', value_name = "LAYERS")]
    pub overlay: Vec<OverlayArg>,
    /// Draw the HUD into the image: `on` the status panel (with the one frame's timing) and
    /// frame graph, `full` the key panel too.
    #[arg(long, value_enum, default_value_t = HudArg::Off, conflicts_with = "frames")]
    pub hud: HudArg,
    /// Testing: print the HUD's rectangles (`hud rect: X Y W H`), which hold every pixel it draws.
    #[arg(long, hide = true)]
    pub hud_rects: bool,
}

#[derive(Clone, Debug, Args)]
pub struct ViewArgs {
    /// Scene file (TOML); the built-in normal-mapped teapot when omitted.
    pub scene: Option<PathBuf>,
    /// Render N frames, then exit (for tests and benchmarks).
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u64).range(1..))]
    pub frames: Option<u64>,
    /// Print the frame-time median and p99, fps, and the CPU time to record and submit a frame.
    #[arg(long)]
    pub bench: bool,
    /// Present mode; FIFO (vsync) is always available, the others only where the surface has them.
    #[arg(long, value_enum, default_value_t = PresentMode::Fifo)]
    pub present: PresentMode,
    /// Initial window size, WIDTHxHEIGHT, in physical pixels.
    #[arg(long, default_value = "1280x720", value_parser = parse_size)]
    pub size: (u32, u32),
    /// Samples per pixel: 1 (off) or 4.
    #[arg(long, default_value_t = 4, value_parser = parse_msaa)]
    pub msaa: u32,
    /// Fly the scene's [camera.path] in SECONDS; without one, fly a ring around the scene
    /// camera's target (a closed C1 Bézier path at constant speed). Space pauses the flight.
    /// A scene with a [camera.path] flies it even without --fly.
    #[arg(long, value_name = "SECONDS", value_parser = parse_period)]
    pub fly: Option<f64>,
    /// Start the flight at SECONDS, paused (space resumes it): the view then shows the frame
    /// `tessera render --frames` renders at that time.
    #[arg(long, value_name = "SECONDS", value_parser = parse_time)]
    pub time: Option<f64>,
    /// Overlays shown from the start (keys P, C, T toggle them): the camera path and its
    /// control polygon (when flying), patch control nets, tangent frames.
    #[arg(long, value_enum, value_delimiter = ',', value_name = "LAYERS")]
    pub overlay: Vec<OverlayArg>,
    /// On exit, write the last frame, read back from the swapchain image, to this PNG.
    #[arg(long, value_name = "PNG")]
    pub screenshot: Option<PathBuf>,
    /// The HUD at the start (H toggles it, F1 the key panel): `on` the status panel and frame
    /// graph, `full` the key panel too, `off` none.
    #[arg(long, value_enum, default_value_t = HudArg::On)]
    pub hud: HudArg,
    /// Testing: at exit, print the last frame's HUD rectangles (`hud rect: X Y W H`).
    #[arg(long, hide = true)]
    pub hud_rects: bool,
    /// Testing: resize the window N times in a scripted storm (1×1, bursts and minimise/restore
    /// included), then exit.
    #[arg(long, value_name = "N", hide = true)]
    pub resize_storm: Option<u32>,
    /// Scripting aid (a real drag and drop cannot be scripted under Xvfb): after FRAMES
    /// presented frames, handle PATH exactly as a file dropped onto the window. Repeatable.
    #[arg(long, value_name = "FRAMES:PATH", value_parser = parse_drop, hide = true)]
    pub drop_after: Vec<(u64, PathBuf)>,
    /// Scripting aid: exit once N reloads or opened files (good or bad) have been handled and
    /// one frame drawn after the last (that frame is `--screenshot`'s).
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u32).range(1..), hide = true)]
    pub exit_after_reloads: Option<u32>,
}

/// `--overlay`: line layers drawn over the scene.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum OverlayArg {
    /// The camera path and its Bézier control polygon.
    Path,
    /// Each patch's control net.
    Nets,
    /// Tangent (red), bitangent (green) and normal (blue) at sample points.
    Frames,
}

/// `--hud`: how much of the heads-up display is drawn.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum HudArg {
    Off,
    /// Frame time and graph, device, swapchain, MSAA, objects, normal maps, tessellation,
    /// wireframe, camera.
    On,
    /// `on` and the key panel.
    Full,
}

/// `--present`: how finished frames reach the screen.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum PresentMode {
    /// Wait for vertical blank; never tears; the frame rate follows the display.
    Fifo,
    /// Replace the queued frame with a newer one at each vertical blank; no tearing, low latency.
    Mailbox,
    /// Present at once; may tear; the frame rate is the renderer's own.
    Immediate,
}

#[derive(Clone, Debug, Args)]
pub struct ExportArgs {
    /// Scene file (TOML); the built-in scene when omitted.
    pub scene: Option<PathBuf>,
    /// Output glTF binary.
    #[arg(short, long, default_value = "tessera.glb")]
    pub output: PathBuf,
}

/// Largest image side accepted before asking the device (whose limit is checked later).
const MAX_SIDE: u32 = 16384;

pub(super) fn parse_size(text: &str) -> Result<(u32, u32), String> {
    let (w, h) = text
        .split_once(['x', 'X'])
        .ok_or_else(|| format!("'{text}' is not WIDTHxHEIGHT (e.g. 1280x720)"))?;
    let side = |s: &str| {
        s.trim()
            .parse::<u32>()
            .map_err(|_| format!("'{text}' is not WIDTHxHEIGHT (e.g. 1280x720)"))
    };
    let (w, h) = (side(w)?, side(h)?);
    if w == 0 || h == 0 || w > MAX_SIDE || h > MAX_SIDE {
        return Err(format!(
            "{w}x{h}: each side must be between 1 and {MAX_SIDE}"
        ));
    }
    Ok((w, h))
}

fn parse_time(text: &str) -> Result<f64, String> {
    match text.parse::<f64>() {
        Ok(seconds) if seconds.is_finite() && seconds >= 0.0 => Ok(seconds),
        _ => Err(format!(
            "'{text}': the time must be a number of seconds >= 0"
        )),
    }
}

fn parse_drop(text: &str) -> Result<(u64, PathBuf), String> {
    let (frames, path) = text
        .split_once(':')
        .ok_or_else(|| format!("'{text}' is not FRAMES:PATH"))?;
    let frames = frames
        .parse::<u64>()
        .map_err(|_| format!("'{frames}': FRAMES must be a whole number of frames"))?;
    Ok((frames, PathBuf::from(path)))
}

fn parse_period(text: &str) -> Result<f64, String> {
    match text.parse::<f64>() {
        Ok(seconds) if seconds.is_finite() && seconds > 0.0 => Ok(seconds),
        _ => Err(format!(
            "'{text}': the flight period must be a number of seconds > 0"
        )),
    }
}

/// The Vulkan sample count of a parsed `--msaa` value (1 or 4).
pub(super) fn sample_count(msaa: u32) -> ash::vk::SampleCountFlags {
    if msaa == 4 {
        ash::vk::SampleCountFlags::TYPE_4
    } else {
        ash::vk::SampleCountFlags::TYPE_1
    }
}

pub(super) fn parse_msaa(text: &str) -> Result<u32, String> {
    match text {
        "1" => Ok(1),
        "4" => Ok(4),
        _ => Err(format!("'{text}': MSAA must be 1 or 4")),
    }
}

/// `tessera normalmap`.
#[derive(Clone, Debug, Args)]
pub struct NormalMapArgs {
    /// Tangent-space normal map (PNG or any RGB(A) format the `image` crate reads).
    pub input: PathBuf,
    /// Output KTX 2.0 file.
    #[arg(short, long)]
    pub output: PathBuf,
    /// GPU storage format.
    #[arg(long, value_enum, default_value_t = KtxFormat::Bc5)]
    pub format: KtxFormat,
    /// Store level 0 only.
    #[arg(long)]
    pub no_mips: bool,
    /// The input is DirectX-style (Y down).
    #[arg(long)]
    pub flip_green: bool,
    /// Slower BC5 search (about 1 Mpix/s) with a joint angular refinement.
    #[arg(long)]
    pub high_quality: bool,
}

/// `--format`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum KtxFormat {
    /// VK_FORMAT_BC5_UNORM_BLOCK: 1 byte per texel.
    Bc5,
    /// VK_FORMAT_R8G8_UNORM: 2 bytes per texel.
    Rg8,
}

/// `tessera bench`.
#[derive(Clone, Debug, Args)]
pub struct BenchArgs {
    /// Image size, WIDTHxHEIGHT.
    #[arg(long, default_value = "1280x720", value_parser = parse_size)]
    pub size: (u32, u32),
    /// Samples per pixel: 1 or 4.
    #[arg(long, default_value_t = 4, value_parser = parse_msaa)]
    pub msaa: u32,
    /// Timed frames per configuration (after 3 warm-up frames).
    #[arg(long, default_value_t = 30, value_parser = clap::value_parser!(u32).range(1..=10_000))]
    pub frames: u32,
    /// Segments per patch edge to compare.
    #[arg(long, value_delimiter = ',', default_value = "8,16,32,64")]
    pub levels: Vec<u32>,
    /// Instead: tessera's frame against the minimal reference loop drawing the same mesh with
    /// the same shading, double-sided and culled, side by side (CPU-tessellated, no normal map).
    #[arg(long)]
    pub reference: bool,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sizes_parse_and_reject() {
        assert_eq!(parse_size("1280x720"), Ok((1280, 720)));
        assert_eq!(parse_size("1x1"), Ok((1, 1)));
        for bad in ["", "1280", "0x10", "10x0", "axb", "-1x5", "99999x10", "12x"] {
            assert!(parse_size(bad).is_err(), "{bad} should be rejected");
        }
    }

    #[test]
    fn msaa_is_one_or_four() {
        assert_eq!(parse_msaa("1"), Ok(1));
        assert_eq!(parse_msaa("4"), Ok(4));
        assert!(parse_msaa("2").is_err());
        assert!(parse_msaa("8").is_err());
    }

    #[test]
    fn bare_invocation_renders_the_default_scene() {
        let cli = Cli::try_parse_from(["tessera"]).unwrap();
        assert!(cli.command.is_none());
        assert_eq!(cli.render.output, PathBuf::from("tessera.png"));
        assert_eq!(cli.render.size, (1280, 720));
        assert_eq!(cli.render.bench, None);
    }

    #[test]
    fn view_takes_frames_bench_and_present() {
        let cli = Cli::try_parse_from([
            "tessera",
            "view",
            "s.toml",
            "--frames",
            "10",
            "--bench",
            "--present",
            "mailbox",
            "--size",
            "64x32",
            "--msaa",
            "1",
        ])
        .unwrap();
        let Some(Command::View(view)) = cli.command else {
            panic!("expected the view subcommand");
        };
        assert_eq!(view.frames, Some(10));
        assert!(view.bench);
        assert_eq!(view.present, PresentMode::Mailbox);
        assert_eq!((view.size, view.msaa), ((64, 32), 1));
        assert!(Cli::try_parse_from(["tessera", "view", "--frames", "0"]).is_err());
        assert!(Cli::try_parse_from(["tessera", "view", "--present", "vsync"]).is_err());
        let cli = Cli::try_parse_from(["tessera", "view", "--overlay", "path,frames"]).unwrap();
        let Some(Command::View(view)) = cli.command else {
            panic!("expected the view subcommand");
        };
        assert_eq!(view.overlay, [OverlayArg::Path, OverlayArg::Frames]);
        assert!(Cli::try_parse_from(["tessera", "view", "--overlay", "wires"]).is_err());
        assert_eq!(parse_period("12.5"), Ok(12.5));
        assert_eq!(parse_time("0"), Ok(0.0));
        assert!(parse_time("-1").is_err() && parse_time("inf").is_err());
        for bad in ["0", "-3", "inf", "NaN", "soon"] {
            assert!(parse_period(bad).is_err(), "{bad} should be rejected");
        }
        assert!(Cli::try_parse_from(["tessera", "render", "--bench", "0"]).is_err());
    }
}
