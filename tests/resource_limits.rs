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

// Faults are injected only where `vk::fault` is compiled in (debug builds, or
// `--features fault-injection`); a release `cargo test` has nothing to inject them with.
#[cfg(any(debug_assertions, feature = "fault-injection"))]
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

#[test]
fn ctrl_c_during_frames_stops_cleanly_and_leaves_nothing() {
    if !has_vulkan() {
        return;
    }
    let dir = scratch("frames-sigint");
    let scene = write(&dir, "flight.toml", FLIGHT);
    let frames = dir.join("frames");
    std::fs::create_dir(&frames).unwrap();
    let keep = write(&frames, "notes.txt", "mine\n");
    let child = tessera()
        .arg(&scene)
        .args(["--frames", "5000", "--size", "32x24", "--msaa", "1", "-o"])
        .arg(&frames)
        .stderr(std::process::Stdio::piped())
        .stdout(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    // A frame in the staging directory: the loop (and its handler) is running.
    let started = std::time::Instant::now();
    let staged_frame = || {
        files_under(&frames)
            .iter()
            .any(|p| p.extension().is_some_and(|e| e == "png"))
    };
    while !staged_frame() {
        assert!(started.elapsed().as_secs() < 60, "no frame staged in 60 s");
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    // SAFETY: `child` is our own, not yet waited for: its pid names it.
    assert_eq!(
        unsafe { libc::kill(child.id() as libc::pid_t, libc::SIGINT) },
        0
    );
    let output = child.wait_with_output().unwrap();
    assert_one_line_error(
        &output,
        &["flight.toml", "interrupted after", "of 5000 frames"],
    );
    // The handled signal ends the run as an error, not as a kill.
    assert_eq!(output.status.code(), Some(1));
    assert_eq!(files_under(&frames), [keep], "frames or staging left");
}

// --- The memory and work budgets ---------------------------------------------------------

/// Runs `command` to its end and returns its output with its peak resident memory in bytes: the
/// kernel's high-water mark of the child's resident set (`VmHWM`), as `wait4` reports it.
// wait4 is the wait, in place of `Child::wait` (which would reap the child before its rusage
// could be read).
#[allow(clippy::zombie_processes)]
fn run_measured(command: &mut std::process::Command) -> (std::process::Output, u64) {
    use std::io::Read;
    let mut child = command
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("run tessera");
    let (mut stdout, mut stderr) = (child.stdout.take().unwrap(), child.stderr.take().unwrap());
    let out_thread = std::thread::spawn(move || {
        let mut bytes = Vec::new();
        stdout.read_to_end(&mut bytes).map(|_| bytes)
    });
    let mut err_bytes = Vec::new();
    stderr.read_to_end(&mut err_bytes).unwrap();
    let out_bytes = out_thread.join().unwrap().unwrap();
    let mut status = 0;
    // SAFETY: an all-zero rusage is a valid value of that plain C struct.
    let mut usage: libc::rusage = unsafe { std::mem::zeroed() };
    let pid = child.id() as libc::pid_t;
    // SAFETY: `pid` is our own child, not yet waited for (`child.wait` is never called), and the
    // two pointers are to live locals of the types wait4 writes.
    let waited = unsafe { libc::wait4(pid, &mut status, 0, &mut usage) };
    assert_eq!(waited, pid, "wait4 failed");
    use std::os::unix::process::ExitStatusExt;
    let output = std::process::Output {
        status: std::process::ExitStatus::from_raw(status),
        stdout: out_bytes,
        stderr: err_bytes,
    };
    // ru_maxrss is in KiB on Linux.
    (output, usage.ru_maxrss as u64 * 1024)
}

const MIB: u64 = 1 << 20;

const CAMERA_AND_LIGHT: &str =
    "[camera]\nposition = [6, -6, 4]\ntarget = [0, 0, 1]\n\n[[light]]\nposition = [5, -5, 8]\n\n";

/// A scene of `count` objects, each with the keys `object`.
fn objects(count: usize, object: &str) -> String {
    let mut text = CAMERA_AND_LIGHT.to_string();
    for _ in 0..count {
        text.push_str("[[object]]\n");
        text.push_str(object);
        text.push('\n');
    }
    text
}

/// A `.bpt` of `count` flat bilinear patches side by side.
fn bilinear_patches(count: usize) -> String {
    let mut text = format!("{count}\n");
    for i in 0..count {
        let x = i as f32;
        text.push_str(&format!(
            "1 1\n{x} 0 0\n{} 0 0\n{x} 1 0\n{} 1 0\n",
            x + 1.0,
            x + 1.0
        ));
    }
    text
}

/// Little-endian f32 bytes of `values`.
fn f32_bytes(values: impl IntoIterator<Item = f32>) -> Vec<u8> {
    values.into_iter().flat_map(f32::to_le_bytes).collect()
}

/// A glTF (JSON + `model.bin`) whose one mesh of `vertices` unindexed vertices is instanced by
/// `nodes` nodes.
fn instanced_gltf(dir: &Path, vertices: usize, nodes: usize) {
    let positions = f32_bytes((0..vertices).flat_map(|i| {
        let t = i as f32;
        [t.sin(), t.cos(), (t * 0.37).sin()]
    }));
    let node_list: Vec<String> = (0..nodes)
        .map(|i| format!("{{\"mesh\":0,\"translation\":[{},0,0]}}", i % 64))
        .collect();
    let roots: Vec<String> = (0..nodes).map(|i| i.to_string()).collect();
    let json = format!(
        r#"{{"asset":{{"version":"2.0"}},
"buffers":[{{"byteLength":{len},"uri":"model.bin"}}],
"bufferViews":[{{"buffer":0,"byteLength":{len}}}],
"accessors":[{{"bufferView":0,"componentType":5126,"count":{vertices},"type":"VEC3","min":[-1,-1,-1],"max":[1,1,1]}}],
"meshes":[{{"primitives":[{{"attributes":{{"POSITION":0}}}}]}}],
"nodes":[{}],"scenes":[{{"nodes":[{}]}}],"scene":0}}"#,
        node_list.join(","),
        roots.join(","),
        len = positions.len()
    );
    write(dir, "model.bin", positions);
    write(dir, "model.gltf", json);
}

