//! Rendering of reports: the human-readable table and the files of `--out`. The JSON
//! object of `--json` is sim's ([`Report::to_json`]) and is not touched here.
//!
//! Every number a person reads goes through [`number`] (4 significant digits, scientific
//! notation outside `[1e-3, 1e6)`), counts through [`count`], and a metric's unit comes from
//! the one table [`UNITS`].

use std::path::{Path, PathBuf};

use serde_json::Value;
use telerehab_sim::Report;

use super::CliError;

/// What a metric's number is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Unit {
    /// A physical quantity in this SI unit (`m/s`, `N s/m`, ...).
    Si(&'static str),
    /// A dimensionless ratio or fraction (printed as a fraction, unit `[1]`, as in JSON).
    Ratio,
    /// A number of things (printed as an integer, no unit).
    Count,
}

/// The units of the metric keys, by segment name. A key's unit is the one of its innermost
/// segment found here (`packets.mtdpc.forward.lost` -> `lost`, `frr.mtdpc.assistive` ->
/// `frr`, `parameters.max_force` -> `max_force`). Sources: sim's reproductions and metrics
/// (\[mtdpc\], \[projection\]).
pub const UNITS: &[(&str, Unit)] = &[
    // Velocities (m/s).
    ("mean_abs_v", Unit::Si("m/s")),
    ("peak_abs_v", Unit::Si("m/s")),
    ("peak_v", Unit::Si("m/s")),
    ("peak_after_switch", Unit::Si("m/s")),
    ("peak_steady", Unit::Si("m/s")),
    // Positions (m).
    ("tracking_rms", Unit::Si("m")),
    // Energies (J).
    ("min_credited_energy", Unit::Si("J")),
    ("min_patient_energy", Unit::Si("J")),
    // Passivity indices and dampings (N s/m), [mtdpc] eqs. (27), (31).
    ("eop", Unit::Si("N s/m")),
    ("sop", Unit::Si("N s/m")),
    ("true_damping", Unit::Si("N s/m")),
    ("condition_margin", Unit::Si("N s/m")),
    ("therapist_gain", Unit::Si("N s/m")),
    ("xi_p", Unit::Si("N s/m")),
    ("xi_r", Unit::Si("N s/m")),
    ("mean_alpha", Unit::Si("N s/m")),
    // Forces (N).
    ("max_force", Unit::Si("N")),
    ("max_abs_f_r_while_opposing", Unit::Si("N")),
    // Times (s).
    ("diverged_at", Unit::Si("s")),
    ("switch_off_at", Unit::Si("s")),
    // Ratios and fractions [1].
    ("frr", Unit::Ratio),
    ("predicted_assistive_frr", Unit::Ratio),
    ("force_ratio", Unit::Ratio),
    ("ratio", Unit::Ratio),
    ("opposing_share", Unit::Ratio),
    ("saturated_share", Unit::Ratio),
    ("overshoot", Unit::Ratio),
    ("product", Unit::Ratio),
    ("gamma_w", Unit::Ratio),
    ("beta", Unit::Ratio),
    ("baseline_gain", Unit::Ratio),
    ("baseline_loop_gain", Unit::Ratio),
    // [mirror] reproductions.
    ("amplitude", Unit::Si("m")),
    ("rms_error", Unit::Si("m")),
    ("err_des_last", Unit::Si("m")),
    ("radius", Unit::Si("m")),
    ("therapist_force", Unit::Si("N")),
    ("max_force_in_dead_zone", Unit::Si("N")),
    ("kappa", Unit::Si("N/m")),
    ("kappa_min_seen", Unit::Si("N/m")),
    ("kappa_max_seen", Unit::Si("N/m")),
    ("kappa_min", Unit::Si("N/m")),
    ("kappa_max", Unit::Si("N/m")),
    ("b_y", Unit::Si("N s/m")),
    ("b_required", Unit::Si("N s/m")),
    ("kappa_reached_max_at", Unit::Si("s")),
    ("delay_margin_rtt", Unit::Si("s")),
    ("rtt", Unit::Si("s")),
    ("axis_ratio", Unit::Ratio),
    ("corr", Unit::Ratio),
    ("direction", Unit::Ratio),
    ("orientation", Unit::Ratio),
    ("modification", Unit::Ratio),
    ("off_share", Unit::Ratio),
    ("static_gain_pfl", Unit::Ratio),
    ("err_ratio", Unit::Ratio),
    ("l1_xi7", Unit::Ratio),
    ("l1_xi1", Unit::Ratio),
    ("l1_xi3", Unit::Ratio),
    ("l1_sigma1", Unit::Ratio),
    ("l1_sigma2", Unit::Ratio),
    ("l1_xi7_kappa_min", Unit::Ratio),
    ("l1_xi7_printed_22", Unit::Ratio),
    ("hinf_loop_kappa_max", Unit::Ratio),
    ("hinf_loop_kappa_min", Unit::Ratio),
    ("adversarial_growth", Unit::Ratio),
    ("slow_growth", Unit::Ratio),
    ("counterexample_25", Unit::Ratio),
    ("rhp_roots", Unit::Count),
    ("rhp_roots_kappa_min", Unit::Count),
    // Counts.
    ("opposing_samples", Unit::Count),
    ("sent", Unit::Count),
    ("lost", Unit::Count),
    ("stale", Unit::Count),
    // [lar] reproductions (lar-*): impedances, travel, identification.
    ("m", Unit::Si("kg")),
    ("b", Unit::Si("N s/m")),
    ("k", Unit::Si("N/m")),
    ("static_stiffness", Unit::Si("N/m")),
    ("max_position_error", Unit::Si("m")),
    ("max_jacobian_error", Unit::Si("m/rad")),
    ("phase_deg_consistent", Unit::Si("deg")),
    ("t_w_ms", Unit::Si("ms")),
    ("lag_ms_median", Unit::Si("ms")),
    ("lag_ms_max", Unit::Si("ms")),
    ("peak_ps_mm", Unit::Si("mm")),
    ("rms_mm", Unit::Si("mm")),
    ("max_err_mm", Unit::Si("mm")),
    ("peak_mm", Unit::Si("mm")),
    ("peak_interactive_mm", Unit::Si("mm")),
    ("mean_vaf", Unit::Si("%")),
    ("mag_consistent", Unit::Ratio),
    ("mag_printed", Unit::Ratio),
    ("rel_rms", Unit::Ratio),
    ("peak_ratio", Unit::Ratio),
    ("dob_benefit", Unit::Ratio),
    ("spectral_radius", Unit::Ratio),
    ("spectral_radius_naive", Unit::Ratio),
    ("error_m", Unit::Ratio),
    ("pushes", Unit::Count),
    ("onsets", Unit::Count),
    ("matched", Unit::Count),
    ("nb_pos", Unit::Count),
    ("nb_tot", Unit::Count),
    ("seed", Unit::Count),
    // [aan]: robust gains (N), the slave's scaling of the deviation, run length, Lyapunov V1.
    ("gamma_m", Unit::Si("N")),
    ("gamma_s", Unit::Si("N")),
    ("slave_gain", Unit::Ratio),
    ("t_end", Unit::Si("s")),
    ("v1_0", Unit::Si("J")),
    ("v1_ratio_20s", Unit::Ratio),
];

