//! The secure profile's Zenoh settings: what a client identity and the router get.
//!
//! A client presents a [`ClientIdentity`]: mutual TLS (the certificate's common name is the
//! identity) and a user name and password. The router ([`RouterSecurity`]) listens on TLS
//! only, checks client certificates and passwords, and enforces the access-control list
//! written from [`crate::acl`] at every start, so a router never runs rules older than its
//! code. The files these come from (`deployment.toml`, `identity.toml`, the certificates) are
//! laid out and read by `mobileuse-runtime` (`runtime::secure`) and written by
//! `mobileuse secure`.

use std::path::{Path, PathBuf};

use serde::{Serialize, Serializer};
use serde_json::Value;

use crate::acl::{self, IdentityEntry};
use crate::keys::Keys;

/// The port the secure router listens on unless told otherwise.
pub const DEFAULT_PORT: u16 = 7447;

/// One Zenoh setting: its path in the configuration and its JSON value.
pub type Setting = (&'static str, Value);

/// What can be wrong with the secure profile's files.
#[derive(Debug, thiserror::Error)]
pub enum SecureError {
    #[error("{path}: {reason}")]
    Read { path: PathBuf, reason: String },
    #[error("{0}")]
    Invalid(String),
}

/// The TLS files of one end of a link: the deployment's CA, a certificate and its key.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TlsFiles {
    pub ca: PathBuf,
    pub cert: PathBuf,
    pub key: PathBuf,
}

/// Who a process is on a secure bus: what it shows the router.
#[derive(Clone, PartialEq, Eq)]
pub struct ClientIdentity {
    /// The identity directory it was read from (`DIR/identities/NAME`).
    pub dir: PathBuf,
    pub name: String,
    pub password: String,
    pub tls: TlsFiles,
    /// When the certificate stops being valid, seconds since the Unix epoch.
    pub not_after_s: u64,
}

impl std::fmt::Debug for ClientIdentity {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ClientIdentity")
            .field("dir", &self.dir)
            .field("name", &self.name)
            .field("password", &"***")
            .finish()
    }
}

/// Shown (in `--print-config`) as the directory it came from; never the password.
impl Serialize for ClientIdentity {
    fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        self.dir.serialize(serializer)
    }
}

/// What the router of a secure deployment enforces.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RouterSecurity {
    /// The deployment directory it was read from.
    pub dir: PathBuf,
    pub bus_root: String,
    /// The port it listens on when not told otherwise.
    pub port: u16,
    pub tls: TlsFiles,
    /// `user:password` of every identity, one a line.
    pub passwords: PathBuf,
    /// Every identity of the deployment, for the access-control list.
    pub identities: Vec<IdentityEntry>,
}

/// Shown (in `--print-config`) as the deployment directory it came from.
impl Serialize for RouterSecurity {
    fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        self.dir.serialize(serializer)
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

/// Which end of a TLS link a process is: a client connects, the router listens.
#[derive(Debug, Clone, Copy)]
enum End {
    Connect,
    Listen,
}

/// Mutual TLS with `tls` at `end` of the link; the link closes when a certificate expires.
fn tls_settings(tls: &TlsFiles, end: End) -> Result<Vec<Setting>, SecureError> {
    let (cert, key) = match end {
        End::Connect => (
            "transport/link/tls/connect_certificate",
            "transport/link/tls/connect_private_key",
        ),
        End::Listen => (
            "transport/link/tls/listen_certificate",
            "transport/link/tls/listen_private_key",
        ),
    };
    Ok(vec![
        (
            "transport/link/tls/root_ca_certificate",
            path_str(&tls.ca)?.into(),
        ),
        (cert, path_str(&tls.cert)?.into()),
        (key, path_str(&tls.key)?.into()),
        ("transport/link/tls/enable_mtls", true.into()),
        ("transport/link/tls/close_link_on_expiration", true.into()),
    ])
}

/// The Zenoh settings a client of `identity` needs.
pub fn identity_settings(identity: &ClientIdentity) -> Result<Vec<Setting>, SecureError> {
    let mut settings = tls_settings(&identity.tls, End::Connect)?;
    settings.extend([
        ("transport/link/tls/verify_name_on_connect", true.into()),
        ("transport/auth/usrpwd/user", identity.name.clone().into()),
        (
            "transport/auth/usrpwd/password",
            identity.password.clone().into(),
        ),
    ]);
    Ok(settings)
}

/// The Zenoh settings of the router of `router`'s deployment, listening on `listen` (its
/// port on every interface when empty).
pub fn router_settings(
    router: &RouterSecurity,
    listen: &[String],
) -> Result<Vec<Setting>, SecureError> {
    let keys = Keys::new(&router.bus_root)
        .map_err(|e| SecureError::Invalid(format!("{}: {e}", router.dir.display())))?;
    let listen = if listen.is_empty() {
        vec![tls_endpoint("0.0.0.0", router.port)]
    } else {
        listen.to_vec()
    };
    if let Some(plain) = listen.iter().find(|l| !l.starts_with("tls/")) {
        return Err(SecureError::Invalid(format!(
            "the secure router listens on TLS only, not {plain}; use tls/HOST:PORT"
        )));
    }
    let mut settings = vec![("listen/endpoints", serde_json::json!(listen))];
    settings.extend(tls_settings(&router.tls, End::Listen)?);
    settings.extend([
        (
            "transport/auth/usrpwd/dictionary_file",
            path_str(&router.passwords)?.into(),
        ),
        (
            "access_control",
            acl::access_control(&keys, &router.identities),
        ),
    ]);
    Ok(settings)
}

/// The settings as one JSON5 document (for `zenoh.json5` files other tools can use).
pub fn settings_document(settings: &[Setting]) -> Value {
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
