//! `mobileuse secure`: everything a deployment needs to run the secure profile.
//!
//! `init DIR` makes a certificate authority, one certificate, key, password and Zenoh client
//! config per identity, and the router's certificate, password dictionary and config with its
//! access-control list (the layout is in [`mobileuse_runtime::secure`]). `add` issues another
//! identity (a second device bridge on a Pi, say), `rotate` gives one identity a new key and
//! certificate, `acl` prints who may do what. Keys and passwords are written 0600 and never
//! printed.

use std::fs::{self, OpenOptions};
use std::io::Write;
use std::os::unix::fs::{DirBuilderExt, OpenOptionsExt};
use std::path::{Path, PathBuf};

use anyhow::{bail, Context};
use mobileuse_protocol::acl::{self, IdentityEntry, IdentityKind};
use mobileuse_protocol::secure::{self, tls_endpoint, Setting, DEFAULT_PORT};
use mobileuse_protocol::{InstanceId, Keys};
use mobileuse_runtime::secure::{
    identity_dir, router_dir, router_security, Deployment, IdentityFile,
};
use rcgen::{
    BasicConstraints, CertificateParams, DnType, ExtendedKeyUsagePurpose, IsCa, Issuer, KeyPair,
    KeyUsagePurpose,
};
use time::{Duration, OffsetDateTime};

#[derive(Debug, clap::Args)]
pub struct SecureArgs {
    #[command(subcommand)]
    pub command: SecureCommand,
}

#[derive(Debug, clap::Subcommand)]
pub enum SecureCommand {
    /// Write a CA, one identity per role (and admin, monitor), and the router's config with
    /// its access-control list into DIR.
    Init {
        dir: PathBuf,
        /// A host name or address the router is reached at (repeat; the first is what
        /// clients dial) [default: 127.0.0.1 and localhost].
        #[arg(long = "router-host")]
        router_hosts: Vec<String>,
        /// The router's TLS port.
        #[arg(long, default_value_t = DEFAULT_PORT)]
        port: u16,
        /// How long certificates stay valid.
        #[arg(long, default_value_t = 365)]
        days: u32,
        /// Root of every key, as `--bus-root`.
        #[arg(long, default_value = mobileuse_protocol::keys::DEFAULT_ROOT)]
        bus_root: String,
    },
    /// Issue one more identity (e.g. `--kind device-bridge pi-kitchen`); restart the router
    /// afterwards so its access-control list knows it.
    Add {
        dir: PathBuf,
        name: String,
        #[arg(long)]
        kind: IdentityKind,
        #[arg(long, default_value_t = 365)]
        days: u32,
    },
    /// Give one identity a new key and certificate (same name, same rights). The router
    /// needs no restart.
    Rotate {
        dir: PathBuf,
        name: String,
        #[arg(long, default_value_t = 365)]
        days: u32,
    },
    /// Print who may do what on the bus (the table the router's ACL is written from).
    Acl {
        #[arg(long, default_value = mobileuse_protocol::keys::DEFAULT_ROOT)]
        bus_root: String,
    },
}

pub fn run(args: SecureArgs) -> anyhow::Result<()> {
    match args.command {
        SecureCommand::Init {
            dir,
            router_hosts,
            port,
            days,
            bus_root,
        } => {
            let hosts = if router_hosts.is_empty() {
                vec!["127.0.0.1".to_owned(), "localhost".to_owned()]
            } else {
                router_hosts
            };
            init(&dir, &hosts, port, days, &bus_root)?;
            println!("wrote the secure profile to {}", dir.display());
            println!("  router:     mobileuse router --secure {}", dir.display());
            println!("  whole stack: mobileuse up --secure {}", dir.display());
            println!(
                "  a command:  mobileuse --identity {} devices",
                identity_dir(&dir, "admin").dir.display()
            );
            Ok(())
        }
        SecureCommand::Add {
            dir,
            name,
            kind,
            days,
        } => {
            add(&dir, &name, kind, days)?;
            println!(
                "issued identity {name} ({kind}) in {}; restart the router so it is allowed in",
                identity_dir(&dir, &name).dir.display()
            );
            Ok(())
        }
        SecureCommand::Rotate { dir, name, days } => {
            let not_after = OffsetDateTime::now_utc() + Duration::days(i64::from(days.max(1)));
            rotate(&dir, &name, not_after)?;
            println!(
                "new key and certificate for {name} in {}, valid until {not_after}",
                identity_dir(&dir, &name).dir.display()
            );
            Ok(())
        }
        SecureCommand::Acl { bus_root } => {
            let keys = Keys::new(&bus_root)?;
            print!("{}", acl::table(&keys));
            Ok(())
        }
    }
}

