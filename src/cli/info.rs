//! `tessera info`: the devices, and the features and formats tessera relies on.

use super::args::VulkanArgs;
use super::gpu::validation_requested;
use ash::vk;
use tessera::render::resolve::ResolveMethod;
use tessera::render::target;
use tessera::vk::device::list_physical_devices;
use tessera::vk::{Device, DeviceChoice, Instance, InstanceOptions};

fn version(v: u32) -> String {
    format!(
        "{}.{}.{}",
        vk::api_version_major(v),
        vk::api_version_minor(v),
        vk::api_version_patch(v)
    )
}

fn yes_no(b: bool) -> &'static str {
    if b {
        "yes"
    } else {
        "no"
    }
}

pub fn run(args: &VulkanArgs) -> anyhow::Result<()> {
    let instance = Instance::new(&InstanceOptions {
        validation: validation_requested(args),
        extensions: Vec::new(),
    })?;
    let devices = list_physical_devices(&instance)?;
    println!("Vulkan devices:");
    for (_, info) in &devices {
        println!(
            "  [{}] {} ({:?}), Vulkan {}, driver {}{}",
            info.index,
            info.name,
            info.device_type,
            version(info.api_version),
            info.driver,
            if info.has_graphics_queue {
                ""
            } else {
                " (no graphics queue)"
            }
        );
    }
    let device = Device::new(
        &instance,
        args.device.map_or(DeviceChoice::Best, DeviceChoice::Index),
        &[],
    )?;
    println!("using [{}] {}", device.info.index, device.info.name);
    let f = device.features;
    println!("features:");
    println!(
        "  tessellationShader       {}",
        yes_no(f.tessellation_shader)
    );
    println!(
        "  samplerAnisotropy        {}",
        yes_no(f.sampler_anisotropy)
    );
    println!(
        "  fillModeNonSolid         {}",
        yes_no(f.fill_mode_non_solid)
    );
    println!(
        "  pipelineStatisticsQuery  {}",
        yes_no(f.pipeline_statistics_query)
    );
    println!(
        "  textureCompressionBC     {}",
        yes_no(f.texture_compression_bc)
    );
    let limits = &device.limits;
    println!("limits:");
    println!(
        "  maxImageDimension2D      {}",
        limits.max_image_dimension2_d
    );
    println!(
        "  maxTessellationGenerationLevel {}",
        limits.max_tessellation_generation_level
    );
    println!(
        "  maxSamplerAnisotropy     {}",
        limits.max_sampler_anisotropy
    );
    println!(
        "  MSAA (colour & depth)    {:?}",
        limits.framebuffer_color_sample_counts & limits.framebuffer_depth_sample_counts
    );
    // render::resolve says why the two differ by device type.
    let resolve = match ResolveMethod::for_device(&device) {
        ResolveMethod::Attachment => "the pass's resolve attachment",
        ResolveMethod::Shader => "a fragment-shader pass (CPU device)",
    };
    println!("  MSAA resolve             {resolve}");
    println!("formats (optimal tiling):");
    let sampled_linear =
        vk::FormatFeatureFlags::SAMPLED_IMAGE | vk::FormatFeatureFlags::SAMPLED_IMAGE_FILTER_LINEAR;
    for (name, format, needed) in [
        (
            "R8G8_UNORM (normal maps)",
            vk::Format::R8G8_UNORM,
            sampled_linear,
        ),
        (
            "BC5_UNORM_BLOCK (normal maps)",
            vk::Format::BC5_UNORM_BLOCK,
            sampled_linear,
        ),
        (
            "R8G8B8A8_UNORM (normal maps)",
            vk::Format::R8G8B8A8_UNORM,
            sampled_linear,
        ),
        (
            "R8G8B8A8_SRGB (colour target)",
            target::COLOR_FORMAT,
            vk::FormatFeatureFlags::COLOR_ATTACHMENT,
        ),
    ] {
        let has = device
            .format_properties(format)
            .optimal_tiling_features
            .contains(needed);
        println!("  {name:32} {}", yes_no(has));
    }
    println!(
        "  depth attachment                 {:?}",
        target::depth_format(&device)?
    );
    Ok(())
}