/// A glTF whose one index accessor (`indices` u8 indices into 256 vertices) is shared by
/// `primitives` primitives of one mesh.
fn shared_indices_gltf(dir: &Path, indices: usize, primitives: usize) {
    let mut bin = f32_bytes((0..256).flat_map(|i| {
        let t = i as f32;
        [t.sin(), t.cos(), t * 0.01]
    }));
    let positions_len = bin.len();
    bin.extend((0..indices).map(|i| (i % 256) as u8));
    let primitive = r#"{"attributes":{"POSITION":0},"indices":1}"#;
    let json = format!(
        r#"{{"asset":{{"version":"2.0"}},
"buffers":[{{"byteLength":{total},"uri":"model.bin"}}],
"bufferViews":[{{"buffer":0,"byteLength":{positions_len}}},{{"buffer":0,"byteOffset":{positions_len},"byteLength":{indices}}}],
"accessors":[{{"bufferView":0,"componentType":5126,"count":256,"type":"VEC3","min":[-1,-1,0],"max":[1,1,3]}},
{{"bufferView":1,"componentType":5121,"count":{indices},"type":"SCALAR"}}],
"meshes":[{{"primitives":[{}]}}],
"nodes":[{{"mesh":0}}],"scenes":[{{"nodes":[0]}}],"scene":0}}"#,
        vec![primitive; primitives].join(","),
        total = bin.len()
    );
    write(dir, "model.bin", bin);
    write(dir, "model.gltf", json);
}

/// Bits written least significant first, as deflate packs them.
struct BitWriter {
    bytes: Vec<u8>,
    bit: u32,
    pending: u64,
}

impl BitWriter {
    fn bits(&mut self, value: u32, count: u32) {
        self.pending |= u64::from(value) << self.bit;
        self.bit += count;
        while self.bit >= 8 {
            self.bytes.push(self.pending as u8);
            self.pending >>= 8;
            self.bit -= 8;
        }
    }

    /// The bytes, the last one padded with zero bits.
    fn finish(mut self) -> Vec<u8> {
        if self.bit > 0 {
            self.bytes.push(self.pending as u8);
        }
        self.bytes
    }

    /// A Huffman code: its bits go most significant first.
    fn code(&mut self, code: u32, count: u32) {
        let reversed = code.reverse_bits() >> (32 - count);
        self.bits(reversed, count);
    }

    /// A literal byte in deflate's fixed Huffman code.
    fn literal(&mut self, byte: u8) {
        match byte {
            0..=143 => self.code(0x30 + u32::from(byte), 8),
            _ => self.code(0x190 + u32::from(byte) - 144, 9),
        }
    }

