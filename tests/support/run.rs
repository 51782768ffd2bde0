//! Running the `tessera` binary from tests: a command with validation on, scratch directories,
//! and the assertion every bad-input test makes about how a failure looks.
#![allow(dead_code)] // each test binary uses a different part of this module

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

#[path = "scratch.rs"]
mod scratch_dir;
pub use scratch_dir::ScratchDir;

/// `tessera` with validation on (any validation message, leak reports at device destruction
/// included, makes it fail) and the default log filter, so stderr is what a user would see.
pub fn tessera() -> Command {
    let mut command = Command::new(env!("CARGO_BIN_EXE_tessera"));
    command
        .env("TESSERA_VALIDATE", "1")
        .env_remove("RUST_LOG")
        .env_remove("TESSERA_FAULT");
    command
}

/// Asserts a clean exit: status 0, nothing from the validation layer, no panic; returns stdout.
pub fn assert_clean(output: &Output, what: &str) -> String {
    let stdout = String::from_utf8_lossy(&output.stdout).into_owned();
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(
        output.status.success(),
        "{what} failed ({}); stdout: {stdout}; stderr: {stderr}",
        output.status
    );
    assert!(
        !stderr.contains("Validation") && !stderr.contains("panicked"),
        "{what}: {stderr}"
    );
    stdout
}

/// A fresh, empty directory for one test, unique to this process, removed when dropped.
pub fn scratch(name: &str) -> ScratchDir {
    ScratchDir::new(&format!("test-{name}"))
}

pub fn write(dir: &Path, name: &str, bytes: impl AsRef<[u8]>) -> PathBuf {
    let path = dir.join(name);
    std::fs::write(&path, bytes).expect("write test file");
    path
}

/// Whether `tessera info` finds a Vulkan device. Under CI a missing device is a failure:
/// GPU tests must not be skipped there.
pub fn has_vulkan() -> bool {
    let ok = tessera()
        .arg("info")
        .output()
        .map(|o| o.status.success())
        .unwrap_or(false);
    if !ok && std::env::var_os("CI").is_some() {
        panic!("no Vulkan device, and CI is set: GPU tests must not be skipped");
    }
    if !ok {
        eprintln!("skipping: no Vulkan device (`tessera info` failed)");
    }
    ok
}

/// Asserts the run failed — not by a panic — with exactly one line on stderr (so no
/// validation message either) that contains every `needle`.
pub fn assert_one_line_error(output: &Output, needles: &[&str]) {
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(
        !output.status.success(),
        "expected failure, got success; stderr: {stderr}"
    );
    assert_eq!(
        output.status.code().map(|c| c == 101),
        Some(false),
        "exit code 101 means a panic: {stderr}"
    );
    assert!(!stderr.contains("panicked"), "panic: {stderr}");
    let lines: Vec<_> = stderr.lines().collect();
    assert_eq!(lines.len(), 1, "expected one line on stderr, got: {stderr}");
    for needle in needles {
        assert!(
            lines[0].contains(needle),
            "'{}' does not mention '{needle}'",
            lines[0]
        );
    }
}

/// Every file under `dir`, recursively (what a failed run must not have left behind).
pub fn files_under(dir: &Path) -> Vec<PathBuf> {
    let mut found = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(next) = stack.pop() {
        for entry in std::fs::read_dir(&next).into_iter().flatten().flatten() {
            let path = entry.path();
            if path.is_dir() {
                stack.push(path);
            } else {
                found.push(path);
            }
        }
    }
    found.sort();
    found
}
