//! The two sites of a session and the key expressions each one publishes.

use telerehab_io::transport::ServiceNames;

/// The patient site's name in service names and certificates.
pub const PATIENT: &str = "patient";
/// The therapist site's name in service names and certificates.
pub const THERAPIST: &str = "therapist";

/// One end of the link: the local site of session `session` and its peer.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct LinkEnd {
    names: ServiceNames,
    site: String,
    peer: String,
}

/// The services a bridge forwards, for one direction.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Forwarded {
    /// `telerehab/<session>/<site>/telemetry` as well (a remote dashboard); the link and
    /// the events are always forwarded.
    pub telemetry: bool,
}

impl LinkEnd {
    /// The end of site `site` (`patient` or `therapist`) of session `session`; an error names
    /// the argument.
    pub fn new(session: &str, site: &str) -> Result<Self, String> {
        let peer = match site {
            PATIENT => THERAPIST,
            THERAPIST => PATIENT,
            other => {
                return Err(format!(
                    "--site `{other}`: expected `{PATIENT}` or `{THERAPIST}`"
                ));
            }
        };
        if session.is_empty()
            || !session
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_')
        {
            return Err(format!(
                "--session `{session}`: expected letters, digits, `-` or `_` (it becomes a key expression)"
            ));
        }
        Ok(Self {
            names: ServiceNames::new(session),
            site: site.to_string(),
            peer: peer.to_string(),
        })
    }

    /// The session's service names.
    pub fn names(&self) -> &ServiceNames {
        &self.names
    }
    /// The local site.
    pub fn site(&self) -> &str {
        &self.site
    }
    /// The peer site.
    pub fn peer(&self) -> &str {
        &self.peer
    }

    /// The default certificate common name of `site` in this session: `<site>.<session>`.
    pub fn common_name(&self, site: &str) -> String {
        format!("{site}.{}", self.names.session())
    }

    /// The key expressions (= iceoryx2 service names) this site publishes to the peer.
    pub fn outbound(&self, f: Forwarded) -> Vec<String> {
        Self::keys(&self.names, &self.site, f)
    }

    /// The key expressions the peer publishes to this site.
    pub fn inbound(&self, f: Forwarded) -> Vec<String> {
        Self::keys(&self.names, &self.peer, f)
    }

    fn keys(n: &ServiceNames, from: &str, f: Forwarded) -> Vec<String> {
        let mut k = vec![n.link(from), n.events(from)];
        if f.telemetry {
            k.push(n.telemetry(from));
        }
        k
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_site_publishes_its_own_direction_only() {
        let p = LinkEnd::new("s1", PATIENT).unwrap();
        let t = LinkEnd::new("s1", THERAPIST).unwrap();
        let f = Forwarded { telemetry: true };
        assert_eq!(p.outbound(f), t.inbound(f));
        assert_eq!(p.inbound(f), t.outbound(f));
        assert!(p.outbound(f).iter().all(|k| !k.contains("therapist")));
        assert_eq!(
            p.outbound(Forwarded::default()),
            vec![
                "telerehab/s1/link/from_patient",
                "telerehab/s1/patient/events"
            ]
        );
        assert_eq!(p.common_name(THERAPIST), "therapist.s1");
    }

    #[test]
    fn bad_sites_and_sessions_name_the_flag() {
        assert!(LinkEnd::new("s", "robot").unwrap_err().contains("--site"));
        assert!(
            LinkEnd::new("a/b", PATIENT)
                .unwrap_err()
                .contains("--session")
        );
        assert!(
            LinkEnd::new("*", PATIENT)
                .unwrap_err()
                .contains("--session")
        );
    }
}
