//! The three reflectors of hierarchical reflection, one binary with `--role`:
//!
//! - action: compares the before/after frames of one step (changed regions boxed by
//!   `mobileuse-perception`) with what the action meant to do; the operator asks only when its
//!   confidence is at or below theta (Reflection-on-Demand);
//! - trajectory: judges the last few steps when a loop, stall or error streak is detected;
//! - global: judges, when the operator says `terminate`, whether the task is really done.
//!
//! What lives where:
//! - this file: flags, the `[action-reflector]`/`[trajectory-reflector]`/`[global-reflector]`
//!   tables, [`run`] (serves `svc/{role}/{instance}`).
//! - [`reflect`]: one request to one reply: frames fetched from the bridge, the prompt, the
//!   model call, the typed outcome.
//! - [`verdict`]: reading a reply's `Verdict:`/`Error:`/`Advice:`/`Reason:` fields; an
//!   unreadable reply is `uncertain` (or, for the trajectory, on track) with the raw text kept.
//! - [`text`]: how steps, actions and reflections are written into prompts (shared with the
//!   progressor).
//!
//! Every instance is stateless: a request carries what it needs, frames are fetched by id, so
//! a killed instance loses nothing and the operator's worker pool retries elsewhere. Without a
//! model the service stays up and answers every request with `Unavailable` and how to
//! configure one.
//!
//! "No visible change" does not short-cut the model call: the model is always asked and told
//! the fact, so a step that changed nothing still has a reflection with a reason.

pub mod reflect;
pub mod text;
pub mod verdict;

use std::future::Future;
use std::sync::Arc;

use mobileuse_model::{ModelArgs, ModelClient, ModelConfig, HOW_TO_CONFIGURE};
use mobileuse_protocol::{
    ActionReflectionRequest, Bus, ErrorCode, GlobalReflectionRequest, ReflectionLevel, Role,
    ServiceError, TrajectoryReflectionRequest,
};
use mobileuse_runtime::shutdown::Shutdown;
use mobileuse_runtime::{Common, RoleArgs};
use serde::Deserialize;
use tracing::{info, warn};

/// Which reflector this process is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum ReflectorKind {
    Action,
    Trajectory,
    Global,
}

impl ReflectorKind {
    pub fn level(self) -> ReflectionLevel {
        match self {
            ReflectorKind::Action => ReflectionLevel::Action,
            ReflectorKind::Trajectory => ReflectionLevel::Trajectory,
            ReflectorKind::Global => ReflectionLevel::Global,
        }
    }

    /// The TOML table of this reflector, e.g. `action-reflector`.
    pub fn table(self) -> &'static str {
        self.level().role().as_str()
    }
}

/// Flags of `mobileuse-reflector` beyond the common ones.
#[derive(Debug, Clone, clap::Args)]
pub struct ReflectorArgs {
    /// Which reflector to run.
    #[arg(long, value_enum, env = "MOBILEUSE_REFLECTOR_ROLE")]
    pub role: ReflectorKind,
    #[command(flatten)]
    pub model: ModelArgs,
}

/// The `[action-reflector]` (or trajectory, global) table.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ReflectorFile {
    pub model: Option<ModelConfig>,
    pub frame_timeout_ms: Option<u64>,
}

/// A reflector's resolved settings.
#[derive(Debug, Clone)]
pub struct ReflectorConfig {
    pub kind: ReflectorKind,
    /// `None`: no model configured; every request is answered `Unavailable` with advice.
    pub model: Option<ModelConfig>,
    /// Deadline of fetching one frame from the bridge.
    pub frame_timeout_ms: u64,
}

/// `mobileuse-reflector`; `--print-config` masks the API key (`ModelConfig`'s Debug).
impl RoleArgs for ReflectorArgs {
    type Config = ReflectorConfig;
    const ABOUT: &'static str =
        "Runs one reflector (action, trajectory or global) on the MobileUse bus.";

    fn role(&self) -> Role {
        self.role.level().role()
    }

    fn resolve(&self, common: &Common) -> anyhow::Result<ReflectorConfig> {
        let file: ReflectorFile = common.file.section(self.table())?;
        Ok(ReflectorConfig {
            kind: self.role,
            model: self.model.resolve(file.model),
            frame_timeout_ms: file.frame_timeout_ms.unwrap_or(10_000),
        })
    }

    fn run(
        config: ReflectorConfig,
        bus: Bus,
        shutdown: Shutdown,
    ) -> impl Future<Output = anyhow::Result<()>> {
        run(config, bus, shutdown)
    }
}

/// The reply to every request while no model is configured.
pub fn unconfigured(table: &str) -> ServiceError {
    ServiceError::new(
        ErrorCode::Unavailable,
        HOW_TO_CONFIGURE.replace("ROLE", table),
    )
}

/// Serves `svc/{role}/{instance}` until `shutdown` fires.
pub async fn run(config: ReflectorConfig, bus: Bus, shutdown: Shutdown) -> anyhow::Result<()> {
    let table = config.kind.table();
    let model = match &config.model {
        Some(m) => Some(Arc::new(ModelClient::new(m.clone())?)),
        None => {
            warn!("{}", HOW_TO_CONFIGURE.replace("ROLE", table));
            None
        }
    };
    let reflector = Arc::new(reflect::Reflector {
        bus: bus.clone(),
        model,
        frame_timeout: std::time::Duration::from_millis(config.frame_timeout_ms),
        table,
    });
    let key = bus
        .keys()
        .service(config.kind.level().role(), &bus.sender().instance);
    let service = match config.kind {
        ReflectorKind::Action => {
            bus.serve(
                &key,
                move |request: mobileuse_protocol::Envelope<ActionReflectionRequest>| {
                    let reflector = reflector.clone();
                    async move { reflector.action(request.body).await }
                },
            )
            .await?
        }
        ReflectorKind::Trajectory => {
            bus.serve(
                &key,
                move |request: mobileuse_protocol::Envelope<TrajectoryReflectionRequest>| {
                    let reflector = reflector.clone();
                    async move { reflector.trajectory(request.body).await }
                },
            )
            .await?
        }
        ReflectorKind::Global => {
            bus.serve(
                &key,
                move |request: mobileuse_protocol::Envelope<GlobalReflectionRequest>| {
                    let reflector = reflector.clone();
                    async move { reflector.global(request.body).await }
                },
            )
            .await?
        }
    };
    info!(%key, model = config.model.as_ref().map(|m| m.model.as_str()), "reflector serving");
    shutdown.wait().await;
    drop(service);
    Ok(())
}
