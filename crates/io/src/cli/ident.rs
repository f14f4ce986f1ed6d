//! `telerehab ident impedance LOG.mcap`: the \[lar\] identification of an arm's impedance from a
//! recorded session, offline.
//!
//! The log's device-state messages of one site (`telerehab/<session>/<site>/device/state`,
//! written by the session's logger) give one axis' handle position `x[axis]` (m) and the
//! force the human applies to the handle, `wrench[axis]` (N), at the device's rate (from
//! `device_time`). The core identifier (`telerehab_core::ident`: zero-phase pre-filter,
//! absorbed power `P = -f x'` and debounced onsets, eq. 27 least squares with the VAF window
//! search of Fig. 4) runs on them exactly as in the `lar-1dof` reproduction. The arm model is
//! `f = f* - (M x'' + B x' + K x)`: the identified M, B, K are those of the limb holding the
//! handle (the therapist's arm in \[lar\]).

use std::path::{Path, PathBuf};

use serde_json::{Value, json};
use telerehab_core::ident::{
    IdentConfig, IdentError, IdentScratch, OnsetConfig, fit_window, identify_axis, vaf,
};

use super::{CliError, warn};
use crate::logger::read::{LogContents, read_log, read_truncated};
use crate::wire::DeviceState;

/// The default site (`--site`): the therapist's device, whose arm \[lar\] identifies.
pub const DEFAULT_SITE: &str = "therapist";

/// What `telerehab ident --help` adds below the options.
pub const IMPEDANCE_AFTER_HELP: &str = "\
Input: an MCAP log written by `telerehab log` (or a session's logger); a log cut short by a
crash is read up to its last complete chunk (a warning says so). The channel used is
`telerehab/<session>/<SITE>/device/state`: `x[AXIS]` (m), `wrench[AXIS]` (N, the human's
force on the handle) and `device_time` (s, for the sample period).

