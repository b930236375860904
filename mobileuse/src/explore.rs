//! `mobileuse explore --device SERIAL --app NAME --steps N`: asks an explorer to explore one
//! app on one phone (no instruction) and prints what it learned.

use std::time::Duration;

use anyhow::Context;
use mobileuse_protocol::{
    Bus, DeviceSerial, ExploreReport, ExploreRequest, Role, TaskId, WorkerPool,
};

#[derive(Debug, clap::Args)]
pub struct ExploreArgs {
    /// The phone's serial, as `adb devices` or `mobileuse devices` print it.
    #[arg(long)]
    pub device: String,
    /// The app to explore, by its label ("Clock") or package name.
    #[arg(long)]
    pub app: String,
    /// Step budget (the paper explores 100 iterations per app).
    #[arg(long, default_value_t = 100)]
    pub steps: u32,
    /// Time budget.
    #[arg(long, default_value_t = 1800)]
    pub max_duration_s: u64,
    /// Print the report as JSON.
    #[arg(long)]
    pub json: bool,
}

pub async fn run(bus: &Bus, args: ExploreArgs) -> anyhow::Result<ExploreReport> {
    let device = DeviceSerial::new(args.device.clone())
        .with_context(|| format!("--device {:?}", args.device))?;
    let run_id = TaskId::new(format!("explore-{}", uuid_like()))?;
    let request = ExploreRequest {
        run_id,
        device,
        app: args.app.clone(),
        max_steps: args.steps,
        max_duration_ms: args.max_duration_s * 1000,
    };
    let pool = WorkerPool::new(bus, Role::Explorer).await?;
    if !pool.wait_for(1, Duration::from_secs(10)).await {
        anyhow::bail!(
            "no explorer is alive; start the stack (`mobileuse up`) or a `mobileuse-explorer` \
             with a model (--model-url, --model)"
        );
    }
    let timeout = Duration::from_secs(args.max_duration_s + 120);
    let served = pool
        .request::<ExploreRequest, ExploreReport>(request, timeout)
        .await
        .context("exploration failed")?;
    let report = served.reply.body;
    if args.json {
        println!("{}", serde_json::to_string(&report)?);
    } else {
        println!(
            "explored {} on {} in {} steps ({}); learned {} items:",
            args.app,
            args.device,
            report.steps,
            report.stopped_because,
            report.learned.len()
        );
        for item in &report.learned {
            println!("  {} [{}] {}", item.knowledge_id, item.app, item.text);
        }
    }
    Ok(report)
}

/// A run id unique enough for one host: time and process id.
fn uuid_like() -> String {
    let nanos = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_nanos())
        .unwrap_or(0);
    format!("{nanos:x}-{}", std::process::id())
}
