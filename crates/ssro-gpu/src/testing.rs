//! The adapter policy of GPU tests: run on any adapter, skip loudly where there is none,
//! and fail instead where `SSRO_REQUIRE_GPU=1` says one must exist (CI with lavapipe).

use crate::GpuContext;

/// Whether `SSRO_REQUIRE_GPU` asks for a GPU (any value but empty or `0`).
pub fn gpu_required() -> bool {
    std::env::var("SSRO_REQUIRE_GPU").is_ok_and(|v| !v.is_empty() && v != "0")
}

/// A context for the test `name`, or `None` (after a loud message) when there is no
/// adapter and none is required. Panics when one is required and missing.
pub fn context_or_skip(name: &str) -> Option<GpuContext> {
    match GpuContext::new() {
        Ok(ctx) => {
            eprintln!("{name}: running on {}", ctx.adapter_name());
            Some(ctx)
        }
        Err(e) if gpu_required() => panic!("{name}: SSRO_REQUIRE_GPU is set but: {e}"),
        Err(e) => {
            // Past the test harness's capture, which hides what a passing test prints.
            use std::io::Write;
            let _ = writeln!(
                std::io::stderr(),
                "\n!!!! SKIPPED {name}: no GPU adapter ({e}). Set SSRO_REQUIRE_GPU=1 to make this a failure.\n"
            );
            None
        }
    }
}
