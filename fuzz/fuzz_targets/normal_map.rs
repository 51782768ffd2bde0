//! libFuzzer target: `cargo fuzz run normal_map` (see README, Fuzzing). The check is shared with
//! tests/fuzz_regressions.rs, which replays tests/fuzz-corpus/normal_map/ without libFuzzer.
#![no_main]

#[path = "../../tests/support/fuzz_checks.rs"]
#[allow(dead_code)] // each target uses one check
mod checks;

libfuzzer_sys::fuzz_target!(|data: &[u8]| checks::normal_map(data));
