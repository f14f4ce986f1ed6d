//! `telerehab device --sim ROBOT`: a simulated device with its simulated human, publishing
//! its state and applying commands at its own 1 kHz clock, exactly as a hardware driver
//! would. The simulated device (telerehab-sim's [`SimulatedDevice`], built by name from sim's
//! device registry) is stepped by this iceoryx2 loop; a vendor driver replaces this process.
//!
//! The device is the loop's clock: after each state it notifies the state's event service
//! (an iceoryx2 event of the same name), which wakes the daemon; the daemon notifies the
//! command's event service back and the device takes the command as it arrives (while it
//! sleeps to its next step), so the command computed from state k is applied at step k+1.
//! The round trip it reports (`round_trip_ns`, stats `round_trip_p50_us`/`p99`) runs from the
//! state's publish stamp to the command's arrival. A controller that does not notify is read
//! at the device's next step (the round trip is then about one period).
//!
//! The device has its own safety, independent of the daemon ([`guard`]): a command older
//! than `command_timeout_ms` (or none) is replaced by zero force with the last commanded
//! damping, and the state says so; a command above the device's own force or damping limit,
//! or non-finite, is refused and counted; repeated refusals latch the device's safe state;
//! the applied force is rate-limited and saturated. A vendor driver plugs in behind the
//! same checks (see [`guard`]).

pub mod guard;
pub mod inject;

use std::collections::BTreeMap;

use clap::Args;
use serde::{Deserialize, Serialize};
use telerehab_sim::device::{self as sim_device, SimulatedDevice};

use crate::daemon::timing::{LoopTiming, TimingSummary};
use crate::transport::wake::{Wake, WakeListener, WakeNotifier};
use crate::transport::{self, ServiceNames, WirePublisher, WireSubscriber, clock, shutdown};
use crate::wire::{
    DeviceCommand, DeviceState, MAX_DOF, RejectCounters, command_mode, device_status, session_id,
};
use guard::{CommandGuard, DeviceLimits, GuardCounters, Refusal};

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

/// Checks `guide_start` (s) for the simulated robot `robot`: only `aan_therapist3` has a
/// therapist who guides, from a time in [0, 86400] s. Errors name `key`.
pub fn check_guide_start(key: &str, robot: &str, t: f64) -> Result<(), String> {
    if robot != sim_device::DeviceId::AanTherapist3.name() {
        return Err(format!(
            "key `{key}`: only `aan_therapist3` has a guiding therapist, not `{robot}`"
        ));
    }
    telerehab_core::error::check_range("guide_start", t, 0.0, 86_400.0)
        .map(|_| ())
        .map_err(|e| format!("key `{key}`: {e}"))
}

