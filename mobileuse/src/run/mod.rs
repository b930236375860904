//! `mobileuse run "instruction"`: submit a task to an operator and stream its steps, their
//! reflections and progress until it ends. Exit code 0 on success, 1 on any other end.
//!
//! This file picks the phone (and with `--sim` starts a local stack and a simulated phone
//! first, stopped after); [`follow`] submits the task and follows it, trusting only the
//! operator that runs it; [`print`] is how a task shows in a terminal.

mod follow;
mod print;

use std::process::ExitCode;
use std::time::Duration;

use anyhow::bail;
use mobileuse_protocol::{Bus, DeviceSerial, TaskOptions};
use mobileuse_runtime::shutdown::Shutdown;
use mobileuse_runtime::Common;

use crate::sim::{SimPorts, SimStack};

pub(crate) use follow::{
    attach, attach_and_follow, cancel, cancel_anywhere, follow, submit, submit_and_follow,
    Followed, Once, Submitted, Watcher, NO_OPERATOR_ANSWERED,
};
pub(crate) use print::{describe, reflection_text};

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
    #[command(flatten)]
    pub ports: SimPorts,
}

/// `--theta` is a log-probability: a finite number (NaN or infinity would switch reflection
/// on or off for every step without saying so).
pub(crate) fn finite_theta(text: &str) -> Result<f64, String> {
    match text.trim().parse::<f64>() {
        Ok(theta) if theta.is_finite() => Ok(theta),
        _ => Err(format!(
            "{text:?} is not a number; give a log-probability such as -0.001 (0 reflects on \
             every action)"
        )),
    }
}

impl RunArgs {
    pub(crate) fn options(&self) -> TaskOptions {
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
    if args.instruction.trim().is_empty() {
        bail!("the instruction is empty: say what to do, e.g. `mobileuse run \"Create a note titled Groceries\"`");
    }
    if !args.sim {
        if args.ports.sim_port.is_some() || args.ports.listen.is_some() {
            bail!("--sim-port and --listen go with --sim (without it, `mobileuse run` joins a running stack)");
        }
        let Some(bus) = crate::open(common, wait, &shutdown).await? else {
            return Ok(crate::interrupted());
        };
        let device = pick_device(&bus, args.device.as_deref()).await?;
        return follow::submit_and_follow(&bus, &args, device, &shutdown).await;
    }

    // --sim: a simulated phone, then the stack with a bridge that connects to it; the
    // children keep this process's environment (its model settings), so check them first.
    let model = crate::doctor::model::env_model_args();
    if crate::doctor::model::operator_model(common, &model)?.is_none() {
        bail!(
            "{}; or try `mobileuse demo`, which brings a model of its own",
            crate::doctor::model::how_to_configure()
        );
    }
    let Some(sim) = SimStack::start(common, &args.ports, Vec::new(), &shutdown).await? else {
        return Ok(crate::interrupted());
    };
    eprintln!(
        "simulated phone {}, router {} (attach with `mobileuse --connect {} monitor`)",
        sim.serial, sim.stack.connect, sim.stack.connect
    );
    let result = match sim.client(common).await {
        Ok(bus) => {
            let wanted = args.device.clone().unwrap_or_else(|| sim.serial.clone());
            match pick_device(&bus, Some(&wanted)).await {
                Ok(device) => follow::submit_and_follow(&bus, &args, device, &shutdown).await,
                Err(e) => Err(e),
            }
        }
        Err(e) => Err(e),
    };
    sim.stop().await;
    result
}

pub(crate) async fn pick_device(bus: &Bus, wanted: Option<&str>) -> anyhow::Result<DeviceSerial> {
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
