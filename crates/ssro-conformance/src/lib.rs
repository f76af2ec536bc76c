//! # ssro-conformance
//!
//! Holds the backends to one answer, in the manner of vello's sparse-strips tests: one
//! test definition ([`conformance_test!`]) expands into one test per backend.
//!
//! - [`cases`](mod@cases): the scenes checked, built-in always, the shared test data when present.
//! - [`diff`]: the image differ (per-channel tolerance and a budget of differing pixels)
//!   that writes expected | difference | actual PNGs and a JSON report on failure.
//! - [`run`]: frames from either backend, the ray-traced reference, and the metrics.
//!
//! The CPU backend is the gold standard: only it writes reference images.
//!
//! `tests/readme.rs` holds the README to the code: each of its Rust examples must be one
//! of the doctests of `ssro-cpu` and `ssro-gpu`, which `cargo test` builds, and each path
//! it names from the repository's root must exist (`xtask`'s own tests hold its commands
//! and flags to the command line).

pub mod cases;
pub mod diff;
pub mod run;

pub use cases::{cases, Case};
pub use run::Backend;

/// Expands one test body into one `#[test]` per backend named in the list:
/// `conformance_test!(name, [cpu, gpu], |backend| { ... });` makes `name::cpu` and
/// `name::gpu`, each calling the body with its [`Backend`]. A GPU test without an adapter
/// says so under its own name ([`run::say_skipped`]) and returns (or, with
/// `SSRO_REQUIRE_GPU=1`, fails).
#[macro_export]
macro_rules! conformance_test {
    ($name:ident, [$($backend:ident),+], $body:expr) => {
        mod $name {
            #[allow(unused_imports)]
            use super::*;
            $(
                #[test]
                fn $backend() {
                    let f: fn($crate::Backend) = $body;
                    let backend = $crate::run::backend_from_name(stringify!($backend));
                    if backend == $crate::Backend::Gpu && $crate::run::gpu().is_none() {
                        let test = concat!(module_path!(), "::", stringify!($backend));
                        return $crate::run::say_skipped(test, "no GPU adapter");
                    }
                    f(backend);
                }
            )+
        }
    };
}
