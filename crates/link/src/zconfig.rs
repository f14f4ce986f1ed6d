//! The zenoh configuration of a bridge: a point-to-point peer link over mutual TLS with
//! access control by certificate common name, and real-time transport settings.
//!
//! Built as JSON (zenoh reads JSON5, a superset) so that it can be inspected and tested
//! without opening a network session.

use std::path::PathBuf;

use serde_json::{Value, json};

use crate::site::{Forwarded, LinkEnd};

/// The TLS files of one site (PEM).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TlsFiles {
    /// The clinic CA's certificate: the only root a peer's certificate may chain to.
    pub ca: PathBuf,
    /// This site's certificate (signed by the CA).
    pub cert: PathBuf,
    /// This site's private key.
    pub key: PathBuf,
}

/// How a bridge's link is secured.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Security {
    /// Mutual TLS; the peer's certificate must chain to the CA and carry one of
    /// `peer_common_names` to be allowed anything.
    Tls {
        /// The TLS files.
        files: TlsFiles,
        /// Accepted common names of the peer site's certificate.
        peer_common_names: Vec<String>,
        /// Accepted common names of remote observers (clinic dashboards): they may only
        /// subscribe to this site's events and telemetry.
        observer_common_names: Vec<String>,
    },
    /// Plain TCP, no authentication, no encryption (`--insecure`; tests and debugging only).
    Insecure,
}

/// Everything the zenoh configuration depends on.
#[derive(Debug, Clone, PartialEq)]
pub struct LinkOptions {
    /// The local end (session, site, peer).
    pub end: LinkEnd,
    /// Endpoints to listen on (`tls/0.0.0.0:7447`).
    pub listen: Vec<String>,
    /// Endpoints to connect to (`tls/clinic.example:7447`); retried until they answer.
    pub connect: Vec<String>,
    /// Security.
    pub security: Security,
    /// Which services are forwarded.
    pub forwarded: Forwarded,
    /// Link lease (ms): a silent link is declared dead after this long and the connecting
    /// side starts reconnecting; keep-alives go out every quarter of it.
    pub lease_ms: u64,
    /// Reconnection period (ms) of the connecting side, first and largest.
    pub retry_ms: (u64, u64),
}

/// The zenoh link protocols that authenticate both ends with the clinic's certificates:
/// QUIC (TLS 1.3 inside QUIC, the default: separate send and receive streams) and TLS over
/// TCP.
pub const SECURE_PROTOCOLS: [&str; 2] = ["quic", "tls"];

/// Default link lease (ms).
pub const DEFAULT_LEASE_MS: u64 = 3000;

/// zenoh's thread layout for the link's processes (`ZENOH_RUNTIME`, RON): every zenoh
/// runtime (application, acceptor, transmit, network) handed over to one receive runtime
/// of one worker thread. By default zenoh runs five runtimes on six threads, and a sample
/// then crosses several of them between a put and the socket (each hand-over a wake-up of
/// a sleeping thread, 30-60 us on these VMs); on one thread the whole path stays on it.
/// Measured in the release build (`telerehab link bench`, README "Latency of the bridge
/// pair"): about 0.7x the default one-way latency at the median. A `ZENOH_RUNTIME` set in
/// the environment is kept.
pub const ZENOH_RUNTIME_LAYOUT: &str = "(rx: (worker_threads: 1), tx: (handover: rx), \
     net: (handover: rx), app: (handover: rx), acc: (handover: rx))";

/// Sets [`ZENOH_RUNTIME_LAYOUT`] unless the environment has its own `ZENOH_RUNTIME`. Call
/// it first thing in `main`, while the process has one thread (zenoh reads the variable
/// when it first starts a runtime).
pub fn use_zenoh_runtime_layout() {
    if std::env::var_os("ZENOH_RUNTIME").is_none() {
        // SAFETY: called at the start of `main`, before any other thread exists, so
        // nothing reads the environment concurrently.
        unsafe { std::env::set_var("ZENOH_RUNTIME", ZENOH_RUNTIME_LAYOUT) };
    }
}
/// Default reconnection periods (ms): first retry, largest period.
pub const DEFAULT_RETRY_MS: (u64, u64) = (100, 500);

/// Why a configuration is refused; names the flag.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ConfigError(pub String);

impl core::fmt::Display for ConfigError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(&self.0)
    }
}
impl core::error::Error for ConfigError {}

