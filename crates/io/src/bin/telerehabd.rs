//! `telerehabd`: the controller daemon of one telerehab site, the deployable name of
//! `telerehab daemon`.
//!
//! `telerehabd CONFIG.toml` (or `--config CONFIG.toml`) runs the daemon. The process
//! commands are reachable here too (`telerehabd daemon|device|log|session ...`, the same
//! code as `telerehab daemon|device|log|session`), so a session started from this binary
//! needs only this binary.

use clap::Parser;
use telerehab_io::cli::{EXIT_CODES_HELP, ProcessCommand, clap_error};
use telerehab_io::daemon::cli::DaemonArgs;

#[derive(Debug, Parser)]
#[command(
    name = "telerehabd",
    version,
    about = "telerehab real-time controller daemon (the same as `telerehab daemon`)",
    after_help = EXIT_CODES_HELP
)]
#[command(args_conflicts_with_subcommands = true)]
struct Cli {
    #[command(subcommand)]
    command: Option<ProcessCommand>,
    #[command(flatten)]
    daemon: DaemonArgs,
}

fn main() {
    let cli = match Cli::try_parse() {
        Ok(c) => c,
        Err(e) => std::process::exit(clap_error(&e)),
    };
    let code = match &cli.command {
        Some(p) => p.run(),
        None => telerehab_io::daemon::cli::run(&cli.daemon),
    };
    std::process::exit(code);
}
