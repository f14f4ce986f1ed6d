//! Shared helpers for the workspace-level integration tests and benchmarks.
//!
//! The root package exists only to carry `tests/` and `benches/`; this small library holds
//! what several of them use.
#![forbid(unsafe_code)]

/// Path of a shipped scenario file, relative to the workspace root.
pub fn scenario_path(name: &str) -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("crates/sim/scenarios")
        .join(format!("{name}.toml"))
}

pub mod bench_inputs;
pub mod paper_laws;
