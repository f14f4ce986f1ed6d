//! Command line of the daemon (`telerehabd --config FILE`).

use clap::Args;

use super::config::DaemonConfig;
use crate::transport::shutdown;

/// Run the controller daemon of one site.
#[derive(Debug, Clone, Args)]
pub struct DaemonArgs {
    /// Daemon configuration (TOML: session, role, controller, phases, watchdog, network).
    #[arg(long)]
    pub config: std::path::PathBuf,
    /// Override the stats JSON path.
    #[arg(long)]
    pub stats: Option<String>,
    /// Print the stats as JSON on exit.
    #[arg(long)]
    pub json: bool,
}

/// Runs the daemon; returns the process exit code.
pub fn run(args: &DaemonArgs) -> i32 {
    shutdown::install();
    let text = match std::fs::read_to_string(&args.config) {
        Ok(t) => t,
        Err(e) => {
            eprintln!("telerehabd: cannot read {}: {e}", args.config.display());
            return 2;
        }
    };
    let mut cfg = match DaemonConfig::from_toml(&text) {
        Ok(c) => c,
        Err(e) => {
            eprintln!("telerehabd: {}: {e}", args.config.display());
            return 2;
        }
    };
    if let Some(s) = &args.stats {
        cfg.stats_path = Some(s.clone());
    }
    match super::run(&cfg) {
        Ok(stats) => {
            if args.json {
                println!("{}", serde_json::to_string(&stats).unwrap_or_default());
            }
            0
        }
        Err(e) => {
            eprintln!("telerehabd: {e}");
            1
        }
    }
}
