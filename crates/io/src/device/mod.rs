//! `telerehab device --sim ROBOT`: a simulated device with its simulated human, publishing
//! its state and applying commands at its own 1 kHz clock, exactly as a hardware driver
//! would. The simulated device (telerehab-sim's [`SimulatedDevice`], built by name from sim's
//! device registry) is stepped by this iceoryx2 loop; a vendor driver replaces this process.
//!
//! The device has its own safety: a command older than `command_timeout_ms` (or none) is
//! replaced by zero force with the last commanded damping, and the state says so.

use std::collections::BTreeMap;

use clap::Args;
use serde::{Deserialize, Serialize};
use telerehab_sim::device::{self as sim_device, SimulatedDevice};

use crate::daemon::timing::{LoopTiming, TimingSummary};
use crate::transport::{self, ServiceNames, WirePublisher, WireSubscriber, clock, shutdown};
use crate::wire::{
    DeviceCommand, DeviceState, MAX_DOF, RejectCounters, command_mode, device_status, session_id,
};

// The simulated devices fill the wire's slots one for one.
const _: () = assert!(sim_device::MAX_DOF == MAX_DOF);

/// Degrees of freedom of the simulated device `name` without building it (what the device
/// process publishes as `dof`; sim's device registry), or why it cannot be simulated.
pub fn dof_of(name: &str) -> Result<u32, String> {
    sim_device::simulated(name)
        .map(|id| id.dof() as u32)
        .map_err(|e| e.to_string())
}

/// Builds the simulated device `name` (sim's registry).
pub fn simulated_device(name: &str) -> Result<Box<dyn SimulatedDevice>, String> {
    sim_device::by_name(name).map_err(|e| e.to_string())
}

/// Run a simulated device.
#[derive(Debug, Clone, Args)]
pub struct DeviceArgs {
    /// Simulated robot (sim's device registry): `lti1` (1-DOF master 1/(2s+2) held by a
    /// limb 1/(s+8)), or a rapier robot `planar2`, `phantom3`, `handle1`.
    #[arg(long, default_value = "lti1")]
    pub sim: String,
    /// Session name.
    #[arg(long, default_value = "default")]
    pub session: String,
    /// Site whose device this is.
    #[arg(long, default_value = "patient")]
    pub site: String,
    /// Physics and publishing rate (Hz).
    #[arg(long, default_value_t = 1000.0)]
    pub rate: f64,
    /// Commands older than this are replaced by zero force (ms).
    #[arg(long, default_value_t = 20.0)]
    pub command_timeout_ms: f64,
    /// Write stats JSON here on exit.
    #[arg(long)]
    pub stats: Option<String>,
}

/// What a device reports on exit.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DeviceStats {
    /// Loop timing.
    pub timing: TimingSummary,
    /// Messages published per service.
    pub published: BTreeMap<String, u64>,
    /// Command receiver counters.
    pub command_rx: RejectCounters,
    /// Iterations with a stale (or no) command.
    pub stale_command_steps: u64,
    /// Median round trip state -> daemon -> command (us), quantised by both 1 kHz clocks.
    pub round_trip_p50_us: f64,
}