    /// A length code (3..=258) with its extra bits.
    fn length(&mut self, length: u32) {
        const BASE: [u32; 29] = [
            3, 4, 5, 6, 7, 8, 9, 10, 11, 13, 15, 17, 19, 23, 27, 31, 35, 43, 51, 59, 67, 83, 99,
            115, 131, 163, 195, 227, 258,
        ];
        const EXTRA: [u32; 29] = [
            0, 0, 0, 0, 0, 0, 0, 0, 1, 1, 1, 1, 2, 2, 2, 2, 3, 3, 3, 3, 4, 4, 4, 4, 5, 5, 5, 5, 0,
        ];
        let i = BASE.iter().rposition(|&b| b <= length).unwrap();
        let symbol = 257 + i as u32;
        if symbol < 280 {
            self.code(symbol - 256, 7);
        } else {
            self.code(0xC0 + symbol - 280, 8);
        }
        self.bits(length - BASE[i], EXTRA[i]);
    }

    /// `count` bytes copied from `distance` (1 or 3) back, in matches of at most 258.
    fn repeat(&mut self, mut count: u32, distance: u32) {
        // Distance codes 0 and 2 are distances 1 and 3, five bits, no extra bits.
        let distance_code = if distance == 1 { 0 } else { 2 };
        while count > 0 {
            let run = match count {
                0..=258 => count,
                // Never leave a tail too short for a match.
                259..=260 => count - 3,
                _ => 258,
            };
            if run < 3 {
                for _ in 0..run {
                    self.literal(0);
                }
            } else {
                self.length(run);
                self.code(distance_code, 5);
            }
            count -= run;
        }
    }
}

fn crc32(data: &[u8]) -> u32 {
    let mut table = [0u32; 256];
    for (n, entry) in table.iter_mut().enumerate() {
        let mut c = n as u32;
        for _ in 0..8 {
            c = if c & 1 != 0 {
                0xEDB8_8320 ^ (c >> 1)
            } else {
                c >> 1
            };
        }
        *entry = c;
    }
    !data.iter().fold(!0u32, |c, &b| {
        table[((c ^ u32::from(b)) & 0xFF) as usize] ^ (c >> 8)
    })
}

/// A `side × side` RGB PNG of the flat normal (128, 128, 255), a few megabytes that decode to
/// 0.75 GiB: deflated by hand (fixed Huffman codes; each row after the first filtered "Up", so
/// all zeros), as no encoder in a debug build would compress 805 MB in reasonable time.
fn flat_normal_png(side: u32) -> Vec<u8> {
    let row_bytes = 3 * side;
    let mut deflate = BitWriter {
        bytes: vec![0x78, 0x01],
        bit: 0,
        pending: 0,
    };
    deflate.bits(1, 1); // the last block
    deflate.bits(1, 2); // fixed Huffman codes
                        // Row 0: filter None, then the pixel, then the pixel repeated (distance 3).
    for byte in [0, 128, 128, 255] {
        deflate.literal(byte);
    }
    deflate.repeat(row_bytes - 3, 3);
    // Adler-32 of the uncompressed stream, in closed form per all-zero run.
    const MOD: u64 = 65521;
    let (mut a, mut b) = (1u64, 0u64);
    let add = |byte: u64, a: &mut u64, b: &mut u64| {
        *a = (*a + byte) % MOD;
        *b = (*b + *a) % MOD;
    };
    add(0, &mut a, &mut b);
    for x in 0..row_bytes {
        add([128, 128, 255][(x % 3) as usize], &mut a, &mut b);
    }
    for _ in 1..side {
        // Filter Up, then zeros: identical rows differ by nothing.
        deflate.literal(2);
        deflate.literal(0);
        deflate.repeat(row_bytes - 1, 1);
        add(2, &mut a, &mut b);
        b = (b + u64::from(row_bytes) * a) % MOD;
    }
    deflate.code(0, 7); // end of block
    let mut zlib = deflate.finish();
    zlib.extend(((b << 16 | a) as u32).to_be_bytes());

    let mut png = b"\x89PNG\r\n\x1a\n".to_vec();
    let mut chunk = |kind: &[u8], data: &[u8]| {
        png.extend((data.len() as u32).to_be_bytes());
        let typed = [kind, data].concat();
        png.extend(&typed);
        png.extend(crc32(&typed).to_be_bytes());
    };
    let mut header = Vec::new();
    header.extend(side.to_be_bytes());
    header.extend(side.to_be_bytes());
    header.extend([8, 2, 0, 0, 0]); // 8-bit RGB, deflate, adaptive filters, no interlace
    chunk(b"IHDR", &header);
    chunk(b"IDAT", &zlib);
    chunk(b"IEND", &[]);
    png
}

#[test]
fn the_hand_deflated_png_decodes_to_the_flat_normal() {
    let png = flat_normal_png(64);
    let image = image::load_from_memory(&png).expect("decodes").to_rgb8();
    assert_eq!(image.dimensions(), (64, 64));
    assert!(image.pixels().all(|p| p.0 == [128, 128, 255]));
    // The big one is small on disk.
    assert!(flat_normal_png(16384).len() < 8 << 20);
}

