//! Generated-input tests (issue 16, fuzzing) of the parsers and decoders that take outside
//! input: wire payloads from any bytes (and their validation), session and daemon TOML
//! files with random edits, and MCAP files with random damage. No panic, no hang, every
//! rejection a typed error. CI runs `FUZZ_CASES` cases per target (default 2000); the long
//! run sets e.g. `FUZZ_CASES=100000`.

use proptest::prelude::*;
use telerehab_io::daemon::config::DaemonConfig;
use telerehab_io::session::{DEFAULT_SESSION, SessionConfig};
use telerehab_io::wire::{
    ControllerTelemetry, DeviceCommand, DeviceState, SitePacket, Validator, WatchdogEvent, Wire,
};

fn cases() -> u32 {
    std::env::var("FUZZ_CASES")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(2000)
}

fn check_wire<T: Wire>(bytes: &[u8], now: u64) {
    let mut v = Validator::new(bytes.len() as u64, 50_000_000);
    let exact = T::from_bytes(bytes);
    assert_eq!(exact.is_some(), bytes.len() == core::mem::size_of::<T>());
    if let Some(m) = exact {
        // Validation of any bit pattern: a typed outcome, counted once.
        let _ = v.check(&m, now);
        let c = v.counters();
        assert_eq!(c.accepted + c.rejected(), 1);
        // Whatever passed is finite and well-formed.
        if c.accepted == 1 {
            assert!(m.all_finite() && m.malformed().is_none());
        }
        let mut buf = Vec::new();
        m.to_cdr(&mut buf);
        assert_eq!(
            T::from_cdr(&buf).map(|x| x.as_bytes().to_vec()),
            Some(bytes.to_vec())
        );
    }
    let _ = T::from_cdr(bytes);
}

/// `DEFAULT_SESSION` with `n` random edits (byte replaced by a TOML-ish character, or cut).
fn mutate(text: &str, edits: &[(usize, u8)]) -> String {
    let alphabet = b"=[]\"'.,#{}-+0123456789eE_ \nabcxyzNaninf";
    let mut b = text.as_bytes().to_vec();
    for (pos, ch) in edits {
        if b.is_empty() {
            break;
        }
        let i = pos % b.len();
        let c = alphabet[*ch as usize % alphabet.len()];
        if c == b'x' {
            b.truncate(i);
        } else {
            b[i] = c;
        }
    }
    String::from_utf8_lossy(&b).into_owned()
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(cases()))]

    #[test]
    fn wire_payloads_from_any_bytes(bytes in proptest::collection::vec(any::<u8>(), 0..400), now in any::<u64>()) {
        check_wire::<DeviceState>(&bytes, now);
        check_wire::<DeviceCommand>(&bytes, now);
        check_wire::<SitePacket>(&bytes, now);
        check_wire::<ControllerTelemetry>(&bytes, now);
        check_wire::<WatchdogEvent>(&bytes, now);
    }

    #[test]
    fn wire_payloads_of_exact_size(seed in proptest::collection::vec(any::<u8>(), 400), now in any::<u64>()) {
        check_wire::<DeviceState>(&seed[..core::mem::size_of::<DeviceState>()], now);
        check_wire::<DeviceCommand>(&seed[..core::mem::size_of::<DeviceCommand>()], now);
        check_wire::<SitePacket>(&seed[..core::mem::size_of::<SitePacket>()], now);
        check_wire::<WatchdogEvent>(&seed[..core::mem::size_of::<WatchdogEvent>()], now);
    }

    #[test]
    fn session_and_daemon_files_with_random_edits(edits in proptest::collection::vec((any::<usize>(), any::<u8>()), 1..6)) {
        let text = mutate(DEFAULT_SESSION, &edits);
        match SessionConfig::from_toml(&text) {
            Ok(c) => {
                // Parsed files are validated on load; derived daemon files too.
                let _ = c.validate();
                for role in [telerehab_io::daemon::config::Role::Patient, telerehab_io::daemon::config::Role::Therapist] {
                    let d = c.daemon(role, 0);
                    let _ = d.validate();
                }
            }
            Err(e) => prop_assert!(!e.is_empty() && !e.contains('\n'), "{}", e),
        }
        match DaemonConfig::from_toml(&text) {
            Ok(d) => { let _ = d.validate(); }
            Err(e) => prop_assert!(!e.is_empty(), "{}", e),
        }
    }
}

