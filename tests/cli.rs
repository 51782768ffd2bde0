//! The binary end to end: the default job, and bad input of every kind giving exit ≠ 0,
//! one clear line on stderr, no panic, and no output file.

#[path = "support/run.rs"]
mod run;

use run::{assert_one_line_error, has_vulkan, scratch, tessera, write};

const CAMERA_AND_LIGHT: &str =
    "[camera]\nposition = [6, -6, 4]\ntarget = [0, 0, 1]\n\n[[light]]\nposition = [5, -5, 8]\n\n";

#[test]
fn default_render_writes_a_png_and_reports_time() {
    if !has_vulkan() {
        return;
    }
    let dir = scratch("default");
    let out = dir.join("teapot.png");
    let output = tessera()
        .args(["-o"])
        .arg(&out)
        .args(["--size", "160x90"])
        .output()
        .expect("run tessera");
    let stdout = String::from_utf8_lossy(&output.stdout);
    assert!(
        output.status.success(),
        "stderr: {}",
        String::from_utf8_lossy(&output.stderr)
    );
    assert!(
        stdout.contains("teapot.png") && stdout.contains(" s"),
        "stdout: {stdout}"
    );
    let image = image::open(&out).expect("a readable PNG").to_rgba8();
    assert_eq!(image.dimensions(), (160, 90));
    let leftovers: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(leftovers.len(), 1, "temporary files left: {leftovers:?}");
}

#[test]
fn scene_file_with_a_bpt_relative_to_it_renders() {
    if !has_vulkan() {
        return;
    }
    let dir = scratch("relative");
    std::fs::create_dir_all(dir.join("models")).unwrap();
    write(
        &dir,
        "models/quad.bpt",
        "1\n1 1\n-1 -1 0\n1 -1 0\n-1 1 0\n1 1 0\n",
    );
    let scene = write(
        &dir,
        "scene.toml",
        format!("{CAMERA_AND_LIGHT}[[object]]\npatches = \"models/quad.bpt\"\ntessellation = 2\n"),
    );
    let out = dir.join("quad.png");
    let output = tessera()
        .arg(&scene)
        .arg("-o")
        .arg(&out)
        .args(["--size", "32x32", "--msaa", "1"])
        .output()
        .unwrap();
    assert!(
        output.status.success(),
        "stderr: {}",
        String::from_utf8_lossy(&output.stderr)
    );
    assert!(out.exists());
}

#[test]
fn missing_vulkan_driver_is_one_line_naming_the_package() {
    let dir = scratch("nodriver");
    let out = dir.join("x.png");
    let output = tessera()
        // Without validation: with it, the loader's own diagnostics are (rightly) relayed too.
        .env_remove("TESSERA_VALIDATE")
        .arg("-o")
        .arg(&out)
        // The loader reads only these manifests: none exists, so no driver is found.
        .env("VK_ICD_FILENAMES", dir.join("none.json"))
        .env("VK_DRIVER_FILES", dir.join("none.json"))
        .output()
        .unwrap();
    assert_one_line_error(&output, &["no Vulkan driver found", "mesa-vulkan-drivers"]);
    assert!(!out.exists());
}

#[test]
fn export_writes_a_glb() {
    let dir = scratch("export");
    let out = dir.join("teapot.glb");
    let output = tessera().args(["export", "-o"]).arg(&out).output().unwrap();
    assert!(
        output.status.success(),
        "stderr: {}",
        String::from_utf8_lossy(&output.stderr)
    );
    let bytes = std::fs::read(&out).unwrap();
    assert_eq!(&bytes[0..4], b"glTF");
}

#[test]
fn normalmap_writes_ktx2_that_the_renderer_loads() {
    let dir = scratch("ktx2");
    let mut source = image::RgbImage::new(20, 12);
    for (x, y, p) in source.enumerate_pixels_mut() {
        *p = image::Rgb([(100 + x * 5) as u8, (110 + y * 6) as u8, 230]);
    }
    source.save(dir.join("tilt.png")).unwrap();
    for (format, extra) in [("bc5", None), ("rg8", Some("--no-mips"))] {
        let out = dir.join(format!("tilt-{format}.ktx2"));
        let mut command = tessera();
        command
            .args(["normalmap"])
            .arg(dir.join("tilt.png"))
            .arg("-o")
            .arg(&out)
            .args(["--format", format]);
        command.args(extra);
        let output = command.output().unwrap();
        assert!(
            output.status.success(),
            "stderr: {}",
            String::from_utf8_lossy(&output.stderr)
        );
        let texture =
            tessera::texture::ktx2_read::read(&std::fs::read(&out).unwrap()).expect("valid KTX2");
        assert_eq!((texture.width, texture.height), (20, 12));
        assert_eq!(texture.levels.len(), if extra.is_some() { 1 } else { 5 });
    }
    if !has_vulkan() {
        return;
    }
    for format in ["bc5", "rg8"] {
        let scene = write(
            &dir,
            "scene.toml",
            format!(
                "{CAMERA_AND_LIGHT}[[object]]\npatches = \"builtin:teapot\"\nnormal_map = \"tilt-{format}.ktx2\"\nnormal_format = \"{format}\"\n"
            ),
        );
        let out = dir.join(format!("ktx2-{format}.png"));
        let output = tessera()
            .arg(&scene)
            .arg("-o")
            .arg(&out)
            .args(["--size", "64x48"])
            .output()
            .unwrap();
        assert!(
            output.status.success(),
            "stderr: {}",
            String::from_utf8_lossy(&output.stderr)
        );
        assert!(out.exists());
    }
}

