//! The `shadesim` command line: clap arguments in, validated configs to the library, `anyhow`
//! errors out as one sentence and a non-zero exit.

use clap::{Parser, Subcommand};

mod cli;

/// Cycle-level simulator of a hardware Gouraud/Phong shading unit.
#[derive(Parser)]
#[command(name = "shadesim", version, about)]
struct Cli {
    #[command(subcommand)]
    cmd: Cmd,
}

#[derive(Subcommand)]
enum Cmd {
    /// List the built-in scenes with their triangle counts and resolutions.
    Scenes(cli::scenes::Args),
}

fn main() {
    let cli = Cli::parse();
    let result: anyhow::Result<i32> = match cli.cmd {
        Cmd::Scenes(a) => cli::scenes::run(&a),
    };
    match result {
        Ok(code) => std::process::exit(code),
        Err(e) => {
            eprintln!("error: {}", cli::one_sentence(&e));
            std::process::exit(2);
        }
    }
}
