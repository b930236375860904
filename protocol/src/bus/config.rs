//! The resolved bus settings of a process ([`BusConfig`]) and the Zenoh configuration they
//! make. Flags, environment variables and files are read by `mobileuse-runtime`; this is what
//! they resolve to.

use std::path::PathBuf;

use serde::{Deserialize, Serialize};

use super::BusError;
use crate::secure::{self, ClientIdentity, RouterSecurity};

crate::named_enum! {
    /// The Zenoh mode of a process.
    #[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
    #[serde(rename_all = "lowercase")]
    pub enum Mode, UnknownMode "Zenoh mode" {
        Peer => "peer",
        Client => "client",
        Router => "router",
    }
}

/// The router every process connects to unless told otherwise (what `mobileuse up` and
/// `deploy/compose.yaml` run).
pub const DEFAULT_ROUTER: &str = "tcp/127.0.0.1:7447";

/// The resolved bus settings of a process.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BusConfig {
    pub mode: Mode,
    pub connect: Vec<String>,
    pub listen: Vec<String>,
    pub zenoh_config: Option<PathBuf>,
    pub root: String,
    pub multicast_scouting: bool,
    /// Who this process is on a secure bus (`--identity`), loaded from its directory.
    pub identity: Option<ClientIdentity>,
    /// For a router: the TLS, passwords and access-control list of the deployment it
    /// enforces (`mobileuse router --secure DIR`). Not a flag of its own.
    pub secure_router: Option<RouterSecurity>,
}

impl Default for BusConfig {
    /// A client of [`DEFAULT_ROUTER`] on the default root, multicast scouting off.
    fn default() -> Self {
        BusConfig {
            mode: Mode::Client,
            connect: vec![DEFAULT_ROUTER.to_owned()],
            listen: Vec::new(),
            zenoh_config: None,
            root: crate::keys::DEFAULT_ROOT.to_owned(),
            multicast_scouting: false,
            identity: None,
            secure_router: None,
        }
    }
}

impl BusConfig {
    /// The Zenoh configuration this resolves to. Public for tests that need a raw Zenoh
    /// session of their own (to put bytes that are not an envelope); processes use [`Bus`].
    ///
    /// [`Bus`]: crate::Bus
    pub fn zenoh_config(&self) -> Result<zenoh::Config, BusError> {
        let mut config = match &self.zenoh_config {
            Some(path) => zenoh::Config::from_file(path).map_err(|e| {
                BusError::Config(format!(
                    "cannot read Zenoh config {}: {e}; check the path given to --zenoh-config",
                    path.display()
                ))
            })?,
            None => zenoh::Config::default(),
        };
        let mut settings = vec![("mode", serde_json::json!(self.mode.as_str()))];
        if !self.connect.is_empty() {
            settings.push(("connect/endpoints", serde_json::json!(self.connect)));
        }
        if !self.listen.is_empty() {
            settings.push(("listen/endpoints", serde_json::json!(self.listen)));
        }
        settings.push((
            "scouting/multicast/enabled",
            serde_json::json!(self.multicast_scouting),
        ));
        // A client that lost its router tries again every 250-500 ms (Zenoh's default backs
        // off from 1 s to 4 s): queries wait for it (`Bus::query`), so the gap is what a task
        // loses, and every client is back within half a second of its router. A Zenoh
        // configuration file given with --zenoh-config decides this itself.
        if self.mode == Mode::Client && self.zenoh_config.is_none() {
            settings.push((
                "connect/retry",
                serde_json::json!({"period_init_ms": 250, "period_max_ms": 500}),
            ));
        }
        if let Some(identity) = &self.identity {
            settings.extend(secure::identity_settings(identity)?);
        }
        if let Some(router) = &self.secure_router {
            settings.extend(secure::router_settings(router, &self.listen)?);
        }
        for (key, value) in &settings {
            config
                .insert_json5(key, &value.to_string())
                .map_err(|e| BusError::Config(format!("{key} = {value}: {e}")))?;
        }
        Ok(config)
    }
}