/// A small valid MCAP file written by the mcap crate as the logger writes it.
fn sample_log() -> Vec<u8> {
    let dir = std::env::temp_dir().join(format!("telerehab-fuzz-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("sample.mcap");
    {
        let f = std::fs::File::create(&path).unwrap();
        let mut w = mcap::WriteOptions::new()
            .compression(Some(mcap::Compression::Zstd))
            .chunk_size(Some(4096))
            .create(std::io::BufWriter::new(f))
            .unwrap();
        let schema = w
            .add_schema(
                DeviceState::SCHEMA_NAME,
                "ros2msg",
                DeviceState::ros2msg_schema().as_bytes(),
            )
            .unwrap();
        let ch = w
            .add_channel(
                schema,
                "telerehab/fuzz/patient/device/state",
                "cdr",
                &Default::default(),
            )
            .unwrap();
        let mut buf = Vec::new();
        for i in 0..200u64 {
            let mut s = DeviceState {
                dof: 1,
                ..Default::default()
            };
            s.header.seq = i;
            s.xdot[0] = i as f64 * 1e-3;
            s.to_cdr(&mut buf);
            let h = mcap::records::MessageHeader {
                channel_id: ch,
                sequence: i as u32,
                log_time: i,
                publish_time: i,
            };
            w.write_to_known_channel(&h, &buf).unwrap();
        }
        w.finish().unwrap();
    }
    let bytes = std::fs::read(&path).unwrap();
    let _ = std::fs::remove_dir_all(&dir);
    bytes
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(cases().min(2000).max(cases() / 10)))]

    /// A damaged log (bytes flipped, cut short) is read or refused with an error naming the
    /// file, by both readers; never a panic.
    #[test]
    fn damaged_mcap_files_are_read_or_refused(flips in proptest::collection::vec((any::<usize>(), any::<u8>()), 0..8), cut in any::<usize>()) {
        let mut b = sample_log_cached().clone();
        for (pos, x) in &flips {
            let i = pos % b.len();
            b[i] ^= x | 1;
        }
        let n = b.len();
        b.truncate(n - cut % (n / 2));
        let path = std::env::temp_dir().join(format!("telerehab-fuzz-{}-{:?}.mcap", std::process::id(), std::thread::current().id()));
        std::fs::write(&path, &b).unwrap();
        if let Err(e) = telerehab_io::logger::read::read_log(&path) {
            prop_assert!(e.to_string().contains(path.to_str().unwrap()), "{}", e);
        }
        let _ = telerehab_io::logger::read::read_truncated(&path);
        let _ = telerehab_io::logger::read::read_columns(&path);
        let _ = std::fs::remove_file(&path);
    }
}

fn sample_log_cached() -> &'static Vec<u8> {
    static LOG: std::sync::OnceLock<Vec<u8>> = std::sync::OnceLock::new();
    LOG.get_or_init(sample_log)
}

/// A shipped URDF file with random edits: a byte replaced by an XML-ish or numeric
/// character, a cut, or a number replaced by an extreme one.
fn mutate_urdf(text: &str, edits: &[(usize, u8)]) -> String {
    let alphabet = b"<>/=\"' \n.-+0123456789eE_xyzNaninf";
    let extremes = [
        "1e308", "-1e308", "1e-320", "0", "-0", "nan", "inf", "-1", "1e9",
    ];
    let mut s = text.to_string();
    for (pos, ch) in edits {
        if s.is_empty() {
            break;
        }
        let i = pos % s.len();
        let i = (0..=i).rev().find(|k| s.is_char_boundary(*k)).unwrap_or(0);
        match ch % 8 {
            // Cut the file.
            0 => s.truncate(i),
            // Replace the number that starts at or after i by an extreme value.
            1 | 2 => {
                if let Some(start) = s[i..].find(|c: char| c.is_ascii_digit()).map(|k| k + i) {
                    let end = s[start..]
                        .find(|c: char| !(c.is_ascii_digit() || c == '.' || c == 'e' || c == '-'))
                        .map_or(s.len(), |k| k + start);
                    let x = extremes[*ch as usize % extremes.len()];
                    s.replace_range(start..end, x);
                }
            }
            _ => {
                let c = alphabet[*ch as usize % alphabet.len()] as char;
                let end = s[i..].chars().next().map_or(i, |c| i + c.len_utf8());
                s.replace_range(i..end, &c.to_string());
            }
        }
    }
    s
}