/// Segments whose whole subtree is a relative error (a fraction), whatever the leaf names:
/// `identified_error.m` is the error of the identified mass, not a mass.
pub const RELATIVE_PARENTS: &[&str] = &["identified_error"];

/// The unit of the metric at `key` (dotted path): [`Unit::Ratio`] under a segment of
/// [`RELATIVE_PARENTS`], else the unit of its innermost segment in [`UNITS`].
pub fn unit_of(key: &str) -> Option<Unit> {
    if key.split('.').any(|seg| RELATIVE_PARENTS.contains(&seg)) {
        return Some(Unit::Ratio);
    }
    key.rsplit('.')
        .find_map(|seg| UNITS.iter().find(|(k, _)| *k == seg).map(|(_, u)| *u))
        .or_else(|| key.rsplit('.').next().and_then(unit_from_suffix))
}

/// Units written into a metric's own name, by suffix (`dev_max_x_mm` -> mm,
/// `fpa_pre_N` -> N, `xs_speed_mm_s` -> mm/s, `trem_mm_per_N` -> mm/N, `lag_ms_max` -> ms,
/// `k_dev_over_fpa` -> ratio), for keys not listed in [`UNITS`]. Longest suffix first.
pub const UNIT_SUFFIXES: &[(&str, Unit)] = &[
    ("_mm_per_N", Unit::Si("mm/N")),
    ("_mm_s", Unit::Si("mm/s")),
    ("_mm", Unit::Si("mm")),
    ("_N", Unit::Si("N")),
    ("_ms", Unit::Si("ms")),
    ("_deg", Unit::Si("deg")),
    ("_ratio", Unit::Ratio),
    ("_rel", Unit::Ratio),
];

