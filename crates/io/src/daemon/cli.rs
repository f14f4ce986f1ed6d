//! Command line of the daemon: `telerehab daemon CONFIG.toml` (or `--config CONFIG.toml`),
//! the same as `telerehabd CONFIG.toml` / `telerehabd --config CONFIG.toml`.

use std::path::{Path, PathBuf};

use clap::Args;

use super::config::DaemonConfig;
use crate::transport::shutdown;

/// Run the controller daemon of one site.
#[derive(Debug, Clone, Args)]
pub struct DaemonArgs {
    /// Daemon configuration (TOML: session, role, controller, phases, watchdog, network).
    #[arg(value_name = "CONFIG.toml")]
    pub file: Option<PathBuf>,
    /// The daemon configuration, as a flag (same as the positional CONFIG.toml).
    #[arg(long, value_name = "CONFIG.toml", conflicts_with = "file")]
    pub config: Option<PathBuf>,
    /// Override the stats JSON path.
    #[arg(long)]
    pub stats: Option<String>,
    /// Print the stats as JSON on exit.
    #[arg(long)]
    pub json: bool,
    /// Serve this site's telemetry live over the Foxglove WebSocket protocol on ADDR
    /// (default 127.0.0.1:8765), from a thread outside the loop; slow viewers lose samples.
    #[arg(long, value_name = "ADDR", num_args = 0..=1,
          default_missing_value = crate::live::DEFAULT_ADDR)]
    pub live: Option<String>,
}

impl DaemonArgs {
    /// The configuration file, positional or `--config`.
    pub fn config_path(&self) -> Option<&Path> {
        self.file.as_deref().or(self.config.as_deref())
    }
}

/// Runs the daemon; returns the process exit code ([`crate::cli::exit`]: 2 no
/// configuration given, 3 configuration missing, unreadable or invalid, 1 the daemon
/// failed), printing one `telerehabd: error: ...` line (`telerehab:` as `telerehab daemon`).
pub fn run(args: &DaemonArgs) -> i32 {
    use crate::cli::{exit, fail};
    let Some(path) = args.config_path() else {
        return fail(
            exit::USAGE,
            "a configuration file is required: CONFIG.toml or --config CONFIG.toml (see --help)",
        );
    };
    let live_addr = match args
        .live
        .as_deref()
        .map(crate::live::parse_addr)
        .transpose()
    {
        Ok(a) => a,
        Err(e) => return fail(exit::USAGE, &format!("--live: {e}")),
    };
    shutdown::install();
    let text = match std::fs::read_to_string(path) {
        Ok(t) => t,
        Err(e) => {
            return fail(
                exit::INPUT,
                &format!("cannot read `{}`: {e}", path.display()),
            );
        }
    };
    let mut cfg = match DaemonConfig::from_toml(&text) {
        Ok(c) => c,
        Err(e) => return fail(exit::INPUT, &format!("{}: {e}", path.display())),
    };
    if let Some(s) = &args.stats {
        cfg.stats_path = Some(s.clone());
    }
    let live = match live_addr.map(|addr| start_live(&cfg, addr)).transpose() {
        Ok(l) => l,
        Err(e) => return fail(exit::RUNTIME, &e),
    };
    let result = super::run(&cfg);
    if let Some(l) = live {
        eprintln!(
            "{}: {}",
            crate::cli::prog(),
            crate::live::summary_line(&l.stop())
        );
    }
    match result {
        Ok(stats) => {
            if args.json {
                println!("{}", serde_json::to_string(&stats).unwrap_or_default());
            }
            exit::OK
        }
        Err(e) => fail(exit::RUNTIME, &e),
    }
}

/// The live view of this daemon's session (its own device's services among them), started
/// before the loop so it misses nothing; it runs on threads of its own.
fn start_live(
    cfg: &DaemonConfig,
    addr: std::net::SocketAddr,
) -> Result<crate::live::LiveServer, String> {
    let device_sites = if cfg.has_device() {
        vec![
            cfg.device_site
                .clone()
                .unwrap_or_else(|| cfg.role.site().to_string()),
        ]
    } else {
        Vec::new()
    };
    let opts = crate::live::LiveOptions {
        session: cfg.session.clone(),
        device_sites,
        addr,
    };
    let server = crate::live::LiveServer::start(&opts).map_err(|e| format!("--live: {e}"))?;
    eprintln!(
        "{}: live view on {} (Foxglove: Open connection > Foxglove WebSocket)",
        crate::cli::prog(),
        server.url()
    );
    Ok(server)
}
