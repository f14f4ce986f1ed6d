//! The flop counter's workload (`scripts/count-flops`): runs one named law's step `K` times
//! on the inputs of its criterion bench (`laws/<name>` in `benches/peers.rs`, both from
//! `telerehab::bench_inputs` and `telerehab::paper_laws`), stepping through the inputs as the
//! bench does. Run under valgrind for two values of `K`; the difference of the counted
//! floating-point instructions divided by the difference of `K` is the law's flops per step
//! (set-up, start-up and exit cancel).
//!
//!     count_flops <law> <K>     (count_flops --list prints the laws)

use std::hint::black_box;
use std::process::ExitCode;

use telerehab::bench_inputs::{
    augmented, mtdpc_n1, mtdpc_n2, observer, port_inputs, projection, reflection_inputs, tdpc_n1,
};
use telerehab::paper_laws;
use telerehab_core::Law;

/// The laws this counter runs (the `laws` rows of `scripts/bench-peers`).
const LAWS: &[&str] = &[
    "mtdpc_n1",
    "mtdpc_n2",
    "tdpc_n1",
    "observer",
    "projection_n1",
    "projection_n3",
    "augmented_n1",
    "augmented_n3",
    "aan_master_n2",
    "aan_slave_n3",
    "replay_ndob_n1",
    "replay_ndob_n2",
    "dfr_n1",
    "dfr_n2",
    "gvf_n2",
];

/// One step, never inlined into the loop: the law's state lives in memory and the compiler
/// sees neither its values (the law went through `black_box`) nor the next step, so nothing is
/// constant-folded or hoisted out of the loop that a step in the bench would compute.
#[inline(never)]
fn once<S, I, O>(law: &mut S, input: &I, step: impl Fn(&mut S, &I) -> O) -> O {
    step(law, black_box(input))
}

/// `K` steps of a law with a `step(a, b)` on the 1024 port inputs.
macro_rules! port_law {
    ($law:expr, $n:literal, $k:expr) => {{
        let inputs = port_inputs::<$n>();
        let mut law = black_box($law);
        let mut i = 0usize;
        for _ in 0..$k {
            i = (i + 1) & 1023;
            black_box(once(&mut law, &inputs[i], |l, (v, f)| l.step(v, f)));
        }
    }};
}

/// `K` steps of a reflector on the 8 reflection inputs.
macro_rules! reflector {
    ($law:expr, $n:literal, $k:expr) => {{
        let inputs = reflection_inputs::<$n>();
        let mut law = black_box($law);
        for i in 0..$k {
            black_box(once(&mut law, &inputs[i & 7], |l, (f_th, f_v)| {
                l.step(f_th, f_v)
            }));
        }
    }};
}

/// `K` steps of a [`Law`] on its 8 bench inputs.
fn law_steps<L: Law>((law, inputs): (L, [L::Input; 8]), k: usize) {
    let mut law = black_box(law);
    for i in 0..k {
        black_box(once(&mut law, &inputs[i & 7], |l, x| l.step(x)));
    }
}

fn run(name: &str, k: usize) -> bool {
    match name {
        "mtdpc_n1" => port_law!(mtdpc_n1(), 1, k),
        "mtdpc_n2" => port_law!(mtdpc_n2(), 2, k),
        "tdpc_n1" => port_law!(tdpc_n1(), 1, k),
        "observer" => {
            // As the bench: the port power `f v` is part of the step.
            let inputs = port_inputs::<1>();
            let mut obs = black_box(observer());
            let mut i = 0usize;
            for _ in 0..k {
                i = (i + 1) & 1023;
                black_box(once(&mut obs, &inputs[i], |o, (v, f)| {
                    o.observe(f[0] * v[0])
                }));
            }
        }
        "projection_n1" => reflector!(projection::<1>(), 1, k),
        "projection_n3" => reflector!(projection::<3>(), 3, k),
        "augmented_n1" => reflector!(augmented::<1>(), 1, k),
        "augmented_n3" => reflector!(augmented::<3>(), 3, k),
        "aan_master_n2" => law_steps(paper_laws::aan_master(), k),
        "aan_slave_n3" => law_steps(paper_laws::aan_slave(), k),
        "replay_ndob_n1" => law_steps(paper_laws::replay_ndob_n1(), k),
        "replay_ndob_n2" => law_steps(paper_laws::replay_ndob_n2(), k),
        "dfr_n1" => law_steps(paper_laws::dfr_n1(), k),
        "dfr_n2" => law_steps(paper_laws::dfr_n2(), k),
        "gvf_n2" => {
            let (g, inputs) = paper_laws::gvf_n2();
            let mut g = black_box(g);
            let kappa = black_box(paper_laws::GVF_KAPPA_REQUEST);
            for i in 0..k {
                black_box(once(&mut g, &inputs[i & 7], |g, (xd, x)| {
                    g.step(xd, x, kappa)
                }));
            }
        }
        _ => return false,
    }
    true
}

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    if args.first().map(String::as_str) == Some("--list") {
        for l in LAWS {
            println!("{l}");
        }
        return ExitCode::SUCCESS;
    }
    let (Some(name), Some(k)) = (args.first(), args.get(1)) else {
        eprintln!("usage: count_flops <law> <K> | --list");
        return ExitCode::from(2);
    };
    let Ok(k) = k.parse::<usize>() else {
        eprintln!("count_flops: error: K must be a step count, got `{k}`");
        return ExitCode::from(2);
    };
    if !run(name, k) {
        eprintln!(
            "count_flops: error: unknown law `{name}` (known: {})",
            LAWS.join(", ")
        );
        return ExitCode::from(2);
    }
    ExitCode::SUCCESS
}
