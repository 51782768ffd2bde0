//! tessera: a Vulkan-native, low-level renderer for Bézier patches and surface-space lighting.
//!
//! The library is layered, and each layer uses only those below it (`tests/layering.rs` fails
//! on a `use` that points up):
//!
//! ```text
//! scene    what is drawn, as read from files: scene TOML, glTF, normal maps, camera flights;
//!          `prepare` turns it into the renderer's description once the device is known
//! render   scene description → GPU resources → command buffers; render targets
//! vk       the explicit API by hand: instance, device, memory, buffers, images, pipelines, sync
//! texture  normal-map pipeline (no Vulkan)
//! geometry Bernstein, curves, patches, tessellation, camera paths, .bpt parsing (no Vulkan)
//! ```
//!
//! `rust_heap` (a counting allocator for memory figures) stands beside the layers and uses none.
//! The `tessera` program (command line, viewer) is the binary in `src/main.rs` and `src/cli/`;
//! the library compiles without clap or winit (`default-features = false`).
//!
//! The conventions every layer shares (axes, patch parameterisation, texture coordinates,
//! tangent frames, normal-map decoding, the lighting formula) are in `docs/conventions.md`.

// Every `unsafe` block says why it holds (clippy, run with -D warnings in CI).
#![deny(clippy::undocumented_unsafe_blocks)]

pub mod geometry;
pub mod render;
pub mod rust_heap;
pub mod scene;
pub mod texture;
pub mod vk;
