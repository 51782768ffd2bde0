//! This build of tessera against an earlier commit's (`tessera_base`, written by `run.sh`), in
//! one process: the two run the same work alternately, call by call, with the order swapped
//! every round, so that whatever else the machine is doing falls on both alike. On a shared
//! machine whose speed swings by 2× within minutes, separate runs of two builds compare the
//! moments they ran in; alternating calls compare the builds.
//!
//! `ab bc5 [MAP [SIZE [ROUNDS]]]`: one thread's BC5 encoding of a built-in map (default
//! `high-frequency`, 1024², 30 rounds). `ab tess [N [THREADS [ROUNDS]]]`: the packed
//! tessellation of the teapot (default N = 64, one thread, 300 rounds), the grid reused.
//! Both also say whether the two builds' outputs are the same bytes.

use std::time::Instant;

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let result = match args.first().map(String::as_str) {
        Some("bc5") => bc5(&args[1..]),
        Some("tess") => tess(&args[1..]),
        _ => Err("usage: ab bc5 [MAP [SIZE [ROUNDS]]] | ab tess [N [THREADS [ROUNDS]]]".into()),
    };
    if let Err(e) = result {
        eprintln!("ab: {e}");
        std::process::exit(2);
    }
}

/// Argument `i` parsed, or `default` where it is absent.
fn arg<T: std::str::FromStr>(args: &[String], i: usize, default: T) -> Result<T, String> {
    match args.get(i) {
        None => Ok(default),
        Some(s) => s
            .parse()
            .map_err(|_| format!("cannot read argument {:?}", s)),
    }
}

/// Each build's call timed `rounds` times, alternately, the order swapped every round. Returns
/// the seconds of each call, this build's first.
fn alternate(rounds: usize, mut new: impl FnMut(), mut base: impl FnMut()) -> [Vec<f64>; 2] {
    let mut times = [Vec::with_capacity(rounds), Vec::with_capacity(rounds)];
    let timed = |f: &mut dyn FnMut()| {
        let start = Instant::now();
        f();
        start.elapsed().as_secs_f64()
    };
    for round in 0..rounds {
        if round % 2 == 0 {
            times[0].push(timed(&mut new));
            times[1].push(timed(&mut base));
        } else {
            times[1].push(timed(&mut base));
            times[0].push(timed(&mut new));
        }
    }
    times
}

/// The median and the fastest of `times` (seconds).
fn summary(times: &mut [f64]) -> (f64, f64) {
    times.sort_by(f64::total_cmp);
    (times[times.len() / 2], times[0])
}

/// Prints both builds' median and fastest as `unit`, `value(t)` of a call's seconds, and the
/// ratio of the medians and of the fastest calls, this build's speed over the base's.
fn report(what: &str, unit: &str, value: impl Fn(f64) -> f64, [mut new, mut base]: [Vec<f64>; 2]) {
    let rounds = new.len();
    let ((nm, nf), (bm, bf)) = (summary(&mut new), summary(&mut base));
    println!(
        "{what}, {rounds} rounds: this {:.3} (fastest {:.3}) {unit}, base {:.3} (fastest {:.3}); \
         this build is {:.3}x as fast by the medians, {:.3}x by the fastest calls",
        value(nm),
        value(nf),
        value(bm),
        value(bf),
        bm / nm,
        bf / nf,
    );
}

fn bc5(args: &[String]) -> Result<(), String> {
    let map_name: String = arg(args, 0, "high-frequency".to_string())?;
    let size: u32 = arg(args, 1, 1024)?;
    let rounds: usize = arg(args, 2, 30)?;
    let map = tessera::texture::builtin(&map_name, size).map_err(|e| e.to_string())?;
    let texels = map.texels;
    let new = || {
        use tessera::texture::{bc5, Bc5Quality};
        bc5::encode_with_threads(size, size, &texels, Bc5Quality::Fast, 1).expect("valid level")
    };
    let base = || {
        use tessera_base::texture::{bc5, Bc5Quality};
        bc5::encode_with_threads(size, size, &texels, Bc5Quality::Fast, 1).expect("valid level")
    };
    let same = new() == base();
    let times = alternate(
        rounds,
        || drop(std::hint::black_box(new())),
        || drop(std::hint::black_box(base())),
    );
    let mpix = f64::from(size) * f64::from(size) / 1e6;
    report(
        &format!("BC5 {map_name} {size}², one thread"),
        "Mpix/s",
        |t| mpix / t,
        times,
    );
    println!("same bytes: {}", if same { "yes" } else { "no" });
    Ok(())
}

fn tess(args: &[String]) -> Result<(), String> {
    let segments: u32 = arg(args, 0, 64)?;
    let threads: usize = arg(args, 1, 1)?;
    let rounds: usize = arg(args, 2, 300)?;
    if segments == 0 || threads == 0 {
        return Err("N and THREADS must be at least 1".into());
    }
    let (patches, old_patches) = (
        tessera::geometry::teapot(),
        tessera_base::geometry::teapot(),
    );
    let mut grid = tessera::geometry::PatchGrid::default();
    let mut old_grid = tessera_base::geometry::PatchGrid::default();
    let new = || tessera::geometry::tessellate_packed_into(&patches, segments, threads, &mut grid);
    let base = || {
        tessera_base::geometry::tessellate_packed_into(
            &old_patches,
            segments,
            threads,
            &mut old_grid,
        )
    };
    let times = alternate(rounds, new, base);
    let same = bytemuck::cast_slice::<_, u8>(&grid.vertices)
        == bytemuck::cast_slice::<_, u8>(&old_grid.vertices);
    let vertices = grid.vertices.len() as f64;
    let what = format!("packed teapot, N = {segments}, {threads} thread(s)");
    report(&what, "ns/vertex", |t| t * 1e9 / vertices, times);
    println!("same bytes: {}", if same { "yes" } else { "no" });
    Ok(())
}
