//! Replays the committed fuzz corpus, `tests/fuzz-corpus/<target>/`, through the same checks the
//! libFuzzer targets run (`tests/support/fuzz_checks.rs`), so every input that once found a crash,
//! hang or out-of-memory (named `crash-…`, `timeout-…`, `oom-…`) and the minimised coverage corpus
//! are re-run by `cargo test`, without libFuzzer or a nightly toolchain. See docs/testing.md, Fuzzing.

#[path = "support/fuzz_checks.rs"]
mod fuzz_checks;

use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::PathBuf;
use std::time::{Duration, Instant};

/// Each input must finish within this (libFuzzer runs use `-timeout=10` on optimised builds;
/// debug test builds are slower, so the bound is looser).
const PER_INPUT: Duration = Duration::from_secs(30);

fn replay(target: &str, check: fn(&[u8])) {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fuzz-corpus")
        .join(target);
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .map(|entry| entry.expect("read corpus entry").path())
        .filter(|path| path.is_file())
        .collect();
    files.sort();
    assert!(
        files.len() >= 3,
        "{}: the corpus should hold the seeds and what fuzzing found",
        dir.display()
    );
    let mut failures = Vec::new();
    for path in &files {
        let data = std::fs::read(path).expect("read corpus file");
        let start = Instant::now();
        // Run every file even after a failure, so one run lists all of them.
        if let Err(panic) = catch_unwind(AssertUnwindSafe(|| check(&data))) {
            let why = panic
                .downcast_ref::<String>()
                .map(String::as_str)
                .or_else(|| panic.downcast_ref::<&str>().copied())
                .unwrap_or("(non-string panic)");
            failures.push(format!("{}: {why}", path.display()));
        }
        let took = start.elapsed();
        if took > PER_INPUT {
            failures.push(format!("{}: took {took:?}", path.display()));
        }
    }
    assert!(
        failures.is_empty(),
        "{} of {} {target} corpus inputs failed:\n{}",
        failures.len(),
        files.len(),
        failures.join("\n")
    );
}

#[test]
fn bpt_corpus() {
    replay("bpt", fuzz_checks::bpt);
}

#[test]
fn scene_corpus() {
    replay("scene", fuzz_checks::scene);
}

#[test]
fn ktx2_corpus() {
    replay("ktx2", fuzz_checks::ktx2);
}

#[test]
fn normal_map_corpus() {
    replay("normal_map", fuzz_checks::normal_map);
}

#[test]
fn gltf_corpus() {
    replay("gltf", fuzz_checks::gltf);
}