fn unit_from_suffix(seg: &str) -> Option<Unit> {
    if seg.contains("_over_") || seg.starts_with("ratio_") {
        return Some(Unit::Ratio);
    }
    UNIT_SUFFIXES
        .iter()
        .find(|(suffix, _)| seg.ends_with(suffix))
        .map(|(_, u)| *u)
}

/// Digits and decimal exponent of `x` rounded to `sig` significant digits in the
/// direction `dir` (-1 down, 0 nearest, +1 up): the value is `m * 10^e`, `m` has `sig`
/// digits. `x` finite and non-zero.
fn decimal(x: f64, sig: usize, dir: i8) -> (i64, i32) {
    let s = format!("{:.*e}", sig - 1, x);
    let (mant, exp) = s.split_once('e').expect("`{:e}` has an exponent");
    let mut e: i32 = exp.parse().expect("integer exponent");
    let mut m: i64 = mant.replace('.', "").parse().expect("integer mantissa");
    e -= sig as i32 - 1;
    let value = |m: i64, e: i32| -> f64 { format!("{m}e{e}").parse().unwrap_or(f64::NAN) };
    let top = 10_i64.pow(sig as u32);
    let off = value(m, e) - x;
    if (dir < 0 && off > 0.0) || (dir > 0 && off < 0.0) {
        m += i64::from(dir);
        if m.abs() >= top {
            // Only at exactly +-10^sig: exact.
            (m, e) = (m / 10, e + 1);
        } else if m.abs() < top / 10 {
            // From +-10^(sig-1) towards zero: one more digit, all nines.
            (m, e) = (m * 10 + 9 * m.signum(), e - 1);
        }
    }
    (m, e)
}

/// `m * 10^e` as text: plain decimals when the magnitude lies in `[1e-3, 1e6)`, scientific
/// notation (`7.105e-17`) outside.
fn show(m: i64, e: i32) -> String {
    if m == 0 {
        return "0".into();
    }
    let neg = m < 0;
    let digits = m.unsigned_abs().to_string();
    let n = digits.len() as i32;
    // Decimal exponent of the leading digit.
    let lead = e + n - 1;
    let body = if (-3..6).contains(&lead) {
        if e >= 0 {
            format!("{digits}{}", "0".repeat(e as usize))
        } else if lead >= 0 {
            let (int, frac) = digits.split_at((lead + 1) as usize);
            format!("{int}.{frac}")
        } else {
            format!("0.{}{digits}", "0".repeat((-lead - 1) as usize))
        }
    } else if n == 1 {
        format!("{digits}e{lead}")
    } else {
        format!("{}.{}e{lead}", &digits[..1], &digits[1..])
    };
    if neg { format!("-{body}") } else { body }
}

/// A number as a person reads it: 4 significant digits, plain between 1e-3 and 1e6,
/// scientific outside (`0.4392`, `36.07`, `18000`, `7.105e-17`); `0`, `inf`, `-inf`, `NaN`
/// as such.
pub fn number(x: f64) -> String {
    if x == 0.0 {
        return "0".into();
    }
    if !x.is_finite() {
        return format!("{x}");
    }
    let (m, e) = decimal(x, 4, 0);
    show(m, e)
}

/// A count as an integer (`1350`, not `1350.000000`).
pub fn count(x: f64) -> String {
    if x.is_finite() && x.abs() < 9.0e15 {
        format!("{}", x.round() as i64)
    } else {
        number(x)
    }
}