/// Runs the device until SIGINT/SIGTERM.
pub fn run(args: &DeviceArgs) -> Result<DeviceStats, String> {
    let mut plant = simulated_device(&args.sim)?;
    if !args.rate.is_finite() || !(10.0..=10_000.0).contains(&args.rate) {
        return Err("--rate must be in [10, 10000] Hz".into());
    }
    let e = |x: transport::TransportError| x.to_string();
    let names = ServiceNames::new(&args.session);
    let sid = session_id(&args.session);
    let period_ns = (1e9 / args.rate) as u64;
    let dt = 1.0 / args.rate;
    let timeout_ns = (args.command_timeout_ms * 1e6) as u64;
    let node = transport::node(&format!("telerehab-device-{}", args.site)).map_err(e)?;
    let mut state_pub =
        WirePublisher::<DeviceState>::new(&node, &names.device_state(&args.site), sid)
            .map_err(e)?;
    let mut cmd_sub = WireSubscriber::<DeviceCommand>::new(
        &node,
        &names.device_command(&args.site),
        sid,
        timeout_ns,
    )
    .map_err(e)?;
    let mut timing = LoopTiming::new(period_ns);
    let mut rtt = LoopTiming::new(period_ns);
    let mut cmd = DeviceCommand::default();
    let mut last_cmd_ns: Option<u64> = None;
    let mut have_new = false;
    let mut stale_steps = 0u64;
    let dof = plant.dof();

    clock::tighten_timer_slack();
    let start = clock::monotonic_ns();
    let mut schedule = clock::Schedule::new(start, period_ns);
    let mut k: u64 = 0;
    while !shutdown::requested() {
        let deadline = schedule.next_deadline();
        if !clock::sleep_until(deadline, shutdown::requested) {
            break;
        }
        let now = clock::monotonic_ns();
        timing.record(now.saturating_sub(deadline));
        while let Some(c) = cmd_sub.receive_valid(now, |_, _| {}).map_err(e)? {
            cmd = c;
            last_cmd_ns = Some(now);
            have_new = true;
        }
        let fresh = last_cmd_ns.is_some_and(|t| now.saturating_sub(t) <= timeout_ns);
        let out = plant.output();
        let mut f_act = [0.0; MAX_DOF];
        let mut status = device_status::OK;
        // A stale command keeps only its damping (the last one received); the force drops.
        if !fresh {
            stale_steps += 1;
            status |= device_status::COMMAND_STALE;
        }
        let drive = fresh && cmd.mode != command_mode::IDLE;
        for (i, f) in f_act.iter_mut().enumerate().take(dof) {
            let ff = if drive { cmd.value[i] } else { 0.0 };
            *f = ff - cmd.damping[i] * out.xdot[i];
        }
        let t = k as f64 * dt;
        plant.step(t, dt, &f_act);
        let o = plant.output();
        let mut round_trip_ns = 0;
        if have_new && cmd.state_stamp_ns > 0 {
            round_trip_ns = now.saturating_sub(cmd.state_stamp_ns);
            rtt.record(round_trip_ns);
            have_new = false;
        }
        let st = DeviceState {
            dof: dof as u32,
            status,
            q: o.q,
            qdot: o.qdot,
            x: o.x,
            xdot: o.xdot,
            wrench: o.wrench,
            applied: f_act,
            device_time: t + dt,
            command_seq: if last_cmd_ns.is_some() {
                cmd.header.seq
            } else {
                u64::MAX
            },
            round_trip_ns,
            ..Default::default()
        };
        let _ = state_pub.publish(&st);
        k += 1;
        schedule.advance(clock::monotonic_ns());
    }
    std::thread::sleep(std::time::Duration::from_millis(crate::daemon::LINGER_MS));
    let mut published = BTreeMap::new();
    published.insert(state_pub.name().to_string(), state_pub.published());
    let stats = DeviceStats {
        timing: timing.summary(),
        published,
        command_rx: cmd_sub.validator().counters(),
        stale_command_steps: stale_steps,
        round_trip_p50_us: rtt.quantile_us(0.5),
    };
    if let Some(path) = &args.stats {
        let text = serde_json::to_string_pretty(&stats).map_err(|x| x.to_string())?;
        std::fs::write(path, text).map_err(|x| format!("writing {path}: {x}"))?;
    }
    Ok(stats)
}

/// CLI entry: runs the device; returns the exit code ([`crate::cli::exit`]: 2 for a bad
/// `--sim` or `--rate`, 1 for a run-time failure), printing one `telerehab: error:` line.
pub fn cli_run(args: &DeviceArgs) -> i32 {
    use crate::cli::{exit, fail};
    if let Err(e) = dof_of(&args.sim) {
        return fail(exit::USAGE, &format!("--sim: {e}"));
    }
    if !args.rate.is_finite() || !(10.0..=10_000.0).contains(&args.rate) {
        return fail(
            exit::USAGE,
            &format!("--rate: {} Hz is outside [10, 10000]", args.rate),
        );
    }
    shutdown::install();
    match run(args) {
        Ok(_) => exit::OK,
        Err(e) => fail(exit::RUNTIME, &e),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_dof_table_matches_the_built_devices() {
        for name in ["lti1", "handle1", "planar2", "phantom3"] {
            assert_eq!(
                dof_of(name).unwrap() as usize,
                simulated_device(name).unwrap().dof(),
                "{name}"
            );
        }
        assert!(dof_of("planar9").unwrap_err().contains("planar9"));
        assert!(dof_of("phantom3_locked").is_err());
    }

    #[test]
    fn unknown_robot_is_refused_by_name() {
        assert!(simulated_device("lti1").is_ok());
        assert!(
            simulated_device("planar9")
                .err()
                .unwrap()
                .contains("planar9")
        );
    }
}
