//! `tessera render --bench N`: times N offscreen frames on whatever device is present, with
//! validation on, prints its statistics and writes no PNG.

#[path = "support/scratch.rs"]
mod scratch_dir;

use scratch_dir::ScratchDir;
use std::process::Command;

#[test]
fn render_bench_prints_frame_and_cpu_times_and_writes_nothing() {
    let dir = ScratchDir::new("render-bench");
    let output = Command::new(env!("CARGO_BIN_EXE_tessera"))
        .env("TESSERA_VALIDATE", "1")
        .env_remove("RUST_LOG")
        .current_dir(&dir)
        .args(["render", "--bench", "3", "--size", "64x48"])
        .output()
        .expect("run tessera");
    let (stdout, stderr) = (
        String::from_utf8_lossy(&output.stdout),
        String::from_utf8_lossy(&output.stderr),
    );
    if !output.status.success() && stderr.contains("no Vulkan driver") {
        if std::env::var_os("CI").is_some() {
            panic!("no Vulkan device, and CI is set: GPU tests must not be skipped");
        }
        eprintln!("skipping: {stderr}");
        return;
    }
    assert!(
        output.status.success(),
        "stdout: {stdout}; stderr: {stderr}"
    );
    assert!(
        stdout.contains("64x48") && stdout.contains("3 frames"),
        "{stdout}"
    );
    assert!(
        stdout.contains("frame time median") && stdout.contains("fps"),
        "{stdout}"
    );
    assert!(stdout.contains("CPU record + submit median"), "{stdout}");
    let written: Vec<_> = std::fs::read_dir(&dir).unwrap().collect();
    assert!(written.is_empty(), "--bench wrote files: {written:?}");
}
