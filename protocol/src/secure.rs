//! The secure profile on disk, and the Zenoh settings it turns into.
//!
//! `mobileuse secure init DIR` writes a deployment directory:
//!
//! ```text
//! DIR/deployment.toml            bus root, router hosts and port, every identity and its kind
//! DIR/ca/ca.pem, ca.key          the deployment's certificate authority (key 0600)
//! DIR/router/cert.pem, key.pem   the router's TLS certificate and key
//! DIR/router/passwords.txt       user:password of every identity (0600)
//! DIR/router/zenoh.json5         the router's whole Zenoh config, for `zenohd` users
//! DIR/identities/NAME/           one per identity: identity.toml (0600), cert.pem,
//!                                key.pem (0600), ca.pem, zenoh.json5 (0600)
//! ```
//!
//! Processes are given `--identity DIR/identities/NAME`; [`apply_identity`] sets mutual TLS
//! (the certificate's common name is the identity) and user/password authentication.
//! [`router_config`] makes the router's settings, with the access-control list written from
//! [`crate::acl`] at every start, so a router never runs rules older than its code.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::acl::{self, IdentityEntry, IdentityKind};
use crate::keys::Keys;

/// The port the secure router listens on unless told otherwise.
pub const DEFAULT_PORT: u16 = 7447;

/// `DIR/deployment.toml`.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Deployment {
    /// Root of every key (`--bus-root`).
    pub bus_root: String,
    /// Host names and addresses the router is reached at (its certificate names them all).
    pub router_hosts: Vec<String>,
    pub port: u16,
    pub identities: Vec<IdentityEntry>,
}

/// `DIR/identities/NAME/identity.toml`: who this process is and how it reaches the router.
#[derive(Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct IdentityFile {
    pub name: String,
    pub kind: IdentityKind,
    pub bus_root: String,
    /// Router endpoints, e.g. `tls/127.0.0.1:7447`.
    pub connect: Vec<String>,
    pub password: String,
    /// When the certificate stops being valid, seconds since the Unix epoch.
    pub not_after_s: u64,
}

impl std::fmt::Debug for IdentityFile {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("IdentityFile")
            .field("name", &self.name)
            .field("kind", &self.kind)
            .field("connect", &self.connect)
            .field("password", &"***")
            .finish()
    }
}

/// What can be wrong with a secure directory.
#[derive(Debug, thiserror::Error)]
pub enum SecureError {
    #[error("{path}: {reason}")]
    Read { path: PathBuf, reason: String },
    #[error("{0}")]
    Invalid(String),
}

fn read(path: &Path, what: &str) -> Result<String, SecureError> {
    std::fs::read_to_string(path).map_err(|e| SecureError::Read {
        path: path.to_owned(),
        reason: format!(
            "cannot read {what} ({e}); make the directory with `mobileuse secure init DIR` \
             and pass --identity DIR/identities/NAME"
        ),
    })
}

fn parse<T: serde::de::DeserializeOwned>(path: &Path, text: &str) -> Result<T, SecureError> {
    toml::from_str(text).map_err(|e| SecureError::Read {
        path: path.to_owned(),
        reason: format!("not a valid file of this version: {e}"),
    })
}

impl Deployment {
    pub fn path(dir: &Path) -> PathBuf {
        dir.join("deployment.toml")
    }

    pub fn load(dir: &Path) -> Result<Deployment, SecureError> {
        let path = Deployment::path(dir);
        parse(&path, &read(&path, "the deployment manifest")?)
    }

    pub fn identity(&self, name: &str) -> Option<&IdentityEntry> {
        self.identities.iter().find(|i| i.name == name)
    }

    /// The endpoints clients dial: the first router host on the deployment's port.
    pub fn connect_endpoints(&self) -> Vec<String> {
        self.router_hosts
            .first()
            .map(|host| vec![tls_endpoint(host, self.port)])
            .unwrap_or_default()
    }
}

/// `tls/HOST:PORT`, with IPv6 addresses in brackets.
pub fn tls_endpoint(host: &str, port: u16) -> String {
    if host.contains(':') {
        format!("tls/[{host}]:{port}")
    } else {
        format!("tls/{host}:{port}")
    }
}

/// The files of one identity directory.
#[derive(Debug, Clone)]
pub struct IdentityDir {
    pub dir: PathBuf,
}

impl IdentityDir {
    pub fn new(dir: impl Into<PathBuf>) -> Self {
        Self { dir: dir.into() }
    }
    pub fn file(&self) -> PathBuf {
        self.dir.join("identity.toml")
    }
    pub fn cert(&self) -> PathBuf {
        self.dir.join("cert.pem")
    }
    pub fn key(&self) -> PathBuf {
        self.dir.join("key.pem")
    }
    pub fn ca(&self) -> PathBuf {
        self.dir.join("ca.pem")
    }
    pub fn zenoh_config(&self) -> PathBuf {
        self.dir.join("zenoh.json5")
    }