/// One input from the issue's table, its files generated in a scratch directory.
struct Bomb {
    label: &'static str,
    files: Vec<(&'static str, Vec<u8>)>,
    gltf: Option<fn(&Path)>,
    args: Vec<&'static str>,
    env_limit: Option<&'static str>,
    /// Other variables: a stated device heap, a frame-time limit.
    env: &'static [(&'static str, &'static str)],
    /// Seconds the refusal may take (generous: a debug build on two shared cores).
    seconds_under: f64,
    /// Words the one error line must contain.
    needles: Vec<&'static str>,
    /// Peak resident memory the run must stay under.
    peak_under: u64,
    /// Reaching the check needs a Vulkan device (it is made in `prepare`).
    gpu: bool,
}

fn bombs() -> Vec<Bomb> {
    let scene = |text: String| vec![("scene.toml", text.into_bytes())];
    let render = vec![
        "scene.toml",
        "--size",
        "32x24",
        "--msaa",
        "1",
        "-o",
        "out.png",
    ];
    vec![
        Bomb {
            label: "40 teapots at tessellation 256 on the CPU (512M from the environment)",
            files: scene(objects(
                40,
                "patches = \"builtin:teapot\"\ntessellation = 256\nevaluate = \"cpu\"",
            )),
            gltf: None,
            args: render.clone(),
            env_limit: Some("512M"),
            env: &[],
            // Every object's cost is counted before the first is tessellated (9 s before).
            seconds_under: 3.0,
            needles: vec![
                "scene.toml",
                "object",
                "tessellation 256",
                "the limit is 512 MiB",
                "evaluate = \"gpu\"",
            ],
            peak_under: 512 * MIB + 400 * MIB,
            gpu: true,
        },
        Bomb {
            label: "3,000 bilinear patches at 256 (default limit)",
            files: vec![
                (
                    "scene.toml",
                    objects(1, "patches = \"flat.bpt\"\ntessellation = 256").into_bytes(),
                ),
                ("flat.bpt", bilinear_patches(3000).into_bytes()),
            ],
            gltf: None,
            args: render.clone(),
            env_limit: None,
            env: &[],
            seconds_under: 60.0,
            needles: vec![
                "scene.toml",
                "tessellation 256 of 3000 patches",
                "GiB",
                "the limit is 2 GiB",
            ],
            peak_under: 400 * MIB,
            gpu: true,
        },
        Bomb {
            label: "2,000 teapots at 256 on the GPU path",
            files: scene(objects(
                2000,
                "patches = \"builtin:teapot\"\ntessellation = 256\nevaluate = \"gpu\"",
            )),
            gltf: None,
            args: render.clone(),
            env_limit: None,
            env: &[],
            seconds_under: 60.0,
            // A GPU refuses it by its triangle limit, a CPU device by the frame-time estimate.
            needles: vec![
                "scene.toml",
                "tessellation 256 (drawn at 64) of 32 patches",
                "a frame",
            ],
            peak_under: 600 * MIB,
            gpu: true,
        },
        Bomb {
            label: "a flat 16384x16384 normal map (5 MB)",
            files: vec![
                (
                    "scene.toml",
                    objects(1, "patches = \"builtin:teapot\"\nnormal_map = \"flat.png\"")
                        .into_bytes(),
                ),
                ("flat.png", flat_normal_png(16384)),
            ],
            gltf: None,
            args: render.clone(),
            env_limit: None,
            env: &[],
            seconds_under: 60.0,
            needles: vec![
                "scene.toml",
                "flat.png",
                "16384x16384",
                "GiB",
                "the limit is 2 GiB",
            ],
            peak_under: 200 * MIB,
            gpu: false,
        },
        Bomb {
            label: "a 4,095-vertex glTF mesh instanced 16,384 times (256M)",
            files: scene(objects(1, "gltf = \"model.gltf\"")),
            gltf: Some(|dir| instanced_gltf(dir, 4095, 16384)),
            args: [render.clone(), vec!["--memory-limit", "256M"]].concat(),
            env_limit: None,
            env: &[],
            seconds_under: 60.0,
            needles: vec![
                "scene.toml",
                "model.gltf",
                "4095 vertices",
                "the limit is 256 MiB",
            ],
            peak_under: 256 * MIB + 300 * MIB,
            gpu: false,
        },
        Bomb {
            label: "a 1M-entry index accessor shared by 1,024 primitives (512M)",
            files: scene(objects(1, "gltf = \"model.gltf\"")),
            gltf: Some(|dir| shared_indices_gltf(dir, 999_999, 1024)),
            args: [render.clone(), vec!["--memory-limit", "512M"]].concat(),
            env_limit: None,
            env: &[],
            seconds_under: 60.0,
            needles: vec![
                "scene.toml",
                "model.gltf",
                "999999 indices",
                "the limit is 512 MiB",
            ],
            peak_under: 512 * MIB + 300 * MIB,
            gpu: false,
        },
        Bomb {
            label:
                "a teapot at 128 on the CPU (15 MiB of packed vertices) with a 12 MiB device heap",
            files: scene(objects(
                1,
                "patches = \"builtin:teapot\"\ntessellation = 128\nevaluate = \"cpu\"",
            )),
            gltf: None,
            args: render.clone(),
            env_limit: None,
            env: &[("TESSERA_DEVICE_HEAP_LIMIT", "12M")],
            seconds_under: 3.0,
            needles: vec![
                "scene.toml",
                "object 'object0'",
                "tessellation 128 of 32 patches needs 15 MiB of device memory",
                "the device's heap is 12 MiB",
            ],
            peak_under: 200 * MIB,
            gpu: true,
        },
        Bomb {
            label: "a 16384x16384 target at 4x on a 1 GiB device heap",
            files: scene(objects(1, "patches = \"builtin:teapot\"\ntessellation = 2")),
            gltf: None,
            args: vec![
                "scene.toml",
                "--size",
                "16384x16384",
                "--msaa",
                "4",
                "-o",
                "out.png",
            ],
            env_limit: None,
            env: &[("TESSERA_DEVICE_HEAP_LIMIT", "1G")],
            seconds_under: 3.0,
            needles: vec![
                "scene.toml",
                "the 16384x16384 render target at 4x MSAA needs 10 GiB of device memory",
                "the device's heap is 1 GiB",
            ],
            peak_under: 200 * MIB,
            gpu: true,
        },
        Bomb {
            label: "bench --reference with a target over a 16 MiB device heap",
            files: scene(objects(1, "patches = \"builtin:teapot\"\ntessellation = 2")),
            gltf: None,
            args: vec![
                "bench",
                "--reference",
                "--size",
                "1024x1024",
                "--levels",
                "8",
                "--frames",
                "1",
            ],
            env_limit: None,
            env: &[("TESSERA_DEVICE_HEAP_LIMIT", "16M")],
            seconds_under: 3.0,
            needles: vec![
                "the 1024x1024 render target at 4x MSAA needs 40 MiB of device memory",
                "the device's heap is 16 MiB",
            ],
            peak_under: 200 * MIB,
            gpu: true,
        },
        Bomb {
            label: "3 teapots at 256 on the CPU against a 10 s frame",
            files: scene(objects(
                3,
                "patches = \"builtin:teapot\"\ntessellation = 256\nevaluate = \"cpu\"",
            )),
            gltf: None,
            args: render.clone(),
            env_limit: None,
            env: &[("TESSERA_FRAME_TIME_LIMIT", "10")],
            seconds_under: 3.0,
            needles: vec![
                "scene.toml",
                "tessellation 256 of 32 patches brings the scene to 12.6 M triangles",
                "a frame on a CPU device",
                "the limit is 10 s (TESSERA_FRAME_TIME_LIMIT raises it)",
            ],
            peak_under: 600 * MIB,
            gpu: true,
        },
    ]
}

#[test]
fn inputs_that_would_cost_gigabytes_or_minutes_are_refused_in_one_line() {
    let vulkan = has_vulkan();
    for (i, bomb) in bombs().into_iter().enumerate() {
        if bomb.gpu && !vulkan {
            continue;
        }
        let dir = scratch(&format!("bomb-{i}"));
        for (name, bytes) in &bomb.files {
            write(&dir, name, bytes);
        }
        if let Some(make) = bomb.gltf {
            make(&dir);
        }
        let before = files_under(&dir);
        let mut command = tessera();
        command.args(&bomb.args).current_dir(&dir);
        match bomb.env_limit {
            Some(limit) => command.env("TESSERA_MEMORY_LIMIT", limit),
            None => command.env_remove("TESSERA_MEMORY_LIMIT"),
        };
        for variable in ["TESSERA_DEVICE_HEAP_LIMIT", "TESSERA_FRAME_TIME_LIMIT"] {
            command.env_remove(variable);
        }
        command.envs(bomb.env.iter().copied());
        let started = std::time::Instant::now();
        let (output, peak) = run_measured(&mut command);
        let seconds = started.elapsed().as_secs_f64();
        println!(
            "{}: {:.1} s, peak {} MiB: {}",
            bomb.label,
            seconds,
            peak / MIB,
            String::from_utf8_lossy(&output.stderr).trim()
        );
        assert_one_line_error(&output, &bomb.needles);
        assert!(
            peak < bomb.peak_under,
            "{}: peak resident {} MiB, over {} MiB",
            bomb.label,
            peak / MIB,
            bomb.peak_under / MIB
        );
        assert!(
            seconds < bomb.seconds_under,
            "{}: refused after {seconds:.1} s, over {} s",
            bomb.label,
            bomb.seconds_under
        );
        assert_eq!(files_under(&dir), before, "{}: files changed", bomb.label);
    }
}

#[test]
fn objects_sharing_a_built_in_map_share_its_decoding_and_draw_the_same() {
    if !has_vulkan() {
        return;
    }
    let dir = scratch("shared-bumps");
    let object = "patches = \"builtin:teapot\"\ntessellation = 2\nnormal_map = \"builtin:bumps\"";
    let mut peaks = Vec::new();
    let mut images = Vec::new();
    for count in [1, 300] {
        let scene = write(&dir, &format!("s{count}.toml"), objects(count, object));
        let out = dir.join(format!("s{count}.png"));
        let (output, peak) = run_measured(
            tessera()
                .arg(&scene)
                .args(["--size", "48x32", "--msaa", "1", "-o"])
                .arg(&out),
        );
        assert!(succeeded(&output));
        println!(
            "{count} objects with builtin:bumps: peak {} MiB",
            peak / MIB
        );
        peaks.push(peak);
        images.push(image::open(&out).unwrap().to_rgba8());
    }
    // The same teapot drawn 300 times over itself is the one teapot.
    assert!(images[0] == images[1], "300 copies drew something else");
    // The objects share one decoded chain (5.3 MiB each would be 1.6 GiB for 300) and one
    // encoding; what grows with the count is each object's mesh and material set.
    assert!(
        peaks[1] < peaks[0] + 1024 * MIB,
        "300 objects took {} MiB more than one",
        (peaks[1] - peaks[0]) / MIB
    );
}

#[test]
fn an_animated_png_streams_its_frames_instead_of_holding_them() {
    if !has_vulkan() {
        return;
    }
    let dir = scratch("apng-stream");
    let scene = write(&dir, "flight.toml", FLIGHT);
    let (width, height) = (320u64, 240u64);
    let peak_for = |frames: &str| {
        let out = dir.join(format!("f{frames}.png"));
        let (output, peak) = run_measured(
            tessera()
                .arg(&scene)
                .args([
                    "--frames", frames, "--apng", "--size", "320x240", "--msaa", "1", "-o",
                ])
                .arg(&out),
        );
        assert!(succeeded(&output));
        let decoder =
            png::Decoder::new(std::io::BufReader::new(std::fs::File::open(&out).unwrap()));
        let reader = decoder.read_info().unwrap();
        assert_eq!(
            reader.info().animation_control().map(|a| a.num_frames),
            Some(frames.parse().unwrap())
        );
        peak
    };
    let few = peak_for("4");
    let many = peak_for("60");
    // Holding every frame would add 56 × 300 KiB = 16 MiB; streaming adds nothing per frame.
    let held = 56 * width * height * 4;
    println!(
        "apng peaks: 4 frames {} MiB, 60 frames {} MiB",
        few / MIB,
        many / MIB
    );
    assert!(
        many < few + held / 2,
        "60 frames peaked {} KiB above 4",
        (many.saturating_sub(few)) / 1024
    );
}

// --- glTF URIs stay inside the model's directory ------------------------------------------

/// A one-triangle glTF in `dir/model.gltf` whose buffer is `buffer_uri` (holding what
/// [`triangle_bin`] writes) and, with `image_uri`, a base colour texture from that URI.
fn triangle_gltf(dir: &Path, buffer_uri: &str, image_uri: Option<&str>) {
    let material = match image_uri {
        Some(uri) => format!(
            r#","materials":[{{"pbrMetallicRoughness":{{"baseColorTexture":{{"index":0}}}}}}],
"textures":[{{"source":0}}],"images":[{{"uri":"{uri}"}}]"#
        ),
        None => String::new(),
    };
    let json = format!(
        r#"{{"asset":{{"version":"2.0"}},
"buffers":[{{"byteLength":60,"uri":"{buffer_uri}"}}],
"bufferViews":[{{"buffer":0,"byteLength":36}},{{"buffer":0,"byteOffset":36,"byteLength":24}}],
"accessors":[{{"bufferView":0,"componentType":5126,"count":3,"type":"VEC3","min":[0,0,0],"max":[1,1,0]}},
{{"bufferView":1,"componentType":5126,"count":3,"type":"VEC2"}}],
"meshes":[{{"primitives":[{{"attributes":{{"POSITION":0,"TEXCOORD_0":1}}{}}}]}}],
"nodes":[{{"mesh":0}}],"scenes":[{{"nodes":[0]}}],"scene":0{material}}}"#,
        if image_uri.is_some() {
            r#","material":0"#
        } else {
            ""
        }
    );
    write(dir, "model.gltf", json);
}

