//! `mobileuse act --device SERIAL '<action JSON>'`: one action by hand, the outcome printed.

use std::time::Duration;

use anyhow::Context;
use mobileuse_protocol::{
    Action, ActionId, ActionOutcome, Bus, Device, DeviceSerial, SettleOptions,
};

#[derive(Debug, clap::Args)]
pub struct ActArgs {
    /// The device's serial, as `adb devices` or `mobileuse devices` print it.
    #[arg(long)]
    pub device: String,
    /// The action, e.g. '{"action":"click","coordinate":{"x":540,"y":1200}}' or
    /// '{"action":"open","text":"Clock"}'. Coordinates are device pixels.
    pub action: String,
    /// Action id [default: a fresh, unguessable one]. The bridge executes an id once: the same
    /// id again from this sender (the same `--instance`) gets the first outcome, and from any
    /// other sender it is refused.
    #[arg(long)]
    pub action_id: Option<String>,
    /// Longest wait for the screen to settle after the action.
    #[arg(long, default_value_t = 3000)]
    pub settle_max_ms: u32,
    /// Pause between the captures compared while settling.
    #[arg(long, default_value_t = 150)]
    pub settle_interval_ms: u32,
    /// Deadline for the bridge's answer.
    #[arg(long, default_value_t = 60_000)]
    pub timeout_ms: u64,
}

pub async fn run(bus: &Bus, args: ActArgs) -> anyhow::Result<ActionOutcome> {
    let action: Action = serde_json::from_str(&args.action).with_context(|| {
        format!(
            "{:?} is not an action; write JSON such as {{\"action\":\"click\",\"coordinate\":{{\"x\":100,\"y\":200}}}}",
            args.action
        )
    })?;
    let device = DeviceSerial::new(args.device.clone())
        .with_context(|| format!("--device {:?}", args.device))?;
    let action_id = match &args.action_id {
        Some(id) => ActionId::new(id.clone()).with_context(|| format!("--action-id {id:?}"))?,
        None => ActionId::random(),
    };
    let settle = SettleOptions {
        max_ms: args.settle_max_ms,
        interval_ms: args.settle_interval_ms,
    };
    let outcome = Device::new(bus, device.clone())
        .with_timeout(Duration::from_millis(args.timeout_ms))
        .act(action_id, action, settle)
        .await
        .with_context(|| {
            format!("no outcome from the bridge serving {device}; see `mobileuse devices`")
        })?;
    println!("{}", serde_json::to_string_pretty(&outcome)?);
    Ok(outcome)
}
