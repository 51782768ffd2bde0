//! Numbers the shaders and the Rust side must agree on, in one place. `build.rs` reads this
//! file and hands every `pub const` to glslang as a `#define` of the same name, so a shader
//! cannot be compiled against a different value (frame.glsl's `MAX_LIGHTS`, patch.tesc's
//! push-constant offset). Keep each on one line: `pub const NAME: TYPE = INTEGER;`.

/// Most point lights a frame can carry (`FrameUniforms::lights`).
pub const MAX_LIGHTS: usize = 8;

/// Byte offset of the tessellation constants in the patch pipeline's push-constant block:
/// right after the 64 bytes of `MaterialConstants` (checked in `patch_pipeline`); 80 bytes in
/// all, within the 128 every device offers.
pub const TESSELLATION_OFFSET: u32 = 64;

/// The most segments the tessellation shaders cut a patch edge into (patch.tesc's `MAX_LEVEL`):
/// 64, the `maxTessellationGenerationLevel` every device with tessellation shaders offers.
pub const MAX_TESSELLATION_LEVEL: u32 = 64;