    pub fn load(&self) -> Result<IdentityFile, SecureError> {
        let path = self.file();
        let identity: IdentityFile = parse(&path, &read(&path, "the identity file")?)?;
        for file in [self.cert(), self.key(), self.ca()] {
            if !file.is_file() {
                return Err(SecureError::Read {
                    path: file,
                    reason: "missing; copy the whole identity directory".into(),
                });
            }
        }
        Ok(identity)
    }
}

/// The router's files inside a deployment directory.
pub fn router_dir(dir: &Path) -> PathBuf {
    dir.join("router")
}

/// The directory of identity `name` inside a deployment directory.
pub fn identity_dir(dir: &Path, name: &str) -> IdentityDir {
    IdentityDir::new(dir.join("identities").join(name))
}

fn path_str(path: &Path) -> Result<String, SecureError> {
    let absolute = std::path::absolute(path).map_err(|e| SecureError::Read {
        path: path.to_owned(),
        reason: e.to_string(),
    })?;
    absolute
        .to_str()
        .map(str::to_owned)
        .ok_or_else(|| SecureError::Invalid(format!("{} is not UTF-8", absolute.display())))
}

/// The Zenoh settings (as `key -> JSON value` pairs) a client of `identity` needs.
pub fn identity_settings(
    dir: &IdentityDir,
    identity: &IdentityFile,
) -> Result<Vec<(&'static str, serde_json::Value)>, SecureError> {
    Ok(vec![
        (
            "transport/link/tls/root_ca_certificate",
            path_str(&dir.ca())?.into(),
        ),
        (
            "transport/link/tls/connect_certificate",
            path_str(&dir.cert())?.into(),
        ),
        (
            "transport/link/tls/connect_private_key",
            path_str(&dir.key())?.into(),
        ),
        ("transport/link/tls/enable_mtls", true.into()),
        ("transport/link/tls/verify_name_on_connect", true.into()),
        ("transport/link/tls/close_link_on_expiration", true.into()),
        ("transport/auth/usrpwd/user", identity.name.clone().into()),
        (
            "transport/auth/usrpwd/password",
            identity.password.clone().into(),
        ),
    ])
}

/// The Zenoh settings of the router of the deployment in `dir`, listening on `listen`.
pub fn router_settings(
    dir: &Path,
    listen: &[String],
) -> Result<Vec<(&'static str, serde_json::Value)>, SecureError> {
    let deployment = Deployment::load(dir)?;
    let keys = Keys::new(&deployment.bus_root)
        .map_err(|e| SecureError::Invalid(format!("{}: {e}", Deployment::path(dir).display())))?;
    let router = router_dir(dir);
    let files = [
        router.join("cert.pem"),
        router.join("key.pem"),
        router.join("ca.pem"),
        router.join("passwords.txt"),
    ];
    for file in &files {
        if !file.is_file() {
            return Err(SecureError::Read {
                path: file.clone(),
                reason: "missing; run `mobileuse secure init` again".into(),
            });
        }
    }
    let listen = if listen.is_empty() {
        vec![tls_endpoint("0.0.0.0", deployment.port)]
    } else {
        listen.to_vec()
    };
    if let Some(plain) = listen.iter().find(|l| !l.starts_with("tls/")) {
        return Err(SecureError::Invalid(format!(
            "the secure router listens on TLS only, not {plain}; use tls/HOST:PORT"
        )));
    }
    Ok(vec![
        ("listen/endpoints", serde_json::json!(listen)),
        (
            "transport/link/tls/root_ca_certificate",
            path_str(&files[2])?.into(),
        ),
        (
            "transport/link/tls/listen_certificate",
            path_str(&files[0])?.into(),
        ),
        (
            "transport/link/tls/listen_private_key",
            path_str(&files[1])?.into(),
        ),
        ("transport/link/tls/enable_mtls", true.into()),
        ("transport/link/tls/close_link_on_expiration", true.into()),
        (
            "transport/auth/usrpwd/dictionary_file",
            path_str(&files[3])?.into(),
        ),
        (
            "access_control",
            acl::access_control(&keys, &deployment.identities),
        ),
    ])
}

/// Applies settings to a Zenoh config.
pub fn apply(
    config: &mut zenoh::Config,
    settings: &[(&'static str, serde_json::Value)],
) -> Result<(), SecureError> {
    for (key, value) in settings {
        config
            .insert_json5(key, &value.to_string())
            .map_err(|e| SecureError::Invalid(format!("zenoh setting {key}: {e}")))?;
    }
    Ok(())
}

/// The settings as one JSON5 document (for `zenoh.json5` files other tools can use).
pub fn settings_document(settings: &[(&'static str, serde_json::Value)]) -> serde_json::Value {
    let mut doc = serde_json::json!({});
    for (key, value) in settings {
        let mut node = &mut doc;
        for part in key.split('/') {
            if !node.is_object() {
                *node = serde_json::json!({});
            }
            node = &mut node[part];
        }
        *node = value.clone();
    }
    doc
}
