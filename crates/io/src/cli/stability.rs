//! `telerehab stability l1` and `telerehab stability small-gain`: the L1 norm of a rational
//! transfer function and the small-gain test of \[projection\] eq. (15);
//! `telerehab stability circle` and `telerehab stability trilateral`: the circle criterion
//! (21) and the trilateral checker of \[mirror\] sec. III.
//!
//! Coefficients are given in descending powers of `s`, separated by spaces or commas:
//! `--num "1 0" --den "80 5"` is `s / (80 s + 5)`.

use telerehab_core::stability::{L1Norm, TransferFunction, Verdict, l1_norm, small_gain};
use telerehab_sim::report::stability::{l1_json, small_gain_json};

use super::CliError;
use super::output::{enclosure, number};

/// Exit code of a malformed coefficient list (a usage error, as clap's).
pub const USAGE: i32 = 2;

/// Parses `"c_m ... c_0"` (spaces and/or commas) into coefficients; `what` names the option.
pub fn parse_coefficients(what: &str, text: &str) -> Result<Vec<f64>, CliError> {
    let mut out = Vec::new();
    for tok in text
        .split(|c: char| c.is_whitespace() || c == ',')
        .filter(|t| !t.is_empty())
    {
        let x: f64 = tok.parse().map_err(|_| CliError {
            message: format!("{what}: `{tok}` is not a number (expected e.g. \"35 2\")"),
            code: USAGE,
        })?;
        if !x.is_finite() {
            return Err(CliError {
                message: format!("{what}: `{tok}` is not finite"),
                code: USAGE,
            });
        }
        out.push(x);
    }
    if out.is_empty() {
        return Err(CliError {
            message: format!("{what}: no coefficients (expected e.g. \"35 2\")"),
            code: USAGE,
        });
    }
    Ok(out)
}

/// A transfer function from two coefficient lists; `label` names it (`H_s`, `Z_p`) and
/// `num_opt`/`den_opt` the options in errors.
pub fn transfer_function(
    label: &str,
    num_opt: &str,
    num: &str,
    den_opt: &str,
    den: &str,
) -> Result<TransferFunction, CliError> {
    let n = parse_coefficients(num_opt, num)?;
    let d = parse_coefficients(den_opt, den)?;
    TransferFunction::new(&n, &d).map_err(|e| CliError {
        message: format!("{label} ({num_opt}, {den_opt}): {e}"),
        code: USAGE,
    })
}

/// `telerehab stability l1 --num .. --den ..`.
pub fn l1(num: &str, den: &str, json_out: bool) -> Result<String, CliError> {
    let h = transfer_function("H", "--num", num, "--den", den)?;
    let r = l1_norm(&h);
    if json_out {
        return Ok(l1_json(&r).to_string());
    }
    Ok(match r {
        Ok(n) => format!(
            "||H||_1 in {} (certified enclosure; estimate {}, width {})",
            enclosure(n.value, n.upper()),
            number(n.value),
            number(n.error_bound)
        ),
        Err(u) => format!("||H||_1 is unbounded: {u}"),
    })
}

/// `telerehab stability small-gain --hs-num .. --hs-den .. --zp-num .. --zp-den ..`;
/// `Z_p` is the patient's impedance (eq. 3), the test takes the L1 norm of its inverse.
pub fn small_gain_cmd(
    hs_num: &str,
    hs_den: &str,
    zp_num: &str,
    zp_den: &str,
    json_out: bool,
) -> Result<String, CliError> {
    let hs = transfer_function("H_s", "--hs-num", hs_num, "--hs-den", hs_den)?;
    let zp = transfer_function("Z_p", "--zp-num", zp_num, "--zp-den", zp_den)?;
    let r = small_gain(&hs, &zp);
    if json_out {
        return Ok(small_gain_json(&r).to_string());
    }
    let fmt = |x: Option<L1Norm>| {
        x.map_or("is unbounded".to_string(), |n| {
            format!("in {}", enclosure(n.value, n.upper()))
        })
    };
    let head = format!(
        "||H_s||_1 {}, ||Z_p^-1||_1 {}",
        fmt(r.hs_l1),
        fmt(r.zp_inv_l1)
    );
    let product = match (r.product, r.product_upper) {
        (Some(lo), Some(hi)) => enclosure(lo, hi),
        _ => "-".to_string(),
    };
    Ok(match r.verdict {
        Verdict::Stable => {
            format!("{head}\nproduct in {product} < 1: stable ([projection] eq. (15))")
        }
        Verdict::NotProvable(why) => {
            format!("{head}\nnot provable by [projection] eq. (15): {why}")
        }
    })
}

