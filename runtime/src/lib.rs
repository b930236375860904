//! What every MobileUse process shares, so each `main.rs` is a few lines:
//!
//! - [`CommonArgs`]: the flags every process takes (bus flags, `--instance`, `--config`,
//!   `--log-json`, `--print-config`) and the TOML file behind them.
//! - [`telemetry::init`]: the one tracing setup.
//! - [`shutdown::Shutdown`]: SIGTERM/Ctrl-C read on a thread of its own; a second signal
//!   exits at once, and a role process exits within [`EXIT_GRACE`] of the first.
//! - [`process`]: signals for child processes (used by `mobileuse up` and the tests).
//! - [`start`]: the shared start of a role process: trace, resolve, open the bus, declare
//!   liveliness, then hand over to the role's `run`.

pub mod process;
pub mod shutdown;
pub mod telemetry;

use std::future::Future;
use std::path::{Path, PathBuf};

use anyhow::Context;
use mobileuse_protocol::{Bus, BusArgs, BusConfig, BusFile, InstanceId, Role};
use serde::de::DeserializeOwned;
use tracing::info;

/// Flags every process takes.
#[derive(Debug, Clone, clap::Args)]
pub struct CommonArgs {
    #[command(flatten)]
    pub bus: BusArgs,
    /// This instance's name on the bus [default: the role, host and process id].
    #[arg(long, env = "MOBILEUSE_INSTANCE")]
    pub instance: Option<String>,
    /// TOML configuration file (a `[bus]` table and one table per role).
    #[arg(long, env = "MOBILEUSE_CONFIG")]
    pub config: Option<PathBuf>,
    /// Log JSON lines instead of text.
    #[arg(long, env = "MOBILEUSE_LOG_JSON")]
    pub log_json: bool,
    /// Print the resolved configuration (secrets masked) and exit.
    #[arg(long)]
    pub print_config: bool,
}

/// The parsed TOML file: the bus table plus whatever the role reads from its own table.
#[derive(Debug, Clone, Default)]
pub struct ConfigFile {
    pub path: Option<PathBuf>,
    pub bus: Option<BusFile>,
    pub table: toml::Table,
}

impl ConfigFile {
    pub fn load(path: &Path) -> anyhow::Result<ConfigFile> {
        let text = std::fs::read_to_string(path)
            .with_context(|| format!("cannot read config file {}", path.display()))?;
        let mut table: toml::Table = text
            .parse()
            .with_context(|| format!("{} is not valid TOML", path.display()))?;
        let bus = match table.remove("bus") {
            Some(value) => Some(
                value
                    .try_into::<BusFile>()
                    .with_context(|| format!("[bus] table of {}", path.display()))?,
            ),
            None => None,
        };
        Ok(ConfigFile {
            path: Some(path.to_owned()),
            bus,
            table,
        })
    }

    /// The role's own table (e.g. `[operator]`), or the type's defaults when absent.
    pub fn section<T: DeserializeOwned + Default>(&self, name: &str) -> anyhow::Result<T> {
        match self.table.get(name) {
            Some(value) => value.clone().try_into().with_context(|| {
                format!(
                    "[{name}] table of {}",
                    self.path
                        .as_deref()
                        .unwrap_or(Path::new("config"))
                        .display()
                )
            }),
            None => Ok(T::default()),
        }
    }
}

/// What [`CommonArgs`] resolve to.
#[derive(Debug, Clone)]
pub struct Common {
    pub role: Role,
    pub instance: InstanceId,
    pub bus: BusConfig,
    pub file: ConfigFile,
    pub print_config: bool,
}

impl CommonArgs {
    pub fn resolve(&self, role: Role) -> anyhow::Result<Common> {
        let file = match &self.config {
            Some(path) => ConfigFile::load(path)?,
            None => ConfigFile::default(),
        };
        let bus = self.bus.resolve(file.bus.as_ref());
        let instance = match &self.instance {
            Some(name) => {
                InstanceId::new(name.clone()).with_context(|| format!("--instance {name:?}"))?
            }
            None => default_instance(role),
        };
        Ok(Common {
            role,
            instance,
            bus,
            file,
            print_config: self.print_config,
        })
    }
}

/// `{role}-{host}-{pid}`, with the host reduced to the id alphabet.
pub fn default_instance(role: Role) -> InstanceId {
    let host = std::fs::read_to_string("/etc/hostname")
        .unwrap_or_default()
        .trim()
        .chars()
        .map(|c| if c.is_ascii_alphanumeric() { c } else { '-' })
        .take(32)
        .collect::<String>();
    let host = if host.is_empty() { "host".into() } else { host };
    InstanceId::new(format!("{}-{host}-{}", role.as_str(), std::process::id()))
        .unwrap_or_else(|_| InstanceId::random())
}

/// How long after SIGTERM a role process may take to stop: work still running then (a
/// blocking task the runtime would wait for) is abandoned. Under the 2 s every binary
/// promises (ARCHITECTURE.md, "Invariants").
pub const EXIT_GRACE: std::time::Duration = std::time::Duration::from_millis(1500);

/// The shared start of every role process: tracing, configuration, the bus (retried until the
/// router answers, abandoned on shutdown), the liveliness token; then `run` until it returns.
/// The process exits within [`EXIT_GRACE`] of SIGTERM, whatever `run` still has in hand.
/// `resolve_role` turns the common settings into the role's own config; `print` renders that
/// config for `--print-config` (secrets masked).
pub async fn start<C, R, F, Fut>(
    role: Role,
    args: &CommonArgs,
    resolve_role: R,
    print: fn(&Common, &C) -> String,
    run: F,
) -> anyhow::Result<()>
where
    R: FnOnce(&Common) -> anyhow::Result<C>,
    F: FnOnce(C, Bus, shutdown::Shutdown) -> Fut,
    Fut: Future<Output = anyhow::Result<()>>,
{
    telemetry::init(args.log_json);
    let common = args.resolve(role)?;
    let config = resolve_role(&common)?;
    if common.print_config {
        println!("{}", print(&common, &config));
        return Ok(());
    }
    let shutdown = shutdown::Shutdown::new();
    shutdown.exit_within(EXIT_GRACE);
    let bus = tokio::select! {
        bus = Bus::open(&common.bus, role, common.instance.clone()) => bus?,
        () = shutdown.wait() => {
            info!(%role, "stopped before the bus was up");
            return Ok(());
        }
    };
    let _alive = bus
        .declare_alive()
        .await
        .context("cannot declare liveliness token")?;
    info!(%role, instance = %common.instance, "alive");
    let result = run(config, bus.clone(), shutdown).await;
    drop(_alive);
    let _ = tokio::time::timeout(std::time::Duration::from_secs(1), bus.session().close()).await;
    info!(%role, instance = %common.instance, "stopped");
    result
}

/// `--print-config` for roles whose only settings are the common ones.
pub fn print_common(common: &Common, _: &()) -> String {
    format!(
        "role = {:?}\ninstance = {:?}\n\n[bus]\n{}",
        common.role.as_str(),
        common.instance.as_str(),
        toml::to_string(&common.bus).unwrap_or_default()
    )
}
