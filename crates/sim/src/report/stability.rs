//! The JSON objects of core's stability tests: `telerehab stability l1 --json`,
//! `telerehab stability small-gain --json` and the Python `l1_norm_dict` /
//! `small_gain_dict`.

use serde_json::{Value, json};
use telerehab_core::stability::{L1Norm, SmallGain, Unbounded, Verdict};

/// `{"l1": float | null, "bounded": bool, "error_bound": float | null, "reason": str | null}`
/// for the L1 norm of a transfer function `H` (`l1` and `error_bound` in the units of `H`'s
/// gain; `reason` says why the norm is unbounded).
pub fn l1_json(r: &Result<L1Norm, Unbounded>) -> Value {
    match r {
        Ok(n) => json!({
            "l1": n.value,
            "bounded": true,
            "error_bound": n.error_bound,
            "reason": Value::Null,
        }),
        Err(u) => json!({
            "l1": Value::Null,
            "bounded": false,
            "error_bound": Value::Null,
            "reason": u.to_string(),
        }),
    }
}

/// `{"product", "product_upper", "verdict": "stable" | "not_provable", "reason", "hs_l1",
/// "zp_inv_l1"}` for the small-gain test of \[projection\] eq. (15): `product` is
/// `||H_s||_1 ||Z_p^-1||_1`, `product_upper` its certified upper bound, numbers `null` when
/// a norm is unbounded, `reason` why stability is not provable.
pub fn small_gain_json(r: &SmallGain) -> Value {
    let (verdict, reason) = match r.verdict {
        Verdict::Stable => ("stable", Value::Null),
        Verdict::NotProvable(why) => ("not_provable", Value::from(why.to_string())),
    };
    let num = |x: Option<f64>| x.map_or(Value::Null, Value::from);
    json!({
        "product": num(r.product),
        "product_upper": num(r.product_upper),
        "verdict": verdict,
        "reason": reason,
        "hs_l1": num(r.hs_l1.map(|n| n.value)),
        "zp_inv_l1": num(r.zp_inv_l1.map(|n| n.value)),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use telerehab_core::stability::{TransferFunction, l1_norm, small_gain};

    #[test]
    fn shapes_carry_the_documented_keys() {
        let h = TransferFunction::new(&[1.0, 0.0], &[80.0, 5.0]).unwrap();
        let v = l1_json(&l1_norm(&h));
        assert!((v["l1"].as_f64().unwrap() - 0.025).abs() < 1e-10);
        assert_eq!(v["bounded"], true);
        assert_eq!(v["reason"], Value::Null);
        let integrator = TransferFunction::new(&[35.0, 2.0], &[1.0, 0.0]).unwrap();
        let v = l1_json(&l1_norm(&integrator));
        assert_eq!(v["l1"], Value::Null);
        assert_eq!(v["bounded"], false);
        let zp = TransferFunction::new(&[80.0, 5.0], &[1.0, 0.0]).unwrap();
        let v = small_gain_json(&small_gain(&integrator, &zp));
        assert_eq!(v["verdict"], "not_provable");
        assert_eq!(v["product"], Value::Null);
        let hs = TransferFunction::new(&[35.0], &[1.0]).unwrap();
        let v = small_gain_json(&small_gain(&hs, &zp));
        assert_eq!(v["verdict"], "stable");
        assert!((v["product"].as_f64().unwrap() - 0.875).abs() < 1e-9);
    }
}
