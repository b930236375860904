//! the Operator: owns each task from instruction to result: frames from the bridge, model calls, actions, reflection on demand, the journal that lets a restarted operator resume.
//!
//! Today the process joins the bus, declares its liveliness token and waits for shutdown;
//! its behaviour is added by the issue that owns this role (see ARCHITECTURE.md).

use mobileuse_protocol::Bus;
use mobileuse_runtime::shutdown::Shutdown;

/// Runs until `shutdown` fires.
pub async fn run(_config: (), bus: Bus, shutdown: Shutdown) -> anyhow::Result<()> {
    tracing::debug!(instance = %bus.sender().instance, "waiting for shutdown");
    shutdown.wait().await;
    Ok(())
}