/// A certified enclosure `[lo, hi]` as text: `lo` rounded down and `hi` rounded up, with as
/// many significant digits (4 to 17) as it takes to tell them apart (or to print them
/// exactly), so the printed interval contains the true one.
pub fn enclosure(lo: f64, hi: f64) -> String {
    let end = |x: f64, sig: usize, dir: i8| -> String {
        if x == 0.0 || !x.is_finite() {
            number(x)
        } else {
            let (m, e) = decimal(x, sig, dir);
            show(m, e)
        }
    };
    let mut sig = 4;
    loop {
        let (a, b) = (end(lo, sig, -1), end(hi, sig, 1));
        let exact = a.parse() == Ok(lo) && b.parse() == Ok(hi);
        if a != b || exact || sig >= 17 {
            return format!("[{a}, {b}]");
        }
        sig += 1;
    }
}

fn render(key: &str, v: &Value) -> (String, &'static str) {
    let unit = unit_of(key);
    match v {
        Value::Null => ("-".into(), ""),
        Value::Bool(b) => (b.to_string(), ""),
        Value::String(s) => (s.clone(), ""),
        Value::Number(n) => {
            let x = n.as_f64().unwrap_or(f64::NAN);
            match unit {
                Some(Unit::Count) => (count(x), ""),
                _ if n.is_i64() || n.is_u64() => (n.to_string(), ""),
                Some(Unit::Si(u)) => (number(x), u),
                Some(Unit::Ratio) => (number(x), "1"),
                None => (number(x), ""),
            }
        }
        other => (other.to_string(), ""),
    }
}

/// The human-readable table: one metric per line (key, value, unit in brackets as in the
/// CSV headers), then the acceptance lines (if the report has them).
pub fn table(report: &Report) -> String {
    let rows: Vec<(String, String, &str)> = report
        .leaves()
        .into_iter()
        .map(|(k, v)| {
            let (text, unit) = render(&k, &v);
            (k, text, unit)
        })
        .collect();
    let kw = rows.iter().map(|(k, _, _)| k.len()).max().unwrap_or(0);
    // One value column, right-aligned, as wide as the widest number, flag or `-`; longer
    // words (a reason) start at the column's left edge.
    let vw = rows
        .iter()
        .filter(|(k, _, _)| unit_of(k).is_some() || !k.ends_with("reason"))
        .map(|(_, t, _)| t.len())
        .filter(|&n| n <= 12)
        .max()
        .unwrap_or(0);
    let mut out = format!("{}\n", report.name);
    for (k, text, unit) in &rows {
        let line = if unit.is_empty() {
            format!("  {k:<kw$}  {text:>vw$}")
        } else {
            format!("  {k:<kw$}  {text:>vw$} [{unit}]")
        };
        out.push_str(line.trim_end());
        out.push('\n');
    }
    if let Some(checks) = &report.acceptance {
        out.push_str("acceptance:\n");
        for c in checks {
            out.push_str(&format!(
                "  [{}] {}\n",
                if c.passed { "ok" } else { "FAIL" },
                c.line
            ));
        }
    }
    out
}

/// Writes `metrics.json` (the `--json` object, pretty-printed) and one `<run>.csv` per trace
/// into `dir` (created if needed); returns the files written, in that order.
pub fn write_out(dir: &Path, report: &Report) -> Result<Vec<PathBuf>, CliError> {
    let io = |e: std::io::Error, what: &Path| {
        CliError::new(format!("cannot write `{}`: {e}", what.display()))
    };
    std::fs::create_dir_all(dir).map_err(|e| io(e, dir))?;
    let metrics = dir.join("metrics.json");
    let text = serde_json::to_string_pretty(&report.to_json())
        .map_err(|e| CliError::new(e.to_string()))?;
    std::fs::write(&metrics, text).map_err(|e| io(e, &metrics))?;
    let mut written = vec![metrics];
    for trace in &report.traces {
        let path = dir.join(format!("{}.csv", trace.name));
        let file = std::fs::File::create(&path).map_err(|e| io(e, &path))?;
        let mut w = std::io::BufWriter::new(file);
        trace.write_csv(&mut w).map_err(|e| io(e, &path))?;
        std::io::Write::flush(&mut w).map_err(|e| io(e, &path))?;
        written.push(path);
    }
    Ok(written)
}