/// `telerehab stability circle --m .. --b .. --k .. --kappa-min .. --kappa-max ..
/// [--dead-zone]`: \[mirror\] eq. (21), corrected, for `Z_Y = M s^2 + B s + K` (the PIL
/// robot's local impedance plus the limb's). The verdict is that of the paper's sector
/// `[kappa_min, kappa_max]`, or with `--dead-zone` of `[0, kappa_max]`; both are printed.
pub fn circle_cmd(
    m: f64,
    b: f64,
    k: f64,
    kappa_min: f64,
    kappa_max: f64,
    dead_zone: bool,
    json_out: bool,
) -> Result<String, CliError> {
    use telerehab_core::stability::circle_criterion;
    let c = circle_criterion(m, b, k, kappa_min, kappa_max).map_err(|e| CliError {
        message: format!("--{}: {e}", e.parameter().replace('_', "-")),
        code: USAGE,
    })?;
    let chosen = if dead_zone { c.dead_zone } else { c.paper };
    if json_out {
        return Ok(telerehab_sim::reproductions::mirror::circle_json(&c, dead_zone).to_string());
    }
    let line = |name: &str, r: telerehab_core::stability::CircleReading| {
        format!(
            "{name} sector [{}, {}] N/m: B_Y = {} {} required {} N s/m (margin {}): {}",
            number(r.sector_min),
            number(r.sector_max),
            number(r.b_y),
            if r.holds { ">" } else { "<=" },
            number(r.b_required),
            number(r.margin),
            if r.holds {
                "SPR, absolutely stable"
            } else {
                "not SPR"
            }
        )
    };
    Ok(format!(
        "{}\n{}\nprinted (21) (diagnostic, dimensionally inconsistent): {}\nverdict ({} reading): {}",
        line("paper's", c.paper),
        line("dead-zone", c.dead_zone),
        c.printed_21,
        if dead_zone { "dead-zone" } else { "paper's" },
        if chosen.holds { "holds" } else { "fails" }
    ))
}

