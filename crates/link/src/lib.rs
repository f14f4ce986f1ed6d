//! telerehab-link: the site link between machines.
//!
//! One bridge process per site forwards the site-link services of a session
//! (`telerehab/<session>/link/from_<site>`, the site's `events` and optionally its
//! `telemetry`) between the site's own iceoryx2 services and zenoh key expressions of the
//! same names. The daemons keep talking to iceoryx2 only: their real-time loop never touches
//! zenoh, tokio or a socket. Packets are forwarded byte for byte, so the session id, epoch,
//! sequence number and send stamp of every header arrive unchanged and the receiving
//! daemon's validation applies as on one machine.
//!
//! The zenoh session is a point-to-point peer link over mutual TLS (each site's certificate
//! signed by the clinic's CA, see [`certs`]) with zenoh access control keyed on the peer's
//! certificate common name (see [`zconfig`]): the peer may publish only its own direction of
//! its own session. Multicast and gossip scouting are off; a plaintext link needs an explicit
//! `--insecure`.
//!
//! This crate is the only one of the workspace that depends on zenoh (and through it tokio
//! and rustls): `telerehab link ...` runs this crate's `telerehab-link` binary.
#![warn(missing_docs)]

pub mod bench;
pub mod bridge;
pub mod certs;
pub mod cli;
pub mod netns;
pub mod outbound;
pub mod probe;
pub mod refusals;
pub mod session;
pub mod site;
pub mod zconfig;
pub mod zping;
