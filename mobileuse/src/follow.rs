//! `mobileuse follow TASK_ID`: watch a task someone else started (another terminal, the web
//! console, a script) as `mobileuse run` shows its own: its steps so far from its run record
//! (`--runs-dir`, as for `mobileuse runs`), then the live ones; exit 0 when it succeeds. The
//! operator running it is found by asking every operator (`svc/operator/*/status`), and only
//! its records are shown and its answer taken as the result.

use std::process::ExitCode;
use std::time::Duration;

use mobileuse_protocol::{Bus, TaskId};
use mobileuse_runtime::shutdown::Shutdown;

use crate::runs::RunsDir;

#[derive(Debug, clap::Args)]
pub struct FollowArgs {
    /// The task: its id, as `mobileuse run` printed it (the console and `mobileuse runs list`
    /// show it too).
    pub task_id: TaskId,
    /// Give up waiting for the task after this long.
    #[arg(long, default_value_t = 1800)]
    pub timeout_s: u64,
    /// Print each record as one JSON object per line.
    #[arg(long)]
    pub json: bool,
    #[command(flatten)]
    pub dir: RunsDir,
}

pub async fn run(bus: &Bus, args: FollowArgs, shutdown: &Shutdown) -> anyhow::Result<ExitCode> {
    let timeout = Duration::from_secs(args.timeout_s);
    let recorded = || {
        let record = args.dir.find(args.task_id.as_str()).ok()?;
        Some(record.items().cloned().collect())
    };
    crate::run::attach_and_follow(bus, &args.task_id, recorded, args.json, timeout, shutdown).await
}