/// `telerehab stability trilateral FILE.toml [--rtt S]`: the trilateral checker on every
/// per-DOF set of a `mirror` scenario (the round trip defaults to the file's `tau1 + tau2`).
pub fn trilateral_cmd(
    file: &std::path::Path,
    rtt: Option<f64>,
    json_out: bool,
) -> Result<String, CliError> {
    use telerehab_sim::reproductions::mirror::{checker_json, scenario_sets};
    use telerehab_sim::scenario::{Scenario, load_file};
    let bad_file = |message: String| CliError { message, code: 3 };
    let s = load_file(file).map_err(|e| bad_file(format!("{}: {e}", file.display())))?;
    let Scenario::Mirror(m) = s else {
        return Err(bad_file(format!(
            "{}: key `experiment`: the trilateral checker needs a \"mirror\" scenario",
            file.display()
        )));
    };
    let rtt = rtt.unwrap_or(m.tau1 + m.tau2);
    if !rtt.is_finite() || !(0.0..=1e3).contains(&rtt) {
        return Err(CliError {
            message: format!("--rtt: {rtt} s is outside [0, 1000] s"),
            code: USAGE,
        });
    }
    let sets = scenario_sets(&m).map_err(|e| bad_file(format!("{}: {e}", file.display())))?;
    let mut obj = serde_json::Map::new();
    let mut text = String::new();
    for (name, p) in sets {
        let c = telerehab_core::stability::trilateral_check(&p, rtt).map_err(|e| CliError {
            message: format!("{}: set `{name}`: {e}", file.display()),
            code: 3,
        })?;
        let sg = &c.small_gain;
        text.push_str(&format!(
            "{name}:\n  (21) paper's sector: B_Y {} vs {} required: {}; dead-zone sector: {} required: {}\n  (24) ||Sigma_1||_1 ||Sigma_2||_1 = {} x {} = {} (< 1: {}); (25')-(27') factor-wise: {}; printed (25)-(27) sup norms (diagnostic): {}\n  exact LTI: sup|L| {} (kappa_max) {} (kappa_min); RHP roots at RTT {} s: {} / {}; delay margin (RTT) {}\n",
            number(c.circle.paper.b_y),
            number(c.circle.paper.b_required),
            c.circle.paper.holds,
            number(c.circle.dead_zone.b_required),
            c.circle.dead_zone.holds,
            number(sg.l1_sigma1.value),
            number(sg.l1_sigma2.value),
            number(sg.product),
            sg.holds,
            sg.factorwise_holds,
            sg.printed_25_27_holds,
            number(c.lti.hinf_loop_kappa_max),
            number(c.lti.hinf_loop_kappa_min),
            number(rtt),
            c.lti.rhp_roots_kappa_max.map_or("-".to_string(), |n| n.to_string()),
            c.lti.rhp_roots_kappa_min.map_or("-".to_string(), |n| n.to_string()),
            c.lti.delay_margin_rtt.map_or("infinite".to_string(), |t| format!("{} s", number(t))),
        ));
        obj.insert(name, checker_json(&c));
    }
    if json_out {
        return Ok(serde_json::json!({ "rtt": rtt, "sets": obj }).to_string());
    }
    Ok(text.trim_end().to_string())
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::Value;

    #[test]
    fn coefficient_lists_accept_spaces_and_commas_and_refuse_garbage() {
        assert_eq!(
            parse_coefficients("--num", "35, 2").unwrap(),
            vec![35.0, 2.0]
        );
        assert_eq!(
            parse_coefficients("--num", " 1  0 ").unwrap(),
            vec![1.0, 0.0]
        );
        let e = parse_coefficients("--den", "1 x").unwrap_err();
        assert!(e.message.contains("--den") && e.message.contains("`x`"));
        assert_eq!(e.code, USAGE);
        assert!(parse_coefficients("--den", "").is_err());
        assert!(parse_coefficients("--den", "1 inf").is_err());
    }

    #[test]
    fn json_shapes_match_the_documented_keys() {
        let v: Value = serde_json::from_str(&l1("1 0", "80 5", true).unwrap()).unwrap();
        assert!((v["l1"].as_f64().unwrap() - 0.025).abs() < 1e-10);
        assert_eq!(v["bounded"], true);
        let v: Value = serde_json::from_str(&l1("35 2", "1 0", true).unwrap()).unwrap();
        assert_eq!(v["l1"], Value::Null);
        assert_eq!(v["bounded"], false);
        let v: Value =
            serde_json::from_str(&small_gain_cmd("35 2", "1 0", "80 5", "1 0", true).unwrap())
                .unwrap();
        assert_eq!(v["verdict"], "not_provable");
        assert_eq!(v["product"], Value::Null);
        assert!(v["reason"].as_str().unwrap().contains("integrator"));
        let v: Value =
            serde_json::from_str(&small_gain_cmd("35", "1", "80 5", "1 0", true).unwrap()).unwrap();
        assert_eq!(v["verdict"], "stable");
        assert!((v["product"].as_f64().unwrap() - 0.875).abs() < 1e-9);
        assert_eq!(v["reason"], Value::Null);
    }

    #[test]
    fn circle_and_trilateral_follow_the_mirror_numbers() {
        let v: Value =
            serde_json::from_str(&circle_cmd(1.5, 8.0, 25.0, 350.0, 400.0, false, true).unwrap())
                .unwrap();
        assert_eq!(v["holds"], true);
        assert_eq!(v["dead_zone"]["holds"], false);
        assert_eq!(v["printed_21"], false);
        assert!((v["paper"]["b_required"].as_f64().unwrap() - 1.5317).abs() < 1e-3);
        let e = circle_cmd(1.0, 1.0, 1.0, 3.0, 2.0, false, false).unwrap_err();
        assert!(e.message.starts_with("--kappa-max"), "{}", e.message);
        let file = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../sim/scenarios/mirror-til.toml");
        let v: Value = serde_json::from_str(&trilateral_cmd(&file, None, true).unwrap()).unwrap();
        let p = v["sets"]["relaxed"]["small_gain"]["product"]
            .as_f64()
            .unwrap();
        assert!((p - 0.3148).abs() < 2e-4, "{p}");
        assert_eq!(v["rtt"], 0.2);
        let text = trilateral_cmd(&file, Some(0.05), false).unwrap();
        assert!(text.contains("resisting:"), "{text}");
    }
}