/// The simulated device of `args` (`--sim`, and `--guide-start` for `aan_therapist3`).
fn device_of(args: &DeviceArgs) -> Result<Box<dyn SimulatedDevice>, String> {
    match args.guide_start {
        None => simulated_device(&args.sim),
        Some(t) => {
            check_guide_start("--guide-start", &args.sim, t)?;
            sim_device::aan::AanDevice::therapist_guiding_from(t)
                .map(|d| Box::new(d) as Box<dyn SimulatedDevice>)
                .map_err(|e| e.to_string())
        }
    }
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
    /// The device's own force limit: commands whose force norm exceeds it are refused,
    /// the applied force never exceeds it (N).
    #[arg(long, default_value_t = 30.0, value_name = "N")]
    pub max_force: f64,
    /// The device's own limit on the rise of the applied force (N/s).
    #[arg(long, default_value_t = 5000.0, value_name = "N_PER_S")]
    pub max_rate: f64,
    /// Largest damping a command may ask for (N s/m).
    #[arg(long, default_value_t = 50.0, value_name = "N_S_PER_M")]
    pub max_damping: f64,
    /// Refused commands within one second that latch the device's safe state.
    #[arg(long, default_value_t = 5, value_name = "COUNT")]
    pub violations_to_safe: u32,
    /// Ask for no real-time privileges (by default: memory locking and SCHED_FIFO when
    /// permitted, reported in the stats).
    #[arg(long)]
    pub no_rt: bool,
    /// SCHED_FIFO priority asked for, 1..=99 (0: the ordinary scheduler).
    #[arg(long, default_value_t = crate::transport::rt::DEFAULT_FIFO_PRIORITY, value_name = "PRIORITY")]
    pub rt_priority: u8,
    /// Pin the device loop to this CPU (0-based).
    #[arg(long, value_name = "CPU")]
    pub cpu: Option<usize>,
    /// Hold a CPU wake-up latency request (us, 0..=1000000) while the device runs: idle
    /// CPUs wake within it (0: they poll, at full power). Needs write access to
    /// /dev/cpu_dma_latency (root); refused requests are reported in the stats.
    #[arg(long, value_name = "US", value_parser = crate::transport::cpu_latency::flag_parser())]
    pub cpu_latency_us: Option<u32>,
    /// `aan_therapist3` only: when its therapist starts guiding (s of device time; default
    /// 50).
    #[arg(long, value_name = "S")]
    pub guide_start: Option<f64>,
    /// Fault injection (safety tests): publish NaN in the state's field FIELD (`q`, `qdot`
    /// or `wrench`) from START for DURATION s of device time; repeatable ([`inject`]).
    #[arg(long, value_name = "FIELD:START:DURATION", value_parser = inject::NonFiniteFault::parse)]
    pub inject_non_finite: Vec<inject::NonFiniteFault>,
}

impl DeviceArgs {
    /// The real-time requests from the flags.
    pub fn rt(&self) -> crate::transport::rt::RtConfig {
        if self.no_rt {
            return crate::transport::rt::RtConfig::off();
        }
        crate::transport::rt::RtConfig {
            fifo_priority: self.rt_priority,
            cpu: self.cpu,
            cpu_latency_us: self.cpu_latency_us,
            ..Default::default()
        }
    }

    /// The device's own limits from the flags (safe damping 2 N s/m, the watchdog's).
    pub fn limits(&self) -> DeviceLimits {
        DeviceLimits {
            max_force: self.max_force,
            max_rate: self.max_rate,
            max_damping: self.max_damping,
            violations_to_safe: self.violations_to_safe,
            ..DeviceLimits::default()
        }
    }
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
    /// Median round trip state -> daemon -> command (us): from the state's publish stamp to
    /// the device's receipt of the command computed from it.
    pub round_trip_p50_us: f64,
    /// 99th percentile of the same round trip (us).
    #[serde(default)]
    pub round_trip_p99_us: f64,
    /// The device's own command guard: admitted, refused by reason, limited steps, safe
    /// state ([`guard`]).
    #[serde(default)]
    pub guard: GuardCounters,
    /// The device's own limits.
    #[serde(default)]
    pub limits: Option<DeviceLimits>,
    /// Largest norm of the force applied over the run (N).
    #[serde(default)]
    pub max_applied: f64,
    /// Publisher epoch per service.
    #[serde(default)]
    pub epochs: BTreeMap<String, u64>,
    /// Real-time privileges granted.
    #[serde(default)]
    pub rt: crate::transport::rt::RtReport,
    /// States published with an injected NaN (`--inject-non-finite`).
    #[serde(default)]
    pub injected_non_finite: u64,
}

/// The device's command input: the validated subscriber, the latest admitted command and
/// when it arrived, and the round trip of each new command (from the stamp of the state it
/// answers to its arrival here).
struct Inbox {
    sub: WireSubscriber<DeviceCommand>,
    cmd: DeviceCommand,
    /// Arrival of the latest admitted command (ns), `None` before the first.
    last_cmd_ns: Option<u64>,
    /// A command was refused since the last step.
    refused: bool,
    /// Round trip of the newest command since the last step (ns; 0: none).
    round_trip_ns: u64,
    rtt: LoopTiming,
    /// The device takes joint torques (else such commands are refused).
    joint_torque: bool,
}