/// Writes a whole deployment into `dir` (which must not hold one yet).
pub fn init(
    dir: &Path,
    router_hosts: &[String],
    port: u16,
    days: u32,
    bus_root: &str,
) -> anyhow::Result<()> {
    Keys::new(bus_root)?;
    if Deployment::path(dir).exists() {
        bail!(
            "{} already holds a deployment; use `mobileuse secure add` or `rotate`, or choose \
             another directory",
            dir.display()
        );
    }
    if router_hosts.is_empty() {
        bail!("give at least one --router-host");
    }
    make_dir(dir)?;
    make_dir(&dir.join("ca"))?;
    let ca = new_ca(bus_root)?;
    write_file(&dir.join("ca/ca.pem"), ca.cert_pem.as_bytes(), 0o644)?;
    write_file(&dir.join("ca/ca.key"), ca.key_pem.as_bytes(), 0o600)?;
    let deployment = Deployment {
        bus_root: bus_root.to_owned(),
        router_hosts: router_hosts.to_vec(),
        port,
        identities: IdentityKind::ALL
            .into_iter()
            .map(|kind| IdentityEntry {
                name: kind.as_str().to_owned(),
                kind,
            })
            .collect(),
    };
    let not_after = OffsetDateTime::now_utc() + Duration::days(i64::from(days.max(1)));
    for entry in &deployment.identities {
        issue_identity(dir, &deployment, entry, &new_password(), not_after)?;
    }
    write_router(dir, &deployment, not_after)?;
    Ok(())
}

/// Issues one more identity and rewrites the router's files to admit it.
pub fn add(dir: &Path, name: &str, kind: IdentityKind, days: u32) -> anyhow::Result<()> {
    InstanceId::new(name).with_context(|| format!("identity name {name:?}"))?;
    let mut deployment = Deployment::load(dir)?;
    if deployment.identity(name).is_some() {
        bail!("identity {name} exists already; `mobileuse secure rotate` renews it");
    }
    let entry = IdentityEntry {
        name: name.to_owned(),
        kind,
    };
    deployment.identities.push(entry.clone());
    let not_after = OffsetDateTime::now_utc() + Duration::days(i64::from(days.max(1)));
    issue_identity(dir, &deployment, &entry, &new_password(), not_after)?;
    write_router(dir, &deployment, not_after)?;
    Ok(())
}

/// A new key and certificate for `name`, valid until `not_after` (same name, kind and password).
pub fn rotate(dir: &Path, name: &str, not_after: OffsetDateTime) -> anyhow::Result<()> {
    let deployment = Deployment::load(dir)?;
    let Some(entry) = deployment.identity(name).cloned() else {
        bail!(
            "no identity {name} in {}; known: {}",
            dir.display(),
            deployment
                .identities
                .iter()
                .map(|i| i.name.as_str())
                .collect::<Vec<_>>()
                .join(", ")
        );
    };
    let password = identity_dir(dir, name).load()?.password;
    issue_identity(dir, &deployment, &entry, &password, not_after)
}

struct Ca {
    cert_pem: String,
    key_pem: String,
}

fn new_ca(bus_root: &str) -> anyhow::Result<Ca> {
    let mut params = CertificateParams::new(Vec::<String>::new())?;
    params.is_ca = IsCa::Ca(BasicConstraints::Unconstrained);
    params
        .distinguished_name
        .push(DnType::CommonName, format!("MobileUse CA ({bus_root})"));
    params.key_usages = vec![KeyUsagePurpose::KeyCertSign, KeyUsagePurpose::CrlSign];
    let now = OffsetDateTime::now_utc();
    params.not_before = now - Duration::hours(1);
    params.not_after = now + Duration::days(3650);
    let key = KeyPair::generate()?;
    let cert = params.self_signed(&key)?;
    Ok(Ca {
        cert_pem: cert.pem(),
        key_pem: key.serialize_pem(),
    })
}

fn load_ca(dir: &Path) -> anyhow::Result<(String, Issuer<'static, KeyPair>)> {
    let read = |name: &str| {
        fs::read_to_string(dir.join("ca").join(name))
            .with_context(|| format!("cannot read the CA's {name} in {}/ca", dir.display()))
    };
    let cert_pem = read("ca.pem")?;
    let key = KeyPair::from_pem(&read("ca.key")?)?;
    let issuer = Issuer::from_ca_cert_pem(&cert_pem, key)?;
    Ok((cert_pem, issuer))
}

