//! `telerehabd`: the controller daemon of one telerehab site.
//!
//! `telerehabd --config SITE.toml` runs the daemon. The helper processes of a session are
//! also reachable here (`telerehabd device|log|session ...`, the same code as
//! `telerehab device|log|session`), so a session needs only this one binary.

use clap::{Parser, Subcommand};
use telerehab_io::daemon::cli::DaemonArgs;

#[derive(Debug, Parser)]
#[command(
    name = "telerehabd",
    version,
    about = "telerehab real-time controller daemon"
)]
#[command(args_conflicts_with_subcommands = true)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
    #[command(flatten)]
    daemon: Option<DaemonArgs>,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Run a simulated device (same as `telerehab device`).
    Device(telerehab_io::device::DeviceArgs),
    /// Log a session to MCAP (same as `telerehab log`).
    Log(telerehab_io::logger::LogArgs),
    /// Run a whole simulated session (same as `telerehab session`).
    Session(telerehab_io::session::SessionArgs),
}

fn main() {
    let cli = Cli::parse();
    let code = match (cli.command, cli.daemon) {
        (Some(Command::Device(a)), _) => telerehab_io::device::cli_run(&a),
        (Some(Command::Log(a)), _) => telerehab_io::logger::cli_run(&a),
        (Some(Command::Session(a)), _) => telerehab_io::session::cli_run(&a),
        (None, Some(d)) => telerehab_io::daemon::cli::run(&d),
        (None, None) => {
            eprintln!("telerehabd: --config FILE is required (see --help)");
            2
        }
    };
    std::process::exit(code);
}