impl Inbox {
    /// Takes every command received by `now` (ns): each passes the wire's validation and
    /// the device's own limits ([`CommandGuard::admit`]) or is refused, never applied.
    fn drain(
        &mut self,
        now: u64,
        guard: &mut CommandGuard,
    ) -> Result<(), transport::TransportError> {
        let mut non_finite = 0u32;
        let mut newest_stamp = None;
        while let Some(c) = self.sub.receive_valid(now, |_, r| {
            if r == crate::wire::Reject::NonFinite {
                non_finite += 1;
            }
        })? {
            // A joint-torque command to a device without joint actuation is refused.
            if c.mode == command_mode::JOINT_TORQUE && !self.joint_torque {
                guard.violation(Refusal::Mode, now);
                self.refused = true;
                continue;
            }
            // The device's own limits: a refused command is never applied.
            if guard.admit(&c, now).is_err() {
                self.refused = true;
                continue;
            }
            self.cmd = c;
            self.last_cmd_ns = Some(now);
            newest_stamp = Some(c.state_stamp_ns);
        }
        for _ in 0..non_finite {
            guard.violation(Refusal::NonFinite, now);
            self.refused = true;
        }
        if let Some(stamp) = newest_stamp.filter(|&s| s > 0) {
            let r = now.saturating_sub(stamp);
            self.rtt.record(r);
            self.round_trip_ns = r;
        }
        Ok(())
    }
}