/// Parses `xml` as the sim crate does; an accepted arm is built into the rapier plant and
/// stepped. Every refusal is a typed error naming something; nothing panics.
fn check_urdf(xml: &str) -> Result<(), TestCaseError> {
    use telerehab_sim::robot::{MultibodyArm, PlantOptions, UrdfError, parse_arm};
    match parse_arm(xml, &[]) {
        Ok(desc) => {
            let n = desc.ndofs();
            prop_assert!(n >= 1);
            let opts = PlantOptions {
                gravity: [0.0, 0.0, -9.81],
                ..PlantOptions::default()
            };
            if let Ok(mut plant) = MultibodyArm::new(&desc, opts) {
                let tau = vec![0.1; n];
                for _ in 0..5 {
                    if plant.step(&tau, nalgebra::Vector3::zeros()).is_err() {
                        break;
                    }
                }
            }
        }
        Err(e) => {
            let msg = e.to_string();
            prop_assert!(!msg.is_empty());
            if let UrdfError::Element { name: _, kind, .. } = &e {
                prop_assert!(["joint", "link", "robot"].contains(kind), "{}", msg);
            }
        }
    }
    Ok(())
}

/// The CLI's coefficient lists (`telerehab stability l1 --num .. --den ..`, `small-gain`):
/// tokens of numbers, extreme numbers and junk, separated by spaces or commas.
fn coefficient_text(tokens: &[(u8, f64)]) -> String {
    let junk = [
        "",
        ",",
        " ,",
        "nan",
        "inf",
        "-inf",
        "1e309",
        "-0",
        "0x10",
        "1_0",
        "+",
        "e5",
        "1..2",
        "\u{00a0}1",
        "\t",
    ];
    let mut s = String::new();
    for (k, x) in tokens {
        match k % 6 {
            0 => s.push_str(junk[*k as usize % junk.len()]),
            1 => s.push_str(&format!("{x:e}")),
            2 => s.push_str(&format!("{}", (x * 10.0).round())),
            3 => s.push('0'),
            _ => s.push_str(&format!("{x}")),
        }
        s.push(if k % 3 == 0 { ',' } else { ' ' });
    }
    s
}

fn check_cli_error(e: &telerehab_io::cli::CliError, options: &[&str]) -> Result<(), TestCaseError> {
    prop_assert!(
        !e.message.is_empty() && !e.message.contains('\n'),
        "{}",
        e.message
    );
    prop_assert_eq!(e.code, telerehab_io::cli::exit::USAGE, "{}", e.message);
    prop_assert!(
        options.iter().any(|o| e.message.contains(o)),
        "names no option: {}",
        e.message
    );
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(cases()))]

    /// The shipped URDF files with random edits: refused with a typed error, or built and
    /// stepped; never a panic.
    #[test]
    fn urdf_files_with_random_edits(device in 0usize..3, edits in proptest::collection::vec((any::<usize>(), any::<u8>()), 1..6)) {
        let d = telerehab_sim::robot::Device::ALL[device];
        check_urdf(&mutate_urdf(d.urdf(), &edits))?;
    }

    /// URDF from any text (mostly not XML): a parse error, never a panic.
    #[test]
    fn urdf_from_any_text(text in "\\PC{0,300}") {
        check_urdf(&text)?;
        check_urdf(&format!("<robot name=\"r\">{text}</robot>"))?;
    }

    /// Coefficient lists of `stability l1` and `small-gain`: parsed or refused with a usage
    /// error naming the option; a parsed pair gives a norm, "unbounded" or a typed error.
    #[test]
    fn cli_coefficient_lists(
        num in proptest::collection::vec((any::<u8>(), -1e6..1e6f64), 0..8),
        den in proptest::collection::vec((any::<u8>(), -1e6..1e6f64), 0..8),
        json in any::<bool>(),
    ) {
        use telerehab_io::cli::stability;
        let (n, d) = (coefficient_text(&num), coefficient_text(&den));
        match stability::l1(&n, &d, json) {
            Ok(text) => prop_assert!(!text.is_empty()),
            Err(e) => check_cli_error(&e, &["--num", "--den"])?,
        }
        match stability::small_gain_cmd(&n, &d, &d, &n, json) {
            Ok(text) => prop_assert!(!text.is_empty()),
            Err(e) => check_cli_error(&e, &["--hs-num", "--hs-den", "--zp-num", "--zp-den"])?,
        }
    }
}
