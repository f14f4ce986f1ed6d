//! `telerehab-link`: the site link's bridge, certificates and probes (also run as
//! `telerehab link ...`).

use std::process::ExitCode;

use clap::Parser;

fn main() -> ExitCode {
    let cli = match telerehab_link::cli::Cli::try_parse() {
        Ok(c) => c,
        Err(e) => {
            return ExitCode::from(telerehab_io::cli::clap_error(&e).clamp(0, 255) as u8);
        }
    };
    ExitCode::from(telerehab_link::cli::run(&cli).clamp(0, 255) as u8)
}