#[test]
fn normalmap_rejects_bad_input() {
    let dir = scratch("normalmap-bad");
    image::GrayImage::new(8, 8)
        .save(dir.join("grey.png"))
        .unwrap();
    std::fs::write(dir.join("fake.png"), b"not a png").unwrap();
    for (input, args, needles) in [
        ("missing.png", vec![], vec!["missing.png"]),
        ("grey.png", vec![], vec!["grey.png", "RGB"]),
        ("fake.png", vec![], vec!["fake.png"]),
        ("grey.png", vec!["--format", "bc7"], vec!["bc7"]),
    ] {
        let out = dir.join("out.ktx2");
        let output = tessera()
            .arg("normalmap")
            .arg(dir.join(input))
            .arg("-o")
            .arg(&out)
            .args(&args)
            .output()
            .unwrap();
        assert_one_line_error(&output, &needles);
        assert!(!out.exists(), "{input}: output written");
    }
    let output = tessera()
        .arg("normalmap")
        .arg(dir.join("grey.png"))
        .arg("-o")
        .arg(dir.join("x.png"))
        .output()
        .unwrap();
    assert_one_line_error(&output, &[".ktx2"]);
}

#[test]
fn camera_flight_renders_numbered_frames_and_an_apng() {
    let dir = scratch("flight");
    let scene = write(
        &dir,
        "flight.toml",
        "[camera]\nposition = [6, -6, 4]\ntarget = [0, 0, 1.3]\n\n[camera.path]\nkeys = [[7, -5, 3], [5, 6, 4.5], [-6, 5, 2.5]]\nclosed = true\nduration_s = 3\n\n[[light]]\nposition = [-3, -7, 8]\n\n[[object]]\npatches = \"builtin:teapot\"\ntessellation = 4\n",
    );
    // Without a path there is nothing to fly; a missing directory is refused before rendering.
    let no_path = write(
        &dir,
        "still.toml",
        format!("{CAMERA_AND_LIGHT}[[object]]\npatches = \"builtin:teapot\"\n"),
    );
    let output = tessera()
        .arg(&no_path)
        .args(["--frames", "2", "-o"])
        .arg(&dir)
        .output()
        .unwrap();
    assert_one_line_error(&output, &["still.toml", "camera.path"]);
    let output = tessera()
        .arg(&scene)
        .args(["--frames", "2", "-o"])
        .arg(dir.join("nope"))
        .output()
        .unwrap();
    assert_one_line_error(&output, &["nope", "directory"]);
    if !has_vulkan() {
        return;
    }
    let frames = dir.join("frames");
    std::fs::create_dir_all(&frames).unwrap();
    let output = tessera()
        .arg(&scene)
        .args(["--frames", "3", "--fps", "1", "--size", "48x32", "-o"])
        .arg(&frames)
        .output()
        .unwrap();
    assert!(
        output.status.success(),
        "stderr: {}",
        String::from_utf8_lossy(&output.stderr)
    );
    let first = image::open(frames.join("frame_00000.png"))
        .unwrap()
        .to_rgba8();
    let second = image::open(frames.join("frame_00001.png"))
        .unwrap()
        .to_rgba8();
    assert!(frames.join("frame_00002.png").exists());
    assert!(first != second, "the camera did not move between frames");
    let apng = dir.join("flight.png");
    let output = tessera()
        .arg(&scene)
        .args(["--frames", "3", "--apng", "--size", "48x32", "-o"])
        .arg(&apng)
        .output()
        .unwrap();
    assert!(
        output.status.success(),
        "stderr: {}",
        String::from_utf8_lossy(&output.stderr)
    );
    let bytes = std::fs::read(&apng).unwrap();
    // An APNG is a PNG with an acTL chunk announcing the frame count.
    let actl = bytes
        .windows(4)
        .position(|w| w == b"acTL")
        .expect("acTL chunk");
    assert_eq!(
        u32::from_be_bytes(bytes[actl + 4..actl + 8].try_into().unwrap()),
        3
    );
}

#[test]
fn render_draws_overlays_when_asked() {
    if !has_vulkan() {
        return;
    }
    let dir = scratch("overlay");
    let (plain, lined) = (dir.join("plain.png"), dir.join("lined.png"));
    for (out, extra) in [(&plain, None), (&lined, Some("nets,frames"))] {
        let mut command = tessera();
        command.args(["--size", "96x54", "-o"]).arg(out);
        if let Some(layers) = extra {
            command.args(["--overlay", layers]);
        }
        let output = command.output().unwrap();
        assert!(
            output.status.success(),
            "stderr: {}",
            String::from_utf8_lossy(&output.stderr)
        );
    }
    let (a, b) = (
        image::open(&plain).unwrap().to_rgba8(),
        image::open(&lined).unwrap().to_rgba8(),
    );
    let changed = a.pixels().zip(b.pixels()).filter(|(p, q)| p != q).count();
    assert!(changed > 200, "the overlay changed only {changed} pixels");
    let output = tessera()
        .args(["--overlay", "grid", "-o"])
        .arg(dir.join("x.png"))
        .output()
        .unwrap();
    assert_one_line_error(&output, &["grid"]);
}
