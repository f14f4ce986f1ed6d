//! The layering rules of the workspace, checked on the sources: models never import the
//! file schemas, runners or reproductions; schemas never import runners or reproductions;
//! runners never import reproductions; sim never imports io; io's library (wire, transport,
//! logger, live, toml_file) never imports its applications (cli, daemon, device, session); the
//! Python extension uses io only for MCAP reading.

use std::path::{Path, PathBuf};

fn rust_files(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for entry in std::fs::read_dir(&d).unwrap_or_else(|e| panic!("{}: {e}", d.display())) {
            let p = entry.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else if p.extension().is_some_and(|x| x == "rs") {
                out.push(p);
            }
        }
    }
    out
}

/// Every `(file, line)` under `dirs` (relative to `root`) whose code mentions a forbidden path.
fn violations(root: &Path, dirs: &[&str], forbidden: &[&str]) -> Vec<String> {
    let mut bad = Vec::new();
    for d in dirs {
        let path = root.join(d);
        let files = if path.is_file() {
            vec![path]
        } else {
            rust_files(&path)
        };
        for f in files {
            let text = std::fs::read_to_string(&f).unwrap();
            for (i, line) in text.lines().enumerate() {
                let code = line.split("//").next().unwrap_or("");
                for pat in forbidden {
                    if code.contains(pat) {
                        bad.push(format!("{}:{}: {}", f.display(), i + 1, line.trim()));
                    }
                }
            }
        }
    }
    bad
}

fn workspace() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

#[test]
fn models_know_no_schema_runner_or_reproduction() {
    let sim = workspace().join("crates/sim/src");
    let models = [
        "plant", "robot", "human", "human2d", "network", "device", "rng.rs",
    ];
    let forbidden = ["crate::scenario", "crate::runner", "crate::reproductions"];
    let bad = violations(&sim, &models, &forbidden);
    assert!(
        bad.is_empty(),
        "models import upper layers:\n{}",
        bad.join("\n")
    );
}

#[test]
fn schemas_and_runners_do_not_import_upward() {
    let sim = workspace().join("crates/sim/src");
    let bad = violations(
        &sim,
        &["scenario"],
        &["crate::runner", "crate::reproductions"],
    );
    assert!(
        bad.is_empty(),
        "schemas import upper layers:\n{}",
        bad.join("\n")
    );
    let bad = violations(&sim, &["runner"], &["crate::reproductions"]);
    assert!(
        bad.is_empty(),
        "runners import reproductions:\n{}",
        bad.join("\n")
    );
}

#[test]
fn sim_does_not_depend_on_io() {
    let sim = workspace().join("crates/sim");
    let bad = violations(&sim, &["src"], &["telerehab_io"]);
    assert!(bad.is_empty(), "sim imports io:\n{}", bad.join("\n"));
    let manifest = std::fs::read_to_string(sim.join("Cargo.toml")).unwrap();
    assert!(
        !manifest.contains("telerehab-io"),
        "sim's Cargo.toml names io"
    );
}

#[test]
fn io_library_knows_no_application() {
    let io = workspace().join("crates/io/src");
    let library = ["wire", "transport", "logger", "live", "toml_file.rs"];
    let apps = [
        "crate::cli",
        "crate::daemon",
        "crate::device",
        "crate::session",
    ];
    let bad = violations(&io, &library, &apps);
    assert!(
        bad.is_empty(),
        "io's library imports an application:\n{}",
        bad.join("\n")
    );
}

#[test]
fn python_binds_libraries_not_the_cli() {
    let py = workspace().join("python/src");
    let bad = violations(
        &py,
        &["."],
        &[
            "telerehab_io::cli",
            "telerehab_io::daemon",
            "telerehab_io::session",
        ],
    );
    assert!(
        bad.is_empty(),
        "python imports io's applications:\n{}",
        bad.join("\n")
    );
    let io_users: Vec<String> = rust_files(&py)
        .into_iter()
        .filter(|f| std::fs::read_to_string(f).unwrap().contains("telerehab_io"))
        .map(|f| f.file_name().unwrap().to_string_lossy().into_owned())
        .collect();
    assert_eq!(io_users, ["mcap.rs"], "io is used only for MCAP reading");
}
