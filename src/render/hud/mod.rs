//! The HUD: text and frame-time graphs drawn by hand over the scene, with a pipeline of
//! its own.
//!
//! - `atlas`: the 8×8 bitmap font as a 16 × 8 grid of glyph cells (one image, uploaded once);
//! - `layout`: panels of text and rectangles as instanced quads, and the rectangles covered;
//! - `graph`: the last few hundred frames' CPU and GPU times as two lines;
//! - `status`: the lines the status panel shows, formatted without allocating;
//! - `renderer`: the atlas texture, one descriptor set, the pipeline, per-frame instance
//!   buffers, and the HUD pass recorded after the scene's.
//!
//! A frame's HUD is built on the CPU into a `HudBuilder` (reused, never reallocated), copied
//! into the frame slot's mapped buffer, and drawn with one instanced draw.

pub mod atlas;
pub mod graph;
pub mod layout;
pub mod renderer;
pub mod status;

pub use graph::FrameGraph;
pub use layout::{HudBuilder, HudInstance, Rect};
pub use renderer::HudRenderer;
pub use status::{write_status, HudStatus, Presentation};
