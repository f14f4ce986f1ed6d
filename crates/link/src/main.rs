//! `telerehab-link`: the site link's bridge, certificates, probes and linked sessions (also
//! run as `telerehab link ...`).
//!
//! It also carries the process commands of `telerehab` that a site's part of a linked
//! session starts (`daemon`, `device`, `log`, and `site-part` = `telerehab session` for one
//! site), so that a linked session needs this executable alone.

use std::process::ExitCode;

use clap::Parser;

/// The process commands of `telerehab` (its own parser).
#[derive(Parser)]
#[command(name = "telerehab-link")]
struct Process {
    #[command(subcommand)]
    command: telerehab_io::cli::ProcessCommand,
}

fn code(c: i32) -> ExitCode {
    ExitCode::from(c.clamp(0, 255) as u8)
}

fn main() -> ExitCode {
    // Before any thread exists (see the function).
    telerehab_link::zconfig::use_zenoh_runtime_layout();
    let mut argv: Vec<std::ffi::OsString> = std::env::args_os().collect();
    let first = argv.get(1).and_then(|a| a.to_str()).unwrap_or("");
    if matches!(first, "daemon" | "device" | "log" | "site-part") {
        if first == "site-part" {
            argv[1] = "session".into();
        }
        return match Process::try_parse_from(argv) {
            Ok(p) => code(p.command.run()),
            Err(e) => code(telerehab_io::cli::clap_error(&e)),
        };
    }
    let cli = match telerehab_link::cli::Cli::try_parse() {
        Ok(c) => c,
        Err(e) => return code(telerehab_io::cli::clap_error(&e)),
    };
    code(telerehab_link::cli::run(&cli))
}
