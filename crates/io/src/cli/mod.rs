//! The `telerehab` command's subcommands, as functions that return the text to print, so
//! that the binary and the tests share them. The numbers and JSON objects they print come
//! from sim and core (`telerehab_sim::Report::to_json`, `telerehab_sim::report::stability`),
//! which the Python bindings use directly.

pub mod ident;
pub mod loop_probe;
pub mod output;
pub mod simulate;
pub mod stability;

/// Exit codes of every `telerehab` and `telerehabd` command: one per class of failure.
pub mod exit {
    /// Success.
    pub const OK: i32 = 0;
    /// A run-time failure (a process could not start or exited early, an output could not
    /// be written, a device of another `dof`, ...).
    pub const RUNTIME: i32 = 1;
    /// A usage error: an unknown or malformed flag or argument (as clap's own errors).
    pub const USAGE: i32 = 2;
    /// A bad input file: missing, unreadable, not TOML, or a key unknown, mistyped or out
    /// of range.
    pub const INPUT: i32 = 3;
}

/// The exit codes and the error format, for every command's `--help` (its `after_help`).
pub const EXIT_CODES_HELP: &str = "\
Errors: one line on stderr, `telerehab: error: ...` (`telerehabd: error: ...`), naming the
flag or the file key as written. Exit status: 0 success, 1 run-time failure, 2 usage error
(bad flag or argument), 3 bad input file (missing, unreadable, invalid TOML, bad key).";

/// The program name for messages: `telerehabd` when run as that binary, else `telerehab`.
pub fn prog() -> &'static str {
    let stem = std::env::args_os()
        .next()
        .map(std::path::PathBuf::from)
        .and_then(|p| p.file_stem().map(|s| s.to_string_lossy().into_owned()));
    if stem.as_deref() == Some("telerehabd") {
        "telerehabd"
    } else {
        "telerehab"
    }
}

/// Prints `<prog>: error: <message>` (the first line of `message` only) on stderr and
/// returns `code`, for `return fail(..)` in the command entries.
pub fn fail(code: i32, message: &str) -> i32 {
    eprintln!("{}: error: {}", prog(), first_line(message));
    code
}

/// Prints `<prog>: warning: <message>` on stderr.
pub fn warn(message: &str) {
    eprintln!("{}: warning: {}", prog(), first_line(message));
}

/// The first non-empty line of a message, trimmed (libraries' multi-line messages, such as
/// a TOML parser's source snippet, become one line).
pub fn first_line(message: &str) -> &str {
    message
        .lines()
        .map(str::trim)
        .find(|l| !l.is_empty())
        .unwrap_or("")
}

/// Handles a clap parse error: `--help` and `--version` print as clap does and exit 0;
/// any other error becomes one line, `<prog>: error: <clap's first line>` (plus clap's
/// tip, if any, on the same line), with [`exit::USAGE`]. Returns the exit code.
pub fn clap_error(e: &clap::Error) -> i32 {
    use clap::error::ErrorKind;
    if matches!(
        e.kind(),
        ErrorKind::DisplayHelp
            | ErrorKind::DisplayVersion
            | ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand
    ) {
        let _ = e.print();
        return if e.kind() == ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand {
            exit::USAGE
        } else {
            exit::OK
        };
    }
    eprintln!("{}: error: {}", prog(), clap_message(e));
    exit::USAGE
}

/// clap's message as one line: its first line without the `error: ` prefix, then its tip
/// and `see --help`.
pub fn clap_message(e: &clap::Error) -> String {
    let text = e.render().to_string();
    let mut lines = text.lines().map(str::trim).filter(|l| !l.is_empty());
    let first = lines.next().unwrap_or("invalid arguments");
    let mut msg = first.strip_prefix("error: ").unwrap_or(first).to_string();
    for l in lines {
        if let Some(tip) = l.strip_prefix("tip: ") {
            msg.push_str("; ");
            msg.push_str(tip);
        }
    }
    msg.push_str(" (see --help)");
    msg
}

/// What `telerehab session --help` adds below the options.
pub const SESSION_AFTER_HELP: &str = "\
The session starts its processes (the device, the two site daemons, the logger) as the
`device`, `daemon` and `log` subcommands of its own executable: `telerehab` (or `telerehabd`)
alone is enough.

Environment:
  TELEREHABD=PATH  start the processes with this executable instead (e.g. a deployed
                   `telerehabd`); it must have the `daemon`, `device` and `log` subcommands.