impl LinkOptions {
    /// Checks the endpoints against the security mode: with certificates every endpoint is
    /// `quic/` or `tls/` (both mutual TLS 1.3), without them every endpoint is `tcp/`; at
    /// least one endpoint.
    pub fn check(&self) -> Result<(), ConfigError> {
        if self.listen.is_empty() && self.connect.is_empty() {
            return Err(ConfigError(
                "no endpoint: give --listen quic/ADDR:PORT or --connect quic/HOST:PORT".into(),
            ));
        }
        let allowed: &[&str] = match self.security {
            Security::Tls { .. } => &SECURE_PROTOCOLS,
            Security::Insecure => &["tcp"],
        };
        for (flag, list) in [("--listen", &self.listen), ("--connect", &self.connect)] {
            for e in list {
                let proto = e.split_once('/').map_or("", |(p, _)| p);
                if !allowed.contains(&proto) {
                    return Err(ConfigError(match self.security {
                        Security::Tls { .. } => format!(
                            "{flag} `{e}`: only quic/ and tls/ endpoints are allowed (plain tcp/ needs --insecure)"
                        ),
                        Security::Insecure => {
                            format!("{flag} `{e}`: with --insecure the endpoints are tcp/")
                        }
                    }));
                }
            }
        }
        if let Security::Tls { files, .. } = &self.security {
            for (flag, p) in [
                ("--ca", &files.ca),
                ("--cert", &files.cert),
                ("--key", &files.key),
            ] {
                if !p.is_file() {
                    return Err(ConfigError(format!(
                        "{flag} `{}`: no such file",
                        p.display()
                    )));
                }
            }
        }
        if self.lease_ms < 100 {
            return Err(ConfigError(format!(
                "--lease-ms {}: at least 100",
                self.lease_ms
            )));
        }
        Ok(())
    }

    /// The zenoh configuration as JSON.
    pub fn to_json(&self) -> Value {
        let (init, max) = self.retry_ms;
        let mut link = json!({
            "tx": {
                "lease": self.lease_ms,
                "keep_alive": 4,
                // A stale sample is worthless: a full queue drops after 1 ms (zenoh's
                // default; 100 us dropped ~3 % on this shared VM's stalls) rather than
                // block. The queues of the link packets (real time) and events (interactive
                // high) hold zenoh's largest number of batches, 16, instead of its default 2:
                // express samples are one batch each, so 2 batches dropped a sample whenever
                // the transmit task was held up for more than 2 samples plus 1 ms, which a
                // loaded machine does (0.2-5 % lost); 16 ride out a 16 ms stall (at 1 kHz) and
                // the delay emulation downstream still runs from the send stamp.
                "queue": {
                    "size": { "real_time": 16, "interactive_high": 16 },
                    "congestion_control": { "drop": { "wait_before_drop": 1000 } }
                }
            }
        });
        if let Security::Tls { files, .. } = &self.security {
            link["tls"] = json!({
                "root_ca_certificate": files.ca,
                "listen_private_key": files.key,
                "listen_certificate": files.cert,
                "enable_mtls": true,
                "connect_private_key": files.key,
                "connect_certificate": files.cert,
                "verify_name_on_connect": true,
                "close_link_on_expiration": true,
            });
        }
        json!({
            "mode": "peer",
            "listen": { "endpoints": self.listen, "exit_on_failure": true },
            "connect": {
                "endpoints": self.connect,
                "timeout_ms": -1,
                "exit_on_failure": false,
                "retry": {
                    "period_init_ms": init,
                    "period_max_ms": max,
                    "period_increase_factor": 2
                }
            },
            // No discovery traffic: the link is configured, point to point, and nothing is
            // sent in the clear.
            "scouting": {
                "multicast": { "enabled": false },
                "gossip": { "enabled": false }
            },
            "transport": { "link": link },
            "adminspace": { "enabled": false },
            "access_control": self.access_control(),
        })
    }

    /// The zenoh configuration, parsed by zenoh.
    pub fn to_zenoh(&self) -> Result<zenoh::Config, ConfigError> {
        zenoh::Config::from_json5(&self.to_json().to_string())
            .map_err(|e| ConfigError(format!("zenoh configuration: {e}")))
    }

