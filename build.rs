//! Compiles every GLSL shader in `shaders-glsl/` to SPIR-V with glslang, so the binary
//! embeds its shaders and needs no compiler on PATH at run time.
//!
//! Stage is taken from the extension (`.vert`, `.frag`, `.tesc`, `.tese`); `.glsl` files are
//! include-only (shared code such as the lighting function) and are pulled in with
//! `#include "lighting.glsl"` through `GL_GOOGLE_include_directive`.
//! A GLSL error fails the build and prints glslang's log, which names the file and line.
//!
//! Every shader is compiled with the constants of `src/render/shader_constants.rs` as
//! `#define`s (`MAX_LIGHTS`, `TESSELLATION_OFFSET`), so GLSL and Rust share one value.
//! `patch.tese` is also compiled a second time with `CAPTURE` defined, into
//! `patch.tese.capture.spv`: the variant the shared-edge test reads vertices back through.
//! `mesh.vert`, `patch.tese` and `mesh.frag` are also compiled with `PLAIN_VARYINGS` defined,
//! into `*.plain.spv`: the stages whose interface is the position and normal alone
//! (render::lit_pipeline says why). `mesh.vert` is also compiled with `POINTS` defined, into
//! `mesh.vert.points.spv`: the vertex stage of point lists, which writes the point size.

use glslang::include::{IncludeHandler, IncludeResult, IncludeType};
use glslang::{
    Compiler, CompilerOptions, ShaderInput, ShaderSource, ShaderStage, SourceLanguage,
    SpirvVersion, Target, VulkanVersion,
};
use std::path::{Path, PathBuf};

const SHADER_DIR: &str = "shaders-glsl";
const SHARED_CONSTANTS: &str = "src/render/shader_constants.rs";

/// The `pub const NAME: TYPE = VALUE;` lines of `shader_constants.rs` as (NAME, VALUE).
fn shared_constants() -> Vec<(String, String)> {
    let text = std::fs::read_to_string(SHARED_CONSTANTS).expect("shader_constants.rs exists");
    text.lines()
        .filter_map(|line| line.trim().strip_prefix("pub const "))
        .map(|rest| {
            let (name, rest) = rest.split_once(':').expect("pub const NAME: TYPE = VALUE;");
            let (_, value) = rest.split_once('=').expect("pub const NAME: TYPE = VALUE;");
            let value = value.trim().trim_end_matches(';').trim();
            assert!(
                value.chars().all(|c| c.is_ascii_digit() || c == '_'),
                "{SHARED_CONSTANTS}: {name} must be an integer literal, got {value}"
            );
            (name.trim().to_owned(), value.replace('_', ""))
        })
        .collect()
}

/// Resolves `#include "name"` against `shaders-glsl/`, and tells cargo to rebuild when
/// an included file changes.
struct ShaderIncludes {
    dir: PathBuf,
}

impl IncludeHandler for ShaderIncludes {
    fn include(
        &mut self,
        _ty: IncludeType,
        header_name: &str,
        _includer_name: &str,
        _include_depth: usize,
    ) -> Option<IncludeResult> {
        let path = self.dir.join(header_name);
        let data = std::fs::read_to_string(&path).ok()?;
        println!("cargo:rerun-if-changed={}", path.display());
        Some(IncludeResult {
            name: header_name.to_owned(),
            data,
        })
    }
}

fn stage_of(path: &Path) -> Option<ShaderStage> {
    match path.extension()?.to_str()? {
        "vert" => Some(ShaderStage::Vertex),
        "frag" => Some(ShaderStage::Fragment),
        "tesc" => Some(ShaderStage::TesselationControl),
        "tese" => Some(ShaderStage::TesselationEvaluation),
        _ => None,
    }
}

fn compile(
    compiler: &Compiler,
    path: &Path,
    stage: ShaderStage,
    defines: &[(&str, Option<&str>)],
) -> Result<Vec<u32>, String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let source = ShaderSource::from(text);
    let options = CompilerOptions {
        source_language: SourceLanguage::GLSL,
        target: Target::Vulkan {
            version: VulkanVersion::Vulkan1_3,
            spirv_version: SpirvVersion::SPIRV1_6,
        },
        ..CompilerOptions::default()
    };
    let mut includes = ShaderIncludes {
        dir: PathBuf::from(SHADER_DIR),
    };
    let input = ShaderInput::new(&source, stage, &options, Some(defines), Some(&mut includes))
        .map_err(|e| format!("{}: {e}", path.display()))?;
    let shader = compiler
        .create_shader(input)
        .map_err(|e| format!("{}: {e}", path.display()))?;
    shader
        .compile()
        .map_err(|e| format!("{}: {e}", path.display()))
}

fn main() {
    println!("cargo:rerun-if-changed={SHADER_DIR}");
    println!("cargo:rerun-if-changed={SHARED_CONSTANTS}");
    let constants = shared_constants();
    let defines: Vec<(&str, Option<&str>)> = constants
        .iter()
        .map(|(name, value)| (name.as_str(), Some(value.as_str())))
        .collect();
    let mut capture_defines = defines.clone();
    capture_defines.push(("CAPTURE", Some("1")));
    let mut plain_defines = defines.clone();
    plain_defines.push(("PLAIN_VARYINGS", Some("1")));
    let mut points_defines = defines.clone();
    points_defines.push(("POINTS", Some("1")));
    let out_dir = PathBuf::from(std::env::var_os("OUT_DIR").expect("cargo sets OUT_DIR"));
    let compiler = Compiler::acquire().expect("glslang could not be initialised");

    let mut entries: Vec<PathBuf> = std::fs::read_dir(SHADER_DIR)
        .expect("shaders-glsl/ exists")
        .map(|entry| entry.expect("readable directory entry").path())
        .collect();
    entries.sort();

    let mut failures = Vec::new();
    for path in &entries {
        println!("cargo:rerun-if-changed={}", path.display());
        let Some(stage) = stage_of(path) else {
            continue;
        };
        let name = path.file_name().expect("file name").to_string_lossy();
        let mut variants = vec![(format!("{name}.spv"), &defines)];
        if name == "patch.tese" {
            variants.push((format!("{name}.capture.spv"), &capture_defines));
        }
        if ["mesh.vert", "mesh.frag", "patch.tese"].contains(&name.as_ref()) {
            variants.push((format!("{name}.plain.spv"), &plain_defines));
        }
        if name == "mesh.vert" {
            variants.push((format!("{name}.points.spv"), &points_defines));
        }
        for (output, defines) in variants {
            match compile(compiler, path, stage, defines) {
                Ok(words) => {
                    std::fs::write(out_dir.join(output), bytemuck_words(&words))
                        .expect("write SPIR-V to OUT_DIR");
                }
                Err(message) => failures.push(message),
            }
        }
    }
    if !failures.is_empty() {
        for message in &failures {
            eprintln!("{message}");
        }
        panic!(
            "{} shader(s) failed to compile; glslang's log above names the file and line",
            failures.len()
        );
    }
}

/// SPIR-V words as little-endian bytes (what `vkCreateShaderModule` reads back as u32s).
fn bytemuck_words(words: &[u32]) -> Vec<u8> {
    words.iter().flat_map(|w| w.to_le_bytes()).collect()
}
