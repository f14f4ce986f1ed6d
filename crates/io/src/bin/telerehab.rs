//! The `telerehab` command line.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand};
use telerehab_io::cli::{CliError, simulate};

/// Haptics-enabled tele-rehabilitation: reproduce the papers' experiments, run scenario
/// files. Units are SI (s, m, N); JSON numbers are fractions, not percent.
#[derive(Parser)]
#[command(name = "telerehab", version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// List the reproductions and the shipped scenario files.
    List {
        /// Print one JSON object instead of text.
        #[arg(long)]
        json: bool,
    },
    /// Run a named reproduction of a paper's experiment and check its acceptance lines.
    Reproduce {
        /// Reproduction name, e.g. mtdpc-sim2 (see `telerehab list`).
        name: String,
        #[command(flatten)]
        output: OutputArgs,
    },
    /// Run a scenario file (TOML) and print its per-run, per-phase metrics.
    Run {
        /// The scenario file, e.g. crates/sim/scenarios/mtdpc-sim2.toml.
        file: PathBuf,
        #[command(flatten)]
        output: OutputArgs,
    },
}

#[derive(clap::Args)]
struct OutputArgs {
    /// Print one JSON object on stdout (keys documented in the README).
    #[arg(long)]
    json: bool,
    /// Write metrics.json and one CSV trace per run (first line `name[unit]`) into DIR.
    #[arg(long, value_name = "DIR")]
    out: Option<PathBuf>,
}

impl OutputArgs {
    fn options(self) -> simulate::OutputOptions {
        simulate::OutputOptions {
            json: self.json,
            out: self.out,
        }
    }
}

fn run(cli: Cli) -> Result<String, CliError> {
    match cli.command {
        Command::List { json } => Ok(simulate::list(json)),
        Command::Reproduce { name, output } => simulate::reproduce(&name, &output.options()),
        Command::Run { file, output } => simulate::run_file(&file, &output.options()),
    }
}

fn main() -> ExitCode {
    match run(Cli::parse()) {
        Ok(text) => {
            println!("{}", text.trim_end());
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("telerehab: error: {}", e.message);
            ExitCode::from(e.code.clamp(1, 255) as u8)
        }
    }
}
