//! `telerehab stability l1` and `telerehab stability small-gain`: the L1 norm of a rational
//! transfer function and the small-gain test of \[projection\] eq. (15).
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
}
