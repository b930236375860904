//! The bus flags every process shares ([`BusArgs`]) and the `[bus]` table of a TOML file
//! ([`BusFile`]), resolved into the protocol's [`BusConfig`]: flag > environment variable >
//! file > default.

use std::path::PathBuf;

use clap::builder::{PossibleValuesParser, TypedValueParser};
use mobileuse_protocol::bus::{BusConfig, Mode, DEFAULT_ROUTER};
use mobileuse_protocol::secure::SecureError;
use serde::{Deserialize, Serialize};

use crate::secure::IdentityDir;

/// `--mode`: one of the Zenoh modes, by name.
fn mode_parser() -> impl TypedValueParser<Value = Mode> {
    PossibleValuesParser::new(Mode::ALL.map(Mode::as_str)).try_map(|name| name.parse::<Mode>())
}

/// Bus flags shared by every process. Flag > environment variable > TOML `[bus]` > default.
#[derive(Debug, Clone, Default, clap::Args)]
pub struct BusArgs {
    /// Zenoh mode of this process [default: client].
    #[arg(long, env = "MOBILEUSE_ZENOH_MODE", value_parser = mode_parser())]
    pub mode: Option<Mode>,
    /// Endpoint(s) to connect to, e.g. tcp/192.168.1.10:7447 [default: tcp/127.0.0.1:7447].
    #[arg(long, env = "MOBILEUSE_ZENOH_CONNECT", value_delimiter = ',')]
    pub connect: Vec<String>,
    /// Endpoint(s) to listen on, e.g. tcp/0.0.0.0:7447.
    #[arg(long, env = "MOBILEUSE_ZENOH_LISTEN", value_delimiter = ',')]
    pub listen: Vec<String>,
    /// A Zenoh JSON5 configuration file (TLS, authentication, ...); the flags above override it.
    #[arg(long, env = "MOBILEUSE_ZENOH_CONFIG")]
    pub zenoh_config: Option<PathBuf>,
    /// Root of every key, to run several installations on one router [default: mobileuse].
    #[arg(long, env = "MOBILEUSE_BUS_ROOT")]
    pub bus_root: Option<String>,
    /// Find peers and routers by UDP multicast (off unless asked).
    #[arg(long, env = "MOBILEUSE_MULTICAST_SCOUTING")]
    pub multicast_scouting: Option<bool>,
    /// This process's identity for the secure profile: a directory made by `mobileuse secure
    /// init` (DIR/identities/NAME). Sets mutual TLS, user and password, and the router to dial.
    #[arg(long, env = "MOBILEUSE_IDENTITY")]
    pub identity: Option<PathBuf>,
}

/// The `[bus]` table of a TOML configuration file.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BusFile {
    pub mode: Option<Mode>,
    pub connect: Option<Vec<String>>,
    pub listen: Option<Vec<String>>,
    pub zenoh_config: Option<PathBuf>,
    pub bus_root: Option<String>,
    pub multicast_scouting: Option<bool>,
    pub identity: Option<PathBuf>,
}

impl BusArgs {
    /// Flags and environment (already merged by clap) over the file over the defaults. An
    /// identity directory is read here: its router and bus root are the defaults of
    /// `--connect` and `--bus-root`, and one that cannot be read says what to do.
    pub fn resolve(&self, file: Option<&BusFile>) -> Result<BusConfig, SecureError> {
        let file = file.cloned().unwrap_or_default();
        let mode = self.mode.or(file.mode).unwrap_or(Mode::Client);
        let identity = match self.identity.clone().or(file.identity) {
            Some(dir) => {
                let dir = IdentityDir::new(dir);
                Some((dir.load()?, dir))
            }
            None => None,
        };
        let listen = if self.listen.is_empty() {
            file.listen.unwrap_or_default()
        } else {
            self.listen.clone()
        };
        let connect = if !self.connect.is_empty() {
            self.connect.clone()
        } else if let Some(connect) = file.connect {
            connect
        } else if mode == Mode::Router {
            Vec::new()
        } else if let Some((identity, _)) = &identity {
            identity.connect.clone()
        } else {
            vec![DEFAULT_ROUTER.to_owned()]
        };
        let root = self
            .bus_root
            .clone()
            .or(file.bus_root)
            .or_else(|| identity.as_ref().map(|(i, _)| i.bus_root.clone()))
            .unwrap_or_else(|| mobileuse_protocol::keys::DEFAULT_ROOT.to_owned());
        Ok(BusConfig {
            mode,
            connect,
            listen,
            zenoh_config: self.zenoh_config.clone().or(file.zenoh_config),
            root,
            multicast_scouting: self
                .multicast_scouting
                .or(file.multicast_scouting)
                .unwrap_or(false),
            identity: identity.map(|(file, dir)| dir.client_identity(&file)),
            secure_router: None,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn flags_beat_file_beats_default() {
        let file = BusFile {
            mode: Some(Mode::Peer),
            connect: Some(vec!["tcp/10.0.0.1:7447".into()]),
            bus_root: Some("lab".into()),
            ..Default::default()
        };
        let defaults = BusArgs::default().resolve(None).unwrap();
        assert_eq!(defaults.mode, Mode::Client);
        assert_eq!(defaults.connect, vec![DEFAULT_ROUTER.to_owned()]);
        assert_eq!(defaults.root, "mobileuse");
        assert!(!defaults.multicast_scouting);
        assert_eq!(defaults, BusConfig::default());

        let from_file = BusArgs::default().resolve(Some(&file)).unwrap();
        assert_eq!(from_file.mode, Mode::Peer);
        assert_eq!(from_file.root, "lab");

        let flags = BusArgs {
            connect: vec!["tcp/127.0.0.1:9000".into()],
            ..Default::default()
        }
        .resolve(Some(&file))
        .unwrap();
        assert_eq!(flags.connect, vec!["tcp/127.0.0.1:9000".to_owned()]);
        assert_eq!(flags.mode, Mode::Peer);
    }

    #[test]
    fn router_mode_does_not_connect_to_itself() {
        let cfg = BusArgs {
            mode: Some(Mode::Router),
            ..Default::default()
        }
        .resolve(None)
        .unwrap();
        assert!(cfg.connect.is_empty());
        assert!(cfg.zenoh_config().is_ok());
    }

    #[test]
    fn mode_flag_takes_the_mode_names() {
        let command = clap::Command::new("x");
        let parse = |name: &str| mode_parser().parse_ref(&command, None, name.as_ref());
        assert_eq!(parse("peer").unwrap(), Mode::Peer);
        assert_eq!(parse("router").unwrap(), Mode::Router);
        let error = parse("hub").unwrap_err().to_string();
        assert!(error.contains("peer, client, router"), "{error}");
    }
}
