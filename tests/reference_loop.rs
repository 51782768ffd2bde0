//! `tessera bench --reference` compares tessera's frame with a minimal Vulkan loop; the ratio
//! means something only if both draw the same image. The bench reads one frame of each back
//! before timing; this test holds it to "the same pixels" (at most one level apart, from
//! rounding in a different shader) for every configuration it measures, under validation.

#[path = "support/run.rs"]
mod run;

use run::{has_vulkan, tessera};

#[test]
fn reference_loop_draws_tesseras_image() {
    if !has_vulkan() {
        return;
    }
    for msaa in ["1", "4"] {
        let output = tessera()
            .args([
                "bench",
                "--reference",
                "--levels",
                "4,16",
                "--size",
                "96x64",
            ])
            .args(["--msaa", msaa, "--frames", "3"])
            .output()
            .expect("run tessera");
        let stdout = String::from_utf8_lossy(&output.stdout);
        assert!(
            output.status.success(),
            "bench --reference failed: {}",
            String::from_utf8_lossy(&output.stderr)
        );
        // | N | back faces | tessera | reference | ratio | CPU times | CPU ratio | mean / max difference |
        let rows: Vec<Vec<&str>> = stdout
            .lines()
            .filter(|l| l.starts_with("| ") && l.contains('×'))
            .map(|l| l.split('|').map(str::trim).collect())
            .collect();
        assert_eq!(rows.len(), 4, "two levels, drawn and culled: {stdout}");
        for row in &rows {
            let (mean, max) = row[8].split_once(" / ").expect("mean / max");
            let mean: f64 = mean.parse().expect("mean difference");
            let max: u32 = max.parse().expect("max difference");
            assert!(
                mean <= 0.01 && max <= 1,
                "{msaa}x MSAA, N={} {}: the reference differs by mean {mean}, max {max}",
                row[1],
                row[2]
            );
            for time in [row[3], row[4]] {
                assert!(time.parse::<f64>().is_ok_and(|t| t > 0.0), "{stdout}");
            }
        }
    }
}
