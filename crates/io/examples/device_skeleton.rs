//! A minimal device process: the starting point for connecting a lab's own robot to the
//! telerehab daemon (see docs/devices.md).
//!
//! ```text
//! cargo run -p telerehab-io --example device_skeleton -- --session NAME --site patient --dof 1
//! ```
//!
//! It publishes `DeviceState` on `telerehab/<session>/<site>/device/state` at a fixed rate
//! and takes `DeviceCommand` from `telerehab/<session>/<site>/device/command`. Between the
//! command and the motors it applies its own safety (module `safety`): a command watchdog
//! (zero force when no fresh command arrived within `--command-timeout-ms`), a force limit
//! and a rate-of-change limit. Ctrl-C (SIGINT) or SIGTERM writes zero force and exits.
//!
//! Replace `read_sensors()` and `write_actuators()` with your robot's driver calls; keep
//! the rest. The hardware e-stop and the amplifier's own limits stay in hardware: this
//! process can crash like any other.

#[path = "device_skeleton/safety.rs"]
mod safety;

use clap::Parser;
use telerehab_io::transport::{self, ServiceNames, WirePublisher, WireSubscriber, clock, shutdown};
use telerehab_io::wire::{DeviceCommand, DeviceState, MAX_DOF, device_status, session_id};

use safety::Limits;

/// A minimal telerehab device process: publishes DeviceState, applies DeviceCommand after
/// its own watchdog, force limit and rate limit. Replace read_sensors() and
/// write_actuators() with your robot's driver. Units: SI (N, m/s, N*s/m).
#[derive(Debug, Parser)]
#[command(name = "device_skeleton")]
struct Args {
    /// Session name: the services are `telerehab/<session>/<site>/device/{state,command}`
    /// (the daemon file's `session`).
    #[arg(long)]
    session: String,
    /// Site whose device this is (the daemon file's `device_site`, default its role).
    #[arg(long, default_value = "patient")]
    site: String,
    /// Degrees of freedom (Cartesian slots; slot 0 is the drive axis). Must equal the
    /// daemon file's `dof`, or the daemon stops.
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u32).range(1..=3))]
    dof: u32,
    /// Loop rate: sensors read, force written and state published (Hz).
    #[arg(long, default_value_t = 1000.0)]
    rate: f64,
    /// Device watchdog: a command older than this is stale and the force is zeroed (ms).
    #[arg(long, default_value_t = 20.0)]
    command_timeout_ms: f64,
    /// Force limit per slot (N); set it from your robot, at or above the daemon's
    /// `controller.max_force`.
    #[arg(long, default_value_t = 30.0)]
    max_force: f64,
    /// Rate-of-change limit of the force magnitude per slot (N/s); falls are immediate.
    #[arg(long, default_value_t = 2000.0)]
    max_rate: f64,
    /// Largest damping accepted from a command (N*s/m).
    #[arg(long, default_value_t = 50.0)]
    max_damping: f64,
    /// Damping applied while the command is stale (N*s/m); 0 = plain zero force.
    #[arg(long, default_value_t = 2.0)]
    stale_damping: f64,
}

/// What the robot's sensors give each step (first `dof` slots used, SI units).
#[derive(Debug, Default, Clone, Copy)]
struct Sensors {
    /// Joint positions (rad or m).
    q: [f64; MAX_DOF],
    /// Joint velocities (rad/s or m/s).
    qdot: [f64; MAX_DOF],
    /// Handle position in the device frame (m), slot 0 = drive axis.
    x: [f64; MAX_DOF],
    /// Handle velocity (m/s), same frame and sign as the force you write.
    xdot: [f64; MAX_DOF],
    /// Force the human applies at the handle (N), from a handle force sensor (0 if none).
    wrench: [f64; MAX_DOF],
}

/// PLACEHOLDER: read encoders and the force sensor here. Returns a robot at rest.
fn read_sensors() -> Sensors {
    Sensors::default()
}

/// PLACEHOLDER: send `force` (N per slot, device frame) to the amplifiers here, e.g. as
/// joint torques `J^T f`. Must not block for longer than a fraction of the period.
fn write_actuators(force: &[f64; MAX_DOF]) {
    let _ = force;
}

fn main() {
    let args = Args::parse();
    shutdown::install(); // SIGINT/SIGTERM set a flag the loop polls
    if let Err(e) = run(&args) {
        write_actuators(&[0.0; MAX_DOF]);
        eprintln!("device_skeleton: error: {e}");
        std::process::exit(1);
    }
}