/// Positions then texture coordinates of one triangle: 60 bytes.
fn triangle_bin() -> Vec<u8> {
    f32_bytes([
        0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 1.0,
    ])
}

fn render_gltf_scene(dir: &Path, extra: &[&str]) -> std::process::Output {
    write(dir, "scene.toml", objects(1, "gltf = \"model/model.gltf\""));
    tessera()
        .args([
            "scene.toml",
            "--size",
            "32x24",
            "--msaa",
            "1",
            "-o",
            "out.png",
        ])
        .args(extra)
        .current_dir(dir)
        .output()
        .unwrap()
}

/// What an error line must never hold: the first bytes of /etc/passwd, in text or in hex.
fn assert_quotes_no_file_bytes(output: &std::process::Output) {
    let stderr = String::from_utf8_lossy(&output.stderr);
    for leak in ["root", "72 6f 6f 74", "726f6f74", "/bin/"] {
        assert!(
            !stderr.contains(leak),
            "quotes file bytes ({leak}): {stderr}"
        );
    }
}

#[test]
fn gltf_uris_outside_the_model_directory_are_refused() {
    let cases: [(&str, &str, &[&str]); 4] = [
        ("absolute", "/etc/passwd", &["absolute"]),
        ("proc", "/proc/self/environ", &["absolute"]),
        ("dotdot", "../outside.bin", &["leads out"]),
        ("link", "link.bin", &["symbolic link"]),
    ];
    for (name, uri, needles) in cases {
        let dir = scratch(&format!("uri-{name}"));
        std::fs::create_dir(dir.join("model")).unwrap();
        write(&dir, "outside.bin", triangle_bin());
        symlink(dir.join("outside.bin"), dir.join("model/link.bin")).unwrap();
        triangle_gltf(&dir.join("model"), uri, None);
        let output = render_gltf_scene(&dir, &[]);
        let all: Vec<&str> = ["scene.toml", "model.gltf", "--allow-outside-assets"]
            .into_iter()
            .chain(needles.iter().copied())
            .collect();
        assert_one_line_error(&output, &all);
        assert_quotes_no_file_bytes(&output);
        assert!(!dir.join("out.png").exists());
    }
}

