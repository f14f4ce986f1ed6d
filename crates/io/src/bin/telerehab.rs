//! The `telerehab` command line.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand};
use telerehab_io::cli::{
    CliError, EXIT_CODES_HELP, ProcessCommand, clap_error, loop_probe, simulate, stability,
};

/// After the top-level help: where to start, then the error convention.
fn top_help() -> String {
    format!(
        "Units are SI (s, m, N, J); JSON numbers are fractions, not percent.\n\
         Start with `telerehab list`, then `telerehab reproduce mtdpc-sim2`.\n\
         Docs: README.md, docs/ (architecture, devices, references) in the repository.\n\n\
         {EXIT_CODES_HELP}"
    )
}

/// telerehab: haptics-enabled tele-rehabilitation, in simulation and live
///
/// A therapist's robot and a patient's robot coupled over a delayed network, kept stable by
/// passivity control (M-TDPC) and projection-based force reflection. This command
/// reproduces the papers' experiments in simulation (list, reproduce, run), checks
/// stability (stability l1, small-gain), and runs sessions: a device, the two site
/// daemons and an MCAP logger (session, or daemon, device, log one by one).
#[derive(Parser)]
#[command(
    name = "telerehab",
    version,
    verbatim_doc_comment,
    after_help = top_help()
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// List the reproductions and the shipped scenario files.
    #[command(after_help = EXIT_CODES_HELP)]
    List {
        /// Print one JSON object instead of text.
        #[arg(long)]
        json: bool,
    },
    /// Run a named reproduction of a paper's experiment and check its acceptance lines.
    #[command(after_help = EXIT_CODES_HELP)]
    Reproduce {
        /// Reproduction name, e.g. mtdpc-sim2 (see `telerehab list`).
        name: String,
        #[command(flatten)]
        output: OutputArgs,
    },
    /// Run a scenario file (TOML) and print its per-run, per-phase metrics.
    #[command(after_help = EXIT_CODES_HELP)]
    Run {
        /// The scenario file, e.g. crates/sim/scenarios/mtdpc-sim2.toml.
        file: PathBuf,
        #[command(flatten)]
        output: OutputArgs,
    },
    /// The process commands: daemon, device, log, session.
    #[command(flatten)]
    Process(ProcessCommand),
    /// Measure this machine's timing floor: an empty loop sleeping to absolute deadlines,
    /// reported like a daemon's jitter (run it beside a session to compare).
    #[command(after_help = EXIT_CODES_HELP)]
    LoopProbe {
        /// Loop rate (Hz).
        #[arg(long, default_value_t = 1000.0)]
        rate: f64,
        /// Duration (s).
        #[arg(long, default_value_t = 10.0)]
        duration: f64,
        /// Print one JSON object: rate_hz, duration_s, jitter_us.{p50,p99,max,iterations,
        /// overruns}, skipped_deadlines, overrun_fraction.
        #[arg(long)]
        json: bool,
    },
    /// Stability tools: L1 norms, the small-gain test of \[projection\] eq. (15), the circle
    /// criterion and the trilateral checker of \[mirror\].
    #[command(after_help = EXIT_CODES_HELP)]
    Stability {
        #[command(subcommand)]
        command: StabilityCommand,
    },
    /// Identification from recorded sessions: `ident impedance LOG.mcap` learns an arm's
    /// M, B, K as \[lar\] does.
    #[command(subcommand)]
    Ident(telerehab_io::cli::ident::IdentCommand),
}

