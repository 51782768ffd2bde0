//! Bounded by construction: outputs that cannot be redirected or left half-written, and (below)
//! small inputs that would cost gigabytes or minutes refused with one line before the work.
//! Every input is generated here at test time; none is checked in.

#[path = "support/run.rs"]
mod run;

use run::{assert_one_line_error, files_under, has_vulkan, scratch, tessera, write};
use std::os::unix::fs::symlink;
use std::path::Path;

const FLIGHT: &str = "[camera]\nposition = [6, -6, 4]\n\n[camera.path]\nkeys = [[7, -5, 3], [5, 6, 4.5], [-6, 5, 2.5]]\n\n\
     [[light]]\nposition = [-3, -7, 8]\n\n[[object]]\npatches = \"builtin:teapot\"\ntessellation = 3\n";

fn succeeded(output: &std::process::Output) -> bool {
    if !output.status.success() {
        eprintln!("stderr: {}", String::from_utf8_lossy(&output.stderr));
    }
    output.status.success()
}

fn is_png(path: &Path) -> bool {
    image::open(path).is_ok()
}

#[test]
fn a_symlink_planted_at_the_output_is_replaced_not_written_through() {
    if !has_vulkan() {
        return;
    }
    let dir = scratch("planted-link");
    let victim = write(&dir, "victim.txt", "precious\n");
    let out = dir.join("out.png");
    symlink(&victim, &out).unwrap();
    let output = tessera()
        .args(["--size", "32x24", "--msaa", "1", "-o"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(succeeded(&output));
    assert_eq!(std::fs::read_to_string(&victim).unwrap(), "precious\n");
    assert!(std::fs::symlink_metadata(&out).unwrap().is_file());
    assert!(is_png(&out));
    // Nothing else: no temporary file beside it.
    assert_eq!(files_under(&dir), [out.clone(), victim.clone()]);
}

#[test]
fn frames_never_replace_existing_ones_without_overwrite() {
    let dir = scratch("frames-exist");
    let scene = write(&dir, "flight.toml", FLIGHT);
    let frames = dir.join("frames");
    std::fs::create_dir(&frames).unwrap();
    let victim = write(&dir, "victim.txt", "precious\n");
    symlink(&victim, frames.join("frame_00001.png")).unwrap();
    let render = |extra: &[&str]| {
        tessera()
            .arg(&scene)
            .args(["--frames", "3", "--size", "32x24", "--msaa", "1", "-o"])
            .arg(&frames)
            .args(extra)
            .output()
            .unwrap()
    };
    // Refused before any work (so no device is needed to see it), the directory untouched.
    let output = render(&[]);
    assert_one_line_error(&output, &["frame_00001.png", "--overwrite"]);
    assert_eq!(std::fs::read_dir(&frames).unwrap().count(), 1);
    if !has_vulkan() {
        return;
    }
    let output = render(&["--overwrite"]);
    assert!(succeeded(&output));
    assert_eq!(std::fs::read_to_string(&victim).unwrap(), "precious\n");
    for n in 0..3 {
        let frame = frames.join(format!("frame_{n:05}.png"));
        assert!(std::fs::symlink_metadata(&frame).unwrap().is_file());
        assert!(is_png(&frame), "{}", frame.display());
    }
    assert_eq!(std::fs::read_dir(&frames).unwrap().count(), 3);
}

#[test]
fn frames_failing_part_way_leave_nothing_behind() {
    if !has_vulkan() {
        return;
    }
    let dir = scratch("frames-fail");
    let scene = write(&dir, "flight.toml", FLIGHT);
    let frames = dir.join("frames");
    std::fs::create_dir(&frames).unwrap();
    let keep = write(&frames, "notes.txt", "mine\n");
    // The device is lost at the eighth fence wait: several frames are already written by then.
    let output = tessera()
        .env("TESSERA_FAULT", "device-lost@wait:8")
        .arg(&scene)
        .args(["--frames", "6", "--size", "32x24", "--msaa", "1", "-o"])
        .arg(&frames)
        .output()
        .unwrap();
    assert_one_line_error(&output, &["the GPU device was lost"]);
    assert_eq!(files_under(&frames), [keep]);
    assert_eq!(
        std::fs::read_dir(&frames).unwrap().count(),
        1,
        "staging left"
    );
}
