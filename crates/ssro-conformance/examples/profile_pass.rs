//! The CPU SSRO pass alone, on the bench's cases, for profilers.
//!
//! ```sh
//! cargo build --release -p ssro-conformance --example profile_pass
//! # renders and keeps the G-buffer, counts, then 9 timed passes
//! ./target/release/examples/profile_pass dragon 9
//! # the kept G-buffer, one pass
//! RAYON_NUM_THREADS=1 valgrind --tool=callgrind --toggle-collect='*visibility_band*' \
//!     ./target/release/examples/profile_pass dragon 0
//! ```
//!
//! Arguments: a case of `ssro_conformance::cases` or `all` (default `nave`), and the
//! number of timed passes (default 9; with `0`, one pass that is neither counted nor
//! timed, for a profiler: under callgrind `visibility_band` is then that pass's lane
//! march and nothing else). Each case's G-buffer is rendered once at 1280x1024
//! and kept as OpenEXR under `target/profile/` (or `$CARGO_TARGET_DIR/profile/`), so that
//! later runs read it instead of building a BVH: valgrind cannot decode an instruction in
//! obvhs's BVH build on the AMD VM we profile on, and the pass is then all that is left to
//! see. Valgrind has no AVX-512: where the build has it, it stops at the first such
//! instruction (SIGILL); count the instructions of a build for x86-64-v3 (the same 16
//! lanes in two AVX registers: `RUSTFLAGS="-C target-cpu=x86-64-v3"`, its own
//! `CARGO_TARGET_DIR`, run from the workspace with `CARGO_TARGET_DIR` unset so that it
//! finds the kept G-buffers), or sample the AVX-512 one by time (`perf record -e
//! cpu-clock`). Prints what the marches
//! did (`CpuSsro::run_tallied`), then the passes' median and spread (the spread of a
//! shared machine: compare variants in one process, rep by rep).

use std::path::PathBuf;
use std::time::Instant;

use anyhow::{Context, Result};
use ssro_core::{ssro::VisibilityMap, GBuffer, SsroConstants};
use ssro_cpu::{lanes::MarchWork, CpuSsro, SceneBvh};

const SIZE: (u32, u32) = (1280, 1024);

fn main() -> Result<()> {
    let mut args = std::env::args().skip(1);
    let which = args.next().unwrap_or_else(|| "nave".into());
    let reps: usize = match args.next() {
        Some(n) => n.parse().context("the number of timed passes")?,
        None => 9,
    };
    let cases = if which == "all" {
        ssro_conformance::cases::cases()
    } else {
        vec![ssro_conformance::cases::case(&which)
            .with_context(|| format!("no case named {which}"))?]
    };
    let target =
        std::env::var_os("CARGO_TARGET_DIR").map_or_else(|| "target".into(), PathBuf::from);
    for case in cases {
        let name = case.name;
        let p = case.prepare(SIZE.0, SIZE.1)?;
        let dir = target
            .join("profile")
            .join(format!("{name}-{}x{}", SIZE.0, SIZE.1));
        let (depth, normal) = (dir.join("depth.exr"), dir.join("normal.exr"));
        let g = if depth.exists() && normal.exists() {
            GBuffer::read_exr(&depth, &normal)?
        } else {
            let bvh = SceneBvh::build(&p.scene)?;
            let g = ssro_cpu::render_gbuffer(&bvh, &p.camera, None)?;
            // Each file whole or not at all, the depth last: it is what says the
            // G-buffer is kept.
            std::fs::create_dir_all(&dir)?;
            let (d, n) = (
                dir.join("depth.partial.exr"),
                dir.join("normal.partial.exr"),
            );
            g.write_normal_exr(&n)?;
            g.write_depth_exr(&d)?;
            std::fs::rename(&n, &normal)?;
            std::fs::rename(&d, &depth)?;
            g
        };
        let k = SsroConstants::new(&p.params, &p.camera.projection())?;
        let mut pass = CpuSsro::new();
        let mut out = VisibilityMap::default();
        if reps == 0 {
            // One pass, not counted and not timed: all that a profiler sees of it.
            pass.run(&g, &k, &mut out)?;
            println!("{name}: one pass");
            continue;
        }
        let w: MarchWork = pass.run_tallied(&g, &k, &mut out)?;
        println!(
            "{name}: {} group steps, {} depth reads, {} tile reads, {} of {} empty-space tests skipped",
            w.group_steps, w.depth_reads, w.tile_reads, w.windows_skipped, w.window_tests
        );
        let mut ms = (0..reps)
            .map(|_| {
                let t = Instant::now();
                pass.run(&g, &k, &mut out)
                    .map(|()| t.elapsed().as_secs_f64() * 1e3)
            })
            .collect::<Result<Vec<f64>, _>>()?;
        ms.sort_by(f64::total_cmp);
        println!(
            "{name}: pass {:.2} ms, median of {reps} ({:.2}-{:.2})",
            ms[reps / 2],
            ms[0],
            ms[reps - 1]
        );
    }
    Ok(())
}