    /// The access control list: deny by default; the peer (by certificate common name) may
    /// publish its own direction and subscribe to ours; observers may subscribe to our events
    /// and telemetry; we publish our direction and subscribe to the peer's.
    pub fn access_control(&self) -> Value {
        let end = &self.end;
        let ping = crate::bridge::PingKeys::of(end);
        let mut ours = end.outbound(self.forwarded);
        ours.extend([ping.our_ping, ping.our_pong]);
        let mut theirs = end.inbound(self.forwarded);
        theirs.extend([ping.their_ping, ping.their_pong]);
        let n = end.names();
        let mut observed = vec![n.events(end.site())];
        if self.forwarded.telemetry {
            observed.push(n.telemetry(end.site()));
        }
        let rule = |id: &str, msg: &str, flow: &str, keys: &[String]| {
            json!({ "id": id, "messages": [msg], "flows": [flow], "permission": "allow",
                    "key_exprs": keys })
        };
        let rules = vec![
            rule("peer_publishes_its_direction", "put", "ingress", &theirs),
            rule(
                "peer_subscribes_to_ours",
                "declare_subscriber",
                "ingress",
                &ours,
            ),
            rule("we_publish_our_direction", "put", "egress", &ours),
            rule(
                "we_subscribe_to_theirs",
                "declare_subscriber",
                "egress",
                &theirs,
            ),
            rule(
                "observer_subscribes",
                "declare_subscriber",
                "ingress",
                &observed,
            ),
            rule("observer_receives", "put", "egress", &observed),
        ];
        let (peer_subject, observer_subject) = match &self.security {
            Security::Tls {
                peer_common_names,
                observer_common_names,
                ..
            } => (
                json!({ "id": "peer", "cert_common_names": peer_common_names,
                        "link_protocols": SECURE_PROTOCOLS }),
                if observer_common_names.is_empty() {
                    None
                } else {
                    Some(
                        json!({ "id": "observer", "cert_common_names": observer_common_names,
                                 "link_protocols": SECURE_PROTOCOLS }),
                    )
                },
            ),
            // Without certificates nobody can be told apart: any peer is "the peer".
            Security::Insecure => (json!({ "id": "peer" }), None),
        };
        let mut subjects = vec![peer_subject];
        let mut policies = vec![json!({
            "id": "peer_policy",
            "rules": ["peer_publishes_its_direction", "peer_subscribes_to_ours",
                      "we_publish_our_direction", "we_subscribe_to_theirs"],
            "subjects": ["peer"],
        })];
        if let Some(o) = observer_subject {
            subjects.push(o);
            policies.push(json!({
                "id": "observer_policy",
                "rules": ["observer_subscribes", "observer_receives"],
                "subjects": ["observer"],
            }));
        }
        json!({
            "enabled": true,
            "default_permission": "deny",
            "rules": rules,
            "subjects": subjects,
            "policies": policies,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::site::{PATIENT, THERAPIST};

    fn tls_opts(dir: &std::path::Path) -> LinkOptions {
        for f in ["ca.pem", "p.pem", "p.key"] {
            std::fs::write(dir.join(f), "x").unwrap();
        }
        LinkOptions {
            end: LinkEnd::new("s1", PATIENT).unwrap(),
            listen: vec![],
            connect: vec!["tls/10.0.0.1:7447".into()],
            security: Security::Tls {
                files: TlsFiles {
                    ca: dir.join("ca.pem"),
                    cert: dir.join("p.pem"),
                    key: dir.join("p.key"),
                },
                peer_common_names: vec!["therapist.s1".into()],
                observer_common_names: vec![],
            },
            forwarded: Forwarded::default(),
            lease_ms: DEFAULT_LEASE_MS,
            retry_ms: DEFAULT_RETRY_MS,
        }
    }

    fn tmpdir(tag: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("telerehab-link-{tag}-{}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    #[test]
    fn tls_is_mutual_and_nothing_is_in_the_clear() {
        let d = tmpdir("cfg");
        let o = tls_opts(&d);
        o.check().unwrap();
        let j = o.to_json();
        assert_eq!(j["transport"]["link"]["tls"]["enable_mtls"], true);
        assert_eq!(
            j["transport"]["link"]["tls"]["verify_name_on_connect"],
            true
        );
        assert_eq!(j["scouting"]["multicast"]["enabled"], false);
        assert_eq!(j["scouting"]["gossip"]["enabled"], false);
        // zenoh accepts it.
        o.to_zenoh().unwrap();
        // QUIC is mutual TLS 1.3 too; UDP and other unauthenticated protocols are not.
        let mut q = o.clone();
        q.connect = vec!["quic/10.0.0.1:7447".into()];
        q.check().unwrap();
        q.to_zenoh().unwrap();
        for plain in [
            "udp/10.0.0.1:7447",
            "ws/10.0.0.1:7447",
            "quicx/10.0.0.1:7447",
        ] {
            let mut bad = o.clone();
            bad.listen = vec![plain.into()];
            assert!(
                bad.check().unwrap_err().0.contains("only quic/ and tls/"),
                "{plain}"
            );
        }
        // A plaintext endpoint is refused without --insecure.
        let mut bad = o.clone();
        bad.connect = vec!["tcp/10.0.0.1:7447".into()];
        assert!(bad.check().unwrap_err().0.contains("--insecure"));
        let mut bad = o.clone();
        bad.security = Security::Insecure;
        assert!(bad.check().is_err(), "tls/ endpoint without certificates");
        std::fs::remove_dir_all(d).unwrap();
    }

    #[test]
    fn the_peer_may_publish_only_its_own_direction() {
        let d = tmpdir("acl");
        let o = tls_opts(&d);
        let acl = o.access_control();
        assert_eq!(acl["default_permission"], "deny");
        let rules = acl["rules"].as_array().unwrap();
        let find = |id: &str| rules.iter().find(|r| r["id"] == id).unwrap().clone();
        let ingress_put = find("peer_publishes_its_direction");
        assert_eq!(ingress_put["flows"], json!(["ingress"]));
        let keys: Vec<&str> = ingress_put["key_exprs"]
            .as_array()
            .unwrap()
            .iter()
            .map(|k| k.as_str().unwrap())
            .collect();
        assert!(keys.contains(&"telerehab/s1/link/from_therapist"));
        // A wrong implementation that let the peer publish our direction (or everything)
        // would show up here.
        assert!(
            keys.iter()
                .all(|k| !k.contains(PATIENT) && !k.contains('*'))
        );
        assert!(
            !keys
                .iter()
                .any(|k| k.contains(THERAPIST) && k.contains("s2"))
        );
        assert_eq!(
            acl["subjects"][0]["cert_common_names"],
            json!(["therapist.s1"])
        );
        std::fs::remove_dir_all(d).unwrap();
    }
}
