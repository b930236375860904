//! The three reflectors of hierarchical reflection, one binary with `--role`:
//!
//! - action: compares the before/after frames of one step with what the action meant to do;
//!   asked only when the operator's confidence is at or below theta (Reflection-on-Demand);
//! - trajectory: judges the last few steps when a loop, stall or error streak is detected;
//! - global: judges, when the operator says `terminate`, whether the task is really done.
//!
//! All are stateless services behind a worker pool. Today the process joins the bus under
//! its role, declares its liveliness token and waits for shutdown; the reflection issue adds
//! the behaviour.

use mobileuse_protocol::{Bus, ReflectionLevel};
use mobileuse_runtime::shutdown::Shutdown;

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
}

#[derive(Debug, Clone)]
pub struct ReflectorConfig {
    pub kind: ReflectorKind,
}

/// Runs until `shutdown` fires.
pub async fn run(config: ReflectorConfig, bus: Bus, shutdown: Shutdown) -> anyhow::Result<()> {
    tracing::debug!(kind = ?config.kind, instance = %bus.sender().instance, "waiting for shutdown");
    shutdown.wait().await;
    Ok(())
}
