//! The `telerehab` command's subcommands, as functions that return the text to print, so
//! that the binary and the tests share them. The numbers and JSON objects they print come
//! from sim and core (`telerehab_sim::Report::to_json`, `telerehab_sim::report::stability`),
//! which the Python bindings use directly.

pub mod loop_probe;
pub mod output;
pub mod simulate;
pub mod stability;

/// What `telerehab session --help` adds below the options.
pub const SESSION_AFTER_HELP: &str = "\
The session starts its processes (the device, the two site daemons, the logger) as the
`device`, `daemon` and `log` subcommands of its own executable: `telerehab` (or `telerehabd`)
alone is enough.

Environment:
  TELEREHABD=PATH  start the processes with this executable instead (e.g. a deployed
                   `telerehabd`); it must have the `daemon`, `device` and `log` subcommands.";

/// The process commands both binaries carry: they run until stopped and print their own
/// output. A session starts its children as these subcommands of its own executable.
#[derive(Debug, clap::Subcommand)]
pub enum ProcessCommand {
    /// Run the controller daemon of one site from CONFIG.toml (the same as `telerehabd`).
    Daemon(crate::daemon::cli::DaemonArgs),
    /// Run a simulated device process (publishes its state, applies commands at 1 kHz).
    Device(crate::device::DeviceArgs),
    /// Log every service of a session to one MCAP file.
    Log(crate::logger::LogArgs),
    /// Run a whole simulated session: device, both site daemons and the logger.
    #[command(after_help = SESSION_AFTER_HELP)]
    Session(crate::session::SessionArgs),
}

impl ProcessCommand {
    /// Runs the command; returns the process exit code.
    pub fn run(&self) -> i32 {
        match self {
            ProcessCommand::Daemon(a) => crate::daemon::cli::run(a),
            ProcessCommand::Device(a) => crate::device::cli_run(a),
            ProcessCommand::Log(a) => crate::logger::cli_run(a),
            ProcessCommand::Session(a) => crate::session::cli_run(a),
        }
    }
}

/// A command failure: one line for stderr, and the exit code.
#[derive(Debug)]
pub struct CliError {
    /// The message (one line).
    pub message: String,
    /// Process exit code.
    pub code: i32,
}

impl CliError {
    /// An error with exit code 1.
    pub fn new(message: impl Into<String>) -> Self {
        Self {
            message: message.into(),
            code: 1,
        }
    }
}

impl From<telerehab_sim::SimError> for CliError {
    fn from(e: telerehab_sim::SimError) -> Self {
        CliError::new(e.to_string())
    }
}