#[test]
fn allowed_outside_assets_load_and_unparsable_ones_are_never_quoted() {
    if !has_vulkan() {
        return;
    }
    let dir = scratch("uri-allowed");
    std::fs::create_dir(dir.join("model")).unwrap();
    write(&dir, "outside.bin", triangle_bin());
    triangle_gltf(&dir.join("model"), "../outside.bin", None);
    let output = render_gltf_scene(&dir, &["--allow-outside-assets"]);
    assert!(succeeded(&output));
    // An "image" that is a text file: its texture is left out with a warning that names the
    // image but shows none of its bytes.
    triangle_gltf(&dir.join("model"), "../outside.bin", Some("/etc/passwd"));
    let output = render_gltf_scene(&dir, &["--allow-outside-assets"]);
    assert!(succeeded(&output));
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(
        stderr.contains("cannot be decoded") && stderr.contains("PNG"),
        "{stderr}"
    );
    assert_quotes_no_file_bytes(&output);
}

#[test]
fn a_bpt_that_is_not_one_is_not_quoted() {
    let dir = scratch("bpt-passwd");
    write(&dir, "words.bpt", "root:x:0:0:root:/root:/bin/bash\n");
    write(&dir, "scene.toml", objects(1, "patches = \"words.bpt\""));
    let output = tessera()
        .args(["scene.toml", "-o", "out.png"])
        .current_dir(&dir)
        .output()
        .unwrap();
    assert_one_line_error(&output, &["words.bpt", "line 1", "not a number"]);
    assert_quotes_no_file_bytes(&output);
}

