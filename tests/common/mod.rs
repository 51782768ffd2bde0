//! Shared by the GPU tests: a validated device, and image comparison that writes the
//! actual and difference images on failure.
#![allow(dead_code)] // each test binary uses a different part of this module

use std::path::PathBuf;
use std::sync::Arc;
use tessera::vk::{Device, DeviceChoice, Instance, InstanceOptions, ValidationCounter, VkError};

/// A device with the validation layer on, and the counter of its messages.
pub struct Gpu {
    pub device: Arc<Device>,
    pub validation: Arc<ValidationCounter>,
}

impl Gpu {
    /// Drops the device (and with it the instance) and asserts validation stayed silent,
    /// leak reports at destruction included.
    pub fn finish(self) {
        let Gpu { device, validation } = self;
        drop(device);
        assert_eq!(
            validation.count(),
            0,
            "validation messages were reported (see the log above)"
        );
    }
}

/// Opens the best device with validation. Without a driver the test is skipped, unless
/// `CI` is set: CI must never pass by skipping GPU tests (docs/testing.md).
pub fn gpu() -> Option<Gpu> {
    let _ = env_logger::builder()
        .is_test(true)
        .filter_level(log::LevelFilter::Warn)
        .try_init();
    let opened = Instance::new(&InstanceOptions {
        validation: true,
        extensions: Vec::new(),
    })
    .and_then(|instance| {
        let validation = instance.validation_counter();
        Device::new(&instance, DeviceChoice::Best, &[]).map(|device| Gpu { device, validation })
    });
    match opened {
        Ok(gpu) => Some(gpu),
        Err(err @ (VkError::NoDriver | VkError::NoDevice(_)))
            if std::env::var_os("CI").is_none() =>
        {
            eprintln!("skipping GPU test: {err}");
            None
        }
        Err(err) => panic!("cannot open a validated Vulkan device: {err}"),
    }
}

/// Where tests write images for people to look at: `target/test-output/`.
pub fn output_dir() -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("target")
        .join("test-output");
    std::fs::create_dir_all(&dir).expect("create target/test-output");
    dir
}

/// How far an image is from a reference.
#[derive(Debug)]
pub struct Difference {
    /// Mean absolute difference over all RGB channels, in 8-bit levels.
    pub mean: f64,
    /// Largest channel difference.
    pub max: u8,
    /// Fraction of pixels whose largest channel difference exceeds `outlier_level`.
    pub outlier_fraction: f64,
}

pub fn compare(
    actual: &image::RgbaImage,
    expected: &image::RgbaImage,
    outlier_level: u8,
) -> (Difference, image::RgbaImage) {
    assert_eq!(
        actual.dimensions(),
        expected.dimensions(),
        "image sizes differ"
    );
    let mut diff_image = image::RgbaImage::new(actual.width(), actual.height());
    let (mut sum, mut max, mut outliers) = (0u64, 0u8, 0u64);
    for ((a, e), d) in actual
        .pixels()
        .zip(expected.pixels())
        .zip(diff_image.pixels_mut())
    {
        let mut pixel_max = 0u8;
        for c in 0..3 {
            let delta = a.0[c].abs_diff(e.0[c]);
            sum += u64::from(delta);
            pixel_max = pixel_max.max(delta);
        }
        max = max.max(pixel_max);
        if pixel_max > outlier_level {
            outliers += 1;
        }
        // Amplified so that small differences are visible.
        let v = pixel_max.saturating_mul(8);
        *d = image::Rgba([v, v, v, 255]);
    }
    let pixels = u64::from(actual.width()) * u64::from(actual.height());
    (
        Difference {
            mean: sum as f64 / (pixels * 3) as f64,
            max,
            outlier_fraction: outliers as f64 / pixels as f64,
        },
        diff_image,
    )
}

/// Saves `actual` and `diff` beside the test output as `NAME.actual.png` / `NAME.diff.png`.
pub fn save_failure_images(
    name: &str,
    actual: &image::RgbaImage,
    diff: &image::RgbaImage,
) -> PathBuf {
    let dir = output_dir();
    actual
        .save(dir.join(format!("{name}.actual.png")))
        .expect("save actual image");
    diff.save(dir.join(format!("{name}.diff.png")))
        .expect("save diff image");
    dir
}

/// sRGB encoding of a linear value (IEC 61966-2-1), what an `_SRGB` target stores.
pub fn linear_to_srgb8(linear: f64) -> u8 {
    let c = linear.clamp(0.0, 1.0);
    let encoded = if c <= 0.003_130_8 {
        12.92 * c
    } else {
        1.055 * c.powf(1.0 / 2.4) - 0.055
    };
    (encoded * 255.0).round() as u8
}

/// sRGB decoding of an 8-bit value (IEC 61966-2-1), to average or compare in linear light.
pub fn srgb_to_linear(c: u8) -> f64 {
    let c = f64::from(c) / 255.0;
    if c <= 0.04045 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}

/// the lighting formula of docs/conventions.md evaluated on the CPU in f64: the one reference every GPU
/// lighting test compares pixels against.
pub struct Shading {
    pub camera: glam::DVec3,
    /// (position, linear colour) per point light.
    pub lights: Vec<(glam::DVec3, glam::DVec3)>,
    pub albedo: glam::DVec3,
    pub specular: f64,
    pub shininess: f64,
    pub ambient: f64,
}

impl Shading {
    /// Linear colour at surface point `p` with unit normal `n`.
    pub fn color(&self, p: glam::DVec3, n: glam::DVec3) -> glam::DVec3 {
        self.color_with_highlight(p, n, glam::DVec3::splat(self.specular))
    }

    /// The same with a coloured highlight, `specular` per channel in place of `self.specular`
    /// (a glTF metal's).
    pub fn color_with_highlight(
        &self,
        p: glam::DVec3,
        n: glam::DVec3,
        specular: glam::DVec3,
    ) -> glam::DVec3 {
        let v = (self.camera - p).normalize();
        let mut c = self.ambient * self.albedo;
        for &(position, color) in &self.lights {
            let l = (position - p).normalize();
            let h = (l + v).normalize();
            let n_dot_l = n.dot(l);
            if n_dot_l >= 0.0 {
                let highlight = specular * n.dot(h).max(0.0).powf(self.shininess);
                c += color * (self.albedo * n_dot_l + highlight);
            }
        }
        c
    }
}
