//! The CPU half of the normal-map pipeline: no Vulkan here, so every step is testable without a GPU.
//!
//! Flow: an RGB(A) tangent-space image is decoded into unit vectors ([`normal_map`]), reduced to a
//! mip chain of renormalised averages that keeps each average's length for Toksvig ([`mips`]), stored
//! in two channels ([`rg8`] or [`bc5`], built on the single-channel [`bc4`] block codec) as a
//! [`NormalTexture`], and written to / read from KTX 2.0 ([`ktx2`], [`ktx2_read`]). [`metrics`]
//! measures what the two-channel storage cost in degrees; [`builtin`](mod@builtin) makes analytic test maps.
//!
//! Convention (docs/conventions.md): OpenGL/glTF tangent space, X right (+s), Y up (toward the image top),
//! decode `x = 2r − 1, y = 2g − 1, z = sqrt(max(0, 1 − x² − y²))`, UNORM never sRGB.

pub mod bc4;
pub mod bc5;
mod bc5_joint;
pub mod builtin;
pub mod error;
pub mod ktx2;
pub mod ktx2_read;
mod lanes;
pub mod metrics;
pub mod mips;
pub mod normal_map;
pub mod normal_texture;
mod parallel;
pub mod rg8;

pub use bc5::Bc5Quality;
pub use builtin::{builtin, builtin_bumps, BUILTIN_NAMES};
pub use error::{Ktx2Error, TextureError};
pub use metrics::{angular_error, rg_psnr, AngularStats};
pub use mips::{toksvig_factor, MipChain, MipLevel, RowPyramid};
pub use normal_map::{DecodeOptions, NormalMap};
pub use normal_texture::{NormalFormat, NormalTexture};

/// Rebuilds the unit normal from the two stored channels, exactly as the shader will:
/// `z = sqrt(max(0, 1 − x² − y²))`, then renormalise (x, y may overshoot the unit disc after
/// quantisation, and the renormalisation pulls such texels back onto the sphere's rim).
pub fn rebuild_normal(x: f32, y: f32) -> glam::Vec3 {
    let z = (1.0 - x * x - y * y).max(0.0).sqrt();
    glam::Vec3::new(x, y, z)
        .try_normalize()
        .unwrap_or(glam::Vec3::Z)
}