/// The lines that say what `--out` wrote: `wrote PATH` per file.
pub fn wrote_lines(files: &[PathBuf]) -> String {
    files
        .iter()
        .map(|p| format!("wrote {}\n", p.display()))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_have_four_significant_digits_and_switch_to_scientific_outside_the_range() {
        assert_eq!(number(0.43922567931301976), "0.4392");
        assert_eq!(number(36.0689), "36.07");
        assert_eq!(number(8.0), "8.000");
        assert_eq!(number(-12.480119), "-12.48");
        assert_eq!(number(18000.0), "18000");
        assert_eq!(number(0.001), "0.001000");
        assert_eq!(number(9.9996), "10.00");
        assert_eq!(number(-7.105e-17), "-7.105e-17");
        assert_eq!(number(6.594e-5), "6.594e-5");
        assert_eq!(number(1e6), "1.000e6");
        assert_eq!(number(1e300), "1.000e300");
        assert_eq!(number(f64::MIN_POSITIVE), "2.225e-308");
        assert_eq!(number(0.0), "0");
        assert_eq!(number(f64::INFINITY), "inf");
        assert_eq!(count(1350.0), "1350");
    }

    #[test]
    fn enclosures_round_outwards_and_show_enough_digits_to_differ() {
        let (lo, hi) = (0.024999999986, 0.025000000008);
        let s = enclosure(lo, hi);
        let (a, b) = s
            .trim_matches(|c| c == '[' || c == ']')
            .split_once(", ")
            .unwrap();
        let (a, b): (f64, f64) = (a.parse().unwrap(), b.parse().unwrap());
        assert!(a <= lo && b >= hi && a < b, "{s}");
        assert!(s.len() < 40, "{s}");
        assert_eq!(enclosure(0.5, f64::INFINITY), "[0.5000, inf]");
        assert_eq!(enclosure(1.0, 2.0), "[1.000, 2.000]");
        assert_eq!(enclosure(35.0, 35.0), "[35.00, 35.00]");
        // Rounding down across a decade.
        assert_eq!(enclosure(1.00000001, 1.1), "[1.000, 1.100]");
        assert_eq!(enclosure(0.99999999, 1.1), "[0.9999, 1.100]");
    }

    #[test]
    fn relative_errors_are_fractions_whatever_their_leaf() {
        assert_eq!(unit_of("identified_error.m"), Some(Unit::Ratio));
        assert_eq!(unit_of("identified_error.x.k"), Some(Unit::Ratio));
        assert_eq!(unit_of("identified.m"), Some(Unit::Si("kg")));
    }

    #[test]
    fn units_come_from_the_innermost_known_segment() {
        assert_eq!(unit_of("frr.mtdpc.assistive"), Some(Unit::Ratio));
        assert_eq!(unit_of("paper.mean_abs_v.assistive"), Some(Unit::Si("m/s")));
        assert_eq!(unit_of("packets.tdpc.forward.lost"), Some(Unit::Count));
        assert_eq!(unit_of("parameters.max_force"), Some(Unit::Si("N")));
        assert_eq!(unit_of("small_gain.product"), Some(Unit::Ratio));
        assert_eq!(unit_of("eop.rigid"), Some(Unit::Si("N s/m")));
        assert_eq!(unit_of("diverged_at.switch_off"), Some(Unit::Si("s")));
        assert_eq!(unit_of("no_such_metric"), None);
    }

    #[test]
    fn every_number_of_every_reproduction_has_a_unit() {
        let mut missing = Vec::new();
        for r in telerehab_sim::reproductions::all() {
            let report = telerehab_sim::reproductions::reproduce(r.name).unwrap();
            for (k, v) in report.leaves() {
                if (v.is_number() || k.starts_with("diverged_at")) && unit_of(&k).is_none() {
                    missing.push(format!("{}: {k}", r.name));
                }
            }
        }
        assert!(missing.is_empty(), "metrics without a unit: {missing:#?}");
    }

    #[test]
    fn units_written_in_a_metric_name_are_read_from_its_suffix() {
        assert_eq!(unit_of("level1.dev_max_x_mm"), Some(Unit::Si("mm")));
        assert_eq!(unit_of("level1.xs_speed_mm_s"), Some(Unit::Si("mm/s")));
        assert_eq!(unit_of("analytic.l1.trem_mm_per_N"), Some(Unit::Si("mm/N")));
        assert_eq!(unit_of("level1.fpa_pre_N"), Some(Unit::Si("N")));
        assert_eq!(unit_of("level1.k_dev_over_fpa"), Some(Unit::Ratio));
        assert_eq!(unit_of("ratio_l2_l1"), Some(Unit::Ratio));
    }
}
