//! The explicit zenoh config of a tunnel: peer mode, no multicast or gossip
//! scouting (a peer is reached only through the endpoints given), listen and
//! connect endpoints as given. zenoh's default config would scout on
//! 224.0.0.224:7446 and listen on every interface.

use std::path::Path;

/// A zenoh config that cannot be built, with the condition named.
#[derive(Debug, thiserror::Error)]
pub enum PeerConfigError {
    /// An endpoint is not `<protocol>/<address>`.
    #[error(
        "zenoh endpoint {endpoint:?} is not <protocol>/<address> (e.g. tcp/127.0.0.1:7447, tcp/192.0.2.7:7447)"
    )]
    BadEndpoint {
        /// The endpoint given.
        endpoint: String,
    },
    /// A loopback-only config was asked for with another address.
    #[error(
        "zenoh endpoint {endpoint:?} is not tcp/127.0.0.1:<port>: --loopback-only admits nothing else"
    )]
    NotLoopback {
        /// The endpoint given.
        endpoint: String,
    },
    /// Neither a listen nor a connect endpoint: the tunnel would reach nobody.
    #[error("no zenoh endpoint: give --listen and/or --connect (or a --zenoh-config file)")]
    NoEndpoint,
    /// zenoh refused a file or a value.
    #[error("zenoh config {what}: {detail}")]
    Zenoh {
        /// What was being set or read.
        what: String,
        /// zenoh's complaint.
        detail: String,
    },
}

/// The loopback address every local endpoint uses.
pub const LOOPBACK_TCP: &str = "tcp/127.0.0.1:";

/// The endpoints of one tunnel.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Endpoints {
    /// Where it listens for its peer.
    pub listen: Vec<String>,
    /// Where it connects to its peer.
    pub connect: Vec<String>,
}

impl Endpoints {
    /// Check the shape of every endpoint; with `loopback_only`, that each is
    /// `tcp/127.0.0.1:<port>` with a port number.
    pub fn check(&self, loopback_only: bool) -> Result<(), PeerConfigError> {
        for e in self.listen.iter().chain(&self.connect) {
            let Some((proto, addr)) = e.split_once('/') else {
                return Err(PeerConfigError::BadEndpoint {
                    endpoint: e.clone(),
                });
            };
            if proto.is_empty() || addr.is_empty() {
                return Err(PeerConfigError::BadEndpoint {
                    endpoint: e.clone(),
                });
            }
            if loopback_only {
                let port = e.strip_prefix(LOOPBACK_TCP);
                if port.is_none_or(|p| p.parse::<u16>().is_err()) {
                    return Err(PeerConfigError::NotLoopback {
                        endpoint: e.clone(),
                    });
                }
            }
        }
        Ok(())
    }
}

/// The JSON5 text of a list of endpoints.
fn json_list(items: &[String]) -> String {
    let quoted: Vec<String> = items.iter().map(|s| format!("{s:?}")).collect();
    format!("[{}]", quoted.join(","))
}

/// The settings written over a base config, as (key, JSON5 value).
pub fn overrides(endpoints: &Endpoints) -> Vec<(&'static str, String)> {
    let mut set = vec![
        ("mode", "\"peer\"".to_string()),
        ("scouting/multicast/enabled", "false".to_string()),
        ("scouting/gossip/enabled", "false".to_string()),
    ];
    if !endpoints.listen.is_empty() {
        set.push(("listen/endpoints", json_list(&endpoints.listen)));
    }
    if !endpoints.connect.is_empty() {
        set.push(("connect/endpoints", json_list(&endpoints.connect)));
    }
    set
}

/// The tunnel's zenoh config: `file` (for TLS, authentication, a router) or
/// zenoh's defaults, then peer mode, scouting off and the endpoints.
pub fn build(endpoints: &Endpoints, file: Option<&Path>) -> Result<zenoh::Config, PeerConfigError> {
    let mut config = match file {
        Some(path) => zenoh::Config::from_file(path).map_err(|e| PeerConfigError::Zenoh {
            what: format!("file {}", path.display()),
            detail: e.to_string(),
        })?,
        None => zenoh::Config::default(),
    };
    if file.is_none() && endpoints.listen.is_empty() && endpoints.connect.is_empty() {
        return Err(PeerConfigError::NoEndpoint);
    }
    for (key, value) in overrides(endpoints) {
        config
            .insert_json5(key, &value)
            .map_err(|e| PeerConfigError::Zenoh {
                what: format!("{key} = {value}"),
                detail: e.to_string(),
            })?;
    }
    Ok(config)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ends(listen: &[&str], connect: &[&str]) -> Endpoints {
        Endpoints {
            listen: listen.iter().map(|s| s.to_string()).collect(),
            connect: connect.iter().map(|s| s.to_string()).collect(),
        }
    }

    #[test]
    fn loopback_only_refuses_any_other_address() {
        assert!(ends(&["tcp/127.0.0.1:7447"], &[]).check(true).is_ok());
        for bad in ["tcp/0.0.0.0:7447", "udp/127.0.0.1:7447", "tcp/127.0.0.1:x"] {
            assert!(
                matches!(
                    ends(&[], &[bad]).check(true),
                    Err(PeerConfigError::NotLoopback { .. })
                ),
                "{bad}"
            );
        }
        assert!(ends(&["tcp/192.0.2.7:7447"], &[]).check(false).is_ok());
        assert!(matches!(
            ends(&["7447"], &[]).check(false),
            Err(PeerConfigError::BadEndpoint { .. })
        ));
    }

    #[test]
    fn the_built_config_is_a_peer_without_scouting_on_the_given_endpoints() {
        let e = ends(&["tcp/127.0.0.1:40001"], &["tcp/127.0.0.1:40002"]);
        let c = build(&e, None).unwrap();
        // Read back through zenoh's own accessors, not our strings.
        let get = |k: &str| c.get_json(k).unwrap();
        assert_eq!(get("mode"), "\"peer\"");
        assert_eq!(get("scouting/multicast/enabled"), "false");
        assert_eq!(get("scouting/gossip/enabled"), "false");
        assert!(get("listen/endpoints").contains("tcp/127.0.0.1:40001"));
        assert!(get("connect/endpoints").contains("tcp/127.0.0.1:40002"));
        assert!(!get("listen/endpoints").contains("0.0.0.0"));
    }

    #[test]
    fn no_endpoint_and_no_file_is_refused() {
        assert!(matches!(
            build(&Endpoints::default(), None),
            Err(PeerConfigError::NoEndpoint)
        ));
    }
}