Model ([lar] eqs. 13, 26-28): f = f* - (M x'' + B x' + K x). Per onset of absorbed power
(P = -f x' rising above --p-on, a run of at least --e-min, --t-ref apart) the least squares
M dx'' + B dx' + K dx = -df is fitted over windows of 100-1000 ms (10 ms steps); the window
T_w* is the feasible one (mean VAF > --vaf-min, at least one fit with M, B, K > 0) with the
most all-positive fits, the shortest on ties. M, B, K = the mean of its all-positive fits.

--json keys: file, topic, site, axis, samples, dt (s), duration (s), gaps (sample intervals
longer than 1.5 dt), truncated (bool), config.{fc_hz (null: no pre-filter), p_on_w, e_min_j,
t_ref_s, t_w_min_s, t_w_step_s, n_windows, vaf_min}, onsets (found), nb_tot (with a complete
longest window), t_w (s, T_w*), nb_pos, mean_vaf (%), m (kg), b (N s/m), k (N/m),
sd.{m,b,k} (sample SD of the all-positive fits), pushes[] ({index (sample), t (s, from the
first sample), m, b, k, vaf (%), positive (bool)} at T_w*), windows[] ({t_w, nb_pos,
mean_vaf, m, b, k}: the whole table; null where no fit is positive).

Errors: one line on stderr, `telerehab: error: ...`, naming the file, channel or flag.
Exit status: 0 success, 1 run-time failure (the identification found no onset or no
feasible window), 2 usage error (bad flag or argument, an axis the device does not have),
3 bad input file (unreadable or damaged log, no device channel for the site, too few or
non-finite samples).";

/// `telerehab ident ...`.
#[derive(Debug, clap::Subcommand)]
pub enum IdentCommand {
    /// Identify an arm's mass, damping and stiffness (M, B, K) from a session's MCAP log,
    /// per push, with the VAF window search of \[lar\].
    #[command(after_help = IMPEDANCE_AFTER_HELP)]
    Impedance(ImpedanceArgs),
}

impl IdentCommand {
    /// Runs the command; returns the text to print.
    pub fn run(&self) -> Result<String, CliError> {
        match self {
            IdentCommand::Impedance(a) => impedance(a),
        }
    }
}

/// The options of `telerehab ident impedance`.
#[derive(Debug, Clone, clap::Args)]
pub struct ImpedanceArgs {
    /// The session's MCAP log.
    pub log: PathBuf,
    /// The site whose device state is read (`patient`, `therapist`, or a device's own site
    /// name).
    #[arg(long, default_value = DEFAULT_SITE)]
    pub site: String,
    /// The Cartesian axis (slot of `x` and `wrench`), 0-based.
    #[arg(long, default_value_t = 0)]
    pub axis: usize,
    /// Pre-filter cut-off (Hz): 2nd-order Butterworth, forward-backward; 0 = none.
    #[arg(long, allow_negative_numbers = true, default_value_t = 20.0)]
    pub fc: f64,
    /// Onset power threshold (W).
    #[arg(long, allow_negative_numbers = true, default_value_t = OnsetConfig::DEFAULT.p_on)]
    pub p_on: f64,
    /// Minimum energy of an onset's run (J).
    #[arg(long, allow_negative_numbers = true, default_value_t = OnsetConfig::DEFAULT.e_min)]
    pub e_min: f64,
    /// Refractory time between onsets (s).
    #[arg(long, allow_negative_numbers = true, default_value_t = OnsetConfig::DEFAULT.t_ref)]
    pub t_ref: f64,
    /// Feasibility threshold on a window's mean VAF (%).
    #[arg(long, allow_negative_numbers = true, default_value_t = 95.0)]
    pub vaf_min: f64,
    /// Print one JSON object (keys below) instead of text.
    #[arg(long)]
    pub json: bool,
}

/// One axis' recorded samples.
#[derive(Debug, Clone)]
pub struct Recording {
    /// The channel read.
    pub topic: String,
    /// Handle position (m).
    pub x: Vec<f64>,
    /// The human's force on the handle (N).
    pub f: Vec<f64>,
    /// Sample period (s): the median of the `device_time` steps.
    pub dt: f64,
    /// Sample intervals longer than 1.5 `dt` (lost or late samples).
    pub gaps: usize,
    /// The log was read only up to its last complete chunk.
    pub truncated: bool,
}

/// Reads `site`'s device-state channel of the log at `path` and extracts `axis`.
pub fn read_recording(path: &Path, site: &str, axis: usize) -> Result<Recording, CliError> {
    let (log, truncated) = match read_log(path) {
        Ok(l) => (l, false),
        Err(full) => {
            let l = read_truncated(path).map_err(|e| CliError::input(e.to_string()))?;
            if l.total() == 0 {
                return Err(CliError::input(format!(
                    "{}: not a readable MCAP log ({})",
                    path.display(),
                    strip_path(&full.to_string(), path)
                )));
            }
            (l, true)
        }
    };
    let topic = find_topic(&log, path, site)?;
    let states: Vec<DeviceState> = log.decode(&topic).ok_or_else(|| {
        CliError::input(format!(
            "{}: a message on `{topic}` does not decode as {}",
            path.display(),
            <DeviceState as crate::wire::Wire>::SCHEMA_NAME
        ))
    })?;
    let dof = states.iter().map(|s| s.dof as usize).min().unwrap_or(0);
    if axis >= dof.min(crate::wire::MAX_DOF) {
        return Err(CliError::usage(format!(
            "--axis {axis}: the `{site}` device has {dof} axis(es) (0..{})",
            dof.saturating_sub(1)
        )));
    }
    let mut x = Vec::with_capacity(states.len());
    let mut f = Vec::with_capacity(states.len());
    for (i, s) in states.iter().enumerate() {
        for (name, v) in [
            ("x", s.x[axis]),
            ("wrench", s.wrench[axis]),
            ("device_time", s.device_time),
        ] {
            if !v.is_finite() {
                return Err(CliError::input(format!(
                    "{}: `{topic}` message {i}: {name}[{axis}] is not finite",
                    path.display()
                )));
            }
        }
        x.push(s.x[axis]);
        f.push(s.wrench[axis]);
    }
    let mut steps: Vec<f64> = states
        .windows(2)
        .map(|w| w[1].device_time - w[0].device_time)
        .collect();
    steps.sort_by(f64::total_cmp);
    let dt = steps.get(steps.len() / 2).copied().unwrap_or(f64::NAN);
    if !(dt > 0.0 && dt.is_finite()) {
        return Err(CliError::input(format!(
            "{}: `{topic}` has {} samples and no increasing `device_time`: no sample period",
            path.display(),
            states.len()
        )));
    }
    let gaps = steps.iter().filter(|&&s| s > 1.5 * dt).count();
    Ok(Recording {
        topic,
        x,
        f,
        dt,
        gaps,
        truncated,
    })
}

/// The device-state topic of `site` (`.../<site>/device/state`); the error lists the sites
/// the log has.
fn find_topic(log: &LogContents, path: &Path, site: &str) -> Result<String, CliError> {
    let suffix = format!("/{site}/device/state");
    let found: Vec<&String> = log
        .topics
        .iter()
        .filter(|(t, m)| t.ends_with(&suffix) && !m.is_empty())
        .map(|(t, _)| t)
        .collect();
    match found.as_slice() {
        [one] => Ok((*one).clone()),
        [] => {
            let sites: Vec<&str> = log
                .topics
                .iter()
                .filter(|(_, m)| !m.is_empty())
                .filter_map(|(t, _)| t.strip_suffix("/device/state"))
                .filter_map(|t| t.rsplit('/').next())
                .collect();
            let have = if sites.is_empty() {
                "none".to_string()
            } else {
                sites.join(", ")
            };
            Err(CliError::input(format!(
                "{}: no device-state messages for --site `{site}` (`telerehab/<session>{suffix}`); sites with device state in this log: {have}",
                path.display()
            )))
        }
        many => Err(CliError::input(format!(
            "{}: {} sessions have `{suffix}`: {}",
            path.display(),
            many.len(),
            many.iter()
                .map(|s| s.as_str())
                .collect::<Vec<_>>()
                .join(", ")
        ))),
    }
}

/// `path: ` removed from a reader's message (the caller names the file once).
fn strip_path(msg: &str, path: &Path) -> String {
    let prefix = format!("{}: ", path.display());
    msg.strip_prefix(&prefix).unwrap_or(msg).to_string()
}

/// The identifier's configuration from the flags (errors name the flag).
pub fn config(a: &ImpedanceArgs, dt: f64) -> Result<IdentConfig, CliError> {
    let flag = |e: telerehab_core::ConfigError| {
        let name = match e.parameter() {
            "p_on" => "--p-on",
            "e_min" => "--e-min",
            "t_ref" => "--t-ref",
            "vaf_min" => "--vaf-min",
            "fc" => "--fc",
            other => other,
        };
        CliError::usage(format!("{name}: {e}"))
    };
    if !(a.fc >= 0.0 && a.fc.is_finite()) {
        return Err(CliError::usage(format!(
            "--fc: {} is not a cut-off >= 0 Hz",
            a.fc
        )));
    }
    let onset = OnsetConfig::new(a.p_on, a.e_min, a.t_ref).map_err(flag)?;
    let base = IdentConfig::paper(dt).map_err(flag)?;
    IdentConfig {
        fc: (a.fc > 0.0).then_some(a.fc),
        onset,
        vaf_min: a.vaf_min,
        ..base
    }
    .validated()
    .map_err(flag)
}

/// Runs the identification on a recording; returns the JSON object of `--json`.
pub fn identify(rec: &Recording, cfg: &IdentConfig) -> Result<Value, CliError> {
    let n = rec.x.len();
    let w_max = cfg.window_samples(cfg.n_windows - 1);
    if n < w_max + 3 {
        return Err(CliError::input(format!(
            "`{}` has {n} samples ({:.3} s); the identification needs more than {} (the longest window, {:.2} s, after an onset)",
            rec.topic,
            n as f64 * rec.dt,
            w_max + 2,
            cfg.window(cfg.n_windows - 1)
        )));
    }
    // Onsets are at least t_ref apart: this capacity holds them all.
    let cap = if cfg.onset.t_ref > 0.0 {
        ((n as f64 * cfg.dt / cfg.onset.t_ref) as usize + 2).min(n)
    } else {
        n
    };
    let (mut p, mut f, mut v, mut a, mut power) = (
        vec![0.0; n],
        vec![0.0; n],
        vec![0.0; n],
        vec![0.0; n],
        vec![0.0; n],
    );
    let mut onsets = vec![0usize; cap.max(1)];
    let mut s = IdentScratch {
        p: &mut p,
        f: &mut f,
        v: &mut v,
        a: &mut a,
        power: &mut power,
        onsets: &mut onsets,
    };
    let id = identify_axis(&rec.x, &rec.f, cfg, &mut s).map_err(|e| {
        let hint = match e {
            IdentError::NoOnset => format!(
                " (p_on = {} W, e_min = {} J, t_ref = {} s: no push moved the arm, or too late in the record)",
                cfg.onset.p_on, cfg.onset.e_min, cfg.onset.t_ref
            ),
            _ => String::new(),
        };
        CliError::new(format!("`{}`: {e}{hint}", rec.topic))
    })?;
    let best = *id.best();
    let w = cfg.window_samples(id.chosen);
    let mut pushes = Vec::new();
    for &kp in s.onsets[..id.onsets.min(cap)].iter() {
        if kp + w_max >= n {
            continue; // as the window search: the longest window must fit
        }
        let fit = fit_window(s.p, s.v, s.a, s.f, kp, w);
        pushes.push(match fit {
            Some(fit) => json!({
                "index": kp,
                "t": kp as f64 * cfg.dt,
                "m": fit.theta[0],
                "b": fit.theta[1],
                "k": fit.theta[2],
                "vaf": num(vaf(&fit)),
                "positive": fit.all_positive(),
            }),
            None => json!({
                "index": kp, "t": kp as f64 * cfg.dt, "m": null, "b": null, "k": null,
                "vaf": null, "positive": false,
            }),
        });
    }
    let windows: Vec<Value> = id.table[..id.n_windows]
        .iter()
        .map(|r| {
            json!({
                "t_w": r.t_w,
                "nb_pos": r.nb_pos,
                "mean_vaf": num(r.vaf_avg),
                "m": num(r.mean[0]),
                "b": num(r.mean[1]),
                "k": num(r.mean[2]),
            })
        })
        .collect();
    Ok(json!({
        "topic": rec.topic,
        "samples": n,
        "dt": rec.dt,
        "duration": n as f64 * rec.dt,
        "gaps": rec.gaps,
        "truncated": rec.truncated,
        "config": {
            "fc_hz": cfg.fc,
            "p_on_w": cfg.onset.p_on,
            "e_min_j": cfg.onset.e_min,
            "t_ref_s": cfg.onset.t_ref,
            "t_w_min_s": cfg.t_w_min,
            "t_w_step_s": cfg.t_w_step,
            "n_windows": cfg.n_windows,
            "vaf_min": cfg.vaf_min,
        },
        "onsets": id.onsets,
        "nb_tot": id.nb_tot,
        "t_w": best.t_w,
        "nb_pos": best.nb_pos,
        "mean_vaf": num(best.vaf_avg),
        "m": best.mean[0],
        "b": best.mean[1],
        "k": best.mean[2],
        "sd": {"m": best.sd[0], "b": best.sd[1], "k": best.sd[2]},
        "pushes": pushes,
        "windows": windows,
    }))
}

/// A finite number, else JSON null.
fn num(x: f64) -> Value {
    if x.is_finite() { json!(x) } else { Value::Null }
}

/// `telerehab ident impedance`.
pub fn impedance(a: &ImpedanceArgs) -> Result<String, CliError> {
    // The flags first (a usage error before reading the file), at a nominal 1 kHz.
    config(a, 1e-3)?;
    let rec = read_recording(&a.log, &a.site, a.axis)?;
    if rec.truncated {
        warn(&format!(
            "{}: the log is incomplete (no summary or a damaged end); read up to its last complete chunk",
            a.log.display()
        ));
    }
    if rec.gaps > 0 {
        warn(&format!(
            "`{}`: {} sample interval(s) longer than 1.5 dt = {:.3} ms; the identifier assumes uniform samples",
            rec.topic,
            rec.gaps,
            1.5e3 * rec.dt
        ));
    }
    let cfg = config(a, rec.dt)?;
    let mut v = identify(&rec, &cfg)?;
    if let Value::Object(o) = &mut v {
        o.insert("file".into(), json!(a.log.display().to_string()));
        o.insert("site".into(), json!(a.site));
        o.insert("axis".into(), json!(a.axis));
    }
    Ok(if a.json { v.to_string() } else { render(&v) })
}

/// The text form of the result.
pub fn render(v: &Value) -> String {
    let f = |k: &str| v[k].as_f64().unwrap_or(f64::NAN);
    let mut out = format!(
        "{} (site {}, axis {}): {} samples, dt {:.3} ms, {:.1} s{}\n",
        v["topic"].as_str().unwrap_or(""),
        v["site"].as_str().unwrap_or(""),
        v["axis"],
        v["samples"],
        1e3 * f("dt"),
        f("duration"),
        if v["gaps"].as_u64().unwrap_or(0) > 0 {
            format!(", {} gaps", v["gaps"])
        } else {
            String::new()
        }
    );
    out.push_str(&format!(
        "onsets {}, with a complete window {}; T_w* = {:.0} ms, Nb_pos {}/{}, mean VAF {:.2} %\n",
        v["onsets"],
        v["nb_tot"],
        1e3 * f("t_w"),
        v["nb_pos"],
        v["nb_tot"],
        f("mean_vaf")
    ));
    out.push_str("push   t (s)      M (kg)   B (N s/m)    K (N/m)   VAF (%)\n");
    if let Some(p) = v["pushes"].as_array() {
        for (i, q) in p.iter().enumerate() {
            let g = |k: &str| q[k].as_f64().unwrap_or(f64::NAN);
            out.push_str(&format!(
                "{i:>4} {:>7.3} {:>11.4} {:>11.3} {:>10.2} {:>9.2}{}\n",
                g("t"),
                g("m"),
                g("b"),
                g("k"),
                g("vaf"),
                if q["positive"].as_bool() == Some(true) {
                    ""
                } else {
                    "  (not all positive: excluded)"
                }
            ));
        }
    }
    out.push_str("windows (every 50 ms; all in --json): T_w (ms)  Nb_pos  VAF (%)  M  B  K\n");
    if let Some(w) = v["windows"].as_array() {
        for r in w.iter().step_by(5) {
            let g = |k: &str| r[k].as_f64().unwrap_or(f64::NAN);
            out.push_str(&format!(
                "  {:>6.0} {:>6} {:>9.2} {:>9.4} {:>9.3} {:>9.2}\n",
                1e3 * g("t_w"),
                r["nb_pos"],
                g("mean_vaf"),
                g("m"),
                g("b"),
                g("k")
            ));
        }
    }
    out.push_str(&format!(
        "identified: M = {:.4} kg, B = {:.3} N s/m, K = {:.2} N/m (SD {:.4}, {:.3}, {:.2})\n",
        f("m"),
        f("b"),
        f("k"),
        v["sd"]["m"].as_f64().unwrap_or(f64::NAN),
        v["sd"]["b"].as_f64().unwrap_or(f64::NAN),
        v["sd"]["k"].as_f64().unwrap_or(f64::NAN)
    ));
    out
}