fn run(args: &Args) -> Result<(), String> {
    if !args.rate.is_finite() || !(10.0..=10_000.0).contains(&args.rate) {
        return Err(format!(
            "--rate must be in [10, 10000] Hz, got {}",
            args.rate
        ));
    }
    if !args.command_timeout_ms.is_finite() || args.command_timeout_ms <= 0.0 {
        return Err("--command-timeout-ms must be finite and > 0".into());
    }
    let limits = Limits {
        max_force: args.max_force,
        max_rate: args.max_rate,
        max_damping: args.max_damping,
        stale_damping: args.stale_damping,
        command_timeout_ns: (args.command_timeout_ms * 1e6) as u64,
    };
    limits.validate()?;
    let dof = args.dof as usize;
    let period_ns = (1e9 / args.rate) as u64;
    let dt = 1.0 / args.rate;

    // The services, through the io library: it stamps every header (version, kind,
    // session id, epoch, sequence, send time) and validates what arrives.
    let e = |x: transport::TransportError| x.to_string();
    let names = ServiceNames::new(&args.session);
    let sid = session_id(&args.session);
    let node = transport::node(&format!("device-skeleton-{}", args.site)).map_err(e)?;
    let mut state_pub =
        WirePublisher::<DeviceState>::new(&node, &names.device_state(&args.site), sid)
            .map_err(e)?;
    let mut cmd_sub = WireSubscriber::<DeviceCommand>::new(
        &node,
        &names.device_command(&args.site),
        sid,
        limits.command_timeout_ns, // a restarted daemon is accepted after this silence
    )
    .map_err(e)?;
    eprintln!(
        "device_skeleton: publishing {} at {} Hz, dof {dof}; Ctrl-C stops",
        state_pub.name(),
        args.rate
    );

    let mut cmd: Option<DeviceCommand> = None; // last valid command
    let mut last_cmd_ns: Option<u64> = None; // its arrival time
    let mut force = [0.0; MAX_DOF]; // written last step
    let mut controller = u32::MAX; // last controller_state seen, for the log line
    let (mut stale_steps, mut rejected_steps) = (0u64, 0u64);

    clock::tighten_timer_slack();
    let start = clock::monotonic_ns();
    let mut schedule = clock::Schedule::new(start, period_ns);
    while !shutdown::requested() {
        let deadline = schedule.next_deadline();
        if !clock::sleep_until(deadline, shutdown::requested) {
            break; // interrupted by Ctrl-C
        }
        let now = clock::monotonic_ns();

        // 1. Drain the commands; keep the newest valid one.
        let mut round_trip_ns = 0;
        while let Some(c) = cmd_sub.receive_valid(now, |_, _| {}).map_err(e)? {
            if c.state_stamp_ns > 0 {
                // The daemon echoes the stamp of the state it answered.
                round_trip_ns = now.saturating_sub(c.state_stamp_ns);
            }
            if c.controller_state != controller {
                controller = c.controller_state;
                eprintln!("device_skeleton: controller_state {controller}");
            }
            cmd = Some(c);
            last_cmd_ns = Some(now);
        }

        // 2. Sensors, then the device's own safety, then the motors.
        let s = read_sensors();
        let fresh = safety::command_fresh(last_cmd_ns, now, limits.command_timeout_ns);
        let out = safety::actuator_force(cmd.as_ref(), fresh, &s.xdot, &force, dof, dt, &limits);
        force = out.force;
        write_actuators(&force);
        if out.status & device_status::COMMAND_STALE != 0 {
            stale_steps += 1;
        }
        if out.status & device_status::COMMAND_REJECTED != 0 {
            rejected_steps += 1;
        }

        // 3. Publish the state (the daemon needs `dof` and `xdot`; the rest is logged).
        let state = DeviceState {
            dof: args.dof,
            status: out.status,
            q: s.q,
            qdot: s.qdot,
            x: s.x,
            xdot: s.xdot,
            wrench: s.wrench,
            applied: force,
            device_time: now.saturating_sub(start) as f64 / 1e9,
            command_seq: cmd.map_or(u64::MAX, |c| c.header.seq),
            round_trip_ns,
            ..Default::default()
        };
        let _ = state_pub.publish(&state); // never blocks; failures are counted
        schedule.advance(clock::monotonic_ns());
    }

    write_actuators(&[0.0; MAX_DOF]);
    let rx = cmd_sub.validator().counters();
    eprintln!(
        "device_skeleton: stopped; states published {}, commands accepted {} (rejected {}), \
         steps with a stale command {stale_steps}, with an unusable command {rejected_steps}",
        state_pub.published(),
        rx.accepted,
        rx.rejected(),
    );
    Ok(())
}
