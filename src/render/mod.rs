//! Frame logic: scene → GPU resources → command buffers, and the targets frames land in.

// Every unsafe block says why it holds, and an `unsafe fn`'s body is not one big unsafe
// block: each call it makes on its contract is marked and justified on its own.
#![deny(clippy::undocumented_unsafe_blocks)]
#![deny(unsafe_op_in_unsafe_fn)]

pub mod camera;
pub mod colour_pass;
pub mod draw_options;
pub mod frame;
pub mod hud;
pub mod lit_pipeline;
pub mod material;
pub mod mesh;
pub mod mesh_pipeline;
pub mod offscreen;
pub mod overlay;
pub mod pass;
pub mod patch_capture;
pub mod patch_pipeline;
pub mod patches;
pub mod presenter;
pub mod queries;
pub mod readback;
pub mod resolve;
pub mod scene;
pub mod scene_renderer;
pub mod shader_constants;
pub mod swapchain_target;
pub mod target;
pub mod texture_coords;
pub mod uniforms;

pub use camera::{Camera, Projection};
pub use draw_options::DrawOptions;
pub use offscreen::OffscreenRenderer;
pub use patch_pipeline::Levels;
pub use scene::{Geometry, ObjectDesc, SceneDesc};
pub use uniforms::{Alpha, AlphaMode, Light, Material, DIELECTRIC_F0};
