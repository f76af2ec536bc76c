//! `cargo xtask`: the one binary that runs ssro (matklad's xtask pattern).
//!
//! - `render`: render a scene with a backend and write its images and numbers.

mod common;
mod render;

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
}

fn main() {
    let mut cli = Cli::parse();
    if cli.command.is_none() {
        // No subcommand: the main job, a render of the default built-in scene.
        cli = Cli::parse_from(["xtask", "render"]);
    }
    let result = match cli.command.expect("set above") {
        Command::Render(args) => render::run(&args),
    };
    if let Err(e) = result {
        // One clear line, then a non-zero exit.
        eprintln!("error: {e:#}");
        std::process::exit(1);
    }
}
