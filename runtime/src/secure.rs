//! The secure profile on disk: the files `mobileuse secure init DIR` writes, and reading them
//! into what the bus needs ([`ClientIdentity`], [`RouterSecurity`]).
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
//! Processes are given `--identity DIR/identities/NAME` ([`IdentityDir::client_identity`]);
//! the router `--secure DIR` ([`router_security`]).

use std::path::{Path, PathBuf};

use mobileuse_protocol::acl::{IdentityEntry, IdentityKind};
use mobileuse_protocol::secure::{
    tls_endpoint, ClientIdentity, RouterSecurity, SecureError, TlsFiles,
};
use serde::{Deserialize, Serialize};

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

/// `Ok` when every one of `files` is there; else names the first missing one.
fn require(files: &[&Path], advice: &str) -> Result<(), SecureError> {
    match files.iter().find(|file| !file.is_file()) {
        Some(missing) => Err(SecureError::Read {
            path: missing.to_path_buf(),
            reason: format!("missing; {advice}"),
        }),
        None => Ok(()),
    }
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

    /// Reads `identity.toml`, checking that the certificate, key and CA are there too.
    pub fn load(&self) -> Result<IdentityFile, SecureError> {
        let path = self.file();
        let identity: IdentityFile = parse(&path, &read(&path, "the identity file")?)?;
        require(
            &[&self.cert(), &self.key(), &self.ca()],
            "copy the whole identity directory",
        )?;
        Ok(identity)
    }

    /// What a process of `identity` (read from this directory) shows the router.
    pub fn client_identity(&self, identity: &IdentityFile) -> ClientIdentity {
        ClientIdentity {
            dir: self.dir.clone(),
            name: identity.name.clone(),
            password: identity.password.clone(),
            tls: TlsFiles {
                ca: self.ca(),
                cert: self.cert(),
                key: self.key(),
            },
            not_after_s: identity.not_after_s,
        }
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

/// What the router of the deployment in `dir` enforces, read from its files.
pub fn router_security(dir: &Path) -> Result<RouterSecurity, SecureError> {
    let deployment = Deployment::load(dir)?;
    let router = router_dir(dir);
    let security = RouterSecurity {
        dir: dir.to_owned(),
        bus_root: deployment.bus_root,
        port: deployment.port,
        tls: TlsFiles {
            ca: router.join("ca.pem"),
            cert: router.join("cert.pem"),
            key: router.join("key.pem"),
        },
        passwords: router.join("passwords.txt"),
        identities: deployment.identities,
    };
    require(
        &[
            &security.tls.cert,
            &security.tls.key,
            &security.tls.ca,
            &security.passwords,
        ],
        "run `mobileuse secure init` again",
    )?;
    Ok(security)
}