/// Runs the device until SIGINT/SIGTERM.
pub fn run(args: &DeviceArgs) -> Result<DeviceStats, String> {
    let mut plant = device_of(args)?;
    if !args.rate.is_finite() || !(10.0..=10_000.0).contains(&args.rate) {
        return Err("--rate must be in [10, 10000] Hz".into());
    }
    let limits = args.limits();
    limits.validate()?;
    let e = |x: transport::TransportError| x.to_string();
    let names = ServiceNames::new(&args.session);
    let sid = session_id(&args.session);
    let period_ns = (1e9 / args.rate) as u64;
    let dt = 1.0 / args.rate;
    let timeout_ns = (args.command_timeout_ms * 1e6) as u64;
    // One device per session and site on this machine (refused naming the holder's pid).
    let _claim = transport::claim::claim(&args.session, &format!("device-{}", args.site))
        .map_err(|x| x.to_string())?;
    let node = transport::node(&format!("telerehab-device-{}", args.site)).map_err(e)?;
    let mut state_pub =
        WirePublisher::<DeviceState>::new(&node, &names.device_state(&args.site), sid)
            .map_err(e)?;
    let cmd_sub = WireSubscriber::<DeviceCommand>::new(
        &node,
        &names.device_command(&args.site),
        sid,
        timeout_ns,
    )
    .map_err(e)?;
    // The daemon is woken by our state's notification and notifies its command back: the
    // command is taken (checked, time-stamped) as it arrives, and applied at the next step.
    let mut state_wake = WakeNotifier::new(&node, &names.device_state(&args.site)).map_err(e)?;
    let command_wake = WakeListener::new(&node, &names.device_command(&args.site)).map_err(e)?;
    let mut timing = LoopTiming::new(period_ns);
    let mut inbox = Inbox {
        sub: cmd_sub,
        cmd: DeviceCommand::default(),
        last_cmd_ns: None,
        refused: false,
        round_trip_ns: 0,
        rtt: LoopTiming::new(period_ns),
        joint_torque: plant.supports_joint_torque(),
    };
    let mut stale_steps = 0u64;
    let dof = plant.dof();
    let mut guard = CommandGuard::new(limits, dof);
    let rt = transport::rt::apply(&args.rt());
    let mut max_applied = 0.0f64;
    let mut injected = 0u64;

    clock::tighten_timer_slack();
    let start = clock::monotonic_ns();
    let mut schedule = clock::Schedule::new(start, period_ns);
    let mut k: u64 = 0;
    'run: while !shutdown::requested() {
        let deadline = schedule.next_deadline();
        // Sleep to the step's deadline; a command announced on the way is taken at once.
        loop {
            match command_wake.wait_until(deadline, shutdown::requested) {
                Wake::Event(at) => inbox.drain(at, &mut guard).map_err(e)?,
                Wake::Deadline(_) => break,
                Wake::Interrupted => break 'run,
            }
        }
        let now = clock::monotonic_ns();
        timing.record(now.saturating_sub(deadline));
        // Commands that were not announced (a controller that does not notify).
        inbox.drain(now, &mut guard).map_err(e)?;
        let refused_now = core::mem::take(&mut inbox.refused);
        let fresh = inbox
            .last_cmd_ns
            .is_some_and(|t| now.saturating_sub(t) <= timeout_ns);
        let out = plant.output();
        let mut status = device_status::OK;
        if refused_now {
            status |= device_status::COMMAND_REJECTED;
        }
        // A stale command keeps only its damping (the last one received); the force drops.
        if !fresh {
            stale_steps += 1;
            status |= device_status::COMMAND_STALE;
        }
        let cmd = inbox.cmd;
        // Joint torques (and their damping) act on the joints, a Cartesian force at the
        // handle; a stale command keeps the space of the last one.
        let joint = cmd.mode == command_mode::JOINT_TORQUE;
        let v = if joint { &out.qdot } else { &out.xdot };
        let (f_act, shaped) = guard.actuate(fresh.then_some(&cmd), &cmd.damping, v, dt);
        status |= shaped;
        max_applied = max_applied.max(f_act[..dof].iter().map(|x| x * x).sum::<f64>().sqrt());
        let t = k as f64 * dt;
        if joint {
            plant.step_joint(t, dt, &f_act);
        } else {
            plant.step(t, dt, &f_act);
        }
        let o = plant.output();
        let round_trip_ns = core::mem::take(&mut inbox.round_trip_ns);
        let mut st = DeviceState {
            dof: dof as u32,
            status,
            q: o.q,
            qdot: o.qdot,
            x: o.x,
            xdot: o.xdot,
            wrench: o.wrench,
            applied: f_act,
            device_time: t + dt,
            command_seq: if inbox.last_cmd_ns.is_some() {
                cmd.header.seq
            } else {
                u64::MAX
            },
            round_trip_ns,
            ..Default::default()
        };
        // A failed sensor, when a fault is injected (`--inject-non-finite`).
        let hit = args
            .inject_non_finite
            .iter()
            .fold(false, |hit, f| f.apply(&mut st, dof) | hit);
        injected += u64::from(hit);
        let _ = state_pub.publish(&st);
        state_wake.notify();
        k += 1;
        schedule.advance(clock::monotonic_ns());
    }
    std::thread::sleep(std::time::Duration::from_millis(crate::daemon::LINGER_MS));
    let mut published = BTreeMap::new();
    published.insert(state_pub.name().to_string(), state_pub.published());
    let mut epochs = BTreeMap::new();
    epochs.insert(state_pub.name().to_string(), state_pub.next_header().epoch);
    let stats = DeviceStats {
        timing: timing.summary(),
        published,
        command_rx: inbox.sub.validator().counters(),
        stale_command_steps: stale_steps,
        round_trip_p50_us: inbox.rtt.quantile_us(0.5),
        round_trip_p99_us: inbox.rtt.quantile_us(0.99),
        guard: guard.counters(),
        limits: Some(limits),
        max_applied,
        epochs,
        rt,
        injected_non_finite: injected,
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
    if let Err(e) = args.limits().validate() {
        return fail(exit::USAGE, &e);
    }
    if let Err(e) = args.rt().validate_at("--") {
        return fail(exit::USAGE, &e.replace("--fifo_priority", "--rt-priority"));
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
    fn guide_start_is_for_the_aan_therapist_only_and_in_range() {
        assert!(check_guide_start("k", "aan_therapist3", 5.0).is_ok());
        let e = check_guide_start("k", "phantom3", 5.0).unwrap_err();
        assert!(e.contains("`k`") && e.contains("aan_therapist3"), "{e}");
        for bad in [-1.0, f64::NAN, 1e6] {
            let e = check_guide_start("k", "aan_therapist3", bad).unwrap_err();
            assert!(e.contains("`k`"), "{e}");
        }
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