/// A certificate for `common_name` signed by the deployment's CA: (certificate, key) in PEM.
fn leaf(
    dir: &Path,
    common_name: &str,
    alt_names: &[String],
    server: bool,
    not_after: OffsetDateTime,
) -> anyhow::Result<(String, String)> {
    let (_, issuer) = load_ca(dir)?;
    let mut params = CertificateParams::new(alt_names.to_vec())?;
    params
        .distinguished_name
        .push(DnType::CommonName, common_name);
    params.use_authority_key_identifier_extension = true;
    params.key_usages = vec![KeyUsagePurpose::DigitalSignature];
    params.extended_key_usages = vec![ExtendedKeyUsagePurpose::ClientAuth];
    if server {
        params
            .extended_key_usages
            .push(ExtendedKeyUsagePurpose::ServerAuth);
    }
    let now = OffsetDateTime::now_utc();
    params.not_before = (now - Duration::hours(1)).min(not_after - Duration::hours(2));
    params.not_after = not_after;
    let key = KeyPair::generate()?;
    let cert = params.signed_by(&key, &issuer)?;
    Ok((cert.pem(), key.serialize_pem()))
}

fn issue_identity(
    dir: &Path,
    deployment: &Deployment,
    entry: &IdentityEntry,
    password: &str,
    not_after: OffsetDateTime,
) -> anyhow::Result<()> {
    let idir = identity_dir(dir, &entry.name);
    make_dir(&dir.join("identities"))?;
    make_dir(&idir.dir)?;
    let (cert, key) = leaf(dir, &entry.name, &[], false, not_after)?;
    let (ca_pem, _) = load_ca(dir)?;
    write_file(&idir.cert(), cert.as_bytes(), 0o644)?;
    write_file(&idir.key(), key.as_bytes(), 0o600)?;
    write_file(&idir.ca(), ca_pem.as_bytes(), 0o644)?;
    let identity = IdentityFile {
        name: entry.name.clone(),
        kind: entry.kind,
        bus_root: deployment.bus_root.clone(),
        connect: deployment.connect_endpoints(),
        password: password.to_owned(),
        not_after_s: u64::try_from(not_after.unix_timestamp()).unwrap_or(0),
    };
    write_file(&idir.file(), toml::to_string(&identity)?.as_bytes(), 0o600)?;
    // The same settings as one Zenoh config, for tools other than ours (e.g. Python).
    let mut settings = vec![
        ("mode", serde_json::json!("client")),
        ("connect/endpoints", serde_json::json!(identity.connect)),
    ];
    settings.extend(secure::identity_settings(&idir.client_identity(&identity))?);
    write_json5(&idir.zenoh_config(), &settings)?;
    Ok(())
}

fn write_router(
    dir: &Path,
    deployment: &Deployment,
    not_after: OffsetDateTime,
) -> anyhow::Result<()> {
    let rdir = router_dir(dir);
    make_dir(&rdir)?;
    write_file(
        &Deployment::path(dir),
        toml::to_string(deployment)?.as_bytes(),
        0o644,
    )?;
    if !rdir.join("cert.pem").exists() {
        let (cert, key) = leaf(dir, "router", &deployment.router_hosts, true, not_after)?;
        write_file(&rdir.join("cert.pem"), cert.as_bytes(), 0o644)?;
        write_file(&rdir.join("key.pem"), key.as_bytes(), 0o600)?;
        let (ca_pem, _) = load_ca(dir)?;
        write_file(&rdir.join("ca.pem"), ca_pem.as_bytes(), 0o644)?;
    }
    let mut passwords = String::new();
    for entry in &deployment.identities {
        let identity = identity_dir(dir, &entry.name).load()?;
        passwords.push_str(&format!("{}:{}\n", identity.name, identity.password));
    }
    write_file(&rdir.join("passwords.txt"), passwords.as_bytes(), 0o600)?;
    let mut settings = vec![("mode", serde_json::json!("router"))];
    settings.extend(secure::router_settings(&router_security(dir)?, &[])?);
    write_json5(&rdir.join("zenoh.json5"), &settings)?;
    Ok(())
}

fn new_password() -> String {
    format!(
        "{}{}",
        uuid::Uuid::new_v4().simple(),
        uuid::Uuid::new_v4().simple()
    )
}

fn write_json5(path: &Path, settings: &[Setting]) -> anyhow::Result<()> {
    let doc = serde_json::to_string_pretty(&secure::settings_document(settings))?;
    write_file(
        path,
        format!("// Written by `mobileuse secure`.\n{doc}\n").as_bytes(),
        0o600,
    )
}