Output: without --out (or the file's `out_dir`), a new directory under the system's
temporary directory, `$TMPDIR/telerehab/session-<name>-<pid>`, printed at the end.

Errors: one line on stderr, `telerehab: error: ...`, naming the flag or the file key as
written. Exit status: 0 success, 1 run-time failure, 2 usage error (bad flag or argument),
3 bad input file (missing, unreadable, invalid TOML, bad key).";

/// The process commands both binaries carry: they run until stopped and print their own
/// output. A session starts its children as these subcommands of its own executable.
#[derive(Debug, clap::Subcommand)]
pub enum ProcessCommand {
    /// Run the controller daemon of one site from CONFIG.toml (the same as `telerehabd`).
    #[command(after_help = EXIT_CODES_HELP)]
    Daemon(crate::daemon::cli::DaemonArgs),
    /// Run a simulated device process (publishes its state, applies commands at 1 kHz).
    #[command(after_help = EXIT_CODES_HELP)]
    Device(crate::device::DeviceArgs),
    /// Log every service of a session to one MCAP file.
    #[command(after_help = EXIT_CODES_HELP)]
    Log(crate::logger::LogArgs),
    /// Run a whole simulated session: device, both site daemons and the logger.
    #[command(after_help = SESSION_AFTER_HELP)]
    Session(crate::session::SessionArgs),
    /// Run the fault campaign (issue 16) against real session processes: one table or --json.
    #[command(after_help = EXIT_CODES_HELP)]
    Campaign(crate::campaign::CampaignArgs),
    /// The site link between machines (bridge, certs, probe, echo): runs the
    /// `telerehab-link` binary beside this one (or $TELEREHAB_LINK), which alone depends on
    /// zenoh. `telerehab link --help` for its commands.
    #[command(disable_help_flag = true)]
    Link {
        /// The arguments of `telerehab-link`.
        #[arg(trailing_var_arg = true, allow_hyphen_values = true)]
        args: Vec<std::ffi::OsString>,
    },
}

impl ProcessCommand {
    /// Runs the command; returns the process exit code.
    pub fn run(&self) -> i32 {
        match self {
            ProcessCommand::Daemon(a) => crate::daemon::cli::run(a),
            ProcessCommand::Device(a) => crate::device::cli_run(a),
            ProcessCommand::Log(a) => log_run(a),
            ProcessCommand::Session(a) => crate::session::cli_run(a),
            ProcessCommand::Link { args } => link_exec(args),
            ProcessCommand::Campaign(a) => crate::campaign::cli_run(a),
        }
    }
}

/// `telerehab link ARGS`: replaces this process with `telerehab-link ARGS` (found in
/// $TELEREHAB_LINK, beside the current executable, or on PATH); returns only on failure.
pub fn link_exec(args: &[std::ffi::OsString]) -> i32 {
    use std::os::unix::process::CommandExt;
    let beside = std::env::current_exe()
        .ok()
        .and_then(|p| p.parent().map(|d| d.join("telerehab-link")))
        .filter(|p| p.is_file());
    let program = std::env::var_os("TELEREHAB_LINK")
        .map(std::path::PathBuf::from)
        .or(beside)
        .unwrap_or_else(|| "telerehab-link".into());
    let e = std::process::Command::new(&program).args(args).exec();
    fail(
        exit::RUNTIME,
        &format!(
            "`{}`: {e} (build it with `cargo build -p telerehab-link`, or set TELEREHAB_LINK)",
            program.display()
        ),
    )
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
    /// A run-time failure ([`exit::RUNTIME`]).
    pub fn new(message: impl Into<String>) -> Self {
        Self {
            message: message.into(),
            code: exit::RUNTIME,
        }
    }

    /// A usage error: a bad flag or argument ([`exit::USAGE`]).
    pub fn usage(message: impl Into<String>) -> Self {
        Self {
            message: message.into(),
            code: exit::USAGE,
        }
    }

    /// A bad input file ([`exit::INPUT`]).
    pub fn input(message: impl Into<String>) -> Self {
        Self {
            message: message.into(),
            code: exit::INPUT,
        }
    }
}

/// A scenario file that is missing or has a bad key is a bad input file ([`exit::INPUT`]);
/// an unknown reproduction name is a bad argument ([`exit::USAGE`]).
impl From<telerehab_sim::SimError> for CliError {
    fn from(e: telerehab_sim::SimError) -> Self {
        use telerehab_sim::SimError;
        let code = match &e {
            SimError::UnknownReproduction(_) => exit::USAGE,
            SimError::Scenario { .. } | SimError::Io { .. } | SimError::Config { .. } => {
                exit::INPUT
            }
        };
        CliError {
            message: first_line(&e.to_string()).to_string(),
            code,
        }
    }
}

/// `telerehab log`: runs the logger (the library's [`crate::logger::run`]); returns the exit
/// code.
fn log_run(args: &crate::logger::LogArgs) -> i32 {
    crate::transport::shutdown::install();
    match crate::logger::run(args) {
        Ok(s) => {
            eprintln!(
                "telerehab log: {} messages logged, {} gaps -> {}",
                s.logged, s.gaps, s.path
            );
            0
        }
        Err(e) => fail(exit::RUNTIME, &e.to_string()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn messages_become_one_line_and_sim_errors_get_their_class() {
        assert_eq!(
            first_line("\n  key `a`: bad\n  |\n1 | a = 1\n"),
            "key `a`: bad"
        );
        let e = CliError::from(telerehab_sim::SimError::UnknownReproduction("x".into()));
        assert_eq!(e.code, exit::USAGE);
        let e = CliError::from(telerehab_sim::SimError::scenario("runs[0].dt", "bad"));
        assert_eq!(e.code, exit::INPUT);
        assert!(e.message.contains("runs[0].dt"));
    }

    #[test]
    fn clap_errors_are_one_line_usage_errors() {
        use clap::Parser;
        #[derive(Debug, Parser)]
        struct Cli {
            #[arg(long)]
            duration: Option<f64>,
        }
        let e = Cli::try_parse_from(["x", "--duraton", "3"]).unwrap_err();
        let m = clap_message(&e);
        assert!(!m.contains('\n') && m.contains("--duraton"), "{m}");
        assert!(m.contains("--duration"), "the tip: {m}");
        let e = Cli::try_parse_from(["x", "--duration", "abc"]).unwrap_err();
        let m = clap_message(&e);
        assert!(!m.contains('\n') && m.contains("--duration"), "{m}");
    }
}
