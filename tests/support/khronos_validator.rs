//! The Khronos glTF-Validator (the `gltf-validator` npm package, found through `NODE_PATH`; .ci/run
//! installs it), run by tests/gltf_validate.js on one file. Shared by the glTF test files (each
//! includes it with `#[path]`), so what the tests write is what a real exporter could write.
#![allow(dead_code)] // each test binary uses a different part of this module

use std::path::Path;

/// Runs the validator on `path` and requires zero errors (and warnings, unless
/// `allow_warnings`). Skipped, saying so, where node or the package is missing, except under CI.
pub fn validate(path: &Path, allow_warnings: bool) {
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/gltf_validate.js");
    let probe = std::process::Command::new("node")
        .args(["-e", "require.resolve('gltf-validator')"])
        .output();
    if !probe.is_ok_and(|o| o.status.success()) {
        // .ci/run installs it: CI must not pass by skipping the validator.
        assert!(
            std::env::var_os("CI").is_none(),
            "CI is set but the glTF-Validator is not installed"
        );
        eprintln!(
            "skipping glTF-Validator: install it with `npm install gltf-validator` and set NODE_PATH to its node_modules"
        );
        return;
    }
    let output = std::process::Command::new("node")
        .arg(script)
        .arg(path)
        .output()
        .expect("run node");
    let report = String::from_utf8_lossy(&output.stdout);
    println!("glTF-Validator on {}: {report}", path.display());
    let clean = if allow_warnings {
        "\"errors\":0,"
    } else {
        "\"errors\":0,\"warnings\":0,"
    };
    assert!(
        output.status.success() && report.contains(clean),
        "glTF-Validator on {}: {report} {}",
        path.display(),
        String::from_utf8_lossy(&output.stderr)
    );
}

/// Writes `bytes` to `path` and validates it, warnings allowed: the crafted test files may use
/// what the validator only warns about (generated tangent space, a skinned node's own transform,
/// an image it cannot decode on purpose).
pub fn write_valid(path: &Path, bytes: &[u8]) {
    std::fs::write(path, bytes).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    validate(path, true);
}