fn make_dir(path: &Path) -> anyhow::Result<()> {
    fs::DirBuilder::new()
        .recursive(true)
        .mode(0o700)
        .create(path)
        .with_context(|| format!("cannot create {}", path.display()))
}

/// Writes `bytes` to `path` with `mode`, replacing the file (never widening a key's mode).
fn write_file(path: &Path, bytes: &[u8], mode: u32) -> anyhow::Result<()> {
    let tmp = path.with_extension("tmp");
    let _ = fs::remove_file(&tmp);
    let mut file = OpenOptions::new()
        .write(true)
        .create_new(true)
        .mode(mode)
        .open(&tmp)
        .with_context(|| format!("cannot write {}", tmp.display()))?;
    file.write_all(bytes)?;
    file.sync_all()?;
    fs::rename(&tmp, path).with_context(|| format!("cannot write {}", path.display()))?;
    Ok(())
}

/// Whether an endpoint listens only on this machine.
pub fn is_loopback(endpoint: &str) -> bool {
    let Some((_, address)) = endpoint.split_once('/') else {
        return false;
    };
    let address = address.split(['#', '?']).next().unwrap_or(address);
    let host = match address.rsplit_once(':') {
        Some((host, _)) => host.trim_start_matches('[').trim_end_matches(']'),
        None => address,
    };
    host == "localhost"
        || host
            .parse::<std::net::IpAddr>()
            .is_ok_and(|ip| ip.is_loopback())
}

/// The endpoint clients of a router listening on `listen` dial (`0.0.0.0` becomes loopback).
pub fn local_endpoint(listen: &str) -> String {
    listen.replace("0.0.0.0", "127.0.0.1")
}

/// The secure endpoint of a deployment on this machine's loopback, e.g. for `mobileuse up`.
pub fn loopback_tls(port: u16) -> String {
    tls_endpoint("127.0.0.1", port)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn loopback_endpoints() {
        for yes in [
            "tcp/127.0.0.1:7447",
            "tls/localhost:7447",
            "tcp/[::1]:7447",
            "tls/127.0.0.2:1#iface=lo",
        ] {
            assert!(is_loopback(yes), "{yes}");
        }
        for no in [
            "tcp/0.0.0.0:7447",
            "tls/192.168.1.2:7447",
            "tcp/[::]:7447",
            "tcp/router:7447",
        ] {
            assert!(!is_loopback(no), "{no}");
        }
    }

    #[test]
    fn init_writes_keys_private_and_refuses_to_overwrite() {
        let dir = std::env::temp_dir().join(format!("mu-secure-{}", uuid::Uuid::new_v4()));
        init(&dir, &["127.0.0.1".into()], 7447, 30, "mobileuse").unwrap();
        use std::os::unix::fs::PermissionsExt;
        let mode = |p: PathBuf| fs::metadata(p).unwrap().permissions().mode() & 0o777;
        assert_eq!(mode(dir.join("ca/ca.key")), 0o600);
        assert_eq!(mode(dir.join("router/passwords.txt")), 0o600);
        for kind in IdentityKind::ALL {
            let idir = identity_dir(&dir, kind.as_str());
            assert_eq!(mode(idir.key()), 0o600);
            assert_eq!(mode(idir.file()), 0o600);
            let identity = idir.load().unwrap();
            assert_eq!(identity.kind, kind);
            assert_eq!(identity.connect, vec!["tls/127.0.0.1:7447".to_owned()]);
            let passwords = fs::read_to_string(dir.join("router/passwords.txt")).unwrap();
            assert!(passwords.contains(&format!("{}:{}\n", identity.name, identity.password)));
        }
        assert!(init(&dir, &["127.0.0.1".into()], 7447, 30, "mobileuse").is_err());

        let before = fs::read_to_string(identity_dir(&dir, "operator").cert()).unwrap();
        rotate(
            &dir,
            "operator",
            OffsetDateTime::now_utc() + Duration::days(2),
        )
        .unwrap();
        let after = fs::read_to_string(identity_dir(&dir, "operator").cert()).unwrap();
        assert_ne!(before, after);
        assert!(rotate(&dir, "nobody", OffsetDateTime::now_utc()).is_err());

        add(&dir, "bridge-pi", IdentityKind::DeviceBridge, 30).unwrap();
        let deployment = Deployment::load(&dir).unwrap();
        assert!(deployment.identity("bridge-pi").is_some());
        let router = fs::read_to_string(dir.join("router/zenoh.json5")).unwrap();
        assert!(router.contains("bridge-pi"));
        fs::remove_dir_all(&dir).unwrap();
    }
}