#[test]
fn long_names_are_cut_in_messages() {
    let dir = scratch("long-uri");
    std::fs::create_dir(dir.join("model")).unwrap();
    let uri = format!("../{}", "x".repeat(5000));
    triangle_gltf(&dir.join("model"), &uri, None);
    let output = render_gltf_scene(&dir, &[]);
    assert_one_line_error(&output, &["leads out", "…"]);
    assert!(output.stderr.len() < 600, "{} bytes", output.stderr.len());
}

#[test]
fn a_flat_16384_map_converts_within_the_budget() {
    let dir = scratch("normalmap-16k");
    let input = write(&dir, "flat.png", flat_normal_png(16384));
    let out = dir.join("flat.ktx2");
    let started = std::time::Instant::now();
    let (output, peak) = run_measured(
        tessera()
            .args(["normalmap", "--format", "rg8", "-o"])
            .arg(&out)
            .arg(&input),
    );
    println!(
        "16384² flat map to RG8: {:.1} s, peak {} MiB",
        started.elapsed().as_secs_f64(),
        peak / MIB
    );
    assert!(succeeded(&output));
    // Pixels (768 MiB) and levels (683 MiB) at the most: under the 2 GiB budget, where the
    // float chain alone was 5.3 GiB (10.7 GB resident before).
    assert!(peak < 2048 * MIB, "peak resident {} MiB", peak / MIB);
    // Every level of a flat map is the flat normal: (128, 128) in each RG8 pair.
    let bytes = std::fs::read(&out).unwrap();
    assert_eq!(
        u32::from_le_bytes(bytes[40..44].try_into().unwrap()),
        15,
        "levels"
    );
    let (offset, length) = (
        u64::from_le_bytes(bytes[80..88].try_into().unwrap()) as usize,
        u64::from_le_bytes(bytes[88..96].try_into().unwrap()) as usize,
    );
    assert_eq!(length, 16384 * 16384 * 2);
    assert!(bytes[offset..offset + length].iter().all(|&b| b == 128));
    // 688 MB of input and output: not left in the temporary directory after every run (a
    // failed run keeps them, to look at).
    drop(bytes);
    std::fs::remove_dir_all(&dir).expect("remove the 16384² scratch files");
}

