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

/// The README's commands and flags, held to the command line as clap defines it.
#[cfg(test)]
mod readme {
    use super::Cli;
    use clap::{CommandFactory, Parser};

    const README: &str = include_str!("../../README.md");

    /// The README's `cargo xtask` command lines in its `sh` blocks, continuation lines
    /// joined and comments dropped, each as its arguments after `cargo xtask`.
    fn commands() -> Vec<Vec<String>> {
        let mut commands = Vec::new();
        let mut in_sh = false;
        let mut line = String::new();
        for l in README.lines() {
            if l.starts_with("```") {
                in_sh = l == "```sh";
                continue;
            }
            if !in_sh {
                continue;
            }
            let l = l.split(" #").next().unwrap_or_default().trim();
            line += l.trim_end_matches('\\');
            line.push(' ');
            if l.ends_with('\\') {
                continue;
            }
            let joined = std::mem::take(&mut line);
            let words: Vec<&str> = joined.split_whitespace().collect();
            if let ["cargo", "xtask", args @ ..] = words.as_slice() {
                commands.push(args.iter().map(|a| a.to_string()).collect());
            }
        }
        commands
    }

    #[test]
    fn the_readme_s_xtask_commands_parse() {
        let commands = commands();
        // `render` alone and the dragon's: none found would pass on nothing.
        assert!(commands.len() >= 2, "found {commands:?}");
        for args in commands {
            let argv = std::iter::once("xtask").chain(args.iter().map(String::as_str));
            if let Err(e) = Cli::try_parse_from(argv) {
                panic!("README: `cargo xtask {}`: {e}", args.join(" "));
            }
        }
    }

    /// Every flag the README names (a code span that starts with `--`) is a flag of some
    /// subcommand, and every flag of `render` is named.
    #[test]
    fn the_readme_names_the_flags_there_are() {
        let named: Vec<&str> = README
            .split("`--")
            .skip(1)
            .map(|s| {
                let end = s.find(|c: char| !(c.is_ascii_alphanumeric() || c == '-'));
                &s[..end.unwrap_or(s.len())]
            })
            .collect();
        assert!(named.len() >= 20, "found {named:?}");
        let cli = Cli::command();
        let longs = |sub: &clap::Command| -> Vec<String> {
            sub.get_arguments()
                .filter_map(|a| a.get_long().map(str::to_owned))
                .collect()
        };
        let all: Vec<String> = cli.get_subcommands().flat_map(longs).collect();
        for flag in &named {
            assert!(
                all.iter().any(|f| f == flag),
                "README names `--{flag}`, which no subcommand has"
            );
        }
        let render = cli.find_subcommand("render").expect("a render subcommand");
        for flag in longs(render) {
            assert!(
                named.contains(&flag.as_str()),
                "`render --{flag}` is not in the README"
            );
        }
    }
}