#[derive(Subcommand)]
enum StabilityCommand {
    /// The L1 norm int |h| of a proper rational transfer function num(s)/den(s), certified;
    /// `bounded: false` for integrators, unstable or improper systems.
    #[command(after_help = EXIT_CODES_HELP)]
    L1 {
        /// Numerator coefficients in descending powers of s, e.g. "1 0".
        #[arg(long, allow_hyphen_values = true)]
        num: String,
        /// Denominator coefficients in descending powers of s, e.g. "80 5".
        #[arg(long, allow_hyphen_values = true)]
        den: String,
        /// Print {"l1": number or null, "bounded": bool, ...}.
        #[arg(long)]
        json: bool,
    },
    /// Small-gain test ||H_s||_1 ||Z_p^-1||_1 < 1 (eq. (15)); Z_p is the patient's impedance.
    #[command(after_help = EXIT_CODES_HELP)]
    SmallGain {
        /// H_s numerator, descending powers of s, e.g. "35 2".
        #[arg(long, allow_hyphen_values = true)]
        hs_num: String,
        /// H_s denominator, e.g. "1 0".
        #[arg(long, allow_hyphen_values = true)]
        hs_den: String,
        /// Z_p numerator, e.g. "80 5" for Z_p = 80 + 5/s.
        #[arg(long, allow_hyphen_values = true)]
        zp_num: String,
        /// Z_p denominator, e.g. "1 0".
        #[arg(long, allow_hyphen_values = true)]
        zp_den: String,
        /// Print {"product": number or null, "verdict": "stable" | "not_provable", "reason"}.
        #[arg(long)]
        json: bool,
    },
    /// Circle criterion of \[mirror\] eq. (21), corrected: B_Y > sqrt(M_Y)(sqrt(K_Y +
    /// kappa_max) - sqrt(K_Y + kappa_min)) for the GVF loop with Z_Y = M s^2 + B s + K.
    #[command(after_help = EXIT_CODES_HELP)]
    Circle {
        /// M_Y (kg): PIL robot's local mass plus the limb's.
        #[arg(long)]
        m: f64,
        /// B_Y (N s/m).
        #[arg(long)]
        b: f64,
        /// K_Y (N/m).
        #[arg(long)]
        k: f64,
        /// Lower GVF stiffness bound (N/m).
        #[arg(long)]
        kappa_min: f64,
        /// Upper GVF stiffness bound (N/m).
        #[arg(long)]
        kappa_max: f64,
        /// Judge by the dead-zone sector [0, kappa_max] (the fixture with its dead zone).
        #[arg(long)]
        dead_zone: bool,
        /// Print {"paper", "dead_zone": {"b_y", "b_required", "margin", "holds"}, "holds", ...}.
        #[arg(long)]
        json: bool,
    },
    /// The trilateral checker of \[mirror\] sec. III on every per-DOF set of a mirror scenario:
    /// (21), small gain (24) with the certified L1 norm, (25')-(27'), the printed readings, and
    /// the exact delayed loop (RHP roots, delay margin).
    #[command(after_help = EXIT_CODES_HELP)]
    Trilateral {
        /// A scenario file with experiment = "mirror".
        file: PathBuf,
        /// Round-trip delay (s); default tau1 + tau2 of the file.
        #[arg(long)]
        rtt: Option<f64>,
        /// Print {"rtt", "sets": {name: {circle, small_gain, lti, ...}}}.
        #[arg(long)]
        json: bool,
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
        Command::LoopProbe {
            rate,
            duration,
            json,
        } => loop_probe::probe(rate, duration).map(|r| loop_probe::render(&r, json)),
        Command::Stability { command } => match command {
            StabilityCommand::L1 { num, den, json } => stability::l1(&num, &den, json),
            StabilityCommand::SmallGain {
                hs_num,
                hs_den,
                zp_num,
                zp_den,
                json,
            } => stability::small_gain_cmd(&hs_num, &hs_den, &zp_num, &zp_den, json),
            StabilityCommand::Circle {
                m,
                b,
                k,
                kappa_min,
                kappa_max,
                dead_zone,
                json,
            } => stability::circle_cmd(m, b, k, kappa_min, kappa_max, dead_zone, json),
            StabilityCommand::Trilateral { file, rtt, json } => {
                stability::trilateral_cmd(&file, rtt, json)
            }
        },
        Command::Ident(c) => c.run(),
        Command::Process(_) => {
            unreachable!("process commands are dispatched in main")
        }
    }
}

fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(c) => c,
        Err(e) => return ExitCode::from(clap_error(&e).clamp(0, 255) as u8),
    };
    // The process commands (issue 5) run until stopped and print their own output.
    if let Command::Process(p) = &cli.command {
        return ExitCode::from(p.run().clamp(0, 255) as u8);
    }
    match run(cli) {
        Ok(text) => {
            // A reader that closed the pipe early (`telerehab list | head`) is not an
            // error: stop quietly instead of panicking in `println!`.
            use std::io::Write;
            let mut out = std::io::stdout().lock();
            match writeln!(out, "{}", text.trim_end()).and_then(|()| out.flush()) {
                Err(e) if e.kind() != std::io::ErrorKind::BrokenPipe => {
                    eprintln!("telerehab: error: writing the output: {e}");
                    ExitCode::from(1)
                }
                _ => ExitCode::SUCCESS,
            }
        }
        Err(e) => {
            eprintln!(
                "telerehab: error: {}",
                telerehab_io::cli::first_line(&e.message)
            );
            ExitCode::from(e.code.clamp(1, 255) as u8)
        }
    }
}
