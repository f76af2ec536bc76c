//! `cargo xtask`: the one binary that runs ssro (matklad's xtask pattern).
//!
//! - `render`: render a scene with a backend and write its images and numbers.
//! - `compare`: both backends and the ray-traced reference on one scene, with diffs.
//! - `conformance`: run the conformance suite and print its metrics per scene and backend.
//! - `report`: SSRO's accuracy against ray tracing, paper vs improved variants, as HTML.
//! - `bench`: SSRO's cost on both backends against the ray-traced reference, and its scaling.

mod bench;
mod chart;
mod common;
mod compare;
mod conformance;
mod render;
mod report;

use clap::{Parser, Subcommand};

/// Runs ssro's jobs.
#[derive(Parser)]
#[command(
    name = "xtask",
    about = "Runs ssro: render scenes with SSRO and its ray-traced reference"
)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
}

#[derive(Subcommand)]
enum Command {
    /// Render a scene (default: builtin:nave) and write color, visibility, G-buffer and render.json.
    Render(render::RenderArgs),
    /// Render with both backends and the reference; write diffs and metrics.json.
    Compare(compare::CompareArgs),
    /// Run the conformance suite and print its table of metrics.
    Conformance(conformance::ConformanceArgs),
    /// Measure accuracy against the reference for every variant; write an HTML report.
    Report(report::ReportArgs),
    /// Benchmark both backends and the reference; write bench.json, bench.md and charts.
    Bench(bench::BenchArgs),
}

fn main() {
    let mut cli = Cli::parse();
    if cli.command.is_none() {
        // No subcommand: the main job, a render of the default built-in scene.
        cli = Cli::parse_from(["xtask", "render"]);
    }
    let result = match cli.command.expect("set above") {
        Command::Render(args) => render::run(&args),
        Command::Compare(args) => compare::run(&args),
        Command::Conformance(args) => conformance::run(&args),
        Command::Bench(args) => bench::run(&args),
        Command::Report(args) => report::run(&args),
    };
    if let Err(e) = result {
        // One clear line, then a non-zero exit.
        eprintln!("error: {e:#}");
        std::process::exit(1);
    }
}
