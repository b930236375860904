//! `mobileuse run "instruction"`: submit a task to an operator and stream its steps, their
//! reflections and progress until it ends. Exit code 0 on success, 1 on any other end.
//!
//! This file picks the phone (and with `--sim` starts a local stack and a simulated phone
//! first, stopped after); [`follow`] submits the task and follows it, trusting only the
//! operator that runs it; [`print`] is how a task shows in a terminal.

mod follow;
mod print;

use std::process::{ExitCode, Stdio};
use std::time::Duration;

use anyhow::{bail, Context};
use mobileuse_protocol::{Bus, DeviceSerial, Role, TaskOptions};
use mobileuse_runtime::shutdown::Shutdown;
use mobileuse_runtime::Common;
use tokio::process::Command;

use crate::up::{self, Stack, UpArgs};

#[derive(Debug, clap::Args)]
pub struct RunArgs {
    /// What to do, e.g. "Create a note called Groceries with milk and eggs".
    pub instruction: String,
    /// The phone's serial [default: the only phone the bridges serve].
    #[arg(long)]
    pub device: Option<String>,
    /// Step budget.
    #[arg(long, default_value_t = TaskOptions::default().max_steps)]
    pub max_steps: u32,
    /// Reflection-on-Demand threshold: reflect when confidence <= theta (0 reflects always).
    #[arg(long, default_value_t = TaskOptions::default().theta, allow_hyphen_values = true,
          value_parser = finite_theta)]
    pub theta: f64,
    #[arg(long, default_value_t = true, action = clap::ArgAction::Set)]
    pub action_reflector: bool,
    #[arg(long, default_value_t = true, action = clap::ArgAction::Set)]
    pub trajectory_reflector: bool,
    #[arg(long, default_value_t = true, action = clap::ArgAction::Set)]
    pub global_reflector: bool,
    #[arg(long, default_value_t = true, action = clap::ArgAction::Set)]
    pub progressor: bool,
    #[arg(long, default_value_t = true, action = clap::ArgAction::Set)]
    pub knowledge: bool,
    /// Give up waiting for the task after this long.
    #[arg(long, default_value_t = 1800)]
    pub timeout_s: u64,
    /// Print each record as one JSON object per line.
    #[arg(long)]
    pub json: bool,
    /// Start a local stack and a simulated phone first (for trying it without a phone).
    #[arg(long)]
    pub sim: bool,
}

/// `--theta` is a log-probability: a finite number (NaN or infinity would switch reflection
/// on or off for every step without saying so).
fn finite_theta(text: &str) -> Result<f64, String> {
    match text.trim().parse::<f64>() {
        Ok(theta) if theta.is_finite() => Ok(theta),
        _ => Err(format!(
            "{text:?} is not a number; give a log-probability such as -0.001 (0 reflects on \
             every action)"
        )),
    }
}

impl RunArgs {
    fn options(&self) -> TaskOptions {
        TaskOptions {
            max_steps: self.max_steps,
            action_reflector: self.action_reflector,
            trajectory_reflector: self.trajectory_reflector,
            global_reflector: self.global_reflector,
            progressor: self.progressor,
            knowledge: self.knowledge,
            theta: self.theta,
        }
    }
}

pub async fn run(
    common: &Common,
    args: RunArgs,
    wait: Duration,
    shutdown: Shutdown,
) -> anyhow::Result<ExitCode> {
    if !args.sim {
        let Some(bus) = crate::open(common, wait, &shutdown).await? else {
            return Ok(crate::interrupted());
        };
        let device = pick_device(&bus, args.device.as_deref()).await?;
        return follow::submit_and_follow(&bus, &args, device, &shutdown).await;
    }

    // --sim: a simulated phone, then the stack with a bridge that connects to it.
    let port = free_port()?;
    let serial = format!("127.0.0.1:{port}");
    let mut phone = Command::new(up::sibling_dir()?.join("simphone"))
        .args(["--listen", &serial])
        .stdin(Stdio::null())
        .kill_on_drop(true)
        .spawn()
        .context("cannot start simphone; build the workspace first (`cargo build --workspace`)")?;
    let _ = Command::new("adb").arg("start-server").status().await;
    let up_args = UpArgs {
        router_listen: Some(format!("tcp/127.0.0.1:{}", free_port()?)),
        bin_dir: None,
        grace_s: 5,
        exposure: up::Exposure::default(),
        join_timeout_s: 60,
    };
    let mut stack =
        Stack::start(common, &up_args, &["--adb-connect".into(), serial.clone()]).await?;
    let mut client = common.bus.clone();
    client.mode = mobileuse_protocol::Mode::Client;
    client.connect = vec![stack.connect.clone()];
    let bus = Bus::open(&client, Role::Cli, common.instance.clone()).await?;
    let result = match pick_device(&bus, args.device.as_deref().or(Some(&serial))).await {
        Ok(device) => follow::submit_and_follow(&bus, &args, device, &shutdown).await,
        Err(e) => Err(e),
    };
    stack.stop(Duration::from_secs(5)).await;
    let _ = phone.kill().await;
    result
}

fn free_port() -> anyhow::Result<u16> {
    Ok(std::net::TcpListener::bind("127.0.0.1:0")?
        .local_addr()?
        .port())
}

async fn pick_device(bus: &Bus, wanted: Option<&str>) -> anyhow::Result<DeviceSerial> {
    // A bridge may still be connecting its phones: ask for a few seconds.
    let deadline = tokio::time::Instant::now() + Duration::from_secs(15);
    loop {
        let devices = crate::devices::list(bus, Duration::from_millis(1500)).await?;
        match wanted {
            Some(serial) if devices.iter().any(|d| d.serial.as_str() == serial) => {
                return Ok(DeviceSerial::new(serial)?);
            }
            None if devices.len() == 1 => return Ok(devices[0].serial.clone()),
            None if devices.len() > 1 => {
                let names: Vec<&str> = devices.iter().map(|d| d.serial.as_str()).collect();
                bail!(
                    "several phones are served ({}); choose one with --device",
                    names.join(", ")
                );
            }
            _ => {}
        }
        if tokio::time::Instant::now() >= deadline {
            match wanted {
                Some(serial) => bail!(
                    "no bridge serves {serial}; `mobileuse devices` lists what is served, and \
                     `adb devices` what adb sees"
                ),
                None => bail!(
                    "no phone is served: start a device bridge (`mobileuse up` starts one) and \
                     check that `adb devices` lists the phone"
                ),
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::finite_theta;

    #[test]
    fn theta_is_a_finite_number() {
        assert_eq!(finite_theta("-0.001"), Ok(-0.001));
        assert_eq!(finite_theta("0"), Ok(0.0));
        for bad in ["NaN", "nan", "inf", "-inf", "x", ""] {
            let err = finite_theta(bad).unwrap_err();
            assert!(err.contains("not a number"), "{bad}: {err}");
        }
    }
}