#[test]
fn an_object_name_too_long_to_quote_is_cut_in_messages() {
    let dir = scratch("long-name");
    let name = "n".repeat(5000);
    let object = |extra: &str| {
        objects(
            1,
            &format!("name = \"{name}\"\npatches = \"builtin:teapot\"\ntessellation = 2{extra}"),
        )
    };
    // A long name is a name like any other: the scene renders.
    if has_vulkan() {
        write(&dir, "good.toml", object(""));
        let output = tessera()
            .args([
                "good.toml",
                "--size",
                "32x24",
                "--msaa",
                "1",
                "-o",
                "out.png",
            ])
            .current_dir(&dir)
            .output()
            .unwrap();
        assert!(succeeded(&output));
    }
    // Where a message quotes it, it is cut to 80 characters and an ellipsis.
    write(&dir, "bad.toml", object("\nshininess = 0"));
    let output = tessera()
        .args(["bad.toml", "-o", "out.png"])
        .current_dir(&dir)
        .output()
        .unwrap();
    let cut = format!("object '{}…': shininess must be > 0", "n".repeat(80));
    assert_one_line_error(&output, &["bad.toml", &cut]);
    assert!(output.stderr.len() < 300, "{} bytes", output.stderr.len());
}

#[test]
fn gpu_tessellated_patches_on_a_cpu_device_are_charged_as_frame_time() {
    if !has_vulkan() {
        return;
    }
    let info = tessera().arg("info").output().expect("run tessera info");
    if !String::from_utf8_lossy(&info.stdout).contains("llvmpipe") {
        return; // a GPU counts its tessellation stages against its own triangle limit
    }
    let dir = scratch("gpu-patches-frame-time");
    // Three teapots at level 64 on the GPU path: 786,432 triangles a frame, about a second
    // on lavapipe, which draws them at a mesh's rate.
    let teapots =
        "[[object]]\npatches = \"builtin:teapot\"\ntessellation = 64\nevaluate = \"gpu\"\n";
    let out = dir.join("out.png");
    let draw = |teapot_count: usize, limit: &str| {
        let scene = write(&dir, "teapots.toml", teapots.repeat(teapot_count));
        tessera()
            .env("TESSERA_FRAME_TIME_LIMIT", limit)
            .arg(&scene)
            .args(["--size", "64x48", "--msaa", "1", "-o"])
            .arg(&out)
            .output()
            .expect("run tessera")
    };
    assert!(succeeded(&draw(3, "60")));
    assert!(is_png(&out));
    std::fs::remove_file(&out).unwrap();
    // The estimate counts them: eight are 2.1 M triangles, over a limit of 2 s.
    assert_one_line_error(
        &draw(8, "2"),
        &[
            "teapots.toml",
            "object 'object7': tessellation 64 of 32 patches on the GPU path", // the eighth
            "the limit is 2 s",
        ],
    );
    assert!(!out.exists());
}
