//! What every MobileUse process shares, so each `main.rs` is a line:
//!
//! - [`CommonArgs`]: the flags every process takes (bus flags, `--instance`, `--config`,
//!   `--log-json`, `--print-config`) and the TOML file behind them ([`config`]).
//! - [`BusArgs`]: the bus flags and the `[bus]` table, resolved into the protocol's
//!   `BusConfig` ([`bus_args`]); [`secure`]: the secure profile's files on disk.
//! - [`telemetry::init`]: the one tracing setup.
//! - [`shutdown::Shutdown`]: SIGTERM/Ctrl-C read on a thread of its own; a second signal
//!   exits at once, and a role process exits within [`EXIT_GRACE`] of the first.
//! - [`dirs`]: the default data and state directories; [`memory`]: freed frame-sized
//!   buffers kept for reuse ([`memory::keep_freed_buffers`], first thing in every `main`).
//! - [`process`]: signals for child processes (used by `mobileuse up` and the tests).
//! - [`start`]: the shared start of a role process: trace, resolve, open the bus, declare
//!   liveliness, then hand over to the role's `run`; [`role_main`] is a role's whole `main`.

pub mod bus_args;
pub mod config;
pub mod dirs;
pub mod memory;
pub mod process;
pub mod role_main;
pub mod secure;
pub mod shutdown;
pub mod telemetry;

use std::future::Future;

use anyhow::Context;
use mobileuse_protocol::{Bus, Role};
use tracing::info;

pub use bus_args::{BusArgs, BusFile};
pub use config::{default_instance, print_common, Common, CommonArgs, ConfigFile};
pub use role_main::{role_main, RoleArgs};

/// How long after SIGTERM a role process may take to stop: work still running then (a
/// blocking task the runtime would wait for) is abandoned. Under the 2 s every binary
/// promises (ARCHITECTURE.md, "Invariants").
pub const EXIT_GRACE: std::time::Duration = std::time::Duration::from_millis(1500);

/// The shared start of every role process: tracing, configuration, the bus (retried until the
/// router answers, abandoned on shutdown), the liveliness token; then `run` until it returns.
/// The process exits within [`EXIT_GRACE`] of SIGTERM, whatever `run` still has in hand.
/// `resolve_role` turns the common settings into the role's own config; `print` renders that
/// config for `--print-config` (secrets masked).
pub async fn start<C, R, P, F, Fut>(
    role: Role,
    args: &CommonArgs,
    resolve_role: R,
    print: P,
    run: F,
) -> anyhow::Result<()>
where
    R: FnOnce(&Common) -> anyhow::Result<C>,
    P: FnOnce(&Common, &C) -> String,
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
    let alive = bus
        .declare_alive()
        .await
        .context("cannot declare liveliness token")?;
    info!(%role, instance = %common.instance, "alive");
    let result = run(config, bus.clone(), shutdown).await;
    drop(alive);
    bus.close().await;
    info!(%role, instance = %common.instance, "stopped");
    result
}
