//! The explicit API by hand: one file a Vulkan concept. Knows nothing of teapots.
//!
//! Ownership: every Vulkan object is owned by one Rust value whose `Drop` destroys it.
//! Resources hold an `Arc<Device>`, the device holds an `Arc<Instance>`, so destruction
//! runs resources → allocator → device → debug messenger → instance.

// Every unsafe block says why it holds, and an `unsafe fn`'s body is not one big unsafe
// block: each call it makes on its contract is marked and justified on its own.
#![deny(clippy::undocumented_unsafe_blocks)]
#![deny(unsafe_op_in_unsafe_fn)]

pub mod barrier;
pub mod buffer;
pub mod commands;
pub mod debug;
pub mod descriptors;
pub mod device;
pub mod error;
pub mod fault;
pub mod image;
pub mod instance;
pub mod pipeline;
pub mod pipeline_cache;
pub mod query;
pub mod sampler;
pub mod shader;
pub mod surface;
pub mod swapchain;
pub mod sync;
pub mod texture_upload;

pub use device::{Device, DeviceChoice};
pub use error::{VkError, VkResult};
pub use instance::{Instance, InstanceOptions, ValidationCounter};
